//! Shorter whole-step schedules for a fixed pair of unit displacements (A, B).
//!
//! Where the robots end depends on the schedule only through `A` and `B` (MODEL.md), so any
//! schedule with the same sums reaches the same targets. The heading is part of the state:
//! from heading `psi`, a pivot step on end S (N) with sweep `theta` adds `+-(u(psi + theta) -
//! u(psi)) / 2` to A and turns the heading by theta; a tumble of sense sigma adds
//! `sigma u(psi)` to B and turns it by 180; a turn only turns it. Pivot steps before a tumble
//! run can therefore aim it without a turn.
//!
//! A *shape* is the discrete part of a schedule: its sequence of primitives (ends, sweep
//! signs, tumble senses). Its continuous part, one sweep magnitude in `[theta_min,
//! theta_max]` per pivot step and one angle per turn, is fitted by nonlinear least squares on
//! `|A(x) - A*|^2 + |B(x) - B*|^2` with argmin's L-BFGS (magnitudes through `mid + half sin
//! z`, so the bounds hold), warm-started from the schedule it came from. With a [`Room`] the
//! fit also penalises robots closer than their distance or nearer the walls than their
//! margin at every primitive's end. [`shorten`] is a local search over shapes, one primitive
//! shorter at a time (turns first): drop a turn, a tumble or a pivot step, or replace a turn by
//! pivot steps moved from a walk; it goes on while the shorter shape still fits exactly and
//! the caller accepts its schedule (the pipeline: full verification).

use crate::geometry::Point;
use crate::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use argmin::core::{
    CostFunction, Error, Executor, Gradient, State, TerminationReason, TerminationStatus,
};
use argmin::solver::linesearch::condition::ArmijoCondition;
use argmin::solver::linesearch::BacktrackingLineSearch;
use argmin::solver::quasinewton::LBFGS;
use std::collections::HashMap;
use std::sync::Mutex;

/// What a compact schedule must do and within which limits.
#[derive(Debug, Clone)]
pub struct Goal<'a> {
    pub a: Point,
    pub b: Point,
    pub heading_deg: f64,
    pub sweep_min_deg: f64,
    pub sweep_max_deg: f64,
    pub step_s: f64,
    /// The robots, to keep apart and inside the walls at every primitive's end (penalised in
    /// the fit); none: only (A, B) is fitted.
    pub room: Option<Room<'a>>,
}

/// Where the robots are and what they must keep: robot i is at `starts[i] + seps[i] A +
/// tumbles[i] B`.
#[derive(Debug, Clone)]
pub struct Room<'a> {
    pub starts: &'a [Point],
    pub seps: &'a [f64],
    pub tumbles: &'a [f64],
    /// Centre distance each pair of robots keeps, mm.
    pub min_distance_mm: f64,
    /// Largest |x| and |y| of each robot's centre at every primitive's end. Verification
    /// decides: half the footprint's narrower side from the walls holds at rest, its reach
    /// and a pivot step's sagitta hold along every primitive too.
    pub half: Vec<Point>,
    /// Whether each pair keeps [`Room::pair_distance`] at primitive ends, so that it keeps
    /// `min_distance_mm` along the primitives too (else `min_distance_mm` at the ends only).
    pub along_primitives: bool,
    /// Whether a fit goes on when its cost is still above `PROMISING_COST` after
    /// `FIRST_ITERS` iterations (it still gives up when stalled after `EARLY_ITERS`): a fit that
    /// pushes robots off their distance or a wall starts far from the goal and can still
    /// reach it.
    pub patient: bool,
}

impl Room<'_> {
    /// Centre distance robots `i` and `j` keep at every primitive's end so that they keep
    /// [`Room::min_distance_mm`] along each primitive between (mm). Their difference moves
    /// along an arc of radius |s_i - s_j| / 2 through at most `sweep_max_deg` in a pivot step
    /// (a chord L = |s_i - s_j| sin(theta / 2) and a sagitta), and along a segment of length
    /// |t_i - t_j| in a tumble; a segment whose ends are d' from a point comes no nearer it
    /// than sqrt(d'^2 - L^2 / 4).
    pub fn pair_distance(&self, i: usize, j: usize, sweep_max_deg: f64) -> f64 {
        let d = self.min_distance_mm;
        if !self.along_primitives {
            return d;
        }
        let (ds, dt) = (
            (self.seps[i] - self.seps[j]).abs(),
            (self.tumbles[i] - self.tumbles[j]).abs(),
        );
        let half_sweep = (0.5 * sweep_max_deg).to_radians();
        let sagitta = 0.5 * ds * (1.0 - half_sweep.cos());
        let pivot = (d + sagitta).hypot(0.5 * ds * half_sweep.sin());
        pivot.max(d.hypot(0.5 * dt))
    }

    /// [`Room::pair_distance`] of every pair, row-major (n x n).
    fn pair_distances(&self, sweep_max_deg: f64) -> Vec<f64> {
        let n = self.starts.len();
        (0..n * n)
            .map(|ij| self.pair_distance(ij / n, ij % n, sweep_max_deg))
            .collect()
    }
}

/// Room (mm) the fit keeps beyond each distance and wall limit.
const ROOM_SLACK_MM: f64 = 1e-3;

/// Smallest swarm whose fits look for close pairs on a grid rather than among every pair.
/// Measured (one thread, generated instances): with the grid from 16 robots, 40 instances of
/// 10 and 20 robots took 8 % more CPU time; 8 of 30 robots 16 % less; at 50 robots planning
/// took 30 % less.
const GRID_FROM: usize = 25;

/// How far a grid looks for the pairs closer than `need` (with their slack), rounding aside.
fn reach_of(need: &[f64]) -> f64 {
    need.iter().fold(0.0, |m: f64, &d| m.max(d)) * (1.0 + 1e-9) + 2.0 * ROOM_SLACK_MM
}

/// Residual (unit robot) below which a shape reaches (A*, B*): 1e-10 moves a 10 mm robot by
/// 1e-9 mm.
const RESIDUAL: f64 = 1e-10;
/// L-BFGS iterations of a fit's first run, and the cost (half the squared residual) below
/// which it goes on for up to [`MAX_ITERS`] more.
const FIRST_ITERS: u64 = 30;
const PROMISING_COST: f64 = 1e-6;
/// L-BFGS iterations after which a fit whose cost is still above [`STALLED_COST`] (a
/// residual of 2 unit robot lengths) is given up. Measured on 50 generated three-robot
/// problems (`relaxed`): 13,342 of 34,775 fits are that far after 10 iterations, and 6 of
/// them would have been promising after 30; no plan of those problems (`relaxed`, `exact`)
/// nor of the library changed, at 23 % less wall time. A cost of 1 lost hexagon_given a step.
const EARLY_ITERS: u64 = 10;
const STALLED_COST: f64 = 2.0;
/// Most L-BFGS iterations of a fit's second run.
const MAX_ITERS: u64 = 150;
/// Longest schedule [`shorten`] works on (both the fits and their cost grow with its length).
pub const MAX_PRIMITIVES: usize = 120;
/// Largest pairs of robots x primitives [`shorten`] works on with a [`Room`] (each
/// evaluation checks every pair at every primitive's end).
pub const MAX_ROOM_WORK: usize = 20_000;

/// One primitive of a shape with its variable, if any.
#[derive(Debug, Clone, Copy)]
enum Prim {
    Pivot { end: f64, sign: f64 },
    Tumble { sense: f64 },
    Turn,
}

/// The least-squares problem of one shape.
struct ShapeFit<'a> {
    prims: &'a [Prim],
    goal: &'a Goal<'a>,
    /// The room's [`Room::pair_distances`] (empty without a room).
    need: &'a [f64],
    /// Beyond every pair's `need` and slack: how far [`ShapeFit::evaluate`]'s grid looks.
    reach: f64,
    /// Whether the pairs to penalise are looked for on a grid (else among every pair).
    grid: bool,
    mid: f64,
    half: f64,
    /// Evaluations left: a line search that stalls on rounding (or meets a non-finite
    /// point) is stopped by an error, which ends the fit with its best point so far.
    budget: std::cell::Cell<usize>,
    /// The last point evaluated and its evaluation.
    last: std::cell::RefCell<Option<(Vec<f64>, Evaluation)>>,
    /// Buffers every evaluation reuses.
    scratch: std::cell::RefCell<Scratch>,
}

/// The working arrays of [`ShapeFit::evaluate`], kept between evaluations.
#[derive(Debug, Default)]
struct Scratch {
    units: Vec<Point>,
    vars: Vec<(usize, f64)>,
    stations: Vec<(Point, Point)>,
    p1: Vec<[f64; 4]>,
    p0: Vec<[f64; 4]>,
    weight: Vec<[f64; 4]>,
    weighted_k: Vec<f64>,
    at: Vec<Point>,
    suffix_w: Vec<[f64; 4]>,
    suffix_k: Vec<f64>,
    /// The grid's buffers, and the pairs it finds at a station, by (i, j).
    cells: crate::geometry::Cells,
    close: Vec<(usize, usize)>,
}

/// Most cost and gradient evaluations of one fit.
const MAX_EVALUATIONS: usize = 2_000;

impl ShapeFit<'_> {
    fn spend(&self, z: &[f64]) -> Result<(), Error> {
        let left = self.budget.get();
        if left == 0 || z.iter().any(|v| !v.is_finite()) {
            return Err(Error::msg("evaluation budget spent or a non-finite point"));
        }
        self.budget.set(left - 1);
        Ok(())
    }
}

impl ShapeFit<'_> {
    /// Angle (rad) of each primitive's variable, and its derivative by z.
    fn angle(&self, p: &Prim, z: f64) -> (f64, f64) {
        match *p {
            Prim::Pivot { sign, .. } => {
                let (sin, cos) = z.sin_cos();
                (sign * (self.mid + self.half * sin), sign * self.half * cos)
            }
            Prim::Turn => (z, 1.0),
            Prim::Tumble { .. } => (0.0, 0.0),
        }
    }

    /// Unit headings before and after each primitive (the heading summed along, a tumble
    /// adding half a turn) into `u`, and (primitive index, d angle / dz) of each variable
    /// into `vars`.
    fn headings(&self, z: &[f64], u: &mut Vec<Point>, vars: &mut Vec<(usize, f64)>) {
        let mut psi = self.goal.heading_deg.to_radians();
        let unit = |psi: f64| {
            let (sin, cos) = psi.sin_cos();
            Point::new(cos, sin)
        };
        u.clear();
        u.push(unit(psi));
        vars.clear();
        for (q, p) in self.prims.iter().enumerate() {
            psi += match p {
                Prim::Tumble { .. } => std::f64::consts::PI,
                _ => {
                    let (a, da) = self.angle(p, z[vars.len()]);
                    vars.push((q, da));
                    a
                }
            };
            u.push(unit(psi));
        }
    }
}

impl ShapeFit<'_> {
    /// Half the squared residual of (A, B), plus half the squared shortfalls of the robots'
    /// distances and wall margins at every primitive's end (with a [`Room`]); and its
    /// gradient; and (A - A*, B - B*).
    fn evaluate(&self, z: &[f64]) -> Evaluation {
        // Stations after each primitive: (A_k, B_k), and prefix sums of the heading
        // derivatives: dS_k / dz_v = dtheta_v (P1[k + 1] - P1[q] + P0[k + 1] - P0[q + 1]) for
        // the variable v of primitive q <= k (P1: a pivot's end heading; P0: its start heading
        // and a tumble's).
        let mut scratch = self.scratch.borrow_mut();
        let Scratch {
            units,
            vars,
            stations,
            p1,
            p0,
            weight,
            weighted_k,
            at,
            suffix_w,
            suffix_k,
            cells,
            close,
        } = &mut *scratch;
        self.headings(z, units, vars);
        let units = &*units;
        let vars = &*vars;
        let u = |j: usize| units[j];
        let du = |j: usize| Point::new(-units[j].y, units[j].x);
        let steps = self.prims.len();
        let (mut a, mut b) = (Point::zeros(), Point::zeros());
        let zero4 = |v: &mut Vec<[f64; 4]>, len: usize| {
            v.clear();
            v.resize(len, [0.0; 4]);
        };
        stations.clear();
        zero4(p1, steps + 1);
        zero4(p0, steps + 1);
        for (j, p) in self.prims.iter().enumerate() {
            let (mut g1, mut g0) = ([0.0; 4], [0.0; 4]);
            match *p {
                Prim::Pivot { end, .. } => {
                    a += 0.5 * end * (u(j + 1) - u(j));
                    let (d1, d0) = (0.5 * end * du(j + 1), -0.5 * end * du(j));
                    g1 = [d1.x, d1.y, 0.0, 0.0];
                    g0 = [d0.x, d0.y, 0.0, 0.0];
                }
                Prim::Tumble { sense } => {
                    b += sense * u(j);
                    let d = sense * du(j);
                    g0 = [0.0, 0.0, d.x, d.y];
                }
                Prim::Turn => {}
            }
            for c in 0..4 {
                p1[j + 1][c] = p1[j][c] + g1[c];
                p0[j + 1][c] = p0[j][c] + g0[c];
            }
            stations.push((a, b));
        }
        let q_of = |q: usize| [0, 1, 2, 3].map(|c| p1[q][c] + p0[q + 1][c]);
        // (A, B) against the goal: the last station.
        let r = [
            a.x - self.goal.a.x,
            a.y - self.goal.a.y,
            b.x - self.goal.b.x,
            b.y - self.goal.b.y,
        ];
        let mut cost = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
        let last = [0, 1, 2, 3].map(|c| p1[steps][c] + p0[steps][c]);
        let mut grad: Vec<f64> = vars
            .iter()
            .map(|&(q, dz)| {
                let qv = q_of(q);
                dz * (0..4).map(|c| r[c] * (last[c] - qv[c])).sum::<f64>()
            })
            .collect();
        let Some(room) = &self.goal.room else {
            return Evaluation {
                cost,
                grad,
                residual: r,
            };
        };
        let n = room.starts.len();
        // dS_k/dz_v = dtheta_v (K_k - Q_v) with K_k = P1[k + 1] + P0[k + 1] and Q_v = P1[q] +
        // P0[q + 1]: a shortfall `gap` along `dir` . (sa A + tb B) at station k adds
        // -gap dtheta_v dir . (sa, tb)(K_k - Q_v) to the gradient of every v with q <= k.
        // Per station, the weights w = gap (sa dir, tb dir) and w . K_k are summed; suffix sums
        // over stations then give each variable its share.
        zero4(weight, steps);
        weighted_k.clear();
        weighted_k.resize(steps, 0.0);
        let mut penalise = |k: usize, gap: f64, dir: Point, sa: f64, tb: f64| {
            cost += 0.5 * gap * gap;
            let w = [
                gap * sa * dir.x,
                gap * sa * dir.y,
                gap * tb * dir.x,
                gap * tb * dir.y,
            ];
            for c in 0..4 {
                weight[k][c] += w[c];
                weighted_k[k] += w[c] * (p1[k + 1][c] + p0[k + 1][c]);
            }
        };
        at.clear();
        at.resize(n, Point::zeros());
        // On a grid, only the pairs it finds within the farthest distance any pair needs;
        // taken in the same order, so the sums are those of every pair.
        let grid = self.grid;
        for (k, &(a, b)) in stations.iter().enumerate() {
            for (i, p) in at.iter_mut().enumerate() {
                *p = room.starts[i] + room.seps[i] * a + room.tumbles[i] * b;
            }
            if grid {
                close.clear();
                crate::geometry::close_pairs(at, cells, self.reach, |i, j, _| {
                    close.push((i, j));
                    self.reach
                });
                close.sort_unstable();
            }
            let mut found = close.iter().peekable();
            for i in 0..n {
                let p = at[i];
                for (axis, dir) in [(0, Point::new(1.0, 0.0)), (1, Point::new(0.0, 1.0))] {
                    let (x, h) = (p[axis], room.half[i][axis] - ROOM_SLACK_MM);
                    if x.abs() > h {
                        let sign = x.signum();
                        // Shortfall h - |x| < 0 as a gap: gap = |x| - h, along -sign dir.
                        penalise(k, x.abs() - h, -sign * dir, room.seps[i], room.tumbles[i]);
                    }
                }
                let mut all = i + 1..n;
                let others = std::iter::from_fn(|| {
                    if grid {
                        found.next_if(|&&(first, _)| first == i).map(|&(_, j)| j)
                    } else {
                        all.next()
                    }
                });
                for j in others {
                    let q = at[j];
                    let (ds, dt) = (
                        room.seps[i] - room.seps[j],
                        room.tumbles[i] - room.tumbles[j],
                    );
                    if ds.abs() < 1e-12 && dt.abs() < 1e-12 {
                        continue;
                    }
                    let d = p - q;
                    let need = self.need[i * n + j] + ROOM_SLACK_MM;
                    if d.norm_squared() >= need * need {
                        continue;
                    }
                    let len = d.norm();
                    if len > 1e-12 {
                        penalise(k, need - len, d / len, ds, dt);
                    }
                }
            }
        }
        // Suffix sums over stations k >= q.
        zero4(suffix_w, steps + 1);
        suffix_k.clear();
        suffix_k.resize(steps + 1, 0.0);
        for k in (0..steps).rev() {
            for c in 0..4 {
                suffix_w[k][c] = suffix_w[k + 1][c] + weight[k][c];
            }
            suffix_k[k] = suffix_k[k + 1] + weighted_k[k];
        }
        for (v, &(q, dz)) in vars.iter().enumerate() {
            let qv = q_of(q);
            let wq: f64 = (0..4).map(|c| suffix_w[q][c] * qv[c]).sum();
            grad[v] -= dz * (suffix_k[q] - wq);
        }
        Evaluation {
            cost,
            grad,
            residual: r,
        }
    }
}

impl ShapeFit<'_> {
    /// `part` of the evaluation at `z`, evaluated once for a cost and the gradient at the same
    /// point (a line search's accepted point).
    fn remembered<T>(&self, z: &[f64], part: impl Fn(&Evaluation) -> T) -> T {
        let mut last = self.last.borrow_mut();
        if let Some((at, e)) = last.as_ref() {
            if at.as_slice() == z {
                return part(e);
            }
        }
        let e = self.evaluate(z);
        let out = part(&e);
        *last = Some((z.to_vec(), e));
        out
    }
}

/// What [`ShapeFit::evaluate`] returns.
struct Evaluation {
    cost: f64,
    grad: Vec<f64>,
    /// (A - A*, B - B*).
    residual: [f64; 4],
}

impl CostFunction for ShapeFit<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, z: &Vec<f64>) -> Result<f64, Error> {
        self.spend(z)?;
        Ok(self.remembered(z, |e| e.cost))
    }
}

impl Gradient for ShapeFit<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, z: &Vec<f64>) -> Result<Vec<f64>, Error> {
        self.spend(z)?;
        Ok(self.remembered(z, |e| e.grad.clone()))
    }
}

/// The schedule of a solved shape.
fn schedule_of(prims: &[Prim], z: &[f64], goal: &Goal) -> Schedule {
    let (lo, hi) = (goal.sweep_min_deg, goal.sweep_max_deg);
    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    let mut out = Schedule::new();
    let mut k = 0;
    for p in prims {
        let prim = match *p {
            Prim::Pivot { end, sign } => {
                let sweep = sign * (mid + half * z[k].sin());
                k += 1;
                let end = if end > 0.0 { PivotEnd::S } else { PivotEnd::N };
                Primitive::pivot(end, sweep.clamp(-hi, hi))
            }
            Prim::Tumble { sense } => Primitive::Tumble {
                sense: if sense > 0.0 {
                    TumbleSense::Forward
                } else {
                    TumbleSense::Backward
                },
            },
            Prim::Turn => {
                let a = crate::plan::synthesis::wrap_deg(z[k].to_degrees());
                k += 1;
                Primitive::Turn { angle_deg: a }
            }
        };
        out.push(prim, goal.step_s);
    }
    out
}

/// A schedule as primitives of a shape and their variables (z), so it can be refitted.
fn from_schedule(s: &Schedule, goal: &Goal) -> (Vec<Prim>, Vec<f64>) {
    let (lo, hi) = (goal.sweep_min_deg, goal.sweep_max_deg);
    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    let mut prims = Vec::with_capacity(s.len());
    let mut z = Vec::new();
    for step in &s.steps {
        match step.primitive {
            Primitive::Pivot { end, sweep_deg, .. } => {
                prims.push(Prim::Pivot {
                    end: if end == PivotEnd::S { 1.0 } else { -1.0 },
                    sign: if sweep_deg < 0.0 { -1.0 } else { 1.0 },
                });
                let x = if half > 0.0 {
                    ((sweep_deg.abs() - mid) / half).clamp(-1.0, 1.0)
                } else {
                    0.0
                };
                z.push(x.asin());
            }
            Primitive::Tumble { sense } => prims.push(Prim::Tumble {
                sense: if sense == TumbleSense::Forward {
                    1.0
                } else {
                    -1.0
                },
            }),
            Primitive::Turn { angle_deg } => {
                prims.push(Prim::Turn);
                z.push(angle_deg.to_radians());
            }
        }
    }
    (prims, z)
}

/// A primitive with its variable (tumbles have none).
type Item = (Prim, Option<f64>);

fn items(prims: &[Prim], z: &[f64]) -> Vec<Item> {
    let mut vars = z.iter();
    prims
        .iter()
        .map(|p| match p {
            Prim::Tumble { .. } => (*p, None),
            _ => (*p, vars.next().copied()),
        })
        .collect()
}

fn unzip(items: Vec<Item>) -> (Vec<Prim>, Vec<f64>) {
    let z = items.iter().filter_map(|i| i.1).collect();
    (items.into_iter().map(|i| i.0).collect(), z)
}

/// The shape `all` with its turn at `turn` replaced by `moved`, the steps `a..b` of one of
/// its walks as they will be.
fn moved_to_turn(
    all: &[Item],
    turn: usize,
    (a, b): (usize, usize),
    moved: impl Iterator<Item = Item> + Clone,
) -> (Vec<Prim>, Vec<f64>) {
    let mut v = Vec::with_capacity(all.len() - 1);
    for (k, item) in all.iter().enumerate() {
        if k == turn {
            v.extend(moved.clone());
        } else if !(a..b).contains(&k) {
            v.push(*item);
        }
    }
    unzip(v)
}

/// Longest run of pivot steps moved in place of a turn.
const MAX_MOVED_STEPS: usize = 6;

/// Shapes one primitive shorter than `prims`, each with the variables that remain (a warm
/// start): without one of its turns, without the last tumble of one of its runs, or without
/// the last pivot step of one of its walks; with a turn merged into the sweep of the pivot
/// step beside it, or spread over the whole run of pivot steps beside it; then with a turn
/// replaced by pivot steps moved from the start or the end of a walk that all turn the
/// heading its way, as many as its angle needs; then by up to [`MAX_MOVED_STEPS`] pivot steps
/// moved from a walk as they were, or with ends or sweep signs swapped, so that they aim what
/// follows.
fn shorter(prims: &[Prim], z: &[f64], goal: &Goal, order: Order) -> Vec<(Vec<Prim>, Vec<f64>)> {
    let all = items(prims, z);
    let is_turn = |j: usize| matches!(prims[j], Prim::Turn);
    let is_pivot = |j: usize| matches!(prims[j], Prim::Pivot { .. });
    // A turn merged into the pivot step before or after it: the heading after the pair is
    // the same, and A moves by at most sin(delta / 2), so the refit starts close.
    let (lo, hi) = (
        goal.sweep_min_deg.to_radians(),
        goal.sweep_max_deg.to_radians(),
    );
    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    // A pivot step with `add` (rad) more signed sweep, within the limits.
    let turned = |item: Item, add: f64| -> Item {
        let (Prim::Pivot { end, sign }, Some(z)) = item else {
            return item;
        };
        let sweep = sign * (mid + half * z.sin()) + add;
        let sweep =
            (sweep + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let x = if half > 0.0 {
            ((sweep.abs().clamp(lo, hi) - mid) / half).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let sign = if sweep < 0.0 { -1.0 } else { 1.0 };
        (Prim::Pivot { end, sign }, Some(x.asin()))
    };
    let mut merged: Vec<(Vec<Prim>, Vec<f64>)> = Vec::new();
    for j in (0..prims.len()).filter(|&j| is_turn(j)) {
        let delta = all[j].1.unwrap_or(0.0);
        // The pivot steps next to the turn on each side: the nearest alone, or the whole run
        // (a walk that bends its heading a little per step instead of turning at once).
        let after: Vec<usize> = (j + 1..prims.len()).take_while(|&k| is_pivot(k)).collect();
        let before: Vec<usize> = (0..j).rev().take_while(|&k| is_pivot(k)).collect();
        for side in [after, before] {
            let mut spans = vec![side.len().min(1)];
            if side.len() > 1 {
                spans.push(side.len());
            }
            for span in spans.into_iter().filter(|&m| m > 0) {
                let mut v = all.clone();
                for &k in &side[..span] {
                    v[k] = turned(v[k], delta / span as f64);
                }
                v.remove(j);
                merged.push(unzip(v));
            }
        }
    }
    let mut cut = Vec::new();
    for j in 0..prims.len() {
        let last_of_block = j + 1 == prims.len()
            || std::mem::discriminant(&prims[j]) != std::mem::discriminant(&prims[j + 1]);
        if is_turn(j) || last_of_block {
            cut.push(j);
        }
    }
    // Turns first: they move no robot, so they are the first to go.
    cut.sort_by_key(|&j| !is_turn(j));
    let mut out: Vec<(Vec<Prim>, Vec<f64>)> = cut
        .into_iter()
        .map(|j| {
            let mut v = all.clone();
            v.remove(j);
            unzip(v)
        })
        .collect();
    match order {
        Order::DropsFirst => out.extend(merged),
        Order::MergesFirst => {
            merged.append(&mut out);
            out = merged;
        }
    }
    // Walks: maximal runs of pivot steps [from, to).
    let mut walks = Vec::new();
    let mut j = 0;
    while j < prims.len() {
        if is_pivot(j) {
            let from = j;
            while j < prims.len() && is_pivot(j) {
                j += 1;
            }
            walks.push((from, j));
        } else {
            j += 1;
        }
    }
    // A turn of delta replaced by k = ceil(|delta| / theta_max) pivot steps from the start or
    // the end of a walk, each turning the heading by delta / k the same way (a heading no
    // alternating run of steps reaches).
    for turn in (0..prims.len()).filter(|&j| is_turn(j)) {
        let delta = all[turn].1.unwrap_or(0.0);
        let delta =
            (delta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let k = (delta.abs() / hi).ceil().max(1.0) as usize;
        let sweep = (delta.abs() / k as f64).clamp(lo, hi);
        let x = if half > 0.0 {
            ((sweep - mid) / half).clamp(-1.0, 1.0).asin()
        } else {
            0.0
        };
        let sign = if delta < 0.0 { -1.0 } else { 1.0 };
        for &(from, to) in walks.iter().filter(|&&(from, to)| to - from >= k) {
            for (a, b) in [(from, from + k), (to - k, to)] {
                let aiming = all[a..b].iter().map(|&(p, _)| match p {
                    Prim::Pivot { end, .. } => (Prim::Pivot { end, sign }, Some(x)),
                    other => (other, None),
                });
                out.push(moved_to_turn(&all, turn, (a, b), aiming));
            }
        }
    }
    for turn in (0..prims.len()).filter(|&j| is_turn(j)) {
        for &(from, to) in &walks {
            for len in 1..=(to - from).min(MAX_MOVED_STEPS) {
                let mut segments = vec![(from, from + len)];
                if len < to - from {
                    segments.push((to - len, to));
                }
                // The moved steps as they were, or with their ends or sweep signs swapped
                // (which side of the heading they move to and which way they turn it).
                for (a, b) in segments {
                    for (flip_end, flip_sign) in
                        [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)]
                    {
                        let moved = all[a..b].iter().map(|&(p, z)| match p {
                            Prim::Pivot { end, sign } => (
                                Prim::Pivot {
                                    end: end * flip_end,
                                    sign: sign * flip_sign,
                                },
                                z,
                            ),
                            other => (other, z),
                        });
                        out.push(moved_to_turn(&all, turn, (a, b), moved));
                    }
                }
            }
        }
    }
    out
}

/// Refits already made, shared by the searches of one problem: the same shape from the same
/// start often comes up again (both move orders begin alike, and options share schedules),
/// and a refit depends on nothing else. Holds at most what the searches' fit budgets allow.
#[derive(Debug, Default)]
pub struct FitCache {
    fits: Mutex<HashMap<Vec<u64>, Option<Vec<f64>>>>,
}

impl FitCache {
    pub fn new() -> Self {
        FitCache::default()
    }

    /// Forget every refit.
    pub fn clear(&self) {
        if let Ok(mut m) = self.fits.lock() {
            *m = HashMap::new();
        }
    }

    /// [`refit`], remembered.
    fn refit(&self, prims: &[Prim], z0: Vec<f64>, goal: &Goal) -> Option<Vec<f64>> {
        let key = fit_key(prims, &z0, goal);
        if let Some(found) = self.fits.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return found;
        }
        let found = refit(prims, z0, goal, false);
        if let Ok(mut m) = self.fits.lock() {
            m.insert(key, found.clone());
        }
        found
    }
}

/// Everything a refit depends on, bit for bit.
fn fit_key(prims: &[Prim], z0: &[f64], goal: &Goal) -> Vec<u64> {
    let mut key: Vec<u64> = [
        goal.a.x,
        goal.a.y,
        goal.b.x,
        goal.b.y,
        goal.heading_deg,
        goal.sweep_min_deg,
        goal.sweep_max_deg,
    ]
    .iter()
    .map(|v| v.to_bits())
    .collect();
    for p in prims {
        key.extend(match *p {
            Prim::Pivot { end, sign } => [0, end.to_bits(), sign.to_bits()],
            Prim::Tumble { sense } => [1, sense.to_bits(), 0],
            Prim::Turn => [2, 0, 0],
        });
    }
    key.extend(z0.iter().map(|v| v.to_bits()));
    if let Some(room) = &goal.room {
        let points = room.starts.iter().chain(&room.half);
        key.extend(points.flat_map(|p| [p.x.to_bits(), p.y.to_bits()]));
        key.extend(room.seps.iter().chain(room.tumbles).map(|v| v.to_bits()));
        key.push(room.min_distance_mm.to_bits());
        key.push(room.along_primitives as u64);
        key.push(room.patient as u64);
    }
    key
}

/// Refit the variables of `prims` from `z0`; the variables if the residual vanishes (or, when
/// `nearest`, the best the fit found).
fn refit(prims: &[Prim], z0: Vec<f64>, goal: &Goal, nearest: bool) -> Option<Vec<f64>> {
    let (lo, hi) = (
        goal.sweep_min_deg.to_radians(),
        goal.sweep_max_deg.to_radians(),
    );
    let need = goal
        .room
        .as_ref()
        .map(|room| room.pair_distances(goal.sweep_max_deg))
        .unwrap_or_default();
    let reach = reach_of(&need);
    let problem = || ShapeFit {
        prims,
        goal,
        need: &need,
        reach,
        grid: goal
            .room
            .as_ref()
            .is_some_and(|r| r.starts.len() >= GRID_FROM),
        mid: 0.5 * (lo + hi),
        half: 0.5 * (hi - lo),
        budget: std::cell::Cell::new(MAX_EVALUATIONS),
        last: std::cell::RefCell::new(None),
        scratch: Default::default(),
    };
    let small = |z: &[f64]| {
        let r = problem().evaluate(z).residual;
        r.iter().map(|v| v * v).sum::<f64>().sqrt() < RESIDUAL
    };
    if z0.is_empty() {
        return (nearest || small(&z0)).then_some(z0);
    }
    let solver = || {
        let line = BacktrackingLineSearch::new(ArmijoCondition::new(1e-4).ok()?)
            .rho(0.5)
            .ok()?;
        LBFGS::new(line, 7)
            .with_tolerance_grad(1e-16)
            .ok()?
            .with_tolerance_cost(0.0)
            .ok()
    };
    let run = |z0: Vec<f64>, iters: u64| {
        Executor::new(problem(), solver()?)
            .configure(|s| {
                s.param(z0)
                    .max_iters(iters)
                    .target_cost(0.5 * (RESIDUAL * 0.1).powi(2))
            })
            .run()
            .ok()
    };
    // A short first run (most shapes that do not fit stall far from zero within it), paused
    // once to give up on those already far off, then resumed with its memory (argmin goes on
    // from a state past its first iteration without a new start).
    let early = run(z0, EARLY_ITERS)?;
    if early.state().get_best_cost() > STALLED_COST && !nearest {
        return None;
    }
    let paused = early.state.termination_status
        == TerminationStatus::Terminated(TerminationReason::MaxItersReached);
    let first = if paused {
        let mut state = early.state;
        state.termination_status = TerminationStatus::NotTerminated;
        Executor::new(problem(), early.solver)
            .configure(|_| state.max_iters(FIRST_ITERS))
            .run()
            .ok()?
    } else {
        early
    };
    let patient = goal.room.as_ref().is_some_and(|r| r.patient);
    if first.state().get_best_cost() > PROMISING_COST && !nearest && !patient {
        return None;
    }
    let z1 = first.state().get_best_param()?.clone();
    if small(&z1) {
        return Some(z1);
    }
    let res = run(z1, MAX_ITERS)?;
    let z = res.state().get_best_param()?.clone();
    (nearest || small(&z)).then_some(z)
}

/// `schedule`'s shape with its sweeps and turns refitted to make `goal` exactly (from the
/// goal's heading); `None` when the shape cannot, or is longer than [`MAX_PRIMITIVES`].
pub fn refit_schedule(goal: &Goal, schedule: &Schedule) -> Option<Schedule> {
    if schedule.len() > MAX_PRIMITIVES {
        return None;
    }
    let (prims, z0) = from_schedule(schedule, goal);
    let z = refit(&prims, z0, goal, false)?;
    Some(schedule_of(&prims, &z, goal))
}

/// `schedule`'s shape with its sweeps and turns refitted to come as near `goal` as the fit
/// gets (least squares in (A, B) unit displacements, exact where the shape can); `None` when
/// the fit does not run or the shape is longer than [`MAX_PRIMITIVES`].
pub fn refit_nearest(goal: &Goal, schedule: &Schedule) -> Option<Schedule> {
    if schedule.len() > MAX_PRIMITIVES {
        return None;
    }
    let (prims, z0) = from_schedule(schedule, goal);
    let z = refit(&prims, z0, goal, true)?;
    Some(schedule_of(&prims, &z, goal))
}

/// Which moves of a round [`shorten`] tries first. The search takes the first move that fits
/// and is accepted, so the order can lead it to different ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// Dropping a primitive before merging a turn into a pivot step.
    DropsFirst,
    /// Merging a turn into a pivot step before dropping a primitive.
    MergesFirst,
}

/// Schedules that fit but are refused (each costs the caller a verification) before the
/// search gives up.
const MAX_REFUSED: usize = 4;

/// Shorten `schedule` (which makes `goal`) one primitive at a time, while a shorter shape
/// refits exactly and `accept` takes its schedule, trying each round's moves in `order`; at
/// most `max_fits` refits and [`MAX_REFUSED`] refused schedules, and none after `deadline`
/// (the shortest accepted so far is kept).
pub fn shorten(
    goal: &Goal,
    schedule: &Schedule,
    order: Order,
    max_fits: usize,
    cache: &FitCache,
    deadline: Option<std::time::Instant>,
    accept: &mut dyn FnMut(&Schedule) -> bool,
) -> Shortened {
    let mut out = Shortened {
        schedule: None,
        refused: false,
    };
    if schedule.len() > MAX_PRIMITIVES {
        return out;
    }
    let (mut prims, mut z) = from_schedule(schedule, goal);
    let (mut fits, mut refused) = (0, 0);
    'rounds: loop {
        for (p, v) in shorter(&prims, &z, goal, order) {
            if fits >= max_fits || refused >= MAX_REFUSED {
                break 'rounds;
            }
            if deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                break 'rounds;
            }
            fits += 1;
            if let Some(v) = cache.refit(&p, v, goal) {
                let s = schedule_of(&p, &v, goal);
                if accept(&s) {
                    (prims, z) = (p, v);
                    out.schedule = Some(s);
                    continue 'rounds;
                }
                refused += 1;
                out.refused = true;
            }
        }
        break;
    }
    out
}

/// The fewest primitives of any schedule that makes (A, B): a pivot step moves the unit
/// robot's A by at most sin(theta_max / 2), a tumble its B by exactly one; turns count none.
pub fn least_primitives(a: Point, b: Point, sweep_max_deg: f64) -> usize {
    let reach = (0.5 * sweep_max_deg).to_radians().sin();
    let up = |x: f64| (x - 1e-9).ceil().max(0.0) as usize;
    up(a.norm() / reach) + up(b.norm())
}

/// What [`shorten`] found.
#[derive(Debug, Clone)]
pub struct Shortened {
    /// The shortest accepted schedule, if one is shorter than the given one.
    pub schedule: Option<Schedule>,
    /// Whether `accept` refused a schedule that fitted (a search with a [`Room`] may do
    /// better).
    pub refused: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::unit_motion;

    /// The goal (A, B) from heading 0 with sweeps in [10, 40] deg, no robots to keep apart.
    fn plain_goal(a: Point, b: Point) -> Goal<'static> {
        Goal {
            a,
            b,
            heading_deg: 0.0,
            sweep_min_deg: 10.0,
            sweep_max_deg: 40.0,
            step_s: 0.5,
            room: None,
        }
    }

    fn replay(s: &Schedule, heading: f64) -> (Point, Point) {
        let (mut a, mut b, mut h) = (Point::zeros(), Point::zeros(), heading);
        for step in &s.steps {
            let (da, db, next) = unit_motion(&step.primitive, h, 1.0);
            a += da;
            b += db;
            h = next;
        }
        (a, b)
    }

    #[test]
    fn no_schedule_makes_its_displacement_in_fewer_primitives_than_the_least() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut tight = 0;
        for _ in 0..2000 {
            let mut s = Schedule::new();
            for _ in 0..rng.gen_range(0..=12) {
                let primitive = match rng.gen_range(0..3) {
                    0 => {
                        let end = if rng.gen_bool(0.5) {
                            PivotEnd::S
                        } else {
                            PivotEnd::N
                        };
                        // Mostly full sweeps, the case where the floor is met.
                        let sweep = if rng.gen_bool(0.7) {
                            40.0
                        } else {
                            rng.gen_range(10.0..40.0)
                        };
                        Primitive::pivot(end, if rng.gen_bool(0.5) { sweep } else { -sweep })
                    }
                    1 => Primitive::Tumble {
                        sense: if rng.gen_bool(0.5) {
                            TumbleSense::Forward
                        } else {
                            TumbleSense::Backward
                        },
                    },
                    _ => Primitive::Turn {
                        angle_deg: rng.gen_range(-180.0..180.0),
                    },
                };
                s.push(primitive, 0.5);
            }
            let (a, b) = replay(&s, rng.gen_range(-180.0..180.0));
            let least = least_primitives(a, b, 40.0);
            assert!(least <= s.len(), "{least} > {} for {s:?}", s.len());
            tight += usize::from(least == s.len() && !s.is_empty());
        }
        assert!(tight > 20, "the floor is met by {tight} schedules");
    }

    #[test]
    fn a_shape_that_cannot_make_its_goal_comes_as_near_as_it_can() {
        // One turn and one tumble: B is a unit vector, so B = (2, 0) is out of reach exactly;
        // the nearest is the tumble along +x, one unit short.
        let mut s = Schedule::new();
        s.push(Primitive::Turn { angle_deg: 30.0 }, 0.5);
        s.push(
            Primitive::Tumble {
                sense: TumbleSense::Forward,
            },
            0.5,
        );
        let goal = plain_goal(Point::zeros(), Point::new(2.0, 0.0));
        assert!(refit_schedule(&goal, &s).is_none());
        let near = refit_nearest(&goal, &s).expect("a nearest fit");
        assert_eq!(near.len(), s.len());
        let (a, b) = replay(&near, 0.0);
        assert!(a.norm() < 1e-9);
        assert!((b - Point::new(1.0, 0.0)).norm() < 1e-4, "{b:?}");
        // Where the shape can, the nearest is the exact fit.
        let reachable = plain_goal(Point::zeros(), Point::new(0.0, 1.0));
        let (_, b) = replay(&refit_nearest(&reachable, &s).unwrap(), 0.0);
        assert!((b - Point::new(0.0, 1.0)).norm() < 1e-9, "{b:?}");
    }

    #[test]
    fn turns_give_way_to_aiming_pivot_steps() {
        // Turn, walk, turn, tumbles, turn, tumbles: the shape the step synthesis makes.
        let mut s = Schedule::new();
        s.push(Primitive::Turn { angle_deg: -17.6 }, 0.5);
        s.push_walk(PivotEnd::S, 35.0, 8, 0.5);
        s.push(Primitive::Turn { angle_deg: -52.0 }, 0.5);
        for sense in [
            TumbleSense::Backward,
            TumbleSense::Forward,
            TumbleSense::Backward,
        ] {
            s.push(Primitive::Tumble { sense }, 0.5);
        }
        s.push(Primitive::Turn { angle_deg: -47.0 }, 0.5);
        for sense in [TumbleSense::Backward, TumbleSense::Forward] {
            s.push(Primitive::Tumble { sense }, 0.5);
        }
        let (a, b) = replay(&s, 0.0);
        let goal = plain_goal(a, b);
        let short = shorten(
            &goal,
            &s,
            Order::DropsFirst,
            100,
            &FitCache::new(),
            None,
            &mut |_| true,
        )
        .schedule
        .expect("a shorter schedule");
        assert!(short.len() < s.len(), "{} steps", short.len());
        let (fa, fb) = replay(&short, 0.0);
        assert!((fa - a).norm() < 1e-9 && (fb - b).norm() < 1e-9);
        for step in &short.steps {
            if let Primitive::Pivot { sweep_deg, .. } = step.primitive {
                assert!((10.0 - 1e-9..=40.0 + 1e-9).contains(&sweep_deg.abs()));
            }
        }
    }

    #[test]
    fn a_turn_wider_than_a_sweep_gives_way_to_steps_that_all_turn_its_way() {
        // A walk with room in its sweeps, a 75-degree turn, tumbles: no one pivot step turns
        // the heading by 75 degrees, and an alternating run turns it back and forth.
        let mut s = Schedule::new();
        s.push_walk(PivotEnd::S, 25.0, 8, 0.5);
        s.push(Primitive::Turn { angle_deg: 75.0 }, 0.5);
        for sense in [
            TumbleSense::Forward,
            TumbleSense::Backward,
            TumbleSense::Forward,
        ] {
            s.push(Primitive::Tumble { sense }, 0.5);
        }
        let (a, b) = replay(&s, 0.0);
        let goal = plain_goal(a, b);
        let (prims, z) = from_schedule(&s, &goal);
        let aimed = shorter(&prims, &z, &goal, Order::DropsFirst)
            .into_iter()
            .filter(|(p, _)| !p.iter().any(|q| matches!(q, Prim::Turn)))
            .filter(|(p, v)| {
                // The two steps before the tumbles start as half the turn each, its way.
                let steps: Vec<(f64, f64)> = items(p, v)
                    .into_iter()
                    .filter_map(|(q, z)| match q {
                        Prim::Pivot { sign, .. } => Some((sign, 25.0 + 15.0 * z?.sin())),
                        _ => None,
                    })
                    .collect();
                steps.len() == 8
                    && steps[6..]
                        .iter()
                        .all(|&(sign, sweep)| sign > 0.0 && (sweep - 37.5).abs() < 1e-9)
            })
            .find_map(|(p, v)| refit(&p, v, &goal, false).map(|v| schedule_of(&p, &v, &goal)))
            .expect("aiming steps in place of the turn fit");
        assert_eq!(aimed.len(), s.len() - 1);
        let (fa, fb) = replay(&aimed, 0.0);
        assert!((fa - a).norm() < 1e-9 && (fb - b).norm() < 1e-9);
        for step in &aimed.steps {
            if let Primitive::Pivot { sweep_deg, .. } = step.primitive {
                assert!((10.0 - 1e-9..=40.0 + 1e-9).contains(&sweep_deg.abs()));
            }
        }
    }

    #[test]
    fn a_turn_inside_a_walk_gives_way_to_its_sweeps() {
        // Walk, turn by 12 deg, walk: the goal is the same walk bending 1 deg per step, which
        // the sweeps take up, merged into a neighbouring step or spread over the walk.
        let mut bent = Schedule::new();
        let mut s = Schedule::new();
        for k in 0..12 {
            let sweep = if k % 2 == 0 { 36.0 } else { -36.0 };
            let end = if k % 2 == 0 { PivotEnd::S } else { PivotEnd::N };
            bent.push(Primitive::pivot(end, sweep + 1.0), 0.5);
            if k == 6 {
                s.push(Primitive::Turn { angle_deg: 12.0 }, 0.5);
            }
            s.push(Primitive::pivot(end, sweep), 0.5);
        }
        let (a, b) = replay(&bent, 0.0);
        let goal = plain_goal(a, b);
        for order in [Order::DropsFirst, Order::MergesFirst] {
            let short = shorten(&goal, &s, order, 100, &FitCache::new(), None, &mut |_| true)
                .schedule
                .expect("a shorter schedule");
            assert!(short.len() <= 12, "{order:?}: {} steps", short.len());
            let (fa, fb) = replay(&short, 0.0);
            assert!((fa - a).norm() < 1e-9 && (fb - b).norm() < 1e-9);
        }
    }

    #[test]
    fn pairs_apart_by_the_pair_distance_at_both_ends_stay_apart_along_the_primitive() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let sweep_max = 40.0;
        let (mut pivots, mut tumbles_checked) = (0, 0);
        for _ in 0..4000 {
            let seps = [3.0, 5.0, 7.0, 9.0];
            let (si, sj) = (seps[rng.gen_range(0..4)], seps[rng.gen_range(0..4)]);
            let (ti, tj) = if rng.gen_bool(0.5) {
                (10.0, 10.0)
            } else {
                (si, sj)
            };
            let starts = [Point::zeros(), Point::zeros()];
            let room = Room {
                starts: &starts,
                seps: &[si, sj],
                tumbles: &[ti, tj],
                min_distance_mm: 11.0,
                half: vec![Point::new(60.0, 60.0); 2],
                along_primitives: true,
                patient: false,
            };
            let need = room.pair_distance(0, 1, sweep_max);
            let psi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let u = |a: f64| Point::new(a.cos(), a.sin());
            let dir = rng.gen_range(0.0..std::f64::consts::TAU);
            let q0 = need * (1.0 + rng.gen_range(0.0..0.01)) * u(dir);
            // q = p_i - p_j along the primitive, at 400 samples.
            let path: Vec<Point> = if rng.gen_bool(0.5) {
                pivots += 1;
                let end = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                let theta = rng.gen_range(-sweep_max..sweep_max).to_radians();
                let c = q0 - end * 0.5 * (si - sj) * u(psi);
                (0..=400)
                    .map(|k| c + end * 0.5 * (si - sj) * u(psi + theta * k as f64 / 400.0))
                    .collect()
            } else {
                tumbles_checked += 1;
                let sense = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                (0..=400)
                    .map(|k| q0 + sense * (ti - tj) * (k as f64 / 400.0) * u(psi))
                    .collect()
            };
            if path.last().is_some_and(|q| q.norm() >= need) {
                let least = path.iter().map(|q| q.norm()).fold(f64::INFINITY, f64::min);
                assert!(least >= 11.0 - 1e-9, "{si} {sj} {ti} {tj}: {least}");
            }
        }
        assert!(pivots > 1000 && tumbles_checked > 1000);
    }

    /// A goal whose room keeps the robots 12 mm apart and within `half` of the centre.
    fn goal_with_room<'a>(
        starts: &'a [Point],
        seps: &'a [f64],
        tumbles: &'a [f64],
        half: Vec<Point>,
    ) -> Goal<'a> {
        Goal {
            a: Point::new(1.0, 2.0),
            b: Point::new(0.5, -0.5),
            heading_deg: 10.0,
            sweep_min_deg: 10.0,
            sweep_max_deg: 40.0,
            step_s: 0.5,
            room: Some(Room {
                starts,
                seps,
                tumbles,
                min_distance_mm: 12.0,
                along_primitives: true,
                patient: false,
                half,
            }),
        }
    }

    /// The fit of `prims` to `goal` (sweeps 10 to 40 degrees), its pairs on a grid or not.
    fn fit_of<'a>(
        prims: &'a [Prim],
        goal: &'a Goal<'a>,
        need: &'a [f64],
        grid: bool,
    ) -> ShapeFit<'a> {
        ShapeFit {
            prims,
            goal,
            need,
            reach: reach_of(need),
            grid,
            mid: 25f64.to_radians(),
            half: 15f64.to_radians(),
            budget: std::cell::Cell::new(usize::MAX),
            last: Default::default(),
            scratch: Default::default(),
        }
    }

    #[test]
    fn a_swarm_s_fit_on_a_grid_sums_the_penalties_of_every_pair() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut s = Schedule::new();
        s.push_walk(PivotEnd::S, 25.0, 4, 0.5);
        s.push(
            Primitive::Tumble {
                sense: TumbleSense::Forward,
            },
            0.5,
        );
        s.push(Primitive::Turn { angle_deg: -40.0 }, 0.5);
        s.push_walk(PivotEnd::N, -30.0, 3, 0.5);
        for n in [GRID_FROM, 40] {
            // Crowded: many pairs closer than they need, and some robots past the walls.
            let starts: Vec<Point> = (0..n)
                .map(|_| Point::new(rng.gen_range(-50.0..50.0), rng.gen_range(-50.0..50.0)))
                .collect();
            let seps: Vec<f64> = (0..n)
                .map(|_| [3.0, 5.0, 7.0, 9.0][rng.gen_range(0..4)])
                .collect();
            let tumbles: Vec<f64> = (0..n).map(|_| rng.gen_range(8.0..10.0)).collect();
            let half = vec![Point::new(50.0, 50.0); n];
            let goal = goal_with_room(&starts, &seps, &tumbles, half);
            let (prims, z) = from_schedule(&s, &goal);
            let need = goal.room.as_ref().unwrap().pair_distances(40.0);
            let fit = |grid| fit_of(&prims, &goal, &need, grid);
            let (on_grid, every) = (fit(true).evaluate(&z), fit(false).evaluate(&z));
            assert!(every.cost > 1.0, "{n}: the penalties are active");
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
            assert!(
                close(on_grid.cost, every.cost),
                "{n}: {} vs {}",
                on_grid.cost,
                every.cost
            );
            for (g, e) in on_grid.grad.iter().zip(&every.grad) {
                assert!(close(*g, *e), "{n}: {g} vs {e}");
            }
        }
    }

    #[test]
    fn the_gradient_matches_finite_differences_with_robots_to_keep_apart() {
        let mut s = Schedule::new();
        s.push(Primitive::Turn { angle_deg: 30.0 }, 0.5);
        s.push_walk(PivotEnd::S, 25.0, 5, 0.5);
        s.push(
            Primitive::Tumble {
                sense: TumbleSense::Forward,
            },
            0.5,
        );
        s.push_walk(PivotEnd::N, -30.0, 3, 0.5);
        let starts = [
            Point::new(0.0, 0.0),
            Point::new(6.0, 1.0),
            Point::new(50.0, 0.0),
        ];
        let (seps, tumbles) = ([3.0, 9.0, 5.0], [10.0, 10.0, 8.0]);
        // Close pairs and a wall near the third robot: penalties are active.
        let half = vec![
            Point::new(55.0, 55.0),
            Point::new(55.0, 55.0),
            Point::new(52.0, 52.0),
        ];
        let goal = goal_with_room(&starts, &seps, &tumbles, half);
        let (prims, z) = from_schedule(&s, &goal);
        let need = goal.room.as_ref().unwrap().pair_distances(40.0);
        let fit = fit_of(&prims, &goal, &need, false);
        let z: Vec<f64> = z
            .iter()
            .enumerate()
            .map(|(k, v)| v + 0.1 * k as f64)
            .collect();
        let Evaluation { cost, grad, .. } = fit.evaluate(&z);
        let bare = Goal {
            room: None,
            ..goal.clone()
        };
        let without = ShapeFit {
            goal: &bare,
            budget: std::cell::Cell::new(usize::MAX),
            last: Default::default(),
            scratch: Default::default(),
            ..fit
        };
        assert!(
            cost > without.evaluate(&z).cost + 1e-3,
            "the penalties are active"
        );
        for v in 0..z.len() {
            let h = 1e-6;
            let (mut up, mut down) = (z.clone(), z.clone());
            up[v] += h;
            down[v] -= h;
            let fd = (fit.evaluate(&up).cost - fit.evaluate(&down).cost) / (2.0 * h);
            assert!(
                (fd - grad[v]).abs() <= 1e-5 * (1.0 + fd.abs()),
                "variable {v}: {fd} vs {}",
                grad[v]
            );
        }
    }
}
