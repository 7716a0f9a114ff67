//! A problem lowered for planning: unit pattern, pose bounds, slots, kinds, limits.

use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::problem::{
    Assignment, Interval, InventoryItem, Limits, Obstacle, Problem, Region2, RobotSlot,
    StartRegion, Targets, Workspace,
};
use crate::robot::Robot;

/// Largest swarm whose conic programs go to Clarabel as they are built; larger ones are
/// presolved ([`crate::solver::SolverSettings::presolve`]): given starts substituted, and of
/// each kind's workspace rows only the tightest kept, so those rows grow with the kinds, not
/// the robots, and a large swarm's programs shrink to a fraction. Smaller swarms save less,
/// and the greedy whole-step search turns Clarabel's other choice among equally good
/// solutions into other plans, better and worse. They keep the solves their results were
/// made with.
pub const PRESOLVE_ABOVE: usize = 20;

/// What the planners work on. Final target of the robot taking vertex k:
/// `c + M(m) v_k`, with `c` the pattern's final centre and `M(m)` the similarity
/// `[[m_x, -m_y], [m_y, m_x]]` (scale |m|, rotation angle(m)).
#[derive(Debug, Clone)]
pub struct Instance {
    pub name: String,
    pub slots: Vec<RobotSlot>,
    pub kinds: Vec<InventoryItem>,
    /// Unit pattern (for explicit points: the points themselves, or their offsets from their
    /// centroid when a final place is given).
    pub vertices: Vec<Point>,
    /// Bounds of the final centre `c` (already met with the workspace).
    pub centre: Region2,
    /// Bounds of the formation's centre (`c - t B`) when a final place fixes `c`.
    pub formation_centre: Option<Region2>,
    pub radius: Interval,
    pub rotation_deg: Interval,
    pub assignment_free: bool,
    pub start_region: Option<StartRegion>,
    pub workspace: Workspace,
    pub limits: Limits,
    pub heading_deg: f64,
    pub obstacles: Vec<Obstacle>,
    /// Extra room kept from the walls at both ends of every tumble leg, in tumble lengths: a
    /// split tumble leg strays up to about half a tumble from its chord. Zero at first; the
    /// repair after a failed verification raises it.
    pub tumble_room: f64,
    /// Tumbles beyond the fewest that a split tumble leg may take where the fewest cannot keep
    /// the robots inside and apart (their headings farther from the chord, in other
    /// proportions). Zero at first; the last repair raises it.
    pub extra_split_tumbles: usize,
    /// Whether step bounds also try to prove that every plan of the least count turns, which
    /// adds one ([`Planner::thorough`]). True at first; the pipeline sets the planner's.
    ///
    /// [`Planner::thorough`]: crate::plan::Planner::thorough
    pub prove_turns: bool,
    /// When planning must stop (the budget); none: no limit. It reaches every conic solve as
    /// Clarabel's time limit, and the planners' searches stop at it.
    pub deadline: Option<std::time::Instant>,
    /// The run's solved programs, shared by its clones ([`Instance::solve`]).
    pub memo: std::sync::Arc<crate::solver::Memo>,
    /// Whether its conic programs are presolved (`SolverSettings::presolve`). Set for swarms
    /// of more than [`PRESOLVE_ABOVE`] robots.
    pub presolve: bool,
}

fn clip(range: Interval, half: f64) -> Interval {
    Interval {
        min: range.min.max(-half),
        max: range.max.min(half),
    }
}

/// `v` scaled and rotated by the pose vector `m` (as complex numbers: `m v`).
pub fn similar(m: Point, v: Point) -> Point {
    Point::new(m.x * v.x - m.y * v.y, m.y * v.x + m.x * v.y)
}

/// Distance a unit robot's centre strays from the chord of a pivot walk with sweeps up to
/// `sweep_max_deg`: the sagitta of one step's arc, (1 - cos(theta_max / 2)) / 2.
pub fn zigzag(sweep_max_deg: f64) -> f64 {
    0.5 * (1.0 - (sweep_max_deg / 2.0).to_radians().cos())
}

impl Instance {
    /// Whether the budget is spent.
    pub fn out_of_time(&self) -> bool {
        self.deadline
            .is_some_and(|d| std::time::Instant::now() >= d)
    }

    /// Solver settings within what is left of the budget, presolved as `presolve` says.
    pub fn solver_settings(&self) -> crate::solver::SolverSettings {
        crate::solver::SolverSettings {
            presolve: self.presolve,
            time_limit_s: self.deadline.map(|d| {
                d.saturating_duration_since(std::time::Instant::now())
                    .as_secs_f64()
                    .max(1e-3)
            }),
            ..Default::default()
        }
    }

    /// Solve `prog` within the budget, or take the run's earlier solution of the same program.
    pub fn solve(&self, prog: &crate::solver::Program) -> crate::solver::Solution {
        prog.solve_memo(&self.solver_settings(), &self.memo)
    }

    /// [`Instance::solve`] with the variables an equality fixes substituted first
    /// ([`crate::solver::Program::solve_substituted`]).
    pub fn solve_substituted(&self, prog: &crate::solver::Program) -> crate::solver::Solution {
        prog.solve_substituted(&self.solver_settings(), &self.memo)
    }

    pub fn new(problem: &Problem) -> Self {
        let ws = problem.workspace;
        let within = |r: Region2| Region2 {
            x: clip(r.x, ws.width / 2.0),
            y: clip(r.y, ws.height / 2.0),
        };
        let (vertices, centre, radius, rotation_deg) = match &problem.targets {
            Targets::Pattern(p) => {
                let v = p.shape.vertices(Point::zeros(), 1.0, 0.0);
                (v, p.centre, p.radius, p.rotation_deg)
            }
            Targets::Points(points) => {
                let fixed = Interval::fixed;
                match problem.final_place {
                    Some(_) => {
                        let mean = points.iter().sum::<Point>() / points.len() as f64;
                        let offsets = points.iter().map(|p| p - mean).collect();
                        (offsets, Region2::fixed(mean), fixed(1.0), fixed(0.0))
                    }
                    None => (
                        points.clone(),
                        Region2::fixed(Point::zeros()),
                        fixed(1.0),
                        fixed(0.0),
                    ),
                }
            }
        };
        let (centre, formation_centre) = match problem.final_place {
            Some(f) => {
                let formation =
                    matches!(problem.targets, Targets::Pattern(_)).then(|| within(centre));
                (Region2::fixed(f), formation)
            }
            // Explicit points are fixed where they are.
            None if matches!(problem.targets, Targets::Points(_)) => (centre, None),
            None => (within(centre), None),
        };
        Instance {
            name: problem.name.clone(),
            slots: problem.slots.clone(),
            kinds: problem.inventory.clone(),
            vertices,
            centre,
            formation_centre,
            radius,
            rotation_deg,
            assignment_free: problem.assignment == Assignment::Free,
            start_region: problem.start_region,
            workspace: ws,
            limits: problem.limits,
            heading_deg: problem.heading_deg,
            obstacles: problem.obstacles.clone(),
            tumble_room: 0.0,
            prove_turns: true,
            extra_split_tumbles: 0,
            deadline: None,
            memo: Default::default(),
            presolve: problem.slots.len() > PRESOLVE_ABOVE,
        }
    }

    pub fn n(&self) -> usize {
        self.slots.len()
    }

    /// Whether every slot's start is given.
    pub fn starts_given(&self) -> bool {
        self.slots.iter().all(|s| s.start.is_some())
    }

    /// Whether the pattern's scale and rotation are both fixed.
    pub fn pose_fixed(&self) -> bool {
        self.radius.is_fixed() && self.rotation_deg.is_fixed()
    }

    /// The pose (`c`, `m`) with every fixed value replaced by the file's own number, so that
    /// targets of a fixed pose are the file's targets, not a solver's approximation of them.
    pub fn snap(&self, c: Point, m: Point) -> (Point, Point) {
        let pick = |range: Interval, v: f64| if range.is_fixed() { range.min } else { v };
        let c = Point::new(pick(self.centre.x, c.x), pick(self.centre.y, c.y));
        let m = if self.pose_fixed() {
            Self::pose(self.radius.min, self.rotation_deg.min)
        } else {
            m
        };
        (c, m)
    }

    /// Final target of vertex `k` for pose (`c`, `m`).
    pub fn target(&self, k: usize, c: Point, m: Point) -> Point {
        let v = self.vertices[k];
        c + similar(m, v)
    }

    /// The pose vector `m` of a scale and rotation.
    pub fn pose(radius: f64, rotation_deg: f64) -> Point {
        radius * heading_vector(rotation_deg)
    }

    /// Smallest distance between two vertices of the unit pattern.
    pub fn min_vertex_spacing(&self) -> f64 {
        let v = &self.vertices;
        let mut best = f64::INFINITY;
        for i in 0..v.len() {
            for j in i + 1..v.len() {
                best = best.min((v[i] - v[j]).norm());
            }
        }
        best
    }

    /// Distance a unit robot's centre strays from the chord of a pivot walk at the largest
    /// sweep ([`zigzag`]).
    pub fn zigzag(&self) -> f64 {
        zigzag(self.limits.sweep_max_deg)
    }

    /// Pivot steps per unit of pivot displacement at the largest sweep.
    pub fn pivot_cost(&self) -> f64 {
        1.0 / (self.limits.sweep_max_deg / 2.0).to_radians().sin()
    }

    /// Largest |x| and |y| of a robot's centre at rest in `workspace`: at least half its
    /// narrower side from every wall.
    pub fn rest_limit(workspace: Workspace, robot: &Robot) -> Point {
        let half = 0.5 * robot.footprint.width.min(robot.footprint.length);
        Point::new(workspace.width / 2.0 - half, workspace.height / 2.0 - half)
    }

    /// Half the footprint's diagonal: how far a robot reaches from its centre at any heading.
    pub fn reach(robot: &Robot) -> f64 {
        0.5 * robot.footprint.length.hypot(robot.footprint.width)
    }

    /// How far a robot's footprint reaches from its centre's line, toward the side it walks
    /// away from, in a pivot step from rest: the part beyond the pivot (half the length less
    /// half the pivot separation) swings about the pivot, within the distance of its far corner.
    pub fn pivot_step_room(robot: &Robot) -> f64 {
        let beyond = (0.5 * (robot.footprint.length - robot.primary_separation())).max(0.0);
        beyond.hypot(0.5 * robot.footprint.width)
    }

    /// Room a robot's centre keeps from the walls: its reach, plus how far a pivot walk's
    /// zigzag strays from its chord.
    pub fn margin(&self, robot: &Robot) -> f64 {
        Self::reach(robot) + robot.primary_separation() * self.zigzag()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::rotate;
    use crate::robot::Design;

    #[test]
    fn a_pivot_step_from_rest_dips_no_farther_than_its_room_and_that_far() {
        // Heading 0, P(S, +theta): the body turns about its south pivot, s / 2 behind the
        // centre; its part behind the pivot swings toward -y.
        for s in [3.0, 5.0, 7.0, 9.0] {
            let robot = Design::Secondary.robot("r", s);
            let room = Instance::pivot_step_room(&robot);
            let (l, w) = (robot.footprint.length, robot.footprint.width);
            let pivot = Point::new(-s / 2.0, 0.0);
            let corners = [(-l, -w), (-l, w), (l, -w), (l, w)].map(|(x, y)| Point::new(x, y) / 2.0);
            let mut lowest = f64::INFINITY;
            for k in 0..=900 {
                let theta = k as f64 * 0.1;
                for c in corners {
                    lowest = lowest.min((pivot + rotate(c - pivot, theta)).y);
                }
            }
            assert!(
                -lowest <= room + 1e-12,
                "s = {s}: dips {} > {room}",
                -lowest
            );
            assert!(-lowest >= room - 1e-3, "s = {s}: dips {} < {room}", -lowest);
            assert!(room < Instance::reach(&robot));
        }
    }
}
