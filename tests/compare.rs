//! The planner comparison harness (`magswarm compare`, `magswarm::compare`): failed
//! verifications count as unsolved, timeouts are recorded, the aggregates match the rows, and
//! the generated instances are reproducible.

use magswarm::compare::{self, Aggregate, Case, RunRow, RunStatus, Settings};
use magswarm::generate::{self, InstanceKind};
use magswarm::pipeline::{self, Status};
use magswarm::plan;
use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::time::Duration;

use crate::util::root;

fn library(name: &str) -> Case {
    Case::from_file(&root().join("problems").join(name))
}

fn settings(planners: &[&str]) -> Settings {
    Settings {
        planners: planners.iter().map(|s| s.to_string()).collect(),
        jobs: 2,
        ..Settings::default()
    }
}

fn no_progress(_: usize, _: usize) {}

fn read_csv<T: serde::de::DeserializeOwned>(path: &Path) -> Vec<T> {
    csv::Reader::from_path(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .deserialize()
        .map(|r| r.unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .collect()
}

#[test]
fn a_failed_verification_counts_as_unsolved() {
    // The leader baseline walks the larger robot out of the workspace on two_robots.
    let inst = library("two_robots.toml");
    let rows = compare::run(
        std::slice::from_ref(&inst),
        &settings(&["leader", "relaxed"]),
        &no_progress,
    )
    .unwrap();
    let leader = rows.iter().find(|r| r.planner == "leader").unwrap();
    assert_eq!(
        leader.status,
        RunStatus::Plan(Status::FailedVerification),
        "{leader:?}"
    );
    assert!(!leader.solved);
    assert!(leader.steps.is_some() && leader.max_error_mm.is_some());
    assert_eq!(leader.gap, None, "unsolved runs have no gap");
    let relaxed = rows.iter().find(|r| r.planner == "relaxed").unwrap();
    assert_eq!(relaxed.status, RunStatus::Plan(Status::Solved));
    assert!(relaxed.solved);
    assert_eq!(relaxed.gap, Some(0.0));
    assert_eq!(relaxed.best_by.as_deref(), Some("relaxed"));
    let aggs = compare::aggregate(&rows, &["leader".into(), "relaxed".into()]);
    let a = aggs.iter().find(|a| a.planner == "leader").unwrap();
    assert_eq!((a.runs, a.solved, a.failed_verification), (1, 0, 1));
    assert_eq!(a.success_rate, 0.0);
    assert_eq!((a.median_steps, a.mean_error_mm), (None, None));

    // A report whose verification broke a limit is unsolved even when its status says solved.
    let problem = inst.problem.as_ref().unwrap();
    let mut report = pipeline::solve(problem, plan::planner("relaxed").unwrap().as_ref());
    assert_eq!(report.status, Status::Solved);
    assert!(compare::RunRow::of_report(&inst, "relaxed", 1, &report, 1.0).solved);
    report
        .verification
        .as_mut()
        .unwrap()
        .violations
        .push(magswarm::verify::Violation::Obstacle {
            robot: "made up".into(),
            obstacle: "for the test".into(),
            t_s: 0.0,
            gap_mm: 0.0,
            clearance_mm: 0.25,
        });
    let row = RunRow::of_report(&inst, "relaxed", 1, &report, 1.0);
    assert!(!row.solved, "violations make a run unsolved");
    report.status = Status::FailedVerification;
    let row = RunRow::of_report(&inst, "relaxed", 1, &report, 1.0);
    assert!(!row.solved);
    assert_eq!(row.status, RunStatus::Plan(Status::FailedVerification));
    assert_eq!(
        row.violations, "obstacle",
        "the broken limits are data, not a reason's words"
    );
    let a = compare::aggregate_one("all", "relaxed", &[&row]);
    assert_eq!(
        (a.solved, a.failed_verification, a.success_rate),
        (0, 1, 0.0)
    );
}

/// A planner that takes far longer than any time limit of the tests.
struct Sleeper;

impl plan::Planner for Sleeper {
    fn name(&self) -> &'static str {
        "sleeper"
    }

    fn plan(&self, _: &plan::instance::Instance) -> Result<plan::Candidate, plan::PlanError> {
        std::thread::sleep(Duration::from_secs(2));
        Err(plan::PlanError::Failed("slept".into()))
    }
}

/// `sleeper` for the test's "exact"; the real planners otherwise.
fn sleepy_lookup(name: &str) -> Option<Box<dyn plan::Planner>> {
    match name {
        "exact" => Some(Box::new(Sleeper)),
        other => plan::planner(other),
    }
}

#[test]
fn timeouts_are_recorded_not_dropped() {
    let inst = library("two_robots.toml");
    let mut s = settings(&["exact", "relaxed"]);
    s.lookup = sleepy_lookup;
    s.time_limit = Some(Duration::from_millis(50));
    let rows = compare::run(std::slice::from_ref(&inst), &s, &no_progress).unwrap();
    assert_eq!(rows.len(), 2);
    let exact = &rows[0];
    assert_eq!(exact.planner, "exact");
    assert_eq!(exact.status, RunStatus::Timeout);
    assert!(!exact.solved);
    assert!(exact.time_ms.unwrap() >= 50.0, "{exact:?}");
    assert!(exact.steps.is_none() && exact.objective.is_none());
    assert!(exact.reason.contains("0.05 s"), "{}", exact.reason);
    let aggs = compare::aggregate(&rows, &s.planners);
    let a = aggs.iter().find(|a| a.planner == "exact").unwrap();
    assert_eq!((a.runs, a.timeout, a.solved), (1, 1, 0));
    assert!(a.median_time_ms.unwrap() >= 50.0);
}

#[test]
fn gaps_are_to_the_best_verified_run_of_the_same_kind() {
    let inst = Case {
        name: "p".into(),
        set: "library".into(),
        seed: None,
        robots: 2,
        problem: Err("synthetic".into()),
    };
    let row = |planner: &str, status: RunStatus, objective: f64| {
        let mut r = RunRow::invalid(&inst, planner, 1, "");
        r.status = status;
        r.solved = status.is_verified();
        r.objective = Some(objective);
        r
    };
    // Durations win over RMS errors; the unverified run's shorter duration does not count.
    let mut rows = vec![
        row("leader", RunStatus::Plan(Status::FailedVerification), 5.0),
        row("relaxed", RunStatus::Plan(Status::Solved), 12.0),
        row("exact", RunStatus::Plan(Status::Solved), 10.0),
        row("maneuver", RunStatus::Plan(Status::Approximate), 0.5),
    ];
    compare::fill_gaps(&mut rows);
    assert_eq!(rows[0].gap, None);
    assert_eq!(rows[1].gap, Some(0.2));
    assert_eq!(rows[1].best_by.as_deref(), Some("exact"));
    assert_eq!(rows[2].gap, Some(0.0));
    assert_eq!(rows[3].gap, None);
    // Without an exact solution, RMS errors are compared; ties go to exact.
    let mut rows = vec![
        row("relaxed", RunStatus::Plan(Status::Approximate), 2.0),
        row("exact", RunStatus::Plan(Status::Approximate), 2.0),
        row("leader", RunStatus::Plan(Status::Approximate), 3.0),
    ];
    compare::fill_gaps(&mut rows);
    assert_eq!(rows[0].best_by.as_deref(), Some("exact"));
    assert_eq!(rows[0].gap, Some(0.0));
    assert_eq!(rows[2].gap, Some(0.5));
    // Problems are separate.
    let mut other = row("relaxed", RunStatus::Plan(Status::Solved), 1.0);
    other.problem = "q".into();
    let mut rows = vec![row("relaxed", RunStatus::Plan(Status::Solved), 4.0), other];
    compare::fill_gaps(&mut rows);
    assert_eq!(rows[0].gap, Some(0.0));
    assert_eq!(rows[1].gap, Some(0.0));
}

/// The p-quantile by linear interpolation, computed independently of the library.
fn quantile(mut v: Vec<f64>, p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let h = p * (v.len() as f64 - 1.0);
    let i = h.floor() as usize;
    let j = (i + 1).min(v.len() - 1);
    Some(v[i] + (h - i as f64) * (v[j] - v[i]))
}

fn close(a: Option<f64>, b: Option<f64>, what: &str) {
    match (a, b) {
        (None, None) => {}
        (Some(x), Some(y)) => assert!(
            (x - y).abs() <= 1e-9 * (1.0 + x.abs().max(y.abs())),
            "{what}: {x} != {y}"
        ),
        _ => panic!("{what}: {a:?} != {b:?}"),
    }
}

fn magswarm(args: &[&str]) -> std::process::Output {
    crate::util::magswarm(args, &root())
}

#[test]
fn the_aggregates_match_the_rows() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = magswarm(&[
        "compare",
        "problems/triangle.toml",
        "problems/two_robots.toml",
        "problems/unsolvable",
        "problems/maneuvers/reverse_w16.toml",
        "--planners",
        "leader,relaxed,exact",
        "--kind",
        "designed,given,reverse",
        "--n",
        "2,4,10",
        "--count",
        "2",
        "--max-robots",
        "exact=4",
        "--runs",
        "2",
        "--time-limit",
        "60",
        "--out",
        out,
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "stderr: {stderr}");

    let rows: Vec<RunRow> = read_csv(&dir.path().join("runs.csv"));
    let aggs: Vec<Aggregate> = read_csv(&dir.path().join("compare.csv"));
    // 5 files + 2 x 3 x 2 pattern instances + 2 reverse ones; exact skips those above 4 robots.
    let problems: HashSet<&str> = rows.iter().map(|r| r.problem.as_str()).collect();
    assert_eq!(problems.len(), 5 + 12 + 2);
    let robots: HashMap<&str, usize> = rows
        .iter()
        .map(|r| (r.problem.as_str(), r.robots))
        .collect();
    let big = robots.values().filter(|&&n| n > 4).count();
    assert!(
        big >= 4,
        "the n = 10 instances (and crowded_start) are over the cap"
    );
    assert_eq!(rows.len(), 2 * (3 * 19 - big));
    assert!(rows.iter().all(|r| r.planner != "exact"
        || r.robots <= 4
        || r.status == RunStatus::Plan(Status::Invalid)));
    assert!(rows
        .iter()
        .filter(|r| r.set != "library")
        .all(|r| r.seed.is_some()));
    assert!(rows.iter().any(|r| r.problem == "reverse-n2-s1"));

    // Recompute every aggregate from the rows.
    let planners = ["leader", "relaxed", "exact"];
    let mut ran: HashMap<&str, HashSet<&str>> = HashMap::new();
    for r in &rows {
        ran.entry(&r.problem).or_default().insert(&r.planner);
    }
    let in_scope = |scope: &str, r: &RunRow| match scope {
        "all" => true,
        "common" => planners.iter().all(|p| ran[r.problem.as_str()].contains(p)),
        s if s.starts_with("robots=") => s["robots=".len()..].parse() == Ok(r.robots),
        set => r.set == set,
    };
    let scopes: HashSet<&str> = aggs.iter().map(|a| a.scope.as_str()).collect();
    let sizes: HashSet<String> = rows
        .iter()
        .map(|r| format!("robots={}", r.robots))
        .collect();
    let mut expected: HashSet<&str> =
        ["all", "common", "library", "designed", "given", "reverse"].into();
    expected.extend(sizes.iter().map(|s| s.as_str()));
    assert_eq!(scopes, expected);
    assert!(sizes.contains("robots=10") && sizes.contains("robots=3"));
    // One aggregate per scope and planner that has rows in it.
    let pairs: usize = expected
        .iter()
        .map(|scope| {
            planners
                .iter()
                .filter(|p| rows.iter().any(|r| r.planner == **p && in_scope(scope, r)))
                .count()
        })
        .sum();
    assert_eq!(aggs.len(), pairs);
    for a in &aggs {
        let what = format!("{} / {}", a.scope, a.planner);
        let mine: Vec<&RunRow> = rows
            .iter()
            .filter(|r| r.planner == a.planner && in_scope(&a.scope, r))
            .collect();
        let solved: Vec<&&RunRow> = mine.iter().filter(|r| r.solved).collect();
        assert_eq!(a.runs, mine.len(), "{what}");
        let problems: HashSet<&str> = mine.iter().map(|r| r.problem.as_str()).collect();
        assert_eq!(a.problems, problems.len(), "{what}");
        assert_eq!(a.solved, solved.len(), "{what}");
        close(
            Some(a.success_rate),
            Some(solved.len() as f64 / mine.len() as f64),
            &what,
        );
        let count = |s: RunStatus| mine.iter().filter(|r| r.status == s).count();
        assert_eq!(a.exact, count(RunStatus::Plan(Status::Solved)), "{what}");
        assert_eq!(
            a.approximate,
            count(RunStatus::Plan(Status::Approximate)),
            "{what}"
        );
        assert_eq!(a.exact + a.approximate, a.solved, "{what}");
        assert_eq!(
            a.infeasible,
            count(RunStatus::Plan(Status::Infeasible)),
            "{what}"
        );
        assert_eq!(
            a.failed_verification,
            count(RunStatus::Plan(Status::FailedVerification)),
            "{what}"
        );
        assert_eq!(a.failed, count(RunStatus::Plan(Status::Failed)), "{what}");
        assert_eq!(
            a.too_large,
            count(RunStatus::Plan(Status::TooLarge)),
            "{what}"
        );
        assert_eq!(a.timeout, count(RunStatus::Timeout), "{what}");
        assert_eq!(a.invalid, count(RunStatus::Plan(Status::Invalid)), "{what}");
        assert_eq!(
            a.runs,
            a.solved
                + a.infeasible
                + a.failed_verification
                + a.failed
                + a.too_large
                + a.not_applicable
                + a.timeout
                + a.panic
                + a.invalid,
            "{what}: every run has one status"
        );
        let times: Vec<f64> = mine.iter().filter_map(|r| r.time_ms).collect();
        close(a.median_time_ms, quantile(times.clone(), 0.5), &what);
        close(a.p95_time_ms, quantile(times, 0.95), &what);
        let steps: Vec<f64> = solved.iter().map(|r| r.steps.unwrap() as f64).collect();
        close(a.median_steps, quantile(steps, 0.5), &what);
        let errors: Vec<f64> = solved.iter().map(|r| r.max_error_mm.unwrap()).collect();
        close(
            a.mean_error_mm,
            (!errors.is_empty()).then(|| errors.iter().sum::<f64>() / errors.len() as f64),
            &what,
        );
        close(
            a.max_error_mm,
            errors.iter().copied().reduce(f64::max),
            &what,
        );
        let gaps: Vec<f64> = mine.iter().filter_map(|r| r.gap).collect();
        assert_eq!(a.gap_runs, gaps.len(), "{what}");
        close(a.max_gap, gaps.iter().copied().reduce(f64::max), &what);
        close(a.median_gap, quantile(gaps, 0.5), &what);
    }
    // Library facts the rows must show.
    let row = |problem: &str, planner: &str| {
        rows.iter()
            .find(|r| r.problem == problem && r.planner == planner && r.run == 1)
            .unwrap()
    };
    assert_eq!(
        row("two_robots", "leader").status,
        RunStatus::Plan(Status::FailedVerification)
    );
    assert!(!row("two_robots", "leader").violations.is_empty());
    assert!(!row("two_robots", "leader").solved);
    assert_eq!(
        row("crowded_start", "relaxed").status,
        RunStatus::Plan(Status::Infeasible)
    );
    assert!(row("triangle", "exact").solved);
    // Gaps are to the best verified run of the problem.
    for r in rows.iter().filter(|r| r.gap.is_some()) {
        assert!(r.solved && r.gap.unwrap() >= 0.0, "{r:?}");
        let best = rows
            .iter()
            .filter(|q| q.problem == r.problem && q.solved && q.status == r.status)
            .filter_map(|q| q.objective)
            .fold(f64::INFINITY, f64::min);
        close(r.best_objective, Some(best), &r.problem);
    }

    // The Markdown table quotes the aggregates; the box plots are SVG with a box per planner.
    let md = std::fs::read_to_string(dir.path().join("compare.md")).unwrap();
    for a in aggs.iter().filter(|a| a.scope == "all") {
        let line = format!(
            "| {} | {} | {} | {:.1}% |",
            a.planner,
            a.problems,
            a.runs,
            100.0 * a.success_rate
        );
        assert!(md.contains(&line), "{line} not in\n{md}");
    }
    for name in ["time.svg", "steps.svg"] {
        let svg = std::fs::read_to_string(dir.path().join(name)).unwrap();
        assert!(svg.starts_with("<svg ") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("<title>") && svg.contains("<desc>"), "{name}");
        let boxes = svg.matches(r##"fill="#DCE9F5""##).count();
        assert_eq!(boxes, 3, "{name}: one box per planner");
        for p in planners {
            // plotters writes a text element's content on a line of its own.
            assert!(svg.contains(&format!(">\n{p}\n</text>")), "{name}: {p}");
        }
    }
}

#[test]
fn generate_writes_reproducible_files_that_compare_reads() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    for dir in [&a, &b] {
        let out = magswarm(&[
            "generate",
            "--kind",
            "designed,given,reverse",
            "--n",
            "3,20",
            "--seed",
            "5",
            "--count",
            "2",
            "--out",
            dir.path().to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let mut names: Vec<String> = std::fs::read_dir(a.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "designed-n20-s5.toml",
            "designed-n20-s6.toml",
            "designed-n3-s5.toml",
            "designed-n3-s6.toml",
            "given-n20-s5.toml",
            "given-n20-s6.toml",
            "given-n3-s5.toml",
            "given-n3-s6.toml",
            "reverse-n2-s5.toml",
            "reverse-n2-s6.toml",
        ]
    );
    for name in &names {
        let x = std::fs::read(a.path().join(name)).unwrap();
        assert_eq!(x, std::fs::read(b.path().join(name)).unwrap(), "{name}");
        // A file read back is the instance generated in memory.
        let file = Case::from_file(&a.path().join(name));
        let (kind, n, seed) = generate::parse_name(&file.name).unwrap();
        assert_eq!((file.set.as_str(), file.seed), (kind.as_str(), Some(seed)));
        let memory = Case::generated(kind, n, seed);
        assert_eq!(
            file.problem.as_deref().unwrap(),
            memory.problem.as_deref().unwrap()
        );
    }
    assert_eq!(
        compare::generated_cases(&[InstanceKind::Reverse], &[3, 20], 5, 2).len(),
        2,
        "the reverse kind is generated once per seed"
    );
}

#[test]
fn bad_arguments_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let unknown = magswarm(&[
        "compare",
        "problems/triangle.toml",
        "--planners",
        "nope",
        "--out",
        out,
    ]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("unknown planner 'nope'"));
    let empty = magswarm(&["compare", "--out", out]);
    assert_eq!(empty.status.code(), Some(2));
    let size = magswarm(&[
        "compare", "--kind", "given", "--n", "1001", "--count", "1", "--out", out,
    ]);
    assert_eq!(size.status.code(), Some(2));
    let cap = magswarm(&[
        "compare",
        "problems/triangle.toml",
        "--max-robots",
        "exact",
        "--out",
        out,
    ]);
    assert_eq!(cap.status.code(), Some(2));
}
