//! The search beyond rounding: repaired choices evaluated, and the dive (fix the most certain
//! choice, re-solve, back up).

use super::relaxation::{relax_all, Fixings, Sectors};
use crate::plan::choices::{self, assignment_is_free, Choice};
use crate::plan::continuous::{self, Continuous};
use crate::plan::instance::Instance;

/// Objective of a repaired choice: (squared error, time steps), lexicographic.
pub(super) fn evaluate(inst: &Instance, choice: &Choice) -> Option<Continuous> {
    continuous::solve(inst, choice).ok()
}

/// [`evaluate`], for a choice that must beat `incumbent`: `None` also when it is proven no
/// better ([`continuous::solve_against`]).
pub(super) fn evaluate_against(
    inst: &Instance,
    choice: &Choice,
    incumbent: &Continuous,
) -> Option<Continuous> {
    continuous::solve_against(inst, choice, incumbent)
        .ok()
        .flatten()
}

/// Why the continuous part of `choice` fails, for reports.
pub(super) fn failure(inst: &Instance, choice: &Choice) -> String {
    match continuous::solve(inst, choice) {
        Err(
            continuous::ContinuousFailure::Infeasible(w)
            | continuous::ContinuousFailure::Unproven(w),
        ) => w,
        Ok(_) => "the rounded choice is feasible".into(),
    }
}

/// Fix the most certain open choice to its heaviest value, re-solve, repeat; back up one
/// choice at a time when the relaxation turns infeasible. Returns the completed fixings.
pub(super) fn dive(inst: &Instance, sec: &Sectors, budget: usize) -> Option<Fixings> {
    let assign = assignment_is_free(inst);
    let counts: Vec<usize> = inst.kinds.iter().map(|k| k.count).collect();
    let mut fix = Fixings::none(inst);
    // Decisions made, and the values already tried at each depth.
    let mut stack: Vec<(bool, usize, Vec<usize>)> = Vec::new();
    let mut solves = 0;
    while solves < budget {
        solves += 1;
        let best = relax_all(inst, &fix, sec).into_iter().next();
        let Some(best) = best else {
            // Back up: undo the last decision and try its next value.
            loop {
                let (is_kind, var, tried) = stack.pop()?;
                if is_kind {
                    fix.kinds[var] = None
                } else {
                    fix.vertices[var] = None
                }
                let next = next_value(
                    inst,
                    &fix,
                    &counts,
                    &best_weights_uniform(inst, is_kind),
                    is_kind,
                    &tried,
                );
                if let Some(v) = next {
                    let mut tried = tried;
                    tried.push(v);
                    if is_kind {
                        fix.kinds[var] = Some(v)
                    } else {
                        fix.vertices[var] = Some(v)
                    }
                    stack.push((is_kind, var, tried));
                    break;
                }
            }
            continue;
        };
        if fix.complete(assign) {
            return Some(fix);
        }
        // The most certain unfixed choice.
        let mut pick: Option<(f64, bool, usize)> = None;
        for (o, row) in best.kind_weights.iter().enumerate() {
            if fix.kinds[o].is_none() {
                let conf = confidence(row);
                if pick.is_none_or(|p| conf > p.0) {
                    pick = Some((conf, true, o));
                }
            }
        }
        if assign {
            for (i, row) in best.vertex_weights.iter().enumerate() {
                if fix.vertices[i].is_none() {
                    let conf = confidence(row);
                    if pick.is_none_or(|p| conf > p.0) {
                        pick = Some((conf, false, i));
                    }
                }
            }
        }
        let (_, is_kind, var) = pick?;
        let weights = if is_kind {
            &best.kind_weights[var]
        } else {
            &best.vertex_weights[var]
        };
        let v = next_value(inst, &fix, &counts, weights, is_kind, &[])?;
        if is_kind {
            fix.kinds[var] = Some(v)
        } else {
            fix.vertices[var] = Some(v)
        }
        stack.push((is_kind, var, vec![v]));
    }
    None
}

pub(super) fn confidence(row: &[f64]) -> f64 {
    let total: f64 = row.iter().sum();
    if total <= 0.0 {
        return 0.0;
    }
    row.iter().cloned().fold(0.0, f64::max) / total
}

pub(super) fn best_weights_uniform(inst: &Instance, is_kind: bool) -> Vec<f64> {
    vec![1.0; if is_kind { inst.kinds.len() } else { inst.n() }]
}

/// The heaviest value for a choice that is still available (inventory left, vertex free) and
/// not yet tried.
pub(super) fn next_value(
    inst: &Instance,
    fix: &Fixings,
    counts: &[usize],
    weights: &[f64],
    is_kind: bool,
    tried: &[usize],
) -> Option<usize> {
    let available = |v: usize| {
        if tried.contains(&v) {
            return false;
        }
        if is_kind {
            fix.kinds.iter().filter(|k| **k == Some(v)).count() < counts[v]
        } else {
            !fix.vertices.contains(&Some(v))
        }
    };
    let size = if is_kind { inst.kinds.len() } else { inst.n() };
    (0..size)
        .filter(|&v| available(v))
        .max_by(|&x, &y| weights[x].total_cmp(&weights[y]))
}

/// The choice of complete fixings.
pub(super) fn fixed_choice(inst: &Instance, fix: &Fixings) -> Choice {
    let kinds: Vec<usize> = fix.kinds.iter().map(|k| k.expect("complete")).collect();
    let vertex_of = if assignment_is_free(inst) {
        fix.vertices.iter().map(|v| v.expect("complete")).collect()
    } else {
        (0..inst.n()).collect()
    };
    choices::choice(inst, &kinds, vertex_of)
}
