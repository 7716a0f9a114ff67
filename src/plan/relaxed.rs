//! `relaxed`: a convex relaxation of the discrete choices, rounded and repaired.
//!
//! Which kind fills an open slot enters the final positions as `s_i A`, bilinear in the choice
//! and in A; which vertex a slot takes enters as `M(m) v_k`, bilinear in the assignment and in
//! the pose m. Both are made convex the same way: the direction of A (and of m) is confined to
//! a sector, where it is a nonnegative combination `a1 u1 + a2 u2` of the sector's edges, and
//! the products of the choice weights with a1 and a2 become variables of their own
//! (`mu_ij = lambda_ij a1`, the perspective of the Birkhoff polytope). Every discrete choice is
//! feasible in the sector holding its A (and m), so the least objective over the sectors is a
//! lower bound over all choices. The best sectors' weights are rounded (Hungarian method),
//! the continuous part is re-solved for the rounded choice (the repair), and pairwise swaps
//! improve it while they help.

use super::choices::{self, assignment_is_free, kind_columns, open_slots};
use super::continuous::{self, min_radius, start_in_region, Choice, Continuous, EXACT_ERROR_SQ};
use super::instance::Instance;
use super::{Candidate, PlanError, Planner, Stop};
use crate::geometry::Point;
use crate::sim::heading_vector;
use crate::solver::{Linear, Program, SolveStatus};

/// Settings of the relaxed planner.
#[derive(Debug, Clone)]
pub struct Relaxed {
    /// Sectors the full circle of directions is split into (each < 180 degrees). Default 8.
    pub sectors: usize,
    /// Sectors whose solutions are rounded and repaired. Default 2.
    pub rounded: usize,
    /// Swarms of at most this many robots round every sector instead. Default 6.
    pub round_every_sector_up_to: usize,
    /// Most continuous re-solves spent on pairwise swaps. Default 40.
    pub swap_budget: usize,
    /// A plan within this relative distance of the relaxation's bound closes the gap (no dive,
    /// no swaps). Default 0.01.
    pub gap_tolerance: f64,
    /// Largest swarm the planner dives for (branches on the discrete choices); larger ones only
    /// round. Default 12.
    pub dive_max_robots: usize,
    /// Relaxations a dive may solve, per robot (plus one). Default 4.
    pub dive_solves_per_robot: usize,
    /// Rounds of reassigning vertices to the robots' final places. Default 8.
    pub reassign_rounds: usize,
    /// Runners-up handed on to be made in whole steps. Default 3.
    pub runners_up: usize,
}

impl Default for Relaxed {
    fn default() -> Self {
        Relaxed {
            sectors: 8,
            rounded: 2,
            round_every_sector_up_to: 6,
            swap_budget: 40,
            gap_tolerance: 0.01,
            dive_max_robots: 12,
            dive_solves_per_robot: 4,
            reassign_rounds: 8,
            runners_up: 3,
        }
    }
}

/// Discrete choices fixed while diving: a kind per open slot, a vertex per slot.
#[derive(Debug, Clone)]
struct Fixings {
    kinds: Vec<Option<usize>>,
    vertices: Vec<Option<usize>>,
}

impl Fixings {
    fn none(inst: &Instance) -> Self {
        Fixings {
            kinds: vec![None; open_slots(inst).len()],
            vertices: vec![None; inst.n()],
        }
    }

    fn complete(&self, assign: bool) -> bool {
        self.kinds.iter().all(Option::is_some)
            && (!assign || self.vertices.iter().all(Option::is_some))
    }
}

/// One sector's relaxed solution.
struct Relaxation {
    /// Least squared error in the sector (zero when the starts are designed).
    error_sq: f64,
    /// Least time (steps) in the sector, when it reaches the targets exactly.
    time: Option<f64>,
    /// Weight of kind j in open slot o.
    kind_weights: Vec<Vec<f64>>,
    /// Weight of vertex k for slot i.
    vertex_weights: Vec<Vec<f64>>,
}

#[derive(Clone, Copy)]
enum Goal {
    Error,
    Time,
}

struct Sector {
    u1: Point,
    u2: Point,
}

fn sectors(from_deg: f64, to_deg: f64, count: usize) -> Vec<Sector> {
    let width = (to_deg - from_deg) / count as f64;
    (0..count)
        .map(|k| Sector {
            u1: heading_vector(from_deg + width * k as f64),
            u2: heading_vector(from_deg + width * (k + 1) as f64),
        })
        .collect()
}

/// The relaxation program for one sector of A (when kinds are open) and one of m (when the
/// assignment is free under a free pose).
fn relax(
    inst: &Instance,
    fix: &Fixings,
    goal: Goal,
    sa: Option<&Sector>,
    sm: Option<(&Sector, f64)>,
) -> Option<Relaxation> {
    let n = inst.n();
    let open = open_slots(inst);
    let kinds = &inst.kinds;
    let assign = assignment_is_free(inst);
    let mut prog = Program::new();
    let a = prog.add_vars(2);
    let b = prog.add_vars(2);
    let b0 = prog.add_vars(2);
    let ta = prog.add_vars(1);
    let tb = prog.add_vars(1);
    let tb0 = prog.add_vars(1);
    let c = prog.add_vars(2);
    let m = prog.add_vars(2);
    let p = prog.add_vars(2 * n);
    let e = prog.add_vars(2 * n);
    prog.norm_le(
        (vec![(ta, 1.0)], 0.0),
        vec![(vec![(a, 1.0)], 0.0), (vec![(a + 1, 1.0)], 0.0)],
    );
    prog.norm_le(
        (vec![(tb, 1.0)], 0.0),
        vec![(vec![(b, 1.0)], 0.0), (vec![(b + 1, 1.0)], 0.0)],
    );
    prog.norm_le(
        (vec![(tb0, 1.0)], 0.0),
        vec![(vec![(b0, 1.0)], 0.0), (vec![(b0 + 1, 1.0)], 0.0)],
    );
    match goal {
        Goal::Error => (0..2 * n).for_each(|k| prog.square_cost(e + k, 1.0)),
        Goal::Time => {
            prog.cost(ta, inst.pivot_cost());
            prog.cost(tb, 1.0);
            prog.cost(tb0, 1.0);
            (0..2 * n).for_each(|k| prog.eq(vec![(e + k, 1.0)], 0.0));
        }
    }
    // A in its sector, with the kind weights' perspective.
    let mut mu = Vec::new();
    if let Some(s) = sa {
        let a12 = prog.add_vars(2);
        prog.ge(vec![(a12, 1.0)], 0.0);
        prog.ge(vec![(a12 + 1, 1.0)], 0.0);
        prog.eq(vec![(a, 1.0), (a12, -s.u1.x), (a12 + 1, -s.u2.x)], 0.0);
        prog.eq(vec![(a + 1, 1.0), (a12, -s.u1.y), (a12 + 1, -s.u2.y)], 0.0);
        for _ in &open {
            let first = prog.add_vars(2 * kinds.len());
            for v in first..first + 2 * kinds.len() {
                prog.ge(vec![(v, 1.0)], 0.0);
            }
            for half in 0..2 {
                let mut row: Linear = (0..kinds.len())
                    .map(|j| (first + 2 * j + half, 1.0))
                    .collect();
                row.push((a12 + half, -1.0));
                prog.eq(row, 0.0);
            }
            if let Some(j) = fix.kinds[mu.len()] {
                for half in 0..2 {
                    prog.eq(vec![(first + 2 * j + half, 1.0), (a12 + half, -1.0)], 0.0);
                }
            }
            mu.push(first);
        }
        for (j, kind) in kinds.iter().enumerate() {
            for half in 0..2 {
                let mut row: Linear = mu.iter().map(|&f| (f + 2 * j + half, 1.0)).collect();
                row.push((a12 + half, -(kind.count as f64)));
                prog.le(row, 0.0);
            }
        }
    }
    // Vertex weights: plain doubly stochastic under a fixed pose; perspective under a free one.
    let mut lam = Vec::new();
    let fixed_m = inst
        .pose_fixed()
        .then(|| Instance::pose(inst.radius.min, inst.rotation_deg.min));
    let mut m12 = None;
    if assign {
        if let Some((s, half_width)) = sm {
            let v = prog.add_vars(2);
            prog.ge(vec![(v, 1.0)], 0.0);
            prog.ge(vec![(v + 1, 1.0)], 0.0);
            prog.eq(vec![(m, 1.0), (v, -s.u1.x), (v + 1, -s.u2.x)], 0.0);
            prog.eq(vec![(m + 1, 1.0), (v, -s.u1.y), (v + 1, -s.u2.y)], 0.0);
            m12 = Some((v, s.u1, s.u2));
            let mid = (s.u1 + s.u2).normalize();
            prog.ge(
                vec![(m, mid.x), (m + 1, mid.y)],
                min_radius(inst) * half_width.to_radians().cos(),
            );
            prog.norm_le(
                (Vec::new(), inst.radius.max),
                vec![(vec![(m, 1.0)], 0.0), (vec![(m + 1, 1.0)], 0.0)],
            );
        }
        let per = if m12.is_some() { 2 } else { 1 };
        for _ in 0..n {
            let first = prog.add_vars(per * n);
            for v in first..first + per * n {
                prog.ge(vec![(v, 1.0)], 0.0);
            }
            if let Some(k) = fix.vertices[lam.len()] {
                match m12 {
                    Some((v, _, _)) => {
                        for h in 0..2 {
                            prog.eq(vec![(first + per * k + h, 1.0), (v + h, -1.0)], 0.0);
                        }
                    }
                    None => prog.eq(vec![(first + k, 1.0)], 1.0),
                }
            }
            lam.push(first);
        }
        for h in 0..per {
            let total = |prog: &mut Program, mut row: Linear| match m12 {
                Some((v, _, _)) => {
                    row.push((v + h, -1.0));
                    prog.eq(row, 0.0);
                }
                None => prog.eq(row, 1.0),
            };
            for &row in &lam {
                total(
                    &mut prog,
                    (0..n).map(|k| (row + per * k + h, 1.0)).collect(),
                );
            }
            for k in 0..n {
                total(
                    &mut prog,
                    (0..n).map(|i| (lam[i] + per * k + h, 1.0)).collect(),
                );
            }
        }
    }
    if m12.is_none() {
        pose_constraints(inst, &mut prog, m, fixed_m);
    }
    prog.bound(c, inst.centre.x.min, inst.centre.x.max);
    prog.bound(c + 1, inst.centre.y.min, inst.centre.y.max);
    let t_open = if open.is_empty() {
        0.0
    } else {
        kinds.iter().map(|k| k.prototype.tumble_length).sum::<f64>() / kinds.len() as f64
    };
    if let Some(fc) = inst.formation_centre {
        let t = (0..n)
            .map(|i| {
                inst.slots[i]
                    .robot
                    .as_ref()
                    .map_or(t_open, |r| r.tumble_length)
            })
            .sum::<f64>()
            / n as f64;
        prog.bound_expr(vec![(c, 1.0), (b, -t)], fc.x.min, fc.x.max);
        prog.bound_expr(vec![(c + 1, 1.0), (b + 1, -t)], fc.y.min, fc.y.max);
    }
    let reach_open = kinds
        .iter()
        .map(|k| Instance::reach(&k.prototype))
        .fold(f64::INFINITY, f64::min);
    for (i, slot) in inst.slots.iter().enumerate() {
        let (reach, t) = match &slot.robot {
            Some(r) => (Instance::reach(r), r.tumble_length),
            None => (reach_open, t_open),
        };
        for axis in 0..2 {
            // Pivot term of slot i on this axis.
            let mut pivot: Linear = match (&slot.robot, open.iter().position(|&o| o == i)) {
                (Some(r), _) => vec![(a + axis, r.primary_separation())],
                (None, Some(o)) => {
                    let s = sa.expect("open slots have an A sector");
                    let mut row = Vec::new();
                    for (j, kind) in kinds.iter().enumerate() {
                        let sj = kind.prototype.primary_separation();
                        let (c1, c2) = if axis == 0 {
                            (s.u1.x, s.u2.x)
                        } else {
                            (s.u1.y, s.u2.y)
                        };
                        row.push((mu[o] + 2 * j, sj * c1));
                        row.push((mu[o] + 2 * j + 1, sj * c2));
                    }
                    row
                }
                (None, None) => unreachable!("a slot without a robot is open"),
            };
            let mut row = vec![
                (p + 2 * i + axis, 1.0),
                (b + axis, t),
                (b0 + axis, t),
                (c + axis, -1.0),
                (e + 2 * i + axis, -1.0),
            ];
            row.append(&mut pivot.clone());
            // Target term.
            if assign {
                let per = if m12.is_some() { 2 } else { 1 };
                for k in 0..n {
                    let vk = inst.vertices[k];
                    match (m12, fixed_m) {
                        (Some((_, u1, u2)), _) => {
                            for (h, w) in [(0usize, u1), (1, u2)] {
                                let q = super::instance::similar(w, vk);
                                row.push((
                                    lam[i] + per * k + h,
                                    -(if axis == 0 { q.x } else { q.y }),
                                ));
                            }
                        }
                        (None, Some(mf)) => {
                            let q = super::instance::similar(mf, vk);
                            row.push((lam[i] + k, -(if axis == 0 { q.x } else { q.y })));
                        }
                        (None, None) => return None,
                    }
                }
            } else {
                let vk = inst.vertices[i];
                if axis == 0 {
                    row.extend([(m, -vk.x), (m + 1, vk.y)]);
                } else {
                    row.extend([(m, -vk.y), (m + 1, -vk.x)]);
                }
            }
            prog.eq(row, 0.0);
            // Starts, inside the workspace shrunk by the robot's reach.
            let px = p + 2 * i + axis;
            let half = if axis == 0 {
                inst.workspace.width
            } else {
                inst.workspace.height
            } / 2.0
                - reach;
            match (slot.start, inst.start_region) {
                (Some(s0), _) => prog.eq(vec![(px, 1.0)], if axis == 0 { s0.x } else { s0.y }),
                (None, Some(region)) if axis == 0 => {
                    let h = Point::new(
                        inst.workspace.width / 2.0 - reach,
                        inst.workspace.height / 2.0 - reach,
                    );
                    start_in_region(&mut prog, region, p + 2 * i, p + 2 * i + 1, -h, h);
                }
                _ => {}
            }
            // Only the final station: the intermediate ones depend on how the motion is
            // split into legs, which the relaxation leaves open.
            let mut fin = pivot.clone();
            fin.extend([(px, 1.0), (b0 + axis, t), (b + axis, t)]);
            prog.bound_expr(fin, -half, half);
            pivot.clear();
        }
    }
    let sol = prog.solve_with(&inst.solver_settings());
    if sol.status != SolveStatus::Solved {
        return None;
    }
    let x = &sol.x;
    let kind_weights = mu
        .iter()
        .map(|&f| {
            (0..kinds.len())
                .map(|j| x[f + 2 * j] + x[f + 2 * j + 1])
                .collect()
        })
        .collect();
    let per = if m12.is_some() { 2 } else { 1 };
    let vertex_weights = lam
        .iter()
        .map(|&f| {
            (0..n)
                .map(|k| (0..per).map(|h| x[f + per * k + h]).sum())
                .collect()
        })
        .collect();
    let (error_sq, time) = match goal {
        Goal::Error => ((0..2 * n).map(|k| x[e + k] * x[e + k]).sum(), None),
        Goal::Time => (0.0, Some(inst.pivot_cost() * x[ta] + x[tb] + x[tb0])),
    };
    Some(Relaxation {
        error_sq,
        time,
        kind_weights,
        vertex_weights,
    })
}

/// Pose constraints on m when it enters linearly; the lower scale bound under a free rotation
/// (non-convex) is dropped, which keeps the program a relaxation.
fn pose_constraints(inst: &Instance, prog: &mut Program, m: usize, fixed: Option<Point>) {
    if let Some(mf) = fixed {
        prog.eq(vec![(m, 1.0)], mf.x);
        prog.eq(vec![(m + 1, 1.0)], mf.y);
        return;
    }
    continuous::pose_bounds(inst, prog, m);
}

/// Round a relaxed solution to a discrete choice.
fn round(inst: &Instance, r: &Relaxation) -> Choice {
    let n = inst.n();
    let columns = kind_columns(inst);
    let kinds: Vec<usize> = if r.kind_weights.is_empty() {
        Vec::new()
    } else {
        let w: Vec<Vec<f64>> = r
            .kind_weights
            .iter()
            .map(|row| columns.iter().map(|&k| row[k]).collect())
            .collect();
        choices::assign_max(&w)
            .into_iter()
            .map(|col| columns[col])
            .collect()
    };
    let vertex_of = if r.vertex_weights.is_empty() {
        (0..n).collect()
    } else {
        choices::assign_max(&r.vertex_weights)
    };
    choices::choice(inst, &kinds, vertex_of)
}

/// Objective of a repaired choice: (squared error, time steps), lexicographic.
fn evaluate(inst: &Instance, choice: &Choice) -> Option<Continuous> {
    continuous::solve(inst, choice).ok()
}

/// Why the continuous part of `choice` fails, for reports.
fn failure(inst: &Instance, choice: &Choice) -> String {
    match continuous::solve(inst, choice) {
        Err(
            continuous::ContinuousFailure::Infeasible(w) | continuous::ContinuousFailure::Solver(w),
        ) => w,
        Ok(_) => "the rounded choice is feasible".into(),
    }
}

use continuous::better;

/// The sectors a relaxation is solved over.
struct Sectors {
    a: Vec<Option<Sector>>,
    m: Vec<Option<(Sector, f64)>>,
}

impl Sectors {
    fn new(inst: &Instance, count: usize) -> Self {
        let a = if open_slots(inst).is_empty() {
            vec![None]
        } else {
            sectors(0.0, 360.0, count).into_iter().map(Some).collect()
        };
        let rot = inst.rotation_deg;
        let m = if assignment_is_free(inst) && !inst.pose_fixed() {
            let width = (rot.max - rot.min).min(360.0);
            let pieces = if rot.is_fixed() {
                1
            } else {
                ((width / (360.0 / count as f64)).ceil() as usize).max(1)
            };
            sectors(rot.min, rot.min + width, pieces)
                .into_iter()
                .map(|s| Some((s, 0.5 * width / pieces as f64)))
                .collect()
        } else {
            vec![None]
        };
        Sectors { a, m }
    }
}

/// The relaxation in every sector under `fix`, best first: exact sectors by time, then by
/// error.
fn relax_all(inst: &Instance, fix: &Fixings, sec: &Sectors) -> Vec<Relaxation> {
    let starts_given = inst.slots.iter().any(|s| s.start.is_some());
    let mut out = Vec::new();
    for sa in &sec.a {
        for sm in &sec.m {
            let sm = sm.as_ref().map(|(s, h)| (s, *h));
            let goal = if starts_given {
                Goal::Error
            } else {
                Goal::Time
            };
            let Some(mut r) = relax(inst, fix, goal, sa.as_ref(), sm) else {
                continue;
            };
            if starts_given && r.error_sq <= EXACT_ERROR_SQ {
                if let Some(t) = relax(inst, fix, Goal::Time, sa.as_ref(), sm) {
                    r = t;
                }
            }
            out.push(r);
        }
    }
    let key = |r: &Relaxation| (r.time.is_none(), r.time.unwrap_or(0.0), r.error_sq);
    out.sort_by(|x, y| {
        let (kx, ky) = (key(x), key(y));
        kx.0.cmp(&ky.0)
            .then(kx.1.total_cmp(&ky.1))
            .then(kx.2.total_cmp(&ky.2))
    });
    out
}

/// Fix the most certain open choice to its heaviest value, re-solve, repeat; back up one
/// choice at a time when the relaxation turns infeasible. Returns the completed fixings.
fn dive(inst: &Instance, sec: &Sectors, budget: usize) -> Option<Fixings> {
    let assign = assignment_is_free(inst);
    let counts: Vec<usize> = inst.kinds.iter().map(|k| k.count).collect();
    let mut fix = Fixings::none(inst);
    // Decisions made, and the values already tried at each depth.
    let mut stack: Vec<(bool, usize, Vec<usize>)> = Vec::new();
    let mut solves = 0;
    while solves < budget {
        solves += 1;
        let best = relax_all(inst, &fix, sec).into_iter().next();
        let Some(best) = best else {
            // Back up: undo the last decision and try its next value.
            loop {
                let (is_kind, var, tried) = stack.pop()?;
                if is_kind {
                    fix.kinds[var] = None
                } else {
                    fix.vertices[var] = None
                }
                let next = next_value(
                    inst,
                    &fix,
                    &counts,
                    &best_weights_uniform(inst, is_kind),
                    is_kind,
                    &tried,
                );
                if let Some(v) = next {
                    let mut tried = tried;
                    tried.push(v);
                    if is_kind {
                        fix.kinds[var] = Some(v)
                    } else {
                        fix.vertices[var] = Some(v)
                    }
                    stack.push((is_kind, var, tried));
                    break;
                }
            }
            continue;
        };
        if fix.complete(assign) {
            return Some(fix);
        }
        // The most certain unfixed choice.
        let mut pick: Option<(f64, bool, usize)> = None;
        for (o, row) in best.kind_weights.iter().enumerate() {
            if fix.kinds[o].is_none() {
                let conf = confidence(row);
                if pick.is_none_or(|p| conf > p.0) {
                    pick = Some((conf, true, o));
                }
            }
        }
        if assign {
            for (i, row) in best.vertex_weights.iter().enumerate() {
                if fix.vertices[i].is_none() {
                    let conf = confidence(row);
                    if pick.is_none_or(|p| conf > p.0) {
                        pick = Some((conf, false, i));
                    }
                }
            }
        }
        let (_, is_kind, var) = pick?;
        let weights = if is_kind {
            &best.kind_weights[var]
        } else {
            &best.vertex_weights[var]
        };
        let v = next_value(inst, &fix, &counts, weights, is_kind, &[])?;
        if is_kind {
            fix.kinds[var] = Some(v)
        } else {
            fix.vertices[var] = Some(v)
        }
        stack.push((is_kind, var, vec![v]));
    }
    None
}

fn confidence(row: &[f64]) -> f64 {
    let total: f64 = row.iter().sum();
    if total <= 0.0 {
        return 0.0;
    }
    row.iter().cloned().fold(0.0, f64::max) / total
}

fn best_weights_uniform(inst: &Instance, is_kind: bool) -> Vec<f64> {
    vec![1.0; if is_kind { inst.kinds.len() } else { inst.n() }]
}

/// The heaviest value for a choice that is still available (inventory left, vertex free) and
/// not yet tried.
fn next_value(
    inst: &Instance,
    fix: &Fixings,
    counts: &[usize],
    weights: &[f64],
    is_kind: bool,
    tried: &[usize],
) -> Option<usize> {
    let available = |v: usize| {
        if tried.contains(&v) {
            return false;
        }
        if is_kind {
            fix.kinds.iter().filter(|k| **k == Some(v)).count() < counts[v]
        } else {
            !fix.vertices.contains(&Some(v))
        }
    };
    let size = if is_kind { inst.kinds.len() } else { inst.n() };
    (0..size)
        .filter(|&v| available(v))
        .max_by(|&x, &y| weights[x].total_cmp(&weights[y]))
}

/// The choice of complete fixings.
fn fixed_choice(inst: &Instance, fix: &Fixings) -> Choice {
    let kinds: Vec<usize> = fix.kinds.iter().map(|k| k.expect("complete")).collect();
    let vertex_of = if assignment_is_free(inst) {
        fix.vertices.iter().map(|v| v.expect("complete")).collect()
    } else {
        (0..inst.n()).collect()
    };
    choices::choice(inst, &kinds, vertex_of)
}

/// Alternate between the continuous part and the assignment: with the motion fixed, give each
/// robot the vertex nearest its final position (Hungarian method on squared distances), re-solve,
/// and keep going while the plan improves.
fn reassign(
    inst: &Instance,
    mut choice: Choice,
    mut sol: Continuous,
    rounds: usize,
) -> (Choice, Continuous) {
    let n = inst.n();
    for _ in 0..rounds {
        let mut vertex_target = vec![Point::zeros(); n];
        for (i, &k) in choice.vertex_of.iter().enumerate() {
            vertex_target[k] = sol.targets[i];
        }
        let finals: Vec<Point> = (0..n).map(|i| sol.targets[i] + sol.errors[i]).collect();
        let w: Vec<Vec<f64>> = finals
            .iter()
            .map(|f| {
                vertex_target
                    .iter()
                    .map(|g| -(f - g).norm_squared())
                    .collect()
            })
            .collect();
        let vertex_of = choices::assign_max(&w);
        if vertex_of == choice.vertex_of {
            break;
        }
        let next = Choice {
            vertex_of,
            ..choice.clone()
        };
        match evaluate(inst, &next) {
            Some(s) if better(&s, &sol) => (choice, sol) = (next, s),
            _ => break,
        }
    }
    (choice, sol)
}

/// Local search over the assignment moves pairwise swaps cannot make in one step: 3-cycles
/// and pairs of disjoint swaps; first improvement, within `budget` re-solves.
fn deeper_moves(
    inst: &Instance,
    mut choice: Choice,
    mut sol: Continuous,
    mut budget: usize,
) -> (Choice, Continuous) {
    let n = inst.n();
    let moves = |v: &[usize]| -> Vec<Vec<usize>> {
        let mut out = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    let (a, b, d) = (v[i], v[j], v[k]);
                    for (x, y, z) in [(d, a, b), (b, d, a)] {
                        let mut w = v.to_vec();
                        (w[i], w[j], w[k]) = (x, y, z);
                        out.push(w);
                    }
                    for l in k + 1..n {
                        for (p, q, r, t) in [(i, j, k, l), (i, k, j, l), (i, l, j, k)] {
                            let mut w = v.to_vec();
                            w.swap(p, q);
                            w.swap(r, t);
                            out.push(w);
                        }
                    }
                }
            }
        }
        out
    };
    let mut improved = true;
    while improved && budget > 0 {
        improved = false;
        for vertex_of in moves(&choice.vertex_of) {
            if budget == 0 {
                break;
            }
            budget -= 1;
            let c = Choice {
                vertex_of,
                ..choice.clone()
            };
            if let Some(s) = evaluate(inst, &c) {
                if better(&s, &sol) {
                    (choice, sol) = (c, s);
                    improved = true;
                    break;
                }
            }
        }
    }
    (choice, sol)
}

/// Up to three runners-up from `pool`: distinct from `chosen`, of its error class, best time
/// first.
fn runners_up(
    mut pool: Vec<(Choice, Continuous)>,
    chosen: &Choice,
    sol: &Continuous,
    keep: usize,
) -> Vec<(Choice, Continuous)> {
    pool.retain(|(c, s)| c != chosen && s.error_sq <= sol.error_sq * (1.0 + 1e-6) + EXACT_ERROR_SQ);
    pool.sort_by(|a, b| a.1.time_steps.total_cmp(&b.1.time_steps));
    pool.dedup_by(|a, b| a.0 == b.0);
    pool.truncate(keep);
    pool
}

impl Planner for Relaxed {
    fn name(&self) -> &'static str {
        "relaxed"
    }

    fn not_applicable(&self, problem: &crate::problem::Problem) -> Option<String> {
        super::ignores_obstacles(problem)
    }

    fn plan(&self, inst: &Instance) -> Result<Candidate, PlanError> {
        let n = inst.n();
        let open = open_slots(inst);
        if open.len() > inst.kinds.iter().map(|k| k.count).sum::<usize>() {
            return Err(PlanError::Infeasible(
                "more robots need a pivot separation than the inventory holds".into(),
            ));
        }
        let assign = assignment_is_free(inst);
        if open.is_empty() && !assign {
            // No discrete choice: the continuous solve is the whole plan.
            let choice = choices::choice(inst, &[], (0..n).collect());
            let sol = continuous::solve(inst, &choice)?;
            let lb = sol.convex.then_some(if sol.error_sq > 0.0 {
                sol.error_sq
            } else {
                sol.time_steps
            });
            return Ok(Candidate {
                choice,
                continuous: sol,
                lower_bound: lb,
                optimal: lb.is_some(),
                notes: Vec::new(),
                alternatives: Vec::new(),
                stop: Stop::Complete,
            });
        }
        let sec = Sectors::new(inst, self.sectors);
        let equal_tumbles = {
            let ts: Vec<f64> = inst
                .kinds
                .iter()
                .map(|k| k.prototype.tumble_length)
                .collect();
            open.is_empty() || ts.iter().all(|&t| (t - ts[0]).abs() < 1e-12)
        };
        let relaxations = relax_all(inst, &Fixings::none(inst), &sec);
        if relaxations.is_empty() {
            return Err(PlanError::Infeasible(
                "the relaxation is infeasible: no choice of separations, assignment and pose meets the start region, workspace and pose bounds".into(),
            ));
        }
        // Lower bounds over all choices: the least error over the sectors, and, when some
        // sector is exact, the least time among exact sectors.
        let error_bound = relaxations
            .iter()
            .map(|r| r.error_sq)
            .fold(f64::INFINITY, f64::min);
        let time_bound = relaxations[0].time;
        // Round the best sectors directly; dive for small swarms when that leaves a gap.
        let mut best: Option<(Choice, Continuous)> = None;
        // Every feasible rounding goes to the pool of runners-up as well.
        let mut pool: Vec<(Choice, Continuous)> = Vec::new();
        let mut consider = |choice: Choice, best: &mut Option<(Choice, Continuous)>| {
            if let Some(sol) = evaluate(inst, &choice) {
                if best.as_ref().is_none_or(|(_, b)| better(&sol, b)) {
                    *best = Some((choice.clone(), sol.clone()));
                }
                pool.push((choice, sol));
            }
        };
        // Small swarms can afford to round every sector's solution.
        let rounded = if n <= self.round_every_sector_up_to {
            relaxations.len()
        } else {
            self.rounded
        };
        for r in relaxations.iter().take(rounded) {
            consider(round(inst, r), &mut best);
        }
        let closes_gap = |b: &Option<(Choice, Continuous)>| {
            b.as_ref().is_some_and(|(_, s)| match time_bound {
                Some(t) if s.error_sq == 0.0 => {
                    s.time_steps <= t * (1.0 + self.gap_tolerance) + 1e-9
                }
                _ => s.error_sq <= error_bound * (1.0 + self.gap_tolerance) + 1e-9,
            })
        };
        // Each improvement below runs only while the budget lasts.
        let mut stop = Stop::Complete;
        let mut time_left = || {
            if inst.out_of_time() {
                stop = Stop::Budget;
            }
            stop == Stop::Complete
        };
        if !closes_gap(&best) && n <= self.dive_max_robots && time_left() {
            if let Some(fix) = dive(inst, &sec, self.dive_solves_per_robot * (n + 1)) {
                consider(fixed_choice(inst, &fix), &mut best);
            }
        }
        if best.is_none() {
            // Every rounding broke a non-convex constraint (robot distances): round the rest.
            for r in relaxations.iter().skip(rounded) {
                let choice = round(inst, r);
                if let Some(sol) = evaluate(inst, &choice) {
                    best = Some((choice, sol));
                    break;
                }
            }
        }
        let Some((mut choice, mut sol)) = best else {
            let why = failure(inst, &round(inst, &relaxations[0]));
            // A heuristic's failure proves nothing: reported as failed, not infeasible.
            return Err(PlanError::Failed(format!(
                "every rounded choice fails: {why}"
            )));
        };
        // Pairwise swaps, first improvement, within the budget, unless the bound is met.
        let mut budget = if closes_gap(&Some((choice.clone(), sol.clone()))) {
            0
        } else {
            self.swap_budget
        };
        let mut improved = true;
        while improved && budget > 0 && time_left() {
            improved = false;
            'pairs: for i in 0..n {
                for j in i + 1..n {
                    let kinds_differ = inst.slots[i].robot.is_none()
                        && inst.slots[j].robot.is_none()
                        && choice.robots[i].pivot_separations != choice.robots[j].pivot_separations;
                    let mut candidates = Vec::new();
                    if kinds_differ {
                        let mut c = choice.clone();
                        let (ri, rj) = (c.robots[i].clone(), c.robots[j].clone());
                        c.robots[i] = Robot {
                            name: ri.name.clone(),
                            ..rj
                        };
                        c.robots[j] = Robot {
                            name: rj.name.clone(),
                            ..ri
                        };
                        candidates.push(c);
                    }
                    if assign {
                        let mut c = choice.clone();
                        c.vertex_of.swap(i, j);
                        candidates.push(c);
                    }
                    for c in candidates {
                        if budget == 0 {
                            break 'pairs;
                        }
                        budget -= 1;
                        if let Some(s) = evaluate(inst, &c) {
                            if better(&s, &sol) {
                                choice = c;
                                sol = s;
                                improved = true;
                                continue 'pairs;
                            }
                        }
                    }
                }
            }
        }
        if assign && time_left() {
            (choice, sol) = reassign(inst, choice, sol, self.reassign_rounds);
            if n <= self.dive_max_robots && time_left() {
                (choice, sol) = deeper_moves(inst, choice, sol, self.swap_budget);
            }
        }
        let exact = sol.error_sq == 0.0;
        let lower_bound = match (equal_tumbles, exact) {
            (false, _) => None,
            (true, true) => time_bound,
            (true, false) => Some(error_bound),
        };
        let mut notes = Vec::new();
        if stop == Stop::Budget {
            notes.push("the budget ran out before the search ended".into());
        }
        if !equal_tumbles {
            notes.push("inventory kinds differ in tumble length: the relaxation uses their mean, so it proves no bound".into());
        }
        let optimal = lower_bound.is_some_and(|lb| {
            let obj = if exact { sol.time_steps } else { sol.error_sq };
            obj <= lb * (1.0 + 1e-6) + 1e-9
        });
        let alternatives = runners_up(pool, &choice, &sol, self.runners_up);
        Ok(Candidate {
            choice,
            continuous: sol,
            lower_bound,
            optimal,
            alternatives,
            notes,
            stop,
        })
    }
}

use crate::robot::Robot;
