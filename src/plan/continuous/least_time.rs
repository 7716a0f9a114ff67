//! The time stage: least time within an error bound, with a cutoff, and again from the
//! duration bound's sides for close starts.

use super::linearisation::Linearisation;
use super::model::{Carry, Model, Stage, StartRoom};
use super::polish::finish;
use super::whole_steps::formed_inside;
use super::{first_round_relaxes, Continuous, ContinuousFailure, OPTIONAL_SURCHARGE};
use crate::plan::choices::Choice;
use crate::plan::instance::Instance;
use crate::plan::pose::EXACT_ERROR_SQ;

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
pub(super) fn min_time_in(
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
pub(super) fn min_time_apart_in(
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
    let apart = crate::plan::bound::start_sides(inst, choice, enough);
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
