//! Closing the loop: slip, the floor, re-planning from measured positions, and the commands
//! that drive them.

use crate::util::{magswarm, root, text, Dir};
use magswarm::pipeline;
use magswarm::plan;
use magswarm::robustness::{self, floor_mm, Mode, ReplanError, Settings};
use magswarm::sim::slip::Slip;
use magswarm::Point;

fn two_robots() -> (magswarm::Problem, magswarm::plan::Plan) {
    let problem = magswarm::load_problem(&root().join("problems/two_robots.toml")).unwrap();
    let report = pipeline::solve(&problem, plan::planner("relaxed").unwrap().as_ref());
    let plan = report.plan.unwrap();
    (problem, plan)
}

#[test]
fn without_slip_or_noise_both_loops_end_on_the_targets() {
    let (problem, plan) = two_robots();
    let settings = Settings {
        slip: Slip {
            sigma_sweep: 0.0,
            sigma_pivot_mm: 0.0,
            sigma_tumble: 0.0,
        },
        camera_sigma_mm: 0.0,
        runs: 1,
        ..Default::default()
    };
    let planner = plan::planner("relaxed").unwrap();
    let open = robustness::open_loop(&plan, &settings, 0);
    let closed = robustness::closed_loop(&problem, &plan, planner.as_ref(), &settings, 0);
    for run in [&open, &closed] {
        assert!(run.worst_mm() < 1e-6, "{run:?}");
        assert!(run.floor_mm < 1e-6);
        assert_eq!(run.steps, plan.schedule.len());
        assert_eq!(run.replans, 0);
    }
}

#[test]
fn runs_are_reproducible_and_the_closed_loop_corrects_two_robots() {
    let (problem, plan) = two_robots();
    let planner = plan::planner("relaxed").unwrap();
    let settings = Settings::default();
    let closed: Vec<_> = (0..20)
        .map(|k| robustness::closed_loop(&problem, &plan, planner.as_ref(), &settings, k))
        .collect();
    let again = robustness::closed_loop(&problem, &plan, planner.as_ref(), &settings, 3);
    assert_eq!(closed[3].errors, again.errors, "a run is its seed's");
    let open: Vec<_> = (0..20)
        .map(|k| robustness::open_loop(&plan, &settings, k))
        .collect();
    assert_ne!(open[0].errors, open[1].errors, "runs draw their own slip");
    let median = |runs: &[robustness::Run]| {
        let mut w: Vec<f64> = runs.iter().map(|r| r.worst_mm()).collect();
        w.sort_by(f64::total_cmp);
        w[w.len() / 2]
    };
    // Two robots of different separations are fully correctable: the closed loop ends far
    // closer than the open loop's drift.
    assert!(median(&closed) < 1.0, "closed {}", median(&closed));
    assert!(median(&open) > median(&closed), "open {}", median(&open));
    assert!(closed
        .iter()
        .all(|r| r.mode == Mode::Closed && r.floor_mm < 1e-6));
}

#[test]
fn the_floor_is_what_no_shared_input_removes() {
    let seps = [3.0, 5.0, 9.0];
    let tumbles = [10.0; 3];
    let targets = [
        Point::new(0.0, 0.0),
        Point::new(20.0, 0.0),
        Point::new(0.0, 20.0),
    ];
    // Reachable positions: targets moved back by one shared (A, B).
    let (a, b) = (Point::new(1.5, -2.0), Point::new(0.3, 0.7));
    let starts: Vec<Point> = (0..3)
        .map(|i| targets[i] - seps[i] * a - tumbles[i] * b)
        .collect();
    assert!(floor_mm(&starts, &seps, &tumbles, &targets).unwrap() < 1e-6);
    // A 1 mm kick to the middle robot alone leaves the span of (s_i, t_i): some of it stays,
    // never more than the kick.
    let mut kicked = starts.clone();
    kicked[1] += Point::new(0.0, 1.0);
    let floor = floor_mm(&kicked, &seps, &tumbles, &targets).unwrap();
    assert!(floor > 0.05 && floor <= 1.0 + 1e-9, "{floor}");
}

#[test]
fn measured_positions_are_checked() {
    let (problem, plan) = two_robots();
    let ok = [Point::new(-19.6, -30.3), Point::new(20.2, -29.8)];
    let next = robustness::continuation(&problem, &plan, &ok, 0.0).unwrap();
    assert_eq!(next.slots[0].start, Some(ok[0]));
    let outside = [Point::new(-19.6, -30.3), Point::new(200.0, 0.0)];
    assert!(matches!(
        robustness::continuation(&problem, &plan, &outside, 0.0),
        Err(ReplanError::Outside { .. })
    ));
    let overlapping = [Point::new(0.0, 0.0), Point::new(0.5, 0.0)];
    assert!(matches!(
        robustness::continuation(&problem, &plan, &overlapping, 0.0),
        Err(ReplanError::Overlap { .. })
    ));
    assert!(matches!(
        robustness::continuation(&problem, &plan, &ok[..1], 0.0),
        Err(ReplanError::Count { .. })
    ));
    let report = robustness::replan(
        &problem,
        &plan,
        &ok,
        0.0,
        plan::planner("relaxed").unwrap().as_ref(),
        None,
    )
    .unwrap();
    assert_eq!(report.status, pipeline::Status::Solved);
}

#[test]
fn robots_slipped_closer_than_the_minimum_distance_are_still_re_planned() {
    // 10 mm apart where 11 mm are asked: the continuation keeps what is left, less what a walk's
    // zigzag adds between separations 3 and 9 mm (planning keeps that much more at its stations,
    // the starts among them), so the starts themselves are allowed and a plan is found.
    let (problem, plan) = two_robots();
    let close = [Point::new(-5.0, -30.0), Point::new(5.0, -30.0)];
    let next = robustness::continuation(&problem, &plan, &close, 0.0).unwrap();
    let zigzag = 0.5 * (1.0 - 20f64.to_radians().cos());
    let left = next.limits.min_distance_mm;
    assert!(
        left <= 10.0 - 6.0 * zigzag && left > 10.0 - 6.0 * zigzag - 1e-3,
        "{left}"
    );
    let report = robustness::replan(
        &problem,
        &plan,
        &close,
        0.0,
        plan::planner("relaxed").unwrap().as_ref(),
        None,
    )
    .unwrap();
    assert!(
        report.status.verified(),
        "{:?}: {:?}",
        report.status,
        report.reason
    );
}

#[test]
fn replan_command_writes_the_continuation_or_names_the_bad_row() {
    let dir = Dir::new();
    let problem = root().join("problems/two_robots.toml");
    let problem = problem.to_str().unwrap();
    dir.write(
        "pos.csv",
        "robot,x_mm,y_mm\nsmall,-19.6,-30.3\nlarge,20.2,-29.8\n",
    );
    let out = dir.run(&["replan", problem, "--measured", "pos.csv", "--out", "next"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for f in magswarm::export::PLAN_FILES.iter().chain(&["figure.svg"]) {
        assert!(dir.path().join("next").join(f).is_file(), "{f}");
    }
    dir.write(
        "bad.csv",
        "robot,x_mm,y_mm\nsmall,-19.6,-30.3\nbig,20.2,-29.8\n",
    );
    let out = dir.run(&["replan", problem, "--measured", "bad.csv", "--out", "bad"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("bad.csv: row 2: robot") && err.contains("'big'"),
        "{err}"
    );
    assert!(
        !dir.path().join("bad").exists(),
        "nothing written for refused input"
    );
    // Within a camera frame's budget: still a verified continuation; no budget at all is
    // refused.
    let with_budget = |ms: &str, out: &str| {
        let args = [
            "replan",
            problem,
            "--measured",
            "pos.csv",
            "--budget-ms",
            ms,
        ];
        dir.run(&[&args[..], &["--out", out]].concat())
    };
    let out = with_budget("25", "framed");
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(dir.path().join("framed/schedule.csv").is_file());
    let out = with_budget("0", "never");
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("--budget-ms 0"), "{err}");
    assert!(!dir.path().join("never").exists());
}

#[test]
fn a_budgeted_replan_stops_its_search_and_still_verifies() {
    let file = root().join("problems/two_robots.toml");
    let problem = magswarm::load_problem(&file).unwrap();
    let relaxed = plan::planner("relaxed").unwrap();
    let plan = pipeline::solve(&problem, relaxed.as_ref()).plan.unwrap();
    let moved: Vec<_> = plan
        .starts
        .iter()
        .map(|p| p + magswarm::Point::new(0.3, -0.265))
        .collect();
    let run = |budget| {
        robustness::replan(
            &problem,
            &plan,
            &moved,
            plan.heading_deg,
            relaxed.as_ref(),
            budget,
        )
        .unwrap()
    };
    let full = run(None);
    // A budget spent before planning starts: the first verified plan, not shortened.
    let framed = run(Some(std::time::Duration::ZERO));
    for r in [&full, &framed] {
        assert_eq!(r.status, pipeline::Status::Solved, "{:?}", r.reason);
    }
    assert!(
        framed.steps() > full.steps(),
        "{} vs {}",
        framed.steps(),
        full.steps()
    );
}

#[test]
fn robustness_command_writes_rows_summary_and_cdf() {
    let dir = Dir::new();
    let problem = root().join("problems/two_robots.toml");
    let out = magswarm(
        &[
            "robustness",
            problem.to_str().unwrap(),
            "--runs",
            "4",
            "--out",
            "mc",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("mc/robustness.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("problem,run,mode,robot,final_error_mm,floor_mm,steps,replans")
    );
    // 4 runs x 2 modes x 2 robots.
    assert_eq!(lines.count(), 16);
    assert!(dir.path().join("mc/summary.md").is_file());
    let svg = std::fs::read_to_string(dir.path().join("mc/two_robots/cdf.svg")).unwrap();
    assert!(svg.contains("<title>") && svg.contains("closed loop"));
    let out = magswarm(
        &[
            "robustness",
            problem.to_str().unwrap(),
            "--sigma-sweep=-1",
            "--out",
            "x",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--sigma-sweep -1"));
}

#[test]
fn calibrate_command_recovers_a_known_robot_and_camera() {
    use magswarm::calibrate::{predicted, Calibration};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let dir = Dir::new();
    let problem = root().join("problems/two_robots.toml");
    let problem = problem.to_str().unwrap();
    let out = dir.run(&["solve", problem, "--out", "plans"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let plan_dir = dir.path().join("plans/two_robots/relaxed");
    let plan = magswarm::input::load_plan_dir(&plan_dir).unwrap();
    // Separations 8 % and 6 % short, tumbles 2 % short; a camera turned -2.5 deg, scaled
    // 0.98 and shifted; 0.3 mm noise at 30 frames per second, from a second before the
    // schedule starts (those frames all at t_s = 0, the robots at their starts).
    let truth = Calibration {
        separations: vec![plan.separations[0] * 0.92, plan.separations[1] * 0.94],
        tumble_lengths: plan.tumble_lengths.iter().map(|t| t * 0.98).collect(),
        rotation_deg: -2.5,
        scale: 0.98,
        offset: Point::new(-4.0, 7.5),
        rms_residual_mm: vec![0.0; 2],
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let noise = Normal::new(0.0, 0.3).unwrap();
    let mut csv = String::from("t_s,robot,x_mm,y_mm\n");
    let frames = (plan.schedule.duration_s() * 30.0) as usize;
    for f in 0..=frames + 30 {
        let t = f.saturating_sub(30) as f64 / 30.0;
        for (i, name) in plan.names.iter().enumerate() {
            let p = predicted(&plan, &truth, i, t);
            let (dx, dy) = (noise.sample(&mut rng), noise.sample(&mut rng));
            csv += &format!("{t},{name},{},{}\n", p.x + dx, p.y + dy);
        }
    }
    dir.write("tracking.csv", &csv);
    let plan_arg = plan_dir.to_str().unwrap();
    let out = dir.run(&[
        "calibrate",
        "--plan",
        plan_arg,
        "--tracking",
        "tracking.csv",
        "--problem",
        problem,
        "--out",
        "cal",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let read = |f: &str| std::fs::read_to_string(dir.path().join("cal").join(f)).unwrap();
    let rows: Vec<Vec<String>> = read("calibration.csv")
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 2);
    for (i, row) in rows.iter().enumerate() {
        let sep: f64 = row[2].parse().unwrap();
        let tumble: f64 = row[4].parse().unwrap();
        assert!((sep / truth.separations[i] - 1.0).abs() < 0.01, "{row:?}");
        assert!(
            (tumble / truth.tumble_lengths[i] - 1.0).abs() < 0.01,
            "{row:?}"
        );
    }
    let camera: Vec<f64> = read("camera.csv")
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!((camera[0] - truth.rotation_deg).abs() < 0.1, "{camera:?}");
    assert!((camera[1] / truth.scale - 1.0).abs() < 1e-3, "{camera:?}");
    assert!(read("fit.svg").contains("<title>"));
    let calibrated = magswarm::load_problem(&dir.path().join("cal/calibrated.toml")).unwrap();
    let r = calibrated.slots[0].robot.as_ref().unwrap();
    assert!((r.primary_separation() / truth.separations[0] - 1.0).abs() < 0.01);
    dir.write("bad.csv", "t_s,robot,x_mm,y_mm\n0,nobody,1,2\n");
    let out = dir.run(&[
        "calibrate",
        "--plan",
        plan_arg,
        "--tracking",
        "bad.csv",
        "--out",
        "x",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("bad.csv: row 1: robot"),
        "{}",
        text(&out.stderr)
    );
}
