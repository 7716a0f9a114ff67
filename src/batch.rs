//! Batches: the problem files of a command line, solved by one or more planners in parallel,
//! each plan verified and exported to its own folder, and one `summary.csv`.
//!
//! Nothing a file says chooses a path outside the output folder: a problem's name becomes its
//! folder only once it is one plain path component ([`crate::input::problem_name_problem`]),
//! and names must differ ignoring case within a batch. A planner that panics fails its own row;
//! the batch goes on.

use crate::export::{self, ExportError, SummaryRow};
use crate::problem::Problem;
use crate::status::Status;
use crate::{input, pipeline, plan, report};
use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use thiserror::Error;

/// Why a batch could not run at all.
#[derive(Debug, Error)]
pub enum BatchError {
    /// A folder could not be listed.
    #[error("{}: cannot list: {source}", path.display())]
    List {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The output folder is not a folder.
    #[error("--out {}: {why}", path.display())]
    OutputFolder { path: PathBuf, why: String },
    /// A planner name no planner has.
    #[error("unknown planner '{0}' (known: {known})", known = plan::PLANNERS.join(", "))]
    UnknownPlanner(String),
    /// The thread pool could not be built.
    #[error("--jobs: {0}")]
    Jobs(String),
    /// `summary.csv` could not be written.
    #[error("{0}")]
    Summary(#[from] ExportError),
}

/// The files a command line names: a file is taken whatever its name (it was asked for); a
/// folder is searched recursively for `*.toml` files, in sorted order.
pub fn collect(paths: &[PathBuf]) -> Result<Vec<PathBuf>, BatchError> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            scan(p, &mut out)?;
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

fn scan(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), BatchError> {
    let list = |source| BatchError::List {
        path: dir.to_path_buf(),
        source,
    };
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(list)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .map_err(list)?;
    entries.sort();
    for p in entries {
        if p.is_dir() {
            scan(&p, out)?;
        } else if p.extension().is_some_and(|e| e == "toml") {
            out.push(p);
        }
    }
    Ok(())
}

/// Whether `path` is a schedule file by its name (`*.schedule.toml`).
pub fn is_schedule(path: &Path) -> bool {
    path.to_string_lossy().ends_with(".schedule.toml")
}

/// What one (problem, planner) job gave.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub row: SummaryRow,
    /// The readable report.
    pub text: String,
    /// Why the plan's files could not be written, if they could not.
    pub export_error: Option<String>,
}

/// Everything a batch did, in file order, then planner order.
#[derive(Debug, Clone)]
pub struct Batch {
    pub outcomes: Vec<Outcome>,
    /// Where `summary.csv` was written, with an output folder.
    pub summary: Option<PathBuf>,
}

impl Outcome {
    /// Verified (solved or approximate) and, with an output folder, exported (an export
    /// failure makes the row `export failed`). Whether that was expected is `row.as_expected`.
    pub fn solved(&self) -> bool {
        self.row.status.verified()
    }
}

impl Batch {
    pub fn unsolved(&self) -> usize {
        self.outcomes.iter().filter(|o| !o.solved()).count()
    }

    /// Rows whose status differs from what their file expects (refused files included).
    pub fn surprises(&self) -> usize {
        self.outcomes.iter().filter(|o| !o.row.as_expected).count()
    }

    pub fn export_failures(&self) -> usize {
        self.outcomes
            .iter()
            .filter(|o| o.export_error.is_some())
            .count()
    }
}

/// Finds a planner by name.
pub type Lookup = fn(&str) -> Option<Box<dyn plan::Planner>>;

/// How a batch runs.
#[derive(Clone)]
pub struct Settings {
    /// Planner names; empty: each file's own `planner`, else `relaxed`.
    pub planners: Vec<String>,
    /// Output folder for `<problem>/<planner>/` and `summary.csv`; none: nothing is written.
    pub out: Option<PathBuf>,
    /// Threads (0, the default: all cores).
    pub jobs: usize,
    /// Where planner names are looked up; default [`plan::planner`].
    pub lookup: Lookup,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            planners: Vec::new(),
            out: None,
            jobs: 0,
            lookup: plan::planner,
        }
    }
}

/// The planner a file asks for when the command line names none.
pub const DEFAULT_PLANNER: &str = "relaxed";

/// A problem file read, and the folder name it gets in this batch.
enum Entry {
    Ready(Box<Problem>),
    Refused(String, String),
}

/// Read `files` (schedule files are left out), name their folders, solve every (problem,
/// planner) pair in parallel, export each and write `summary.csv`. `progress` is called once
/// per finished job.
pub fn solve(
    files: &[PathBuf],
    settings: &Settings,
    progress: &(dyn Fn() + Sync),
) -> Result<Batch, BatchError> {
    use rayon::prelude::*;
    if let Some(name) = settings
        .planners
        .iter()
        .find(|n| (settings.lookup)(n).is_none())
    {
        return Err(BatchError::UnknownPlanner(name.clone()));
    }
    if let Some(dir) = &settings.out {
        if dir.exists() && !dir.is_dir() {
            return Err(BatchError::OutputFolder {
                path: dir.clone(),
                why: "is a file, not a folder".into(),
            });
        }
    }
    let files: Vec<&PathBuf> = files.iter().filter(|f| !is_schedule(f)).collect();
    let entries = name_folders(&files);
    let jobs: Vec<(usize, Option<String>)> = (0..entries.len())
        .flat_map(|k| {
            if settings.planners.is_empty() {
                vec![(k, None)]
            } else {
                settings
                    .planners
                    .iter()
                    .map(|p| (k, Some(p.clone())))
                    .collect()
            }
        })
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.jobs)
        .build()
        .map_err(|e| BatchError::Jobs(e.to_string()))?;
    // A job whose planner returns another listed planner's plan on its problem (maneuver
    // with no obstacles: relaxed's) takes that job's report instead of planning it again.
    let source: Vec<Option<usize>> = jobs
        .iter()
        .map(|(k, planner)| {
            let Entry::Ready(problem) = &entries[*k] else {
                return None;
            };
            let other = (settings.lookup)(planner.as_deref()?)?.same_plan_as(problem)?;
            jobs.iter()
                .position(|(j, p)| j == k && p.as_deref() == Some(other))
        })
        .collect();
    let needed: Vec<bool> = (0..jobs.len())
        .map(|at| source.contains(&Some(at)))
        .collect();
    // One problem's planners share their conic solutions and refits (answers as alone),
    // released once the last of its planning jobs is done, so a long batch holds those of
    // about one problem per thread.
    let shared: Vec<pipeline::Shared> = entries.iter().map(|_| pipeline::Shared::new()).collect();
    let planning: Vec<AtomicUsize> = (0..entries.len()).map(|_| AtomicUsize::new(0)).collect();
    for ((k, _), _) in jobs.iter().zip(&source).filter(|(_, from)| from.is_none()) {
        planning[*k].fetch_add(1, Ordering::SeqCst);
    }
    // Reports (trajectories included) are kept only where a later job takes them.
    let planned: Vec<Option<(Outcome, Option<pipeline::Report>)>> = pool.install(|| {
        (jobs.par_iter().zip(&source).zip(&needed))
            .map(|(((k, planner), from), &needed)| {
                from.is_none().then(|| {
                    let (outcome, report) = run_job(
                        &entries[*k],
                        planner.as_deref(),
                        settings,
                        None,
                        &shared[*k],
                    );
                    if planning[*k].fetch_sub(1, Ordering::SeqCst) == 1 {
                        shared[*k].release();
                    }
                    progress();
                    (outcome, report.filter(|_| needed))
                })
            })
            .collect()
    });
    let outcomes: Vec<Outcome> = pool.install(|| {
        (jobs.par_iter().zip(&source).enumerate())
            .map(|(at, ((k, planner), from))| match from {
                None => planned[at].as_ref().map(|(o, _)| o.clone()),
                Some(j) => {
                    let earlier = planned[*j].as_ref().and_then(|(_, r)| r.as_ref());
                    let (outcome, _) = run_job(
                        &entries[*k],
                        planner.as_deref(),
                        settings,
                        earlier,
                        &shared[*k],
                    );
                    progress();
                    Some(outcome)
                }
            })
            .map(|o| o.expect("every job planned or its source planned"))
            .collect()
    });
    let summary = match &settings.out {
        Some(dir) => {
            let rows: Vec<SummaryRow> = outcomes.iter().map(|o| o.row.clone()).collect();
            let path = dir.join("summary.csv");
            export::write_csv_file(&path, |w| export::write_summary_csv(w, &rows))?;
            Some(path)
        }
        None => None,
    };
    Ok(Batch { outcomes, summary })
}

/// Read every file and refuse names that are unsafe as folders or that collide, ignoring
/// case, with an earlier file's.
fn name_folders(files: &[&PathBuf]) -> Vec<Entry> {
    let mut taken: HashMap<String, PathBuf> = HashMap::new();
    files
        .iter()
        .map(|file| {
            let stem = file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let problem = match input::load_problem(file) {
                Ok(p) => p,
                Err(e) => return Entry::Refused(stem, e.to_string()),
            };
            if !is_one_component(&problem.name) {
                let why = format!(
                    "{}: name: '{}' cannot name an output folder",
                    file.display(),
                    problem.name
                );
                return Entry::Refused(problem.name, why);
            }
            let key = problem.name.to_lowercase();
            if let Some(first) = taken.get(&key) {
                let why = format!(
                    "{}: name: '{}' is already the name of {} in this batch (names must differ, ignoring case, as they name output folders)",
                    file.display(),
                    problem.name,
                    first.display()
                );
                return Entry::Refused(problem.name, why);
            }
            taken.insert(key, file.to_path_buf());
            Entry::Ready(Box::new(problem))
        })
        .collect()
}

/// Whether `name` is exactly one ordinary path component (a second guard behind the
/// validation of names): safe as an output folder.
pub fn is_one_component(name: &str) -> bool {
    let mut parts = Path::new(name).components();
    matches!(
        (parts.next(), parts.next()),
        (Some(Component::Normal(c)), None) if c == std::ffi::OsStr::new(name)
    )
}

/// Solve one job, or with `earlier` (the report of the planner whose plan this one's is) take
/// that plan under this planner's name; its report too, when it planned.
fn run_job(
    entry: &Entry,
    planner: Option<&str>,
    settings: &Settings,
    earlier: Option<&pipeline::Report>,
    shared: &pipeline::Shared,
) -> (Outcome, Option<pipeline::Report>) {
    let problem = match entry {
        Entry::Ready(p) => p,
        Entry::Refused(name, why) => {
            let outcome = Outcome {
                row: SummaryRow::refused(name, planner.unwrap_or(DEFAULT_PLANNER), why.clone()),
                text: format!("refused {why}\n"),
                export_error: None,
            };
            return (outcome, None);
        }
    };
    let name = planner
        .or(problem.planner.as_deref())
        .unwrap_or(DEFAULT_PLANNER)
        .to_string();
    let (mut outcome, report) = solve_one(problem, &name, settings, earlier, shared);
    let expected = problem.expect.of(&name);
    let row = &mut outcome.row;
    row.expected = Some(expected);
    row.as_expected = row.status == expected || row.status == Status::NotApplicable;
    if !row.as_expected {
        outcome.text.push_str(&format!(
            "  surprise: expected {expected} (the file's [expect]), got {}\n",
            row.status
        ));
    }
    (outcome, report)
}

/// Plan, verify and export one problem with the planner `name` (or export `earlier`'s plan
/// under its name), catching a panic.
fn solve_one(
    problem: &Problem,
    name: &str,
    settings: &Settings,
    earlier: Option<&pipeline::Report>,
    shared: &pipeline::Shared,
) -> (Outcome, Option<pipeline::Report>) {
    let Some(p) = (settings.lookup)(name) else {
        let why = format!("planner: unknown planner '{name}' (the file's `planner`)");
        let outcome = Outcome {
            row: SummaryRow::refused(&problem.name, name, why.clone()),
            text: format!("{} [{name}]: {why}\n", problem.name),
            export_error: None,
        };
        return (outcome, None);
    };
    let solved = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let report = match earlier {
            Some(r) => pipeline::Report {
                planner: name.to_string(),
                notes: std::iter::once(format!("the plan of {} (planned once)", r.planner))
                    .chain(r.notes.iter().cloned())
                    .collect(),
                ..r.clone()
            },
            None => pipeline::solve_shared(problem, p.as_ref(), None, shared),
        };
        let exported = match &settings.out {
            Some(dir) => {
                export::write_report_dir(&dir.join(&problem.name).join(name), problem, &report)
            }
            None => Ok(()),
        };
        (report, exported)
    }));
    match solved {
        Ok((report, exported)) => {
            let mut row = SummaryRow::of(&report);
            let mut text = report::text(&report);
            let export_error = exported.err().map(|e| e.to_string());
            if let Some(why) = &export_error {
                row.status = Status::ExportFailed;
                row.reason = format!("export: {why}");
                text.push_str(&format!("  export failed: {why}\n"));
            }
            let outcome = Outcome {
                row,
                text,
                export_error,
            };
            (outcome, Some(report))
        }
        Err(panic) => {
            let msg = panic_message(panic.as_ref());
            let why = format!("the planner panicked: {msg}");
            let mut row = SummaryRow::refused(&problem.name, name, why.clone());
            row.status = Status::Failed;
            let outcome = Outcome {
                row,
                text: format!("{} [{name}]: failed\n  reason: {why}\n", problem.name),
                export_error: None,
            };
            (outcome, None)
        }
    }
}

/// The message a panic carried (its `&str` or `String` payload).
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_component_names_only() {
        assert!(is_one_component("hexagon"));
        assert!(is_one_component("a b.c"));
        for bad in ["", ".", "..", "a/b", "/abs", "../x", "x/"] {
            assert!(!is_one_component(bad), "{bad}");
        }
    }
}
