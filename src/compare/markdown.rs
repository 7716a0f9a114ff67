//! The Markdown summary `compare.md`: aggregate tables, unsolved runs by the limits they broke,
//! large gaps and beaten optimality claims.

use super::{Aggregate, RunRow, RunStatus};
use crate::status::Status;
use std::collections::{BTreeMap, HashSet};
use std::fmt::Write as _;
use std::time::Duration;

/// Facts about the comparison for the Markdown summary.
#[derive(Debug, Clone, Default)]
pub struct Meta {
    /// The command that produced it.
    pub command: String,
    /// Wall time of the whole comparison (s).
    pub wall_s: f64,
    /// Runs in parallel.
    pub jobs: usize,
    pub time_limit: Option<Duration>,
    /// Process-wide peak resident set (KiB), when known.
    pub process_peak_kib: Option<u64>,
    /// (planner, problems skipped for its size cap).
    pub skipped: Vec<(String, usize)>,
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |x| format!("{x:.digits$}"))
}

/// A time (ms) with about three significant digits.
fn ms(v: Option<f64>) -> String {
    match v {
        None => "–".into(),
        Some(x) if x >= 100.0 => format!("{x:.0}"),
        Some(x) if x >= 10.0 => format!("{x:.1}"),
        Some(x) if x >= 1.0 => format!("{x:.2}"),
        Some(x) => format!("{x:.3}"),
    }
}

/// An error (mm): scientific below 1e-3 (exact plans are at 1e-13).
fn mm(v: Option<f64>) -> String {
    match v {
        None => "–".into(),
        Some(x) if x != 0.0 && x.abs() < 1e-3 => format!("{x:.1e}"),
        Some(x) => format!("{x:.3}"),
    }
}

fn table(out: &mut String, aggs: &[&Aggregate]) {
    let _ = writeln!(
        out,
        "| planner | problems | runs | success | solved / approx. | infeas. | failed verif. | failed | timeout | not applicable | median time (ms) | p95 time (ms) | median steps | mean error (mm) | max error (mm) | median gap | max gap | median gap to bound | max gap to bound | optimal |"
    );
    let _ = writeln!(
        out,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for a in aggs {
        let mut failed = a.failed.to_string();
        if a.panic > 0 {
            failed.push_str(&format!(" (+{} panic)", a.panic));
        }
        if a.invalid > 0 {
            failed.push_str(&format!(" (+{} invalid)", a.invalid));
        }
        if a.too_large > 0 {
            failed.push_str(&format!(" (+{} too large)", a.too_large));
        }
        let _ =
            writeln!(
            out,
            "| {} | {} | {} | {:.1}% | {} / {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            a.planner,
            a.problems,
            a.runs,
            100.0 * a.success_rate,
            a.exact,
            a.approximate,
            a.infeasible,
            a.failed_verification,
            failed,
            a.timeout,
            a.not_applicable,
            ms(a.median_time_ms),
            ms(a.p95_time_ms),
            opt(a.median_steps, 0),
            mm(a.mean_error_mm),
            mm(a.max_error_mm),
            a.median_gap
                .map_or("–".into(), |g| format!("{:.1}% ({})", 100.0 * g, a.gap_runs)),
            a.max_gap.map_or("–".into(), |g| format!("{:.1}%", 100.0 * g)),
            a.median_bound_gap
                .map_or("–".into(), |g| format!("{:.1}% ({})", 100.0 * g, a.bound_gap_runs)),
            a.max_bound_gap.map_or("–".into(), |g| format!("{:.1}%", 100.0 * g)),
            a.optimal,
        );
    }
}

/// Markdown escaping for table cells.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The cells `| problem | planner | objective | best | by |` of a row.
fn against_best(r: &RunRow) -> String {
    format!(
        "| {} | {} | {} | {} | {} |",
        cell(&r.problem),
        r.planner,
        opt(r.objective, 4),
        opt(r.best_objective, 4),
        r.best_by.as_deref().unwrap_or("")
    )
}

/// Per pass of the pipeline and planner, the verified plans it helped make, once per problem
/// and planner (repeated runs make the same plan); every pass is listed, so one that made
/// none shows 0.
fn passes(out: &mut String, rows: &[RunRow]) {
    let mut planners: Vec<&str> = Vec::new();
    for r in rows {
        if !planners.contains(&r.planner.as_str()) {
            planners.push(&r.planner);
        }
    }
    let mut seen = HashSet::new();
    let mut made: BTreeMap<(&str, &str), usize> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.solved) {
        if !seen.insert((r.problem.as_str(), r.planner.as_str())) {
            continue;
        }
        for pass in r.pass.split('+').filter(|p| !p.is_empty()) {
            *made.entry((pass, r.planner.as_str())).or_default() += 1;
        }
    }
    let _ = writeln!(
        out,
        "## Passes that made the plans
"
    );
    let _ = writeln!(
        out,
        "Verified plans (once per problem and planner) each pass of the pipeline helped make: \
         where the plan came from, then what changed it (a pass is named only where it changed \
         the plan; ties keep the earlier).\n"
    );
    let _ = writeln!(out, "| pass | {} |", planners.join(" | "));
    let _ = writeln!(out, "|---|{}", "---:|".repeat(planners.len()));
    for pass in crate::plan::Pass::ALL {
        let cells: Vec<String> = planners
            .iter()
            .map(|p| {
                made.get(&(pass.as_str(), p))
                    .copied()
                    .unwrap_or(0)
                    .to_string()
            })
            .collect();
        let _ = writeln!(out, "| {} | {} |", pass.as_str(), cells.join(" | "));
    }
    let _ = writeln!(out);
}

/// The Markdown summary: the aggregate tables, what failed verification and why, and notes.
pub fn markdown(rows: &[RunRow], aggs: &[Aggregate], meta: &Meta) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# Planner comparison\n");
    if !meta.command.is_empty() {
        let _ = writeln!(out, "Produced by\n\n```sh\n{}\n```\n", meta.command);
    }
    let problems: HashSet<&str> = rows.iter().map(|r| r.problem.as_str()).collect();
    let mut sets: Vec<(String, usize)> = Vec::new();
    for r in rows {
        if !sets.iter().any(|(s, _)| s == &r.set) {
            let n = rows
                .iter()
                .filter(|q| q.set == r.set)
                .map(|q| q.problem.as_str())
                .collect::<HashSet<_>>()
                .len();
            sets.push((r.set.clone(), n));
        }
    }
    let listed: Vec<String> = sets.iter().map(|(s, n)| format!("{n} {s}")).collect();
    let _ = writeln!(
        out,
        "{} runs on {} problems ({}); wall time {:.1} s with {} runs in parallel{}.",
        rows.len(),
        problems.len(),
        listed.join(", "),
        meta.wall_s,
        meta.jobs,
        meta.time_limit.map_or(String::new(), |l| format!(
            ", time limit {} s per run",
            l.as_secs_f64()
        ))
    );
    for (planner, n) in &meta.skipped {
        let _ = writeln!(
            out,
            "`{planner}` was not run on {n} problems above its size cap (not counted)."
        );
    }
    let _ = writeln!(
        out,
        "\n*success*: verified plans (status solved or approximate) over runs; *solved / approx.*: \
         targets reached within 1e-6 mm / least pattern error; *time*: wall time of plan, steps and \
         verification (timeouts count at the time waited); *steps*, *error*: over verified runs; \
         *gap*: (objective - best known) / best known over the verified runs of the problem's best \
         kind (duration when some run reached the targets exactly, else RMS error); the median \
         gap is followed by the number of runs it is defined for; *gap to bound*: (duration - \
         lower bound) / duration over the verified runs whose planner proves a duration bound \
         (of every plan at least as accurate); *optimal*: runs whose duration meets that bound.\n"
    );
    let scopes: Vec<&str> = {
        let mut s: Vec<&str> = Vec::new();
        for a in aggs {
            if !s.contains(&a.scope.as_str()) {
                s.push(&a.scope);
            }
        }
        s
    };
    let sized: Vec<&str> = scopes
        .iter()
        .copied()
        .filter(|s| s.starts_with("robots="))
        .collect();
    for scope in scopes.iter().copied().filter(|s| !s.starts_with("robots=")) {
        let heading = match scope {
            "all" => "All problems".to_string(),
            "common" => "Problems every planner ran on".to_string(),
            s => format!("Set `{s}`"),
        };
        let _ = writeln!(out, "## {heading}\n");
        let these: Vec<&Aggregate> = aggs.iter().filter(|a| a.scope == scope).collect();
        table(&mut out, &these);
        let _ = writeln!(out);
    }
    if !sized.is_empty() {
        let names: Vec<&str> = {
            let mut v: Vec<&str> = Vec::new();
            for a in aggs {
                if !v.contains(&a.planner.as_str()) {
                    v.push(&a.planner);
                }
            }
            v
        };
        let _ = writeln!(
            out,
            "## By number of robots
"
        );
        let _ = writeln!(
            out,
            "Success rate (runs) and median wall time per planner; `–`: not run.\n"
        );
        let _ = writeln!(out, "| robots | {} |", names.join(" | "));
        let _ = writeln!(out, "|---:|{}", "---:|".repeat(names.len()));
        for scope in sized {
            let cells: Vec<String> = names
                .iter()
                .map(|p| {
                    aggs.iter()
                        .find(|a| a.scope == scope && a.planner == *p)
                        .map_or("–".into(), |a| {
                            format!(
                                "{:.0}% ({}), {} ms",
                                100.0 * a.success_rate,
                                a.runs,
                                ms(a.median_time_ms)
                            )
                        })
                })
                .collect();
            let _ = writeln!(
                out,
                "| {} | {} |",
                scope.trim_start_matches("robots="),
                cells.join(" | ")
            );
        }
        let _ = writeln!(out);
    }
    // Failed verifications and other failures by planner and the limits broken.
    let mut kinds: BTreeMap<(&str, RunStatus, &str), usize> = BTreeMap::new();
    for r in rows.iter().filter(|r| {
        matches!(
            r.status,
            RunStatus::Plan(Status::FailedVerification)
                | RunStatus::Plan(Status::Failed)
                | RunStatus::Plan(Status::TooLarge)
                | RunStatus::Panic
                | RunStatus::Timeout
        )
    }) {
        *kinds
            .entry((r.planner.as_str(), r.status, r.violations.as_str()))
            .or_default() += 1;
    }
    if !kinds.is_empty() {
        let _ = writeln!(out, "## Unsolved runs by planner and reason\n");
        let _ = writeln!(out, "| planner | status | broken limit | runs |");
        let _ = writeln!(out, "|---|---|---|---:|");
        for ((planner, status, kind), n) in &kinds {
            let _ = writeln!(out, "| {planner} | {status} | {} | {n} |", cell(kind));
        }
        let _ = writeln!(out);
    }
    passes(&mut out, rows);
    // The largest gaps of the planners that are not the leader baseline, once per problem and
    // planner.
    let mut seen = HashSet::new();
    let mut large: Vec<&RunRow> = rows
        .iter()
        .filter(|r| r.planner != "leader" && r.gap.is_some_and(|g| g > 0.01))
        .filter(|r| seen.insert((r.problem.as_str(), r.planner.as_str())))
        .collect();
    if !large.is_empty() {
        large.sort_by(|a, b| {
            b.gap
                .partial_cmp(&a.gap)
                .unwrap_or(std::cmp::Ordering::Equal)
                .then_with(|| a.problem.cmp(&b.problem))
        });
        let _ = writeln!(
            out,
            "## Gaps above 1% (all planners but leader)\n\n{} problem and planner pairs{}.\n",
            large.len(),
            if large.len() > 20 {
                ", the 20 largest shown"
            } else {
                ""
            }
        );
        let _ = writeln!(out, "| problem | planner | objective | best | by | gap |");
        let _ = writeln!(out, "|---|---|---:|---:|---|---:|");
        for r in large.iter().take(20) {
            let gap = 100.0 * r.gap.unwrap_or(0.0);
            let _ = writeln!(out, "{} {gap:.1}% |", against_best(r));
        }
        let _ = writeln!(out);
    }
    // Claims of optimality that another planner beat (by more than solver noise, 1e-6), once
    // per problem and planner (runs repeat the same plan).
    let mut claimed = HashSet::new();
    let beaten: Vec<&RunRow> = rows
        .iter()
        .filter(|r| {
            r.optimal
                && r.solved
                && r.gap.is_some_and(|g| g > 1e-6)
                && r.best_by.as_deref() != Some(r.planner.as_str())
        })
        .filter(|r| claimed.insert((r.problem.as_str(), r.planner.as_str())))
        .collect();
    if !beaten.is_empty() {
        let _ = writeln!(out, "## Optimality claims beaten by another planner\n");
        let _ = writeln!(
            out,
            "Plans the planner calls optimal (over all discrete choices, up to step rounding) \
             with a longer duration or larger error than another planner's verified plan.\n"
        );
        let _ = writeln!(out, "| problem | planner | objective | best | by |");
        let _ = writeln!(out, "|---|---|---:|---:|---|");
        for r in beaten {
            let _ = writeln!(out, "{}", against_best(r));
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(
        out,
        "Peak memory is not measured per run (runs share one process, several at a time); \
         the process's peak resident set over the whole comparison was {}.",
        meta.process_peak_kib
            .map_or("not available".to_string(), |k| format!(
                "{:.0} MiB (VmHWM)",
                k as f64 / 1024.0
            ))
    );
    out
}
