//! Shorter whole-step schedules for a fixed pair of unit displacements (A, B).
//!
//! Where the robots end depends on the schedule only through `A` and `B` (MODEL.md), so any
//! schedule with the same sums reaches the same targets. The heading is part of the state:
//! from heading `psi`, a pivot step on end S (N) with sweep `theta` adds `+-(u(psi + theta) -
//! u(psi)) / 2` to A and turns the heading by theta; a tumble of sense sigma adds
//! `sigma u(psi)` to B and turns it by 180; a turn only turns it. Pivot steps before a tumble
//! run can therefore aim it without a turn.
//!
//! A *shape* is the discrete part of a schedule: its sequence of primitives (ends, sweep
//! signs, tumble senses). Its continuous part, one sweep magnitude in `[theta_min,
//! theta_max]` per pivot step and one angle per turn, is fitted by nonlinear least squares on
//! `|A(x) - A*|^2 + |B(x) - B*|^2` with argmin's L-BFGS (magnitudes through `mid + half sin
//! z`, so the bounds hold), warm-started from the schedule it came from. With a [`Room`] the
//! fit also penalises robots closer than their distance or nearer the walls than their
//! margin at every primitive's end. [`shorten`] is a local search over shapes, one primitive
//! shorter at a time (turns first): drop a turn, a tumble or a pivot step, or replace a turn by
//! pivot steps moved from a walk; it goes on while the shorter shape still fits exactly and
//! the caller accepts its schedule (the pipeline: full verification).

mod fit;
mod moves;
mod search;
mod shape;
#[cfg(test)]
mod tests;

use crate::geometry::Point;
pub use search::{
    least_primitives, refit_nearest, refit_schedule, shorten, FitCache, Order, Shortened,
    MAX_PRIMITIVES, MAX_ROOM_WORK,
};

/// What a compact schedule must do and within which limits.
#[derive(Debug, Clone)]
pub struct Goal<'a> {
    pub a: Point,
    pub b: Point,
    pub heading_deg: f64,
    pub sweep_min_deg: f64,
    pub sweep_max_deg: f64,
    pub step_s: f64,
    /// The robots, to keep apart and inside the walls at every primitive's end (penalised in
    /// the fit); none: only (A, B) is fitted.
    pub room: Option<Room<'a>>,
}

/// Where the robots are and what they must keep: robot i is at `starts[i] + seps[i] A +
/// tumbles[i] B`.
#[derive(Debug, Clone)]
pub struct Room<'a> {
    pub starts: &'a [Point],
    pub seps: &'a [f64],
    pub tumbles: &'a [f64],
    /// Centre distance each pair of robots keeps, mm.
    pub min_distance_mm: f64,
    /// Largest |x| and |y| of each robot's centre at every primitive's end. Verification
    /// decides: half the footprint's narrower side from the walls holds at rest, its reach
    /// and a pivot step's sagitta hold along every primitive too.
    pub half: Vec<Point>,
    /// Whether each pair keeps [`Room::pair_distance`] at primitive ends, so that it keeps
    /// `min_distance_mm` along the primitives too (else `min_distance_mm` at the ends only).
    pub along_primitives: bool,
    /// Whether a fit goes on when its cost is still above `PROMISING_COST` after
    /// `FIRST_ITERS` iterations (it still gives up when stalled after `EARLY_ITERS`): a fit that
    /// pushes robots off their distance or a wall starts far from the goal and can still
    /// reach it.
    pub patient: bool,
}

impl Room<'_> {
    /// Centre distance robots `i` and `j` keep at every primitive's end so that they keep
    /// [`Room::min_distance_mm`] along each primitive between (mm). Their difference moves
    /// along an arc of radius |s_i - s_j| / 2 through at most `sweep_max_deg` in a pivot step
    /// (a chord L = |s_i - s_j| sin(theta / 2) and a sagitta), and along a segment of length
    /// |t_i - t_j| in a tumble; a segment whose ends are d' from a point comes no nearer it
    /// than sqrt(d'^2 - L^2 / 4).
    pub fn pair_distance(&self, i: usize, j: usize, sweep_max_deg: f64) -> f64 {
        let d = self.min_distance_mm;
        if !self.along_primitives {
            return d;
        }
        let (ds, dt) = (
            (self.seps[i] - self.seps[j]).abs(),
            (self.tumbles[i] - self.tumbles[j]).abs(),
        );
        let half_sweep = (0.5 * sweep_max_deg).to_radians();
        let sagitta = 0.5 * ds * (1.0 - half_sweep.cos());
        let pivot = (d + sagitta).hypot(0.5 * ds * half_sweep.sin());
        pivot.max(d.hypot(0.5 * dt))
    }

    /// [`Room::pair_distance`] of every pair, row-major (n x n).
    fn pair_distances(&self, sweep_max_deg: f64) -> Vec<f64> {
        let n = self.starts.len();
        (0..n * n)
            .map(|ij| self.pair_distance(ij / n, ij % n, sweep_max_deg))
            .collect()
    }
}
