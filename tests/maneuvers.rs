//! Maneuvers around obstacles, checked on the simulated plan (footprints, distances, targets),
//! not on the planner's bookkeeping.

use magswarm::geometry::rectangle;
use magswarm::pipeline::{self, Status};
use magswarm::plan;
use magswarm::sim::{Simulator, SwarmState};
use std::path::Path;

fn load(file: &str) -> magswarm::Problem {
    magswarm::load_problem(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems/maneuvers")
            .join(file),
    )
    .unwrap()
}

fn check(file: &str) {
    check_problem(file, &load(file));
}

/// Solve `problem` with `maneuver` and check the simulated plan: footprints inside the walls
/// and clear of the obstacles, robots apart, targets met.
fn check_problem(file: &str, problem: &magswarm::Problem) {
    let r = pipeline::solve(problem, plan::planner("maneuver").unwrap().as_ref());
    assert_eq!(r.status, Status::Solved, "{file}: {:?}", r.reason);
    let plan = r.plan.as_ref().unwrap();
    let start = SwarmState {
        positions: plan.starts.clone(),
        heading_deg: plan.heading_deg,
    };
    let traj = Simulator::new(&plan.robots)
        .simulate(&start, &plan.schedule, 24)
        .unwrap();
    let ws = problem.workspace;
    for s in &traj.samples {
        for (i, p) in s.positions.iter().enumerate() {
            let fp = plan.robots[i].footprint;
            let body = rectangle(*p, fp.length, fp.width, s.heading_deg);
            for &c in &body.vertices {
                assert!(
                    ws.contains(c, -1e-9),
                    "{file}: footprint leaves the workspace at t = {}",
                    s.t_s
                );
            }
            for o in &problem.obstacles {
                let gap = body.distance(&o.polygon);
                assert!(
                    gap >= problem.limits.obstacle_clearance_mm - 1e-9,
                    "{file}: robot {} comes {gap} mm from {} at t = {}",
                    plan.robots[i].name,
                    o.name,
                    s.t_s
                );
            }
            for q in &s.positions[i + 1..] {
                assert!(
                    (p - q).norm() >= problem.limits.min_distance_mm - 1e-6,
                    "{file}: robots too close at t = {}",
                    s.t_s
                );
            }
        }
    }
    let end = traj.final_state();
    for (p, q) in end.positions.iter().zip(&plan.targets) {
        assert!(
            (p - q).norm() < 1e-6,
            "{file}: {:.3e} mm off target",
            (p - q).norm()
        );
    }
    let v = r.verification.as_ref().unwrap();
    assert!(v.min_obstacle_clearance_mm > 0.0 && v.min_obstacle_clearance_mm.is_finite());
}

#[test]
fn expansion_horizontal_and_vertical() {
    check("expansion_horizontal.toml");
    check("expansion_vertical.toml");
}

#[test]
fn contraction() {
    check("contraction.toml");
}

#[test]
fn reverse_through_channels_of_several_widths() {
    for w in [5, 6, 8, 12, 16, 20] {
        check(&format!("reverse_w{w}.toml"));
    }
}

/// The reverse maneuver with the channel between the obstacles `width` mm wide.
fn reverse_through(width: f64) -> magswarm::Problem {
    let mut problem = load("reverse_w8.toml");
    for o in &mut problem.obstacles {
        for v in &mut o.polygon.vertices {
            if v.x.abs() < 10.0 {
                v.x = v.x.signum() * width / 2.0;
            }
        }
    }
    problem
}

#[test]
fn the_channel_threshold_is_the_body_width_plus_the_clearance() {
    // 10 x 3 mm bodies, 0.25 mm clearance a side: passages from 3.5 mm on, not from the
    // 10.4 mm of the body's diagonal.
    let problem = load("reverse_w8.toml");
    assert!((problem.limits.obstacle_clearance_mm - 0.25).abs() < 1e-12);
    for width in [3.0, 3.4] {
        let r = pipeline::solve(
            &reverse_through(width),
            plan::planner("maneuver").unwrap().as_ref(),
        );
        assert_eq!(r.status, Status::Infeasible, "{width} mm: {:?}", r.reason);
        let why = r.reason.unwrap();
        assert!(
            why.contains("needs passages 3.50 mm wide")
                && why.contains(&format!("{width:.2} mm apart")),
            "{width} mm: {why}"
        );
    }
    for width in [3.6, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0] {
        check_problem(&format!("{width} mm channel"), &reverse_through(width));
    }
}

#[test]
fn too_narrow_a_channel_is_infeasible_with_its_reason() {
    let problem = load("reverse_too_narrow.toml");
    let r = pipeline::solve(&problem, plan::planner("maneuver").unwrap().as_ref());
    assert_eq!(r.status, Status::Infeasible);
    let why = r.reason.unwrap();
    assert!(
        why.contains("'left' and 'right' 3.25 mm apart") && why.contains("3.50 mm wide"),
        "{why}"
    );
}

#[test]
fn polygons_not_their_bounding_boxes() {
    for file in ["l_shaped_corner.toml", "triangle_ramp.toml"] {
        let problem = load(file);
        // Every start lies in an obstacle's bounding box: a bounding-box planner is blocked.
        for slot in &problem.slots {
            let p = slot.start.unwrap();
            assert!(
                problem.obstacles.iter().any(|o| {
                    let (lo, hi) = o.polygon.bounds();
                    p.x > lo.x && p.x < hi.x && p.y > lo.y && p.y < hi.y
                }),
                "{file}: {} starts outside every bounding box",
                slot.name
            );
        }
        check(file);
    }
}

#[test]
fn without_obstacles_the_plan_is_relaxeds_bounds_included() {
    let problem = magswarm::load_problem(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/triangle.toml"),
    )
    .unwrap();
    assert!(problem.obstacles.is_empty());
    let solve = |name: &str| pipeline::solve(&problem, plan::planner(name).unwrap().as_ref());
    let (maneuver, relaxed) = (solve("maneuver"), solve("relaxed"));
    assert_eq!(maneuver.status, Status::Solved, "{:?}", maneuver.reason);
    assert_eq!(maneuver.status, relaxed.status);
    let (m, r) = (maneuver.plan.unwrap(), relaxed.plan.unwrap());
    assert_eq!(m.schedule.len(), r.schedule.len());
    for (a, b) in m.starts.iter().zip(&r.starts) {
        assert!((a - b).norm() < 1e-9, "{a} against {b}");
    }
    assert!(relaxed.lower_bound_s.is_some());
    assert_eq!(maneuver.lower_bound_s, relaxed.lower_bound_s);
    assert!(maneuver
        .notes
        .iter()
        .any(|n| n.contains("no obstacles: relaxed's plan")));
}
