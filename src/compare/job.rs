//! A whole comparison as `magswarm compare` runs it: the cases from files and generators, the
//! settings from typed arguments, the runs, the aggregates and the files.

use super::{aggregate, generated_cases, parse_cap, process_peak_kib, run, write_outputs};
use super::{Aggregate, Case, Meta, RunRow, Settings};
use crate::batch::{self, BatchError};
use crate::export::ExportError;
use crate::generate::{self, InstanceKind};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// What to compare and where to write it (the arguments of `magswarm compare`).
#[derive(Debug, Clone, Default)]
pub struct Job {
    /// Problem files or folders (searched recursively; schedule files are skipped).
    pub paths: Vec<PathBuf>,
    /// Planner names; empty: every planner of [`crate::plan::PLANNERS`].
    pub planners: Vec<String>,
    /// Runs of every planner on every problem.
    pub runs: usize,
    /// Per-run time limit (s), positive.
    pub time_limit_s: Option<f64>,
    /// Runs in parallel; none: all cores.
    pub jobs: Option<usize>,
    /// Generated instance kinds, sizes, first seed and instances per kind and size (default 1
    /// when kinds are given).
    pub kinds: Vec<InstanceKind>,
    pub sizes: Vec<usize>,
    pub seed: u64,
    pub count: Option<u64>,
    /// Size caps `PLANNER=N`.
    pub max_robots: Vec<String>,
    /// Output folder.
    pub out: PathBuf,
    /// The command line, quoted in `compare.md`.
    pub command: String,
}

/// Why a comparison did not run or was not written.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The arguments do not make a comparison.
    #[error("{0}")]
    Usage(String),
    /// A folder could not be listed.
    #[error("{0}")]
    Batch(#[from] BatchError),
    /// An output file could not be written.
    #[error("{0}")]
    Export(#[from] ExportError),
}

/// A comparison run and written.
#[derive(Debug, Clone)]
pub struct Done {
    pub rows: Vec<RunRow>,
    pub aggregates: Vec<Aggregate>,
    /// Wall time of the whole comparison (s).
    pub wall_s: f64,
}

impl Job {
    /// The settings the arguments give.
    pub fn settings(&self) -> Result<Settings, JobError> {
        let time_limit = match self.time_limit_s {
            Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
            Some(s) => {
                return Err(JobError::Usage(format!(
                    "--time-limit {s}: must be positive"
                )))
            }
            None => None,
        };
        let mut settings = Settings {
            runs: self.runs,
            time_limit,
            jobs: self.jobs.unwrap_or(0),
            ..Default::default()
        };
        if !self.planners.is_empty() {
            settings.planners = self.planners.clone();
        }
        for cap in &self.max_robots {
            let (name, n) =
                parse_cap(cap).map_err(|e| JobError::Usage(format!("--max-robots {e}")))?;
            settings.max_robots.insert(name, n);
        }
        Ok(settings)
    }

    /// The cases: the problem files (refused ones included, their runs `invalid`), then the
    /// generated instances.
    pub fn cases(&self) -> Result<Vec<Case>, JobError> {
        self.settings()?;
        let usage = |e: generate::GenerateError| JobError::Usage(format!("--n {e}"));
        generate::check_sizes(&self.sizes).map_err(usage)?;
        if self.kinds.is_empty() && (self.count.is_some() || !self.sizes.is_empty()) {
            return Err(JobError::Usage("--n and --count need --kind".into()));
        }
        if self.sizes.is_empty() && self.kinds.iter().any(|k| *k != InstanceKind::Reverse) {
            return Err(JobError::Usage(
                "--kind designed or given needs --n (robots per instance)".into(),
            ));
        }
        let count = if self.kinds.is_empty() {
            0
        } else {
            self.count.unwrap_or(1)
        };
        let mut files = batch::collect(&self.paths)?;
        files.retain(|f| !batch::is_schedule(f));
        files.dedup();
        let mut cases: Vec<Case> = files.iter().map(|f| Case::from_file(f)).collect();
        cases.extend(generated_cases(&self.kinds, &self.sizes, self.seed, count));
        if cases.is_empty() {
            return Err(JobError::Usage(
                "no problems: give files or folders, or --kind, --n and --count".into(),
            ));
        }
        Ok(cases)
    }

    /// Run every planner on `cases` (from [`Job::cases`]) and write the files into `out`;
    /// `progress` gets the runs done and planned after every run. `started` is when the
    /// comparison began (for its wall time).
    pub fn run(
        &self,
        cases: &[Case],
        started: Instant,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Done, JobError> {
        let settings = self.settings()?;
        let rows = run(cases, &settings, progress).map_err(JobError::Usage)?;
        let aggregates = aggregate(&rows, &settings.planners);
        let skipped = settings
            .planners
            .iter()
            .map(|p| {
                (
                    p.clone(),
                    cases.iter().filter(|c| !settings.applies(p, c)).count(),
                )
            })
            .filter(|(_, n)| *n > 0)
            .collect();
        let meta = Meta {
            command: self.command.clone(),
            wall_s: started.elapsed().as_secs_f64(),
            jobs: rayon::ThreadPoolBuilder::new()
                .num_threads(settings.jobs)
                .build()
                .map_or(1, |p| p.current_num_threads()),
            time_limit: settings.time_limit,
            process_peak_kib: process_peak_kib(),
            skipped,
        };
        write_outputs(&self.out, &rows, &aggregates, &settings.planners, &meta)?;
        Ok(Done {
            rows,
            aggregates,
            wall_s: meta.wall_s,
        })
    }
}
