//! The run harness: every planner on every case, each run in a thread of its own, with an
//! optional time limit.

use super::{fill_gaps, Case, RunRow};
use crate::batch::{panic_message, Lookup};
use crate::plan;
use std::collections::{HashMap, HashSet};
use std::sync::{mpsc, Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// How to run the comparison; each field's default is given in its doc.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Planner names, in the order of the tables (default: [`plan::PLANNERS`]).
    pub planners: Vec<String>,
    /// Repetitions of every (problem, planner) pair (default 1).
    pub runs: usize,
    /// Per-run limit; `None` (the default) waits for every run.
    pub time_limit: Option<Duration>,
    /// Runs in parallel (0, the default: all cores).
    pub jobs: usize,
    /// Largest problem (robots) a planner is run on; larger ones are skipped, not recorded
    /// (default: no caps).
    pub max_robots: HashMap<String, usize>,
    /// Most timed-out runs left running at once; further runs wait for them (default 2).
    pub max_detached: usize,
    /// Where planner names are looked up (default [`plan::planner`]).
    pub lookup: Lookup,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            planners: plan::PLANNERS.iter().map(|s| s.to_string()).collect(),
            runs: 1,
            time_limit: None,
            jobs: 0,
            max_robots: HashMap::new(),
            max_detached: 2,
            lookup: plan::planner,
        }
    }
}

impl Settings {
    /// Whether `planner` runs on `case`.
    pub fn applies(&self, planner: &str, case: &Case) -> bool {
        self.max_robots
            .get(planner)
            .is_none_or(|&max| case.robots <= max)
    }
}

/// Parse `PLANNER=N` (a size cap for `--max-robots`).
pub fn parse_cap(text: &str) -> Result<(String, usize), String> {
    let (name, n) = text
        .split_once('=')
        .ok_or_else(|| format!("'{text}': expected PLANNER=N, e.g. exact=6"))?;
    let n = n
        .trim()
        .parse()
        .map_err(|_| format!("'{text}': {n} is not a number of robots"))?;
    Ok((name.trim().to_string(), n))
}

/// Counts the run threads alive (attached or detached) and holds new ones back at a cap.
struct Gate {
    alive: Mutex<usize>,
    freed: Condvar,
    cap: usize,
}

impl Gate {
    fn enter(self: &Arc<Self>) -> Ticket {
        let mut alive = self.alive.lock().unwrap_or_else(|e| e.into_inner());
        while *alive >= self.cap {
            alive = self.freed.wait(alive).unwrap_or_else(|e| e.into_inner());
        }
        *alive += 1;
        Ticket(Arc::clone(self))
    }
}

/// One alive run thread; leaves the gate when dropped (also when the thread unwinds).
struct Ticket(Arc<Gate>);

impl Drop for Ticket {
    fn drop(&mut self) {
        let mut alive = self.0.alive.lock().unwrap_or_else(|e| e.into_inner());
        *alive -= 1;
        self.0.freed.notify_all();
    }
}

/// Share of a run's time limit given to planning as its budget; the rest is for whole steps and
/// verification. A run that still passes the limit is recorded as a timeout.
const PLANNING_SHARE: f64 = 0.8;

enum Outcome {
    Row(Box<RunRow>),
    Panic(String, f64),
}

/// Run `planner` (found by `lookup`) on `case` once, in a thread of its own, waiting at most
/// `limit`.
fn run_once(
    case: &Case,
    planner: &str,
    run: usize,
    settings: &Settings,
    gate: &Arc<Gate>,
) -> RunRow {
    let (limit, lookup) = (settings.time_limit, settings.lookup);
    let problem = match &case.problem {
        Ok(p) => Arc::clone(p),
        Err(why) => return RunRow::invalid(case, planner, run, why),
    };
    let ticket = gate.enter();
    let (tx, rx) = mpsc::channel();
    let job_case = Case {
        problem: Ok(Arc::clone(&problem)),
        ..case.clone()
    };
    let name = planner.to_string();
    let started = Instant::now();
    let spawned = std::thread::Builder::new()
        .name(format!("{}:{planner}", case.name))
        .stack_size(32 << 20)
        .spawn(move || {
            let _ticket = ticket;
            // One thread per run: the planners' own parallel work stays inside the run, so
            // concurrent runs neither share nor steal it and each time is a one-thread time.
            let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().ok();
            let clock = Instant::now();
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let p = lookup(&name).expect("planner names are checked first");
                // The planner stops itself at the limit; the harness waits a little longer.
                let deadline = limit.map(|l| clock + l.mul_f64(PLANNING_SHARE));
                let solve = || crate::pipeline::solve_within(&problem, p.as_ref(), deadline);
                match &one {
                    Some(pool) => pool.install(solve),
                    None => solve(),
                }
            }));
            let ms = clock.elapsed().as_secs_f64() * 1e3;
            let outcome = match result {
                Ok(report) => Outcome::Row(Box::new(RunRow::of_report(
                    &job_case, &name, run, &report, ms,
                ))),
                Err(payload) => Outcome::Panic(panic_message(payload.as_ref()), ms),
            };
            // The harness may have stopped waiting: then nobody receives.
            let _ = tx.send(outcome);
        });
    if let Err(e) = spawned {
        return RunRow::panicked(
            case,
            planner,
            run,
            0.0,
            &format!("cannot start a thread: {e}"),
        );
    }
    let received = match limit {
        Some(limit) => rx.recv_timeout(limit).map_err(|e| match e {
            mpsc::RecvTimeoutError::Timeout => true,
            mpsc::RecvTimeoutError::Disconnected => false,
        }),
        None => rx.recv().map_err(|_| false),
    };
    let waited = started.elapsed().as_secs_f64() * 1e3;
    match received {
        Ok(Outcome::Row(row)) => *row,
        Ok(Outcome::Panic(msg, ms)) => RunRow::panicked(case, planner, run, ms, &msg),
        Err(true) => RunRow::timeout(
            case,
            planner,
            run,
            waited,
            limit.expect("timeouts need a limit"),
        ),
        Err(false) => RunRow::panicked(case, planner, run, waited, "the run thread vanished"),
    }
}

/// Run every planner of `settings` on every case it applies to, `settings.runs` times, and
/// fill the gaps. Rows come in the order case, planner, run. `progress` is called after
/// every run with the number of runs done and planned.
pub fn run(
    cases: &[Case],
    settings: &Settings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<RunRow>, String> {
    use rayon::prelude::*;
    for name in &settings.planners {
        if (settings.lookup)(name).is_none() {
            return Err(format!(
                "unknown planner '{name}' (known: {})",
                plan::PLANNERS.join(", ")
            ));
        }
    }
    for name in settings.max_robots.keys() {
        if !settings.planners.contains(name) {
            return Err(format!(
                "--max-robots names '{name}', which is not among the planners compared"
            ));
        }
    }
    let mut seen = HashSet::new();
    for case in cases {
        if !seen.insert(case.name.as_str()) {
            return Err(format!(
                "two problems are named '{}': names identify problems in the comparison",
                case.name
            ));
        }
    }
    let jobs: Vec<(usize, &str, usize)> = cases
        .iter()
        .enumerate()
        .flat_map(|(i, case)| {
            settings
                .planners
                .iter()
                .filter(move |p| settings.applies(p, case))
                .flat_map(move |p| (1..=settings.runs).map(move |r| (i, p.as_str(), r)))
        })
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.jobs)
        .build()
        .map_err(|e| format!("--jobs: {e}"))?;
    let workers = pool.current_num_threads();
    let gate = Arc::new(Gate {
        alive: Mutex::new(0),
        freed: Condvar::new(),
        cap: workers + settings.max_detached,
    });
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut rows: Vec<RunRow> = pool.install(|| {
        jobs.par_iter()
            .with_max_len(1)
            .map(|&(i, planner, r)| {
                let row = run_once(&cases[i], planner, r, settings, &gate);
                let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(k, jobs.len());
                row
            })
            .collect()
    });
    fill_gaps(&mut rows);
    Ok(rows)
}

/// The process's peak resident set (VmHWM, KiB) on Linux: the whole process, all runs together.
pub fn process_peak_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}
