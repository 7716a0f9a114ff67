//! The sector relaxation: one convex program per sector of A (and of the pose m), its
//! solutions best first, and their rounding to a discrete choice.

use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::plan::choices::{self, assignment_is_free, open_slots, Choice};
use crate::plan::instance::Instance;
use crate::plan::pose::{self, min_radius, start_in_region, EXACT_ERROR_SQ};
use crate::solver::{Linear, Program, SolveStatus};
use rayon::prelude::*;

/// Discrete choices fixed while diving: a kind per open slot, a vertex per slot.
#[derive(Debug, Clone)]
pub(super) struct Fixings {
    pub(super) kinds: Vec<Option<usize>>,
    pub(super) vertices: Vec<Option<usize>>,
}

impl Fixings {
    pub(super) fn none(inst: &Instance) -> Self {
        Fixings {
            kinds: vec![None; open_slots(inst).len()],
            vertices: vec![None; inst.n()],
        }
    }

    pub(super) fn complete(&self, assign: bool) -> bool {
        self.kinds.iter().all(Option::is_some)
            && (!assign || self.vertices.iter().all(Option::is_some))
    }
}

/// One sector's relaxed solution.
#[derive(Clone)]
pub(super) struct Relaxation {
    /// Least squared error in the sector (zero when the starts are designed).
    pub(super) error_sq: f64,
    /// Least time (steps) in the sector, when it reaches the targets exactly.
    pub(super) time: Option<f64>,
    /// Weight of kind j in open slot o.
    pub(super) kind_weights: Vec<Vec<f64>>,
    /// Weight of vertex k for slot i.
    pub(super) vertex_weights: Vec<Vec<f64>>,
    /// The solution's A, its tumbling (both tumble legs), and the pose's centre and `m`.
    pub(super) a: Point,
    pub(super) tumbling: Point,
    pub(super) pose: (Point, Point),
}

#[derive(Clone, Copy)]
pub(super) enum Goal {
    Error,
    Time,
}

pub(super) struct Sector {
    pub(super) u1: Point,
    pub(super) u2: Point,
}

pub(super) fn sectors(from_deg: f64, to_deg: f64, count: usize) -> Vec<Sector> {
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
pub(super) fn relax(
    inst: &Instance,
    fix: &Fixings,
    goal: Goal,
    sa: Option<&Sector>,
    sm: Option<(&Sector, f64)>,
) -> Option<Relaxation> {
    relax_over(inst, fix, goal, sa, sm, None)
}

/// [`relax`] over the slots `only` marks (all when `None`): with the others' constraints and
/// variables dropped (their kinds' counts then bound the kept slots' from above), a relaxation
/// of the whole program, so its value bounds the sector's from below. The weights of the
/// slots left out are zero. Not for a free assignment, whose vertex weights couple all slots.
fn relax_over(
    inst: &Instance,
    fix: &Fixings,
    goal: Goal,
    sa: Option<&Sector>,
    sm: Option<(&Sector, f64)>,
    only: Option<&[bool]>,
) -> Option<Relaxation> {
    let n = inst.n();
    let kept = |i: usize| only.is_none_or(|o| o[i]);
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
    // Errors are variables only when they are the objective: a time goal has none.
    let e = matches!(goal, Goal::Error).then(|| prog.add_vars(2 * n));
    // The starts of slots left out take no part.
    for i in (0..n).filter(|&i| !kept(i)) {
        prog.eq(vec![(p + 2 * i, 1.0)], 0.0);
        prog.eq(vec![(p + 2 * i + 1, 1.0)], 0.0);
        if let Some(e) = e {
            prog.eq(vec![(e + 2 * i, 1.0)], 0.0);
            prog.eq(vec![(e + 2 * i + 1, 1.0)], 0.0);
        }
    }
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
    match e {
        Some(e) => (0..2 * n).for_each(|k| prog.square_cost(e + k, 1.0)),
        None => {
            prog.cost(ta, inst.pivot_cost());
            prog.cost(tb, 1.0);
            prog.cost(tb0, 1.0);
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
        for &slot in &open {
            if !kept(slot) {
                mu.push(usize::MAX);
                continue;
            }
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
                let mut row: Linear = mu
                    .iter()
                    .filter(|&&f| f != usize::MAX)
                    .map(|&f| (f + 2 * j + half, 1.0))
                    .collect();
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
    let (reach_open, t_open) = open_slot_room(inst);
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
    for (i, slot) in inst.slots.iter().enumerate().filter(|&(i, _)| kept(i)) {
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
            ];
            if let Some(e) = e {
                row.push((e + 2 * i + axis, -1.0));
            }
            row.append(&mut pivot.clone());
            // Target term.
            if assign {
                let per = if m12.is_some() { 2 } else { 1 };
                for k in 0..n {
                    let vk = inst.vertices[k];
                    match (m12, fixed_m) {
                        (Some((_, u1, u2)), _) => {
                            for (h, w) in [(0usize, u1), (1, u2)] {
                                let q = crate::plan::instance::similar(w, vk);
                                row.push((
                                    lam[i] + per * k + h,
                                    -(if axis == 0 { q.x } else { q.y }),
                                ));
                            }
                        }
                        (None, Some(mf)) => {
                            let q = crate::plan::instance::similar(mf, vk);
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
    let sol = inst.solve(&prog);
    if sol.status != SolveStatus::Solved {
        return None;
    }
    let x = &sol.x;
    let kind_weights = mu
        .iter()
        .map(|&f| {
            (0..kinds.len())
                .map(|j| {
                    if f == usize::MAX {
                        0.0
                    } else {
                        x[f + 2 * j] + x[f + 2 * j + 1]
                    }
                })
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
    let (error_sq, time) = match e {
        Some(e) => ((0..2 * n).map(|k| x[e + k] * x[e + k]).sum(), None),
        None => (0.0, Some(inst.pivot_cost() * x[ta] + x[tb] + x[tb0])),
    };
    let at = |k: usize| Point::new(x[k], x[k + 1]);
    Some(Relaxation {
        error_sq,
        time,
        kind_weights,
        vertex_weights,
        a: at(a),
        tumbling: at(b) + at(b0),
        pose: (at(c), at(m)),
    })
}

/// Pose constraints on m when it enters linearly; the lower scale bound under a free rotation
/// (non-convex) is dropped, which keeps the program a relaxation.
pub(super) fn pose_constraints(
    inst: &Instance,
    prog: &mut Program,
    m: usize,
    fixed: Option<Point>,
) {
    if let Some(mf) = fixed {
        prog.eq(vec![(m, 1.0)], mf.x);
        prog.eq(vec![(m + 1, 1.0)], mf.y);
        return;
    }
    pose::pose_bounds(inst, prog, m);
}

/// Round a relaxed solution to a discrete choice.
pub(super) fn round(inst: &Instance, r: &Relaxation) -> Choice {
    let n = inst.n();
    let kinds: Vec<usize> = if r.kind_weights.is_empty() {
        Vec::new()
    } else {
        let counts: Vec<usize> = inst.kinds.iter().map(|k| k.count).collect();
        choices::assign_kinds(&r.kind_weights, &counts)
    };
    let vertex_of = if r.vertex_weights.is_empty() {
        (0..n).collect()
    } else {
        choices::assign_max(&r.vertex_weights)
    };
    choices::choice(inst, &kinds, vertex_of)
}

/// The sectors a relaxation is solved over.
pub(super) struct Sectors {
    pub(super) a: Vec<Option<Sector>>,
    pub(super) m: Vec<Option<(Sector, f64)>>,
}

impl Sectors {
    pub(super) fn new(inst: &Instance, count: usize) -> Self {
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
pub(super) fn relax_all(inst: &Instance, fix: &Fixings, sec: &Sectors) -> Vec<Relaxation> {
    let starts_given = inst.slots.iter().any(|s| s.start.is_some());
    let pairs: Vec<_> = sec
        .a
        .iter()
        .flat_map(|sa| sec.m.iter().map(move |sm| (sa, sm)))
        .collect();
    // Each pair of sectors is its own program: solved in parallel, kept in order.
    let mut out: Vec<Relaxation> = pairs
        .par_iter()
        .filter_map(|&(sa, sm)| {
            let sm = sm.as_ref().map(|(s, h)| (s, *h));
            let goal = if starts_given {
                Goal::Error
            } else {
                Goal::Time
            };
            let r = relax(inst, fix, goal, sa.as_ref(), sm)?;
            if starts_given && r.error_sq <= EXACT_ERROR_SQ {
                if let Some(t) = relax(inst, fix, Goal::Time, sa.as_ref(), sm) {
                    return Some(t);
                }
            }
            Some(r)
        })
        .collect();
    best_first(&mut out);
    out
}

/// Exact sectors by time, then by error.
fn best_first(out: &mut [Relaxation]) {
    let key = |r: &Relaxation| (r.time.is_none(), r.time.unwrap_or(0.0), r.error_sq);
    out.sort_by(|x, y| {
        let (kx, ky) = (key(x), key(y));
        kx.0.cmp(&ky.0)
            .then(kx.1.total_cmp(&ky.1))
            .then(kx.2.total_cmp(&ky.2))
    });
}

/// Relative margin within which a sector's lower bound counts as reaching a solved sector's
/// time (the solver's accuracy is about 1e-8).
const LAZY_TOLERANCE: f64 = 1e-6;

/// The `need` best sectors' relaxations for designed starts under a fixed assignment, best
/// first, without solving every sector: each sector first gets a lower bound, its program over
/// the slots of the pattern's extreme vertices only ([`relax_over`], far cheaper than the
/// whole program in a large swarm); sectors are then solved whole in the order of their
/// bounds, `need` at a time, until every sector left has a bound within
/// [`LAZY_TOLERANCE`] of the `need`-th best time solved. Also returns the least bound of the
/// sectors left (none when none is left): with the best time solved, the least time over all
/// sectors is at least the smaller of the two. Where the least bound's solution walks not at
/// all and holds for every slot ([`translation_fits`]), it alone is returned, its kind weights
/// zero: no sector is solved whole.
pub(super) fn relax_lazily(
    inst: &Instance,
    fix: &Fixings,
    sec: &Sectors,
    need: usize,
) -> (Vec<Relaxation>, Option<f64>) {
    let only = extreme_slots(inst, EXTREME_DIRECTIONS);
    let pairs: Vec<_> = sec
        .a
        .iter()
        .flat_map(|sa| sec.m.iter().map(move |sm| (sa, sm)))
        .collect();
    let solve = |&(sa, sm): &(&Option<Sector>, &Option<(Sector, f64)>), only: Option<&[bool]>| {
        let sm = sm.as_ref().map(|(s, h)| (s, *h));
        relax_over(inst, fix, Goal::Time, sa.as_ref(), sm, only)
    };
    // A sector whose bound program is infeasible is infeasible.
    let mut bounds: Vec<(f64, usize, Relaxation)> = pairs
        .par_iter()
        .enumerate()
        .filter_map(|(k, pair)| {
            let r = solve(pair, Some(&only))?;
            Some((r.time?, k, r))
        })
        .collect();
    bounds.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    // The least bound's solution without walking, extended to every slot: the least time
    // over all sectors, with no kind preferred.
    if let Some((bound, _, least)) = bounds.first() {
        if least.a.norm() <= TRANSLATION_TOLERANCE && translation_fits(inst, least) {
            let kinds = inst.kinds.len();
            let relaxation = Relaxation {
                kind_weights: vec![vec![0.0; kinds]; least.kind_weights.len()],
                ..least.clone()
            };
            return (vec![relaxation], Some(*bound));
        }
    }
    let order: Vec<(f64, usize)> = bounds.iter().map(|&(t, k, _)| (t, k)).collect();
    let need = need.max(1);
    let mut solved: Vec<Relaxation> = Vec::new();
    let mut at = 0;
    while at < order.len() {
        let batch = &order[at..(at + need).min(order.len())];
        let mut more: Vec<Relaxation> = batch
            .par_iter()
            .filter_map(|&(_, k)| solve(&pairs[k], None))
            .collect();
        solved.append(&mut more);
        at += batch.len();
        best_first(&mut solved);
        let reached = solved.get(need - 1).and_then(|r| r.time).is_some_and(|t| {
            order[at..]
                .iter()
                .all(|&(bound, _)| bound >= t - LAZY_TOLERANCE * t.abs().max(1.0))
        });
        if reached {
            break;
        }
    }
    let left = order[at..].iter().map(|&(bound, _)| bound).reduce(f64::min);
    (solved, left)
}

/// What the relaxation gives a slot whose kind is open: the least reach of the inventory's
/// kinds and their mean tumble length (0 without kinds).
fn open_slot_room(inst: &Instance) -> (f64, f64) {
    let kinds = &inst.kinds;
    let reach = kinds
        .iter()
        .map(|k| Instance::reach(&k.prototype))
        .fold(f64::INFINITY, f64::min);
    let tumble = if kinds.is_empty() {
        0.0
    } else {
        kinds.iter().map(|k| k.prototype.tumble_length).sum::<f64>() / kinds.len() as f64
    };
    (reach, tumble)
}

/// Directions along which [`relax_lazily`] takes the pattern's extreme vertices.
const EXTREME_DIRECTIONS: usize = 16;

/// Largest |A| (and slack, mm) at which a relaxed solution counts as walking not at all.
const TRANSLATION_TOLERANCE: f64 = 1e-7;

/// Whether the relaxed solution `r`, with no walking, holds for every slot (not only those its
/// program kept): each slot's target `c + M(m) v_i` and its start `target - t_i B` (B the
/// solution's tumbling) inside the workspace by the slot's reach, and the start in the start
/// region. Then the solution extends to the whole program with the same time, whatever each
/// slot's kind (A = 0 moves none of them).
fn translation_fits(inst: &Instance, r: &Relaxation) -> bool {
    let tol = TRANSLATION_TOLERANCE;
    let (reach_open, t_open) = open_slot_room(inst);
    let (c, m) = r.pose;
    inst.slots.iter().enumerate().all(|(i, slot)| {
        let (reach, t) = match &slot.robot {
            Some(robot) => (Instance::reach(robot), robot.tumble_length),
            None => (reach_open, t_open),
        };
        let half = Point::new(
            inst.workspace.width / 2.0 - reach,
            inst.workspace.height / 2.0 - reach,
        );
        let inside = |q: Point| q.x.abs() <= half.x + tol && q.y.abs() <= half.y + tol;
        let target = c + crate::plan::instance::similar(m, inst.vertices[i]);
        let start = target - t * r.tumbling;
        let in_region = match inst.start_region {
            Some(crate::problem::StartRegion::Rectangle { min, max }) => {
                start.x >= min.x - tol
                    && start.x <= max.x + tol
                    && start.y >= min.y - tol
                    && start.y <= max.y + tol
            }
            Some(crate::problem::StartRegion::Segment { from, to }) => {
                let d = to - from;
                let along = (start - from).dot(&d) / d.norm_squared();
                (from + along * d - start).norm() <= tol && (-tol..=1.0 + tol).contains(&along)
            }
            None => true,
        };
        slot.start.is_none() && inside(target) && inside(start) && in_region
    })
}

/// Slots whose vertices lie farthest along each of `directions` directions around the circle
/// (the vertex of slot i is i under a fixed assignment).
fn extreme_slots(inst: &Instance, directions: usize) -> Vec<bool> {
    let n = inst.n();
    let mut only = vec![false; n];
    for k in 0..directions {
        let d = heading_vector(360.0 * k as f64 / directions as f64);
        let along = |i: &usize| inst.vertices[*i].dot(&d);
        if let Some(i) = (0..n).max_by(|a, b| along(a).total_cmp(&along(b))) {
            only[i] = true;
        }
    }
    only
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, InstanceKind};

    #[test]
    fn solving_the_best_sectors_lazily_finds_what_solving_every_sector_does() {
        for (n, seed) in [(10, 1), (20, 2), (30, 3)] {
            let inst = Instance::new(&generate(InstanceKind::Designed, n, seed).unwrap());
            let (fix, sec) = (Fixings::none(&inst), Sectors::new(&inst, 8));
            let every = relax_all(&inst, &fix, &sec);
            let only = extreme_slots(&inst, EXTREME_DIRECTIONS);
            // Each sector's program over the extreme slots bounds it from below.
            for (sa, sm) in sec.a.iter().flat_map(|a| sec.m.iter().map(move |m| (a, m))) {
                let sm = sm.as_ref().map(|(s, h)| (s, *h));
                let full = relax(&inst, &fix, Goal::Time, sa.as_ref(), sm).unwrap();
                let part = relax_over(&inst, &fix, Goal::Time, sa.as_ref(), sm, Some(&only));
                let (full, part) = (full.time.unwrap(), part.unwrap().time.unwrap());
                assert!(
                    part <= full * (1.0 + 1e-7) + 1e-7,
                    "n = {n}: {part} > {full}"
                );
            }
            for need in [1, 2] {
                let (best, left) = relax_lazily(&inst, &fix, &sec, need);
                // Fewer only where the least bound's solution walks not at all and holds for
                // every slot: then it is the least time.
                assert!(!best.is_empty() && best.len() <= every.len());
                if best.len() < need {
                    assert_eq!(best.len(), 1);
                    assert!(best[0].a.norm() <= TRANSLATION_TOLERANCE);
                    assert!(translation_fits(&inst, &best[0]));
                    // Tumbled from a metre farther, the starts lie outside the workspace.
                    let mut farther = best[0].clone();
                    farther.tumbling += farther.tumbling.normalize() * 100.0;
                    assert!(!translation_fits(&inst, &farther));
                }
                for (a, b) in best.iter().zip(&every).take(need) {
                    let (a, b) = (a.time.unwrap(), b.time.unwrap());
                    assert!(
                        (a - b).abs() <= 1e-6 * b.max(1.0),
                        "n = {n}: {a} against {b}"
                    );
                }
                // The least time over every sector is at least the bound it reports.
                let least = best[0].time.unwrap().min(left.unwrap_or(f64::INFINITY));
                assert!(least <= every[0].time.unwrap() * (1.0 + 1e-7) + 1e-7);
            }
        }
    }
}
