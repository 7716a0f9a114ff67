//! Hostile and extreme input (issue 9): nothing escapes `--out`, nothing aborts a batch, no
//! non-finite number reaches a CSV, every accepted file is bounded work. Each test drives the
//! real executable in a temporary folder with the defect's reproduction.

use crate::util::{col, read_csv, text, Dir};

/// The library's two-robot problem without its `[expect]` table (every planner: solved).
fn two_robots() -> String {
    let text = Dir::library("two_robots.toml");
    let end = text.find("\n[expect]").unwrap_or(text.len());
    text[..end].to_string()
}

/// `two_robots.toml` with a top-level `name`.
fn named(name: &str) -> String {
    two_robots().replacen("format = 1\n", &format!("format = 1\nname = {name:?}\n"), 1)
}

/// Every file of `dir` lies inside `out/` or is one of `inputs`.
fn nothing_outside(dir: &Dir, out: &str, inputs: &[&str]) {
    for f in dir.files() {
        let inside = f.starts_with(out) || inputs.iter().any(|i| f == std::path::Path::new(i));
        assert!(inside, "{} was written outside {out}/", f.display());
    }
}

#[test]
fn problem_names_never_leave_the_output_folder() {
    let dir = Dir::new();
    let cases = [
        ("up.toml", named("../../escaped"), "path separator"),
        ("abs.toml", named("/tmp/magswarm-escaped"), "path separator"),
        ("empty.toml", named(""), "must not be empty"),
        (
            "summary.toml",
            named("summary.csv"),
            "a file the batch writes",
        ),
        ("...toml", two_robots(), "cannot name an output folder"),
        ("tab.toml", named("a\tb"), "control characters"),
    ];
    std::fs::create_dir_all(dir.path().join("deep/er")).unwrap();
    let mut inputs = Vec::new();
    for (file, contents, why) in &cases {
        dir.write(&format!("deep/er/{file}"), contents);
        inputs.push(format!("deep/er/{file}"));
        let out = dir.run(&["check", &format!("deep/er/{file}")]);
        assert_eq!(out.status.code(), Some(1), "{file}");
        let err = text(&out.stderr);
        assert!(
            err.contains(file) && err.contains("name") && err.contains(why),
            "{err}"
        );
    }
    dir.write("deep/er/good.toml", &two_robots());
    inputs.push("deep/er/good.toml".into());
    let out = dir.run(&[
        "solve",
        "deep/er",
        "--out",
        "deep/er/out",
        "--planner",
        "leader",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let inputs: Vec<&str> = inputs.iter().map(String::as_str).collect();
    nothing_outside(&dir, "deep/er/out", &inputs);
    assert!(dir
        .path()
        .join("deep/er/out/good/leader/figure.svg")
        .exists());
    let (h, rows) = read_csv(&dir.path().join("deep/er/out/summary.csv"));
    assert_eq!(rows.len(), cases.len() + 1);
    assert_eq!(
        rows.iter()
            .filter(|r| &r[col(&h, "status")] == "invalid")
            .count(),
        cases.len()
    );
}

#[test]
fn names_that_differ_only_in_case_are_refused_in_one_batch() {
    let dir = Dir::new();
    dir.write("a.toml", &named("Hexagon"));
    dir.write("b.toml", &named("hexagon"));
    let out = dir.run(&[
        "solve",
        "a.toml",
        "b.toml",
        "--out",
        "out",
        "--planner",
        "relaxed",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let all = text(&out.stdout);
    assert!(
        all.contains("b.toml") && all.contains("ignoring case"),
        "{all}"
    );
    let (h, rows) = read_csv(&dir.path().join("out/summary.csv"));
    assert_eq!(&rows[0][col(&h, "status")], "solved");
    assert_eq!(&rows[1][col(&h, "status")], "invalid");
    assert!(!dir.path().join("out/hexagon").exists());
}

#[test]
fn implausible_values_are_refused_naming_the_field() {
    let dir = Dir::new();
    let cases = [
        (
            "pivot_separation_mm = 3",
            "pivot_separation_mm = 1e-300",
            "swarm.robot[0].pivot_separation_mm",
        ),
        (
            "sweep_min_deg = 10",
            "sweep_min_deg = 1e-300",
            "limits.sweep_min_deg",
        ),
        (
            "[limits]",
            "[limits]\nstep_rate_hz = 1e-308",
            "limits.step_rate_hz",
        ),
        (
            "pivot_separation_mm = 9",
            "pivot_separation_mm = 1.797e308",
            "swarm.robot[1].pivot_separation_mm",
        ),
        (
            "design = \"secondary\"",
            "design = \"secondary\"\nheading_deg = 1e300",
            "swarm.heading_deg",
        ),
        (
            "start_mm = [20, -30]",
            "start_mm = [20, -30]\ntumble_length_mm = 1e308",
            "tumble_length_mm",
        ),
    ];
    for (k, (from, to, field)) in cases.iter().enumerate() {
        let name = format!("case{k}.toml");
        dir.write(&name, &two_robots().replacen(from, to, 1));
        let out = dir.run(&["check", &name]);
        assert_eq!(out.status.code(), Some(1), "{to}");
        let err = text(&out.stderr);
        assert!(
            err.contains(&name) && err.contains(field) && err.contains("plausible range"),
            "{err}"
        );
    }
    // Schedules: the rate, a tumble length, a separation, a duration.
    let schedule = "format = 1\nstep_rate_hz = RATE\n[[robot]]\nname = \"a\"\npivot_separation_mm = SEP\ntumble_length_mm = TUMBLE\nstart_mm = [0, 0]\n[[step]]\ntumble = 1\nduration_s = DUR\n";
    let good = [
        ("RATE", "2"),
        ("SEP", "3"),
        ("TUMBLE", "10"),
        ("DUR", "0.5"),
    ];
    for (key, bad, field) in [
        ("RATE", "5e-324", "step_rate_hz"),
        ("TUMBLE", "1e308", "robot[0].tumble_length_mm"),
        ("SEP", "1e308", "robot[0].pivot_separation_mm"),
        ("DUR", "1e300", "step[0].duration_s"),
    ] {
        let mut s = schedule.to_string();
        for (k, v) in good {
            s = s.replace(k, if k == key { bad } else { v });
        }
        dir.write("x.schedule.toml", &s);
        let out = dir.run(&["simulate", "x.schedule.toml", "--out", "t.csv"]);
        assert_eq!(out.status.code(), Some(1), "{key}");
        let err = text(&out.stderr);
        assert!(
            err.contains(field) && err.contains("plausible range"),
            "{err}"
        );
        assert!(!dir.path().join("t.csv").exists());
    }
}

#[test]
fn a_plan_too_long_to_make_is_reported_and_the_batch_goes_on() {
    let dir = Dir::new();
    // Plausible but extreme: 1 um pivots and 0.01 degree sweeps would need ~7e8 steps.
    let tiny = two_robots()
        .replacen("pivot_separation_mm = 3", "pivot_separation_mm = 0.001", 1)
        .replacen("sweep_min_deg = 10", "sweep_min_deg = 0.01", 1)
        .replacen("sweep_max_deg = 40", "sweep_max_deg = 0.01", 1);
    dir.write(
        "a_tiny.toml",
        &tiny.replacen("format = 1\n", "format = 1\nplanner = \"leader\"\n", 1),
    );
    dir.write("b_good.toml", &two_robots());
    let out = dir.run(&["solve", ".", "--out", "out"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let (h, rows) = read_csv(&dir.path().join("out/summary.csv"));
    assert_eq!(&rows[0][col(&h, "status")], "too large");
    assert!(rows[0][col(&h, "reason")].contains("1000000 steps"));
    assert_eq!(&rows[1][col(&h, "status")], "solved");
}

#[test]
fn schedules_longer_than_the_cap_are_refused() {
    let dir = Dir::new();
    let walk = "[[step]]\nwalk = \"S\"\nsweep_deg = 20\nsteps = 600000\n";
    let head = "format = 1\n[[robot]]\nname = \"a\"\npivot_separation_mm = 3\nstart_mm = [0, 0]\n";
    dir.write("long.schedule.toml", &format!("{head}{walk}{walk}"));
    let out = dir.run(&["check", "long.schedule.toml"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("step[1]") && err.contains("1000000"), "{err}");
    // Samples per step are bounded, and so is the trajectory's size.
    dir.write("one.schedule.toml", &format!("{head}{walk}"));
    let out = dir.run(&[
        "simulate",
        "one.schedule.toml",
        "--samples-per-step",
        "1001",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = dir.run(&[
        "simulate",
        "one.schedule.toml",
        "--samples-per-step",
        "1000",
        "--out",
        "t.csv",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("rows"), "{}", text(&out.stderr));
    assert!(!dir.path().join("t.csv").exists());
}

#[test]
fn simulate_streams_a_long_schedule() {
    let dir = Dir::new();
    let head = "format = 1\n[[robot]]\nname = \"a\"\npivot_separation_mm = 3\nstart_mm = [0, 0]\n";
    let walk = "[[step]]\nwalk = \"S\"\nsweep_deg = 20\nsteps = 20000\n";
    dir.write("w.schedule.toml", &format!("{head}{walk}"));
    let out = dir.run(&[
        "simulate",
        "w.schedule.toml",
        "--samples-per-step",
        "2",
        "--out",
        "t.csv",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (h, rows) = read_csv(&dir.path().join("t.csv"));
    assert_eq!(rows.len(), 1 + 20000 * 2);
    let t = col(&h, "t_s");
    let last: f64 = rows[rows.len() - 1][t].parse().unwrap();
    assert!((last - 10000.0).abs() < 1e-6, "{last}");
}

#[test]
fn files_named_on_the_command_line_are_read_whatever_their_extension() {
    let dir = Dir::new();
    dir.write("x.TOML", &two_robots());
    let out = dir.run(&["check", "x.TOML"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("ok x.TOML"));
    dir.write(".toml", "not a problem");
    let out = dir.run(&["check", ".toml"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains(".toml"));
    // Nothing read at all is not success.
    std::fs::create_dir(dir.path().join("empty")).unwrap();
    for cmd in ["check", "solve"] {
        let out = dir.run(&[cmd, "empty"]);
        assert_eq!(out.status.code(), Some(1), "{cmd}");
        assert!(text(&out.stderr).contains("nothing was read"), "{cmd}");
    }
}

#[test]
fn every_csv_has_its_header_even_without_rows() {
    let dir = Dir::new();
    // Starts on the targets: a plan of no steps.
    let still = two_robots().replacen(
        "points_mm = [[10, 25], [-15, 30]]",
        "points_mm = [[-20, -30], [20, -30]]",
        1,
    );
    dir.write("still.toml", &still);
    let planners = "leader,relaxed,exact,maneuver";
    let out = dir.run(&["solve", "still.toml", "--out", "out", "--planner", planners]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for planner in planners.split(',') {
        let path = format!("out/still/{planner}/schedule.csv");
        let (h, rows) = read_csv(&dir.path().join(path));
        assert!(
            rows.is_empty(),
            "{planner} plans {} steps where 0 suffice",
            rows.len()
        );
        assert_eq!(h.get(0), Some("step"));
    }
    let (h, rows) = read_csv(&dir.path().join("out/summary.csv"));
    assert!(rows.iter().all(|r| &r[col(&h, "duration_s")] == "0.0"));
    let mut buf = Vec::new();
    magswarm::export::write_summary_csv(&mut buf, &[]).unwrap();
    assert!(String::from_utf8(buf)
        .unwrap()
        .starts_with("problem,planner,status"));
}

#[test]
fn no_non_finite_number_is_written() {
    let row = magswarm::export::SummaryRow {
        duration_s: f64::INFINITY,
        ..Default::default()
    };
    let mut buf = Vec::new();
    let err = magswarm::export::write_summary_csv(&mut buf, &[row]).unwrap_err();
    assert!(err.to_string().contains("non-finite"), "{err}");
    let row = magswarm::export::SummaryRow {
        gap: Some(f64::NAN),
        ..Default::default()
    };
    assert!(magswarm::export::write_summary_csv(&mut Vec::new(), &[row]).is_err());
}

#[test]
fn export_failures_go_to_stderr_mark_the_row_and_exit_4() {
    let dir = Dir::new();
    dir.write("two.toml", &two_robots());
    // A file stands where the plan's folder should be.
    dir.write("out/two", "in the way");
    for format in ["text", "brief"] {
        let out = dir.run(&[
            "solve",
            "two.toml",
            "--out",
            "out",
            "--planner",
            "leader",
            "--format",
            format,
        ]);
        assert_eq!(out.status.code(), Some(4), "{format}");
        let err = text(&out.stderr);
        assert!(
            err.contains("export failed") && err.contains("out/two"),
            "{err}"
        );
        let (h, rows) = read_csv(&dir.path().join("out/summary.csv"));
        assert_eq!(&rows[0][col(&h, "status")], "export failed");
        assert!(rows[0][col(&h, "reason")].contains("export"));
    }
}

#[test]
fn obstacles_and_names_have_caps() {
    let dir = Dir::new();
    let polygon = |n: usize| {
        let pts: Vec<String> = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                format!("[{:.9}, {:.9}]", 40.0 + 5.0 * a.cos(), 40.0 + 5.0 * a.sin())
            })
            .collect();
        format!("\n[[obstacle]]\nvertices_mm = [{}]\n", pts.join(", "))
    };
    dir.write("ok.toml", &(two_robots() + &polygon(1000)));
    let out = dir.run(&["check", "ok.toml"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    dir.write("big.toml", &(two_robots() + &polygon(100_000)));
    let out = dir.run(&["check", "big.toml"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("at most 1000"),
        "{}",
        text(&out.stderr)
    );
    let long = "x".repeat(100_000);
    dir.write(
        "long.toml",
        &two_robots().replacen("name = \"small\"", &format!("name = \"{long}\""), 1),
    );
    let out = dir.run(&["check", "long.toml"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("swarm.robot[0].name") && err.contains("at most 64"),
        "{}",
        &err[..err.len().min(300)]
    );
    assert!(err.len() < 1000, "the message does not repeat the name");
}

#[cfg(unix)]
#[test]
fn outputs_get_the_usual_mode() {
    use std::os::unix::fs::PermissionsExt;
    let dir = Dir::new();
    dir.write("two.toml", &two_robots());
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "umask 022 && exec '{}' solve two.toml --out out --planner relaxed",
            env!("CARGO_BIN_EXE_magswarm")
        ))
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    for f in [
        "out/summary.csv",
        "out/two/relaxed/schedule.csv",
        "out/two/relaxed/figure.svg",
    ] {
        let mode = std::fs::metadata(dir.path().join(f))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o644, "{f}");
    }
}

#[test]
fn an_out_that_is_a_file_is_named_as_such() {
    let dir = Dir::new();
    dir.write("two.toml", &two_robots());
    dir.write("results", "a file");
    let out = dir.run(&["solve", "two.toml", "--out", "results"]);
    assert_eq!(out.status.code(), Some(4));
    assert!(text(&out.stderr).contains("--out results: is a file, not a folder"));
}

#[test]
fn exact_refuses_swarms_beyond_its_size() {
    let mut toml = String::from("format = 1\n[swarm]\n");
    let mut targets = Vec::new();
    for k in 0..13 {
        toml += &format!(
            "[[swarm.robot]]\nname = \"r{k}\"\npivot_separation_mm = {}\nstart_mm = [{}, -40]\n",
            3 + 2 * (k % 4),
            -48 + 8 * k
        );
        targets.push(format!("[{}, 40]", -48 + 8 * k));
    }
    toml += &format!("[targets]\npoints_mm = [{}]\n", targets.join(", "));
    let dir = Dir::new();
    dir.write("big.toml", &toml);
    let out = dir.run(&[
        "solve",
        "big.toml",
        "--planner",
        "exact,relaxed",
        "--out",
        "out",
    ]);
    assert_eq!(out.status.code(), Some(1), "exact is too large: a surprise");
    let (h, rows) = read_csv(&dir.path().join("out/summary.csv"));
    assert_eq!(&rows[0][col(&h, "status")], "too large");
    assert_eq!(
        &rows[0][col(&h, "reason")],
        "too large for exact (n = 13, limit 12)"
    );
    assert_ne!(
        &rows[1][col(&h, "status")],
        "too large",
        "relaxed takes 13 robots"
    );
    let problem = magswarm::input::parse_problem(std::path::Path::new("big.toml"), &toml).unwrap();
    let report =
        magswarm::pipeline::solve(&problem, magswarm::plan::planner("exact").unwrap().as_ref());
    assert_eq!(report.status, magswarm::pipeline::Status::TooLarge);
    assert_eq!(
        report.reason.as_deref(),
        Some("too large for exact (n = 13, limit 12)")
    );
}

/// A planner that panics, to show a batch survives it.
struct Boom;

impl magswarm::plan::Planner for Boom {
    fn name(&self) -> &'static str {
        "boom"
    }
    fn plan(
        &self,
        _: &magswarm::plan::instance::Instance,
    ) -> Result<magswarm::plan::Candidate, magswarm::plan::PlanError> {
        panic!("boom on purpose")
    }
}

#[test]
fn a_planner_panic_fails_its_row_and_the_batch_goes_on() {
    let dir = Dir::new();
    let a = dir.write("a.toml", &two_robots());
    let b = dir.write("b.toml", &named("b"));
    let settings = magswarm::batch::Settings {
        planners: vec!["boom".into(), "relaxed".into()],
        out: Some(dir.path().join("out")),
        jobs: 1,
        lookup: |name| match name {
            "boom" => Some(Box::new(Boom)),
            other => magswarm::plan::planner(other),
        },
    };
    let batch = magswarm::batch::solve(&[a, b], &settings, &|| {}).unwrap();
    assert_eq!(batch.outcomes.len(), 4);
    for o in &batch.outcomes {
        if o.row.planner == "boom" {
            assert_eq!(o.row.status, magswarm::status::Status::Failed);
            assert!(o.row.reason.contains("boom on purpose"), "{}", o.row.reason);
        } else {
            assert_eq!(o.row.status, magswarm::status::Status::Solved);
        }
    }
    let (_, rows) = read_csv(&dir.path().join("out/summary.csv"));
    assert_eq!(rows.len(), 4);
}

/// Counts its plans; otherwise relaxed.
struct Counted;

static COUNTED_PLANS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

impl magswarm::plan::Planner for Counted {
    fn name(&self) -> &'static str {
        "counted"
    }
    fn plan(
        &self,
        inst: &magswarm::plan::instance::Instance,
    ) -> Result<magswarm::plan::Candidate, magswarm::plan::PlanError> {
        COUNTED_PLANS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        magswarm::plan::relaxed::Relaxed::default().plan(inst)
    }
}

/// Says its plan is `counted`'s, and plans nothing itself.
struct Twin;

impl magswarm::plan::Planner for Twin {
    fn name(&self) -> &'static str {
        "twin"
    }
    fn plan(
        &self,
        _: &magswarm::plan::instance::Instance,
    ) -> Result<magswarm::plan::Candidate, magswarm::plan::PlanError> {
        Err(magswarm::plan::PlanError::Failed(
            "the twin plans nothing".into(),
        ))
    }
    fn same_plan_as(&self, _: &magswarm::problem::Problem) -> Option<&'static str> {
        Some("counted")
    }
}

#[test]
fn a_planner_whose_plan_is_another_listed_planners_takes_it_planned_once() {
    let dir = Dir::new();
    let a = dir.write("a.toml", &two_robots());
    let b = dir.write("b.toml", &named("b"));
    let settings = magswarm::batch::Settings {
        planners: vec!["twin".into(), "counted".into()],
        out: Some(dir.path().join("out")),
        jobs: 2,
        lookup: |name| match name {
            "counted" => Some(Box::new(Counted)),
            "twin" => Some(Box::new(Twin)),
            other => magswarm::plan::planner(other),
        },
    };
    let batch = magswarm::batch::solve(&[a, b], &settings, &|| {}).unwrap();
    assert_eq!(COUNTED_PLANS.load(std::sync::atomic::Ordering::SeqCst), 2);
    assert_eq!(batch.outcomes.len(), 4);
    for pair in batch.outcomes.chunks(2) {
        let (twin, counted) = (&pair[0].row, &pair[1].row);
        assert_eq!(
            (twin.planner.as_str(), counted.planner.as_str()),
            ("twin", "counted")
        );
        assert_eq!(twin.status, magswarm::status::Status::Solved);
        assert_eq!(twin.status, counted.status);
        assert_eq!(twin.steps, counted.steps);
        assert!(
            pair[0].text.contains("the plan of counted (planned once)"),
            "{}",
            pair[0].text
        );
        let problem = &twin.problem;
        let schedule = |planner: &str| {
            std::fs::read(
                dir.path()
                    .join("out")
                    .join(problem)
                    .join(planner)
                    .join("schedule.csv"),
            )
            .unwrap()
        };
        assert_eq!(schedule("twin"), schedule("counted"));
    }
    // Listed alone, the twin plans (and here fails) on its own.
    let settings = magswarm::batch::Settings {
        planners: vec!["twin".into()],
        out: None,
        ..settings
    };
    let a = dir.path().join("a.toml");
    let batch = magswarm::batch::solve(&[a], &settings, &|| {}).unwrap();
    assert_eq!(
        batch.outcomes[0].row.status,
        magswarm::status::Status::Failed
    );
}

#[test]
fn the_library_is_as_its_files_expect_and_a_surprise_exits_1() {
    let dir = Dir::new();
    let library = crate::util::root().join("problems");
    let out = dir.run(&[
        "solve",
        library.to_str().unwrap(),
        "--planner",
        "relaxed,exact,leader,maneuver",
        "--format",
        "brief",
    ]);
    assert!(out.status.success(), "{}", text(&out.stdout));
    assert!(!text(&out.stdout).contains("not as expected"));
    // A problem said to be infeasible that solves is a surprise.
    let wrong = two_robots() + "\n[expect]\nstatus = \"infeasible\"\n";
    dir.write("wrong.toml", &wrong);
    let out = dir.run(&["solve", "wrong.toml", "--out", "out"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stdout).contains("surprise: expected infeasible"));
    let (h, rows) = read_csv(&dir.path().join("out/summary.csv"));
    assert_eq!(&rows[0][col(&h, "expected")], "infeasible");
    assert_eq!(&rows[0][col(&h, "as_expected")], "false");
    // Unknown words and keys are refused.
    dir.write(
        "typo.toml",
        &(two_robots() + "\n[expect]\nleadr = \"solved\"\n"),
    );
    let out = dir.run(&["check", "typo.toml"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("expect.leadr"));
    // Usage errors exit 2.
    let out = dir.run(&["solve", "wrong.toml", "--planner", "nope"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("unknown planner 'nope'"));
}

#[test]
fn oversized_files_and_descriptions_are_refused() {
    let dir = Dir::new();
    // A file over 16 MiB is refused before it is read whole.
    let big = two_robots() + &format!("# {}\n", "x".repeat(17 << 20));
    dir.write("big.toml", &big);
    let out = dir.run(&["check", "big.toml"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("16 MiB"),
        "{}",
        text(&out.stderr)
    );
    let long = two_robots().replacen(
        "description = \"",
        &format!("description = \"{}", "d".repeat(5000)),
        1,
    );
    dir.write("long.toml", &long);
    let out = dir.run(&["check", "long.toml"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("description") && err.contains("4096"), "{err}");
}

#[test]
fn an_error_quotes_at_most_80_characters_of_a_value() {
    let dir = Dir::new();
    let long = "v".repeat(100_000);
    let with = |tail: &str| two_robots() + tail;
    // An unknown `[expect]` word (a serde message), an unknown key (a field path) and a
    // 100,000-character robot name (the project's own message).
    let cases = [
        (
            "status.toml",
            with(&format!("\n[expect]\nstatus = \"{long}\"\n")),
        ),
        (
            "key.toml",
            with(&format!("\n[expect]\n{long} = \"solved\"\n")),
        ),
        (
            "name.toml",
            two_robots().replacen("name = \"", &format!("name = \"{long}"), 1),
        ),
    ];
    for (file, body) in cases {
        dir.write(file, &body);
        let out = dir.run(&["check", file]);
        assert_eq!(out.status.code(), Some(1), "{file}");
        let err = text(&out.stderr);
        assert!(err.len() < 2_000, "{file}: a {} byte message", err.len());
        assert!(
            file == "name.toml" || err.contains(" characters)"),
            "{file}: {err}"
        );
        assert!(!err.contains(&"v".repeat(81)), "{file}: {err}");
    }
    // Short values are quoted whole.
    let out = magswarm::input::clipped("unknown variant `solvd`, expected `solved`");
    assert_eq!(out, "unknown variant `solvd`, expected `solved`");
}

#[test]
fn a_swarm_that_cannot_fit_its_workspace_apart_is_refused_on_input() {
    let dir = Dir::new();
    // 2,000 given robots 12 mm apart in 120 x 120 mm: at most 153 fit.
    let mut body = String::from(
        "format = 1\n[workspace]\nwidth_mm = 120\nheight_mm = 120\n[limits]\nmin_distance_mm = 12\n",
    );
    let mut targets = Vec::new();
    for k in 0..2000 {
        let (x, y) = ((k % 40) as f64 * 1.5 - 30.0, (k / 40) as f64 * 1.0 - 25.0);
        body += &format!(
            "[[swarm.robot]]\nname = \"r{k}\"\npivot_separation_mm = 3\nstart_mm = [{x}, {y}]\n"
        );
        targets.push(format!("[{}, {}]", x + 0.5, y));
    }
    body += &format!("[targets]\npoints_mm = [{}]\n", targets.join(", "));
    dir.write("crowd.toml", &body);
    let out = dir.run(&["check", "crowd.toml"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("swarm: 2000 robots cannot lie 12 mm apart")
            && err.contains("at most 153 fit"),
        "{err}"
    );
    // More [[swarm.robot]] entries than the cap are refused by count, whatever the distance.
    let mut body = String::from("format = 1\n");
    for k in 0..10_001 {
        body += &format!(
            "[[swarm.robot]]\nname = \"r{k}\"\npivot_separation_mm = 3\nstart_mm = [0, 0]\n"
        );
    }
    body += "[targets]\npoints_mm = [[1, 1]]\n";
    dir.write("many.toml", &body);
    let err = text(&dir.run(&["check", "many.toml"]).stderr);
    let head: String = err.chars().take(300).collect();
    assert!(
        err.contains("swarm.robot: 10001 robots is more than this build plans for (10000)"),
        "{head}"
    );
}
