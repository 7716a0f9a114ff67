//! Verification by simulation: a plan is solved only if its simulated trajectory reaches the
//! targets and keeps every limit at every sample.

use crate::geometry::{point_segment_distance, rectangle, Polygon};
use crate::motion::{Primitive, Schedule};
use crate::problem::{Limits, Obstacle, Workspace};
use crate::robot::Robot;
use crate::sim::{Point, SimError, Simulator, SwarmState, Trajectory};

/// Samples per step used to verify (the last at the step's end).
pub const SAMPLES_PER_STEP: usize = 16;
/// Final error below which a robot counts as on its target (mm).
pub const EXACT_TOLERANCE_MM: f64 = 1e-6;

/// What the simulated plan did.
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    /// Simulated final position per robot.
    pub finals: Vec<Point>,
    /// Distance from each final position to its target (mm).
    pub errors: Vec<f64>,
    pub max_error_mm: f64,
    /// Smallest centre distance between two robots over all samples (infinite for one robot).
    pub min_pair_distance_mm: f64,
    /// Smallest distance from a footprint to a workspace wall (negative: outside).
    pub min_wall_clearance_mm: f64,
    /// Smallest distance from a footprint to an obstacle (zero when touching; infinite when
    /// there are none).
    pub min_obstacle_clearance_mm: f64,
    /// Everything that broke a limit, first occurrence of each kind.
    pub violations: Vec<String>,
}

impl Verification {
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }
}

/// The things a plan is checked against.
pub struct Requirements<'a> {
    pub workspace: Workspace,
    pub obstacles: &'a [Obstacle],
    pub limits: Limits,
    /// Largest final error allowed (mm): `EXACT_TOLERANCE_MM` for exact plans, the planned error
    /// plus that tolerance for approximate ones.
    pub error_tolerance_mm: f64,
    /// The region designed starts must lie in, and which robots' starts were designed.
    pub start_region: Option<(crate::problem::StartRegion, Vec<bool>)>,
}

fn polygon_distance(a: &Polygon, b: &Polygon) -> f64 {
    if a.overlaps(b) {
        return 0.0;
    }
    let one_way = |p: &Polygon, q: &Polygon| {
        p.vertices
            .iter()
            .flat_map(|&v| q.edges().map(move |(x, y)| point_segment_distance(v, x, y)))
            .fold(f64::INFINITY, f64::min)
    };
    one_way(a, b).min(one_way(b, a))
}

/// Simulate `schedule` from `start` and check it against `req`.
pub fn verify(
    robots: &[Robot],
    start: &SwarmState,
    targets: &[Point],
    schedule: &Schedule,
    req: &Requirements,
) -> Result<(Verification, Trajectory), SimError> {
    let traj = Simulator::new(robots).simulate(start, schedule, SAMPLES_PER_STEP)?;
    let mut violations: Vec<String> = Vec::new();
    let mut note = |kind: &str, text: String| {
        if !violations.iter().any(|v| v.starts_with(kind)) {
            violations.push(format!("{kind}: {text}"));
        }
    };
    let lim = req.limits;
    for (k, step) in schedule.steps.iter().enumerate() {
        match step.primitive {
            Primitive::Pivot { sweep_deg, .. } => {
                let s = sweep_deg.abs();
                if s < lim.sweep_min_deg - 1e-9 || s > lim.sweep_max_deg + 1e-9 {
                    note(
                        "sweep",
                        format!(
                            "step {k} sweeps {sweep_deg:.6} deg, outside [{}, {}]",
                            lim.sweep_min_deg, lim.sweep_max_deg
                        ),
                    );
                }
            }
            Primitive::Turn { .. } if !lim.turn_in_place => {
                note(
                    "turn",
                    format!("step {k} turns in place, which the problem forbids"),
                );
            }
            _ => {}
        }
    }
    if let Some((region, designed)) = &req.start_region {
        use crate::problem::StartRegion;
        for (i, p) in start
            .positions
            .iter()
            .enumerate()
            .filter(|(i, _)| designed[*i])
        {
            let inside = match *region {
                StartRegion::Rectangle { min, max } => {
                    p.x >= min.x - 1e-6
                        && p.x <= max.x + 1e-6
                        && p.y >= min.y - 1e-6
                        && p.y <= max.y + 1e-6
                }
                StartRegion::Segment { from, to } => point_segment_distance(*p, from, to) <= 1e-6,
            };
            if !inside {
                note(
                    "start",
                    format!(
                        "robot '{}' starts at ({:.3}, {:.3}), outside the start region",
                        robots[i].name, p.x, p.y
                    ),
                );
            }
        }
    }
    let end = traj.final_state();
    let errors: Vec<f64> = end
        .positions
        .iter()
        .zip(targets)
        .map(|(p, q)| (p - q).norm())
        .collect();
    let max_error_mm = errors.iter().cloned().fold(0.0, f64::max);
    if max_error_mm > req.error_tolerance_mm {
        let (i, e) = errors
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .expect("robots");
        note(
            "target",
            format!("robot '{}' ends {e:.3e} mm from its target", robots[i].name),
        );
    }
    let mut min_pair = f64::INFINITY;
    let mut min_wall = f64::INFINITY;
    let mut min_obstacle = f64::INFINITY;
    let r = lim.min_distance_mm;
    let ws = req.workspace;
    for sample in &traj.samples {
        let pos = &sample.positions;
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let d = (pos[i] - pos[j]).norm();
                if d < min_pair {
                    min_pair = d;
                }
                if d < r - 1e-9 {
                    note(
                        "distance",
                        format!(
                            "robots '{}' and '{}' are {d:.4} mm apart at t = {:.3} s (minimum {r})",
                            robots[i].name, robots[j].name, sample.t_s
                        ),
                    );
                }
            }
            let fp = robots[i].footprint;
            let body = rectangle(pos[i], fp.length, fp.width, sample.heading_deg);
            for &c in &body.vertices {
                let clearance = ws.wall_distance(c);
                min_wall = min_wall.min(clearance);
                if clearance < -1e-9 {
                    note(
                        "workspace",
                        format!(
                            "robot '{}' leaves the workspace at t = {:.3} s",
                            robots[i].name, sample.t_s
                        ),
                    );
                }
            }
            for o in req.obstacles {
                let d = polygon_distance(&body, &o.polygon);
                min_obstacle = min_obstacle.min(d);
                if d <= 0.0 {
                    note(
                        "obstacle",
                        format!(
                            "robot '{}' touches obstacle '{}' at t = {:.3} s",
                            robots[i].name, o.name, sample.t_s
                        ),
                    );
                }
            }
        }
    }
    Ok((
        Verification {
            finals: end.positions.clone(),
            errors,
            max_error_mm,
            min_pair_distance_mm: min_pair,
            min_wall_clearance_mm: min_wall,
            min_obstacle_clearance_mm: min_obstacle,
            violations,
        },
        traj,
    ))
}
