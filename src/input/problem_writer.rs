//! Problems written back as problem-file text, through the reader's own raw structs.

use super::problem_file::UNBOUNDED_MM;
use super::problem_schema::{
    RawCoilPair, RawCoils, RawFinalPlace, RawInventoryItem, RawLimits, RawObstacle, RawPattern,
    RawProblem, RawRange, RawRange2, RawSlip, RawStartRegion, RawSwarm, RawTargets, RawWorkspace,
};
use super::{OneOrMany, RawRobot};
use crate::geometry::Point;
use crate::problem::{Assignment, CoilSystem, Interval, Problem, Region2, StartRegion, Targets};
use crate::robot::Robot;
use crate::status::Status;

/// `problem` as problem-file text (problems/README.md): reading it back with
/// [`super::parse_problem`] gives an equal `Problem` (numbers are written in their shortest
/// round-trip form). Every robot's body is written out (separations, tumble length, footprint),
/// so the file does not depend on design defaults; `swarm.count` is used when every slot is
/// open and named `r1`, `r2`, ...; `coils` is written only when it is not the paper's,
/// `targets.assignment` only when it is not the default. Inventory kinds are read back with the
/// reader's labels (`s3`, `s3/7`), whatever their prototypes were called.
pub fn to_toml(problem: &Problem) -> String {
    let mut text = toml::to_string(&raw(problem)).expect("a problem file's raw form is plain TOML");
    if !text.ends_with('\n') {
        text.push('\n');
    }
    text
}

fn raw(problem: &Problem) -> RawProblem {
    RawProblem {
        _format: 1,
        name: Some(problem.name.clone()),
        description: problem.description.clone(),
        planner: problem.planner.clone(),
        workspace: RawWorkspace {
            width_mm: problem.workspace.width,
            height_mm: problem.workspace.height,
        },
        swarm: swarm(problem),
        start_region: problem.start_region.map(start_region),
        targets: targets(problem),
        final_place: problem
            .final_place
            .map(|p| RawFinalPlace { centre_mm: xy(p) }),
        obstacle: problem
            .obstacles
            .iter()
            .map(|o| RawObstacle {
                name: Some(o.name.clone()),
                vertices_mm: o.polygon.vertices.iter().map(|&v| xy(v)).collect(),
            })
            .collect(),
        limits: limits(problem),
        coils: coils(&problem.coils),
        slip: (problem.slip != Default::default()).then_some(RawSlip {
            sigma_sweep: Some(problem.slip.sigma_sweep),
            sigma_pivot_mm: Some(problem.slip.sigma_pivot_mm),
            sigma_tumble: Some(problem.slip.sigma_tumble),
        }),
        expect: expect(&problem.expect),
    }
}

fn expect(e: &crate::problem::Expectation) -> Option<std::collections::BTreeMap<String, Status>> {
    let mut table: std::collections::BTreeMap<String, Status> =
        e.by_planner.iter().cloned().collect();
    if let Some(all) = e.all {
        table.insert("status".into(), all);
    }
    (!table.is_empty()).then_some(table)
}

fn xy(p: Point) -> [f64; 2] {
    [p.x, p.y]
}

fn separations(robot: &Robot) -> OneOrMany {
    match robot.pivot_separations.as_slice() {
        [s] => OneOrMany::One(*s),
        seps => OneOrMany::Many(seps.to_vec()),
    }
}

fn swarm(problem: &Problem) -> RawSwarm {
    let counted = !problem.slots.is_empty()
        && problem.slots.iter().enumerate().all(|(k, s)| {
            s.robot.is_none() && s.start.is_none() && s.name == format!("r{}", k + 1)
        });
    let robot = if counted {
        Vec::new()
    } else {
        problem
            .slots
            .iter()
            .map(|slot| {
                let body = slot.robot.as_ref();
                RawRobot {
                    name: slot.name.clone(),
                    design: None,
                    pivot_separation_mm: body.map(separations),
                    tumble_length_mm: body.map(|r| r.tumble_length),
                    length_mm: body.map(|r| r.footprint.length),
                    width_mm: body.map(|r| r.footprint.width),
                    start_mm: slot.start.map(xy),
                }
            })
            .collect()
    };
    RawSwarm {
        design: None,
        heading_deg: problem.heading_deg,
        count: counted.then_some(problem.slots.len()),
        robot,
        inventory: problem
            .inventory
            .iter()
            .map(|item| RawInventoryItem {
                pivot_separation_mm: separations(&item.prototype),
                count: item.count,
                design: None,
                tumble_length_mm: Some(item.prototype.tumble_length),
                length_mm: Some(item.prototype.footprint.length),
                width_mm: Some(item.prototype.footprint.width),
            })
            .collect(),
    }
}

fn start_region(region: StartRegion) -> RawStartRegion {
    let mut raw = RawStartRegion {
        min_mm: None,
        max_mm: None,
        from_mm: None,
        to_mm: None,
    };
    match region {
        StartRegion::Rectangle { min, max } => {
            raw.min_mm = Some(xy(min));
            raw.max_mm = Some(xy(max));
        }
        StartRegion::Segment { from, to } => {
            raw.from_mm = Some(xy(from));
            raw.to_mm = Some(xy(to));
        }
    }
    raw
}

fn range(i: Interval) -> RawRange {
    if i.is_fixed() {
        RawRange::Fixed(i.min)
    } else {
        RawRange::Free {
            min: i.min,
            max: i.max,
        }
    }
}

/// The centre box as the file gives it; none when it is the reader's default (anywhere).
fn centre(c: Region2) -> Option<RawRange2> {
    let anywhere = Interval {
        min: -UNBOUNDED_MM,
        max: UNBOUNDED_MM,
    };
    if c.is_fixed() {
        Some(RawRange2::Fixed([c.x.min, c.y.min]))
    } else if c.x == anywhere && c.y == anywhere {
        None
    } else {
        Some(RawRange2::Free {
            min: [c.x.min, c.y.min],
            max: [c.x.max, c.y.max],
        })
    }
}

fn targets(problem: &Problem) -> RawTargets {
    let default_assignment = match problem.targets {
        Targets::Points(_) => Assignment::Fixed,
        Targets::Pattern(_) => Assignment::Free,
    };
    let assignment = (problem.assignment != default_assignment).then_some(problem.assignment);
    match &problem.targets {
        Targets::Points(points) => RawTargets {
            points_mm: Some(points.iter().map(|&p| xy(p)).collect()),
            pattern: None,
            assignment,
        },
        Targets::Pattern(pat) => RawTargets {
            points_mm: None,
            pattern: Some(RawPattern {
                shape: pat.shape,
                radius_mm: range(pat.radius),
                centre_mm: centre(pat.centre),
                rotation_deg: Some(range(pat.rotation_deg)),
            }),
            assignment,
        },
    }
}

fn limits(problem: &Problem) -> RawLimits {
    let l = &problem.limits;
    RawLimits {
        sweep_min_deg: Some(l.sweep_min_deg),
        sweep_max_deg: Some(l.sweep_max_deg),
        turn_in_place: Some(l.turn_in_place),
        step_rate_hz: Some(l.step_rate_hz),
        field_mt: Some(l.field_mt),
        lift_elevation_deg: Some(l.lift_elevation_deg),
        min_distance_mm: Some(l.min_distance_mm),
        obstacle_clearance_mm: Some(l.obstacle_clearance_mm),
    }
}

fn coils(c: &CoilSystem) -> RawCoils {
    if *c == CoilSystem::paper() {
        return RawCoils::default();
    }
    let pair = |k: usize| {
        let p = &c.axes[k];
        Some(RawCoilPair {
            radius_mm: Some(p.radius_mm),
            separation_mm: Some(p.separation_mm),
            turns: Some(p.turns),
        })
    };
    RawCoils {
        preset: Some("paper".into()),
        current_limit_a: Some(c.current_limit_a),
        x: pair(0),
        y: pair(1),
        z: pair(2),
    }
}
