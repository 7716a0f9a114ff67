//! The problem library through the planners: every plan checked on its own simulation.

use magswarm::motion::Primitive;
use magswarm::pipeline::{self, Report, Status};
use magswarm::plan;
use magswarm::sim::{Simulator, SwarmState};
use std::path::Path;

fn solve(file: &str, planner: &str) -> Report {
    let problem = magswarm::load_problem(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(file),
    )
    .unwrap();
    pipeline::solve(&problem, plan::planner(planner).unwrap().as_ref())
}

/// Re-simulate the plan independently of the report and check what "solved" claims.
fn check_solved(r: &Report, file: &str) {
    assert_eq!(
        r.status,
        Status::Solved,
        "{file} [{}]: {:?}",
        r.planner,
        r.reason
    );
    let plan = r.plan.as_ref().unwrap();
    let problem = magswarm::load_problem(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(file),
    )
    .unwrap();
    assert_names_its_passes(r);
    let lim = problem.limits;
    for step in &plan.schedule.steps {
        if let Primitive::Pivot { sweep_deg, .. } = step.primitive {
            assert!(
                sweep_deg.abs() >= lim.sweep_min_deg - 1e-9
                    && sweep_deg.abs() <= lim.sweep_max_deg + 1e-9
            );
        }
        if !lim.turn_in_place {
            assert!(!matches!(step.primitive, Primitive::Turn { .. }));
        }
    }
    let start = SwarmState {
        positions: plan.starts.clone(),
        heading_deg: plan.heading_deg,
    };
    let traj = Simulator::new(&plan.robots)
        .simulate(&start, &plan.schedule, 16)
        .unwrap();
    let end = traj.final_state();
    for (p, q) in end.positions.iter().zip(&plan.targets) {
        assert!(
            (p - q).norm() < 1e-6,
            "{file}: ends {:.3e} mm from target",
            (p - q).norm()
        );
    }
    let r_min = lim.min_distance_mm;
    for s in &traj.samples {
        for i in 0..s.positions.len() {
            assert!(
                problem.workspace.contains(s.positions[i], 0.0),
                "{file}: centre leaves the workspace"
            );
            for j in i + 1..s.positions.len() {
                assert!(
                    (s.positions[i] - s.positions[j]).norm() >= r_min - 1e-9,
                    "{file}: robots closer than {r_min}"
                );
            }
        }
    }
    // Designed starts lie in the start region.
    if let Some(magswarm::problem::StartRegion::Rectangle { min, max }) = problem.start_region {
        for (slot, p) in problem.slots.iter().zip(&plan.starts) {
            if slot.start.is_none() {
                assert!(
                    p.x >= min.x - 1e-6
                        && p.x <= max.x + 1e-6
                        && p.y >= min.y - 1e-6
                        && p.y <= max.y + 1e-6
                );
            }
        }
    }
    // Pattern targets form the pattern: a regular polygon within the radius bounds, about the
    // final place when the file gives one.
    if let magswarm::problem::Targets::Pattern(pat) = &problem.targets {
        let n = plan.targets.len() as f64;
        let centre = plan
            .targets
            .iter()
            .fold(magswarm::Point::zeros(), |a, t| a + t)
            / n;
        let radius = (plan.targets[0] - centre).norm();
        for t in &plan.targets {
            assert!(
                ((t - centre).norm() - radius).abs() < 1e-6,
                "{file}: not on one circle"
            );
        }
        assert!(radius >= pat.radius.min - 1e-6 && radius <= pat.radius.max + 1e-6);
        let edge = 2.0 * radius * (std::f64::consts::PI / n).sin();
        for (i, t) in plan.targets.iter().enumerate() {
            let nearest = plan
                .targets
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, u)| (t - u).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                (nearest - edge).abs() < 1e-6,
                "{file}: edges of unequal length"
            );
        }
        if let Some(place) = problem.final_place {
            assert!(
                (centre - place).norm() < 1e-6,
                "{file}: not at its final place"
            );
        }
    }
    assert!(r.verification.as_ref().unwrap().passed());
}

const EXACT_LIBRARY: [&str; 6] = [
    "triangle.toml",
    "square.toml",
    "pentagon.toml",
    "hexagon.toml",
    "two_robots.toml",
    "order_change.toml",
];

#[test]
fn relaxed_solves_the_exactly_reachable_library() {
    for file in EXACT_LIBRARY {
        check_solved(&solve(file, "relaxed"), file);
    }
}

#[test]
fn hexagon_walks_first_from_starts_nearer_the_wall_than_a_turn_allows() {
    // The start band reaches 4 mm from the lower wall; a turn in place there would sweep the
    // footprint's reach (5.2 mm) into it, but a pivot walk away from it needs only its pivot
    // step's room. Planning with the reach alone gave 26 steps.
    let r = solve("hexagon.toml", "relaxed");
    check_solved(&r, "hexagon.toml");
    let plan = r.plan.as_ref().unwrap();
    assert!(r.steps() < 26, "{} steps", r.steps());
    let reach = 0.5 * 10f64.hypot(3.0);
    assert!(
        plan.starts.iter().any(|p| p.y < -60.0 + reach),
        "no start nearer the wall than the reach: {:?}",
        plan.starts
    );
    let first_tumble = plan
        .schedule
        .steps
        .iter()
        .position(|s| matches!(s.primitive, Primitive::Tumble { .. }));
    let first_pivot = plan
        .schedule
        .steps
        .iter()
        .position(|s| matches!(s.primitive, Primitive::Pivot { .. }));
    assert!(first_pivot < first_tumble, "{:?}", plan.schedule.steps);
}

#[test]
fn order_change_makes_its_fractional_tumble_legs_whole_runs() {
    // Its fixed targets pin B = (7.5, 0) units, which the walls split over three tumble legs of
    // 3.95, 1.70 and 1.85 units: made whole in balance (4, 2, 2 tumbles turned off the line),
    // each is one leg between walks; fractional, each would be two runs and a turn (74 steps).
    // (The shortening may still aim a leg's last tumble with a turn inside the leg.)
    let r = solve("order_change.toml", "relaxed");
    check_solved(&r, "order_change.toml");
    let steps = &r.plan.as_ref().unwrap().schedule.steps;
    let pivot = |k: usize| matches!(steps[k].primitive, Primitive::Pivot { .. });
    let tumble = |k: usize| matches!(steps[k].primitive, Primitive::Tumble { .. });
    // Legs: groups of tumbles between pivot steps.
    let legs = (0..steps.len())
        .filter(|&k| tumble(k) && !(0..k).rev().take_while(|&j| !pivot(j)).any(tumble))
        .count();
    assert!(legs <= 3, "{legs} tumble legs");
    assert!(r.steps() < 74, "{} steps", r.steps());
}

#[test]
fn given_starts_with_free_pose_are_approximate_and_verified() {
    for file in [
        "triangle_given.toml",
        "square_given.toml",
        "pentagon_given.toml",
        "hexagon_given.toml",
    ] {
        let r = solve(file, "relaxed");
        assert_eq!(r.status, Status::Approximate, "{file}: {:?}", r.reason);
        let v = r.verification.as_ref().unwrap();
        assert!(v.passed(), "{file}: {:?}", v.violations);
        let planned = r.reason.as_deref().unwrap();
        assert!(planned.contains("pattern error"), "{planned}");
        // The reported error (the RMS objective) is the simulated one.
        let n = v.errors.len() as f64;
        let simulated = (v.errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        assert!(r.objective.unwrap() > 0.0);
        assert!(
            (r.objective.unwrap() - simulated).abs() < 1e-6,
            "{file}: reported {} mm, simulated {simulated} mm",
            r.objective.unwrap()
        );
    }
}

#[test]
fn unsolvable_problems_report_why() {
    let r = solve("unsolvable/pattern_too_small.toml", "relaxed");
    assert_eq!(r.status, Status::Infeasible);
    assert!(r
        .reason
        .as_deref()
        .unwrap()
        .contains("closer than the minimum distance"));
    let r = solve("unsolvable/crowded_start.toml", "relaxed");
    assert_eq!(r.status, Status::Infeasible);
    assert!(r.reason.as_deref().unwrap().contains("start region"));
}

#[test]
fn exact_and_relaxed_agree_within_one_percent() {
    // Every library problem with n <= 6 but hexagon_given (720 assignments: too slow for a
    // debug test; its measured gap is in the closing note).
    let files = [
        "triangle.toml",
        "square.toml",
        "pentagon.toml",
        "hexagon.toml",
        "two_robots.toml",
        "order_change.toml",
        "triangle_given.toml",
        "square_given.toml",
        "pentagon_given.toml",
    ];
    for file in files {
        let (e, r) = (solve(file, "exact"), solve(file, "relaxed"));
        let (oe, or) = (e.objective.unwrap(), r.objective.unwrap());
        assert_eq!(e.status, r.status, "{file}");
        // Where exact is a proven optimum, relaxed cannot beat it; everywhere here the two
        // agree within 1 %.
        if e.optimal {
            assert!(
                or >= oe * (1.0 - 1e-9) - 1e-9,
                "{file}: relaxed {or} below the optimum {oe}"
            );
        }
        assert!(
            (or - oe).abs() <= 0.01 * oe + 1e-9,
            "{file}: relaxed {or} vs exact {oe}"
        );
    }
}

#[test]
fn leader_baseline_reports_its_shortfalls_honestly() {
    // Whatever the baseline reaches, a failed check is never called solved; and on these
    // library problems it does make plans, so there is a verification to look at.
    for file in ["two_robots.toml", "triangle.toml", "square_given.toml"] {
        let r = solve(file, "leader");
        let v = r
            .verification
            .as_ref()
            .unwrap_or_else(|| panic!("{file}: the leader made no plan: {:?}", r.reason));
        assert_eq!(v.passed(), r.status.verified(), "{file}: {:?}", r.status);
        if !v.passed() {
            assert_eq!(r.status, Status::FailedVerification, "{file}");
            assert!(r.reason.is_some(), "{file}: a failed check says why");
        }
    }
}

#[test]
fn a_spent_budget_stops_the_search_and_says_so() {
    let problem =
        magswarm::load_problem(&crate::util::root().join("problems/hexagon.toml")).unwrap();
    let now = Some(std::time::Instant::now());
    let exact = pipeline::solve_within(&problem, plan::planner("exact").unwrap().as_ref(), now);
    assert_eq!(exact.status, Status::Failed, "{:?}", exact.reason);
    assert!(exact.reason.unwrap().contains("budget ran out"));
    assert!(!exact.optimal);
    let relaxed = pipeline::solve_within(&problem, plan::planner("relaxed").unwrap().as_ref(), now);
    assert!(!relaxed.optimal, "a cut search proves nothing");
    if relaxed.status.verified() {
        assert!(relaxed.notes.iter().any(|n| n.contains("budget ran out")));
    }
}

#[test]
fn errors_are_measured_against_the_files_targets() {
    // Fixed targets are the file's numbers, not the solver's reconstruction of them: the
    // exported target equals the file's to far better than the solver's 1e-9.
    for planner in ["relaxed", "exact", "maneuver"] {
        let r = solve("two_robots.toml", planner);
        let plan = r.plan.as_ref().unwrap();
        let file = [(10.0, 25.0), (-15.0, 30.0)];
        for (t, (x, y)) in plan.targets.iter().zip(file) {
            assert!(
                (t.x - x).abs() < 1e-12 && (t.y - y).abs() < 1e-12,
                "{planner}: {t:?}"
            );
        }
    }
    // Far from the origin, where 1e-9 relative is micrometres.
    let text = std::fs::read_to_string(crate::util::root().join("problems/two_robots.toml"))
        .unwrap()
        .replace(
            "[swarm]",
            "[workspace]\nwidth_mm = 5000\nheight_mm = 5000\n\n[swarm]",
        )
        .replace("start_mm = [-20, -30]", "start_mm = [1980, 1970]")
        .replace("start_mm = [20, -30]", "start_mm = [2020, 1970]")
        .replace(
            "points_mm = [[10, 25], [-15, 30]]",
            "points_mm = [[2010, 2025], [1985, 2030]]",
        );
    let problem = magswarm::input::parse_problem(Path::new("far.toml"), &text).unwrap();
    let r = pipeline::solve(&problem, plan::planner("relaxed").unwrap().as_ref());
    assert_eq!(r.status, Status::Solved, "{:?}", r.reason);
    let v = r.verification.as_ref().unwrap();
    let finals = &v.finals;
    let file = [(2010.0, 2025.0), (1985.0, 2030.0)];
    for (f, (x, y)) in finals.iter().zip(file) {
        let e = ((f.x - x).powi(2) + (f.y - y).powi(2)).sqrt();
        assert!(e < 1e-6, "ends {e:.3e} mm from the file's target");
    }
}

#[test]
fn exactly_reachable_targets_are_reached_exactly() {
    // Planted: five given robots, targets p_i + s_i A + t_i B for a chosen (A, B), so exactly
    // reachable by construction; no planner may call them approximate.
    let seps = [3.0, 5.0, 7.0, 9.0, 4.0];
    let (a, b) = ((1.7, 2.9), (-0.8, 1.3));
    let mut toml = String::from("format = 1\n[swarm]\n");
    let mut targets = Vec::new();
    for (k, s) in seps.iter().enumerate() {
        let p = (-40.0 + 20.0 * k as f64, -35.0);
        toml += &format!(
            "[[swarm.robot]]\nname = \"r{k}\"\npivot_separation_mm = {s}\nstart_mm = [{}, {}]\n",
            p.0, p.1
        );
        let q = (p.0 + s * a.0 + 10.0 * b.0, p.1 + s * a.1 + 10.0 * b.1);
        targets.push(format!("[{}, {}]", q.0, q.1));
    }
    toml += &format!(
        "[targets]\npoints_mm = [{}]\n[limits]\nmin_distance_mm = 6\n",
        targets.join(", ")
    );
    let problem = magswarm::input::parse_problem(Path::new("planted.toml"), &toml).unwrap();
    for planner in ["relaxed", "exact"] {
        let r = pipeline::solve(&problem, plan::planner(planner).unwrap().as_ref());
        assert_eq!(r.status, Status::Solved, "{planner}: {:?}", r.reason);
        assert!(r.verification.as_ref().unwrap().max_error_mm < 1e-6);
    }
}

#[test]
fn the_duration_bound_counts_the_whole_steps_of_the_displacement() {
    // Two robots (s = 3 and 9, t = 10) with given starts and fixed targets reached by the unit
    // displacements A = (1, 0), B = (0, 2.5): rank 4, so A and B are the only ones. With
    // theta_max = 45 deg a pivot step moves a unit robot at most sin(22.5 deg) = 0.383, so
    // ceil(1 / 0.383) = 3 pivot steps; |B| = 2.5 needs 3 tumbles: 6 primitives. Each step
    // moves A at right angles to its mean heading, and from heading 0 three steps at 87 % of
    // their reach along x cannot swing it near 90 degrees: those 6 need a turn (the bound's
    // turn-free cut, which exact proves), 7 steps, 3.5 s at 2 Hz; relaxed's bound counts the
    // 6 primitives, 3 s.
    let starts = [(-20.0, -20.0), (20.0, -20.0)];
    let seps = [3.0, 9.0];
    let mut toml = String::from("format = 1\n[swarm]\n");
    let mut points = Vec::new();
    for (i, (&(x, y), s)) in starts.iter().zip(seps).enumerate() {
        toml += &format!(
            "[[swarm.robot]]\nname = \"r{i}\"\npivot_separation_mm = {s}\nstart_mm = [{x}, {y}]\n"
        );
        points.push(format!("[{}, {}]", x + s, y + 25.0));
    }
    toml += &format!(
        "[targets]\npoints_mm = [{}]\n[limits]\nsweep_min_deg = 5\nsweep_max_deg = 45\n",
        points.join(", ")
    );
    let problem = magswarm::input::parse_problem(Path::new("bound.toml"), &toml).unwrap();
    for name in ["exact", "relaxed"] {
        let r = pipeline::solve(&problem, plan::planner(name).unwrap().as_ref());
        assert_eq!(r.status, Status::Solved, "{name}: {:?}", r.reason);
        let lb = r.lower_bound_s.expect("a proven bound");
        let expected = if name == "exact" { 3.5 } else { 3.0 };
        assert!((lb - expected).abs() < 1e-9, "{name}: bound {lb} s");
        assert!(r.duration_s() >= lb - 1e-9);
        let gap = r.gap.unwrap();
        assert!((gap - (r.duration_s() - lb) / r.duration_s()).abs() < 1e-12);
        assert_eq!(r.optimal, r.duration_s() <= lb + 1e-9, "{name}");
    }
}

#[test]
fn with_a_final_place_the_pattern_is_formed_inside_its_centre_range() {
    // Pivot walking forms the pattern inside the centre range; tumbling carries it to the
    // final place. Verification checks the robots' centroid after the last pivot step.
    let toml = r#"
format = 1
[swarm]
design = "secondary"
count = 3
[[swarm.inventory]]
pivot_separation_mm = 3
count = 2
[[swarm.inventory]]
pivot_separation_mm = 9
count = 2
[start_region]
from_mm = [-50, -45]
to_mm = [50, -45]
[targets.pattern]
shape = "triangle"
radius_mm = 15
centre_mm = { min = [-10, -8], max = [10, 4] }
rotation_deg = 0
[final_place]
centre_mm = [25, 30]
[limits]
sweep_min_deg = 10
sweep_max_deg = 40
min_distance_mm = 11
"#;
    let problem = magswarm::input::parse_problem(Path::new("formed.toml"), toml).unwrap();
    for name in ["relaxed", "exact"] {
        let r = pipeline::solve(&problem, plan::planner(name).unwrap().as_ref());
        assert_eq!(r.status, Status::Solved, "{name}: {:?}", r.reason);
        let plan = r.plan.as_ref().unwrap();
        let c =
            magswarm::verify::formation_centroid(&plan.robots, &plan.start_state(), &plan.schedule)
                .unwrap();
        assert!(
            (-10.0 - 1e-6..=10.0 + 1e-6).contains(&c.x)
                && (-8.0 - 1e-6..=4.0 + 1e-6).contains(&c.y),
            "{name}: formed at {c:?}"
        );
    }
}

#[test]
fn coordinates_in_the_thousands_are_reached_within_the_tolerance_of_the_files_targets() {
    // A 5000 mm workspace (the plausible maximum) with targets near (2400, 2400): the error is
    // measured against the file's numbers, and the plan ends within 1e-6 mm of them.
    let toml = r#"
format = 1
[workspace]
width_mm = 5000
height_mm = 5000
[swarm]
design = "secondary"
[[swarm.robot]]
name = "a"
pivot_separation_mm = 3
start_mm = [2390.0, 2385.0]
[[swarm.robot]]
name = "b"
pivot_separation_mm = 9
start_mm = [2430.0, 2385.0]
[targets]
points_mm = [[2403.0, 2410.123456789], [2465.0, 2410.123456789]]
"#;
    let problem = magswarm::input::parse_problem(Path::new("far.toml"), toml).unwrap();
    let file = [
        magswarm::geometry::Point::new(2403.0, 2410.123456789),
        magswarm::geometry::Point::new(2465.0, 2410.123456789),
    ];
    for name in ["relaxed", "exact"] {
        let r = pipeline::solve(&problem, plan::planner(name).unwrap().as_ref());
        assert_eq!(r.status, Status::Solved, "{name}: {:?}", r.reason);
        let plan = r.plan.as_ref().unwrap();
        let v = r.verification.as_ref().unwrap();
        for (i, q) in file.iter().enumerate() {
            let off = (plan.targets[i] - q).norm();
            assert!(off < 1e-12, "{name}: target {off:e} mm from the file's");
            assert!((v.finals[i] - q).norm() < 1e-6, "{name}: {:?}", v.finals[i]);
        }
    }
}

#[test]
fn a_free_rotations_least_radius_tightens_the_duration_bound() {
    // triangle_given: the least-error pattern stands at its least radius (14 mm), so the bound
    // must count the displacement that radius needs. With the radius free down to 0.001 mm
    // the allowed set only grows: that bound is weaker, and both hold for their plans.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/triangle_given.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let loose_text = text.replace("min = 14, max = 22", "min = 0.001, max = 22");
    assert_ne!(text, loose_text);
    let bound_of = |text: &str| {
        let problem = magswarm::input::parse_problem(&path, text).unwrap();
        let r = pipeline::solve(&problem, plan::planner("exact").unwrap().as_ref());
        assert_eq!(r.status, Status::Approximate, "{:?}", r.reason);
        let lb = r.lower_bound_s.expect("exact proves a bound");
        assert!(r.duration_s() >= lb - 1e-9);
        lb
    };
    let (tight, loose) = (bound_of(&text), bound_of(&loose_text));
    assert!(
        tight > loose + 1.0,
        "bound {tight} s, with the radius free {loose} s"
    );
}

#[test]
fn robots_passing_each_other_count_their_detour_in_the_bound() {
    // order_change: A = (-14, 0) and B = (7.5, 0) are fixed, and the 3 mm and 5 mm robots must
    // pass: A goes around the disc of radius 11 / 2 about (-7.5, 0). Tangent, arc, tangent:
    // a pivot step carries A at most theta_max / 2 = 20 deg of arc, so M >= 54; its chord,
    // at most sin(20 deg) long, lies within the sagitta (1 - cos(20 deg)) / 2 of that arc, so
    // the chords go around the disc shrunk by it: M >= 55. And K >= 8.
    let around = |r0: f64| {
        let (d0, d1) = (7.5f64, 6.5f64);
        (d0 * d0 - r0 * r0).sqrt()
            + (d1 * d1 - r0 * r0).sqrt()
            + r0 * (std::f64::consts::PI - (r0 / d0).acos() - (r0 / d1).acos())
    };
    let arcs = (around(5.5) / 20f64.to_radians()).ceil();
    assert_eq!(arcs, 54.0);
    let sagitta = 0.5 * (1.0 - 20f64.to_radians().cos());
    let pivots = (around(5.5 - sagitta) / 20f64.to_radians().sin()).ceil();
    assert_eq!(pivots, 55.0);
    let bound_s = (pivots + 8.0) / 2.0;
    for name in ["exact", "relaxed"] {
        let r = solve("order_change.toml", name);
        assert_eq!(r.status, Status::Solved, "{name}: {:?}", r.reason);
        let lb = r.lower_bound_s.expect("a proven bound");
        assert!((lb - bound_s).abs() < 1e-9, "{name}: bound {lb} s");
        assert!(r.duration_s() >= lb - 1e-9);
        // The patient pass of the shortening gets it within 10 % of that (67 steps).
        let gap = r.gap.expect("a gap");
        assert!(gap <= 0.10, "{name}: {} steps, gap {gap}", r.steps());
    }
}

#[test]
fn designed_starts_take_whole_tumble_legs_in_one_run() {
    // triangle: the continuous optimum tumbles 6.42 units, which in whole steps is two runs
    // and a turn between them; with the tumble leg made whole (6 along the same line) the
    // starts absorb the difference and the tumbles are one run.
    for name in ["exact", "relaxed"] {
        let r = solve("triangle.toml", name);
        check_solved(&r, "triangle.toml");
        let steps = &r.plan.as_ref().unwrap().schedule.steps;
        let tumbles: Vec<usize> = (0..steps.len())
            .filter(|&k| matches!(steps[k].primitive, Primitive::Tumble { .. }))
            .collect();
        assert!(!tumbles.is_empty());
        assert_eq!(
            tumbles.last().unwrap() - tumbles[0] + 1,
            tumbles.len(),
            "{name}: the tumbles are one run"
        );
        assert!(r.steps() <= 16, "{name}: {} steps", r.steps());
    }
}

#[test]
fn a_whole_tumble_leg_may_turn_off_its_line_where_the_line_pins_its_length() {
    // pentagon: the continuous optimum tumbles 5.86 units straight up, and no longer leg fits
    // along that line; 6 tumbles turned off it (reaching as far up) fit, the starts move
    // sideways, and the tumbles are one run: 8 pivot steps, a turn and 6 tumbles.
    for name in ["exact", "relaxed"] {
        let r = solve("pentagon.toml", name);
        check_solved(&r, "pentagon.toml");
        let (pivots, tumbles, turns) = r.counts();
        assert!(
            tumbles == 6 && turns <= 1,
            "{name}: {tumbles} tumbles, {turns} turns"
        );
        assert!(
            pivots + tumbles + turns <= 15,
            "{name}: {} steps",
            r.steps()
        );
    }
}

#[test]
fn relaxed_plans_generated_swarms_as_short_as_exact() {
    // Designed swarms of three and four robots: relaxed's search (rounding, best-first check,
    // runners-up) solves each that exact solves, within one step of it and no longer in all.
    use magswarm::generate::{generate, InstanceKind};
    let (mut relaxed_steps, mut exact_steps) = (0, 0);
    for (n, seeds) in [(3, 17..=24), (4, 1..=4)] {
        for seed in seeds {
            let problem = generate(InstanceKind::Designed, n, seed).unwrap();
            let exact = pipeline::solve(&problem, &plan::exact::Exact::default());
            if exact.status != Status::Solved {
                continue;
            }
            let relaxed = pipeline::solve(&problem, &plan::relaxed::Relaxed::default());
            assert_eq!(relaxed.status, Status::Solved, "{n} {seed}");
            assert!(
                relaxed.steps() <= exact.steps() + 1,
                "{n} {seed}: relaxed {} vs exact {} steps",
                relaxed.steps(),
                exact.steps()
            );
            relaxed_steps += relaxed.steps();
            exact_steps += exact.steps();
        }
    }
    assert!(exact_steps > 0);
    assert!(
        relaxed_steps <= exact_steps,
        "relaxed {relaxed_steps} vs exact {exact_steps} steps"
    );
}

#[test]
fn planner_settings_outside_their_ranges_are_refused_by_name() {
    use magswarm::plan::{instance::Instance, Planner};
    let problem = magswarm::load_problem(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join("two_robots.toml"),
    )
    .unwrap();
    let inst = Instance::new(&problem);
    assert!(plan::relaxed::Relaxed::default().validate().is_ok());
    assert!(plan::exact::Exact::default().validate().is_ok());
    assert!(plan::steps::CoreSettings::default().validate().is_ok());
    let relaxed = plan::relaxed::Relaxed {
        runners_up: 1_000,
        ..Default::default()
    };
    let exact = plan::exact::Exact {
        max_choices: 0,
        ..Default::default()
    };
    for (planner, setting) in [
        (&relaxed as &dyn Planner, "runners_up"),
        (&exact, "max_choices"),
    ] {
        let Err(plan::PlanError::Failed(why)) = planner.plan(&inst) else {
            panic!("{setting}: planned");
        };
        assert!(why.contains(setting), "{why}");
        let report = pipeline::solve(&problem, planner);
        assert_eq!(report.status, Status::Failed, "{setting}");
    }
    let core = plan::steps::CoreSettings {
        tolerance: f64::NAN,
        ..Default::default()
    };
    assert!(core
        .validate()
        .unwrap_err()
        .to_string()
        .contains("tolerance"));
}

#[test]
fn relaxed_searches_an_approximate_plans_neighbours_for_time_and_keeps_the_first_as_an_option() {
    // Given-start three-robot instances 15 and 7 of the comparison run, out of exact reach.
    // On 15 the rounding meets the error bound and a swap of two vertices has the same error
    // in less time: relaxed was 26.0 s against exact's 24.5 s. On 7 the swaps find less
    // error whose whole-step plan leaves the workspace; the rounding's choice, kept as an
    // option, still gives the plan of 21.54 mm RMS (the re-plan with room alone: 22.72).
    use magswarm::generate::{generate, InstanceKind};
    let solve = |seed| {
        let problem = generate(InstanceKind::Given, 3, seed).unwrap();
        let relaxed = pipeline::solve(&problem, &plan::relaxed::Relaxed::default());
        let exact = pipeline::solve(&problem, &plan::exact::Exact::default());
        assert_eq!(relaxed.status, Status::Approximate, "{seed}");
        assert_eq!(exact.status, Status::Approximate, "{seed}");
        let rms = |r: &Report| r.objective.unwrap();
        (
            rms(&relaxed),
            relaxed.duration_s(),
            rms(&exact),
            exact.duration_s(),
        )
    };
    let (r_rms, r_s, e_rms, e_s) = solve(15);
    assert!(r_rms <= e_rms * (1.0 + 1e-6), "15: {r_rms} vs {e_rms} mm");
    assert!(r_s <= e_s + 1e-9, "15: relaxed {r_s} s vs exact {e_s} s");
    let (r_rms, _, e_rms, _) = solve(7);
    assert!(
        r_rms < 21.6 && r_rms < e_rms,
        "7: {r_rms} vs exact {e_rms} mm"
    );
}

#[test]
fn on_obstacles_without_a_discrete_choice_relaxed_and_exact_plan_as_maneuver() {
    // A batch running them all plans such a problem once (`Planner::same_plan_as`): the
    // claim is by construction, and the plans agree.
    let load = |file: &str| {
        magswarm::load_problem(
            &Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("problems")
                .join(file),
        )
        .unwrap()
    };
    let file = "maneuvers/reverse_w12.toml";
    let problem = load(file);
    let maneuver = solve(file, "maneuver");
    check_solved(&maneuver, file);
    for name in ["relaxed", "exact"] {
        let planner = plan::planner(name).unwrap();
        assert_eq!(planner.same_plan_as(&problem), Some("maneuver"), "{name}");
        let r = solve(file, name);
        assert_eq!(r.status, maneuver.status, "{name}");
        let schedule = |r: &Report| r.plan.as_ref().unwrap().schedule.clone();
        assert_eq!(schedule(&r), schedule(&maneuver), "{name}");
    }
    // Without obstacles, or with the assignment left to the planner, each plans on its own.
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(file),
    )
    .unwrap()
    .replace("[targets]\n", "[targets]\nassignment = \"free\"\n");
    let free = magswarm::input::parse_problem(Path::new("free.toml"), &text).unwrap();
    for problem in [load("two_robots.toml"), load("square.toml"), free] {
        for name in ["relaxed", "exact"] {
            let planner = plan::planner(name).unwrap();
            assert_eq!(
                planner.same_plan_as(&problem),
                None,
                "{} {name}",
                problem.name
            );
        }
    }
}

#[test]
fn planners_sharing_a_problems_solutions_answer_as_they_would_alone() {
    // A batch hands one `Shared` to every planner of a problem: exact after relaxed finds
    // their common conic solutions and refits remembered, and plans as it does alone.
    let file = "triangle.toml";
    let problem = magswarm::load_problem(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(file),
    )
    .unwrap();
    let shared = pipeline::Shared::new();
    let planner = |name: &str| plan::planner(name).unwrap();
    let first = pipeline::solve_shared(&problem, planner("relaxed").as_ref(), None, &shared);
    check_solved(&first, file);
    let after = pipeline::solve_shared(&problem, planner("exact").as_ref(), None, &shared);
    let alone = solve(file, "exact");
    check_solved(&after, file);
    let schedule = |r: &Report| r.plan.as_ref().unwrap().schedule.clone();
    assert_eq!(schedule(&after), schedule(&alone));
    assert_eq!(after.lower_bound_s, alone.lower_bound_s);
    assert_eq!(after.optimal, alone.optimal);
    assert_eq!(after.notes, alone.notes);
}

#[test]
fn presolved_programs_of_a_large_swarm_keep_their_optima() {
    // Above PRESOLVE_ABOVE robots the conic programs are presolved (given starts substituted,
    // of equal workspace rows the tightest kept): the least error and the least time of a
    // choice are those of the programs as built, and the plan verifies.
    use magswarm::generate::{generate, InstanceKind};
    use magswarm::plan::continuous;
    use magswarm::plan::instance::{Instance, PRESOLVE_ABOVE};
    use magswarm::plan::Planner;
    for kind in [InstanceKind::Given, InstanceKind::Designed] {
        let problem = generate(kind, 30, 1).unwrap();
        let presolved = Instance::new(&problem);
        assert!(presolved.presolve && presolved.n() > PRESOLVE_ABOVE);
        let plain = Instance {
            presolve: false,
            memo: Default::default(),
            ..presolved.clone()
        };
        let choice = plan::relaxed::Relaxed::default()
            .plan(&presolved)
            .unwrap()
            .choice;
        // The error stage weighs time by 1e-6 to pick among equally good poses, so its error
        // is least within about that.
        let (e1, s1) = continuous::min_error(&presolved, &choice).unwrap();
        let (e0, s0) = continuous::min_error(&plain, &choice).unwrap();
        assert!((e1 - e0).abs() <= 1e-5 * (1.0 + e0), "{kind}: {e1} vs {e0}");
        let t1 = continuous::min_time(&presolved, &choice, e1, s1).unwrap();
        let t0 = continuous::min_time(&plain, &choice, e0, s0).unwrap();
        let (t1, t0) = (t1.time_steps, t0.time_steps);
        assert!((t1 - t0).abs() <= 1e-5 * (1.0 + t0), "{kind}: {t1} vs {t0}");
        let report = pipeline::solve(&problem, &plan::relaxed::Relaxed::default());
        let expected = match kind {
            InstanceKind::Designed => Status::Solved,
            _ => Status::Approximate,
        };
        assert_eq!(report.status, expected, "{kind}: {:?}", report.reason);
        if report.status == Status::Approximate {
            let (rms, bound) = (report.objective.unwrap(), report.error_bound_mm.unwrap());
            assert!(rms <= bound * (1.0 + 1e-5), "{kind}: {rms} vs {bound}");
        }
    }
}

#[test]
fn the_peer_pairs_are_solved_exactly_within_a_sixth_of_their_bound() {
    // The ten two-robot problems the strongest public planner is timed on (fixed targets,
    // 12 mm apart at every instant): nothing to choose, so the whole-step core plans them.
    // exact's bound proves the turns a plan needs, so its gap is within a sixth; relaxed's
    // bound counts steps only, and its plan is as short as exact's.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/instances/peer_pairs");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 10);
    for file in &files {
        let problem = magswarm::load_problem(file).unwrap();
        let Some(magswarm::problem::Targets::Points(targets)) = Some(problem.targets.clone())
        else {
            panic!("{file:?}: explicit targets");
        };
        let mut exact_s = f64::INFINITY;
        for name in ["exact", "relaxed"] {
            let r = pipeline::solve(&problem, plan::planner(name).unwrap().as_ref());
            assert_eq!(
                r.status,
                Status::Solved,
                "{file:?} [{name}]: {:?}",
                r.reason
            );
            let plan = r.plan.as_ref().unwrap();
            let end = Simulator::new(&plan.robots)
                .run(&plan.start_state(), &plan.schedule)
                .unwrap();
            for (p, q) in end.positions.iter().zip(&targets) {
                assert!((p - q).norm() <= 1e-6, "{file:?} [{name}]: {p} for {q}");
            }
            let lb = r.lower_bound_s.expect("a bound");
            assert!(lb <= r.duration_s() + 1e-9, "{file:?} [{name}]");
            let gap = r.gap.expect("a gap");
            if name == "exact" {
                assert!(gap <= 1.0 / 6.0, "{file:?} [{name}]: gap {gap}");
                exact_s = r.duration_s();
            } else {
                assert!(r.duration_s() <= exact_s + 1e-9, "{file:?} [{name}]");
            }
            assert_names_its_passes(&r);
        }
    }
}

/// A verified plan names the one pass it came from, and its passes in the pipeline's order.
fn assert_names_its_passes(r: &pipeline::Report) {
    use pipeline::Pass;
    let sources = [Pass::Core, Pass::Choice, Pass::RunnerUp, Pass::Variant];
    let from = r.passes.iter().filter(|p| sources.contains(p)).count();
    assert_eq!(from, 1, "{}: {:?}", r.problem, r.passes);
    assert!(
        r.passes.windows(2).all(|w| w[0] < w[1]),
        "{}: {:?}",
        r.problem,
        r.passes
    );
    assert!(!r.pass_label().is_empty());
}
