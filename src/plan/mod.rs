//! Planning: problem -> instance -> discrete and continuous choices -> whole steps. Planners
//! differ only in how they make the discrete choices; they share the continuous solve, the
//! paths and the step synthesis. Verification and reports are the [`crate::pipeline`]'s.

pub mod bound;
pub mod choices;
pub mod compact;
pub mod continuous;
pub(crate) mod detour;
pub mod enumeration;
pub mod exact;
pub mod instance;
pub mod leader;
pub mod maneuver;
pub mod pass;
pub mod path;
pub mod pose;
pub mod regions;
pub mod relaxed;
pub mod settings;
pub mod steps;
pub mod synthesis;
pub(crate) mod turn_free;

use crate::geometry::Point;
use crate::motion::Schedule;
use crate::problem::EXACT_TOLERANCE_MM;
use crate::robot::Robot;
use crate::sim::SwarmState;
use choices::Choice;
use continuous::Continuous;
use instance::Instance;
pub use pass::Pass;

/// What a planner hands on: its discrete choice, the continuous solution, and what it knows
/// about optimality.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub choice: Choice,
    pub continuous: Continuous,
    /// A lower bound on the primitives (pivot steps, tumbles and turns) of any plan at least as
    /// accurate as this one, over all discrete choices ([`bound`]), when the planner has one.
    pub step_bound: Option<usize>,
    /// A lower bound on the squared pattern error (mm^2) of any plan over all discrete
    /// choices, when the planner has one (zero when the targets are exactly reachable).
    pub error_bound: Option<f64>,
    /// Whether the search covered every discrete choice with convex solves, so that its least
    /// error is the least of all choices.
    pub exhaustive: bool,
    /// Notes for the report (budget cut, baseline shortfalls).
    pub notes: Vec<String>,
    /// Runners-up by the continuous model, also turned into whole steps; the best verified
    /// plan of all is reported.
    pub alternatives: Vec<(Choice, Continuous)>,
    /// Why the search ended.
    pub stop: Stop,
    /// The planner's passes that made the choice, in [`Pass`] order.
    pub passes: Vec<Pass>,
}

/// Why a planner's search ended (as argmin's termination reasons).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stop {
    /// It ran to its end.
    #[default]
    Complete,
    /// The budget (the instance's deadline) was spent: the best found so far is returned.
    Budget,
    /// The enumeration reached its cap on discrete choices.
    ChoiceLimit,
}

/// Why a planner returned nothing.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanError {
    /// No plan exists (for this planner's model), with the reason.
    Infeasible(String),
    /// The planner gave up (solver trouble, budget).
    Failed(String),
    /// The problem is larger than this planner takes (the reason gives its size and limit).
    TooLarge(String),
    /// The step synthesis found no split of a leg that keeps the robots inside and apart
    /// (reported as failed; the pipeline first plans again with room for the splits).
    Strayed(String),
}

impl From<continuous::ContinuousFailure> for PlanError {
    fn from(e: continuous::ContinuousFailure) -> Self {
        match e {
            continuous::ContinuousFailure::Infeasible(why) => PlanError::Infeasible(why),
            continuous::ContinuousFailure::Unproven(why) => PlanError::Failed(why),
        }
    }
}

/// A planner: makes the discrete choices and solves the continuous part.
pub trait Planner: Sync {
    fn name(&self) -> &'static str;
    fn plan(&self, inst: &Instance) -> Result<Candidate, PlanError>;

    /// Why this planner refuses `inst` before any planning (its size), if it does.
    fn refuses(&self, _inst: &Instance) -> Option<PlanError> {
        None
    }

    /// Why this planner does not take `problem`, if it does not: it is then not run, and the
    /// report says `not applicable`.
    fn not_applicable(&self, _problem: &crate::problem::Problem) -> Option<String> {
        None
    }

    /// How many of the best verified whole-step plans (the choice and its runners-up) the
    /// pipeline tries to shorten before it picks one, for a swarm of `n` robots; default 1,
    /// the best.
    fn shortened(&self, _n: usize) -> usize {
        1
    }

    /// Up to how many robots the pipeline always also tries variants of the planner's
    /// continuous solutions made for whole steps ([`continuous::whole_step_variants`]; larger
    /// swarms when none of the planner's own plans verifies), and whether it tries both ways
    /// of splitting a leg: for planners whose solutions come from the continuous model.
    /// Default `None`: neither.
    fn whole_step_variants(&self) -> Option<usize> {
        None
    }

    /// Whether this planner spends time for the last step: its step bounds try to prove that
    /// a plan must turn (one step more, at a cost that can exceed the plan's), and the
    /// pipeline makes its options in whole steps the older way too where the core already
    /// has a plan within a step of the core's bound. Default `true`.
    fn thorough(&self) -> bool {
        true
    }

    /// Whether problems with obstacles are planned around this planner by the maneuver
    /// machinery ([`maneuver::plan_around`]: its discrete choices made without them, then
    /// chains of free regions); the pipeline wraps it. Default `false`: the planner takes
    /// obstacles itself or is not applicable to them.
    fn plans_around_obstacles(&self) -> bool {
        false
    }

    /// The planner whose plan this one returns on `problem`, when it returns that planner's
    /// by construction (and has the same whole-step settings): a batch running both plans
    /// once and reports the plan under both names. Default `None`.
    fn same_plan_as(&self, _problem: &crate::problem::Problem) -> Option<&'static str> {
        None
    }
}

/// Whether `planner`, which plans obstacle problems with a maneuver planner around itself
/// ([`Planner::plans_around_obstacles`]), returns the default maneuver planner's plan on
/// `problem` by construction: with obstacles and no discrete choice left (given separations, fixed
/// assignment) a maneuver planner never consults its inner planner, and the pipeline's
/// settings of the two (shortened plans, whole-step variants) agree for this swarm. The
/// swarm's size when it does.
pub(crate) fn plans_as_maneuver(
    planner: &dyn Planner,
    problem: &crate::problem::Problem,
) -> Option<usize> {
    if problem.obstacles.is_empty() {
        return None;
    }
    let inst = Instance::new(problem);
    if !choices::open_slots(&inst).is_empty() || choices::assignment_is_free(&inst) {
        return None;
    }
    let (maneuver, n) = (maneuver::Maneuver::default(), inst.n());
    let small = |p: &dyn Planner| p.whole_step_variants().map(|k| n <= k);
    (planner.shortened(n) == maneuver.shortened(n) && small(planner) == small(&maneuver))
        .then_some(n)
}

/// Most robot-steps (robots x primitives) of a plan that is verified and exported; larger plans
/// are reported `too large` (their trajectory alone would not fit in memory).
pub const MAX_PLAN_ROBOT_STEPS: usize = 10_000_000;

/// The planners by name.
pub const PLANNERS: [&str; 4] = ["leader", "relaxed", "exact", "maneuver"];

/// A planner by name.
pub fn planner(name: &str) -> Option<Box<dyn Planner>> {
    match name {
        "leader" => Some(Box::new(leader::Leader)),
        "relaxed" => Some(Box::new(relaxed::Relaxed::default())),
        "exact" => Some(Box::new(exact::Exact::default())),
        "maneuver" => Some(Box::new(maneuver::Maneuver::default())),
        _ => None,
    }
}

/// A plan: robots (with their chosen separations), starts, targets and the schedule.
#[derive(Debug, Clone)]
pub struct Plan {
    pub robots: Vec<Robot>,
    pub starts: Vec<Point>,
    pub targets: Vec<Point>,
    pub heading_deg: f64,
    pub schedule: Schedule,
    /// Unit displacements the schedule realises.
    pub a: Point,
    pub b: Point,
    /// Waypoints of the pivot walk in A space (the origin excluded).
    pub a_waypoints: Vec<Point>,
}

impl Plan {
    pub fn start_state(&self) -> SwarmState {
        SwarmState {
            positions: self.starts.clone(),
            heading_deg: self.heading_deg,
        }
    }

    /// Length of the path in (A, B) space: the A waypoints' polyline plus |B|.
    pub fn unit_path_length(&self) -> f64 {
        let mut prev = Point::zeros();
        let mut len = 0.0;
        for &w in &self.a_waypoints {
            len += (w - prev).norm();
            prev = w;
        }
        len + self.b.norm()
    }
}

/// A leg that moves no robot farther than this (mm) is solver noise: a tenth of the exactness
/// tolerance.
const NOISE_MM: f64 = EXACT_TOLERANCE_MM / 10.0;
/// Walk legs shorter than this (unit robot, mm) are folded into the longest walk leg.
pub(crate) const WALK_FOLD_UNITS: f64 = 0.02;
/// Tumble legs shorter than this (unit tumbles) are folded into the longest tumble leg.
const TUMBLE_FOLD_UNITS: f64 = 0.05;

/// The reason of planners that plan without obstacles, for a problem that has some.
pub(crate) fn ignores_obstacles(problem: &crate::problem::Problem) -> Option<String> {
    (!problem.obstacles.is_empty()).then(|| {
        format!(
            "this planner plans without obstacles and the problem has {} (the maneuver planner plans around them)",
            problem.obstacles.len()
        )
    })
}

/// Turn a candidate into whole steps, leg by leg: pivot walks around the forbidden discs of
/// robot pairs, tumbles split over at most two headings.
pub fn build_plan(
    inst: &Instance,
    cand: &Candidate,
    split: synthesis::SplitOrder,
) -> Result<Plan, PlanError> {
    let robots = &cand.choice.robots;
    let cont = &cand.continuous;
    let seps: Vec<f64> = robots.iter().map(|r| r.primary_separation()).collect();
    let tumbles: Vec<f64> = robots.iter().map(|r| r.tumble_length).collect();
    let margins: Vec<f64> = robots.iter().map(|r| inst.margin(r)).collect();
    let mut builder = synthesis::Builder::new(inst, &seps, &tumbles, &cont.starts, margins.clone());
    builder.split = split;
    // Legs far shorter than a step are solver noise or not worth their turns (a split tumble of
    // almost nothing is a round trip of two whole tumbles): fold each into the longest leg of
    // its kind. Walk legs under 0.02 and tumble legs under 0.05 unit robots are folded; a net
    // leg that moves no robot by NOISE_MM is dropped.
    let mut legs = cont.legs.clone();
    for walk in [true, false] {
        let small = if walk {
            WALK_FOLD_UNITS
        } else {
            TUMBLE_FOLD_UNITS
        };
        let longest = (0..legs.len())
            .filter(|&k| legs[k].walk == walk)
            .max_by(|&a, &b| legs[a].d.norm().total_cmp(&legs[b].d.norm()));
        let real: Vec<usize> = longest
            .filter(|&k| legs[k].d.norm() >= small)
            .into_iter()
            .collect();
        // Without a real leg of this kind, the small ones meet in the first of them.
        let into = real
            .first()
            .copied()
            .or_else(|| (0..legs.len()).find(|&k| legs[k].walk == walk));
        for k in 0..legs.len() {
            if legs[k].walk == walk && legs[k].d.norm() < small && Some(k) != into {
                if let Some(into) = into {
                    let d = legs[k].d;
                    legs[into].d += d;
                    legs[k].d = Point::zeros();
                }
            }
        }
        // What is left of solver noise moves no robot measurably: drop it.
        let scale = if walk { &seps } else { &tumbles }
            .iter()
            .fold(0.0, |a: f64, &b| a.max(b));
        if let Some(k) = into.filter(|&k| legs[k].d.norm() < small) {
            if legs[k].d.norm() * scale < NOISE_MM {
                legs[k].d = Point::zeros();
            }
        }
    }
    let (mut a_target, mut b_target) = (Point::zeros(), Point::zeros());
    let mut a_waypoints = Vec::new();
    for (k, leg) in legs.iter().enumerate() {
        if leg.d.norm() == 0.0 {
            continue;
        }
        builder.region = cand.choice.leg_regions.as_ref().map(|r| {
            robots
                .iter()
                .zip(&margins)
                .map(|(robot, &m)| r[k].centre_box(robot.footprint, m))
                .collect()
        });
        if leg.walk {
            a_target += leg.d;
            let origin = builder.a;
            let ways = walk_waypoints(inst, &builder, (&seps, &tumbles), &cont.starts, a_target)?;
            for &w in &ways {
                builder.pivot_leg(origin + w - builder.a, false)?;
                a_waypoints.push(origin + w);
            }
        } else {
            b_target += leg.d;
            let carry = legs[k + 1..].iter().any(|l| !l.walk && l.d.norm() > 0.0);
            // Robots of unequal tumble lengths move relative to each other while tumbling: go
            // around their discs in B space as walks do in A space.
            let here: Vec<Point> = (0..robots.len())
                .map(|i| cont.starts[i] + seps[i] * builder.a + tumbles[i] * builder.b)
                .collect();
            let discs = path::discs(&tumbles, &here, inst.limits.min_distance_mm, 0.05);
            let origin = builder.b;
            let a = builder.a;
            let open = builder.region.is_none();
            let inside = |w: Point| !open || builder.inside(a, origin + w);
            let ways = path::waypoints(b_target - origin, &discs, inside)
                .unwrap_or_else(|| vec![b_target - origin]);
            for (j, &w) in ways.iter().enumerate() {
                let last = j + 1 == ways.len();
                builder.tumble_leg(origin + w - builder.b, false, carry || !last)?;
            }
        }
    }
    Ok(Plan {
        robots: robots.clone(),
        starts: cont.starts.clone(),
        targets: cont.targets.clone(),
        heading_deg: inst.heading_deg,
        schedule: builder.schedule,
        a: builder.a,
        b: builder.b,
        a_waypoints,
    })
}

/// Waypoints (relative to the builder's A, `a_target` last) of a pivot walk to `a_target` that keep
/// every pair of robots apart (around their forbidden discs) and, in the open workspace, every
/// robot inside it at each corner, as the continuous model keeps its stations (a leg's region
/// understates the free space: there verification judges, as for splits). A detour with no
/// room in the workspace is [`PlanError::Strayed`], so the pipeline re-plans with room.
fn walk_waypoints(
    inst: &Instance,
    builder: &synthesis::Builder,
    (seps, tumbles): (&[f64], &[f64]),
    starts: &[Point],
    a_target: Point,
) -> Result<Vec<Point>, PlanError> {
    let (origin, b) = (builder.a, builder.b);
    let here: Vec<Point> = (0..seps.len())
        .map(|i| starts[i] + seps[i] * origin + tumbles[i] * b)
        .collect();
    let discs = path::discs(
        seps,
        &here,
        inst.limits.min_distance_mm,
        inst.zigzag() + 1e-6,
    );
    let open = builder.region.is_none();
    let inside = |w: Point| !open || builder.inside(origin + w, b);
    let goal = a_target - origin;
    match path::waypoints(goal, &discs, inside) {
        Some(ways) => Ok(ways),
        None if path::waypoints(goal, &discs, |_| true).is_some() => Err(PlanError::Strayed(
            "no pivot walk around the robots' forbidden discs keeps every robot inside the workspace".to_string(),
        )),
        None => Err(PlanError::Failed(
            "no pivot walk keeps the minimum distance between robots (a station lies too close)"
                .to_string(),
        )),
    }
}

/// Reasons a problem has no plan whatever the planner: checked before planning.
pub fn precheck(inst: &Instance) -> Option<String> {
    let r_min = pose::min_radius(inst);
    if r_min > inst.radius.max * (1.0 + 1e-12) {
        let spacing = inst.min_vertex_spacing() * inst.radius.max;
        return Some(format!(
            "the pattern's vertices are {spacing:.3} mm apart at its largest radius ({} mm), closer than the minimum distance {} mm",
            inst.radius.max, inst.limits.min_distance_mm
        ));
    }
    if let Some(why) = starts_too_close(inst) {
        return Some(why);
    }
    if let Some(crate::problem::StartRegion::Rectangle { min, max }) = inst.start_region {
        let designed = inst.slots.iter().filter(|s| s.start.is_none()).count();
        let r = inst.limits.min_distance_mm;
        // Disjoint discs of radius r/2 about the starts lie in the region grown by r/2, so
        // their total area is at most that region's: A + P r/2 + pi r^2 / 4.
        let (w, h, rho) = (max.x - min.x, max.y - min.y, r / 2.0);
        let grown = w * h + 2.0 * (w + h) * rho + std::f64::consts::PI * rho * rho;
        let capacity = grown / (std::f64::consts::PI * rho * rho);
        if r > 0.0 && (designed as f64) > capacity.floor().max(1.0) {
            return Some(format!(
                "{designed} robots cannot start {r} mm apart inside the {:.1} x {:.1} mm start region (at most {} fit)",
                max.x - min.x,
                max.y - min.y,
                capacity.floor()
            ));
        }
    }
    None
}

/// Two given starts closer than the minimum distance: every plan breaks it at its first
/// station.
fn starts_too_close(inst: &Instance) -> Option<String> {
    let r = inst.limits.min_distance_mm;
    let mut given: Vec<(&str, Point)> = inst
        .slots
        .iter()
        .filter_map(|s| s.start.map(|p| (s.name.as_str(), p)))
        .collect();
    // Sorted by x, a pair closer than r is less than r apart in x.
    given.sort_by(|a, b| a.1.x.total_cmp(&b.1.x));
    for (k, &(name, p)) in given.iter().enumerate() {
        for &(other, q) in given[k + 1..].iter().take_while(|(_, q)| q.x - p.x < r) {
            let d = (q - p).norm();
            if d < r * (1.0 - 1e-12) {
                return Some(format!(
                    "robots {name} and {other} start {d:.3} mm apart, closer than the minimum distance {r} mm"
                ));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two robots of separations 3 and 9 mm, 9 mm apart at least, in a workspace `height_mm`
    /// tall, starting 20 mm apart along x at height `y`.
    fn detour(height_mm: f64, y: f64) -> Result<Vec<Point>, PlanError> {
        let toml = format!(
            r#"
format = 1
[workspace]
width_mm = 120
height_mm = {height_mm}
[limits]
min_distance_mm = 9
[swarm]
design = "secondary"
[[swarm.robot]]
name = "small"
pivot_separation_mm = 3
start_mm = [0, {y}]
[[swarm.robot]]
name = "large"
pivot_separation_mm = 9
start_mm = [20, {y}]
[targets]
points_mm = [[-20, {y}], [-40, {y}]]
"#
        );
        let problem = crate::input::parse_problem(std::path::Path::new("detour.toml"), &toml)
            .expect("a valid problem");
        let inst = Instance::new(&problem);
        let (seps, tumbles) = ([3.0, 9.0], [10.0, 10.0]);
        let starts = [Point::new(0.0, y), Point::new(20.0, y)];
        let margins: Vec<f64> = (problem.slots.iter())
            .map(|s| inst.margin(s.robot.as_ref().expect("a robot of its own")))
            .collect();
        let builder = synthesis::Builder::new(&inst, &seps, &tumbles, &starts, margins);
        // A = (-20/3, 0) takes both robots to their targets; the straight walk passes the
        // pair's disc (centre (-10/3, 0), radius 1.5 plus the zigzag), so it goes around it.
        walk_waypoints(
            &inst,
            &builder,
            (&seps, &tumbles),
            &starts,
            Point::new(-20.0 / 3.0, 0.0),
        )
    }

    #[test]
    fn a_walk_goes_around_a_pair_on_the_side_that_keeps_both_inside() {
        // Near the top wall the detour above would take the large robot about 14 mm up, out.
        let ways = detour(120.0, 50.0).expect("a detour below");
        assert!(ways.len() >= 2, "{ways:?}");
        let (corners, goal) = ways.split_at(ways.len() - 1);
        assert!(corners.iter().all(|w| w.y < 0.0), "{ways:?}");
        assert!((goal[0] - Point::new(-20.0 / 3.0, 0.0)).norm() < 1e-12);
        // Near the bottom wall it goes above (so neither side is merely the search's habit).
        let ways = detour(120.0, -50.0).expect("a detour above");
        assert!(ways[..ways.len() - 1].iter().all(|w| w.y > 0.0), "{ways:?}");
        // In the middle of the workspace either side serves.
        assert!(detour(120.0, 0.0).is_ok());
    }

    #[test]
    fn a_walk_with_no_room_to_go_around_is_refused_as_strayed() {
        // 24 mm tall: neither side has the room, so the pipeline is told to re-plan with it.
        match detour(24.0, 0.0) {
            Err(PlanError::Strayed(why)) => assert!(why.contains("inside the workspace"), "{why}"),
            other => panic!("expected a refusal, got {other:?}"),
        }
    }
}
