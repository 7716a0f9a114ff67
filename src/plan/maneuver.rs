//! `maneuver`: planning around obstacles through convex free regions.
//!
//! The free workspace is covered by maximal obstacle-free boxes ([`regions`]). The discrete part
//! is a chain of boxes that overlap one another, and which leg of the motion (tumble, walk,
//! tumble, walk, tumble) runs in which box: both end stations of a leg lie in its box, so every
//! robot's straight motion stays in it. The continuous part is the same second-order cone
//! program as for patterns, with each station bounded to its boxes, solved by Clarabel for the
//! least time; the best chain wins. Robot choices (separations, assignment), where the problem
//! leaves any, come from the `relaxed` planner.

use super::choices::{self, assignment_is_free, open_slots};
use super::continuous::{self, Choice, Continuous, ContinuousFailure, LEG_KINDS};
use super::instance::Instance;
use super::regions::{self, Box2};
use super::relaxed::Relaxed;
use super::{Candidate, PlanError, Planner};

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
        Maneuver {
            max_chains: 400,
            inner: Box::new(Relaxed::default()),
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

/// Number of distinct boxes in a leg assignment (the chain's length).
fn distinct(boxes: &[Box2]) -> usize {
    1 + boxes.windows(2).filter(|w| w[0] != w[1]).count()
}

use continuous::better;

impl Planner for Maneuver {
    fn name(&self) -> &'static str {
        "maneuver"
    }

    fn plan(&self, inst: &Instance) -> Result<Candidate, PlanError> {
        let n = inst.n();
        let base = if open_slots(inst).is_empty() && !assignment_is_free(inst) {
            choices::choice(inst, &[], (0..n).collect())
        } else {
            self.inner.plan(inst)?.choice
        };
        if inst.obstacles.is_empty() {
            let sol = continuous::solve(inst, &base)?;
            return Ok(Candidate {
                choice: base,
                continuous: sol,
                step_bound: None,
                error_bound: None,
                exhaustive: false,
                notes: Vec::new(),
                alternatives: Vec::new(),
                stop: Default::default(),
            });
        }
        let margins: Vec<f64> = base.robots.iter().map(|r| inst.margin(r)).collect();
        let widest = margins.iter().cloned().fold(0.0, f64::max);
        let all = regions::free_boxes(&inst.workspace, &inst.obstacles);
        let (usable, narrow): (Vec<Box2>, Vec<Box2>) =
            all.into_iter().partition(|b| b.shrunk(widest).is_some());
        let narrow_note = || {
            narrow
                .iter()
                .map(|b| b.width())
                .fold(None, |m: Option<f64>, w| Some(m.map_or(w, |m| m.min(w))))
                .map(|w| format!("; the narrowest free passage is {w:.1} mm wide, the robots' footprints need {:.1} mm", 2.0 * widest))
                .unwrap_or_default()
        };
        // Boxes overlap when a station can lie in both for the widest robot.
        let adj: Vec<Vec<usize>> = (0..usable.len())
            .map(|i| {
                (0..usable.len())
                    .filter(|&j| j != i)
                    .filter(|&j| {
                        let (a, b) = (usable[i].shrunk(widest), usable[j].shrunk(widest));
                        matches!((a, b), (Some(a), Some(b)) if a.intersection(&b).is_some())
                    })
                    .collect()
            })
            .collect();
        // Chains start in a box holding every given start (any box when starts are designed).
        let holds_starts = |b: &Box2| {
            inst.slots.iter().zip(&margins).all(|(s, &m)| {
                s.start
                    .is_none_or(|p| b.shrunk(m).is_some_and(|bs| bs.contains(p, 1e-9)))
            })
        };
        let mut all_chains = Vec::new();
        for (i, b) in usable.iter().enumerate() {
            if holds_starts(b) {
                chains(&adj, i, LEG_KINDS.len(), &mut all_chains);
            }
        }
        if all_chains.is_empty() {
            return Err(PlanError::Infeasible(format!(
                "no obstacle-free region holds the starts with room for the footprints{}",
                narrow_note()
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
                    && c.leg_boxes
                        .as_ref()
                        .is_some_and(|b| distinct(b) < chain.len())
            }) {
                break;
            }
            for map in leg_maps(chain.len()) {
                if tried >= self.max_chains {
                    break 'search;
                }
                tried += 1;
                let choice = Choice {
                    leg_boxes: Some(map.iter().map(|&k| usable[chain[k]]).collect()),
                    ..base.clone()
                };
                match continuous::solve(inst, &choice) {
                    Ok(sol) => {
                        if best.as_ref().is_none_or(|(_, b)| better(&sol, b)) {
                            best = Some((choice, sol));
                        }
                    }
                    Err(ContinuousFailure::Infeasible(w) | ContinuousFailure::Solver(w)) => {
                        reason.get_or_insert(w);
                    }
                }
            }
        }
        let Some((choice, sol)) = best else {
            let detail = match (narrow_note(), reason) {
                (n, _) if !n.is_empty() => n,
                (_, Some(r)) => format!(" ({r})"),
                _ => String::new(),
            };
            return Err(PlanError::Infeasible(format!(
                "no chain of obstacle-free regions joins the starts to the targets with room for the footprints{detail}"
            )));
        };
        if sol.error_sq > 0.0 {
            // Out of exact reach only because of the obstacles: no plan, and say why.
            let free = continuous::solve(inst, &base).ok();
            if free.is_some_and(|f| f.error_sq == 0.0) {
                let rms = (sol.error_sq / n as f64).sqrt();
                return Err(PlanError::Infeasible(format!(
                    "the obstacles block every exact plan (the best stays {rms:.1} mm RMS from the targets){}",
                    narrow_note()
                )));
            }
        }
        let notes = vec![format!("{tried} region chains tried")];
        Ok(Candidate {
            choice,
            continuous: sol,
            step_bound: None,
            error_bound: None,
            exhaustive: false,
            notes,
            alternatives: Vec::new(),
            stop: Default::default(),
        })
    }
}
