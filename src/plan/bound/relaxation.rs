//! The continuous relaxation's bounds of choices and pieces, solved lazily above a
//! closed-form floor on the pivot steps.

use super::region_program::solve;
use super::{BoundFailure, Goal, Part};
use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::plan::choices::Choice;
use crate::plan::instance::Instance;
use crate::plan::pose::{min_radius, EXACT_ERROR_SQ};
use crate::problem::StartRegion;
use rayon::prelude::*;

/// The continuous bounds of a list of choices ([`relaxed_values`]), solved lazily: each
/// choice has a closed-form floor ([`pivot_bound`]) below its value, and only the choices
/// whose floor is below a limit are solved (in parallel).
#[derive(Debug, Clone)]
pub struct RelaxedValues {
    values: Vec<Option<Result<(f64, f64), BoundFailure>>>,
    floors: Vec<f64>,
    /// Unsolved choices, by floor (then index).
    pending: std::collections::VecDeque<usize>,
    error_sq: f64,
}

impl RelaxedValues {
    /// The bounds of `choices` within squared error `error_sq`, none solved yet.
    pub fn new(inst: &Instance, choices: &[&Choice], error_sq: f64) -> Self {
        let floors: Vec<f64> = choices
            .par_iter()
            .map(|c| {
                if error_sq <= EXACT_ERROR_SQ {
                    pivot_bound(inst, c)
                } else {
                    0.0
                }
            })
            .collect();
        let mut order: Vec<usize> = (0..choices.len()).collect();
        order.sort_by(|&a, &b| floors[a].total_cmp(&floors[b]).then(a.cmp(&b)));
        RelaxedValues {
            values: vec![None; choices.len()],
            floors,
            pending: order.into(),
            error_sq,
        }
    }

    /// Every piece solved at once (no floors).
    pub(super) fn of_parts(inst: &Instance, parts: &[Part], error_sq: f64) -> Self {
        let values = parts
            .par_iter()
            .map(|&part| Some(relaxed_value(inst, part, error_sq)))
            .collect();
        RelaxedValues {
            values,
            floors: vec![0.0; parts.len()],
            pending: Default::default(),
            error_sq,
        }
    }

    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Choice `k`'s bound, if solved.
    pub fn get(&self, k: usize) -> Option<&Result<(f64, f64), BoundFailure>> {
        self.values[k].as_ref()
    }

    /// The least floor of the unsolved choices.
    pub fn next_floor(&self) -> Option<f64> {
        self.pending.front().map(|&k| self.floors[k])
    }

    /// Solve every unsolved choice whose floor is at most `limit`, and at least `at_least`
    /// of them (the lowest floors first); returns the indices solved.
    pub(crate) fn solve_below<P: Piece>(
        &mut self,
        inst: &Instance,
        choices: &[P],
        limit: f64,
        at_least: usize,
    ) -> Vec<usize> {
        let mut take = Vec::new();
        while let Some(&k) = self.pending.front() {
            if self.floors[k] > limit && take.len() >= at_least {
                break;
            }
            take.push(k);
            self.pending.pop_front();
        }
        let error_sq = self.error_sq;
        let solved: Vec<_> = take
            .par_iter()
            .map(|&k| relaxed_value(inst, choices[k].part(), error_sq))
            .collect();
        for (&k, v) in take.iter().zip(solved) {
            self.values[k] = Some(v);
        }
        take
    }
}

/// What [`RelaxedValues`] solves: a choice (one piece, no sector) or a piece.
pub(crate) trait Piece: Sync {
    fn part(&self) -> Part<'_>;
}

impl Piece for &Choice {
    fn part(&self) -> Part<'_> {
        Part {
            choice: self,
            sector: None,
        }
    }
}

impl Piece for Part<'_> {
    fn part(&self) -> Part<'_> {
        *self
    }
}

/// Each choice's continuous bound (in parallel) without rotation sectors: the least `|A| /
/// sin(theta_max / 2) + |B|` (steps) over what it allows within squared error `error_sq`,
/// and `|B|` there. It never exceeds the choice's least continuous time (the planners'
/// model only adds constraints and splits legs).
pub fn relaxed_values(
    inst: &Instance,
    choices: &[&Choice],
    error_sq: f64,
) -> Vec<Result<(f64, f64), BoundFailure>> {
    choices
        .par_iter()
        .map(|c| relaxed_value(inst, c.part(), error_sq))
        .collect()
}

/// A closed-form lower bound on [`relaxed_values`] (exact plans only): `w |A|` at the least
/// `|A|` the robots' pairwise offsets allow. With equal tumble lengths, `c - t B` is common
/// to all robots, so robots i and j differ only by `r (w_i - w_j) - (s_i - s_j) A` with
/// `w_k` the turned unit vertex; their starts' boxes (a given start, the start region's
/// bounding box within the walls) bound that difference per axis, and so each axis of A to
/// an interval (the pattern's scale relaxed to its range pair by pair). `INFINITY` when the
/// intervals exclude every A; zero where nothing closed-form applies (a free rotation,
/// unequal tumble lengths).
pub fn pivot_bound(inst: &Instance, choice: &Choice) -> f64 {
    let rot = inst.rotation_deg;
    let robots = &choice.robots;
    let t0 = robots.first().map_or(0.0, |r| r.tumble_length);
    if !rot.is_fixed() || robots.iter().any(|r| (r.tumble_length - t0).abs() > 1e-12) {
        return 0.0;
    }
    let u = heading_vector(rot.min);
    let (r_lo, r_hi) = (min_radius(inst), inst.radius.max);
    // Each start's box per axis.
    let boxes: Vec<[(f64, f64); 2]> = robots
        .iter()
        .enumerate()
        .map(|(i, robot)| {
            let h = Instance::rest_limit(inst.workspace, robot);
            let h = [h.x, h.y];
            match (inst.slots[i].start, inst.start_region) {
                (Some(p0), _) => [(p0.x, p0.x), (p0.y, p0.y)],
                (None, Some(region)) => {
                    let (lo, hi) = match region {
                        StartRegion::Rectangle { min, max } => (min, max),
                        StartRegion::Segment { from, to } => (
                            Point::new(from.x.min(to.x), from.y.min(to.y)),
                            Point::new(from.x.max(to.x), from.y.max(to.y)),
                        ),
                    };
                    [
                        (lo.x.max(-h[0]), hi.x.min(h[0])),
                        (lo.y.max(-h[1]), hi.y.min(h[1])),
                    ]
                }
                (None, None) => [(-h[0], h[0]), (-h[1], h[1])],
            }
        })
        .collect();
    let turned: Vec<Point> = choice
        .vertex_of
        .iter()
        .map(|&k| crate::plan::instance::similar(u, inst.vertices[k]))
        .collect();
    let mut least = [0.0f64; 2];
    for axis in 0..2 {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..robots.len() {
            for j in i + 1..robots.len() {
                let ds = robots[i].primary_separation() - robots[j].primary_separation();
                let d = turned[i][axis] - turned[j][axis];
                let (rd_lo, rd_hi) = ((r_lo * d).min(r_hi * d), (r_lo * d).max(r_hi * d));
                // ds A = r d - (p_i - p_j), p_i - p_j within the boxes' difference.
                let (bi, bj) = (boxes[i][axis], boxes[j][axis]);
                let (v_lo, v_hi) = (rd_lo - (bi.1 - bj.0), rd_hi - (bi.0 - bj.1));
                if ds.abs() < 1e-12 {
                    if v_lo > 1e-9 || v_hi < -1e-9 {
                        return f64::INFINITY;
                    }
                    continue;
                }
                let (a, b) = (v_lo / ds, v_hi / ds);
                lo = lo.max(a.min(b));
                hi = hi.min(a.max(b));
            }
        }
        if lo > hi + 1e-9 {
            return f64::INFINITY;
        }
        least[axis] = if lo > 0.0 {
            lo
        } else if hi < 0.0 {
            -hi
        } else {
            0.0
        };
    }
    // Slack for the solver's tolerances: the bound must not exceed the solved value.
    (inst.pivot_cost() * least[0].hypot(least[1]) * (1.0 - 1e-6) - 1e-6).max(0.0)
}

/// A choice's (or piece's) least `|A| / sin(theta_max / 2) + |B|` (steps) and `|B|` there.
fn relaxed_value(inst: &Instance, part: Part, error_sq: f64) -> Result<(f64, f64), BoundFailure> {
    solve(inst, part, error_sq, Goal::Relaxed).map(|r| (r.value, r.b_norm))
}
