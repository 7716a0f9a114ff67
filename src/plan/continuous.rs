//! The continuous part, for fixed discrete choices: the swarm's displacements (A, B), the
//! pattern's pose and designed starts, as one second-order cone program solved by Clarabel.
//!
//! Robot i (vertex k) ends at `p_i + s_i A + t_i B = c + M(m) v_k + e_i`. Time is bounded
//! below by `w_A |A| + |B|` steps (each pivot step moves a unit robot at most
//! sin(theta_max / 2), each tumble exactly 1). Non-convex constraints (pairwise distances at
//! the starts and at the formation, a lower bound on the scale under free rotation) are
//! linearised at the previous solution and re-solved, at most a few rounds.

use super::instance::Instance;
use crate::problem::StartRegion;
use crate::robot::Robot;
use crate::sim::{heading_vector, Point};
use crate::solver::{Linear, Program, SolveStatus};

/// The discrete choices: the robot in each slot and the vertex each slot takes.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    pub robots: Vec<Robot>,
    pub vertex_of: Vec<usize>,
}

/// A solved continuous part.
#[derive(Debug, Clone)]
pub struct Continuous {
    /// Tumbling before the pivot walk (unit tumbles), to make room for it.
    pub b_pre: Point,
    pub a: Point,
    /// Tumbling after the pivot walk: carries the formation to its final place.
    pub b: Point,
    pub starts: Vec<Point>,
    /// Final target per slot.
    pub targets: Vec<Point>,
    /// Planned final error per slot (`e_i`), mm.
    pub errors: Vec<Point>,
    /// Lower bound on steps: `w_A |A| + |B_pre| + |B|`.
    pub time_steps: f64,
    /// Sum of squared planned errors, mm^2.
    pub error_sq: f64,
    /// Whether no non-convex constraint had to be linearised (the solution is then optimal
    /// for this choice).
    pub convex: bool,
}

/// Why a continuous solve found nothing.
#[derive(Debug, Clone, PartialEq)]
pub enum ContinuousFailure {
    Infeasible(String),
    Solver(String),
}

/// Squared planned error below which a plan counts as exact (mm^2).
pub const EXACT_ERROR_SQ: f64 = 1e-12;

struct Vars {
    b0: usize,
    tb0: usize,
    a: usize,
    b: usize,
    ta: usize,
    tb: usize,
    c: usize,
    m: usize,
    p: usize,
    e: usize,
}

/// A pairwise distance constraint linearised as `normal . (x_i - x_j) >= r` at a station.
#[derive(Debug, Clone, Copy)]
struct Cut {
    i: usize,
    j: usize,
    /// 0: start, 1: after the first tumbles, 2: formation (after the walk).
    station: u8,
    normal: Point,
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

struct Model<'a> {
    inst: &'a Instance,
    choice: &'a Choice,
}

impl Model<'_> {
    fn build(&self, stage: Stage, cuts: &[Cut], scale_dir: Option<Point>) -> (Program, Vars) {
        let inst = self.inst;
        let n = inst.n();
        let mut prog = Program::new();
        let v = Vars {
            b0: prog.add_vars(2),
            tb0: prog.add_vars(1),
            a: prog.add_vars(2),
            b: prog.add_vars(2),
            ta: prog.add_vars(1),
            tb: prog.add_vars(1),
            c: prog.add_vars(2),
            m: prog.add_vars(2),
            p: prog.add_vars(2 * n),
            e: prog.add_vars(2 * n),
        };
        let w_a = inst.pivot_cost();
        // Norm epigraphs.
        prog.norm_le(
            (lin(&[(v.ta, 1.0)]), 0.0),
            vec![(lin(&[(v.a, 1.0)]), 0.0), (lin(&[(v.a + 1, 1.0)]), 0.0)],
        );
        prog.norm_le(
            (lin(&[(v.tb, 1.0)]), 0.0),
            vec![(lin(&[(v.b, 1.0)]), 0.0), (lin(&[(v.b + 1, 1.0)]), 0.0)],
        );
        prog.norm_le(
            (lin(&[(v.tb0, 1.0)]), 0.0),
            vec![(lin(&[(v.b0, 1.0)]), 0.0), (lin(&[(v.b0 + 1, 1.0)]), 0.0)],
        );
        match stage {
            Stage::Error => {
                for k in 0..2 * n {
                    prog.square_cost(v.e + k, 1.0);
                }
                // A tiny time term picks the fastest among equally good poses.
                prog.cost(v.ta, 1e-6 * w_a);
                prog.cost(v.tb, 1e-6);
                prog.cost(v.tb0, 2e-6);
            }
            Stage::Time { error_sq } => {
                prog.cost(v.ta, w_a);
                prog.cost(v.tb, 1.0);
                // Tumbling first only where the walk needs the room.
                prog.cost(v.tb0, 1.0 + 1e-3);
                if error_sq <= EXACT_ERROR_SQ {
                    for k in 0..2 * n {
                        prog.eq(lin(&[(v.e + k, 1.0)]), 0.0);
                    }
                } else {
                    let parts = (0..2 * n).map(|k| (lin(&[(v.e + k, 1.0)]), 0.0)).collect();
                    prog.norm_le((Vec::new(), error_sq.sqrt() * (1.0 + 1e-7) + 1e-9), parts);
                }
            }
        }
        // Final positions equal the pattern plus error.
        for (i, robot) in self.choice.robots.iter().enumerate() {
            let (s, t) = (robot.primary_separation(), robot.tumble_length);
            let vk = inst.vertices[self.choice.vertex_of[i]];
            let (px, py, ex, ey) = (v.p + 2 * i, v.p + 2 * i + 1, v.e + 2 * i, v.e + 2 * i + 1);
            prog.eq(
                lin(&[
                    (px, 1.0),
                    (v.a, s),
                    (v.b, t),
                    (v.b0, t),
                    (v.c, -1.0),
                    (v.m, -vk.x),
                    (v.m + 1, vk.y),
                    (ex, -1.0),
                ]),
                0.0,
            );
            prog.eq(
                lin(&[
                    (py, 1.0),
                    (v.a + 1, s),
                    (v.b + 1, t),
                    (v.b0 + 1, t),
                    (v.c + 1, -1.0),
                    (v.m, -vk.y),
                    (v.m + 1, -vk.x),
                    (ey, -1.0),
                ]),
                0.0,
            );
            match (inst.slots[i].start, inst.start_region) {
                (Some(p0), _) => {
                    prog.eq(lin(&[(px, 1.0)]), p0.x);
                    prog.eq(lin(&[(py, 1.0)]), p0.y);
                }
                (None, Some(StartRegion::Rectangle { min, max })) => {
                    let mar = Instance::reach(robot) + s * inst.zigzag();
                    let (lo, hi) = self.box_margin(mar);
                    prog.bound(px, min.x.max(lo.x), max.x.min(hi.x));
                    prog.bound(py, min.y.max(lo.y), max.y.min(hi.y));
                }
                (None, Some(StartRegion::Segment { from, to })) => {
                    let d = to - from;
                    let nrm = Point::new(-d.y, d.x);
                    prog.eq(lin(&[(px, nrm.x), (py, nrm.y)]), nrm.dot(&from));
                    prog.bound_expr(lin(&[(px, d.x), (py, d.y)]), d.dot(&from), d.dot(&to));
                }
                (None, None) => {}
            }
            // Formation and final positions inside the workspace, with the robot's reach and
            // the walk's zigzag as margin.
            let mar = Instance::reach(robot) + s * inst.zigzag();
            let (lo, hi) = self.box_margin(mar);
            for (axis, lo, hi) in [(0usize, lo.x, hi.x), (1, lo.y, hi.y)] {
                let p = v.p + 2 * i + axis;
                let (b0, a, b) = ((v.b0 + axis, t), (v.a + axis, s), (v.b + axis, t));
                prog.bound_expr(lin(&[(p, 1.0), b0]), lo, hi);
                prog.bound_expr(lin(&[(p, 1.0), b0, a]), lo, hi);
                prog.bound_expr(lin(&[(p, 1.0), b0, a, b]), lo, hi);
            }
        }
        // Pose: centre and similarity.
        prog.bound(v.c, inst.centre.x.min, inst.centre.x.max);
        prog.bound(v.c + 1, inst.centre.y.min, inst.centre.y.max);
        if let Some(fc) = inst.formation_centre {
            // c - t_mean B within the formation-centre box.
            let t = self
                .choice
                .robots
                .iter()
                .map(|r| r.tumble_length)
                .sum::<f64>()
                / n as f64;
            prog.bound_expr(lin(&[(v.c, 1.0), (v.b, -t)]), fc.x.min, fc.x.max);
            prog.bound_expr(lin(&[(v.c + 1, 1.0), (v.b + 1, -t)]), fc.y.min, fc.y.max);
        }
        let r_min = self.min_radius();
        let rot = inst.rotation_deg;
        if rot.is_fixed() {
            let u = heading_vector(rot.min);
            prog.eq(lin(&[(v.m, -u.y), (v.m + 1, u.x)]), 0.0);
            prog.bound_expr(lin(&[(v.m, u.x), (v.m + 1, u.y)]), r_min, inst.radius.max);
        } else {
            prog.norm_le(
                (Vec::new(), inst.radius.max),
                vec![(lin(&[(v.m, 1.0)]), 0.0), (lin(&[(v.m + 1, 1.0)]), 0.0)],
            );
            if rot.max - rot.min < 180.0 {
                let (u1, u2) = (heading_vector(rot.min), heading_vector(rot.max));
                // cross(u1, m) >= 0 and cross(m, u2) >= 0.
                prog.ge(lin(&[(v.m, -u1.y), (v.m + 1, u1.x)]), 0.0);
                prog.ge(lin(&[(v.m, u2.y), (v.m + 1, -u2.x)]), 0.0);
            }
            let dir = scale_dir.unwrap_or_else(|| heading_vector(0.5 * (rot.min + rot.max)));
            prog.ge(lin(&[(v.m, dir.x), (v.m + 1, dir.y)]), r_min);
        }
        // Linearised pairwise distances.
        for cut in cuts {
            let (ri, rj) = (&self.choice.robots[cut.i], &self.choice.robots[cut.j]);
            let (ds, dt) = (
                ri.primary_separation() - rj.primary_separation(),
                ri.tumble_length - rj.tumble_length,
            );
            let mut e = lin(&[
                (v.p + 2 * cut.i, cut.normal.x),
                (v.p + 2 * cut.i + 1, cut.normal.y),
                (v.p + 2 * cut.j, -cut.normal.x),
                (v.p + 2 * cut.j + 1, -cut.normal.y),
            ]);
            if cut.station >= 1 {
                e.push((v.b0, dt * cut.normal.x));
                e.push((v.b0 + 1, dt * cut.normal.y));
            }
            if cut.station == 2 {
                e.push((v.a, ds * cut.normal.x));
                e.push((v.a + 1, ds * cut.normal.y));
            }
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
        let spacing = self.inst.min_vertex_spacing();
        let by_distance = if spacing.is_finite() && spacing > 0.0 {
            self.inst.limits.min_distance_mm / spacing
        } else {
            0.0
        };
        self.inst.radius.min.max(by_distance)
    }

    fn extract(&self, x: &[f64], v: &Vars) -> Continuous {
        let n = self.inst.n();
        let pt = |k: usize| Point::new(x[k], x[k + 1]);
        let (b_pre, a, b, c, m) = (pt(v.b0), pt(v.a), pt(v.b), pt(v.c), pt(v.m));
        let targets: Vec<Point> = (0..n)
            .map(|i| self.inst.target(self.choice.vertex_of[i], c, m))
            .collect();
        let mut starts: Vec<Point> = (0..n).map(|i| pt(v.p + 2 * i)).collect();
        for (i, s) in starts.iter_mut().enumerate() {
            if let Some(p0) = self.inst.slots[i].start {
                *s = p0;
            }
        }
        let errors: Vec<Point> = (0..n)
            .map(|i| {
                let r = &self.choice.robots[i];
                starts[i] + r.primary_separation() * a + r.tumble_length * (b_pre + b) - targets[i]
            })
            .collect();
        let error_sq = errors.iter().map(|e| e.norm_squared()).sum();
        let time_steps = self.inst.pivot_cost() * a.norm() + b_pre.norm() + b.norm();
        Continuous {
            b_pre,
            a,
            b,
            starts,
            targets,
            errors,
            time_steps,
            error_sq,
            convex: true,
        }
    }

    /// Pairwise distance violations at the start and formation stations.
    fn violations(&self, sol: &Continuous, cuts: &[Cut]) -> Vec<Cut> {
        let r = self.inst.limits.min_distance_mm;
        let n = self.inst.n();
        let mut out = Vec::new();
        if r <= 0.0 {
            return out;
        }
        let designed = |i: usize| self.inst.slots[i].start.is_none();
        for i in 0..n {
            for j in i + 1..n {
                let (ri, rj) = (&self.choice.robots[i], &self.choice.robots[j]);
                let (ds, dt) = (
                    ri.primary_separation() - rj.primary_separation(),
                    ri.tumble_length - rj.tumble_length,
                );
                let d0 = sol.starts[i] - sol.starts[j];
                let moved = designed(i) || designed(j);
                let stations: [(u8, Point, bool); 3] = [
                    (0, d0, moved),
                    (1, d0 + dt * sol.b_pre, moved || dt != 0.0),
                    (
                        2,
                        d0 + dt * sol.b_pre + ds * sol.a,
                        moved || dt != 0.0 || ds != 0.0,
                    ),
                ];
                for (station, d, free) in stations {
                    if !free
                        || d.norm() >= self.clearance(ds) - 1e-7
                        || cuts
                            .iter()
                            .any(|c| c.i == i && c.j == j && c.station == station)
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
                        station,
                        normal,
                    });
                }
            }
        }
        out
    }

    fn solve_stage(&self, stage: Stage) -> Result<Continuous, ContinuousFailure> {
        let mut cuts: Vec<Cut> = Vec::new();
        let mut pending: Vec<Cut> = Vec::new();
        let mut scale_dir: Option<Point> = None;
        let r_min = self.min_radius();
        for _round in 0..8 {
            let attempt = |extra: &[Cut]| {
                let all: Vec<Cut> = cuts.iter().chain(extra).copied().collect();
                let (prog, v) = self.build(stage, &all, scale_dir);
                (prog.solve(), v)
            };
            let (mut sol, mut v) = attempt(&pending);
            if sol.status == SolveStatus::Infeasible && !pending.is_empty() {
                // A cut at the current direction can be the wrong side to push a pair apart
                // (a narrow start band, say): try the new cuts turned.
                for angle in [60.0, -60.0, 90.0, -90.0, 120.0, -120.0, 30.0, -30.0] {
                    let turned: Vec<Cut> = pending
                        .iter()
                        .map(|c| Cut {
                            normal: crate::sim::rotate(c.normal, angle),
                            ..*c
                        })
                        .collect();
                    let (s2, v2) = attempt(&turned);
                    if s2.status == SolveStatus::Solved {
                        (sol, v, pending) = (s2, v2, turned);
                        break;
                    }
                }
            }
            match sol.status {
                SolveStatus::Solved => {}
                SolveStatus::Infeasible => {
                    let why = if cuts.is_empty() && pending.is_empty() && scale_dir.is_none() {
                        "the constraints (start region, workspace, pose bounds, targets) admit no solution".to_string()
                    } else {
                        "no solution found that keeps the minimum distance between robots at the starts and formation"
                            .to_string()
                    };
                    return Err(ContinuousFailure::Infeasible(why));
                }
                _ => return Err(ContinuousFailure::Solver(sol.detail)),
            }
            cuts.append(&mut pending);
            let mut out = self.extract(&sol.x, &v);
            let m = Point::new(sol.x[v.m], sol.x[v.m + 1]);
            let mut again = false;
            if !self.inst.rotation_deg.is_fixed() && m.norm() < r_min * (1.0 - 1e-7) {
                scale_dir = Some(if m.norm() > 1e-9 {
                    m / m.norm()
                } else {
                    heading_vector(self.inst.rotation_deg.min)
                });
                again = true;
            }
            pending = self.violations(&out, &cuts);
            again |= !pending.is_empty();
            if !again {
                out.convex = cuts.is_empty() && scale_dir.is_none();
                return Ok(out);
            }
        }
        Err(ContinuousFailure::Infeasible(
            "the minimum distance between robots could not be kept after several linearisation rounds".into(),
        ))
    }
}

/// Least squared pattern error for `choice` (mm^2), zero when the starts are all designed.
pub fn min_error(inst: &Instance, choice: &Choice) -> Result<f64, ContinuousFailure> {
    if inst.slots.iter().all(|s| s.start.is_none()) {
        return Ok(0.0);
    }
    let first = Model { inst, choice }.solve_stage(Stage::Error)?;
    Ok(if first.error_sq <= EXACT_ERROR_SQ {
        0.0
    } else {
        first.error_sq
    })
}

/// Least time for `choice` with squared pattern error at most `error_sq`.
pub fn min_time(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
) -> Result<Continuous, ContinuousFailure> {
    let mut out = Model { inst, choice }.solve_stage(Stage::Time { error_sq })?;
    if error_sq <= EXACT_ERROR_SQ {
        out.errors.iter_mut().for_each(|e| *e = Point::zeros());
        out.error_sq = 0.0;
    }
    Ok(out)
}

/// Solve the continuous part for `choice`: least pattern error first (when starts are given),
/// then least time.
pub fn solve(inst: &Instance, choice: &Choice) -> Result<Continuous, ContinuousFailure> {
    let error_sq = min_error(inst, choice)?;
    min_time(inst, choice, error_sq)
}
