//! The planning problem: what a problem file describes, after validation.

use crate::geometry::Point;
use crate::geometry::Polygon;
use crate::robot::Robot;
use crate::status::Status;

/// Final error below which a robot counts as on its target (mm).
pub const EXACT_TOLERANCE_MM: f64 = 1e-6;

/// The paper's coils make above 10 mT: the default field, and the field the default turn
/// counts are sized for at the current limit.
pub const PAPER_FIELD_MT: f64 = 10.0;

/// The rectangular workspace, centred on the origin (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    pub width: f64,
    pub height: f64,
}

impl Workspace {
    /// Whether `p` is inside, at least `margin` from every wall.
    pub fn contains(&self, p: Point, margin: f64) -> bool {
        p.x.abs() <= self.width / 2.0 - margin && p.y.abs() <= self.height / 2.0 - margin
    }

    /// Distance from `p` to the nearest wall (negative outside).
    pub fn wall_distance(&self, p: Point) -> f64 {
        (self.width / 2.0 - p.x.abs()).min(self.height / 2.0 - p.y.abs())
    }
}

impl Default for Workspace {
    fn default() -> Self {
        Workspace {
            width: 120.0,
            height: 120.0,
        }
    }
}

/// A closed interval; fixed when `min == max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub min: f64,
    pub max: f64,
}

impl Interval {
    pub fn fixed(v: f64) -> Self {
        Interval { min: v, max: v }
    }

    pub fn is_fixed(&self) -> bool {
        self.min == self.max
    }

    pub fn contains(&self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }
}

/// An axis-aligned box of points; fixed when both intervals are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region2 {
    pub x: Interval,
    pub y: Interval,
}

impl Region2 {
    pub fn fixed(p: Point) -> Self {
        Region2 {
            x: Interval::fixed(p.x),
            y: Interval::fixed(p.y),
        }
    }

    pub fn is_fixed(&self) -> bool {
        self.x.is_fixed() && self.y.is_fixed()
    }
}

/// A slot of the swarm: a robot to be placed, whose separation is given or chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSlot {
    pub name: String,
    /// The robot, when its separations are given; `None` when the planner picks one from the
    /// inventory.
    pub robot: Option<Robot>,
    /// Given start; `None` when the planner designs it within the start region.
    pub start: Option<Point>,
}

/// Robots available to fill slots without a given separation.
#[derive(Debug, Clone, PartialEq)]
pub struct InventoryItem {
    /// A robot of this kind (its name is the kind's label, e.g. "s3").
    pub prototype: Robot,
    pub count: usize,
}

/// Where designed starts may be placed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartRegion {
    Rectangle { min: Point, max: Point },
    Segment { from: Point, to: Point },
}

/// The named regular patterns, one robot per vertex.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    Triangle,
    Square,
    Pentagon,
    Hexagon,
}

impl Shape {
    pub fn vertex_count(self) -> usize {
        match self {
            Shape::Triangle => 3,
            Shape::Square => 4,
            Shape::Pentagon => 5,
            Shape::Hexagon => 6,
        }
    }

    /// Vertices of the pattern of circumradius `radius` about `centre`, rotated by
    /// `rotation_deg`; at rotation 0 the first vertex is straight above the centre and the
    /// others follow counter-clockwise.
    pub fn vertices(self, centre: Point, radius: f64, rotation_deg: f64) -> Vec<Point> {
        let n = self.vertex_count();
        (0..n)
            .map(|k| {
                centre
                    + radius
                        * crate::geometry::heading_vector(
                            90.0 + rotation_deg + 360.0 * k as f64 / n as f64,
                        )
            })
            .collect()
    }
}

/// A regular pattern whose pose may be fixed or free within bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pattern {
    pub shape: Shape,
    /// Circumradius (centre to vertex), mm.
    pub radius: Interval,
    pub centre: Region2,
    pub rotation_deg: Interval,
}

/// What the swarm must form.
#[derive(Debug, Clone, PartialEq)]
pub enum Targets {
    /// One point per robot, in slot order unless the planner assigns them.
    Points(Vec<Point>),
    Pattern(Pattern),
}

impl Targets {
    pub fn len(&self) -> usize {
        match self {
            Targets::Points(p) => p.len(),
            Targets::Pattern(p) => p.shape.vertex_count(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Whether the planner may choose which robot takes which target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Assignment {
    /// Robot k (in file order) takes target k.
    Fixed,
    /// The planner assigns robots to targets.
    Free,
}

/// An obstacle: a simple polygon robots' footprints must not touch.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    pub name: String,
    pub polygon: Polygon,
}

/// Limits of the motion and of the hardware.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Smallest magnitude of a full pivot step's sweep angle (deg).
    pub sweep_min_deg: f64,
    /// Largest magnitude of a pivot step's sweep angle (deg).
    pub sweep_max_deg: f64,
    /// Whether turns in place R(delta) may be used.
    pub turn_in_place: bool,
    /// Primitives per second.
    pub step_rate_hz: f64,
    /// Field magnitude (mT).
    pub field_mt: f64,
    /// Lift elevation gamma of the field during pivot steps (deg).
    pub lift_elevation_deg: f64,
    /// Smallest centre distance between any two robots at any instant (mm).
    pub min_distance_mm: f64,
    /// Smallest gap between a robot's footprint and an obstacle at any instant (mm).
    pub obstacle_clearance_mm: f64,
}

/// Default of [`Limits::obstacle_clearance_mm`]: a quarter millimetre on each side, so a
/// channel must be the body's width plus 0.5 mm wide.
pub const DEFAULT_OBSTACLE_CLEARANCE_MM: f64 = 0.25;

impl Default for Limits {
    fn default() -> Self {
        Limits {
            sweep_min_deg: 5.0,
            sweep_max_deg: 45.0,
            turn_in_place: true,
            step_rate_hz: 2.0,
            field_mt: PAPER_FIELD_MT,
            lift_elevation_deg: 30.0,
            min_distance_mm: 0.0,
            obstacle_clearance_mm: DEFAULT_OBSTACLE_CLEARANCE_MM,
        }
    }
}

/// One axis of the coil system: a coaxial pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoilPair {
    pub radius_mm: f64,
    pub separation_mm: f64,
    pub turns: f64,
}

/// Vacuum permeability (T m / A).
pub const MU0: f64 = 4.0e-7 * std::f64::consts::PI;

impl CoilPair {
    /// Centre field per ampere (mT/A): mu0 N R^2 / (R^2 + (d/2)^2)^(3/2).
    pub fn field_constant_mt_per_a(&self) -> f64 {
        let r = self.radius_mm * 1e-3;
        let half = self.separation_mm * 0.5e-3;
        MU0 * self.turns * r * r / (r * r + half * half).powf(1.5) * 1e3
    }

    /// Whole turns needed for `field_mt` at `current_a`.
    pub fn turns_for(radius_mm: f64, separation_mm: f64, field_mt: f64, current_a: f64) -> f64 {
        let per_turn = CoilPair {
            radius_mm,
            separation_mm,
            turns: 1.0,
        }
        .field_constant_mt_per_a();
        (field_mt / (per_turn * current_a)).ceil()
    }
}

/// The three-axis coil system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoilSystem {
    /// x, y, z.
    pub axes: [CoilPair; 3],
    pub current_limit_a: f64,
}

impl CoilSystem {
    /// The paper's coils: outer diameters 390 / 305 / 225 mm, separations 240 / 190 / 110 mm,
    /// 8 A; turns not given, so each axis gets enough for 10 mT at 8 A.
    pub fn paper() -> Self {
        let current_limit_a = 8.0;
        let axis = |d: f64, sep: f64| CoilPair {
            radius_mm: d / 2.0,
            separation_mm: sep,
            turns: CoilPair::turns_for(d / 2.0, sep, PAPER_FIELD_MT, current_limit_a),
        };
        CoilSystem {
            axes: [axis(390.0, 240.0), axis(305.0, 190.0), axis(225.0, 110.0)],
            current_limit_a,
        }
    }
}

impl Default for CoilSystem {
    fn default() -> Self {
        CoilSystem::paper()
    }
}

/// A validated planning problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub name: String,
    pub description: String,
    /// Planner named by the file, if any.
    pub planner: Option<String>,
    pub workspace: Workspace,
    pub slots: Vec<RobotSlot>,
    pub inventory: Vec<InventoryItem>,
    /// Initial shared heading (deg).
    pub heading_deg: f64,
    pub start_region: Option<StartRegion>,
    pub targets: Targets,
    /// Who takes which target (default: free for patterns, fixed for explicit points).
    pub assignment: Assignment,
    /// Centre of the pattern after tumbling carries it to its final place, if required.
    pub final_place: Option<Point>,
    pub obstacles: Vec<Obstacle>,
    pub limits: Limits,
    pub coils: CoilSystem,
    /// How the robots slip when a plan is executed (`magswarm robustness`); the defaults
    /// unless the file has a `[slip]` table.
    pub slip: crate::sim::slip::Slip,
    /// What the file says its planners give (`[expect]`).
    pub expect: Expectation,
}

/// What a problem's file says each planner gives: the outcome a batch checks against, so that a
/// problem built to be infeasible, or a baseline that falls short, is no surprise.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Expectation {
    /// For every planner not named in `by_planner`; none: solved.
    pub all: Option<Status>,
    pub by_planner: Vec<(String, Status)>,
}

impl Expectation {
    /// The status expected of `planner`.
    pub fn of(&self, planner: &str) -> Status {
        self.by_planner
            .iter()
            .find(|(p, _)| p == planner)
            .map(|(_, s)| *s)
            .or(self.all)
            .unwrap_or(Status::Solved)
    }
}

impl Problem {
    /// The robots, when every slot's separation is given.
    pub fn given_robots(&self) -> Option<Vec<Robot>> {
        self.slots.iter().map(|s| s.robot.clone()).collect()
    }

    /// The starts, when every slot's start is given.
    pub fn given_starts(&self) -> Option<Vec<Point>> {
        self.slots.iter().map(|s| s.start).collect()
    }
}
