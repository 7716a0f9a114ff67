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
    let problem = load(file);
    let r = pipeline::solve(&problem, plan::planner("maneuver").unwrap().as_ref());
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
                assert!(
                    !body.overlaps(&o.polygon),
                    "{file}: robot {} touches {} at t = {}",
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
    for w in [12, 16, 20] {
        check(&format!("reverse_w{w}.toml"));
    }
}

#[test]
fn too_narrow_a_channel_is_infeasible_with_its_reason() {
    let problem = load("reverse_too_narrow.toml");
    let r = pipeline::solve(&problem, plan::planner("maneuver").unwrap().as_ref());
    assert_eq!(r.status, Status::Infeasible);
    let why = r.reason.unwrap();
    assert!(
        why.contains("8.0 mm wide") && why.contains("footprints need"),
        "{why}"
    );
}
