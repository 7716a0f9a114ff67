//! Planner comparison: every planner on every problem, one row per run, in the spirit of OMPL's
//! benchmark logs, then aggregates per planner, a Markdown table and box plots.
//!
//! Problems come from files (the committed library) and from seeded generated instances: the
//! two pattern kinds of [`crate::generate`] and [`InstanceKind::Reverse`], a two-robot reverse
//! maneuver through a channel with random width, walls and places (built here).
//!
//! A run is one call of [`plan::solve`] (plan, whole steps, verification by simulation) in a
//! thread of its own, timed by the wall clock around that call. With a time limit the harness
//! stops waiting when it passes and records the run as `timeout`; the planner cannot be
//! interrupted, so its thread is left to finish detached, and at most a few such threads are
//! alive at once (new runs wait for them, so timed-out runs do not pile up and slow the rest).
//!
//! `solved` means verified: a plan whose simulation kept every limit and reached the targets
//! (status `solved`, within 1e-6 mm) or the least pattern error the planner found (status
//! `approximate`). Failed verifications, infeasible, failed, timed-out, panicked and invalid
//! runs are unsolved.
//!
//! Peak memory is not recorded per run: the only cheap measure on Linux, `VmHWM` in
//! `/proc/self/status`, is the whole process's high-water mark, and runs share the process
//! (several in parallel). [`process_peak_kib`] gives that process-wide figure, which the
//! Markdown summary reports once, labelled as such.

use crate::generate::{self, to_toml};
use crate::geometry::Point;
use crate::geometry::Polygon;
use crate::plan::{self, Report, Status};
use crate::problem::{Limits, Obstacle, Problem, RobotSlot, Targets};
use crate::robot::{Design, PAPER_SEPARATIONS_MM};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt::{self, Write as _};
use std::path::Path;
use std::str::FromStr;
use std::sync::{mpsc, Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

// ---------------------------------------------------------------------------------------------
// Instances.

/// Kinds of generated instance: the two pattern kinds of [`crate::generate`] and the reverse
/// maneuver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InstanceKind {
    /// [`generate::Kind::Designed`].
    Designed,
    /// [`generate::Kind::Given`].
    Given,
    /// Two secondary robots of different separations above a wall with one channel, to end
    /// below it (the paper's reverse maneuver, Fig. 10) with random channel width and offset,
    /// wall thickness, separations, starts and targets. Always two robots.
    Reverse,
}

impl InstanceKind {
    pub const ALL: [InstanceKind; 3] = [
        InstanceKind::Designed,
        InstanceKind::Given,
        InstanceKind::Reverse,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            InstanceKind::Designed => "designed",
            InstanceKind::Given => "given",
            InstanceKind::Reverse => "reverse",
        }
    }

    /// Robots of this kind's instance for a requested `n` (the reverse kind always has two).
    pub fn robots(self, n: usize) -> usize {
        match self {
            InstanceKind::Reverse => 2,
            _ => n,
        }
    }
}

impl fmt::Display for InstanceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for InstanceKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "designed" => Ok(InstanceKind::Designed),
            "given" => Ok(InstanceKind::Given),
            "reverse" => Ok(InstanceKind::Reverse),
            _ => Err(format!(
                "unknown instance kind '{s}' (known: designed, given, reverse)"
            )),
        }
    }
}

/// The generated instance of `kind` with `n` robots (ignored for [`InstanceKind::Reverse`])
/// for `seed`, named `KIND-nN-sSEED` (e.g. `reverse-n2-s7`), checked by writing it as a problem
/// file and reading it back, so it is exactly what `magswarm generate` writes.
pub fn generate_instance(kind: InstanceKind, n: usize, seed: u64) -> Result<Problem, String> {
    let problem = match kind {
        InstanceKind::Designed => {
            generate::generate(generate::Kind::Designed, n, seed).map_err(|e| e.to_string())?
        }
        InstanceKind::Given => {
            generate::generate(generate::Kind::Given, n, seed).map_err(|e| e.to_string())?
        }
        InstanceKind::Reverse => reverse(seed),
    };
    let text = to_toml(&problem);
    let file = format!("{}.toml", problem.name);
    crate::input::parse_problem(Path::new(&file), &text).map_err(|e| e.to_string())
}

/// SplitMix64, as in [`crate::generate`] (kept separate so that module's streams stay as they
/// are): an instance depends on its seed only.
struct Rng(u64);

impl Rng {
    const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

    fn new(seed: u64, tag: u64) -> Self {
        let mut r = Rng(seed);
        let mixed = r.next_u64();
        r.0 = mixed ^ tag.wrapping_mul(Self::GAMMA);
        r
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(Self::GAMMA);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        lo + (hi - lo) * unit
    }

    fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }
}

fn milli(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

fn half(v: f64) -> f64 {
    (v * 2.0).round() / 2.0
}

/// The reverse-maneuver instance for `seed` (see [`InstanceKind::Reverse`]).
///
/// The wall lies across the default 120 x 120 mm workspace at `|y| <= h` (h in 3..6 mm) with a
/// channel of width 8..24 mm centred at x in -15..15 mm; the robots (secondary design, two
/// different separations of 3, 5, 7, 9 mm) start 20..45 mm above the middle line and must end
/// 20..45 mm below it, each pair 2 mm more than the minimum distance (9..12 mm) to 32 mm apart,
/// in the same left-to-right order. Narrow channels are infeasible by design (the footprints
/// are 10 x 3 mm).
fn reverse(seed: u64) -> Problem {
    let mut rng = Rng::new(seed, 3);
    let first = rng.below(4);
    let second = (first + 1 + rng.below(3)) % 4;
    let seps = [PAPER_SEPARATIONS_MM[first], PAPER_SEPARATIONS_MM[second]];
    let width = half(rng.range(8.0, 24.0));
    let centre = half(rng.range(-15.0, 15.0));
    let h = half(rng.range(3.0, 6.0));
    let min_distance = half(rng.range(9.0, 12.0));
    let pair = |rng: &mut Rng, sign: f64| {
        let y = sign * milli(rng.range(20.0, 45.0));
        let apart = rng.range(min_distance + 2.0, 32.0);
        let mid = rng.range(-20.0, 20.0);
        [
            Point::new(milli(mid - apart / 2.0), y),
            Point::new(milli(mid + apart / 2.0), y),
        ]
    };
    let starts = pair(&mut rng, 1.0);
    let targets = pair(&mut rng, -1.0);
    let wall = |x0: f64, x1: f64| {
        Polygon::new(vec![
            Point::new(x0, -h),
            Point::new(x1, -h),
            Point::new(x1, h),
            Point::new(x0, h),
        ])
    };
    let (left, right) = (centre - width / 2.0, centre + width / 2.0);
    let slots = (0..2)
        .map(|k| {
            let name = format!("r{}", k + 1);
            RobotSlot {
                robot: Some(Design::Secondary.robot(name.clone(), seps[k])),
                name,
                start: Some(starts[k]),
            }
        })
        .collect();
    Problem {
        name: format!("reverse-n2-s{seed}"),
        description: format!(
            "generated: reverse through a {width} mm channel, secondary robots s = {} and {} mm, seed {seed}",
            seps[0], seps[1]
        ),
        planner: None,
        workspace: Default::default(),
        slots,
        inventory: Vec::new(),
        heading_deg: 0.0,
        start_region: None,
        targets: Targets::Points(targets.to_vec()),
        assignment: crate::problem::Assignment::Fixed,
        final_place: None,
        obstacles: vec![
            Obstacle {
                name: "left".into(),
                polygon: wall(-60.0, left),
            },
            Obstacle {
                name: "right".into(),
                polygon: wall(right, 60.0),
            },
        ],
        limits: Limits {
            sweep_min_deg: 10.0,
            sweep_max_deg: 40.0,
            min_distance_mm: min_distance,
            ..Limits::default()
        },
        coils: Default::default(),
    }
}

/// One problem of the comparison.
#[derive(Debug, Clone)]
pub struct Instance {
    /// The problem's name (or the file stem when the file was refused).
    pub name: String,
    /// `library` for files, the kind for generated instances (and for files named like them).
    pub set: String,
    /// The generator's seed, for generated instances.
    pub seed: Option<u64>,
    /// Robots (slots) of the problem; 0 when it was refused.
    pub robots: usize,
    /// The problem, or why it was refused.
    pub problem: Result<Arc<Problem>, String>,
}

impl Instance {
    fn of(problem: Result<Problem, String>, fallback: String) -> Instance {
        let name = problem.as_ref().map_or(fallback, |p| p.name.clone());
        let (set, seed) = match parse_generated_name(&name) {
            Some((kind, _, seed)) => (kind.as_str().to_string(), Some(seed)),
            None => ("library".to_string(), None),
        };
        Instance {
            robots: problem.as_ref().map_or(0, |p| p.slots.len()),
            name,
            set,
            seed,
            problem: problem.map(Arc::new),
        }
    }

    /// The problem file at `path` (refused files become instances whose runs are `invalid`).
    pub fn from_file(path: &Path) -> Instance {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Instance::of(
            crate::input::load_problem(path).map_err(|e| e.to_string()),
            stem,
        )
    }

    /// A generated instance.
    pub fn generated(kind: InstanceKind, n: usize, seed: u64) -> Instance {
        let robots = kind.robots(n);
        let mut inst = Instance::of(
            generate_instance(kind, n, seed),
            format!("{kind}-n{robots}-s{seed}"),
        );
        inst.set = kind.as_str().to_string();
        inst.seed = Some(seed);
        inst
    }

    /// An instance of a problem already in memory (named by the problem, set `library`).
    pub fn from_problem(problem: Problem) -> Instance {
        let fallback = problem.name.clone();
        Instance::of(Ok(problem), fallback)
    }
}

/// `(kind, n, seed)` of a name `KIND-nN-sSEED` as the generators give.
pub fn parse_generated_name(name: &str) -> Option<(InstanceKind, usize, u64)> {
    let mut parts = name.split('-');
    let kind: InstanceKind = parts.next()?.parse().ok()?;
    let n = parts.next()?.strip_prefix('n')?.parse().ok()?;
    let seed = parts.next()?.strip_prefix('s')?.parse().ok()?;
    parts.next().is_none().then_some((kind, n, seed))
}

/// Generated instances: every kind, every `n` (once for the reverse kind, which always has two
/// robots) and seeds `seed..seed + count`, in that order.
pub fn generated_instances(
    kinds: &[InstanceKind],
    sizes: &[usize],
    seed: u64,
    count: u64,
) -> Vec<Instance> {
    let mut out = Vec::new();
    for &kind in kinds {
        let sizes: Vec<usize> = if kind == InstanceKind::Reverse {
            vec![2]
        } else {
            sizes.to_vec()
        };
        for n in sizes {
            for s in seed..seed.saturating_add(count) {
                out.push(Instance::generated(kind, n, s));
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Rows.

/// `timeout`: the run passed the time limit (its planner was left to finish detached).
pub const TIMEOUT: &str = "timeout";
/// `panic`: the planner panicked.
pub const PANIC: &str = "panic";
/// `invalid`: the problem file was refused.
pub const INVALID: &str = "invalid";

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
    /// solved, approximate, infeasible, failed verification, failed, timeout, panic, invalid.
    pub status: String,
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
    /// Length of the plan's path in (A, B) space ([`plan::Plan::unit_path_length`]).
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
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub lower_bound: Option<f64>,
    /// Whether the planner claims its plan optimal.
    pub optimal: bool,
    /// Best objective of the same kind among verified runs on this problem (any planner).
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub best_objective: Option<f64>,
    /// The planner that reached `best_objective` (exact when it ties).
    pub best_by: Option<String>,
    /// (objective - best_objective) / best_objective.
    #[serde(serialize_with = "crate::export::finite_opt")]
    pub gap: Option<f64>,
    pub reason: String,
}

impl RunRow {
    fn blank(inst: &Instance, planner: &str, run: usize, status: &str, reason: String) -> RunRow {
        RunRow {
            problem: inst.name.clone(),
            set: inst.set.clone(),
            robots: inst.robots,
            planner: planner.to_string(),
            run,
            seed: inst.seed,
            status: status.to_string(),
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
            lower_bound: None,
            optimal: false,
            best_objective: None,
            best_by: None,
            gap: None,
            reason,
        }
    }

    /// The row of a finished run: `report` from [`plan::solve`], `time_ms` its wall time.
    pub fn of_report(
        inst: &Instance,
        planner: &str,
        run: usize,
        report: &Report,
        time_ms: f64,
    ) -> RunRow {
        let solved = matches!(report.status, Status::Solved | Status::Approximate);
        let mut row = RunRow::blank(
            inst,
            planner,
            run,
            report.status.as_str(),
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
        row.lower_bound = report.lower_bound;
        row.optimal = report.optimal;
        row
    }

    /// The row of a run that passed the time limit after `waited_ms`.
    pub fn timeout(
        inst: &Instance,
        planner: &str,
        run: usize,
        waited_ms: f64,
        limit: Duration,
    ) -> RunRow {
        let mut row = RunRow::blank(
            inst,
            planner,
            run,
            TIMEOUT,
            format!("no result within the {} s limit", limit.as_secs_f64()),
        );
        row.time_ms = Some(waited_ms);
        row
    }

    /// The row of a run whose planner panicked.
    pub fn panicked(
        inst: &Instance,
        planner: &str,
        run: usize,
        time_ms: f64,
        message: &str,
    ) -> RunRow {
        let mut row = RunRow::blank(inst, planner, run, PANIC, format!("panicked: {message}"));
        row.time_ms = Some(time_ms);
        row
    }

    /// The row of a run on a refused problem.
    pub fn invalid(inst: &Instance, planner: &str, run: usize, why: &str) -> RunRow {
        RunRow::blank(inst, planner, run, INVALID, why.to_string())
    }
}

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
        let pick = |status: &str| -> Option<(f64, String)> {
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
        let (kind, best) = match pick("solved") {
            Some(b) => ("solved", Some(b)),
            None => ("approximate", pick("approximate")),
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

// ---------------------------------------------------------------------------------------------
// Running.

/// How to run the comparison.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Planner names, in the order of the tables.
    pub planners: Vec<String>,
    /// Repetitions of every (problem, planner) pair.
    pub runs: usize,
    /// Per-run limit; `None` waits for every run.
    pub time_limit: Option<Duration>,
    /// Runs in parallel (0: all cores).
    pub jobs: usize,
    /// Largest problem (robots) a planner is run on; larger ones are skipped, not recorded.
    pub max_robots: HashMap<String, usize>,
    /// Most timed-out runs left running at once; further runs wait for them.
    pub max_detached: usize,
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
        }
    }
}

impl Settings {
    /// Whether `planner` runs on `inst`.
    pub fn applies(&self, planner: &str, inst: &Instance) -> bool {
        self.max_robots
            .get(planner)
            .is_none_or(|&max| inst.robots <= max)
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

enum Outcome {
    Row(Box<RunRow>),
    Panic(String, f64),
}

/// Run `planner` on `inst` once, in a thread of its own, waiting at most `limit`.
fn run_once(
    inst: &Instance,
    planner: &str,
    run: usize,
    limit: Option<Duration>,
    gate: &Arc<Gate>,
) -> RunRow {
    let problem = match &inst.problem {
        Ok(p) => Arc::clone(p),
        Err(why) => return RunRow::invalid(inst, planner, run, why),
    };
    let ticket = gate.enter();
    let (tx, rx) = mpsc::channel();
    let job_inst = Instance {
        problem: Ok(Arc::clone(&problem)),
        ..inst.clone()
    };
    let name = planner.to_string();
    let started = Instant::now();
    let spawned = std::thread::Builder::new()
        .name(format!("{}:{planner}", inst.name))
        .stack_size(32 << 20)
        .spawn(move || {
            let _ticket = ticket;
            let clock = Instant::now();
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let p = plan::planner(&name).expect("planner names are checked first");
                plan::solve(&problem, p.as_ref())
            }));
            let ms = clock.elapsed().as_secs_f64() * 1e3;
            let outcome = match result {
                Ok(report) => Outcome::Row(Box::new(RunRow::of_report(
                    &job_inst, &name, run, &report, ms,
                ))),
                Err(payload) => {
                    let msg = payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "(no message)".into());
                    Outcome::Panic(msg, ms)
                }
            };
            // The harness may have stopped waiting: then nobody receives.
            let _ = tx.send(outcome);
        });
    if let Err(e) = spawned {
        return RunRow::panicked(
            inst,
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
        Ok(Outcome::Panic(msg, ms)) => RunRow::panicked(inst, planner, run, ms, &msg),
        Err(true) => RunRow::timeout(
            inst,
            planner,
            run,
            waited,
            limit.expect("timeouts need a limit"),
        ),
        Err(false) => RunRow::panicked(inst, planner, run, waited, "the run thread vanished"),
    }
}

/// Run every planner of `settings` on every instance it applies to, `settings.runs` times, and
/// fill the gaps. Rows come in the order instance, planner, run. `progress` is called after
/// every run with the number of runs done and planned.
pub fn run(
    instances: &[Instance],
    settings: &Settings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<RunRow>, String> {
    use rayon::prelude::*;
    for name in &settings.planners {
        if plan::planner(name).is_none() {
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
    for inst in instances {
        if !seen.insert(inst.name.as_str()) {
            return Err(format!(
                "two problems are named '{}': names identify problems in the comparison",
                inst.name
            ));
        }
    }
    let jobs: Vec<(usize, &str, usize)> = instances
        .iter()
        .enumerate()
        .flat_map(|(i, inst)| {
            settings
                .planners
                .iter()
                .filter(move |p| settings.applies(p, inst))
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
                let row = run_once(&instances[i], planner, r, settings.time_limit, &gate);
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

// ---------------------------------------------------------------------------------------------
// Aggregates.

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
    let count = |status: &str| rows.iter().filter(|r| r.status == status).count();
    let solved: Vec<&RunRow> = rows.iter().copied().filter(|r| r.solved).collect();
    let times: Vec<f64> = rows.iter().filter_map(|r| r.time_ms).collect();
    let steps: Vec<f64> = solved
        .iter()
        .filter_map(|r| r.steps.map(|s| s as f64))
        .collect();
    let errors: Vec<f64> = solved.iter().filter_map(|r| r.max_error_mm).collect();
    let gaps: Vec<f64> = rows.iter().filter_map(|r| r.gap).collect();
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
        exact: count(Status::Solved.as_str()),
        approximate: count(Status::Approximate.as_str()),
        infeasible: count(Status::Infeasible.as_str()),
        failed_verification: count(Status::FailedVerification.as_str()),
        failed: count(Status::Failed.as_str()),
        timeout: count(TIMEOUT),
        panic: count(PANIC),
        invalid: count(INVALID),
        median_time_ms: quantile(&times, 0.5),
        p95_time_ms: quantile(&times, 0.95),
        median_steps: quantile(&steps, 0.5),
        mean_error_mm: (!errors.is_empty())
            .then(|| errors.iter().sum::<f64>() / errors.len() as f64),
        max_error_mm: errors.iter().copied().reduce(f64::max),
        median_gap: quantile(&gaps, 0.5),
        max_gap: gaps.iter().copied().reduce(f64::max),
        gap_runs: gaps.len(),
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
    let sizes: std::collections::BTreeSet<usize> = rows.iter().map(|r| r.robots).collect();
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

// ---------------------------------------------------------------------------------------------
// Output.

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
        "| planner | problems | runs | success | solved / approx. | infeas. | failed verif. | failed | timeout | median time (ms) | p95 time (ms) | median steps | mean error (mm) | max error (mm) | median gap | max gap |"
    );
    let _ = writeln!(
        out,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for a in aggs {
        let mut failed = a.failed.to_string();
        if a.panic > 0 {
            failed.push_str(&format!(" (+{} panic)", a.panic));
        }
        if a.invalid > 0 {
            failed.push_str(&format!(" (+{} invalid)", a.invalid));
        }
        let _ =
            writeln!(
            out,
            "| {} | {} | {} | {:.1}% | {} / {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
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
            ms(a.median_time_ms),
            ms(a.p95_time_ms),
            opt(a.median_steps, 0),
            mm(a.mean_error_mm),
            mm(a.max_error_mm),
            a.median_gap
                .map_or("–".into(), |g| format!("{:.1}% ({})", 100.0 * g, a.gap_runs)),
            a.max_gap.map_or("–".into(), |g| format!("{:.1}%", 100.0 * g)),
        );
    }
}

/// Markdown escaping for table cells.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The first word of a reason before its colon (`workspace`, `obstacle`, `start`, ...).
fn reason_kind(reason: &str) -> String {
    let kinds: Vec<&str> = reason
        .split("; ")
        .map(|part| part.split(':').next().unwrap_or("").trim())
        .collect();
    kinds.join(" + ")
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
         gap is followed by the number of runs it is defined for.\n"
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
    // Failed verifications and other failures by planner and kind of reason.
    let mut kinds: BTreeMap<(String, String, String), usize> = BTreeMap::new();
    for r in rows.iter().filter(|r| {
        matches!(
            r.status.as_str(),
            "failed verification" | "failed" | "panic" | "timeout"
        )
    }) {
        let kind = if r.status == "failed verification" {
            reason_kind(&r.reason)
        } else {
            String::new()
        };
        *kinds
            .entry((r.planner.clone(), r.status.clone(), kind))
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
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {:.1}% |",
                cell(&r.problem),
                r.planner,
                opt(r.objective, 4),
                opt(r.best_objective, 4),
                r.best_by.as_deref().unwrap_or(""),
                100.0 * r.gap.unwrap_or(0.0)
            );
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
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} |",
                cell(&r.problem),
                r.planner,
                opt(r.objective, 4),
                opt(r.best_objective, 4),
                r.best_by.as_deref().unwrap_or("")
            );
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

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A plain SVG box plot: one box per group (label, values), Tukey whiskers (1.5 IQR), outliers
/// as small circles, the count under each label; `log` draws the value axis in log10 and takes
/// the box statistics of the logarithms (values must then be positive; others are left out).
pub fn box_plot_svg(title: &str, axis: &str, groups: &[(String, Vec<f64>)], log: bool) -> String {
    let (w_box, left, right, top, bottom) = (110.0, 80.0, 20.0, 50.0, 60.0);
    let height = 420.0;
    let width = left + right + w_box * groups.len().max(1) as f64;
    let plot_h = height - top - bottom;
    let all: Vec<f64> = groups
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .collect();
    let (mut lo, mut hi) = (
        all.iter().copied().fold(f64::INFINITY, f64::min),
        all.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    if !lo.is_finite() {
        (lo, hi) = if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    let (lo, hi) = if log {
        (
            lo.log10().floor(),
            hi.log10().ceil().max(lo.log10().floor() + 1.0),
        )
    } else {
        let lo = lo.min(0.0);
        let hi = if hi > lo { hi * 1.05 } else { lo + 1.0 };
        (lo, hi)
    };
    let tr = |v: f64| -> f64 {
        let t = if log {
            if v > 0.0 {
                v.log10()
            } else {
                lo
            }
        } else {
            v
        };
        top + plot_h * (1.0 - (t - lo) / (hi - lo))
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, "<title>{}</title>", xml(title));
    let _ = writeln!(
        s,
        "<desc>Box plot per planner: median, quartiles, whiskers at the furthest values within 1.5 IQR, outliers as circles; {}</desc>",
        if log {
            "log10 axis, statistics of the logarithms"
        } else {
            "linear axis"
        }
    );
    let _ = writeln!(
        s,
        r#"<rect x="0" y="0" width="{width:.0}" height="{height:.0}" fill="white"/>"#
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="24" text-anchor="middle" font-size="16" font-weight="bold">{}</text>"#,
        width / 2.0,
        xml(title)
    );
    // Axis and ticks.
    let ticks: Vec<(f64, String)> = if log {
        (lo as i32..=hi as i32)
            .map(|e| {
                let v = 10f64.powi(e);
                let label = if e >= 0 {
                    format!("{v:.0}")
                } else {
                    format!("{v}")
                };
                (v, label)
            })
            .collect()
    } else {
        let span = hi - lo;
        let raw = span / 6.0;
        let mag = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * mag)
            .find(|st| span / st <= 7.0)
            .unwrap_or(10.0 * mag);
        let mut v = (lo / step).ceil() * step;
        let mut t = Vec::new();
        while v <= hi + 1e-9 {
            t.push((v, format!("{}", (v * 1e6).round() / 1e6)));
            v += step;
        }
        t
    };
    let _ = writeln!(
        s,
        r##"<line x1="{left}" y1="{top}" x2="{left}" y2="{:.1}" stroke="#333"/>"##,
        top + plot_h
    );
    for (v, label) in &ticks {
        let y = tr(*v);
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/>"##,
            left,
            width - right
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 6.0,
            y + 4.0,
            xml(label)
        );
    }
    let _ = writeln!(
        s,
        r#"<text transform="translate(18 {:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        top + plot_h / 2.0,
        xml(axis)
    );
    for (k, (label, values)) in groups.iter().enumerate() {
        let cx = left + w_box * (k as f64 + 0.5);
        let _ = writeln!(
            s,
            r#"<text x="{cx:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            top + plot_h + 20.0,
            xml(label)
        );
        let _ = writeln!(
            s,
            r##"<text x="{cx:.1}" y="{:.1}" text-anchor="middle" fill="#555">n = {}</text>"##,
            top + plot_h + 38.0,
            values.len()
        );
        // On a log axis the statistics are those of the logarithms (the median is the same).
        let stats = if log {
            let logs: Vec<f64> = values
                .iter()
                .filter(|v| **v > 0.0)
                .map(|v| v.log10())
                .collect();
            box_stats(&logs).map(|(a, b, c, d, e, o)| {
                let up = |x: f64| 10f64.powf(x);
                (
                    up(a),
                    up(b),
                    up(c),
                    up(d),
                    up(e),
                    o.into_iter().map(up).collect::<Vec<f64>>(),
                )
            })
        } else {
            box_stats(values)
        };
        let Some((wlo, q1, med, q3, whi, outliers)) = stats else {
            continue;
        };
        let bw = w_box * 0.5;
        let (x0, x1) = (cx - bw / 2.0, cx + bw / 2.0);
        let _ = writeln!(
            s,
            r##"<g stroke="#1F77B4" fill="none"><line x1="{cx:.1}" y1="{:.1}" x2="{cx:.1}" y2="{:.1}"/><line x1="{cx:.1}" y1="{:.1}" x2="{cx:.1}" y2="{:.1}"/><line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}"/><line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}"/><rect x="{x0:.1}" y="{:.1}" width="{bw:.1}" height="{:.1}" fill="#DCE9F5"/><line x1="{x0:.1}" y1="{:.1}" x2="{x1:.1}" y2="{:.1}" stroke="#D62728" stroke-width="2"/></g>"##,
            tr(whi),
            tr(q3),
            tr(q1),
            tr(wlo),
            cx - bw / 4.0,
            tr(whi),
            cx + bw / 4.0,
            tr(whi),
            cx - bw / 4.0,
            tr(wlo),
            cx + bw / 4.0,
            tr(wlo),
            tr(q3),
            (tr(q1) - tr(q3)).max(0.5),
            tr(med),
            tr(med),
        );
        for o in outliers {
            let _ = writeln!(
                s,
                r##"<circle cx="{cx:.1}" cy="{:.1}" r="2" fill="none" stroke="#555"/>"##,
                tr(o)
            );
        }
    }
    s.push_str("</svg>\n");
    s
}

/// Write `runs.csv`, `compare.csv`, `compare.md`, `time.svg` and `steps.svg` into `dir`.
pub fn write_outputs(
    dir: &Path,
    rows: &[RunRow],
    aggs: &[Aggregate],
    planners: &[String],
    meta: &Meta,
) -> Result<(), crate::export::ExportError> {
    use crate::export::{write_atomically, write_csv_file, ExportError};
    write_csv_file(&dir.join("runs.csv"), |w| write_rows(w, rows))?;
    write_csv_file(&dir.join("compare.csv"), |w| write_rows(w, aggs))?;
    let text = |path: std::path::PathBuf, body: String| {
        write_atomically(&path, |w| {
            w.write_all(body.as_bytes())
                .map_err(|source| ExportError::Io {
                    path: path.clone(),
                    source,
                })
        })
    };
    text(dir.join("compare.md"), markdown(rows, aggs, meta))?;
    let group = |f: &dyn Fn(&RunRow) -> Option<f64>| -> Vec<(String, Vec<f64>)> {
        planners
            .iter()
            .filter(|p| rows.iter().any(|r| &r.planner == *p))
            .map(|p| {
                (
                    p.clone(),
                    rows.iter()
                        .filter(|r| &r.planner == p)
                        .filter_map(f)
                        .collect(),
                )
            })
            .collect()
    };
    text(
        dir.join("time.svg"),
        box_plot_svg(
            "Wall time per run",
            "time (ms, log scale)",
            &group(&|r| r.time_ms),
            true,
        ),
    )?;
    text(
        dir.join("steps.svg"),
        box_plot_svg(
            "Steps per verified plan",
            "steps",
            &group(&|r| r.steps.filter(|_| r.solved).map(|s| s as f64)),
            false,
        ),
    )?;
    Ok(())
}

/// `items` as CSV with a header row (also when there are none).
pub fn write_rows<T: Serialize + Default + Clone>(
    out: &mut dyn std::io::Write,
    items: &[T],
) -> Result<(), csv::Error> {
    crate::export::write_rows(out, items.iter().cloned())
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
    fn generated_names_parse() {
        assert_eq!(
            parse_generated_name("designed-n6-s42"),
            Some((InstanceKind::Designed, 6, 42))
        );
        assert_eq!(parse_generated_name("hexagon"), None);
        assert_eq!(parse_generated_name("given-n6-s42-x"), None);
    }

    #[test]
    fn reverse_instances_are_valid_and_reproducible() {
        for seed in 0..200 {
            let a = generate_instance(InstanceKind::Reverse, 2, seed)
                .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            assert_eq!(
                a,
                generate_instance(InstanceKind::Reverse, 9, seed).unwrap()
            );
            assert_eq!(a.slots.len(), 2);
            assert_eq!(a.obstacles.len(), 2);
        }
        assert_ne!(
            generate_instance(InstanceKind::Reverse, 2, 1)
                .unwrap()
                .obstacles,
            generate_instance(InstanceKind::Reverse, 2, 2)
                .unwrap()
                .obstacles
        );
    }
}
