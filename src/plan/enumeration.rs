//! Every discrete choice, taken in order: the enumeration of kinds for open slots and
//! assignments, each choice's least error, and the best plan over them, with bounds where the
//! list is whole. `exact` is this over every choice; `relaxed` takes it for small swarms.

use super::choices::{self, assignment_is_free, open_slots, Choice};
use super::continuous::{self, Continuous, ContinuousFailure};
use super::instance::Instance;
use super::pose::EXACT_ERROR_SQ;
use super::{bound, Candidate, PlanError};
use rayon::prelude::*;

/// Every discrete choice of `inst`, at most `limit`; the flag says whether the list is whole.
/// With a free assignment to a pattern whose rotation symmetry the pose range allows, only
/// one assignment of each orbit is listed (the least of its turned images): the others are
/// the same plans at turned poses.
pub fn all_choices(inst: &Instance, limit: usize) -> (Vec<Choice>, bool) {
    let n = inst.n();
    let counts: Vec<usize> = inst.kinds.iter().map(|k| k.count).collect();
    let kinds = choices::kind_sequences(&counts, open_slots(inst).len(), limit + 1);
    let perms = if assignment_is_free(inst) {
        let all = (1..=n).try_fold(1usize, |f, k| f.checked_mul(k));
        match bound::symmetry(inst) {
            // Every orbit's least member, when the whole list is at most n times the limit.
            Some(sym) if all.is_some_and(|all| all <= (limit + 1).saturating_mul(n)) => {
                let mut perms = choices::permutations(n, usize::MAX);
                perms.retain(|p| least_of_orbit(p, &sym.image));
                perms
            }
            _ => choices::permutations(n, limit + 1),
        }
    } else {
        vec![(0..n).collect()]
    };
    let mut out = Vec::new();
    'outer: for perm in &perms {
        for ks in &kinds {
            if out.len() > limit {
                break 'outer;
            }
            out.push(choices::choice(inst, ks, perm.clone()));
        }
    }
    let whole = out.len() <= limit;
    out.truncate(limit);
    (out, whole)
}

/// Whether the assignment `vertex_of` is no greater (lexicographically) than its images
/// under every power of the vertex map `image`.
fn least_of_orbit(vertex_of: &[usize], image: &[usize]) -> bool {
    let mut turned = vertex_of.to_vec();
    for _ in 1..image.len() {
        turned.iter_mut().for_each(|v| *v = image[*v]);
        if turned.as_slice() < vertex_of {
            return false;
        }
    }
    true
}

/// The best of a list of choices.
pub struct Best {
    pub choice: Choice,
    pub solution: Continuous,
    /// Whether every continuous solve was convex.
    pub convex: bool,
    /// The next best choices by time.
    pub runners_up: Vec<(Choice, Continuous)>,
    /// Whether the budget cut the enumeration short.
    pub cut: bool,
    /// The least squared error over the choices (zero when exact), when every choice's least
    /// error was solved convexly.
    pub error_bound: Option<f64>,
    /// The least primitives of any plan as accurate as the best over the choices
    /// ([`bound::least_step_bound`]), when the enumeration ran to its end and proved it.
    pub step_bound: Option<usize>,
}

/// A choice's least error (mm^2) and the linearisation it needed, or why there is none.
pub(crate) type LeastError = Result<(f64, continuous::Linearisation), ContinuousFailure>;

/// Per choice its least error (`None`: not solved), and whether it was pruned.
pub(crate) type LeastErrors = (Vec<Option<LeastError>>, Vec<bool>);

/// Each choice's least error ([`continuous::min_error`]), solved in parallel in the order of
/// their closed-form floors ([`continuous::error_floor_sq`]) until the next floor is above the
/// least error found (or `known`, a least error already reached): the rest are marked pruned,
/// as no plan of theirs can be as accurate. `None` for a choice pruned or not solved before
/// the budget ran out.
pub(crate) fn least_errors(inst: &Instance, choices: &[Choice], known: f64) -> LeastErrors {
    let floors: Vec<f64> = choices
        .par_iter()
        .map(|c| continuous::error_floor_sq(inst, c))
        .collect();
    let mut order: Vec<usize> = (0..choices.len()).collect();
    order.sort_by(|&a, &b| floors[a].total_cmp(&floors[b]).then(a.cmp(&b)));
    let mut solved: Vec<Option<LeastError>> = (0..choices.len()).map(|_| None).collect();
    let mut pruned = vec![false; choices.len()];
    let batch = 2 * rayon::current_num_threads().max(1);
    let mut best = known;
    let mut at = 0;
    while at < order.len() {
        // As tolerant as the eligibility of a choice's error below.
        let above = |f: f64| f > best + best * 1e-6 + EXACT_ERROR_SQ;
        if above(floors[order[at]]) {
            order[at..].iter().for_each(|&k| pruned[k] = true);
            break;
        }
        let end = (at + batch).min(order.len());
        let found: Vec<(usize, Option<LeastError>)> = order[at..end]
            .par_iter()
            .map(|&k| {
                let skip = inst.out_of_time() || above(floors[k]);
                (k, (!skip).then(|| continuous::min_error(inst, &choices[k])))
            })
            .collect();
        for (k, result) in found {
            if let Some(Ok((e, _))) = &result {
                best = best.min(*e);
            }
            if result.is_none() && !inst.out_of_time() {
                pruned[k] = true;
            }
            solved[k] = result;
        }
        at = end;
    }
    (solved, pruned)
}

/// The best of `choices` by (least error, then least time), given their least errors `least`
/// ([`least_errors`]), with what the enumeration proves ([`Best`]).
pub(crate) fn best_of(
    inst: &Instance,
    choices: &[Choice],
    keep: usize,
    least: LeastErrors,
) -> Result<Best, PlanError> {
    let (solved, pruned) = least;
    let mut errors = Vec::with_capacity(choices.len());
    let mut reason = None;
    let mut unproven: Option<String> = None;
    let mut cut = false;
    for (s, pruned) in solved.into_iter().zip(&pruned) {
        match s {
            // Proven less accurate than the best: no plan of it can be as accurate.
            None if *pruned => errors.push(None),
            None => {
                cut = true;
                errors.push(None);
            }
            Some(Ok(e)) => errors.push(Some(e)),
            Some(Err(ContinuousFailure::Infeasible(why))) => {
                reason.get_or_insert(why);
                errors.push(None);
            }
            Some(Err(ContinuousFailure::Unproven(why))) => {
                unproven.get_or_insert(why);
                errors.push(None);
            }
        }
    }
    let best_error = errors
        .iter()
        .flatten()
        .map(|e| e.0)
        .fold(f64::INFINITY, f64::min);
    // A choice whose least error needed linearised constraints may have more error than its
    // true least: then the best over choices is not proven.
    let errors_convex = errors.iter().flatten().all(|(_, state)| state.is_convex());
    if !best_error.is_finite() {
        if cut {
            return Err(PlanError::Failed(format!(
                "the budget ran out after {} of {} discrete choices, none feasible",
                errors.len(),
                choices.len()
            )));
        }
        // Infeasible only when every choice was certified so; solver trouble and cuts prove
        // nothing.
        if let Some(why) = unproven {
            return Err(PlanError::Failed(format!(
                "no choice gave a feasible plan, and some without proof ({why})"
            )));
        }
        return Err(PlanError::Infeasible(
            reason.unwrap_or_else(|| "no discrete choice is feasible".into()),
        ));
    }
    let bound = if best_error <= EXACT_ERROR_SQ {
        0.0
    } else {
        best_error
    };
    let tolerance = bound * 1e-6 + EXACT_ERROR_SQ;
    let mut best: Option<(Choice, Continuous)> = None;
    let mut convex = errors_convex;
    let mut time_reason: Option<String> = None;
    let mut time_unproven: Option<String> = None;
    let mut ranked: Vec<(Choice, Continuous)> = Vec::new();
    // The least `keep + 1` times found, ascending.
    let mut kept: Vec<f64> = Vec::with_capacity(keep + 2);
    // The choices that may reach the least error: only they can make a plan as accurate. A
    // choice whose least error was linearised, or not solved, may be below its reported
    // value: it stays in (its bound program decides).
    let eligible_idx: Vec<usize> = (0..choices.len())
        .filter(|&k| {
            !pruned[k]
                && errors[k]
                    .as_ref()
                    .is_none_or(|(e, state)| *e <= bound + tolerance || !state.is_convex())
        })
        .collect();
    let eligible: Vec<&Choice> = eligible_idx.iter().map(|&k| &choices[k]).collect();
    // With every plan exact and no least radius to linearise, each choice's bound program (a
    // relaxation of its continuous model) orders the search and cuts it off once it passes
    // the best `keep + 1` times; the same values then serve the duration bound. They are
    // solved lazily: a choice's closed-form floor below them says when it may come next.
    let prunable = bound == 0.0 && continuous::first_round_relaxes(inst);
    let mut order = BoundOrder::new(inst, &eligible, prunable);
    let surcharge = 1.0 + continuous::OPTIONAL_SURCHARGE;
    while let Some((j, relaxed_value)) = order.next(inst) {
        let c = eligible[j];
        let Some((e, state)) = &errors[eligible_idx[j]] else {
            continue;
        };
        if *e > bound + tolerance {
            continue;
        }
        if relaxed_value
            .is_some_and(|v| kept.len() > keep && v - 1e-6 > kept[keep] * surcharge + 1e-9)
        {
            break;
        }
        if inst.out_of_time() && best.is_some() {
            cut = true;
            break;
        }
        // Choices proven slower than the best `keep + 1` found are cut off.
        let cutoff = (kept.len() > keep).then(|| kept[keep]);
        let timed = match continuous::min_time_apart(inst, c, bound, state.clone(), cutoff) {
            Ok(None) => continue,
            Ok(Some(sol)) => Ok(sol),
            Err(e) => Err(e),
        };
        match &timed {
            Err(ContinuousFailure::Infeasible(why)) => {
                time_reason.get_or_insert(why.clone());
            }
            Err(ContinuousFailure::Unproven(why)) => {
                time_unproven.get_or_insert(why.clone());
            }
            Ok(_) => {}
        }
        if let Ok(sol) = timed {
            let at = kept.partition_point(|&t| t <= sol.time_steps);
            kept.insert(at, sol.time_steps);
            kept.truncate(keep + 1);
            convex &= sol.convex;
            if best
                .as_ref()
                .is_none_or(|(_, b)| sol.time_steps < b.time_steps)
            {
                best = Some((c.clone(), sol.clone()));
            }
            ranked.push((c.clone(), sol));
        }
    }
    let (choice, sol) = best.ok_or_else(|| match time_unproven {
        Some(why) => PlanError::Failed(format!(
            "no least-error choice gave a feasible plan, and some without proof ({why})"
        )),
        None => PlanError::Infeasible(
            time_reason.unwrap_or_else(|| "no discrete choice has a feasible plan".into()),
        ),
    })?;
    // Runners-up: the next three by time.
    ranked.retain(|(c, _)| *c != choice);
    ranked.sort_by(|a, b| a.1.time_steps.total_cmp(&b.1.time_steps));
    ranked.truncate(keep);
    let cut = cut || inst.out_of_time();
    let step_bound = if !cut {
        bound::least_step_bound(inst, &eligible, sol.error_sq, order.into_values())
            .ok()
            .flatten()
    } else {
        None
    };
    Ok(Best {
        choice,
        solution: sol,
        convex,
        runners_up: ranked,
        cut,
        error_bound: (errors_convex && !cut && unproven.is_none()).then_some(bound),
        step_bound,
    })
}

/// Choices in the order of their bound programs' values ([`bound::RelaxedValues`]), solved
/// lazily: a choice is handed out once no unsolved one's closed-form floor is below its
/// value. Unsolvable programs come first (nothing is known), infeasible ones last; without
/// bounds (`prunable` false) the choices come in list order.
pub(crate) struct BoundOrder<'a> {
    choices: &'a [&'a Choice],
    values: Option<bound::RelaxedValues>,
    /// Solved choices waiting, by value.
    ready: std::collections::VecDeque<usize>,
    batch: usize,
    solved: usize,
}

impl<'a> BoundOrder<'a> {
    pub(crate) fn new(inst: &Instance, choices: &'a [&'a Choice], prunable: bool) -> Self {
        let values = prunable.then(|| bound::RelaxedValues::new(inst, choices, 0.0));
        BoundOrder {
            choices,
            ready: match &values {
                Some(_) => Default::default(),
                None => (0..choices.len()).collect(),
            },
            values,
            batch: 2 * rayon::current_num_threads().max(1),
            solved: 0,
        }
    }

    fn key(v: &Result<(f64, f64), bound::BoundFailure>) -> f64 {
        match v {
            Ok((v, _)) => *v,
            Err(bound::BoundFailure::Infeasible) => f64::INFINITY,
            Err(_) => f64::NEG_INFINITY,
        }
    }

    /// The next choice and its bound value (steps), if it has one.
    pub(crate) fn next(&mut self, inst: &Instance) -> Option<(usize, Option<f64>)> {
        if let Some(values) = self.values.as_mut() {
            loop {
                let next = self
                    .ready
                    .front()
                    .and_then(|&j| values.get(j))
                    .map(Self::key);
                let Some(f) = values.next_floor().filter(|&f| next.is_none_or(|v| f <= v)) else {
                    break;
                };
                let solved = values.solve_below(inst, self.choices, next.unwrap_or(f), self.batch);
                self.solved += solved.len();
                self.ready.extend(solved);
                self.ready.make_contiguous().sort_by(|&a, &b| {
                    let (ka, kb) = (
                        Self::key(values.get(a).expect("solved")),
                        Self::key(values.get(b).expect("solved")),
                    );
                    ka.total_cmp(&kb).then(a.cmp(&b))
                });
            }
        }
        let j = self.ready.pop_front()?;
        let value = self
            .values
            .as_ref()
            .and_then(|v| v.get(j))
            .and_then(|v| v.as_ref().ok())
            .map(|&(v, _)| v);
        Some((j, value))
    }

    /// Bound programs solved so far.
    pub(crate) fn solved(&self) -> usize {
        self.solved
    }

    /// The values solved so far (for the duration bound).
    pub(crate) fn into_values(self) -> Option<bound::RelaxedValues> {
        self.values
    }
}

/// The plan of the best of `choices` (the whole list of the problem's choices when
/// `whole`), their least errors known, with up to `runners_up` runners-up.
pub fn candidate(
    inst: &Instance,
    (choices, whole): (&[Choice], bool),
    least: LeastErrors,
    runners_up: usize,
) -> Result<Candidate, PlanError> {
    let best = best_of(inst, choices, runners_up, least)?;
    let (cut, convex) = (best.cut, best.convex);
    let mut notes = Vec::new();
    if cut {
        notes
            .push("the budget ran out before every choice was solved: not a proven optimum".into());
    }
    if !whole {
        notes.push(format!(
            "enumeration cut at {} discrete choices: not a proven optimum",
            choices.len()
        ));
    }
    if !convex {
        notes.push(
            "some continuous solves linearised non-convex constraints: not a proven optimum".into(),
        );
    }
    let exhaustive = whole && convex && !cut;
    let stop = if cut {
        super::Stop::Budget
    } else if !whole {
        super::Stop::ChoiceLimit
    } else {
        super::Stop::Complete
    };
    // Bounds over a cut enumeration prove nothing.
    Ok(Candidate {
        choice: best.choice,
        continuous: best.solution,
        step_bound: best.step_bound.filter(|_| whole),
        error_bound: best.error_bound.filter(|_| whole),
        exhaustive,
        notes,
        alternatives: best.runners_up,
        stop,
        passes: vec![super::Pass::Enumeration],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::continuous::{min_time, min_time_within};

    #[test]
    fn one_assignment_of_each_orbit_is_listed() {
        // A square's quarter turn maps vertex k to k + 1: the 24 assignments of 4 robots fall
        // into 6 orbits of 4, and each orbit has one least member.
        let image = [1, 2, 3, 0];
        let perms = choices::permutations(4, usize::MAX);
        let least: Vec<&Vec<usize>> = perms.iter().filter(|p| least_of_orbit(p, &image)).collect();
        assert_eq!(least.len(), 6);
        for p in &perms {
            let orbit: Vec<Vec<usize>> = (0..4)
                .scan(p.to_vec(), |q, _| {
                    let out = q.clone();
                    q.iter_mut().for_each(|v| *v = image[*v]);
                    Some(out)
                })
                .collect();
            assert_eq!(orbit.iter().filter(|q| least.contains(q)).count(), 1);
        }
    }

    #[test]
    fn a_cutoff_below_a_choices_time_cuts_it_off_and_one_above_keeps_it() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/triangle.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        let problem = crate::input::parse_problem(&path, &text).unwrap();
        let inst = Instance::new(&problem);
        let (choices, _) = all_choices(&inst, 10);
        let mut checked = 0;
        for c in &choices {
            let Ok(full) = min_time(&inst, c, 0.0, Default::default()) else {
                continue;
            };
            let t = full.time_steps;
            let above = min_time_within(&inst, c, 0.0, Default::default(), Some(t * 1.01))
                .unwrap()
                .expect("kept below the cutoff");
            assert!((above.time_steps - t).abs() <= 1e-9 * t.max(1.0));
            // The bound program never exceeds the time, so it may order and cut the search.
            let relaxed = bound::relaxed_values(&inst, &[c], 0.0);
            assert!(relaxed[0].as_ref().unwrap().0 <= t * (1.0 + 1e-6) + 1e-9);
            if let Ok(None) = min_time_within(&inst, c, 0.0, Default::default(), Some(0.5 * t)) {
                checked += 1;
            }
        }
        assert!(
            checked > 0,
            "some choice's first solve passes half its time"
        );
    }

    #[test]
    fn the_bounds_sides_for_close_starts_lead_the_continuous_solve_to_a_better_optimum() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/hexagon.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        let inst = Instance::new(&crate::input::parse_problem(&path, &text).unwrap());
        let (choices, _) = all_choices(&inst, 1_000);
        let (mut better, mut rescued) = (0, 0);
        for c in &choices {
            let Some((value, sides)) = bound::start_sides(&inst, c, f64::INFINITY) else {
                continue;
            };
            let Ok((e, state)) = continuous::min_error(&inst, c) else {
                continue;
            };
            let plain = min_time(&inst, c, e, state.clone());
            let seeded = min_time(&inst, c, e, state.with_starts_apart(&sides));
            // The bound program with the starts kept apart stays below either solve (which
            // lets `min_time_apart` cut a choice off by it alone).
            for sol in [&plain, &seeded].into_iter().flatten() {
                assert!(value <= sol.time_steps * (1.0 + 1e-6) + 1e-9);
            }
            match (plain, seeded) {
                (Ok(p), Ok(s)) if s.time_steps < p.time_steps - 1e-6 => better += 1,
                (Err(_), Ok(_)) => rescued += 1,
                _ => {}
            }
        }
        // In the start band the solve's own first sides leave some choices infeasible and
        // others at a worse optimum.
        assert!(
            better > 0 && rescued > 0,
            "better {better}, rescued {rescued}"
        );
    }

    #[test]
    fn the_error_floor_stays_below_every_least_error_and_pruning_keeps_the_least() {
        // Given starts and a free pose (radius range, centre box, rotation), four to six robots:
        // every assignment.
        let mut pruned_somewhere = false;
        for file in [
            "square_given.toml",
            "pentagon_given.toml",
            "hexagon_given.toml",
        ] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("problems")
                .join(file);
            let text = std::fs::read_to_string(&path).unwrap();
            let inst = Instance::new(&crate::input::parse_problem(&path, &text).unwrap());
            let (choices, whole) = all_choices(&inst, 1_000);
            assert!(whole && choices.len() > 1, "{file}");
            let mut least = f64::INFINITY;
            for c in &choices {
                let floor = continuous::error_floor_sq(&inst, c);
                // An infeasible choice has no least error to bound.
                let Ok((e, _)) = continuous::min_error(&inst, c) else {
                    continue;
                };
                assert!(
                    floor >= 0.0 && floor <= e * (1.0 + 1e-6) + 1e-9,
                    "{file}: {floor} > {e}"
                );
                least = least.min(e);
            }
            let (solved, pruned) = least_errors(&inst, &choices, f64::INFINITY);
            let found = solved
                .iter()
                .flatten()
                .filter_map(|r| r.as_ref().ok())
                .map(|(e, _)| *e)
                .fold(f64::INFINITY, f64::min);
            assert!(
                (found - least).abs() <= 1e-6 * least.max(1.0),
                "{file}: {found} vs {least}"
            );
            // Every choice is solved or pruned, and the floor of each pruned one is above it.
            for (k, (s, p)) in solved.iter().zip(&pruned).enumerate() {
                assert!(s.is_some() != *p, "{file}: choice {k}");
                if *p {
                    assert!(continuous::error_floor_sq(&inst, &choices[k]) > found);
                }
            }
            pruned_somewhere |= pruned.iter().any(|&p| p);
        }
        assert!(pruned_somewhere, "the floor prunes no choice");
    }
}
