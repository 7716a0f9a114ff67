//! The continuous part, for fixed discrete choices: the swarm's legs in (A, B) space, the
//! pattern's pose and designed starts, as one second-order cone program solved by Clarabel.
//!
//! The motion is a fixed sequence of legs: tumble, walk, tumble, walk, tumble (each may be
//! empty), so tumbling can make room for a pivot walk and a long walk can be split around a
//! tumble. Robot i (vertex k) ends at `p_i + s_i A + t_i B = c + M(m) v_k + e_i`, with A and B
//! the sums of the walk and tumble legs. Time is bounded below by `w_A sum |A_l| + sum |B_l|`
//! steps (each pivot step moves a unit robot at most sin(theta_max / 2), each tumble exactly
//! 1). Every station between legs keeps the robots inside the workspace. Non-convex
//! constraints (pairwise distances at the stations, a lower bound on the scale under free
//! rotation) are linearised at the previous solution and re-solved, a few rounds.

use super::choices::Choice;
use super::instance::Instance;
use super::pose::{min_radius, pose_bounds, start_in_region, EXACT_ERROR_SQ};
use super::regions::Axis;
use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::problem::StartRegion;
use crate::robot::Robot;
use crate::solver::{Linear, Program, SolveStatus};

/// One leg of the motion: a pivot walk adding `d` to A, or tumbles adding `d` to B.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    pub walk: bool,
    pub d: Point,
}

/// The legs' kinds, in order: tumble, walk, tumble, walk, tumble.
pub const LEG_KINDS: [bool; 5] = [false, true, false, true, false];
/// Relative surcharge on the optional legs (all but the main walk and the last tumble), so they
/// are used only where they help.
const OPTIONAL_LEG: [f64; 5] = [1e-3, 0.0, 1e-3, 2e-3, 0.0];
/// The largest of [`OPTIONAL_LEG`]: a solution's time is within this relative margin of its
/// objective.
pub const OPTIONAL_SURCHARGE: f64 = {
    let mut max = 0.0;
    let mut k = 0;
    while k < OPTIONAL_LEG.len() {
        if OPTIONAL_LEG[k] > max {
            max = OPTIONAL_LEG[k];
        }
        k += 1;
    }
    max
};

/// Whether a time solve's first round is a relaxation of its later ones (no least radius of a
/// free rotation to linearise, whose tangent may move between rounds): then it bounds the
/// solve's time from below.
pub fn first_round_relaxes(inst: &Instance) -> bool {
    inst.rotation_deg.is_fixed() || min_radius(inst) <= 0.0
}

/// A solved continuous part.
#[derive(Debug, Clone)]
pub struct Continuous {
    pub legs: Vec<Leg>,
    pub starts: Vec<Point>,
    /// Final target per slot.
    pub targets: Vec<Point>,
    /// Planned final error per slot (`e_i`), mm.
    pub errors: Vec<Point>,
    /// Lower bound on steps: `w_A sum |A_l| + sum |B_l|`.
    pub time_steps: f64,
    /// Sum of squared planned errors, mm^2.
    pub error_sq: f64,
    /// Whether no non-convex constraint had to be linearised (the solution is then optimal
    /// for this choice).
    pub convex: bool,
}

impl Continuous {
    /// Total pivot displacement A.
    pub fn a(&self) -> Point {
        self.legs.iter().filter(|l| l.walk).map(|l| l.d).sum()
    }

    /// Total tumble displacement B.
    pub fn b(&self) -> Point {
        self.legs.iter().filter(|l| !l.walk).map(|l| l.d).sum()
    }

    /// Final position minus target, per robot.
    pub fn residuals(&self, robots: &[Robot]) -> Vec<Point> {
        let finals = self.station(robots, self.legs.len());
        finals
            .iter()
            .zip(&self.targets)
            .map(|(f, q)| f - q)
            .collect()
    }

    /// Robot positions after the first `k` legs.
    pub fn station(&self, robots: &[Robot], k: usize) -> Vec<Point> {
        robots
            .iter()
            .zip(&self.starts)
            .map(|(r, p)| {
                self.legs[..k].iter().fold(*p, |q, l| {
                    q + if l.walk {
                        r.primary_separation()
                    } else {
                        r.tumble_length
                    } * l.d
                })
            })
            .collect()
    }
}

/// Why a continuous solve found nothing.
#[derive(Debug, Clone, PartialEq)]
pub enum ContinuousFailure {
    /// The convex program is infeasible: a proof, naming the constraints.
    Infeasible(String),
    /// Nothing found, with no proof that nothing exists: solver trouble, or linearised
    /// distance cuts (a heuristic side for each pair) that together admit nothing.
    Unproven(String),
}

/// Rounds of linearised distance cuts (solve, cut the pairs that came too close, solve again).
const MAX_CUT_ROUNDS: usize = 10;
/// Turns (deg) tried for new cuts when the cuts at the pairs' current directions make the
/// program infeasible.
const CUT_TURNS_DEG: [f64; 8] = [60.0, -60.0, 90.0, -90.0, 120.0, -120.0, 30.0, -30.0];
/// Whether `a` is a better solution than `b`: less error (beyond solver noise), else as little
/// error in less time.
pub fn better(a: &Continuous, b: &Continuous) -> bool {
    let tol = EXACT_ERROR_SQ + 1e-6 * b.error_sq;
    a.error_sq < b.error_sq - tol
        || (a.error_sq <= b.error_sq + tol && a.time_steps < b.time_steps - 1e-9)
}

struct Vars {
    /// Per leg: index of its 2-vector and of its norm bound.
    legs: Vec<(usize, usize)>,
    c: usize,
    m: usize,
    p: usize,
    e: usize,
}

/// A pairwise distance constraint linearised as `normal . (x_i - x_j) >= clearance` at the
/// station after `station` legs.
#[derive(Debug, Clone, Copy)]
struct Cut {
    i: usize,
    j: usize,
    station: usize,
    normal: Point,
}

/// The linearisations in force, carried from the error stage to the time stage.
#[derive(Debug, Clone, Default)]
pub struct Linearisation {
    cuts: Vec<Cut>,
    scale_dir: Option<Point>,
    /// Where the pose's least radius is linearised when the solve put the pose at the centre,
    /// where every direction is a tangent (default: the middle of the rotation range).
    fallback_dir: Option<Point>,
    /// Whether that fallback was taken.
    fell_back: bool,
}

impl Linearisation {
    /// `self` with the starts of the pairs `(i, j)` kept apart along the unit directions
    /// given (of `p_i - p_j`).
    pub fn with_starts_apart(&self, sides: &[(usize, usize, Point)]) -> Linearisation {
        let mut out = self.clone();
        for &(i, j, normal) in sides {
            if !out.cuts.iter().any(|c| (c.i, c.j, c.station) == (i, j, 0)) {
                out.cuts.push(Cut {
                    i,
                    j,
                    station: 0,
                    normal,
                });
            }
        }
        out
    }

    /// Whether nothing non-convex was linearised: the solve it came from is a true optimum.
    pub fn is_convex(&self) -> bool {
        self.cuts.is_empty() && self.scale_dir.is_none()
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Stage {
    /// Minimise squared error.
    Error,
    /// Minimise time with squared error at most the bound.
    Time { error_sq: f64 },
}

fn lin(terms: &[(usize, f64)]) -> Linear {
    terms.to_vec()
}

/// Where tumbling may happen under a final place, whose centre range bounds the pattern where
/// pivot walking forms it: after the last walk that moves, before the last tumble leg.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Carry {
    /// Any tumble leg; the centre range is imposed before the last tumble leg.
    Free,
    /// No tumble leg between the walks: the pattern stands after the last walk.
    NotBetweenWalks,
    /// Tumbling only after the walks (the pattern also stands at the starts when no walk
    /// moves).
    AfterWalks,
}

/// How far designed starts keep from the walls.
#[derive(Debug, Clone, Copy, PartialEq)]
enum StartRoom {
    /// Every station's margin (reach plus zigzag), whatever the first primitive.
    Reach,
    /// The plan starts with a pivot walk from the initial heading, which lies along the
    /// other axis: on this axis (0: x, 1: y) the starts keep only the room of a pivot step
    /// ([`Instance::pivot_step_room`]); the first tumble leg is empty.
    WalkFirst { axis: usize },
}

struct Model<'a> {
    inst: &'a Instance,
    choice: &'a Choice,
    room: StartRoom,
    /// With a final place: which tumble legs before the last may carry the robots (see
    /// [`Carry`]).
    carry: Carry,
    /// Legs held to a rule: (leg, rule).
    fixed_legs: &'a [(usize, LegRule)],
}

/// What a leg of a whole-step variant must be.
#[derive(Debug, Clone, Copy, PartialEq)]
enum LegRule {
    /// Exactly this displacement.
    Fixed(Point),
    /// Any non-negative multiple of this unit vector.
    Along(Point),
}

impl Model<'_> {
    fn leg_scale(robot: &Robot, walk: bool) -> f64 {
        if walk {
            robot.primary_separation()
        } else {
            robot.tumble_length
        }
    }

    fn build(&self, stage: Stage, lin_state: &Linearisation) -> (Program, Vars) {
        let inst = self.inst;
        let n = inst.n();
        let mut prog = Program::new();
        let legs: Vec<(usize, usize)> = LEG_KINDS
            .iter()
            .map(|_| (prog.add_vars(2), prog.add_vars(1)))
            .collect();
        let v = Vars {
            legs,
            c: prog.add_vars(2),
            m: prog.add_vars(2),
            p: prog.add_vars(2 * n),
            e: prog.add_vars(2 * n),
        };
        let w_a = inst.pivot_cost();
        for &(k, rule) in self.fixed_legs {
            let (leg, _) = v.legs[k];
            match rule {
                LegRule::Fixed(d) => {
                    prog.eq(lin(&[(leg, 1.0)]), d.x);
                    prog.eq(lin(&[(leg + 1, 1.0)]), d.y);
                }
                LegRule::Along(u) => {
                    prog.eq(lin(&[(leg, -u.y), (leg + 1, u.x)]), 0.0);
                    prog.ge(lin(&[(leg, u.x), (leg + 1, u.y)]), 0.0);
                }
            }
        }
        // A passage takes tumbling along its axis only.
        for (k, region) in self.choice.leg_regions.iter().flatten().enumerate() {
            let (d, _) = v.legs[k];
            match (region.passage, LEG_KINDS[k]) {
                (None, _) => {}
                (Some(_), true) => {
                    prog.eq(lin(&[(d, 1.0)]), 0.0);
                    prog.eq(lin(&[(d + 1, 1.0)]), 0.0);
                }
                (Some(Axis::X), false) => prog.eq(lin(&[(d + 1, 1.0)]), 0.0),
                (Some(Axis::Y), false) => prog.eq(lin(&[(d, 1.0)]), 0.0),
            }
        }
        for (k, &(d, t)) in v.legs.iter().enumerate() {
            prog.norm_le(
                (lin(&[(t, 1.0)]), 0.0),
                vec![(lin(&[(d, 1.0)]), 0.0), (lin(&[(d + 1, 1.0)]), 0.0)],
            );
            let w = if LEG_KINDS[k] { w_a } else { 1.0 } * (1.0 + OPTIONAL_LEG[k]);
            match stage {
                // A tiny time term picks the fastest among equally good poses.
                Stage::Error => prog.cost(t, 1e-6 * w),
                Stage::Time { .. } => prog.cost(t, w),
            }
        }
        match stage {
            Stage::Error => (0..2 * n).for_each(|k| prog.square_cost(v.e + k, 1.0)),
            Stage::Time { error_sq } if error_sq <= EXACT_ERROR_SQ => {
                (0..2 * n).for_each(|k| prog.eq(lin(&[(v.e + k, 1.0)]), 0.0));
            }
            Stage::Time { error_sq } => {
                let parts = (0..2 * n).map(|k| (lin(&[(v.e + k, 1.0)]), 0.0)).collect();
                prog.norm_le((Vec::new(), error_sq.sqrt() * (1.0 + 1e-6) + 1e-6), parts);
            }
        }
        if let StartRoom::WalkFirst { .. } = self.room {
            let (first, _) = v.legs[0];
            prog.eq(lin(&[(first, 1.0)]), 0.0);
            prog.eq(lin(&[(first + 1, 1.0)]), 0.0);
        }
        for (i, robot) in self.choice.robots.iter().enumerate() {
            let vk = inst.vertices[self.choice.vertex_of[i]];
            let mar = inst.margin(robot);
            let (lo, hi) = self.box_margin(mar);
            // A designed start's box; with a walk first, wider across the initial heading.
            let (start_lo, start_hi) = match (self.room, inst.slots[i].start) {
                (StartRoom::WalkFirst { axis }, None) => {
                    let (mut l, mut h) = (lo, hi);
                    let (wl, wh) = self.box_margin(Instance::pivot_step_room(robot).min(mar));
                    (l[axis], h[axis]) = (wl[axis], wh[axis]);
                    (l, h)
                }
                _ => (lo, hi),
            };
            for axis in 0..2 {
                let p = v.p + 2 * i + axis;
                // Station k: p + sum of the first k legs, scaled for this robot.
                let mut station = lin(&[(p, 1.0)]);
                let mut stations = vec![station.clone()];
                for (k, &(d, _)) in v.legs.iter().enumerate() {
                    station.push((d + axis, Self::leg_scale(robot, LEG_KINDS[k])));
                    // The first leg is empty with a walk first: its end is the start.
                    let (l, h) = if k == 0 {
                        (start_lo[axis], start_hi[axis])
                    } else {
                        (lo[axis], hi[axis])
                    };
                    prog.bound_expr(station.clone(), l, h);
                    stations.push(station.clone());
                }
                // Room for a split tumble leg's zigzag, when asked for.
                if inst.tumble_room > 0.0 {
                    let (lo2, hi2) = self.box_margin(mar + inst.tumble_room * robot.tumble_length);
                    let (l, h) = if axis == 0 {
                        (lo2.x, hi2.x)
                    } else {
                        (lo2.y, hi2.y)
                    };
                    // A given start stays where it is: room only from the next station on;
                    // with a walk first, the first tumble leg is empty.
                    let first = match self.room {
                        StartRoom::WalkFirst { .. } => 2,
                        StartRoom::Reach => usize::from(inst.slots[i].start.is_some()),
                    };
                    for k in (0..LEG_KINDS.len()).filter(|&k| !LEG_KINDS[k]) {
                        for at in [k, k + 1].into_iter().filter(|&at| at >= first) {
                            prog.bound_expr(stations[at].clone(), l, h);
                        }
                    }
                }
                // Each leg's end stations inside its free region.
                if let Some(regions) = &self.choice.leg_regions {
                    for (k, r) in regions.iter().enumerate() {
                        let (l, h) = match r.centre_box(robot.footprint, mar) {
                            Some(s) if axis == 0 => (s.min.x, s.max.x),
                            Some(s) => (s.min.y, s.max.y),
                            // Too narrow for this robot: an empty interval, so infeasible.
                            None => (1.0, 0.0),
                        };
                        prog.bound_expr(stations[k].clone(), l, h);
                        prog.bound_expr(stations[k + 1].clone(), l, h);
                    }
                }
                // The last station is the pattern plus error.
                let mut fin = station;
                fin.extend([(v.c + axis, -1.0), (v.e + 2 * i + axis, -1.0)]);
                if axis == 0 {
                    fin.extend([(v.m, -vk.x), (v.m + 1, vk.y)]);
                } else {
                    fin.extend([(v.m, -vk.y), (v.m + 1, -vk.x)]);
                }
                prog.eq(fin, 0.0);
            }
            let (px, py) = (v.p + 2 * i, v.p + 2 * i + 1);
            match (inst.slots[i].start, inst.start_region) {
                (Some(p0), _) => {
                    prog.eq(lin(&[(px, 1.0)]), p0.x);
                    prog.eq(lin(&[(py, 1.0)]), p0.y);
                }
                (None, Some(region)) => {
                    start_in_region(&mut prog, region, px, py, start_lo, start_hi)
                }
                (None, None) => {}
            }
        }
        // Pose: centre and similarity.
        prog.bound(v.c, inst.centre.x.min, inst.centre.x.max);
        prog.bound(v.c + 1, inst.centre.y.min, inst.centre.y.max);
        if let Some(fc) = inst.formation_centre {
            // Pivot walking forms the pattern and tumbling carries it: the pattern's centre
            // before the last tumble leg within the box, and (as `carry` asks) no tumble leg
            // between or before the walks.
            let zero: &[usize] = match (self.carry, self.room) {
                (Carry::Free, _) => &[],
                // A walk first has the first leg empty already.
                (Carry::NotBetweenWalks, _) | (Carry::AfterWalks, StartRoom::WalkFirst { .. }) => {
                    &[2]
                }
                (Carry::AfterWalks, StartRoom::Reach) => &[0, 2],
            };
            for &k in zero {
                let (leg, _) = v.legs[k];
                prog.eq(lin(&[(leg, 1.0)]), 0.0);
                prog.eq(lin(&[(leg + 1, 1.0)]), 0.0);
            }
            let t = self
                .choice
                .robots
                .iter()
                .map(|r| r.tumble_length)
                .sum::<f64>()
                / n as f64;
            let (last, _) = v.legs[LEG_KINDS.len() - 1];
            prog.bound_expr(lin(&[(v.c, 1.0), (last, -t)]), fc.x.min, fc.x.max);
            prog.bound_expr(lin(&[(v.c + 1, 1.0), (last + 1, -t)]), fc.y.min, fc.y.max);
        }
        let r_min = self.min_radius();
        pose_bounds(inst, &mut prog, v.m);
        if let Some(dir) = lin_state
            .scale_dir
            .filter(|_| !inst.rotation_deg.is_fixed())
        {
            prog.ge(lin(&[(v.m, dir.x), (v.m + 1, dir.y)]), r_min);
        }
        // Linearised pairwise distances.
        for cut in &lin_state.cuts {
            let (ri, rj) = (&self.choice.robots[cut.i], &self.choice.robots[cut.j]);
            let mut e = lin(&[
                (v.p + 2 * cut.i, cut.normal.x),
                (v.p + 2 * cut.i + 1, cut.normal.y),
                (v.p + 2 * cut.j, -cut.normal.x),
                (v.p + 2 * cut.j + 1, -cut.normal.y),
            ]);
            for (k, &(d, _)) in v.legs.iter().enumerate().take(cut.station) {
                let diff = Self::leg_scale(ri, LEG_KINDS[k]) - Self::leg_scale(rj, LEG_KINDS[k]);
                e.push((d, diff * cut.normal.x));
                e.push((d + 1, diff * cut.normal.y));
            }
            let ds = ri.primary_separation() - rj.primary_separation();
            prog.ge(e, self.clearance(ds));
        }
        (prog, v)
    }

    /// Centre distance a pair with separation difference `ds` must keep at the stations: the
    /// minimum distance plus what the pivot walk's zigzag adds to their relative motion.
    fn clearance(&self, ds: f64) -> f64 {
        self.inst.limits.min_distance_mm + ds.abs() * self.inst.zigzag() + 1e-5
    }

    /// Workspace box shrunk by `margin`.
    fn box_margin(&self, margin: f64) -> (Point, Point) {
        let ws = self.inst.workspace;
        let h = Point::new(ws.width / 2.0 - margin, ws.height / 2.0 - margin);
        (-h, h)
    }

    /// Smallest scale: the problem's, and enough for the minimum distance between vertices.
    fn min_radius(&self) -> f64 {
        min_radius(self.inst)
    }

    fn extract(&self, x: &[f64], v: &Vars) -> Continuous {
        let n = self.inst.n();
        let pt = |k: usize| Point::new(x[k], x[k + 1]);
        let (c, m) = self.inst.snap(pt(v.c), pt(v.m));
        let legs: Vec<Leg> = v
            .legs
            .iter()
            .zip(LEG_KINDS)
            .map(|(&(d, _), walk)| Leg { walk, d: pt(d) })
            .collect();
        let targets: Vec<Point> = (0..n)
            .map(|i| self.inst.target(self.choice.vertex_of[i], c, m))
            .collect();
        let starts: Vec<Point> = (0..n)
            .map(|i| self.inst.slots[i].start.unwrap_or_else(|| pt(v.p + 2 * i)))
            .collect();
        let w_a = self.inst.pivot_cost();
        let time_steps = legs
            .iter()
            .map(|l| if l.walk { w_a } else { 1.0 } * l.d.norm())
            .sum();
        let mut out = Continuous {
            legs,
            starts,
            targets,
            errors: Vec::new(),
            time_steps,
            error_sq: 0.0,
            convex: true,
        };
        let finals = out.station(&self.choice.robots, LEG_KINDS.len());
        out.errors = finals
            .iter()
            .zip(&out.targets)
            .map(|(f, q)| f - q)
            .collect();
        out.error_sq = out.errors.iter().map(|e| e.norm_squared()).sum();
        out
    }

    /// Pairwise distance violations at the stations before the last (the last is the pattern).
    fn violations(&self, sol: &Continuous, cuts: &[Cut]) -> Vec<Cut> {
        let mut out = Vec::new();
        if self.inst.limits.min_distance_mm <= 0.0 {
            return out;
        }
        let robots = &self.choice.robots;
        for k in 0..LEG_KINDS.len() {
            let pos = sol.station(robots, k);
            for i in 0..pos.len() {
                for j in i + 1..pos.len() {
                    let d = pos[i] - pos[j];
                    let ds = robots[i].primary_separation() - robots[j].primary_separation();
                    if d.norm() >= self.clearance(ds) - 1e-7
                        || cuts.iter().any(|c| c.i == i && c.j == j && c.station == k)
                    {
                        continue;
                    }
                    // A given start pair cannot move apart at station 0.
                    if k == 0
                        && self.inst.slots[i].start.is_some()
                        && self.inst.slots[j].start.is_some()
                    {
                        continue;
                    }
                    let normal = if d.norm() > 1e-9 {
                        d / d.norm()
                    } else {
                        let f = sol.targets[i] - sol.targets[j];
                        if f.norm() > 1e-9 {
                            f / f.norm()
                        } else {
                            Point::new(1.0, 0.0)
                        }
                    };
                    out.push(Cut {
                        i,
                        j,
                        station: k,
                        normal,
                    });
                }
            }
        }
        out
    }

    fn solve_stage(
        &self,
        stage: Stage,
        state: Linearisation,
    ) -> Result<(Continuous, Linearisation), ContinuousFailure> {
        self.solve_stage_within(stage, state, None)?
            .ok_or_else(|| ContinuousFailure::Unproven("cut off without a cutoff".into()))
    }

    /// [`Self::solve_stage`], or `None` when the first round's time already exceeds `cutoff`
    /// by more than the optional legs' surcharge: later rounds only add constraints (while
    /// no least radius is linearised), so the solution cannot get below the cutoff.
    fn solve_stage_within(
        &self,
        stage: Stage,
        mut state: Linearisation,
        cutoff: Option<f64>,
    ) -> Result<Option<(Continuous, Linearisation)>, ContinuousFailure> {
        let mut pending: Vec<Cut> = Vec::new();
        let r_min = self.min_radius();
        let free_rotation = !self.inst.rotation_deg.is_fixed();
        let surcharge = 1.0 + OPTIONAL_SURCHARGE;
        for round in 0..MAX_CUT_ROUNDS {
            let attempt = |extra: &[Cut], state: &Linearisation| {
                let mut all = state.clone();
                all.cuts.extend_from_slice(extra);
                let (prog, v) = self.build(stage, &all);
                (self.inst.solve(&prog), v)
            };
            let (mut sol, mut v) = attempt(&pending, &state);
            if sol.status == SolveStatus::Infeasible && !pending.is_empty() {
                // A cut at the current direction can be the wrong side to push a pair apart
                // (a narrow start band, say): try the new cuts turned.
                for angle in CUT_TURNS_DEG {
                    let turned: Vec<Cut> = pending
                        .iter()
                        .map(|c| Cut {
                            normal: crate::geometry::rotate(c.normal, angle),
                            ..*c
                        })
                        .collect();
                    let (s2, v2) = attempt(&turned, &state);
                    if s2.status == SolveStatus::Solved {
                        (sol, v, pending) = (s2, v2, turned);
                        break;
                    }
                }
            }
            match sol.status {
                SolveStatus::Solved => {}
                // Without cuts or a linearised radius the program is the convex relaxation
                // itself: its infeasibility is a proof. With them it is not.
                SolveStatus::Infeasible
                    if state.cuts.is_empty() && pending.is_empty() && state.scale_dir.is_none() =>
                {
                    return Err(ContinuousFailure::Infeasible(
                        "the constraints (start region, workspace, pose bounds, targets) admit no solution".to_string(),
                    ));
                }
                SolveStatus::Infeasible => {
                    return Err(ContinuousFailure::Unproven(
                        "no solution found that keeps the minimum distance between robots at every station (the linearised distance cuts tried admit none)".to_string(),
                    ));
                }
                _ => return Err(ContinuousFailure::Unproven(sol.detail)),
            }
            state.cuts.append(&mut pending);
            let mut out = self.extract(&sol.x, &v);
            if round == 0 && cutoff.is_some_and(|c| out.time_steps > c * surcharge + 1e-9) {
                return Ok(None);
            }
            let m = Point::new(sol.x[v.m], sol.x[v.m + 1]);
            let mut again = false;
            if free_rotation && m.norm() < r_min * (1.0 - 1e-7) {
                // Tangent of the circle |m| = r_min at m's direction.
                state.scale_dir = Some(if m.norm() > 1e-6 {
                    m / m.norm()
                } else {
                    state.fell_back = true;
                    state.fallback_dir.unwrap_or_else(|| {
                        heading_vector(
                            0.5 * (self.inst.rotation_deg.min + self.inst.rotation_deg.max),
                        )
                    })
                });
                again = true;
            }
            pending = self.violations(&out, &state.cuts);
            again |= !pending.is_empty();
            if !again {
                out.convex = state.is_convex();
                return Ok(Some((out, state)));
            }
        }
        Err(ContinuousFailure::Unproven(
            "the minimum distance between robots could not be kept after several linearisation rounds".into(),
        ))
    }
}

/// Least squared pattern error for `choice` (mm^2; zero when the starts are all designed) and
/// the linearisation it needed.
pub fn min_error(
    inst: &Instance,
    choice: &Choice,
) -> Result<(f64, Linearisation), ContinuousFailure> {
    if inst.slots.iter().all(|s| s.start.is_none()) {
        return Ok((0.0, Linearisation::default()));
    }
    let model = Model {
        inst,
        choice,
        room: StartRoom::Reach,
        carry: Carry::Free,
        fixed_legs: &[],
    };
    let (mut first, mut state) = model.solve_stage(Stage::Error, Linearisation::default())?;
    // A pose linearised at an arbitrary direction: with a symmetric pattern, try the
    // directions its turned images would have started from (exact lists one per orbit).
    if state.fell_back {
        if let Some(sym) = super::bound::symmetry(inst) {
            let mid = 0.5 * (inst.rotation_deg.min + inst.rotation_deg.max);
            for k in 1..sym.image.len() {
                let start = Linearisation {
                    fallback_dir: Some(heading_vector(mid + k as f64 * sym.period_deg)),
                    ..Linearisation::default()
                };
                if let Ok((sol, st)) = model.solve_stage(Stage::Error, start) {
                    if sol.error_sq < first.error_sq {
                        (first, state) = (sol, st);
                    }
                }
            }
        }
    }
    // The interior-point solve can stop short of an exact solution; where exactness is a
    // linear question, decide it.
    let stopped_short = first.error_sq <= STOPPED_SHORT_ERROR_SQ
        && reach_residual_sq(inst, choice).is_some_and(|r| r <= EXACT_ERROR_SQ);
    Ok((
        if first.error_sq <= EXACT_ERROR_SQ || stopped_short {
            0.0
        } else {
            first.error_sq
        },
        state,
    ))
}

/// A least squared error this small (mm^2) may be the solver stopping short of exactness.
const STOPPED_SHORT_ERROR_SQ: f64 = 1e-4;

/// With given starts and a fixed pose the targets are fixed, and robot `i` can reach only
/// `p_i + s_i A + t_i B`: the least squared error over all (A, B), ignoring every other
/// constraint, is a linear least-squares problem in four unknowns. `None` when the starts or the
/// pose are free (then it is not linear).
pub fn reach_residual_sq(inst: &Instance, choice: &Choice) -> Option<f64> {
    if !inst.pose_fixed() || !inst.centre.is_fixed() || inst.slots.iter().any(|s| s.start.is_none())
    {
        return None;
    }
    least_squares_error(inst, choice)
}

/// A lower bound on [`min_error`] for `choice` (mm^2), in closed form: robot `i` with a given
/// start ends at `p_i + s_i A + t_i B`, its target is `c + M(m) v_k`, and with every other
/// constraint dropped (workspace, distances, the centre box, the radius range, a fixed
/// rotation's direction kept) the least squared error is a linear least-squares problem in
/// (A, B) and the free pose values. Designed starts absorb their robot's error: zero with
/// none given.
pub fn error_floor_sq(inst: &Instance, choice: &Choice) -> f64 {
    if inst.slots.iter().all(|s| s.start.is_none()) {
        return 0.0;
    }
    // Rounding in the factorisation: the floor is lowered by a relative hair.
    least_squares_error(inst, choice).map_or(0.0, |r| (r * (1.0 - 1e-9) - 1e-12).max(0.0))
}

/// The least squared error of the robots with given starts over (A, B) and the free pose
/// values (one unknown for a fixed rotation's length, two for a free rotation), every other
/// constraint dropped; `None` when the factorisation fails.
fn least_squares_error(inst: &Instance, choice: &Choice) -> Option<f64> {
    let given: Vec<(usize, Point)> = (inst.slots.iter().enumerate())
        .filter_map(|(i, slot)| slot.start.map(|p| (i, p)))
        .collect();
    let (c0, m0) = inst.snap(Point::zeros(), Point::zeros());
    let c_axes: Vec<usize> = (0..2)
        .filter(|&a| !if a == 0 { inst.centre.x } else { inst.centre.y }.is_fixed())
        .collect();
    // The pose vector's free directions: none (fixed pose), its length along a fixed
    // rotation, or the whole plane.
    let m_dirs: Vec<Point> = if inst.pose_fixed() {
        Vec::new()
    } else if inst.rotation_deg.is_fixed() {
        vec![heading_vector(inst.rotation_deg.min)]
    } else {
        vec![Point::new(1.0, 0.0), Point::new(0.0, 1.0)]
    };
    let cols = 4 + c_axes.len() + m_dirs.len();
    let mut j = nalgebra::DMatrix::<f64>::zeros(2 * given.len(), cols);
    let mut r = nalgebra::DVector::<f64>::zeros(2 * given.len());
    for (row, &(i, p)) in given.iter().enumerate() {
        let robot = &choice.robots[i];
        let v = inst.vertices[choice.vertex_of[i]];
        // The fixed part of the target, and the target's change per unit of each free m.
        let q = inst.target(choice.vertex_of[i], c0, m0);
        let per_m: Vec<Point> = m_dirs
            .iter()
            .map(|&d| super::instance::similar(d, v))
            .collect();
        for axis in 0..2 {
            let k = 2 * row + axis;
            j[(k, axis)] = robot.primary_separation();
            j[(k, 2 + axis)] = robot.tumble_length;
            if let Some(col) = c_axes.iter().position(|&a| a == axis) {
                j[(k, 4 + col)] = -1.0;
            }
            for (col, t) in per_m.iter().enumerate() {
                j[(k, 4 + c_axes.len() + col)] = -t[axis];
            }
            r[k] = q[axis] - p[axis];
        }
    }
    let x = j.clone().svd(true, true).solve(&r, 1e-12).ok()?;
    Some((j * x - r).norm_squared())
}

/// Least time for `choice` with squared pattern error at most `error_sq`, starting from the
/// error stage's linearisation.
pub fn min_time(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
    state: Linearisation,
) -> Result<Continuous, ContinuousFailure> {
    min_time_within(inst, choice, error_sq, state, None)?
        .ok_or_else(|| ContinuousFailure::Unproven("cut off without a cutoff".into()))
}

/// [`min_time`], or `None` when it is proven above `cutoff` (steps) by its first convex solve;
/// a cutoff is used only where no least radius needs linearising (there the first solve is a
/// relaxation of every later one).
pub fn min_time_within(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
    state: Linearisation,
    cutoff: Option<f64>,
) -> Result<Option<Continuous>, ContinuousFailure> {
    min_time_in(inst, choice, error_sq, state, cutoff, StartRoom::Reach)
}

/// [`min_time_within`] with designed starts kept from the walls as `room` says.
fn min_time_in(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
    state: Linearisation,
    cutoff: Option<f64>,
    room: StartRoom,
) -> Result<Option<Continuous>, ContinuousFailure> {
    let cutoff = cutoff.filter(|_| first_round_relaxes(inst));
    let model = |carry| Model {
        inst,
        choice,
        room,
        carry,
        fixed_legs: &[],
    };
    let stage = Stage::Time { error_sq };
    let Some((mut out, _)) = model(Carry::Free).solve_stage_within(stage, state.clone(), cutoff)?
    else {
        return Ok(None);
    };
    // Where the pattern stands before the carrying tumbles must be inside its centre range:
    // when the solution formed it elsewhere (after the first walk, with the second empty; or at
    // the starts, with no walk), plan again with fewer tumble legs.
    if let Some(fc) = inst.formation_centre {
        for carry in [Carry::NotBetweenWalks, Carry::AfterWalks] {
            if formed_inside(&out, &choice.robots, fc) {
                break;
            }
            (out, _) = model(carry).solve_stage(Stage::Time { error_sq }, state.clone())?;
        }
    }
    finish(inst, choice, &mut out, error_sq, &[]);
    Ok(Some(out))
}

/// An exact solution (`error_sq` at most [`EXACT_ERROR_SQ`]) polished, the legs `fixed` kept,
/// and its errors set to zero; any other left as it is.
fn finish(inst: &Instance, choice: &Choice, out: &mut Continuous, error_sq: f64, fixed: &[usize]) {
    if error_sq <= EXACT_ERROR_SQ {
        polish(inst, choice, out, fixed);
        out.errors.iter_mut().for_each(|e| *e = Point::zeros());
        out.error_sq = 0.0;
    }
}

/// Largest swarm whose whole-step variants include tumble legs turned off their line.
const TILTED_UP_TO: usize = 12;

/// One rule of [`whole_step_variants`]: the legs, the first walk's side, whether tumble legs
/// are aimed, how their lengths are rounded, and to which side (+1, -1) they are turned off
/// their line, if they are.
type VariantRule<'a> = (&'a [Leg], f64, bool, Option<bool>, Option<f64>);

/// `sol` again with its tumble legs made whole, the other legs and the pose re-solved for the
/// least time within `sol`'s error. A tumble leg of whole length along a heading the schedule
/// already has is one run of tumbles without a turn; one of fractional length needs two runs
/// and a change of heading between them. Variants: each leg along its own direction, or
/// aimed (along the heading the walk before it leaves, or the initial heading before any
/// walk), with its length rounded up or to the nearest whole; the first walk along its own
/// direction or aimed across the initial heading; and all the tumbling moved before the walks;
/// for small swarms also fractional tumble legs rounded up and turned off their line (where
/// rounded up along it they fail); and tumble legs on one line made whole in balance
/// ([`tilted_in_balance`]). The variants that solve, without repeats.
///
/// Where `sol` keeps a designed start at its margin from a wall across the initial heading,
/// also the plan that walks first from the initial heading, with its starts nearer to that
/// wall ([`StartRoom::WalkFirst`]), and its own variants.
pub fn whole_step_variants(inst: &Instance, choice: &Choice, sol: &Continuous) -> Vec<Continuous> {
    let mut out = variants_in(inst, choice, sol, StartRoom::Reach);
    if let Some(room) = walk_first(inst, choice, sol) {
        let state = Linearisation::default();
        if let Ok(Some(base)) = min_time_apart_in(inst, choice, sol.error_sq, state, None, room) {
            out.extend(variants_in(inst, choice, &base, room));
            out.push(base);
        }
    }
    out
}

/// [`StartRoom::WalkFirst`] where it can shorten `sol`: the initial heading lies along an
/// axis, and some designed start of `sol` is at its margin from a wall across it, where the
/// start region reaches nearer to that wall and a pivot step needs less room.
fn walk_first(inst: &Instance, choice: &Choice, sol: &Continuous) -> Option<StartRoom> {
    let quarter = inst.heading_deg / 90.0;
    let region = inst.start_region?;
    if (quarter - quarter.round()).abs() > 1e-9 {
        return None;
    }
    // Heading along x: the walk goes across it, along y.
    let axis = if quarter.round().rem_euclid(2.0) == 0.0 {
        1
    } else {
        0
    };
    let half = [inst.workspace.width / 2.0, inst.workspace.height / 2.0][axis];
    let (lowest, highest) = match region {
        StartRegion::Rectangle { min, max } => (min[axis], max[axis]),
        StartRegion::Segment { from, to } => (from[axis].min(to[axis]), from[axis].max(to[axis])),
    };
    let pressed =
        choice
            .robots
            .iter()
            .zip(&sol.starts)
            .zip(&inst.slots)
            .any(|((robot, p), slot)| {
                let mar = inst.margin(robot);
                let limit = half - mar;
                let beyond = if p[axis] > 0.0 {
                    highest > limit
                } else {
                    lowest < -limit
                };
                slot.start.is_none()
                    && Instance::pivot_step_room(robot) < mar - 1e-9
                    && p[axis].abs() >= limit - 1e-6
                    && beyond
            });
    pressed.then_some(StartRoom::WalkFirst { axis })
}

/// [`whole_step_variants`] with designed starts kept from the walls as `room` says.
fn variants_in(
    inst: &Instance,
    choice: &Choice,
    sol: &Continuous,
    room: StartRoom,
) -> Vec<Continuous> {
    // Shorter than this, a leg is solver noise and made empty.
    const NOISE: f64 = 1e-4;
    let w = inst.pivot_cost();
    let lim = inst.limits;
    // Half the sweep of the whole-step walk of `d`.
    let walk_half = |d: Point| -> f64 {
        let len = d.norm();
        let m = (len * w - 1e-9).ceil().max(1.0);
        let half = (len / m).min(1.0).asin().to_degrees();
        half.clamp(lim.sweep_min_deg / 2.0, lim.sweep_max_deg / 2.0)
    };
    // The heading lines (unit vectors, either sense) where the walk of `d` may leave the
    // robots: its steps swing the heading to either side of its normal by half its sweep.
    let walk_end = |d: Point| -> [Point; 2] {
        let half = walk_half(d);
        let normal = crate::geometry::rotate(d / d.norm(), 90.0);
        [
            crate::geometry::rotate(normal, half),
            crate::geometry::rotate(normal, -half),
        ]
    };
    // The closest to `along` of the unit vectors `lines`, either sense.
    let nearest_of = |lines: Vec<Point>, along: Point| {
        lines
            .into_iter()
            .map(|u| if u.dot(&along) < 0.0 { -u } else { u })
            .max_by(|a, b| a.dot(&along).total_cmp(&b.dot(&along)))
            .expect("a heading")
    };
    // The solution's legs, and all its tumbling moved before the walks (from the initial
    // heading, whose line it may take without a turn).
    let mut first = sol.legs.clone();
    let tumbling: Point = first.iter().filter(|l| !l.walk).map(|l| l.d).sum();
    for (k, leg) in first.iter_mut().enumerate() {
        if !leg.walk {
            leg.d = if k == 0 { tumbling } else { Point::zeros() };
        }
    }
    // The first walk: along its own direction (0), or half a sweep to one side (+1, -1) of
    // the initial heading's normal; tumble legs along their own directions or aimed; their
    // lengths rounded up (Some(true)), to the nearest (Some(false)), or kept (None).
    // The last (small swarms only): where a limit on a tumble leg's own line pins its length,
    // so that rounded up along that line it fails, rounded up and turned off the line by as
    // much as keeps its reach along it, either way.
    let mut rules: Vec<VariantRule> = Vec::new();
    for side in [0.0, 1.0, -1.0] {
        for aimed in [false, true] {
            for up in [true, false] {
                rules.push((&sol.legs, side, aimed, Some(up), None));
            }
        }
    }
    // With a walk first, no tumbling moves before the walks.
    let tumbles_first = room == StartRoom::Reach;
    if tumbles_first {
        rules.push((&first, 0.0, false, None, None));
        for aimed in [false, true] {
            for up in [true, false] {
                rules.push((&first, 0.0, aimed, Some(up), None));
            }
        }
    }
    if inst.n() <= TILTED_UP_TO {
        for side in [1.0, -1.0] {
            rules.push((&sol.legs, 0.0, false, Some(true), Some(side)));
            if tumbles_first {
                rules.push((&first, 0.0, false, Some(true), Some(side)));
            }
        }
    }
    // Each variant's legs, and for a turned one those of the variant that must have failed.
    type Fixings = Vec<(usize, LegRule)>;
    let mut plans: Vec<(Fixings, Option<Fixings>)> = Vec::new();
    for (legs, walk_side, aimed, whole, tilt) in rules {
        let mut fixed = Vec::new();
        let mut along_line = Vec::new();
        let mut before: Option<Point> = None; // the last walk leg that moves
        for (k, leg) in legs.iter().enumerate() {
            let len = leg.d.norm();
            if leg.walk {
                // The variant keeps the solution's legs: no walk where it had none.
                if len <= NOISE {
                    fixed.push((k, LegRule::Fixed(Point::zeros())));
                } else {
                    // The first walk starts from the initial heading line (tumbles before
                    // it, aimed, keep it): it goes across it, half a sweep off.
                    if walk_side != 0.0 && before.is_none() {
                        let normal = crate::geometry::rotate(
                            crate::geometry::heading_vector(inst.heading_deg),
                            90.0,
                        );
                        let line = crate::geometry::rotate(normal, walk_side * walk_half(leg.d));
                        fixed.push((k, LegRule::Along(nearest_of(vec![line], leg.d / len))));
                    }
                    before = Some(leg.d);
                }
                continue;
            }
            if len <= NOISE {
                fixed.push((k, LegRule::Fixed(Point::zeros())));
                continue;
            }
            let along = leg.d / len;
            if let Some(side) = tilt {
                if len.fract() <= NOISE || len.fract() >= 1.0 - NOISE {
                    // Turned only where every tumble leg is fractional.
                    fixed.clear();
                    break;
                }
                let turn = (len / len.ceil()).acos().to_degrees();
                let dir = crate::geometry::rotate(along, side * turn);
                fixed.push((k, LegRule::Fixed(dir * len.ceil())));
                along_line.push((k, LegRule::Fixed(along * len.ceil())));
                continue;
            }
            let dir = if aimed {
                let lines = match before {
                    Some(walk) => walk_end(walk).to_vec(),
                    None => vec![crate::geometry::heading_vector(inst.heading_deg)],
                };
                nearest_of(lines, along)
            } else {
                along
            };
            let reach = leg.d.dot(&dir).max(0.0);
            let length = match whole {
                Some(true) => reach.ceil(),
                Some(false) => reach.round(),
                None => reach,
            };
            fixed.push((k, LegRule::Fixed(dir * length)));
        }
        if fixed.is_empty() {
            continue;
        }
        // The walk and empty legs are the same in the variant along the line.
        if tilt.is_some() {
            let mut base: Fixings = fixed.clone();
            for &(k, rule) in &along_line {
                if let Some(slot) = base.iter_mut().find(|(j, _)| *j == k) {
                    slot.1 = rule;
                }
            }
            along_line = base;
        }
        let same = |a: &(Fixings, Option<Fixings>)| a.0 == fixed;
        let unchanged = fixed.iter().all(|&(k, rule)| match rule {
            LegRule::Fixed(d) => (sol.legs[k].d - d).norm() <= 1e-9,
            LegRule::Along(_) => false,
        });
        if !unchanged && !plans.iter().any(same) {
            plans.push((fixed, tilt.map(|_| along_line)));
        }
    }
    for fixed in tilted_in_balance(&sol.legs, NOISE) {
        if !plans.iter().any(|p| p.0 == fixed) {
            plans.push((fixed, None));
        }
    }
    let mut solved: Vec<(Fixings, Option<Continuous>)> = Vec::with_capacity(plans.len());
    for (fixed, needs_failed) in plans {
        let base_solved =
            needs_failed.is_some_and(|base| solved.iter().any(|(f, s)| *f == base && s.is_some()));
        if !base_solved {
            let found = solve_with_fixed_legs(inst, choice, sol.error_sq, &fixed, room);
            solved.push((fixed, found));
        }
    }
    solved.into_iter().filter_map(|(_, s)| s).collect()
}

/// Most variants [`tilted_in_balance`] returns.
const BALANCED_VARIANTS: usize = 16;

/// Two or three tumble legs along one line, not all of whole length, made whole and turned
/// off the line so that their sum is the same: each leg `k` has `n_k` tumbles (its length
/// rounded up), `c_k` of them along the line and `sigma_k sqrt(n_k^2 - c_k^2)` across it, with
/// `sum c_k` the solution's and the parts across in balance. Each is then one run of tumbles,
/// where each fractional leg would be two runs and a turn between. The along-line parts stay
/// near the solution's (whose stations keep the walls): one leg gives to another, `c_j + t`,
/// `c_k - t`, with the least `|t|` that balances them, over the sides and pairs; the
/// [`BALANCED_VARIANTS`] nearest are returned (order_change: legs of 3.95, 1.70 and 1.85
/// units make 4, 2 and 2 whole tumbles; only two of its 16 keep the walls). None where the
/// legs are not on one line. The walk legs stay free.
fn tilted_in_balance(legs: &[Leg], noise: f64) -> Vec<Vec<(usize, LegRule)>> {
    let tumbling: Vec<usize> = (0..legs.len())
        .filter(|&k| !legs[k].walk && legs[k].d.norm() > noise)
        .collect();
    let count = tumbling.len();
    if !(2..=3).contains(&count) {
        return Vec::new();
    }
    let b: Point = tumbling.iter().map(|&k| legs[k].d).sum();
    let u = b / b.norm();
    let across = crate::geometry::rotate(u, 90.0);
    let along: Vec<f64> = tumbling.iter().map(|&k| legs[k].d.dot(&u)).collect();
    let whole: Vec<f64> = tumbling
        .iter()
        .map(|&k| (legs[k].d.norm() - 1e-9).ceil())
        .collect();
    let on_line = tumbling
        .iter()
        .all(|&k| legs[k].d.dot(&u) > 0.0 && across.dot(&legs[k].d).abs() <= noise);
    let fractional = tumbling
        .iter()
        .zip(&whole)
        .any(|(&k, n)| n - legs[k].d.norm() > noise);
    if !on_line || !fractional {
        return Vec::new();
    }
    // The parts across the line, signed, for along-line parts `c`.
    let imbalance = |c: &[f64], sigma: &[f64]| -> f64 {
        (0..count)
            .map(|i| sigma[i] * (whole[i] * whole[i] - c[i] * c[i]).max(0.0).sqrt())
            .sum()
    };
    let mut found: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::new();
    for mask in 0..1usize << (count - 1) {
        let sigma: Vec<f64> = (0..count)
            .map(|i| {
                if i > 0 && mask >> (i - 1) & 1 == 1 {
                    -1.0
                } else {
                    1.0
                }
            })
            .collect();
        for j in 0..count {
            for k in (0..count).filter(|&k| k != j) {
                let shifted = |t: f64| {
                    let mut c = along.clone();
                    c[j] += t;
                    c[k] -= t;
                    c
                };
                let (lo, hi) = (
                    (-along[j]).max(along[k] - whole[k]),
                    (whole[j] - along[j]).min(along[k]),
                );
                // The root nearest t = 0 on either side: a sign change between samples, then
                // bisection.
                const SAMPLES: usize = 64;
                let f = |t: f64| imbalance(&shifted(t), &sigma);
                for end in [hi, lo] {
                    let mut prev = 0.0;
                    for s in 1..=SAMPLES {
                        let t = end * s as f64 / SAMPLES as f64;
                        if f(prev).signum() != f(t).signum() {
                            let (mut a, mut z) = (prev, t);
                            for _ in 0..60 {
                                let mid = 0.5 * (a + z);
                                if f(a).signum() == f(mid).signum() {
                                    a = mid;
                                } else {
                                    z = mid;
                                }
                            }
                            found.push((a.abs(), shifted(a), sigma.clone()));
                            break;
                        }
                        prev = t;
                    }
                }
            }
        }
    }
    found.sort_by(|x, y| x.0.total_cmp(&y.0));
    // One leg giving t to another is the other giving -t.
    found.dedup_by(|x, y| x.2 == y.2 && x.1.iter().zip(&y.1).all(|(a, b)| (a - b).abs() <= 1e-9));
    found
        .into_iter()
        .take(BALANCED_VARIANTS)
        .map(|(_, c, sigma)| {
            let mut fixed: Vec<(usize, LegRule)> = (0..legs.len())
                .filter(|&k| !legs[k].walk && !tumbling.contains(&k))
                .map(|k| (k, LegRule::Fixed(Point::zeros())))
                .collect();
            for (i, &k) in tumbling.iter().enumerate() {
                let y = sigma[i] * (whole[i] * whole[i] - c[i] * c[i]).max(0.0).sqrt();
                fixed.push((k, LegRule::Fixed(c[i] * u + y * across)));
            }
            fixed.sort_by_key(|&(k, _)| k);
            fixed
        })
        .collect()
}

/// The least-time solution with the legs `fixed` (leg, d) within squared error `error_sq`;
/// `None` when it does not solve or forms the pattern outside its centre range.
fn solve_with_fixed_legs(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
    fixed: &[(usize, LegRule)],
    room: StartRoom,
) -> Option<Continuous> {
    let model = Model {
        inst,
        choice,
        room,
        carry: Carry::Free,
        fixed_legs: fixed,
    };
    let (mut alt, _) = model
        .solve_stage(Stage::Time { error_sq }, Linearisation::default())
        .ok()?;
    if inst
        .formation_centre
        .is_some_and(|fc| !formed_inside(&alt, &choice.robots, fc))
    {
        return None;
    }
    let mut legs = Vec::new();
    for &(k, rule) in fixed {
        if let LegRule::Fixed(d) = rule {
            alt.legs[k].d = d;
            legs.push(k);
        }
    }
    finish(inst, choice, &mut alt, error_sq, &legs);
    Some(alt)
}

/// Whether the robots' centroid where the whole-step plan forms the pattern lies in `range`:
/// after the last walk leg that the step synthesis keeps (it folds shorter walk legs into the
/// longest); when none is that long, after the first walk leg, which takes them all; with no
/// walk at all, at the starts.
fn formed_inside(sol: &Continuous, robots: &[Robot], range: crate::problem::Region2) -> bool {
    let moves = sol.legs.iter().any(|l| l.walk && l.d.norm() > 1e-9);
    let last_walk = sol
        .legs
        .iter()
        .rposition(|l| l.walk && l.d.norm() >= super::WALK_FOLD_UNITS)
        .or_else(|| sol.legs.iter().position(|l| l.walk).filter(|_| moves));
    let at = sol.station(robots, last_walk.map_or(0, |k| k + 1));
    let c = at.iter().sum::<Point>() / at.len().max(1) as f64;
    let within = |r: crate::problem::Interval, v: f64| r.min - 1e-6 <= v && v <= r.max + 1e-6;
    within(range.x, c.x) && within(range.y, c.y)
}

/// Rounds of polishing an exact solution (each removes the residual left by the last).
const POLISH_ROUNDS: usize = 2;

/// Remove the interior-point solver's residual (about 1e-8 relative) from an exact solution, so
/// the targets are met to rounding: designed starts absorb it directly; otherwise the last
/// walk and tumble legs and the free pose take the least-norm correction (SVD).
fn polish(inst: &Instance, choice: &Choice, out: &mut Continuous, fixed: &[usize]) {
    let robots = &choice.robots;
    let n = robots.len();
    for _ in 0..POLISH_ROUNDS {
        let residual = out.residuals(robots);
        for ((slot, start), r) in inst.slots.iter().zip(out.starts.iter_mut()).zip(&residual) {
            if slot.start.is_none() {
                *start -= r;
            }
        }
        if inst.slots.iter().all(|s| s.start.is_none()) {
            return;
        }
        let residual = out.residuals(robots);
        let walk = out.legs.iter().rposition(|l| l.walk && l.d.norm() > 1e-9);
        let tumble = (0..out.legs.len())
            .rev()
            .find(|&k| !out.legs[k].walk && out.legs[k].d.norm() > 1e-9 && !fixed.contains(&k));
        // Unknowns: dA (2), dB (2), dc (one per free centre axis), dm (2, if free).
        let c_axes: Vec<usize> = [inst.centre.x, inst.centre.y]
            .iter()
            .enumerate()
            .filter(|(_, r)| !r.is_fixed())
            .map(|(k, _)| k)
            .collect();
        let m_free = !inst.pose_fixed();
        let cols = 4 + c_axes.len() + 2 * usize::from(m_free);
        let mut j = nalgebra::DMatrix::<f64>::zeros(2 * n, cols);
        let mut r = nalgebra::DVector::<f64>::zeros(2 * n);
        for i in 0..n {
            let (s, t) = (robots[i].primary_separation(), robots[i].tumble_length);
            let vk = inst.vertices[choice.vertex_of[i]];
            for axis in 0..2 {
                let row = 2 * i + axis;
                if walk.is_some() {
                    j[(row, axis)] = s;
                }
                if tumble.is_some() {
                    j[(row, 2 + axis)] = t;
                }
                let mut col = 4;
                if let Some(k) = c_axes.iter().position(|&a| a == axis) {
                    j[(row, col + k)] = -1.0;
                }
                col += c_axes.len();
                if m_free {
                    let (cx, cy) = if axis == 0 {
                        (-vk.x, vk.y)
                    } else {
                        (-vk.y, -vk.x)
                    };
                    j[(row, col)] = cx;
                    j[(row, col + 1)] = cy;
                }
                r[row] = -(if axis == 0 {
                    residual[i].x
                } else {
                    residual[i].y
                });
            }
        }
        let Ok(dx) = j.svd(true, true).solve(&r, 1e-12) else {
            return;
        };
        if dx.norm() > 1e-3 {
            return;
        }
        if let Some(w) = walk {
            out.legs[w].d += Point::new(dx[0], dx[1]);
        }
        if let Some(t) = tumble {
            out.legs[t].d += Point::new(dx[2], dx[3]);
        }
        let mut col = 4;
        let mut dc = Point::zeros();
        for &axis in &c_axes {
            dc[axis] = dx[col];
            col += 1;
        }
        let dm = if m_free {
            Point::new(dx[col], dx[col + 1])
        } else {
            Point::zeros()
        };
        for i in 0..n {
            let vk = inst.vertices[choice.vertex_of[i]];
            out.targets[i] += dc + super::instance::similar(dm, vk);
        }
    }
}

/// Solve the continuous part for `choice`: least pattern error first (when starts are given),
/// then least time.
pub fn solve(inst: &Instance, choice: &Choice) -> Result<Continuous, ContinuousFailure> {
    let (error_sq, state) = min_error(inst, choice)?;
    min_time_apart(inst, choice, error_sq, state, None)?
        .ok_or_else(|| ContinuousFailure::Unproven("cut off without a cutoff".into()))
}

/// Largest swarm whose time solves are tried again from the bound's sides for close starts
/// ([`min_time_apart`]).
const APART_UP_TO: usize = 12;

/// [`min_time_within`], and for an exact plan of up to [`APART_UP_TO`] robots with designed
/// starts also linearised on the sides on which the duration bound's search over start
/// distances keeps close starts apart ([`bound::start_sides`]), when the first is infeasible
/// or more than 0.1 % above that search's value: the better of the two. The first solve's own
/// sides come from its first solution and can be the wrong ones in a narrow start region.
/// `None` when the search's value or the first round proves the choice above `cutoff`.
pub fn min_time_apart(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
    state: Linearisation,
    cutoff: Option<f64>,
) -> Result<Option<Continuous>, ContinuousFailure> {
    min_time_apart_in(inst, choice, error_sq, state, cutoff, StartRoom::Reach)
}

/// [`min_time_apart`] with designed starts kept from the walls as `room` says.
fn min_time_apart_in(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
    state: Linearisation,
    cutoff: Option<f64>,
    room: StartRoom,
) -> Result<Option<Continuous>, ContinuousFailure> {
    let designed = inst.slots.iter().any(|s| s.start.is_none());
    if error_sq > EXACT_ERROR_SQ || !designed || inst.n() > APART_UP_TO {
        return min_time_in(inst, choice, error_sq, state, cutoff, room);
    }
    // The search's value bounds every time solve of the choice from below (its program
    // relaxes theirs, and the starts are kept apart over every side): past the cutoff, none
    // is needed.
    let enough = cutoff
        .filter(|_| first_round_relaxes(inst))
        .map_or(f64::INFINITY, |c| c * (1.0 + OPTIONAL_SURCHARGE) + 1e-9);
    let apart = super::bound::start_sides(inst, choice, enough);
    if apart.as_ref().is_some_and(|(value, _)| *value >= enough) {
        return Ok(None);
    }
    let first = min_time_in(inst, choice, error_sq, state.clone(), cutoff, room);
    let Some((value, sides)) = apart.filter(|_| !matches!(first, Ok(None))) else {
        return first;
    };
    let near = |t: &Continuous| t.time_steps <= value * (1.0 + 1e-3) + 1e-9;
    if sides.is_empty() || first.as_ref().is_ok_and(|t| t.as_ref().is_some_and(near)) {
        return first;
    }
    let seeded = min_time_in(
        inst,
        choice,
        error_sq,
        state.with_starts_apart(&sides),
        cutoff,
        room,
    );
    match (first, seeded) {
        (Ok(Some(a)), Ok(Some(b))) if b.time_steps < a.time_steps => Ok(Some(b)),
        (Ok(Some(a)), _) => Ok(Some(a)),
        (_, Ok(Some(b))) => Ok(Some(b)),
        (first, _) => first,
    }
}

/// [`solve`], or `None` when `choice` is proven no [`better`] than `incumbent`: its least
/// error is worse (no time solve then), or its error ties and its time is cut off at the
/// incumbent's ([`min_time_apart`]).
pub fn solve_against(
    inst: &Instance,
    choice: &Choice,
    incumbent: &Continuous,
) -> Result<Option<Continuous>, ContinuousFailure> {
    let (error_sq, state) = min_error(inst, choice)?;
    let tol = EXACT_ERROR_SQ + 1e-6 * incumbent.error_sq;
    if error_sq > incumbent.error_sq + tol {
        return Ok(None);
    }
    let cutoff = (error_sq >= incumbent.error_sq - tol).then_some(incumbent.time_steps);
    min_time_apart(inst, choice, error_sq, state, cutoff)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg(walk: bool, d: Point) -> Leg {
        Leg { walk, d }
    }

    #[test]
    fn tumble_legs_made_whole_in_balance_keep_their_sum() {
        // order_change's legs, and the same turned off the axes.
        for turn in [0.0, 30.0, -115.0] {
            let at = |x: f64, y: f64| crate::geometry::rotate(Point::new(x, y), turn);
            let legs = [
                leg(false, at(3.951, 0.0)),
                leg(true, at(-12.1, -3.7)),
                leg(false, at(1.698, 0.0)),
                leg(true, at(-1.9, 3.7)),
                leg(false, at(1.851, 0.0)),
            ];
            let b: Point = legs.iter().filter(|l| !l.walk).map(|l| l.d).sum();
            let variants = tilted_in_balance(&legs, 1e-4);
            assert!(variants.len() >= 2, "turned {turn}: {variants:?}");
            for fixed in &variants {
                let mut sum = Point::zeros();
                for &(k, rule) in fixed {
                    let LegRule::Fixed(d) = rule else {
                        panic!("a fixed leg: {rule:?}")
                    };
                    assert!(!legs[k].walk, "walk legs stay free");
                    let whole = (legs[k].d.norm() - 1e-9).ceil();
                    assert!((d.norm() - whole).abs() < 1e-9, "{} tumbles", d.norm());
                    sum += d;
                }
                assert!((sum - b).norm() < 1e-9, "sum {sum:?} against {b:?}");
            }
        }
        // Already whole, or not on one line: nothing to balance.
        let whole = [
            leg(false, Point::new(3.0, 0.0)),
            leg(true, Point::new(1.0, 1.0)),
            leg(false, Point::new(2.0, 0.0)),
        ];
        assert!(tilted_in_balance(&whole, 1e-4).is_empty());
        let apart = [
            leg(false, Point::new(3.5, 0.0)),
            leg(true, Point::new(1.0, 1.0)),
            leg(false, Point::new(0.0, 2.5)),
        ];
        assert!(tilted_in_balance(&apart, 1e-4).is_empty());
    }
}
