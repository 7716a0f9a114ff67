//! One run of one planner on one case, as a row of `runs.csv`, and how a run ended.

use super::Case;
use crate::pipeline::{Report, Status};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::time::Duration;

/// How a run ended: the planner's [`Status`] or what stopped the harness from getting one. In
/// CSV files it is the word of [`RunStatus::as_str`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RunStatus {
    /// The pipeline's status.
    Plan(Status),
    /// The run passed the time limit (its planner was left to finish detached).
    Timeout,
    /// The planner panicked.
    Panic,
}

impl Default for RunStatus {
    fn default() -> Self {
        RunStatus::Plan(Status::Invalid)
    }
}

impl RunStatus {
    /// The word in `runs.csv`: a planner status's own word, or `timeout`, `panic`.
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Plan(s) => s.as_str(),
            RunStatus::Timeout => "timeout",
            RunStatus::Panic => "panic",
        }
    }

    /// Verified (solved or approximate), provided the verification passed.
    pub fn is_verified(self) -> bool {
        matches!(self, RunStatus::Plan(s) if s.verified())
    }
}

impl From<Status> for RunStatus {
    fn from(s: Status) -> Self {
        RunStatus::Plan(s)
    }
}

impl fmt::Display for RunStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for RunStatus {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for RunStatus {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let word = String::deserialize(d)?;
        match word.as_str() {
            "timeout" => Ok(RunStatus::Timeout),
            "panic" => Ok(RunStatus::Panic),
            other => other
                .parse()
                .map(RunStatus::Plan)
                .map_err(serde::de::Error::custom),
        }
    }
}

/// One run of one planner on one problem: a row of `runs.csv`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    pub problem: String,
    /// `library`, `designed`, `given` or `reverse`.
    pub set: String,
    pub robots: usize,
    pub planner: String,
    /// 1-based repetition.
    pub run: usize,
    /// Generator seed (generated instances only).
    pub seed: Option<u64>,
    pub status: RunStatus,
    /// Verified (status solved or approximate).
    pub solved: bool,
    /// Wall time of the whole run (plan, steps, verification), ms; for a timeout, the time the
    /// harness waited. Empty for invalid problems.
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub time_ms: Option<f64>,
    /// Planning time the planner reports (without the verification), ms.
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub solve_ms: Option<f64>,
    pub steps: Option<usize>,
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub duration_s: Option<f64>,
    /// Length of the plan's path in (A, B) space ([`crate::plan::Plan::unit_path_length`]).
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub path_length: Option<f64>,
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub max_error_mm: Option<f64>,
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub min_clearance_mm: Option<f64>,
    /// Duration (s) for solved plans, RMS pattern error (mm) for approximate ones.
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub objective: Option<f64>,
    /// `duration_s` or `rms_error_mm`.
    pub objective_kind: Option<String>,
    /// The planner's lower bound on the duration of every plan as accurate (s).
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub lower_bound_s: Option<f64>,
    /// (duration_s - lower_bound_s) / duration_s.
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub bound_gap: Option<f64>,
    /// Whether the planner proves its plan optimal.
    pub optimal: bool,
    /// Best objective of the same kind among verified runs on this problem (any planner).
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub best_objective: Option<f64>,
    /// The planner that reached `best_objective` (exact when it ties).
    pub best_by: Option<String>,
    /// (objective - best_objective) / best_objective.
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub gap: Option<f64>,
    /// The kinds of limit the simulated plan broke ([`crate::verify::ViolationKind`] words,
    /// joined by `+`); empty when none was broken or nothing was simulated.
    pub violations: String,
    pub reason: String,
    /// The pipeline's passes that made the plan ([`crate::plan::Pass`]), joined by `+`.
    #[serde(default)]
    pub pass: String,
}

impl RunRow {
    fn blank(case: &Case, planner: &str, run: usize, status: RunStatus, reason: String) -> RunRow {
        RunRow {
            problem: case.name.clone(),
            set: case.set.clone(),
            robots: case.robots,
            planner: planner.to_string(),
            run,
            seed: case.seed,
            status,
            solved: false,
            time_ms: None,
            solve_ms: None,
            steps: None,
            duration_s: None,
            path_length: None,
            max_error_mm: None,
            min_clearance_mm: None,
            objective: None,
            objective_kind: None,
            lower_bound_s: None,
            bound_gap: None,
            optimal: false,
            best_objective: None,
            best_by: None,
            gap: None,
            violations: String::new(),
            reason,
            pass: String::new(),
        }
    }

    /// The row of a finished run: `report` from [`plan::solve`], `time_ms` its wall time.
    pub fn of_report(
        case: &Case,
        planner: &str,
        run: usize,
        report: &Report,
        time_ms: f64,
    ) -> RunRow {
        let solved = matches!(report.status, Status::Solved | Status::Approximate);
        let mut row = RunRow::blank(
            case,
            planner,
            run,
            report.status.into(),
            report.reason.clone().unwrap_or_default(),
        );
        let finite = |x: f64| x.is_finite().then_some(x);
        let v = report.verification.as_ref();
        row.solved = solved && v.is_some_and(|v| v.passed());
        row.time_ms = Some(time_ms);
        row.solve_ms = Some(report.solve_ms);
        if let Some(p) = &report.plan {
            row.steps = Some(p.schedule.len());
            row.duration_s = Some(p.schedule.duration_s());
            row.path_length = Some(p.unit_path_length());
        }
        row.max_error_mm = v.map(|v| v.max_error_mm);
        if let Some(v) = v {
            let mut kinds: Vec<_> = v.violations.iter().map(|x| x.kind()).collect();
            kinds.sort();
            kinds.dedup();
            let words: Vec<&str> = kinds.iter().map(|k| k.as_str()).collect();
            row.violations = words.join("+");
        }
        row.min_clearance_mm =
            v.and_then(|v| finite(v.min_wall_clearance_mm.min(v.min_obstacle_clearance_mm)));
        row.objective = report.objective;
        // solve() makes the duration the objective of plans that reach every target and the RMS
        // pattern error that of the others; a failed verification keeps what was aimed at.
        row.objective_kind = report.objective.map(|obj| {
            let duration = match report.status {
                Status::Solved => true,
                Status::Approximate => false,
                _ => row.duration_s == Some(obj),
            };
            if duration {
                "duration_s"
            } else {
                "rms_error_mm"
            }
            .to_string()
        });
        row.lower_bound_s = report.lower_bound_s;
        row.bound_gap = report.gap;
        row.optimal = report.optimal;
        row.pass = report.pass_label();
        row
    }

    /// The row of a run that passed the time limit after `waited_ms`.
    pub fn timeout(
        case: &Case,
        planner: &str,
        run: usize,
        waited_ms: f64,
        limit: Duration,
    ) -> RunRow {
        let mut row = RunRow::blank(
            case,
            planner,
            run,
            RunStatus::Timeout,
            format!("no result within the {} s limit", limit.as_secs_f64()),
        );
        row.time_ms = Some(waited_ms);
        row
    }

    /// The row of a run whose planner panicked.
    pub fn panicked(case: &Case, planner: &str, run: usize, time_ms: f64, message: &str) -> RunRow {
        let mut row = RunRow::blank(
            case,
            planner,
            run,
            RunStatus::Panic,
            format!("panicked: {message}"),
        );
        row.time_ms = Some(time_ms);
        row
    }

    /// The row of a run on a refused problem.
    pub fn invalid(case: &Case, planner: &str, run: usize, why: &str) -> RunRow {
        RunRow::blank(
            case,
            planner,
            run,
            RunStatus::Plan(Status::Invalid),
            why.to_string(),
        )
    }
}
