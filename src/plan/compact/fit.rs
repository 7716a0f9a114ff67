//! The least-squares fit of one shape's variables: its cost (with a room's penalties) and
//! gradient, and the L-BFGS refit that runs it.

use super::shape::Prim;
use super::Goal;
use crate::geometry::Point;
use argmin::core::{
    CostFunction, Error, Executor, Gradient, State, TerminationReason, TerminationStatus,
};
use argmin::solver::linesearch::condition::ArmijoCondition;
use argmin::solver::linesearch::BacktrackingLineSearch;
use argmin::solver::quasinewton::LBFGS;

/// Room (mm) the fit keeps beyond each distance and wall limit.
const ROOM_SLACK_MM: f64 = 1e-3;

/// Smallest swarm whose fits look for close pairs on a grid rather than among every pair: in
/// small swarms the grid costs more than it saves; the larger the swarm, the more it saves.
pub(super) const GRID_FROM: usize = 25;

/// How far a grid looks for the pairs closer than `need` (with their slack), rounding aside.
pub(super) fn reach_of(need: &[f64]) -> f64 {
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
/// residual of 2 unit robot lengths) is given up: many fits are still that far then and
/// hardly any of them would become promising by [`FIRST_ITERS`], so giving them up saves time;
/// a lower cost would also give up fits that go on to find a shorter schedule.
const EARLY_ITERS: u64 = 10;
const STALLED_COST: f64 = 2.0;
/// Most L-BFGS iterations of a fit's second run.
const MAX_ITERS: u64 = 150;

/// The least-squares problem of one shape.
pub(super) struct ShapeFit<'a> {
    pub(super) prims: &'a [Prim],
    pub(super) goal: &'a Goal<'a>,
    /// The room's [`Room::pair_distances`](super::Room::pair_distances) (empty without a room).
    pub(super) need: &'a [f64],
    /// Beyond every pair's `need` and slack: how far [`ShapeFit::evaluate`]'s grid looks.
    pub(super) reach: f64,
    /// Whether the pairs to penalise are looked for on a grid (else among every pair).
    pub(super) grid: bool,
    pub(super) mid: f64,
    pub(super) half: f64,
    /// Evaluations left: a line search that stalls on rounding (or meets a non-finite
    /// point) is stopped by an error, which ends the fit with its best point so far.
    pub(super) budget: std::cell::Cell<usize>,
    /// The last point evaluated and its evaluation.
    pub(super) last: std::cell::RefCell<Option<(Vec<f64>, Evaluation)>>,
    /// Buffers every evaluation reuses.
    pub(super) scratch: std::cell::RefCell<Scratch>,
}

/// The working arrays of [`ShapeFit::evaluate`], kept between evaluations.
#[derive(Debug, Default)]
pub(super) struct Scratch {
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
    /// distances and wall margins at every primitive's end (with a [`Room`](super::Room)); and its
    /// gradient; and (A - A*, B - B*).
    pub(super) fn evaluate(&self, z: &[f64]) -> Evaluation {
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
pub(super) struct Evaluation {
    pub(super) cost: f64,
    pub(super) grad: Vec<f64>,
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

/// Refit the variables of `prims` from `z0`; the variables if the residual vanishes (or, when
/// `nearest`, the best the fit found).
pub(super) fn refit(prims: &[Prim], z0: Vec<f64>, goal: &Goal, nearest: bool) -> Option<Vec<f64>> {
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
