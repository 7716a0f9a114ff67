//! Lower bounds on a plan's duration in whole steps, valid for every schedule.
//!
//! Whatever the schedule, robot i ends at `p_i + s_i A + t_i B` (MODEL.md). Each pivot step
//! moves a unit robot at most `sin(theta_max / 2)`, so a schedule needs at least
//! `M >= |A| / sin(theta_max / 2)` pivot steps, and none only when `A = 0`; each tumble moves
//! it exactly one unit, so it needs `K >= |B|` tumbles, and none only when `B = 0`. Turns are
//! counted as zero. Over every (A, B) the problem allows (given or designed starts, the pattern's
//! pose ranges, the start region, every robot inside the workspace at its start and at its end,
//! and the error ball of the plan being bounded), the least `K + M` is a bound on the number of
//! primitives of any plan, hence on its duration.
//!
//! The bound is found by a small branch-and-bound over the tumble count K. With
//! `g(K) = min |A|` over the allowed set with `|B| <= K` (a Clarabel solve), `M(K) =
//! ceil(g(K) / sin(theta_max / 2))`. The continuous `h(K) = K + g(K) / sin(theta_max / 2)` is
//! convex (the value function of a convex program in K) and least at the continuous optimum
//! `|B*|`, so integers are tried outward from `|B*|` until `h` alone passes the best integer
//! value found: every K not tried is pruned by that bound.

use super::continuous::{pose_bounds, start_in_region, Choice, EXACT_ERROR_SQ};
use super::instance::Instance;
use crate::solver::{Linear, Program, SolveStatus};

/// Slack (in steps) given to the solver's accuracy before rounding up: a bound rounded down
/// by it stays valid.
const ROUNDING_SLACK: f64 = 1e-6;

/// Why no bound could be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum BoundFailure {
    /// Clarabel certified that no (A, B) meets the constraints: no plan exists for the choice.
    Infeasible,
    /// A solve did not end cleanly; the reason.
    Solver(String),
}

/// The unit displacement limit of the bound program: `|B| <= K` for a tumble count, or the
/// continuous relaxation's objective.
#[derive(Clone, Copy)]
enum Goal {
    /// Minimise `|A| / sin(theta_max / 2) + |B|`; returns (value, |B|).
    Relaxed,
    /// Minimise `|A|` with `|B| <= k`.
    Tumbles(usize),
}

/// The least number of primitives (pivot steps plus tumbles) of any schedule that takes the
/// robots of `choice` from starts the problem allows to their vertices of a pattern pose the
/// problem allows, within squared error `error_sq` (mm^2) of them.
pub fn step_bound(inst: &Instance, choice: &Choice, error_sq: f64) -> Result<usize, BoundFailure> {
    let (_, b_star) = solve(inst, choice, error_sq, Goal::Relaxed)?;
    refine(inst, choice, error_sq, b_star, usize::MAX)
}

/// The least [`step_bound`] over `choices`; `None` when no choice admits a plan. Choices are
/// taken in the order of their continuous bounds, and the search stops at the first whose
/// continuous bound reaches the best integer bound found.
pub fn least_step_bound(
    inst: &Instance,
    choices: &[&Choice],
    error_sq: f64,
) -> Result<Option<usize>, BoundFailure> {
    let mut relaxed = Vec::with_capacity(choices.len());
    for &choice in choices {
        match solve(inst, choice, error_sq, Goal::Relaxed) {
            Ok((value, b_star)) => relaxed.push((value, b_star, choice)),
            Err(BoundFailure::Infeasible) => {}
            Err(e) => return Err(e),
        }
    }
    relaxed.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut best: Option<usize> = None;
    for (value, b_star, choice) in relaxed {
        let cutoff = best.unwrap_or(usize::MAX);
        if value - ROUNDING_SLACK >= cutoff as f64 {
            break;
        }
        let k = refine(inst, choice, error_sq, b_star, cutoff)?;
        best = Some(best.map_or(k, |b| b.min(k)));
    }
    Ok(best)
}

/// The integer search over tumble counts for one choice, from the continuous optimum's |B*|;
/// a result at or above `cutoff` may be reported as `cutoff`.
fn refine(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
    b_star: f64,
    cutoff: usize,
) -> Result<usize, BoundFailure> {
    let w = inst.pivot_cost();
    // (primitives, h(K)) for K tumbles; `None` when K tumbles cannot reach the allowed set.
    let steps = |k: usize| -> Result<Option<(usize, f64)>, BoundFailure> {
        match solve(inst, choice, error_sq, Goal::Tumbles(k)) {
            Ok((g, _)) => {
                let m = (w * g - ROUNDING_SLACK).ceil().max(0.0) as usize;
                Ok(Some((k + m, k as f64 + w * g)))
            }
            Err(BoundFailure::Infeasible) => Ok(None),
            Err(e) => Err(e),
        }
    };
    let mut best = cutoff;
    let below = (b_star - ROUNDING_SLACK).floor().max(0.0) as usize;
    // Downward from |B*|: h grows as K falls; an infeasible K makes every smaller one so.
    for k in (0..=below).rev() {
        let Some((total, h)) = steps(k)? else { break };
        best = best.min(total);
        if h - ROUNDING_SLACK >= best as f64 {
            break;
        }
    }
    // Upward: h grows with K beyond |B*|, and K alone bounds the total.
    let mut k = below + 1;
    while k < best {
        if let Some((total, h)) = steps(k)? {
            best = best.min(total);
            if h - ROUNDING_SLACK >= best as f64 {
                break;
            }
        }
        k += 1;
    }
    if best == usize::MAX {
        // |B*| was feasible, so some K above it is too: only solver trouble lands here.
        return Err(BoundFailure::Solver("no tumble count was feasible".into()));
    }
    Ok(best)
}

/// One bound program: variables A, |A|, B, |B|, centre, pose, starts, errors.
fn solve(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
    goal: Goal,
) -> Result<(f64, f64), BoundFailure> {
    let n = inst.n();
    let mut prog = Program::new();
    let (a, ta, b, tb) = (
        prog.add_vars(2),
        prog.add_vars(1),
        prog.add_vars(2),
        prog.add_vars(1),
    );
    let (c, m, p, e) = (
        prog.add_vars(2),
        prog.add_vars(2),
        prog.add_vars(2 * n),
        prog.add_vars(2 * n),
    );
    let var = |i: usize| -> Linear { vec![(i, 1.0)] };
    prog.norm_le((var(ta), 0.0), vec![(var(a), 0.0), (var(a + 1), 0.0)]);
    prog.norm_le((var(tb), 0.0), vec![(var(b), 0.0), (var(b + 1), 0.0)]);
    match goal {
        Goal::Relaxed => {
            prog.cost(ta, inst.pivot_cost());
            prog.cost(tb, 1.0);
        }
        Goal::Tumbles(k) => {
            prog.cost(ta, 1.0);
            prog.le(var(tb), k as f64);
        }
    }
    if error_sq <= EXACT_ERROR_SQ {
        (0..2 * n).for_each(|k| prog.eq(var(e + k), 0.0));
    } else {
        let parts = (0..2 * n).map(|k| (var(e + k), 0.0)).collect();
        prog.norm_le((Vec::new(), error_sq.sqrt() * (1.0 + 1e-6) + 1e-6), parts);
    }
    let ws = inst.workspace;
    for (i, robot) in choice.robots.iter().enumerate() {
        // At rest a robot's centre is at least half its narrower side from every wall.
        let half = 0.5 * robot.footprint.width.min(robot.footprint.length);
        let hi = crate::geometry::Point::new(ws.width / 2.0 - half, ws.height / 2.0 - half);
        let vk = inst.vertices[choice.vertex_of[i]];
        let (s, t) = (robot.primary_separation(), robot.tumble_length);
        let (px, py) = (p + 2 * i, p + 2 * i + 1);
        for axis in 0..2 {
            let h = if axis == 0 { hi.x } else { hi.y };
            prog.bound(p + 2 * i + axis, -h, h);
            let fin: Linear = vec![(p + 2 * i + axis, 1.0), (a + axis, s), (b + axis, t)];
            prog.bound_expr(fin.clone(), -h, h);
            // The end is the pattern plus the error: c + M(m) v_k + e_i.
            let mut eq = fin;
            eq.extend([(c + axis, -1.0), (e + 2 * i + axis, -1.0)]);
            if axis == 0 {
                eq.extend([(m, -vk.x), (m + 1, vk.y)]);
            } else {
                eq.extend([(m, -vk.y), (m + 1, -vk.x)]);
            }
            prog.eq(eq, 0.0);
        }
        match (inst.slots[i].start, inst.start_region) {
            (Some(p0), _) => {
                prog.eq(var(px), p0.x);
                prog.eq(var(py), p0.y);
            }
            (None, Some(region)) => start_in_region(&mut prog, region, px, py, -hi, hi),
            (None, None) => {}
        }
    }
    prog.bound(c, inst.centre.x.min, inst.centre.x.max);
    prog.bound(c + 1, inst.centre.y.min, inst.centre.y.max);
    pose_bounds(inst, &mut prog, m);
    let sol = prog.solve_with(&inst.solver_settings());
    match sol.status {
        SolveStatus::Solved => {
            let norm = |i: usize| sol.x[i].hypot(sol.x[i + 1]);
            let value = match goal {
                Goal::Relaxed => inst.pivot_cost() * norm(a) + norm(b),
                Goal::Tumbles(_) => norm(a),
            };
            Ok((value, norm(b)))
        }
        SolveStatus::Infeasible => Err(BoundFailure::Infeasible),
        _ => Err(BoundFailure::Solver(sol.detail)),
    }
}
