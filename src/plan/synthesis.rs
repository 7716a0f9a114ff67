//! From displacements in (A, B) space to whole steps with exact sweep angles.
//!
//! Every step of a pivot walk P(e, theta), P(e', -theta), ... moves a unit robot by the same
//! vector, of length sin(|theta|/2), at 90 + theta/2 degrees from the heading it starts at (S
//! first; other ends and signs mirror it). So `m` steps cover `m sin(theta/2)` exactly, and a
//! continuous sweep within [theta_min, theta_max] absorbs the rounding of `m`. Where no single
//! walk fits (short legs, or a fixed sweep), the leg is split over two headings: two walks of
//! lengths L1, L2 reach any |d| in [|L1 - L2|, L1 + L2]. Tumbles move exactly one unit each,
//! likewise split over two headings. Turns in place set headings; where they are forbidden, a
//! turn by delta is made of pivot steps P(S, a), P(N, b), P(S, a) with
//! b = 2 asin(sin(delta/2) / 2) and a = (delta - b) / 2, which leave every centre in place.

use super::instance::Instance;
use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::motion::{PivotEnd, Primitive, Schedule, TumbleSense};

/// Wrap an angle to (-180, 180].
pub fn wrap_deg(a: f64) -> f64 {
    let mut x = a % 360.0;
    if x <= -180.0 {
        x += 360.0;
    } else if x > 180.0 {
        x -= 360.0;
    }
    x
}

fn angle_of(v: Point) -> f64 {
    v.y.atan2(v.x).to_degrees()
}

/// Builds a schedule while tracking the heading and the unit displacements.
pub struct Builder<'a> {
    inst: &'a Instance,
    /// Robot separations and starts, to keep split apexes inside the workspace.
    seps: &'a [f64],
    tumbles: &'a [f64],
    starts: &'a [Point],
    margins: Vec<f64>,
    pub schedule: Schedule,
    pub heading: f64,
    pub a: Point,
    pub b: Point,
    dt: f64,
    /// Where each robot's centre must stay during the current leg (its free region, shrunk
    /// for the robot's footprint), if anywhere; `None` for a robot the region cannot hold.
    pub region: Option<Vec<Option<super::regions::Box2>>>,
    /// How a leg split over two directions picks its first run.
    pub split: SplitOrder,
}

/// Which of the ways to split a leg over two directions is tried first. The shape search
/// that shortens a schedule is greedy, so either can end shorter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SplitOrder {
    /// The mirror solutions in turn, the longer run first.
    Mirror,
    /// The first run that needs the least turn of the heading.
    LeastTurn,
}

/// Why a displacement could not be turned into steps.
#[derive(Debug, Clone, PartialEq)]
pub enum SynthesisError {
    /// The leg would take the plan past [`MAX_PLAN_STEPS`].
    TooManySteps(String),
    /// No sequence of primitives within the limits makes the motion.
    NoSequence(String),
    /// No split of a leg over two headings keeps every robot's centre its margin inside the
    /// open workspace and every pair apart (the pipeline re-plans with room for the splits).
    Strayed(String),
}

impl From<SynthesisError> for super::PlanError {
    fn from(e: SynthesisError) -> Self {
        match e {
            SynthesisError::TooManySteps(why) => super::PlanError::TooLarge(why),
            SynthesisError::NoSequence(why) => super::PlanError::Failed(why),
            SynthesisError::Strayed(why) => super::PlanError::Strayed(why),
        }
    }
}

const EPS: f64 = 1e-12;

/// Most primitives a synthesised plan may hold; a leg that would need more is refused before
/// any step is made.
pub const MAX_PLAN_STEPS: usize = 1_000_000;

impl<'a> Builder<'a> {
    pub fn new(
        inst: &'a Instance,
        seps: &'a [f64],
        tumbles: &'a [f64],
        starts: &'a [Point],
        margins: Vec<f64>,
    ) -> Self {
        Builder {
            inst,
            seps,
            tumbles,
            starts,
            margins,
            schedule: Schedule::new(),
            heading: inst.heading_deg,
            a: Point::zeros(),
            b: Point::zeros(),
            dt: 1.0 / inst.limits.step_rate_hz,
            region: None,
            split: SplitOrder::Mirror,
        }
    }

    fn sin_half(deg: f64) -> f64 {
        (deg / 2.0).to_radians().sin()
    }

    /// Turn the heading to `target` (mod 360).
    fn turn_to(&mut self, target: f64) -> Result<(), SynthesisError> {
        let delta = wrap_deg(target - self.heading);
        if delta.abs() < 1e-10 {
            return Ok(());
        }
        if self.inst.limits.turn_in_place {
            self.schedule
                .push(Primitive::Turn { angle_deg: delta }, self.dt);
            self.heading += delta;
            return Ok(());
        }
        let pieces = turn_gadget_pieces(delta, self.inst.limits.sweep_min_deg, self.inst.limits.sweep_max_deg)
            .ok_or_else(|| SynthesisError::NoSequence(format!("no pivot-step sequence turns the heading by {delta:.3} deg within the sweep limits")))?;
        for piece in pieces {
            let (a, b) = gadget_angles(piece);
            for (end, sweep) in [(PivotEnd::S, a), (PivotEnd::N, b), (PivotEnd::S, a)] {
                self.push_pivot(end, sweep);
            }
        }
        Ok(())
    }

    /// Refuse `more` primitives when they would take the plan past [`MAX_PLAN_STEPS`].
    fn room_for(&self, more: f64, what: &str) -> Result<(), SynthesisError> {
        if more.is_nan() || self.schedule.len() as f64 + more > MAX_PLAN_STEPS as f64 {
            return Err(SynthesisError::TooManySteps(format!(
                "{what} needs {more:.3e} steps, which would take the plan past {MAX_PLAN_STEPS} steps"
            )));
        }
        Ok(())
    }

    fn push_pivot(&mut self, end: PivotEnd, sweep: f64) {
        let p = Primitive::pivot(end, sweep);
        let (da, _, heading) = crate::sim::unit_motion(&p, self.heading, 1.0);
        self.a += da;
        self.heading = heading;
        self.schedule.push(p, self.dt);
    }

    /// The walk along `dir` with sweep `theta` that needs the least turn first: (first end,
    /// sweep sign, direction offset from the heading).
    fn walk_variant(&self, dir: Point, theta: f64) -> (PivotEnd, f64, f64) {
        let base = angle_of(dir);
        let variants = [
            (PivotEnd::S, 1.0, 90.0 + theta / 2.0),
            (PivotEnd::S, -1.0, -90.0 - theta / 2.0),
            (PivotEnd::N, 1.0, -90.0 + theta / 2.0),
            (PivotEnd::N, -1.0, 90.0 - theta / 2.0),
        ];
        variants
            .into_iter()
            .min_by(|x, y| {
                let tx = wrap_deg(base - x.2 - self.heading).abs();
                let ty = wrap_deg(base - y.2 - self.heading).abs();
                tx.total_cmp(&ty)
            })
            .expect("four variants")
    }

    /// How far (deg) the heading turns before a walk along `dir` with sweep `theta`.
    fn walk_turn(&self, dir: Point, theta: f64) -> f64 {
        let (_, _, offset) = self.walk_variant(dir, theta);
        wrap_deg(angle_of(dir) - offset - self.heading).abs()
    }

    /// A walk of `m` steps with sweep `theta` (> 0) moving along `dir` (unit vector).
    fn walk(&mut self, dir: Point, theta: f64, m: usize) -> Result<(), SynthesisError> {
        let base = angle_of(dir);
        let (end, sign, offset) = self.walk_variant(dir, theta);
        self.room_for(m as f64, "a pivot walk")?;
        self.turn_to(base - offset)?;
        let (mut e, mut sweep) = (end, sign * theta);
        for _ in 0..m {
            self.push_pivot(e, sweep);
            e = e.other();
            sweep = -sweep;
        }
        Ok(())
    }

    fn tumble_group(&mut self, dir: Point, m: usize) -> Result<(), SynthesisError> {
        self.room_for(m as f64, "a tumble run")?;
        let base = angle_of(dir);
        // Heading along dir: T(+1), T(-1), ...; heading against dir: T(-1), T(+1), ...
        let forward = wrap_deg(base - self.heading).abs() <= 90.0;
        self.turn_to(if forward { base } else { base + 180.0 })?;
        let mut sense = if forward {
            TumbleSense::Forward
        } else {
            TumbleSense::Backward
        };
        for _ in 0..m {
            let p = Primitive::Tumble { sense };
            let (_, db, heading) = crate::sim::unit_motion(&p, self.heading, 1.0);
            self.b += db;
            self.heading = heading;
            self.schedule.push(p, self.dt);
            sense = match sense {
                TumbleSense::Forward => TumbleSense::Backward,
                TumbleSense::Backward => TumbleSense::Forward,
            };
        }
        Ok(())
    }

    /// Whether a straight run from unit displacements `from` to `to` (each (A, B)) keeps every
    /// robot inside at its end and every pair of robots apart all along.
    fn run_ok(&self, from: (Point, Point), to: (Point, Point)) -> bool {
        if !self.inside(to.0, to.1) {
            return false;
        }
        let r = self.inst.limits.min_distance_mm;
        if r <= 0.0 {
            return true;
        }
        let at = |i: usize, (a, b): (Point, Point)| {
            self.starts[i] + self.seps[i] * a + self.tumbles[i] * b
        };
        let n = self.starts.len();
        (0..n).all(|i| {
            (i + 1..n).all(|j| {
                let (d0, d1) = (at(i, from) - at(j, from), at(i, to) - at(j, to));
                crate::geometry::point_segment_distance(Point::zeros(), d0, d1) >= r + 1e-6
            })
        })
    }

    /// Whether every robot at unit displacements (a, b) is inside the workspace (inside its
    /// box of the current leg's region, when the leg has one).
    pub(crate) fn inside(&self, a: Point, b: Point) -> bool {
        self.starts.iter().enumerate().all(|(i, p)| {
            let q = p + self.seps[i] * a + self.tumbles[i] * b;
            // A region lies inside the workspace.
            match &self.region {
                Some(r) => r[i].is_some_and(|b| b.contains(q, 1e-6)),
                None => self.inst.workspace.contains(q, self.margins[i] - 1e-6),
            }
        })
    }

    /// The two mirror pairs of directions (u1, u2) with L1 u1 + L2 u2 = d.
    fn split_options(d: Point, l1: f64, l2: f64) -> [(Point, Point); 2] {
        let len = d.norm();
        let base = angle_of(d);
        let cos = ((len * len + l1 * l1 - l2 * l2) / (2.0 * len * l1)).clamp(-1.0, 1.0);
        let gamma = cos.acos().to_degrees();
        [gamma, -gamma].map(|g| {
            let u1 = heading_vector(base + g);
            let rest = d - l1 * u1;
            (
                u1,
                if rest.norm() > EPS {
                    rest / rest.norm()
                } else {
                    u1
                },
            )
        })
    }

    /// Runs of `m1` moves along u1 and `m2` along u2 (each of length `unit`), alternating in
    /// chunks so the path strays little from the chord: the fewest chunks (fewest turns) whose
    /// corners all pass `ok`, trying both mirror solutions, each from either direction, in the
    /// order of `turn` (how far the heading must turn for a first run along a direction);
    /// `None` when none does.
    fn plan_split(
        d: Point,
        m1: usize,
        m2: usize,
        unit: f64,
        ok: impl Fn(Point, Point) -> bool,
        turn: Option<&dyn Fn(Point) -> f64>,
    ) -> Option<Vec<(Point, usize)>> {
        let mirrors = Self::split_options(d, m1 as f64 * unit, m2 as f64 * unit);
        let mut options: Vec<(Point, usize, Point, usize)> =
            mirrors.iter().map(|&(u1, u2)| (u1, m1, u2, m2)).collect();
        if let Some(turn) = turn {
            options.extend(mirrors.iter().map(|&(u1, u2)| (u2, m2, u1, m1)));
            options.sort_by(|a, b| turn(a.0).total_cmp(&turn(b.0)));
        }
        for chunk in (1..=m1.max(1)).rev() {
            for &(u1, m1, u2, m2) in &options {
                let mut runs = Vec::new();
                let (mut left1, mut left2) = (m1, m2);
                while left1 + left2 > 0 {
                    let c1 = chunk.min(left1);
                    if c1 > 0 {
                        runs.push((u1, c1));
                        left1 -= c1;
                    }
                    let c2 = chunk.min(left2);
                    if c2 > 0 {
                        runs.push((u2, c2));
                        left2 -= c2;
                    }
                }
                let mut at = Point::zeros();
                let corners_ok = runs.iter().all(|&(u, c)| {
                    let from = at;
                    at += u * (c as f64 * unit);
                    ok(from, at)
                });
                if corners_ok {
                    return Some(runs);
                }
            }
        }
        None
    }

    /// Every split of a leg of `len` units (`what`) failed [`Self::run_ok`]: inside a leg's
    /// free region (boxes that understate the free space), the first split of `m1` and `m2`
    /// moves of `unit`, for verification to judge; in the open workspace an error. There the
    /// check keeps each centre its margin (the footprint's half-diagonal and a walk's zigzag)
    /// from the walls, so it refuses what verification would, and some plans a footprint
    /// along the wall would pass.
    fn fallback_split(
        &self,
        d: Point,
        (m1, m2): (usize, usize),
        unit: f64,
        what: &str,
        steps: String,
    ) -> Result<Vec<(Point, usize)>, SynthesisError> {
        if self.region.is_some() {
            let (u1, u2) = Self::split_options(d, m1 as f64 * unit, m2 as f64 * unit)[0];
            return Ok(vec![(u1, m1), (u2, m2)]);
        }
        let len = d.norm();
        let d = self.inst.limits.min_distance_mm;
        let apart = if d > 0.0 {
            format!(" and every pair {d} mm apart")
        } else {
            String::new()
        };
        Err(SynthesisError::Strayed(format!(
            "no split of a {what} of {len:.3} units over {steps} keeps every robot inside the workspace{apart}"
        )))
    }

    /// Pivot walk(s) adding `d` to A exactly; a `skippable` leg shorter than 1e-6 is left to a
    /// later leg.
    pub fn pivot_leg(&mut self, d: Point, skippable: bool) -> Result<(), SynthesisError> {
        let len = d.norm();
        if len < 1e-13 || (skippable && len < 1e-6) {
            return Ok(());
        }
        let lim = self.inst.limits;
        let (smin, smax) = (
            Self::sin_half(lim.sweep_min_deg),
            Self::sin_half(lim.sweep_max_deg),
        );
        self.room_for((len / smax).ceil(), "a pivot leg")?;
        let m = ((len / smax) - 1e-9).ceil().max(1.0) as usize;
        let c = len / m as f64;
        if c >= smin - 1e-15 {
            let theta = 2.0 * c.min(1.0).asin().to_degrees();
            return self.walk(
                d / len,
                theta.clamp(lim.sweep_min_deg, lim.sweep_max_deg),
                m,
            );
        }
        // Two headings, the same sweep; M steps in all.
        let mut total = m.max(2);
        let mut c = (len / total as f64).max(smin);
        if total % 2 == 1 && c > len {
            total += 1;
            c = (len / total as f64).max(smin);
        }
        let (m1, m2) = (total.div_ceil(2), total / 2);
        let theta = 2.0 * c.min(1.0).asin().to_degrees();
        let (a0, b0) = (self.a, self.b);
        let walk_turn = |u: Point| self.walk_turn(u, theta);
        let runs = Self::plan_split(
            d,
            m1,
            m2,
            c,
            |from, to| self.run_ok((a0 + from, b0), (a0 + to, b0)),
            (self.split == SplitOrder::LeastTurn).then_some(&walk_turn as &dyn Fn(Point) -> f64),
        )
        .map_or_else(
            || self.fallback_split(d, (m1, m2), c, "pivot leg", format!("{total} pivot steps")),
            Ok,
        )?;
        for (u, k) in runs {
            self.walk(u, theta, k)?;
        }
        Ok(())
    }

    /// Tumbles adding `d` to B exactly. A `skippable` leg shorter than 1e-6 (solver noise) is
    /// left to a later leg. Where splitting over two headings would leave the leg's region and a
    /// later tumble leg can `carry` the rest, whole tumbles go straight along `d` instead.
    pub fn tumble_leg(
        &mut self,
        d: Point,
        skippable: bool,
        carry: bool,
    ) -> Result<(), SynthesisError> {
        let len = d.norm();
        if len < 1e-13 || (skippable && len < 1e-6) {
            return Ok(());
        }
        self.room_for(len.ceil() + 1.0, "a tumble leg")?;
        let whole = len.round();
        if whole >= 1.0 && (len - whole).abs() < 1e-9 {
            return self.tumble_group(d / len, whole as usize);
        }
        let least = (len.ceil() as usize).max(2);
        let (a0, b0) = (self.a, self.b);
        let tumble_turn = |u: Point| {
            let off = wrap_deg(angle_of(u) - self.heading).abs();
            off.min(180.0 - off)
        };
        // The fewest tumbles whose split keeps the robots inside and apart, or a few more
        // where the instance allows.
        let split = (least..=least + self.inst.extra_split_tumbles).find_map(|total| {
            Self::plan_split(
                d,
                total.div_ceil(2),
                total / 2,
                1.0,
                |from, to| self.run_ok((a0, b0 + from), (a0, b0 + to)),
                (self.split == SplitOrder::LeastTurn)
                    .then_some(&tumble_turn as &dyn Fn(Point) -> f64),
            )
        });
        let runs = match split {
            Some(runs) => runs,
            // Overshoot when the region allows: through a channel that takes the robots deeper
            // into the region beyond, away from the obstacles' edges.
            None if carry && len >= 0.5 => {
                let over = len.ceil();
                let k = if self.inside(a0, b0 + d / len * over) {
                    over
                } else {
                    len.floor().max(1.0)
                };
                vec![(d / len, k as usize)]
            }
            None => {
                let most = least + self.inst.extra_split_tumbles;
                let halves = (least.div_ceil(2), least / 2);
                let steps = format!("{least} to {most} tumbles");
                self.fallback_split(d, halves, 1.0, "tumble leg", steps)?
            }
        };
        for (u, k) in runs {
            self.tumble_group(u, k)?;
        }
        Ok(())
    }
}

/// Sweeps (a, b) of the in-place turn P(S, a), P(N, b), P(S, a) by `delta` degrees.
pub fn gadget_angles(delta: f64) -> (f64, f64) {
    let b = 2.0 * ((delta / 2.0).to_radians().sin() / 2.0).asin().to_degrees();
    ((delta - b) / 2.0, b)
}

fn gadget_ok(delta: f64, lo: f64, hi: f64) -> bool {
    let (a, b) = gadget_angles(delta);
    let ok = |x: f64| x.abs() >= lo - 1e-9 && x.abs() <= hi + 1e-9;
    ok(a) && ok(b)
}

/// Most equal gadget turns a turn is split into.
const MAX_EQUAL_GADGETS: usize = 8;
/// Grid (deg) on which the first of two unequal gadget turns is searched.
const GADGET_GRID_DEG: f64 = 0.5;

/// Split a turn into gadget turns whose sweeps all lie in [lo, hi]; `None` when none is found.
pub fn turn_gadget_pieces(delta: f64, lo: f64, hi: f64) -> Option<Vec<f64>> {
    for q in 1..=MAX_EQUAL_GADGETS {
        let piece = delta / q as f64;
        if gadget_ok(piece, lo, hi) {
            return Some(vec![piece; q]);
        }
    }
    // Two unequal pieces, possibly of opposite signs.
    let steps = (360.0 / GADGET_GRID_DEG) as usize;
    for k in 1..=steps {
        let x = -180.0 + GADGET_GRID_DEG * k as f64;
        if gadget_ok(x, lo, hi) && gadget_ok(delta - x, lo, hi) {
            return Some(vec![x, delta - x]);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn instance() -> Instance {
        let toml = r#"
format = 1
[swarm]
design = "secondary"
[[swarm.robot]]
name = "small"
pivot_separation_mm = 3
start_mm = [0, 0]
[[swarm.robot]]
name = "large"
pivot_separation_mm = 9
start_mm = [20, 0]
[targets]
points_mm = [[0, 10], [20, 10]]
"#;
        let path = std::path::Path::new("split.toml");
        Instance::new(&crate::input::parse_problem(path, toml).unwrap())
    }

    #[test]
    fn a_split_tumble_leg_that_leaves_the_workspace_is_refused_not_handed_on() {
        // A tumble leg of 1.2 units along x: two tumbles of 10 mm, 53 degrees to either side,
        // stray 8 mm across it. With robots 2 mm from the top and the bottom wall, neither
        // side has the room.
        let inst = instance();
        let (seps, tumbles) = ([3.0, 9.0], [10.0, 10.0]);
        let margins = vec![1.5; 2];
        let d = Point::new(1.2, 0.0);
        let near_walls = [Point::new(-20.0, 56.5), Point::new(0.0, -56.5)];
        let mut b = Builder::new(&inst, &seps, &tumbles, &near_walls, margins.clone());
        match b.tumble_leg(d, false, false) {
            Err(SynthesisError::Strayed(why)) => assert!(why.contains("1.200 units"), "{why}"),
            other => panic!("expected a refusal, got {other:?}"),
        }
        // With room on one side the split is made, and it reaches d exactly.
        let roomy = [Point::new(-20.0, 40.0), Point::new(0.0, -56.5)];
        let mut b = Builder::new(&inst, &seps, &tumbles, &roomy, margins);
        b.tumble_leg(d, false, false).unwrap();
        assert!((b.b - d).norm() < 1e-9);
        assert_eq!(b.schedule.counts().1, 2);
    }
}
