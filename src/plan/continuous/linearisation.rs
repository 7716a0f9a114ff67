//! The non-convex constraints linearised at the previous solution (pairwise distance cuts,
//! the least radius of a free rotation) and the rounds that solve, cut and solve again.

use super::model::{Model, Stage};
use super::{Continuous, ContinuousFailure, LEG_KINDS, OPTIONAL_SURCHARGE};
use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::solver::SolveStatus;

/// Rounds of linearised distance cuts (solve, cut the pairs that came too close, solve again).
const MAX_CUT_ROUNDS: usize = 10;
/// Turns (deg) tried for new cuts when the cuts at the pairs' current directions make the
/// program infeasible.
const CUT_TURNS_DEG: [f64; 8] = [60.0, -60.0, 90.0, -90.0, 120.0, -120.0, 30.0, -30.0];

/// A pairwise distance constraint linearised as `normal . (x_i - x_j) >= clearance` at the
/// station after `station` legs.
#[derive(Debug, Clone, Copy)]
pub(super) struct Cut {
    pub(super) i: usize,
    pub(super) j: usize,
    pub(super) station: usize,
    pub(super) normal: Point,
}

/// The linearisations in force, carried from the error stage to the time stage.
#[derive(Debug, Clone, Default)]
pub struct Linearisation {
    pub(super) cuts: Vec<Cut>,
    pub(super) scale_dir: Option<Point>,
    /// Where the pose's least radius is linearised when the solve put the pose at the centre,
    /// where every direction is a tangent (default: the middle of the rotation range).
    pub(super) fallback_dir: Option<Point>,
    /// Whether that fallback was taken.
    pub(super) fell_back: bool,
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

impl Model<'_> {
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

    pub(super) fn solve_stage(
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
    pub(super) fn solve_stage_within(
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
