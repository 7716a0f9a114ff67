//! The error stage: least squared pattern error for a choice, and its closed-form floor by
//! linear least squares over the robots with given starts.

use super::linearisation::Linearisation;
use super::model::{Carry, Model, Stage, StartRoom};
use super::ContinuousFailure;
use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::plan::choices::Choice;
use crate::plan::instance::Instance;
use crate::plan::pose::EXACT_ERROR_SQ;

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
        if let Some(sym) = crate::plan::bound::symmetry(inst) {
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
            .map(|&d| crate::plan::instance::similar(d, v))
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
