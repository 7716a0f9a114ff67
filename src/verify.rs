//! Verification by simulation: a plan is solved only if its simulated trajectory reaches the
//! targets and keeps every limit at every sample. Pairs of robots are searched on a grid, and
//! not at all during steps that move no robot relative to another (turns, and tumbles when
//! every robot has the same tumble length), whose distances are those of the step's start.

use crate::geometry::{close_pairs, point_segment_distance, rectangle, Cells, Point};
use crate::motion::{Primitive, Schedule};
use crate::problem::{Limits, Obstacle, Workspace};
use crate::robot::Robot;
use crate::sim::{SimError, Simulator, SwarmState, Trajectory};

/// Samples per step used to verify (the last at the step's end).
pub const SAMPLES_PER_STEP: usize = 16;
pub use crate::problem::EXACT_TOLERANCE_MM;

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
    pub violations: Vec<Violation>,
}

/// The kinds of limit a plan can break.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ViolationKind {
    Sweep,
    Turn,
    Start,
    Target,
    Distance,
    Workspace,
    Obstacle,
    Formation,
}

impl ViolationKind {
    /// The word reports and CSV files use.
    pub fn as_str(self) -> &'static str {
        match self {
            ViolationKind::Sweep => "sweep",
            ViolationKind::Turn => "turn",
            ViolationKind::Start => "start",
            ViolationKind::Target => "target",
            ViolationKind::Distance => "distance",
            ViolationKind::Workspace => "workspace",
            ViolationKind::Obstacle => "obstacle",
            ViolationKind::Formation => "formation",
        }
    }
}

/// One limit a simulated plan broke, with where and when.
#[derive(Debug, Clone, PartialEq)]
pub enum Violation {
    /// A pivot step sweeps outside the problem's sweep limits.
    Sweep {
        step: usize,
        sweep_deg: f64,
        min_deg: f64,
        max_deg: f64,
    },
    /// A turn in place where the problem forbids them.
    Turn { step: usize },
    /// A designed start outside the start region.
    Start { robot: String, at: Point },
    /// A robot ends too far from its target.
    Target { robot: String, error_mm: f64 },
    /// Two robots closer than the minimum distance.
    Distance {
        robots: (String, String),
        distance_mm: f64,
        minimum_mm: f64,
        t_s: f64,
    },
    /// A footprint outside the workspace.
    Workspace { robot: String, t_s: f64 },
    /// A footprint touching an obstacle, or closer to it than the clearance.
    Obstacle {
        robot: String,
        obstacle: String,
        t_s: f64,
        gap_mm: f64,
        clearance_mm: f64,
    },
    /// The pattern formed (the robots' centroid after the last pivot step) outside the range
    /// a final place gives it.
    Formation { centre: Point },
}

impl Violation {
    pub fn kind(&self) -> ViolationKind {
        match self {
            Violation::Sweep { .. } => ViolationKind::Sweep,
            Violation::Turn { .. } => ViolationKind::Turn,
            Violation::Start { .. } => ViolationKind::Start,
            Violation::Target { .. } => ViolationKind::Target,
            Violation::Distance { .. } => ViolationKind::Distance,
            Violation::Workspace { .. } => ViolationKind::Workspace,
            Violation::Obstacle { .. } => ViolationKind::Obstacle,
            Violation::Formation { .. } => ViolationKind::Formation,
        }
    }
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: ", self.kind().as_str())?;
        match self {
            Violation::Sweep {
                step,
                sweep_deg,
                min_deg,
                max_deg,
            } => write!(
                f,
                "step {step} sweeps {sweep_deg:.6} deg, outside [{min_deg}, {max_deg}]"
            ),
            Violation::Turn { step } => {
                write!(f, "step {step} turns in place, which the problem forbids")
            }
            Violation::Start { robot, at } => write!(
                f,
                "robot '{robot}' starts at ({:.3}, {:.3}), outside the start region",
                at.x, at.y
            ),
            Violation::Target { robot, error_mm } => {
                write!(f, "robot '{robot}' ends {error_mm:.3e} mm from its target")
            }
            Violation::Distance {
                robots: (a, b),
                distance_mm,
                minimum_mm,
                t_s,
            } => write!(
                f,
                "robots '{a}' and '{b}' are {distance_mm:.4} mm apart at t = {t_s:.3} s (minimum {minimum_mm})"
            ),
            Violation::Workspace { robot, t_s } => {
                write!(f, "robot '{robot}' leaves the workspace at t = {t_s:.3} s")
            }
            Violation::Obstacle {
                robot,
                obstacle,
                t_s,
                gap_mm,
                clearance_mm,
            } => {
                if *gap_mm <= 0.0 {
                    write!(
                        f,
                        "robot '{robot}' touches obstacle '{obstacle}' at t = {t_s:.3} s"
                    )
                } else {
                    write!(f, "robot '{robot}' comes {gap_mm:.4} mm from obstacle '{obstacle}' at t = {t_s:.3} s (clearance {clearance_mm} mm)")
                }
            }
            Violation::Formation { centre } => write!(
                f,
                "the pattern is formed at ({:.4}, {:.4}), outside its centre range",
                centre.x, centre.y
            ),
        }
    }
}

impl Verification {
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }

    /// Whether a violation of `kind` was found.
    pub fn broke(&self, kind: ViolationKind) -> bool {
        self.violations.iter().any(|v| v.kind() == kind)
    }

    /// The violations, readable, joined by `; `.
    pub fn describe(&self) -> String {
        self.violations
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join("; ")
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
    /// With a final place: the range of the centre where pivot walking forms the pattern
    /// (the robots' centroid after the last pivot step).
    pub formation_centre: Option<crate::problem::Region2>,
}

/// The robots' centroid after the last pivot step of `schedule` (the start's if it has none).
pub fn formation_centroid(
    robots: &[Robot],
    start: &SwarmState,
    schedule: &Schedule,
) -> Result<Point, SimError> {
    let sim = Simulator::new(robots);
    let mut state = start.clone();
    let last = schedule
        .steps
        .iter()
        .rposition(|s| matches!(s.primitive, Primitive::Pivot { .. }));
    if let Some(last) = last {
        for step in &schedule.steps[..=last] {
            sim.apply(&mut state, &step.primitive)?;
        }
    }
    let n = state.positions.len().max(1) as f64;
    Ok(state.positions.iter().sum::<Point>() / n)
}

/// Most robot positions the trajectory a verification returns holds; longer plans keep fewer
/// samples per step (down to one, the step's end). Every sample is still checked.
pub const TRAJECTORY_POINTS: usize = 4_000_000;

/// Distance between two boxes (zero when they meet): a lower bound on their contents' distance.
fn box_distance(a: (Point, Point), b: (Point, Point)) -> f64 {
    let dx = (b.0.x - a.1.x).max(a.0.x - b.1.x).max(0.0);
    let dy = (b.0.y - a.1.y).max(a.0.y - b.1.y).max(0.0);
    dx.hypot(dy)
}

/// The distance of a close pair of `pos` (infinite for fewer than two): an upper bound on the
/// least distance, at most the diagonal of a cell of a grid with fewer cells than points (two
/// share a cell), so that [`close_pairs`] then needs about a cell per point.
fn some_close_pair(pos: &[Point]) -> f64 {
    let n = pos.len();
    if n < 2 {
        return f64::INFINITY;
    }
    let (lo, hi) = crate::geometry::bounding_box(pos);
    let span = hi - lo;
    if !(span.x.is_finite() && span.y.is_finite()) {
        return f64::INFINITY;
    }
    let count = |w: f64, s: f64| (s / w).floor() + 1.0;
    let mut width = (span.x * span.y / n as f64)
        .sqrt()
        .max(span.x.max(span.y) / n as f64);
    if width <= 0.0 {
        return 0.0;
    }
    while count(width, span.x) * count(width, span.y) >= n as f64 {
        width *= 2.0;
    }
    let nx = count(width, span.x) as usize;
    let mut by_cell: Vec<(usize, usize)> = pos
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let cx = ((p.x - lo.x) / width) as usize;
            let cy = ((p.y - lo.y) / width) as usize;
            (cy * nx + cx, i)
        })
        .collect();
    by_cell.sort_unstable();
    by_cell
        .windows(2)
        .filter(|w| w[0].0 == w[1].0)
        .map(|w| (pos[w[0].1] - pos[w[1].1]).norm())
        .fold(f64::INFINITY, f64::min)
}

/// Simulate `schedule` from `start` and check it against `req`: every one of
/// [`SAMPLES_PER_STEP`] samples per step is checked as it is made; the trajectory returned keeps
/// at most about [`TRAJECTORY_POINTS`] positions.
pub fn verify(
    robots: &[Robot],
    start: &SwarmState,
    targets: &[Point],
    schedule: &Schedule,
    req: &Requirements,
) -> Result<(Verification, Trajectory), SimError> {
    check(robots, start, targets, schedule, req, false)
}

/// Whether [`verify`] passes `schedule`: the same checks, stopped at the first violation,
/// without keeping a trajectory (for searches that only need the verdict).
pub fn passes(
    robots: &[Robot],
    start: &SwarmState,
    targets: &[Point],
    schedule: &Schedule,
    req: &Requirements,
) -> bool {
    check(robots, start, targets, schedule, req, true).is_ok_and(|(v, _)| v.passed())
}

/// Why sampling stopped early: the simulator's error, or (with `first_only`) a violation.
enum Stop {
    Sim(SimError),
    Violated,
}

impl From<SimError> for Stop {
    fn from(e: SimError) -> Self {
        Stop::Sim(e)
    }
}

/// [`verify`]; with `first_only`, it stops at the first violation, keeps no samples, and its
/// verification holds only that violation and the figures up to it.
fn check(
    robots: &[Robot],
    start: &SwarmState,
    targets: &[Point],
    schedule: &Schedule,
    req: &Requirements,
    first_only: bool,
) -> Result<(Verification, Trajectory), SimError> {
    let mut violations: Vec<Violation> = Vec::new();
    // The first violation of each kind.
    fn note(violations: &mut Vec<Violation>, v: Violation) {
        if !violations.iter().any(|w| w.kind() == v.kind()) {
            violations.push(v);
        }
    }
    let lim = req.limits;
    for (k, step) in schedule.steps.iter().enumerate() {
        match step.primitive {
            Primitive::Pivot { sweep_deg, .. } => {
                let s = sweep_deg.abs();
                if s < lim.sweep_min_deg - 1e-9 || s > lim.sweep_max_deg + 1e-9 {
                    note(
                        &mut violations,
                        Violation::Sweep {
                            step: k,
                            sweep_deg,
                            min_deg: lim.sweep_min_deg,
                            max_deg: lim.sweep_max_deg,
                        },
                    );
                }
            }
            Primitive::Turn { .. } if !lim.turn_in_place => {
                note(&mut violations, Violation::Turn { step: k });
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
                    &mut violations,
                    Violation::Start {
                        robot: robots[i].name.clone(),
                        at: *p,
                    },
                );
            }
        }
    }
    if let Some(range) = req.formation_centre {
        let c = formation_centroid(robots, start, schedule)?;
        let within = |r: crate::problem::Interval, v: f64| v >= r.min - 1e-6 && v <= r.max + 1e-6;
        if !(within(range.x, c.x) && within(range.y, c.y)) {
            note(&mut violations, Violation::Formation { centre: c });
        }
    }
    // Samples kept for the trajectory: every `stride`-th of each step's (a power of two).
    let points = robots
        .len()
        .saturating_mul(schedule.len())
        .saturating_mul(SAMPLES_PER_STEP);
    let mut stride = 1;
    while stride < SAMPLES_PER_STEP && points / stride > TRAJECTORY_POINTS {
        stride *= 2;
    }
    let mut kept = Vec::with_capacity(1 + schedule.len() * (SAMPLES_PER_STEP / stride));
    let mut in_step = 0;
    let mut min_pair = f64::INFINITY;
    let mut min_wall = f64::INFINITY;
    let mut min_obstacle = f64::INFINITY;
    let r = lim.min_distance_mm;
    let clearance = lim.obstacle_clearance_mm;
    let ws = req.workspace;
    let obstacle_boxes: Vec<(Point, Point)> =
        req.obstacles.iter().map(|o| o.polygon.bounds()).collect();
    let mut cells = Cells::default();
    let mut distance_noted = false;
    // Steps that move no robot relative to another: turns, and tumbles where every robot has
    // the same tumble length. Their pairs' distances are those of the step's start, which
    // the previous sample checked.
    let one_tumble_length = robots
        .windows(2)
        .all(|w| w[0].tumble_length == w[1].tumble_length);
    let rigid: Vec<bool> = (schedule.steps.iter())
        .map(|step| match step.primitive {
            Primitive::Turn { .. } => true,
            Primitive::Tumble { .. } => one_tumble_length,
            Primitive::Pivot { .. } => false,
        })
        .collect();
    let sim = Simulator::new(robots);
    let sampled = sim.for_each_sample(start, schedule, SAMPLES_PER_STEP, |sample| {
        if first_only && !violations.is_empty() {
            return Err(Stop::Violated);
        }
        let pos = &sample.positions;
        if !sample.step.is_some_and(|k| rigid[k]) {
            // Pairs closer than the smallest distance so far, or than the minimum until a
            // violation of it is noted.
            let mut window = if distance_noted {
                min_pair
            } else {
                min_pair.max(r)
            };
            // Before any pair is seen, the distance of any pair bounds the least from above.
            if window.is_infinite() {
                window = some_close_pair(pos).max(r);
            }
            close_pairs(pos, &mut cells, window, |i, j, d| {
                min_pair = min_pair.min(d);
                if d < r - 1e-9 && !distance_noted {
                    note(
                        &mut violations,
                        Violation::Distance {
                            robots: (robots[i].name.clone(), robots[j].name.clone()),
                            distance_mm: d,
                            minimum_mm: r,
                            t_s: sample.t_s,
                        },
                    );
                    distance_noted = true;
                }
                if distance_noted {
                    min_pair
                } else {
                    min_pair.max(r)
                }
            });
        }
        for (i, &p) in pos.iter().enumerate() {
            let fp = robots[i].footprint;
            let body = rectangle(p, fp.length, fp.width, sample.heading_deg);
            for &c in &body.vertices {
                let clearance = ws.wall_distance(c);
                min_wall = min_wall.min(clearance);
                if clearance < -1e-9 {
                    note(
                        &mut violations,
                        Violation::Workspace {
                            robot: robots[i].name.clone(),
                            t_s: sample.t_s,
                        },
                    );
                }
            }
            let body_box = body.bounds();
            for (o, &o_box) in req.obstacles.iter().zip(&obstacle_boxes) {
                // The boxes' distance bounds the polygons' from below: skip what cannot
                // touch or come closer than the closest so far.
                let lower = box_distance(body_box, o_box);
                if lower > 0.0 && lower >= min_obstacle && lower >= clearance {
                    continue;
                }
                let d = body.distance(&o.polygon);
                min_obstacle = min_obstacle.min(d);
                if d <= 0.0 || d < clearance - 1e-9 {
                    note(
                        &mut violations,
                        Violation::Obstacle {
                            robot: robots[i].name.clone(),
                            obstacle: o.name.clone(),
                            t_s: sample.t_s,
                            gap_mm: d,
                            clearance_mm: clearance,
                        },
                    );
                }
            }
        }
        let keep = match sample.step {
            None => true,
            Some(_) => {
                in_step += 1;
                let k = in_step % stride == 0;
                if in_step == SAMPLES_PER_STEP {
                    in_step = 0;
                }
                k
            }
        };
        if keep && !first_only {
            kept.push(sample.clone());
        }
        Ok(())
    });
    match sampled {
        Ok(()) | Err(Stop::Violated) => {}
        Err(Stop::Sim(e)) => return Err(e),
    }
    // Every step's last sample is kept (the stride divides SAMPLES_PER_STEP).
    let finals = match kept.last() {
        Some(end) if !first_only => end.positions.clone(),
        _ => sim.run(start, schedule)?.positions,
    };
    let errors: Vec<f64> = finals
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
            &mut violations,
            Violation::Target {
                robot: robots[i].name.clone(),
                error_mm: *e,
            },
        );
    }
    Ok((
        Verification {
            finals,
            errors,
            max_error_mm,
            min_pair_distance_mm: min_pair,
            min_wall_clearance_mm: min_wall,
            min_obstacle_clearance_mm: min_obstacle,
            violations,
        },
        Trajectory { samples: kept },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_least_distance_is_that_of_every_sample_though_rigid_steps_skip_the_pairs_and_the_verdict_alone_agrees(
    ) {
        use crate::motion::{PivotEnd, TumbleSense};
        use crate::robot::Footprint;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let footprint = Footprint {
            length: 2.0,
            width: 1.0,
        };
        for case in 0..60 {
            let n = rng.gen_range(2..12);
            // One tumble length for all (tumbles skip the pairs) or one per robot.
            let same = case % 2 == 0;
            let robots: Vec<Robot> = (0..n)
                .map(|i| {
                    let s = [3.0, 5.0, 7.0, 9.0][rng.gen_range(0..4)];
                    let t = if same { 4.0 } else { rng.gen_range(2.0..10.0) };
                    Robot::new(format!("r{i}"), s, t, footprint)
                })
                .collect();
            let start = SwarmState {
                positions: (0..n)
                    .map(|_| Point::new(rng.gen_range(-30.0..30.0), rng.gen_range(-30.0..30.0)))
                    .collect(),
                heading_deg: rng.gen_range(0.0..360.0),
            };
            let mut schedule = Schedule::new();
            for _ in 0..rng.gen_range(1..12) {
                let primitive = match rng.gen_range(0..3) {
                    0 => Primitive::pivot(
                        [PivotEnd::S, PivotEnd::N][rng.gen_range(0..2)],
                        rng.gen_range(-40.0..40.0),
                    ),
                    1 => Primitive::Tumble {
                        sense: [TumbleSense::Forward, TumbleSense::Backward][rng.gen_range(0..2)],
                    },
                    _ => Primitive::Turn {
                        angle_deg: rng.gen_range(-90.0..90.0),
                    },
                };
                schedule.push(primitive, 0.5);
            }
            let limits = Limits {
                min_distance_mm: 6.0,
                sweep_min_deg: 0.0,
                ..Limits::default()
            };
            let within = |error_tolerance_mm| Requirements {
                workspace: Workspace::default(),
                obstacles: &[],
                limits,
                error_tolerance_mm,
                start_region: None,
                formation_centre: None,
            };
            let req = within(f64::INFINITY);
            let (v, _) = verify(&robots, &start, &start.positions, &schedule, &req).unwrap();
            // The verdict alone is the same, with the targets checked or not.
            for req in [req, within(1e-6)] {
                let (full, _) = verify(&robots, &start, &start.positions, &schedule, &req).unwrap();
                let verdict = passes(&robots, &start, &start.positions, &schedule, &req);
                assert_eq!(verdict, full.passed(), "case {case}: {:?}", full.violations);
            }
            let trajectory = Simulator::new(&robots)
                .simulate(&start, &schedule, SAMPLES_PER_STEP)
                .unwrap();
            let mut least = f64::INFINITY;
            for sample in &trajectory.samples {
                let pos = &sample.positions;
                for i in 0..n {
                    for j in i + 1..n {
                        least = least.min((pos[i] - pos[j]).norm());
                    }
                }
            }
            let close = (v.violations.iter()).any(|w| w.kind() == ViolationKind::Distance);
            assert_eq!(close, least < 6.0 - 1e-9, "case {case}: {least}");
            // Past a violation verification keeps the least distance only as far as it looks.
            if !close {
                assert!(
                    (v.min_pair_distance_mm - least).abs() <= 1e-9,
                    "case {case}: {} against {least}",
                    v.min_pair_distance_mm
                );
            }
        }
    }
}
