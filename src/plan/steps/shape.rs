//! Schedule shapes in the swarm's own frame, their continuous knobs, and the exact fit of the
//! knobs to a target (A, B).
//!
//! Tumbles turn the heading by 180 degrees, which neither moves the line of the robot's body
//! nor changes which step a pivot on either end makes: it only swaps which end is called S. So
//! the shape is written in the *frame* heading `w`, which only pivot steps and turns change, and
//! with *geometric* ends (+1, -1). A pivot step on geometric end `e` with signed sweep `theta`
//! adds `e (u(w + theta) - u(w)) / 2` to A and turns `w` by theta; a run of `x` tumbles adds
//! `x r u(w)` to B (`r` = +-1, every tumble of the run adding the same vector, so their senses
//! alternate); a turn turns `w`. The real heading is `w` plus 180 per tumble so far, and a real
//! end or sense is the geometric one flipped once per tumble so far ([`Shape::schedule`]).
//!
//! A shape's sweeps are its knobs: a walk's odd steps sweep one magnitude and its even steps
//! another (equal: a straight walk; unequal: the paper's circular path), a turn's angle is one.
//! Magnitudes are written `mid + half sin z` so that every value of `z` keeps them within the
//! sweep limits. The knobs are fitted to the target by Levenberg-Marquardt (the
//! levenberg-marquardt crate) on the four residuals `(A - A*, B - B*)`, with the exact Jacobian.

use crate::geometry::Point;
use crate::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};

/// A unit vector at `deg` degrees.
pub(crate) fn unit(deg: f64) -> Point {
    let (s, c) = deg.to_radians().sin_cos();
    Point::new(c, s)
}

/// One item of a shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Item {
    /// `steps` pivot steps, ends alternating from geometric end `end` and sweep signs from
    /// `sign`; odd steps (the first, third, ...) sweep knob `odd`, even steps knob `even`.
    Walk {
        steps: usize,
        end: f64,
        sign: f64,
        odd: usize,
        even: usize,
    },
    /// `count` tumbles, each adding `sense u(w)` to B.
    Tumbles { count: usize, sense: f64 },
    /// A turn in place by knob `knob` (degrees).
    Turn { knob: usize },
}

/// What a knob is: a sweep magnitude within the limits, or a turn angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Knob {
    Sweep,
    Turn,
}

/// A schedule's discrete part and the kinds of its knobs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Shape {
    pub items: Vec<Item>,
    pub knobs: Vec<Knob>,
}

/// The sweep limits of pivot steps (degrees, magnitudes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sweeps {
    pub min_deg: f64,
    pub max_deg: f64,
}

impl Sweeps {
    fn mid(&self) -> f64 {
        0.5 * (self.min_deg + self.max_deg)
    }

    fn half(&self) -> f64 {
        0.5 * (self.max_deg - self.min_deg)
    }

    /// The magnitude of raw knob value `z`.
    pub fn magnitude(&self, z: f64) -> f64 {
        self.mid() + self.half() * z.sin()
    }

    /// The raw knob value of magnitude `m`, kept off the limits by [`RAW_EDGE`] (where the
    /// magnitude's derivative vanishes and a fit could not move it).
    pub fn raw(&self, m: f64) -> f64 {
        if self.half() <= 0.0 {
            return 0.0;
        }
        ((m - self.mid()) / self.half())
            .clamp(-1.0, 1.0)
            .asin()
            .clamp(-RAW_EDGE, RAW_EDGE)
    }
}

/// Largest raw knob value a first guess takes: `sin(1.2)` is 0.93 of the way to a limit.
const RAW_EDGE: f64 = 1.2;

/// One primitive of an expanded shape: its heading change and what it adds.
#[derive(Debug, Clone, Copy)]
struct Op {
    /// Heading change (deg) and its derivative by its knob's raw value.
    turn: f64,
    slope: f64,
    knob: Option<usize>,
    kind: OpKind,
    /// Rotations by the fractions [`SAMPLES`] of the heading change, as (cos, sin): a walk
    /// repeats two sweeps, so the ops share a few sines instead of one per step.
    rot: [(f64, f64); 4],
}

/// Rotation of `v` by the rotation `(cos, sin)`.
fn turned(v: Point, (c, s): (f64, f64)) -> Point {
    Point::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// `v` turned a quarter counter-clockwise.
fn perp(v: Point) -> Point {
    Point::new(-v.y, v.x)
}

#[derive(Debug, Clone, Copy)]
enum OpKind {
    Pivot { end: f64 },
    Run { count: usize, sense: f64 },
    Turn,
}

impl Shape {
    pub fn steps(&self) -> usize {
        self.items
            .iter()
            .map(|i| match *i {
                Item::Walk { steps, .. } => steps,
                Item::Tumbles { count, .. } => count,
                Item::Turn { .. } => 1,
            })
            .sum()
    }

    /// A new knob of kind `k`; its index.
    pub fn knob(&mut self, k: Knob) -> usize {
        self.knobs.push(k);
        self.knobs.len() - 1
    }

    /// The shape's primitives; with `inside`, their rotations at every sample, else only at
    /// their ends.
    fn ops(&self, z: &[f64], sweeps: &Sweeps, inside: bool) -> Vec<Op> {
        // Per knob: its heading change and the rotations by its sample fractions.
        let table: Vec<(f64, [(f64, f64); 4])> = self
            .knobs
            .iter()
            .zip(z)
            .map(|(kind, &v)| {
                let turn = match kind {
                    Knob::Sweep => sweeps.magnitude(v),
                    Knob::Turn => v,
                };
                (
                    turn,
                    SAMPLES.map(|f| {
                        if inside || f == 1.0 {
                            let (s, c) = (f * turn).to_radians().sin_cos();
                            (c, s)
                        } else {
                            (1.0, 0.0)
                        }
                    }),
                )
            })
            .collect();
        let signed = |k: usize, s: f64| -> (f64, [(f64, f64); 4]) {
            let (turn, rot) = table[k];
            (s * turn, rot.map(|(c, sn)| (c, s * sn)))
        };
        let mut ops = Vec::with_capacity(self.steps());
        for item in &self.items {
            match *item {
                Item::Walk {
                    steps,
                    end,
                    sign,
                    odd,
                    even,
                } => {
                    for j in 0..steps {
                        let (k, s, e) = if j % 2 == 0 {
                            (odd, sign, end)
                        } else {
                            (even, -sign, -end)
                        };
                        let (turn, rot) = signed(k, s);
                        ops.push(Op {
                            turn,
                            slope: s * sweeps.half() * z[k].cos(),
                            knob: Some(k),
                            kind: OpKind::Pivot { end: e },
                            rot,
                        });
                    }
                }
                Item::Tumbles { count, sense } => ops.push(Op {
                    turn: 0.0,
                    slope: 0.0,
                    knob: None,
                    kind: OpKind::Run { count, sense },
                    rot: [(1.0, 0.0); 4],
                }),
                Item::Turn { knob } => {
                    let (turn, rot) = signed(knob, 1.0);
                    ops.push(Op {
                        turn,
                        slope: 1.0,
                        knob: Some(knob),
                        kind: OpKind::Turn,
                        rot,
                    })
                }
            }
        }
        ops
    }

    /// (A, B) reached from frame heading `w0` with raw knob values `z`.
    pub fn reach(&self, w0: f64, z: &[f64], sweeps: &Sweeps) -> (Point, Point) {
        let (mut a, mut b, mut u) = (Point::zeros(), Point::zeros(), unit(w0));
        for op in self.ops(z, sweeps, false) {
            let next = turned(u, op.rot[3]);
            match op.kind {
                OpKind::Pivot { end } => a += 0.5 * end * (next - u),
                OpKind::Run { count, sense } => b += count as f64 * sense * u,
                OpKind::Turn => {}
            }
            u = next;
        }
        (a, b)
    }

    /// How much the shape breaks `room` at the ends of its primitives (the sum of the
    /// violations there): a cheap measure for ranking guesses, not a check.
    pub fn violation(&self, w0: f64, z: &[f64], sweeps: &Sweeps, room: &Room) -> f64 {
        if room.is_empty() {
            return 0.0;
        }
        let (mut a, mut b, mut u) = (Point::zeros(), Point::zeros(), unit(w0));
        let mut total = 0.0;
        for op in self.ops(z, sweeps, false) {
            let next = turned(u, op.rot[3]);
            match op.kind {
                OpKind::Pivot { end } => a += 0.5 * end * (next - u),
                OpKind::Run { count, sense } => b += count as f64 * sense * u,
                OpKind::Turn => continue,
            }
            u = next;
            room.violations(a, b, |_, v, _, _| total += v);
        }
        total
    }

    /// The residuals `(A - A*, B - B*)`, then one per constraint of `room` (the sum of its
    /// violations over the samples: zero where it holds), and their Jacobian by the raw knobs,
    /// in forward mode: the heading's, A's and B's derivatives are carried along the ops.
    fn residuals_and_jacobian(
        &self,
        w0: f64,
        z: &[f64],
        sweeps: &Sweeps,
        goal: (Point, Point),
        room: &Room,
    ) -> (DVector<f64>, DMatrix<f64>) {
        let n = self.knobs.len();
        let rows = 4 + room.constraints();
        let ops = self.ops(z, sweeps, !room.is_empty());
        let rad = std::f64::consts::PI / 180.0;
        let (mut a, mut b, mut u) = (Point::zeros(), Point::zeros(), unit(w0));
        let mut dw = vec![0.0; n];
        let mut da = vec![Point::zeros(); n];
        let mut db = vec![Point::zeros(); n];
        // Per constraint: summed violation and its gradient.
        let mut sq = vec![0.0; room.constraints()];
        let mut grad = DMatrix::<f64>::zeros(room.constraints(), n);
        let mut sample = |a: Point, b: Point, da: &[Point], db: &[Point]| {
            room.violations(a, b, |c, v, dir_a, dir_b| {
                sq[c] += v;
                for k in 0..n {
                    grad[(c, k)] += dir_a.dot(&da[k]) + dir_b.dot(&db[k]);
                }
            });
        };
        let (mut sa, mut sda) = (Point::zeros(), vec![Point::zeros(); n]);
        for op in &ops {
            match op.kind {
                OpKind::Pivot { end } => {
                    let (u0, du0) = (u, perp(u) * rad);
                    // Without a room only the step's end matters.
                    let from = if room.is_empty() {
                        SAMPLES.len() - 1
                    } else {
                        0
                    };
                    for (&f, &rot) in SAMPLES.iter().zip(&op.rot).skip(from) {
                        let uf = turned(u0, rot);
                        sa = a + 0.5 * end * (uf - u0);
                        let duf = perp(uf) * rad;
                        for k in 0..n {
                            let dth = if op.knob == Some(k) { op.slope } else { 0.0 };
                            sda[k] = da[k] + 0.5 * end * (duf * (dw[k] + f * dth) - du0 * dw[k]);
                        }
                        if !room.is_empty() {
                            sample(sa, b, &sda, &db);
                        }
                    }
                    a = sa;
                    da.copy_from_slice(&sda);
                }
                OpKind::Run { count, sense } => {
                    let (u0, du0) = (u, perp(u) * rad);
                    for j in (0..count).filter(|_| !room.is_empty()) {
                        for f in [0.5, 1.0] {
                            let along = sense * (j as f64 + f);
                            let sb = b + along * u0;
                            let sdb: Vec<Point> =
                                (0..n).map(|k| db[k] + along * du0 * dw[k]).collect();
                            if !room.is_empty() {
                                sample(a, sb, &da, &sdb);
                            }
                        }
                    }
                    let along = sense * count as f64;
                    b += along * u0;
                    for k in 0..n {
                        db[k] += along * du0 * dw[k];
                    }
                }
                OpKind::Turn => {}
            }
            u = turned(u, op.rot[3]);
            if let Some(k) = op.knob {
                dw[k] += op.slope;
            }
        }
        let mut r = DVector::zeros(rows);
        let mut jac = DMatrix::zeros(rows, n);
        let d = [
            a.x - goal.0.x,
            a.y - goal.0.y,
            b.x - goal.1.x,
            b.y - goal.1.y,
        ];
        for (i, v) in d.into_iter().enumerate() {
            r[i] = v;
        }
        for k in 0..n {
            jac[(0, k)] = da[k].x;
            jac[(1, k)] = da[k].y;
            jac[(2, k)] = db[k].x;
            jac[(3, k)] = db[k].y;
        }
        for c in 0..room.constraints() {
            r[4 + c] = sq[c];
            for k in 0..n {
                jac[(4 + c, k)] = grad[(c, k)];
            }
        }
        (r, jac)
    }

    /// Whether the shape with raw knobs `z` keeps every constraint of `room` at its samples.
    pub fn keeps(&self, w0: f64, z: &[f64], sweeps: &Sweeps, room: &Room) -> bool {
        if room.is_empty() {
            return true;
        }
        let goal = self.reach(w0, z, sweeps);
        let (r, _) = self.residuals_and_jacobian(w0, z, sweeps, goal, room);
        r.iter().skip(4).all(|&v| v == 0.0)
    }

    /// The knobs, from raw values `z0`, fitted so that the shape reaches `goal` = (A*, B*)
    /// from frame heading `w0`; `None` when the fit stops farther than `tol` from it.
    pub fn fit(
        &self,
        w0: f64,
        z0: Vec<f64>,
        sweeps: &Sweeps,
        goal: (Point, Point),
        room: &Room,
        tol: f64,
    ) -> Option<Vec<f64>> {
        if z0.is_empty() {
            let (a, b) = self.reach(w0, &z0, sweeps);
            let on = (a - goal.0).norm() + (b - goal.1).norm() <= tol;
            return (on && self.keeps(w0, &z0, sweeps, room)).then_some(z0);
        }
        // The target alone, briefly: a shape not near it by then is dropped (most shapes of a
        // length too short for the target end far from it). Then the target alone to the
        // tolerance and, where that breaks the room, the room too from there: the room's
        // residuals pull a fit from afar into minima off the target.
        let free = Room::default();
        let mut z = z0;
        let stages = [
            (&free, SCREEN_PATIENCE, SCREEN_MISS),
            (&free, FIT_PATIENCE, tol),
            (room, FIT_PATIENCE, tol),
        ];
        for (within, patience, within_miss) in stages {
            let problem = Fit::new(self, w0, sweeps, goal, within, z);
            let (done, _report) = LevenbergMarquardt::new()
                .with_patience(patience)
                .with_tol(1e-15)
                .minimize(problem);
            z = done.z.iter().copied().collect();
            let (a, b) = self.reach(w0, &z, sweeps);
            let miss = (a - goal.0).norm() + (b - goal.1).norm();
            if miss > within_miss || !z.iter().all(|v| v.is_finite()) {
                return None;
            }
            if miss > tol {
                continue;
            }
            if self.keeps(w0, &z, sweeps, room) {
                return Some(z);
            }
        }
        None
    }

    /// The schedule of this shape with raw knob values `z`, from real heading `heading_deg`
    /// (the frame heading at the start), each step lasting `step_s`.
    pub fn schedule(&self, z: &[f64], sweeps: &Sweeps, step_s: f64) -> Schedule {
        let mut out = Schedule::new();
        let mut flips = 0usize;
        let real = |geometric: f64, flips: usize| {
            if flips % 2 == 0 {
                geometric
            } else {
                -geometric
            }
        };
        for op in self.ops(z, sweeps, false) {
            match op.kind {
                OpKind::Pivot { end } => {
                    let end = if real(end, flips) > 0.0 {
                        PivotEnd::S
                    } else {
                        PivotEnd::N
                    };
                    out.push(Primitive::pivot(end, op.turn), step_s);
                }
                OpKind::Run { count, sense } => {
                    for _ in 0..count {
                        let sense = if real(sense, flips) > 0.0 {
                            TumbleSense::Forward
                        } else {
                            TumbleSense::Backward
                        };
                        out.push(Primitive::Tumble { sense }, step_s);
                        flips += 1;
                    }
                }
                OpKind::Turn => out.push(Primitive::Turn { angle_deg: op.turn }, step_s),
            }
        }
        out
    }
}

/// Where along a pivot step the room is checked (fractions of its sweep).
const SAMPLES: [f64; 4] = [0.25, 0.5, 0.75, 1.0];

/// What a schedule must keep, in (A, B): robot i is at `p_i + s_i A + t_i B`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Room {
    /// Pairs that must stay apart: `(p_i - p_j, s_i - s_j, t_i - t_j, least distance)`.
    pub pairs: Vec<(Point, f64, f64, f64)>,
    /// Robots that must stay in a box: `(p_i, s_i, t_i, least corner, most corner)`.
    pub robots: Vec<(Point, f64, f64, Point, Point)>,
}

impl Room {
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty() && self.robots.is_empty()
    }

    /// One per pair and one per robot and wall.
    fn constraints(&self) -> usize {
        self.pairs.len() + 4 * self.robots.len()
    }

    /// Calls `f(constraint, violation, dv/dA direction, dv/dB direction)` for every constraint
    /// violated at (A, B): the violation grows along those directions.
    fn violations(&self, a: Point, b: Point, mut f: impl FnMut(usize, f64, Point, Point)) {
        for (c, &(d0, ds, dt, r)) in self.pairs.iter().enumerate() {
            let rel = d0 + ds * a + dt * b;
            let dist = rel.norm();
            if dist < r {
                let away = if dist > 0.0 {
                    rel / dist
                } else {
                    Point::new(1.0, 0.0)
                };
                f(c, r - dist, -ds * away, -dt * away);
            }
        }
        let base = self.pairs.len();
        for (i, &(p0, s, t, lo, hi)) in self.robots.iter().enumerate() {
            let p = p0 + s * a + t * b;
            let c = base + 4 * i;
            let x = Point::new(1.0, 0.0);
            let y = Point::new(0.0, 1.0);
            if p.x > hi.x {
                f(c, p.x - hi.x, s * x, t * x);
            }
            if p.x < lo.x {
                f(c + 1, lo.x - p.x, -s * x, -t * x);
            }
            if p.y > hi.y {
                f(c + 2, p.y - hi.y, s * y, t * y);
            }
            if p.y < lo.y {
                f(c + 3, lo.y - p.y, -s * y, -t * y);
            }
        }
    }
}

/// Most evaluations of one fit, in multiples of the knobs plus one (the crate's patience).
const FIT_PATIENCE: usize = 12;

/// Patience of the first, brief fit of the target alone, and the largest distance from the
/// target (unit robot) at which a fit goes on after it.
const SCREEN_PATIENCE: usize = 3;
const SCREEN_MISS: f64 = 1e-2;

struct Fit<'a> {
    shape: &'a Shape,
    w0: f64,
    sweeps: &'a Sweeps,
    goal: (Point, Point),
    room: &'a Room,
    z: DVector<f64>,
    /// The residuals and Jacobian at `z`: one forward pass makes both.
    at_z: (DVector<f64>, DMatrix<f64>),
}

impl<'a> Fit<'a> {
    fn new(
        shape: &'a Shape,
        w0: f64,
        sweeps: &'a Sweeps,
        goal: (Point, Point),
        room: &'a Room,
        z: Vec<f64>,
    ) -> Self {
        let at_z = shape.residuals_and_jacobian(w0, &z, sweeps, goal, room);
        Fit {
            shape,
            w0,
            sweeps,
            goal,
            room,
            z: DVector::from_vec(z),
            at_z,
        }
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Fit<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, z: &DVector<f64>) {
        self.z.copy_from(z);
        self.at_z = self.shape.residuals_and_jacobian(
            self.w0,
            self.z.as_slice(),
            self.sweeps,
            self.goal,
            self.room,
        );
    }

    fn params(&self) -> DVector<f64> {
        self.z.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(self.at_z.0.clone())
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        Some(self.at_z.1.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::UnitState;

    fn sample_shape() -> (Shape, Vec<f64>) {
        let mut s = Shape::default();
        let (a, b, c, d, t) = (
            s.knob(Knob::Sweep),
            s.knob(Knob::Sweep),
            s.knob(Knob::Sweep),
            s.knob(Knob::Sweep),
            s.knob(Knob::Turn),
        );
        s.items = vec![
            Item::Walk {
                steps: 3,
                end: 1.0,
                sign: 1.0,
                odd: a,
                even: b,
            },
            Item::Tumbles {
                count: 2,
                sense: -1.0,
            },
            Item::Turn { knob: t },
            Item::Walk {
                steps: 4,
                end: -1.0,
                sign: -1.0,
                odd: c,
                even: d,
            },
            Item::Tumbles {
                count: 1,
                sense: 1.0,
            },
        ];
        (s, vec![0.3, -0.7, 1.1, 0.2, 37.0])
    }

    #[test]
    fn a_shapes_reach_is_what_the_simulator_makes_of_its_schedule() {
        let sweeps = Sweeps {
            min_deg: 5.0,
            max_deg: 45.0,
        };
        let (shape, z) = sample_shape();
        for w0 in [0.0, 33.0, -120.0] {
            let (a, b) = shape.reach(w0, &z, &sweeps);
            let end = UnitState::new(w0).after_schedule(&shape.schedule(&z, &sweeps, 0.5));
            assert!(
                (end.a - a).norm() < 1e-12 && (end.b - b).norm() < 1e-12,
                "{w0}"
            );
        }
    }

    #[test]
    fn the_jacobian_is_the_reachs_derivative() {
        let sweeps = Sweeps {
            min_deg: 5.0,
            max_deg: 45.0,
        };
        let (shape, z) = sample_shape();
        let goal = (Point::new(0.1, 0.2), Point::new(-1.0, 0.5));
        let (_, jac) = shape.residuals_and_jacobian(20.0, &z, &sweeps, goal, &Room::default());
        for k in 0..z.len() {
            let h = 1e-6;
            let (mut up, mut down) = (z.clone(), z.clone());
            up[k] += h;
            down[k] -= h;
            let (a1, b1) = shape.reach(20.0, &up, &sweeps);
            let (a0, b0) = shape.reach(20.0, &down, &sweeps);
            let num = [a1.x - a0.x, a1.y - a0.y, b1.x - b0.x, b1.y - b0.y].map(|d| d / (2.0 * h));
            for r in 0..4 {
                assert!(
                    (jac[(r, k)] - num[r]).abs() < 1e-6,
                    "knob {k} row {r}: {} vs {}",
                    jac[(r, k)],
                    num[r]
                );
            }
        }
    }

    #[test]
    fn the_rooms_jacobian_is_its_residuals_derivative() {
        let sweeps = Sweeps {
            min_deg: 5.0,
            max_deg: 45.0,
        };
        let (shape, z) = sample_shape();
        // A pair that comes too close and a robot that leaves its box somewhere on the way.
        let room = Room {
            pairs: vec![(Point::new(0.3, 0.1), 6.0, 2.0, 5.0)],
            robots: vec![(
                Point::new(0.0, 0.0),
                9.0,
                10.0,
                Point::new(-5.0, -5.0),
                Point::new(5.0, 5.0),
            )],
        };
        let goal = (Point::zeros(), Point::zeros());
        let (r, jac) = shape.residuals_and_jacobian(20.0, &z, &sweeps, goal, &room);
        assert!(r.iter().skip(4).any(|&v| v > 0.0), "{r}");
        for k in 0..z.len() {
            let h = 1e-7;
            let (mut up, mut down) = (z.clone(), z.clone());
            up[k] += h;
            down[k] -= h;
            let (r1, _) = shape.residuals_and_jacobian(20.0, &up, &sweeps, goal, &room);
            let (r0, _) = shape.residuals_and_jacobian(20.0, &down, &sweeps, goal, &room);
            for row in 0..r.len() {
                let num = (r1[row] - r0[row]) / (2.0 * h);
                assert!(
                    (jac[(row, k)] - num).abs() < 1e-4 * (1.0 + num.abs()),
                    "knob {k} row {row}: {} vs {num}",
                    jac[(row, k)]
                );
            }
        }
    }

    #[test]
    fn a_fit_lands_on_a_reachable_goal() {
        let sweeps = Sweeps {
            min_deg: 5.0,
            max_deg: 45.0,
        };
        let (shape, z) = sample_shape();
        let goal = shape.reach(10.0, &z, &sweeps);
        let start: Vec<f64> = z.iter().map(|v| v + 0.2).collect();
        let fitted = shape
            .fit(10.0, start, &sweeps, goal, &Room::default(), 1e-10)
            .expect("a fit");
        let (a, b) = shape.reach(10.0, &fitted, &sweeps);
        assert!((a - goal.0).norm() + (b - goal.1).norm() < 1e-10);
    }
}
