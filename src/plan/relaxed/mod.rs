//! `relaxed`: a convex relaxation of the discrete choices, rounded and repaired.
//!
//! Which kind fills an open slot enters the final positions as `s_i A`, bilinear in the choice
//! and in A; which vertex a slot takes enters as `M(m) v_k`, bilinear in the assignment and in
//! the pose m. Both are made convex the same way: the direction of A (and of m) is confined to
//! a sector, where it is a nonnegative combination `a1 u1 + a2 u2` of the sector's edges, and
//! the products of the choice weights with a1 and a2 become variables of their own
//! (`mu_ij = lambda_ij a1`, the perspective of the Birkhoff polytope). Every discrete choice is
//! feasible in the sector holding its A (and m), so the least objective over the sectors is a
//! lower bound over all choices. The best sectors' weights are rounded (kinds by shortest
//! augmenting paths over the kinds, vertices by the Hungarian method),
//! the continuous part is re-solved for the rounded choice (the repair), and pairwise swaps
//! improve it while they help. For small swarms whose exact plan is still above the
//! relaxation's bound (or when every rounding fails), the choices are then taken as `exact`
//! takes them, in the order of their own bound programs, until those pass the plan or a
//! budget of solves is spent: the rounding's weights can point far from the best choice when
//! the robots' distances decide it (the relaxation does not see them). Swarms of 4 to 6 robots
//! with given starts that no choice takes exactly to the targets are planned as `exact` plans them:
//! each choice's least error, in the order of a closed-form floor that prunes most of them,
//! costs less there than the rounding and its moves, which can stop far from the most accurate
//! choice.

mod relaxation;
mod search;

use super::choices::{self, assignment_is_free, open_slots, Choice};
use super::continuous::{self, Continuous};
use super::enumeration;
use super::instance::Instance;
use super::pose::EXACT_ERROR_SQ;
use super::settings::{at_most, SettingsError, MAX_RUNNERS_UP};
use super::{Candidate, Pass, PlanError, Planner, Stop};
use crate::robot::Robot;
use continuous::better;
use relaxation::{relax_all, relax_lazily, round, Fixings, Sectors};
use search::{dive, evaluate, evaluate_against, failure, fixed_choice};

/// Settings of the relaxed planner, each with its default; [`Relaxed::validate`] checks them.
#[derive(Debug, Clone)]
pub struct Relaxed {
    /// Runners-up handed on to be made in whole steps, at most [`MAX_RUNNERS_UP`]. Default 3.
    pub runners_up: usize,
    /// Largest swarm whose exact plan, when it is still more than [`GAP_TOLERANCE`] above the
    /// relaxation's bound after the search, is checked against the other choices in the
    /// order of their own bound programs (as `exact` takes them) until their bounds pass it;
    /// and whose exact choice's neighbours are runners-up, every runner-up made in whole
    /// steps and shortened. At most [`super::exact::MAX_ROBOTS`]; 0 turns that off.
    /// Default 6.
    pub best_first_up_to: usize,
    /// Largest swarm the planner dives for (branches on the discrete choices); larger ones
    /// only round. Default 12.
    pub dive_max_robots: usize,
}

impl Default for Relaxed {
    fn default() -> Self {
        Relaxed {
            runners_up: 3,
            best_first_up_to: 6,
            dive_max_robots: 12,
        }
    }
}

impl Relaxed {
    /// Whether every setting is within its documented range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        at_most("runners_up", self.runners_up, MAX_RUNNERS_UP)?;
        at_most(
            "best_first_up_to",
            self.best_first_up_to,
            super::exact::MAX_ROBOTS,
        )
    }
}

/// Sectors the full circle of directions is split into (each < 180 degrees).
const SECTORS: usize = 8;
/// Sectors whose solutions are rounded and repaired.
const ROUNDED: usize = 2;
/// Swarms of at most this many robots round every sector instead.
const ROUND_EVERY_SECTOR_UP_TO: usize = 6;
/// Most continuous re-solves spent on pairwise swaps and on exchanging a robot's kind for
/// another the inventory holds.
const SWAP_BUDGET: usize = 40;
/// A plan within this relative distance of the relaxation's bound closes the gap (no dive,
/// no swaps; an approximate plan of up to `best_first_up_to` robots is still swapped for one
/// of as little error in less time, which its error bound does not cover).
const GAP_TOLERANCE: f64 = 0.01;
/// Relaxations a dive may solve, per robot (plus one).
const DIVE_SOLVES_PER_ROBOT: usize = 4;
/// Largest swarm whose plans are always also tried as whole-step variants; larger swarms get
/// them only when none of the planner's own plans verifies: made always, they cost much
/// planning time and seldom change a plan once the programs are presolved
/// ([`crate::plan::instance::PRESOLVE_ABOVE`]).
const VARIANTS_UP_TO: usize = 50;
/// Most choices the best-first check lists (the first of `exact`'s list).
const BEST_FIRST_CHOICES: usize = 20_000;
/// Most bound programs the best-first check solves.
const BEST_FIRST_BOUNDS: usize = 1_000;
/// Most continuous solves the best-first check makes.
const BEST_FIRST_SOLVES: usize = 40;
/// Smallest swarm with given starts (up to `best_first_up_to` robots) that is planned as
/// `exact` plans it when no choice reaches the targets exactly: from 4 robots the rounding
/// and its moves can stop well above `exact`'s error; below, they are faster and about as
/// accurate as `exact`'s enumeration, whose linearised error solves can stop higher there.
const LEAST_ERRORS_FROM: usize = 4;

/// Up to three runners-up from `pool`: distinct from `chosen`, of its error class, best time
/// first.
fn runners_up(
    mut pool: Vec<(Choice, Continuous)>,
    chosen: &Choice,
    sol: &Continuous,
    keep: usize,
) -> Vec<(Choice, Continuous)> {
    pool.retain(|(c, s)| c != chosen && s.error_sq <= sol.error_sq * (1.0 + 1e-6) + EXACT_ERROR_SQ);
    pool.sort_by(|a, b| a.1.time_steps.total_cmp(&b.1.time_steps));
    pool.dedup_by(|a, b| a.0 == b.0);
    pool.truncate(keep);
    pool
}

/// The choices one move from `choice`: a robot's kind exchanged for one the inventory still
/// holds; two robots of different kinds exchanging them; two robots exchanging their vertices
/// (with a free assignment).
fn neighbours(inst: &Instance, choice: &Choice, open: &[usize], assign: bool) -> Vec<Choice> {
    let mut out = Vec::new();
    for &i in open {
        for (k, kind) in inst.kinds.iter().enumerate() {
            let held = choice
                .robots
                .iter()
                .filter(|r| same_kind(r, &kind.prototype))
                .count();
            if !same_kind(&choice.robots[i], &kind.prototype) && held < kind.count {
                let mut c = choice.clone();
                c.robots[i] = choices::robot_of_kind(inst, i, k);
                out.push(c);
            }
        }
    }
    let n = choice.robots.len();
    for i in 0..n {
        for j in i + 1..n {
            let kinds_differ = inst.slots[i].robot.is_none()
                && inst.slots[j].robot.is_none()
                && choice.robots[i].pivot_separations != choice.robots[j].pivot_separations;
            if kinds_differ {
                let mut c = choice.clone();
                let (ri, rj) = (c.robots[i].clone(), c.robots[j].clone());
                c.robots[i] = Robot {
                    name: ri.name.clone(),
                    ..rj
                };
                c.robots[j] = Robot {
                    name: rj.name.clone(),
                    ..ri
                };
                out.push(c);
            }
            if assign {
                let mut c = choice.clone();
                c.vertex_of.swap(i, j);
                out.push(c);
            }
        }
    }
    out
}

/// Whether `robot` is of the inventory kind `prototype` (same separations and tumble length).
fn same_kind(robot: &Robot, prototype: &Robot) -> bool {
    robot.pivot_separations == prototype.pivot_separations
        && robot.tumble_length == prototype.tumble_length
        && robot.footprint == prototype.footprint
}

impl Relaxed {
    /// A better exact choice than `incumbent`'s (any feasible one without it) among all
    /// choices, taken in the order of their bound programs until those pass the incumbent or
    /// the budget is spent.
    fn best_first(
        &self,
        inst: &Instance,
        incumbent: Option<&Continuous>,
    ) -> Option<(Choice, Continuous)> {
        if !continuous::first_round_relaxes(inst) {
            return None;
        }
        let (all, _) = enumeration::all_choices(inst, BEST_FIRST_CHOICES);
        let refs: Vec<&Choice> = all.iter().collect();
        let mut order = enumeration::BoundOrder::new(inst, &refs, true);
        let surcharge = 1.0 + continuous::OPTIONAL_SURCHARGE;
        let mut best: Option<(Choice, Continuous)> = None;
        let mut solves = 0;
        while let Some((j, value)) = order.next(inst) {
            let to_beat = best.as_ref().map(|b| &b.1).or(incumbent);
            let passed =
                |t: &Continuous| value.is_some_and(|v| v - 1e-6 > t.time_steps * surcharge + 1e-9);
            if to_beat.is_some_and(passed)
                || solves >= BEST_FIRST_SOLVES
                || order.solved() > BEST_FIRST_BOUNDS
                || inst.out_of_time()
            {
                break;
            }
            solves += 1;
            let found = match to_beat {
                Some(t) => evaluate_against(inst, refs[j], t).filter(|s| better(s, t)),
                None => evaluate(inst, refs[j]),
            };
            if let Some(s) = found {
                best = Some((refs[j].clone(), s));
            }
        }
        best
    }
}

impl Planner for Relaxed {
    fn name(&self) -> &'static str {
        "relaxed"
    }

    fn whole_step_variants(&self) -> Option<usize> {
        Some(VARIANTS_UP_TO)
    }

    fn refuses(&self, _inst: &Instance) -> Option<PlanError> {
        self.validate()
            .err()
            .map(|e| PlanError::Failed(e.to_string()))
    }

    /// The fast planner: its bounds count steps and leave proving a turn to exact, and a
    /// core plan within a step of the core's bound is taken without the older path.
    fn thorough(&self) -> bool {
        false
    }

    /// For swarms of up to `best_first_up_to` robots, every runner-up (as `exact`): whole
    /// steps and shortening can reorder choices whose continuous times are close.
    fn shortened(&self, n: usize) -> usize {
        if n <= self.best_first_up_to {
            1 + self.runners_up
        } else {
            1
        }
    }

    /// With obstacles and no discrete choice, the default maneuver planner's plan.
    fn same_plan_as(&self, problem: &crate::problem::Problem) -> Option<&'static str> {
        super::plans_as_maneuver(self, problem).map(|_| "maneuver")
    }

    fn plans_around_obstacles(&self) -> bool {
        true
    }

    fn plan(&self, inst: &Instance) -> Result<Candidate, PlanError> {
        if let Some(e) = self.refuses(inst) {
            return Err(e);
        }
        let n = inst.n();
        let open = open_slots(inst);
        if open.len() > inst.kinds.iter().map(|k| k.count).sum::<usize>() {
            return Err(PlanError::Infeasible(
                "more robots need a pivot separation than the inventory holds".into(),
            ));
        }
        let assign = assignment_is_free(inst);
        if open.is_empty() && !assign {
            // No discrete choice: the continuous solve is the whole plan.
            let choice = choices::choice(inst, &[], (0..n).collect());
            let (error_sq, state) = continuous::min_error(inst, &choice)?;
            let exhaustive = state.is_convex();
            let sol = continuous::min_time(inst, &choice, error_sq, state)?;
            let step_bound = super::bound::step_bound(inst, &choice, sol.error_sq).ok();
            return Ok(Candidate {
                choice,
                continuous: sol,
                step_bound,
                error_bound: exhaustive.then_some(error_sq),
                exhaustive,
                notes: Vec::new(),
                alternatives: Vec::new(),
                stop: Stop::Complete,
                passes: vec![Pass::Single],
            });
        }
        // Given starts, 4 to 6 robots by default, and no choice reaching the targets exactly: every
        // choice's least error, taken in the order of its closed-form floor and pruned by it,
        // costs less than the rounding and its moves, which can stop far from the most
        // accurate choice; then the plan is exact's.
        if (LEAST_ERRORS_FROM..=self.best_first_up_to).contains(&n)
            && inst.slots.iter().any(|s| s.start.is_some())
        {
            let (all, whole) = enumeration::all_choices(inst, BEST_FIRST_CHOICES);
            let least = enumeration::least_errors(inst, &all, f64::INFINITY);
            let min = (least.0.iter().flatten())
                .filter_map(|r| r.as_ref().ok())
                .map(|(e, _)| *e)
                .fold(f64::INFINITY, f64::min);
            if min.is_finite() && min > EXACT_ERROR_SQ && !inst.out_of_time() {
                // Should it fail, the rounding below may still find a plan.
                if let Ok(mut cand) =
                    enumeration::candidate(inst, (&all, whole), least, self.runners_up)
                {
                    cand.notes.push(
                        "no choice reaches the targets exactly: the plan is exact's (every choice's least error solved, or bounded above the least by its closed-form floor)".into(),
                    );
                    return Ok(cand);
                }
            }
        }
        let sec = Sectors::new(inst, SECTORS);
        let equal_tumbles = {
            let ts: Vec<f64> = inst
                .kinds
                .iter()
                .map(|k| k.prototype.tumble_length)
                .collect();
            open.is_empty() || ts.iter().all(|&t| (t - ts[0]).abs() < 1e-12)
        };
        // Past the swarms whose every sector is rounded, designed starts under a fixed
        // assignment solve only the sectors that can be among the best.
        let rounded = if n <= ROUND_EVERY_SECTOR_UP_TO {
            usize::MAX
        } else {
            ROUNDED
        };
        let lazy = rounded != usize::MAX && !assign && inst.slots.iter().all(|s| s.start.is_none());
        let (relaxations, unsolved_bound) = if lazy {
            relax_lazily(inst, &Fixings::none(inst), &sec, rounded)
        } else {
            (relax_all(inst, &Fixings::none(inst), &sec), None)
        };
        if relaxations.is_empty() {
            return Err(PlanError::Infeasible(
                "the relaxation is infeasible: no choice of separations, assignment and pose meets the start region, workspace and pose bounds".into(),
            ));
        }
        // Lower bounds over all choices: the least error over the sectors, and, when some
        // sector is exact, the least time among exact sectors.
        let error_bound = relaxations
            .iter()
            .map(|r| r.error_sq)
            .fold(f64::INFINITY, f64::min);
        let time_bound = relaxations[0]
            .time
            .map(|t| unsolved_bound.map_or(t, |b| t.min(b)));
        // Round the best sectors directly; dive for small swarms when that leaves a gap.
        let mut best: Option<(Choice, Continuous)> = None;
        // The pass that found `best`.
        let mut found_by = Pass::Rounding;
        // Every feasible rounding goes to the pool of runners-up as well.
        let mut pool: Vec<(Choice, Continuous)> = Vec::new();
        let mut consider = |choice: Choice, best: &mut Option<(Choice, Continuous)>| {
            if let Some(sol) = evaluate(inst, &choice) {
                let improves = best.as_ref().is_none_or(|(_, b)| better(&sol, b));
                if improves {
                    *best = Some((choice.clone(), sol.clone()));
                }
                pool.push((choice, sol));
                improves
            } else {
                false
            }
        };
        // Small swarms can afford to round every sector's solution.
        for r in relaxations.iter().take(rounded) {
            consider(round(inst, r), &mut best);
        }
        let closes_gap = |b: &Option<(Choice, Continuous)>| {
            b.as_ref().is_some_and(|(_, s)| match time_bound {
                Some(t) if s.error_sq == 0.0 => s.time_steps <= t * (1.0 + GAP_TOLERANCE) + 1e-9,
                _ => s.error_sq <= error_bound * (1.0 + GAP_TOLERANCE) + 1e-9,
            })
        };
        // Each improvement below runs only while the budget lasts.
        let mut stop = Stop::Complete;
        let mut time_left = || {
            if inst.out_of_time() {
                stop = Stop::Budget;
            }
            stop == Stop::Complete
        };
        if !closes_gap(&best) && n <= self.dive_max_robots && time_left() {
            if let Some(fix) = dive(inst, &sec, DIVE_SOLVES_PER_ROBOT * (n + 1)) {
                if consider(fixed_choice(inst, &fix), &mut best) {
                    found_by = Pass::Dive;
                }
            }
        }
        if best.is_none() && n <= self.best_first_up_to && time_left() {
            best = self.best_first(inst, None);
            found_by = Pass::BestFirst;
        }
        let mut passes = vec![found_by];
        let Some((mut choice, mut sol)) = best else {
            let why = failure(inst, &round(inst, &relaxations[0]));
            // A heuristic's failure proves nothing: reported as failed, not infeasible.
            return Err(PlanError::Failed(format!(
                "every rounded choice fails: {why}"
            )));
        };
        // Local search over the neighbours (first improvement), within the budget, unless the
        // bound is met. An approximate plan's bound is its error's alone: in small swarms the
        // search goes on for shorter plans of as little error (two vertices swapped can keep
        // the error and shorten the plan), and the choice that met the bound stays an option,
        // for when what the search finds fails in whole steps (a choice of less error can
        // still give a plan that leaves the workspace).
        let error_only = sol.error_sq > 0.0 && n <= self.best_first_up_to;
        let met = closes_gap(&Some((choice.clone(), sol.clone())));
        let fallback = (met && error_only).then(|| (choice.clone(), sol.clone()));
        let mut budget = if met && !error_only { 0 } else { SWAP_BUDGET };
        let mut improved = true;
        while improved && budget > 0 && time_left() {
            improved = false;
            for c in neighbours(inst, &choice, &open, assign) {
                if budget == 0 {
                    break;
                }
                budget -= 1;
                if let Some(s) = evaluate_against(inst, &c, &sol) {
                    if better(&s, &sol) {
                        (choice, sol) = (c, s);
                        improved = true;
                        if !passes.contains(&Pass::Swaps) {
                            passes.push(Pass::Swaps);
                        }
                        break;
                    }
                }
            }
        }
        let exact = sol.error_sq == 0.0;
        // Small swarms: the exact choice's neighbours join the pool of runners-up (the best by
        // time are made in whole steps, which can make one of them shorter).
        if exact && n <= self.best_first_up_to && time_left() {
            for c in neighbours(inst, &choice, &open, assign) {
                if let Some(s) = evaluate(inst, &c) {
                    pool.push((c, s));
                }
            }
        }
        if exact && n <= self.best_first_up_to && !closes_gap(&Some((choice.clone(), sol.clone())))
        {
            if let Some(found) = self.best_first(inst, Some(&sol)) {
                (choice, sol) = found;
                passes = vec![Pass::BestFirst];
            }
        }
        // The relaxation covers every choice: its least time (w |A| + |B|, in steps) rounded
        // up bounds the primitives of every exact plan; its least error bounds every plan's.
        let bounds_hold = equal_tumbles && stop == Stop::Complete;
        let step_bound = time_bound
            .filter(|_| bounds_hold && exact)
            .map(|t| (t - 1e-6).ceil().max(0.0) as usize);
        let error_bound = bounds_hold.then_some(error_bound);
        let mut notes = Vec::new();
        if stop == Stop::Budget {
            notes.push("the budget ran out before the search ended".into());
        }
        if !equal_tumbles {
            notes.push("inventory kinds differ in tumble length: the relaxation uses their mean, so it proves no bound".into());
        }
        // The least error over all choices is proven when the plan meets the relaxation's.
        let exhaustive =
            error_bound.is_some_and(|lb| sol.error_sq <= lb * (1.0 + 1e-6) + EXACT_ERROR_SQ);
        let mut alternatives = runners_up(pool, &choice, &sol, self.runners_up);
        if let Some((c, s)) = fallback.filter(|(c, _)| *c != choice) {
            if alternatives.iter().all(|(a, _)| *a != c) {
                alternatives.push((c, s));
            }
        }
        Ok(Candidate {
            choice,
            continuous: sol,
            step_bound,
            error_bound,
            exhaustive,
            alternatives,
            notes,
            stop,
            passes,
        })
    }
}
