//! Planner comparison: every planner on every problem, one row per run, in the spirit of OMPL's
//! benchmark logs, then aggregates per planner, a Markdown table and box plots.
//!
//! Problems ([`Case`]s) come from files (the committed library) and from seeded instances of
//! [`crate::generate`] (every [`crate::generate::InstanceKind`]).
//!
//! A run is one call of [`crate::plan::solve`] (plan, whole steps, verification by simulation)
//! in a thread of its own, timed by the wall clock around that call. With a time limit the
//! harness stops waiting when it passes and records the run as [`RunStatus::Timeout`]; the
//! planner cannot be interrupted, so its thread is left to finish detached, and at most a few
//! such threads are alive at once (new runs wait for them, so timed-out runs do not pile up and
//! slow the rest).
//!
//! `solved` means verified: a plan whose simulation kept every limit and reached the targets
//! (status `solved`, within 1e-6 mm) or the least pattern error the planner found (status
//! `approximate`). Failed verifications, infeasible, failed, too large, timed-out, panicked
//! and invalid runs are unsolved.
//!
//! Peak memory is not recorded per run: the only cheap measure on Linux, `VmHWM` in
//! `/proc/self/status`, is the whole process's high-water mark, and runs share the process
//! (several in parallel). [`process_peak_kib`] gives that process-wide figure, which the
//! Markdown summary reports once, labelled as such.
//!
//! - [`case`], the problems compared;
//! - [`row`], a run's row of `runs.csv` and its [`RunStatus`];
//! - [`run`](mod@run), the harness ([`Settings`], [`run()`], timeouts);
//! - [`aggregate`](mod@aggregate), gaps, aggregates (`compare.csv`), quantiles, box statistics;
//! - [`markdown`](mod@markdown), `compare.md`;
//! - [`plot`], the box plots `time.svg`, `steps.svg`;
//! - [`output`], writing the files;
//! - [`job`], a whole comparison from typed arguments, as `magswarm compare` runs it.

pub mod aggregate;
pub mod case;
pub mod job;
pub mod markdown;
pub mod output;
pub mod plot;
pub mod row;
pub mod run;

pub use aggregate::{
    aggregate, aggregate_one, box_stats, common_problems, fill_gaps, quantile, Aggregate,
};
pub use case::{generated_cases, Case};
pub use job::{Done, Job, JobError};
pub use markdown::{markdown, Meta};
pub use output::{write_outputs, write_rows};
pub use plot::box_plot_svg;
pub use row::{RunRow, RunStatus};
pub use run::{parse_cap, process_peak_kib, run, Settings};
