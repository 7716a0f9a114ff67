//! Lower bounds on a plan's duration in whole steps, valid for every schedule.
//!
//! Whatever the schedule, robot i ends at `p_i + s_i A + t_i B` (MODEL.md). Each pivot step
//! moves a unit robot at most `sin(theta_max / 2)`, so a schedule needs at least
//! `M >= |A| / sin(theta_max / 2)` pivot steps, and none only when `A = 0`; each tumble moves
//! it exactly one unit, so it needs `K >= |B|` tumbles, and none only when `B = 0`. Turns are
//! counted as zero, except that when every plan of the least count must turn, one is added
//! ([`needs_a_turn`]). Over every (A, B) the problem allows (given or designed starts, the pattern's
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
//!
//! With given starts, the robots' distance adds a floor on M: the A path must go around the
//! discs where two robots would be too close, and a pivot step moves A along an arc of at most
//! `theta_max / 2`, over a chord of at most `sin(theta_max / 2)` ([`pivot_floor`]).
//!
//! With designed starts, the robots' distance there is not convex either: each tumble count's
//! program is searched over sectors of the directions between close starts ([`kept_apart`]).
//!
//! A free rotation with a least radius makes the pose `m` (radius times the rotation's unit
//! vector) range over an annulus, which is not convex. Its rotation range is split into
//! sectors of at most [`SECTOR_DEG`]; in a sector of width w about direction `u`, `|m| >= r`
//! implies `m . u >= r cos(w / 2)`, a half-plane. The union of the sectors' convex sets holds
//! the annulus, so the least bound over the sectors is valid.
//!
//! [`needs_a_turn`]: turns::needs_a_turn
//! [`pivot_floor`]: tumble_counts::pivot_floor
//! [`kept_apart`]: kept_apart::kept_apart
//! [`SECTOR_DEG`]: rotation::SECTOR_DEG

mod kept_apart;
mod region_program;
mod relaxation;
mod rotation;
mod tumble_counts;
mod turns;

use super::choices::Choice;
use super::instance::Instance;
use rayon::prelude::*;
use rotation::{closure, sectors, Sector};
use tumble_counts::refine;
use turns::every_tight_plan_turns;

pub use kept_apart::{start_sides, Sides};
pub use relaxation::{pivot_bound, relaxed_values, RelaxedValues};
pub(crate) use rotation::symmetry;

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
    /// Minimise `sign * A[axis]`: one side of the allowed A's bounding box.
    Extent { axis: usize, sign: f64 },
    /// No objective; `|B| <= k` and `|A| <= m sin(theta_max / 2)`.
    Within { k: usize, m: usize },
}

/// The least number of primitives (pivot steps plus tumbles) of any schedule that takes the
/// robots of `choice` from starts the problem allows to their vertices of a pattern pose the
/// problem allows, within squared error `error_sq` (mm^2) of them.
pub fn step_bound(inst: &Instance, choice: &Choice, error_sq: f64) -> Result<usize, BoundFailure> {
    least_step_bound(inst, &[choice], error_sq, None)?.ok_or(BoundFailure::Infeasible)
}

/// The least [`step_bound`] over `choices`; `None` when no choice admits a plan. Choices are
/// taken in the order of their continuous bounds, and the search stops at the first whose
/// continuous bound reaches the best integer bound found. `known`: the choices' continuous
/// bounds as far as they are solved (used when every choice is one piece).
pub fn least_step_bound(
    inst: &Instance,
    choices: &[&Choice],
    error_sq: f64,
    known: Option<RelaxedValues>,
) -> Result<Option<usize>, BoundFailure> {
    let (sectors, symmetry) = sectors(inst);
    let images = symmetry.map(|s| closure(choices, &s));
    let known = known.filter(|k| images.is_none() && sectors == [None] && k.len() == choices.len());
    let choices: Vec<&Choice> = match &images {
        Some(images) => images.iter().collect(),
        None => choices.to_vec(),
    };
    let pieces: Vec<Part> = choices
        .iter()
        .flat_map(|&choice| sectors.iter().map(move |&sector| Part { choice, sector }))
        .collect();
    let mut values = match known {
        Some(values) => values,
        None => RelaxedValues::of_parts(inst, &pieces, error_sq),
    };
    // Refined in order of their continuous bounds, as many at a time as there are threads:
    // each refinement is cut off at the best found before its batch, and a refinement's
    // result is exact below its cutoff, so the outcome is that of one at a time. Pieces not
    // yet solved are solved once their floor is below the best.
    let mut best: Option<usize> = None;
    let batch = rayon::current_num_threads().max(1);
    let mut done = vec![false; pieces.len()];
    loop {
        let cutoff = best.map_or(f64::INFINITY, |b| b as f64);
        // Solved, unrefined pieces that may refine below the best, by value.
        let mut open: Vec<(f64, f64, usize)> = Vec::new();
        for (k, _) in done.iter().enumerate().filter(|(_, d)| !**d) {
            match values.get(k) {
                Some(Ok((value, b_star))) if value - ROUNDING_SLACK < cutoff => {
                    open.push((*value, *b_star, k))
                }
                Some(Err(e)) if *e != BoundFailure::Infeasible => return Err(e.clone()),
                _ => {}
            }
        }
        open.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.2.cmp(&y.2)));
        // Unsolved pieces whose floor is below the next value are solved first.
        let next = values.next_floor().filter(|f| f - ROUNDING_SLACK < cutoff);
        if let Some(f) = next {
            if open.first().is_none_or(|o| f <= o.0) {
                let limit = open.first().map_or(f, |o| o.0);
                values.solve_below(inst, &pieces, limit, batch);
                continue;
            }
        }
        if open.is_empty() {
            break;
        }
        let take = open.len().min(batch);
        let cut = best.unwrap_or(usize::MAX);
        let found: Vec<Result<usize, BoundFailure>> = open[..take]
            .par_iter()
            .map(|&(_, b_star, k)| refine(inst, pieces[k], error_sq, b_star, cut))
            .collect();
        // Taken in order: one that one at a time would have skipped (past the best of those
        // before it) is dropped, its failure too.
        for (&(value, _, k), found) in open.iter().zip(found) {
            if value - ROUNDING_SLACK >= best.map_or(f64::INFINITY, |b| b as f64) {
                break;
            }
            done[k] = true;
            let found = found?;
            best = Some(best.map_or(found, |b| b.min(found)));
        }
    }
    let Some(n) = best else {
        return Ok(None);
    };
    if !inst.prove_turns {
        return Ok(Some(n));
    }
    // Every piece that n primitives may serve: one more when each of them needs a turn.
    let limit = n as f64 + ROUNDING_SLACK;
    values.solve_below(inst, &pieces, limit, 0);
    let mut tight: Vec<(usize, f64)> = Vec::new();
    for k in 0..pieces.len() {
        match values.get(k) {
            Some(Ok((v, b_star))) if v - ROUNDING_SLACK <= limit => tight.push((k, *b_star)),
            Some(Err(e)) if *e != BoundFailure::Infeasible => return Ok(Some(n)),
            _ => {}
        }
    }
    let turns = tight.len() <= AIM_PIECES
        && tight.par_iter().all(|&(k, b_star)| {
            every_tight_plan_turns(inst, pieces[k], error_sq, b_star, n).unwrap_or(false)
        });
    Ok(Some(n + usize::from(turns)))
}

/// Most pieces whose tight tumble counts are examined for a turn ([`least_step_bound`]).
const AIM_PIECES: usize = 64;

/// One convex piece of a choice's allowed set: the choice, and its rotation sector if any.
#[derive(Clone, Copy)]
pub(crate) struct Part<'a> {
    choice: &'a Choice,
    sector: Option<Sector>,
}

#[cfg(test)]
mod tests;
