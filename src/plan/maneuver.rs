//! `maneuver`: planning around obstacles through convex free regions.
//!
//! The free workspace is covered by maximal obstacle-free boxes ([`regions`]). The discrete part
//! is a chain of boxes that overlap one another, and which leg of the motion (tumble, walk,
//! tumble, walk, tumble) runs in which box: both end stations of a leg lie in its box, so every
//! robot's straight motion stays in it. The continuous part is the same second-order cone
//! program as for patterns, with each station bounded to its boxes, solved by Clarabel for the
//! least time; the best chain wins. Robot choices (separations, assignment), where the problem
//! leaves any, come from the `relaxed` planner.

use super::choices::{self, assignment_is_free, open_slots, Choice};
use super::continuous::{self, Continuous, ContinuousFailure, LEG_KINDS};
use super::instance::Instance;
use super::pose;
use super::regions::{self, Box2, LegRegion};
use super::relaxed::Relaxed;
use super::{Candidate, PlanError, Planner};
use crate::geometry::Point;
use crate::robot::Footprint;

/// Settings of the maneuver planner.
pub struct Maneuver {
    /// Most box chains (with their leg assignments) solved. Default 400.
    pub max_chains: usize,
    /// The planner that makes the discrete choices (separations, assignment) before the
    /// obstacles are planned around. Default [`Relaxed`].
    pub inner: Box<dyn Planner>,
}

impl Default for Maneuver {
    fn default() -> Self {
        Maneuver::around(Relaxed::default())
    }
}

/// Most box chains solved by default.
pub const MAX_CHAINS: usize = 400;

impl Maneuver {
    /// Around the obstacles, with the discrete choices of `inner` (which plans without them).
    pub fn around(inner: impl Planner + 'static) -> Maneuver {
        Maneuver {
            max_chains: MAX_CHAINS,
            inner: Box::new(inner),
        }
    }
}

/// Every simple chain of overlapping boxes from `from`, at most `len` long.
fn chains(adj: &[Vec<usize>], from: usize, len: usize, out: &mut Vec<Vec<usize>>) {
    fn go(adj: &[Vec<usize>], path: &mut Vec<usize>, len: usize, out: &mut Vec<Vec<usize>>) {
        out.push(path.clone());
        if path.len() == len {
            return;
        }
        let last = *path.last().expect("non-empty");
        for &next in &adj[last] {
            if !path.contains(&next) {
                path.push(next);
                go(adj, path, len, out);
                path.pop();
            }
        }
    }
    go(adj, &mut vec![from], len, out);
}

/// Ways to run the legs along a chain of `m` boxes: leg k in chain position idx[k], starting at
/// 0, ending at m - 1, moving on by at most one per leg.
fn leg_maps(m: usize) -> Vec<Vec<usize>> {
    let legs = LEG_KINDS.len();
    let mut out = Vec::new();
    for mask in 0u32..(1 << (legs - 1)) {
        if mask.count_ones() as usize != m - 1 {
            continue;
        }
        let mut idx = vec![0usize; legs];
        for k in 1..legs {
            idx[k] = idx[k - 1] + ((mask >> (k - 1)) & 1) as usize;
        }
        out.push(idx);
    }
    out
}

/// Number of distinct regions in a leg assignment (the chain's length).
fn distinct(regions: &[LegRegion]) -> usize {
    1 + regions.windows(2).filter(|w| w[0] != w[1]).count()
}

/// Why no plan exists, when the obstacles prove it: a robot with a given start whose every
/// possible target lies in another part of the free space than its start, for the narrowest
/// body it may have ([`regions::connected`]).
fn cut_off(inst: &Instance, base: &Choice) -> Option<String> {
    let fixed = inst.pose_fixed() && inst.centre.x.is_fixed() && inst.centre.y.is_fixed();
    if !fixed {
        return None;
    }
    let (c, m) = (
        Point::new(inst.centre.x.min, inst.centre.y.min),
        Instance::pose(inst.radius.min, inst.rotation_deg.min),
    );
    let narrowest_kind = inst
        .kinds
        .iter()
        .map(|k| k.prototype.footprint.width)
        .fold(f64::INFINITY, f64::min);
    let clearance = inst.limits.obstacle_clearance_mm;
    for (i, slot) in inst.slots.iter().enumerate() {
        let Some(start) = slot.start else { continue };
        let width = match &slot.robot {
            Some(r) => r.footprint.width,
            None => narrowest_kind,
        };
        let radius = width / 2.0 + clearance;
        let vertices: Vec<usize> = if inst.assignment_free {
            (0..inst.n()).collect()
        } else {
            vec![base.vertex_of[i]]
        };
        let reachable = vertices.iter().any(|&k| {
            regions::connected(
                &inst.workspace,
                &inst.obstacles,
                radius,
                start,
                inst.target(k, c, m),
            )
        });
        if !reachable {
            let gaps = regions::gaps_below(&inst.obstacles, 2.0 * radius);
            return Some(format!(
                "robot '{}' cannot reach its target: a body {width} mm wide, {clearance} mm clear of the obstacles, needs passages {:.2} mm wide, and every way from its start is closed{}",
                slot.name,
                2.0 * radius,
                if gaps.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", gaps.join(", "))
                }
            ));
        }
    }
    None
}

use continuous::better;

impl Planner for Maneuver {
    fn name(&self) -> &'static str {
        "maneuver"
    }

    fn shortened(&self, n: usize) -> usize {
        self.inner.shortened(n)
    }

    fn whole_step_variants(&self) -> Option<usize> {
        self.inner.whole_step_variants()
    }

    fn thorough(&self) -> bool {
        self.inner.thorough()
    }

    /// With no obstacles, the plan is the inner planner's.
    fn same_plan_as(&self, problem: &crate::problem::Problem) -> Option<&'static str> {
        problem.obstacles.is_empty().then(|| self.inner.name())
    }

    fn plan(&self, inst: &Instance) -> Result<Candidate, PlanError> {
        if inst.obstacles.is_empty() {
            let mut plan = self.inner.plan(inst)?;
            let note = format!("no obstacles: {}'s plan", self.inner.name());
            plan.notes.insert(0, note);
            return Ok(plan);
        }
        plan_around(self.inner.as_ref(), inst, self.max_chains)
    }
}

/// The plan of an obstacle problem: the discrete choices of `inner` made without the
/// obstacles, then the best of up to `max_chains` chains of free regions.
pub fn plan_around(
    inner: &dyn Planner,
    inst: &Instance,
    max_chains: usize,
) -> Result<Candidate, PlanError> {
    let n = inst.n();
    // The discrete choices, made without the obstacles.
    let inner = if open_slots(inst).is_empty() && !assignment_is_free(inst) {
        None
    } else {
        let mut clear = inst.clone();
        clear.obstacles.clear();
        Some(inner.plan(&clear)?)
    };
    let base = match &inner {
        Some(c) => c.choice.clone(),
        None => choices::choice(inst, &[], (0..n).collect()),
    };
    let margins: Vec<f64> = base.robots.iter().map(|r| inst.margin(r)).collect();
    let footprints: Vec<Footprint> = base.robots.iter().map(|r| r.footprint).collect();
    let clearance = inst.limits.obstacle_clearance_mm;
    let mut usable: Vec<LegRegion> = Vec::new();
    let mut narrow: Vec<Box2> = Vec::new();
    for b in regions::free_boxes(&inst.workspace, &inst.obstacles, clearance) {
        match LegRegion::classify(b, &footprints, &margins) {
            Some(r) => usable.push(r),
            None => narrow.push(b),
        }
    }
    let centre_boxes = |r: &LegRegion| -> Vec<Option<Box2>> {
        footprints
            .iter()
            .zip(&margins)
            .map(|(&f, &m)| r.centre_box(f, m))
            .collect()
    };
    let boxes: Vec<Vec<Option<Box2>>> = usable.iter().map(centre_boxes).collect();
    // Regions meet when every robot's station can lie in both; two passages only through
    // an open region, where the robots can turn.
    let adj: Vec<Vec<usize>> = (0..usable.len())
        .map(|i| {
            (0..usable.len())
                .filter(|&j| j != i)
                .filter(|&j| usable[i].passage.is_none() || usable[j].passage.is_none())
                .filter(|&j| {
                    boxes[i].iter().zip(&boxes[j]).all(|(a, b)| {
                        matches!((a, b), (Some(a), Some(b)) if a.intersection(b).is_some())
                    })
                })
                .collect()
        })
        .collect();
    // Chains start in an open region holding every given start (any open region when
    // starts are designed).
    let holds_starts = |k: usize| {
        usable[k].passage.is_none()
            && inst.slots.iter().zip(&boxes[k]).all(|(s, b)| {
                s.start
                    .is_none_or(|p| b.is_some_and(|b| b.contains(p, 1e-9)))
            })
    };
    let mut all_chains = Vec::new();
    for k in (0..usable.len()).filter(|&k| holds_starts(k)) {
        chains(&adj, k, LEG_KINDS.len(), &mut all_chains);
    }
    if all_chains.is_empty() {
        return Err(PlanError::Failed(format!(
            "no obstacle-free region holds the starts with room for the footprints to turn ({} mm from every obstacle)",
            clearance
        )));
    }
    // Shorter chains first: fewer regions, fewer legs that must bend.
    all_chains.sort_by_key(|c| c.len());
    let mut best: Option<(Choice, Continuous)> = None;
    let mut tried = 0;
    let mut reason = None;
    'search: for chain in &all_chains {
        // Once a chain works, longer chains only add bends.
        if best.as_ref().is_some_and(|(c, s)| {
            s.error_sq == 0.0
                && c.leg_regions
                    .as_ref()
                    .is_some_and(|r| distinct(r) < chain.len())
        }) {
            break;
        }
        for map in leg_maps(chain.len()) {
            if tried >= max_chains {
                break 'search;
            }
            tried += 1;
            let choice = Choice {
                leg_regions: Some(map.iter().map(|&k| usable[chain[k]]).collect()),
                ..base.clone()
            };
            // Past the best so far, a chain's time solve stops at its first round.
            let solved = match &best {
                Some((_, incumbent)) => continuous::solve_against(inst, &choice, incumbent),
                None => continuous::solve(inst, &choice).map(Some),
            };
            match solved {
                Ok(Some(sol)) => {
                    if best.as_ref().is_none_or(|(_, b)| better(&sol, b)) {
                        best = Some((choice, sol));
                    }
                }
                Ok(None) => {}
                Err(ContinuousFailure::Infeasible(w) | ContinuousFailure::Unproven(w)) => {
                    reason.get_or_insert(w);
                }
            }
        }
    }
    let narrowest = narrow
        .iter()
        .map(|b| b.width() + 2.0 * clearance)
        .fold(None, |m: Option<f64>, w| Some(m.map_or(w, |m| m.min(w))));
    let what_was_tried = |outcome: &str| {
        let mut why = format!("{outcome} ({tried} chains of free regions tried");
        if let Some(w) = narrowest {
            why += &format!(
                "; the narrowest free passage, {w:.1} mm wide, is too narrow for the footprints"
            );
        }
        if let Some(r) = &reason {
            why += &format!("; {r}");
        }
        why + ")"
    };
    let Some((choice, sol)) = best else {
        if let Some(why) = cut_off(inst, &base) {
            return Err(PlanError::Infeasible(why));
        }
        return Err(PlanError::Failed(what_was_tried(
            "no chain of obstacle-free regions joins the starts to the targets",
        )));
    };
    if sol.error_sq > pose::EXACT_ERROR_SQ {
        // Out of exact reach only because of the obstacles: no plan, and say why.
        let free = continuous::solve(inst, &base).ok();
        if free.is_some_and(|f| f.error_sq <= pose::EXACT_ERROR_SQ) {
            if let Some(why) = cut_off(inst, &base) {
                return Err(PlanError::Infeasible(why));
            }
            let rms = (sol.error_sq / n as f64).sqrt();
            return Err(PlanError::Failed(what_was_tried(&format!(
                "every chain of free regions tried stays {rms:.1} mm RMS from targets reachable without the obstacles"
            ))));
        }
    }
    let notes = vec![format!("{tried} region chains tried")];
    // Obstacles only take plans away: the inner planner's bounds without them still hold,
    // its step bound for plans as accurate as its own.
    let tol = pose::EXACT_ERROR_SQ;
    let mut passes = inner.as_ref().map_or(Vec::new(), |c| c.passes.clone());
    passes.push(super::Pass::FreeRegions);
    let (step_bound, error_bound) = inner.map_or((None, None), |c| {
        let as_accurate = sol.error_sq <= c.continuous.error_sq * (1.0 + 1e-6) + tol;
        (c.step_bound.filter(|_| as_accurate), c.error_bound)
    });
    Ok(Candidate {
        choice,
        continuous: sol,
        step_bound,
        error_bound,
        exhaustive: false,
        notes,
        alternatives: Vec::new(),
        stop: Default::default(),
        passes,
    })
}
