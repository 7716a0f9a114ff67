//! Statistics over the rows: gaps to the best known objective, per-planner aggregates
//! (`compare.csv`), quantiles and box statistics.

use super::{RunRow, RunStatus};
use crate::status::Status;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

/// Fill `best_objective`, `best_by` and `gap` of every row: per problem, the best objective
/// among verified runs, of durations when some run reached every target exactly (status
/// `solved`), else of RMS pattern errors (status `approximate`); the gap is
/// `(objective - best) / best` for the verified runs of that kind (0 when both are 0), empty
/// for the others. Ties go to `exact`, else to the planner listed first.
pub fn fill_gaps(rows: &mut [RunRow]) {
    let mut by_problem: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (k, r) in rows.iter().enumerate() {
        by_problem.entry(r.problem.as_str()).or_default().push(k);
    }
    let groups: Vec<Vec<usize>> = by_problem.into_values().collect();
    for idx in groups {
        let pick = |status: RunStatus| -> Option<(f64, String)> {
            let mut best: Option<(f64, String)> = None;
            for &k in &idx {
                let r = &rows[k];
                let Some(obj) = r.objective.filter(|_| r.solved && r.status == status) else {
                    continue;
                };
                best = match best {
                    None => Some((obj, r.planner.clone())),
                    Some((b, _)) if obj < b || (obj == b && r.planner == "exact") => {
                        Some((obj, r.planner.clone()))
                    }
                    keep => keep,
                };
            }
            best
        };
        let (kind, best) = match pick(RunStatus::Plan(Status::Solved)) {
            Some(b) => (RunStatus::Plan(Status::Solved), Some(b)),
            None => (
                RunStatus::Plan(Status::Approximate),
                pick(RunStatus::Plan(Status::Approximate)),
            ),
        };
        for &k in &idx {
            let r = &mut rows[k];
            r.best_objective = None;
            r.best_by = None;
            r.gap = None;
            let Some((best, by)) = &best else { continue };
            if !(r.solved && r.status == kind) {
                continue;
            }
            let Some(obj) = r.objective else { continue };
            r.best_objective = Some(*best);
            r.best_by = Some(by.clone());
            r.gap = if *best > 0.0 {
                Some((obj - best) / best)
            } else if obj == 0.0 {
                Some(0.0)
            } else {
                None
            };
        }
    }
}

/// Per-planner figures over a scope of rows: a row of `compare.csv`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    /// `all`, `common` (problems every planner ran on) or a set (`library`, `designed`, ...).
    pub scope: String,
    pub planner: String,
    /// Problems (distinct) and runs.
    pub problems: usize,
    pub runs: usize,
    /// Verified runs (solved + approximate).
    pub solved: usize,
    #[serde(serialize_with = "crate::export::finite")]
    pub success_rate: f64,
    /// Runs by status.
    pub exact: usize,
    pub approximate: usize,
    pub infeasible: usize,
    pub failed_verification: usize,
    pub failed: usize,
    pub too_large: usize,
    pub not_applicable: usize,
    pub timeout: usize,
    pub panic: usize,
    pub invalid: usize,
    /// Over runs with a time (all but invalid; timeouts at the time waited).
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub median_time_ms: Option<f64>,
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub p95_time_ms: Option<f64>,
    /// Over verified runs.
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub median_steps: Option<f64>,
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub mean_error_mm: Option<f64>,
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub max_error_mm: Option<f64>,
    /// Over runs with a gap to the best known.
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub median_gap: Option<f64>,
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub max_gap: Option<f64>,
    pub gap_runs: usize,
    /// Over verified runs with a proven duration bound: (duration - bound) / duration.
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub median_bound_gap: Option<f64>,
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub max_bound_gap: Option<f64>,
    pub bound_gap_runs: usize,
    /// Runs proven optimal.
    pub optimal: usize,
}

/// The `q`-quantile (0..=1) of `values` by linear interpolation between order statistics
/// (`q (n - 1)`, as R's type 7 and numpy's default); `None` when empty.
pub fn quantile(values: &[f64], q: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(v[lo] + (v[hi] - v[lo]) * (pos - lo as f64))
}

/// Aggregate `rows` (all in one scope) for `planner`.
pub fn aggregate_one(scope: &str, planner: &str, rows: &[&RunRow]) -> Aggregate {
    let rows: Vec<&RunRow> = rows
        .iter()
        .copied()
        .filter(|r| r.planner == planner)
        .collect();
    let count = |status: RunStatus| rows.iter().filter(|r| r.status == status).count();
    let solved: Vec<&RunRow> = rows.iter().copied().filter(|r| r.solved).collect();
    let times: Vec<f64> = rows.iter().filter_map(|r| r.time_ms).collect();
    let steps: Vec<f64> = solved
        .iter()
        .filter_map(|r| r.steps.map(|s| s as f64))
        .collect();
    let errors: Vec<f64> = solved.iter().filter_map(|r| r.max_error_mm).collect();
    let gaps: Vec<f64> = rows.iter().filter_map(|r| r.gap).collect();
    let bound_gaps: Vec<f64> = solved.iter().filter_map(|r| r.bound_gap).collect();
    let problems: HashSet<&str> = rows.iter().map(|r| r.problem.as_str()).collect();
    Aggregate {
        scope: scope.to_string(),
        planner: planner.to_string(),
        problems: problems.len(),
        runs: rows.len(),
        solved: solved.len(),
        success_rate: if rows.is_empty() {
            0.0
        } else {
            solved.len() as f64 / rows.len() as f64
        },
        exact: count(RunStatus::Plan(Status::Solved)),
        approximate: count(RunStatus::Plan(Status::Approximate)),
        infeasible: count(RunStatus::Plan(Status::Infeasible)),
        failed_verification: count(RunStatus::Plan(Status::FailedVerification)),
        failed: count(RunStatus::Plan(Status::Failed)),
        too_large: count(RunStatus::Plan(Status::TooLarge)),
        not_applicable: count(RunStatus::Plan(Status::NotApplicable)),
        timeout: count(RunStatus::Timeout),
        panic: count(RunStatus::Panic),
        invalid: count(RunStatus::Plan(Status::Invalid)),
        median_time_ms: quantile(&times, 0.5),
        p95_time_ms: quantile(&times, 0.95),
        median_steps: quantile(&steps, 0.5),
        mean_error_mm: (!errors.is_empty())
            .then(|| errors.iter().sum::<f64>() / errors.len() as f64),
        max_error_mm: errors.iter().copied().reduce(f64::max),
        median_gap: quantile(&gaps, 0.5),
        max_gap: gaps.iter().copied().reduce(f64::max),
        gap_runs: gaps.len(),
        median_bound_gap: quantile(&bound_gaps, 0.5),
        max_bound_gap: bound_gaps.iter().copied().reduce(f64::max),
        bound_gap_runs: bound_gaps.len(),
        optimal: solved.iter().filter(|r| r.optimal).count(),
    }
}

/// Problems every one of `planners` has a row for.
pub fn common_problems<'a>(rows: &'a [RunRow], planners: &[String]) -> HashSet<&'a str> {
    let mut by: HashMap<&str, HashSet<&str>> = HashMap::new();
    for r in rows {
        by.entry(r.problem.as_str())
            .or_default()
            .insert(r.planner.as_str());
    }
    by.into_iter()
        .filter(|(_, ps)| planners.iter().all(|p| ps.contains(p.as_str())))
        .map(|(name, _)| name)
        .collect()
}

/// Aggregates per planner (in `planners` order) over the scopes `all`, `common` (only when it
/// differs from `all`), every set (in order of first appearance) and `robots=N` for every
/// problem size N (ascending); sets and sizes only when there are several.
pub fn aggregate(rows: &[RunRow], planners: &[String]) -> Vec<Aggregate> {
    let mut scopes: Vec<(String, Vec<&RunRow>)> = vec![("all".into(), rows.iter().collect())];
    let common = common_problems(rows, planners);
    let all_problems: HashSet<&str> = rows.iter().map(|r| r.problem.as_str()).collect();
    if common.len() != all_problems.len() {
        scopes.push((
            "common".into(),
            rows.iter()
                .filter(|r| common.contains(r.problem.as_str()))
                .collect(),
        ));
    }
    let mut sets: Vec<&str> = Vec::new();
    for r in rows {
        if !sets.contains(&r.set.as_str()) {
            sets.push(&r.set);
        }
    }
    if sets.len() > 1 {
        for set in sets {
            scopes.push((set.into(), rows.iter().filter(|r| r.set == set).collect()));
        }
    }
    let sizes: BTreeSet<usize> = rows.iter().map(|r| r.robots).collect();
    if sizes.len() > 1 {
        for n in sizes {
            scopes.push((
                format!("robots={n}"),
                rows.iter().filter(|r| r.robots == n).collect(),
            ));
        }
    }
    let mut out = Vec::new();
    for (scope, scoped) in &scopes {
        for p in planners {
            if scoped.iter().any(|r| &r.planner == p) {
                out.push(aggregate_one(scope, p, scoped));
            }
        }
    }
    out
}

/// Tukey box statistics: (lower whisker, q1, median, q3, upper whisker, outliers), whiskers at
/// the furthest values within 1.5 IQR of the quartiles.
pub fn box_stats(values: &[f64]) -> Option<(f64, f64, f64, f64, f64, Vec<f64>)> {
    let q1 = quantile(values, 0.25)?;
    let med = quantile(values, 0.5)?;
    let q3 = quantile(values, 0.75)?;
    let iqr = q3 - q1;
    let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let inside = values
        .iter()
        .copied()
        .filter(|&v| v >= lo_fence && v <= hi_fence);
    let lo = inside.clone().fold(f64::INFINITY, f64::min);
    let hi = inside.fold(f64::NEG_INFINITY, f64::max);
    let outliers = values
        .iter()
        .copied()
        .filter(|&v| v < lo_fence || v > hi_fence)
        .collect();
    Some((lo, q1, med, q3, hi, outliers))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate() {
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(quantile(&[3.0], 0.95), Some(3.0));
        assert_eq!(quantile(&[4.0, 1.0, 2.0, 3.0], 0.5), Some(2.5));
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.95), Some(4.8));
    }

    #[test]
    fn box_whiskers_stop_at_the_furthest_values_within_the_fences() {
        assert_eq!(box_stats(&[]), None);
        // q1 = 2.25, q3 = 4.75, IQR 2.5: fences at -1.5 and 8.5; 100 is an outlier.
        let (lo, q1, med, q3, hi, out) = box_stats(&[1.0, 2.0, 3.0, 4.0, 5.0, 100.0]).unwrap();
        assert_eq!((lo, q1, med, q3, hi), (1.0, 2.25, 3.5, 4.75, 5.0));
        assert_eq!(out, vec![100.0]);
        let (lo, _, med, _, hi, out) = box_stats(&[2.0]).unwrap();
        assert_eq!((lo, med, hi, out.len()), (2.0, 2.0, 2.0, 0));
    }
}
