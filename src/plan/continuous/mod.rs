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

use crate::geometry::Point;
use crate::plan::choices::Choice;
use crate::plan::instance::Instance;
use crate::plan::pose::{min_radius, EXACT_ERROR_SQ};
use crate::robot::Robot;

mod balanced_tumbles;
mod least_error;
mod least_time;
mod linearisation;
mod model;
mod polish;
mod whole_steps;

pub use least_error::{error_floor_sq, min_error, reach_residual_sq};
pub use least_time::{min_time, min_time_apart, min_time_within};
pub use linearisation::Linearisation;
pub use whole_steps::whole_step_variants;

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

/// Whether `a` is a better solution than `b`: less error (beyond solver noise), else as little
/// error in less time.
pub fn better(a: &Continuous, b: &Continuous) -> bool {
    let tol = EXACT_ERROR_SQ + 1e-6 * b.error_sq;
    a.error_sq < b.error_sq - tol
        || (a.error_sq <= b.error_sq + tol && a.time_steps < b.time_steps - 1e-9)
}

/// Solve the continuous part for `choice`: least pattern error first (when starts are given),
/// then least time.
pub fn solve(inst: &Instance, choice: &Choice) -> Result<Continuous, ContinuousFailure> {
    let (error_sq, state) = min_error(inst, choice)?;
    min_time_apart(inst, choice, error_sq, state, None)?
        .ok_or_else(|| ContinuousFailure::Unproven("cut off without a cutoff".into()))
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
mod tests;
