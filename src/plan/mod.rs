//! Planning: problem -> instance -> discrete and continuous choices -> whole steps -> verified
//! plan. Planners differ only in how they make the discrete choices; they share the
//! continuous solve, the paths, the step synthesis and the verification.

pub mod choices;
pub mod continuous;
pub mod exact;
pub mod instance;
pub mod leader;
pub mod maneuver;
pub mod path;
pub mod regions;
pub mod relaxed;
pub mod synthesis;

use crate::field;
use crate::geometry::Point;
use crate::motion::Schedule;
use crate::problem::Problem;
use crate::robot::Robot;
use crate::sim::{SwarmState, Trajectory};
use crate::verify::{self, Requirements, Verification, EXACT_TOLERANCE_MM};
use continuous::{Choice, Continuous};
use instance::Instance;
use std::time::Instant;

/// What a planner hands on: its discrete choice, the continuous solution, and what it knows
/// about optimality.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub choice: Choice,
    pub continuous: Continuous,
    /// A lower bound on the objective over all discrete choices, in the objective's unit
    /// (steps for exact plans, squared error for approximate ones), when the planner has one.
    pub lower_bound: Option<f64>,
    /// Whether the candidate is optimal over all discrete choices (up to step rounding).
    pub optimal: bool,
    /// Notes for the report (budget cut, baseline shortfalls).
    pub notes: Vec<String>,
    /// Runners-up by the continuous model, also turned into whole steps; the best verified
    /// plan of all is reported.
    pub alternatives: Vec<(Choice, Continuous)>,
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
}

impl From<continuous::ContinuousFailure> for PlanError {
    fn from(e: continuous::ContinuousFailure) -> Self {
        match e {
            continuous::ContinuousFailure::Infeasible(why) => PlanError::Infeasible(why),
            continuous::ContinuousFailure::Solver(why) => PlanError::Failed(why),
        }
    }
}

/// A planner: makes the discrete choices and solves the continuous part.
pub trait Planner: Sync {
    fn name(&self) -> &'static str;
    fn plan(&self, inst: &Instance) -> Result<Candidate, PlanError>;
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

/// How planning ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Verified, every robot within 1e-6 mm of its target.
    Solved,
    /// Verified, with the least pattern error found (reported).
    Approximate,
    /// No plan: the reason says why.
    Infeasible,
    /// A plan was made but its simulation broke a limit.
    FailedVerification,
    /// The planner gave up.
    Failed,
    /// The problem (or its plan) is larger than the planner or the pipeline takes.
    TooLarge,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Solved => "solved",
            Status::Approximate => "approximate",
            Status::Infeasible => "infeasible",
            Status::FailedVerification => "failed verification",
            Status::Failed => "failed",
            Status::TooLarge => "too large",
        }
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

/// Everything known about one problem solved by one planner.
#[derive(Debug, Clone)]
pub struct Report {
    pub problem: String,
    pub planner: String,
    pub status: Status,
    pub reason: Option<String>,
    pub plan: Option<Plan>,
    pub verification: Option<Verification>,
    pub trajectory: Option<Trajectory>,
    /// The coil field and currents that drive the plan (sampled at 100 Hz).
    pub field: Option<(Vec<field::FieldSample>, Vec<field::CurrentSample>)>,
    /// Duration (s) for solved plans; RMS pattern error (mm) for approximate ones.
    pub objective: Option<f64>,
    /// A lower bound on the objective, where the planner proves one.
    pub lower_bound: Option<f64>,
    /// (objective - lower_bound) / objective.
    pub gap: Option<f64>,
    pub optimal: bool,
    pub notes: Vec<String>,
    /// Planning time (discrete and continuous choices, paths, steps), ms.
    pub solve_ms: f64,
}

impl Report {
    fn without_plan(
        problem: &str,
        planner: &str,
        status: Status,
        reason: String,
        solve_ms: f64,
    ) -> Report {
        Report {
            problem: problem.to_string(),
            planner: planner.to_string(),
            status,
            reason: Some(reason),
            plan: None,
            verification: None,
            trajectory: None,
            field: None,
            objective: None,
            lower_bound: None,
            gap: None,
            optimal: false,
            notes: Vec::new(),
            solve_ms,
        }
    }

    /// The report of a planner (or of the step synthesis) that made no plan.
    fn failed(problem: &str, planner: &str, e: PlanError, solve_ms: f64) -> Report {
        let (status, why) = match e {
            PlanError::Infeasible(why) => (Status::Infeasible, why),
            PlanError::Failed(why) => (Status::Failed, why),
            PlanError::TooLarge(why) => (Status::TooLarge, why),
        };
        Report::without_plan(problem, planner, status, why, solve_ms)
    }

    /// (pivot steps, tumbles, turns).
    pub fn counts(&self) -> (usize, usize, usize) {
        self.plan
            .as_ref()
            .map_or((0, 0, 0), |p| p.schedule.counts())
    }

    pub fn steps(&self) -> usize {
        self.plan.as_ref().map_or(0, |p| p.schedule.len())
    }

    pub fn duration_s(&self) -> f64 {
        self.plan.as_ref().map_or(0.0, |p| p.schedule.duration_s())
    }
}

/// A leg that moves no robot farther than this (mm) is solver noise: a tenth of the exactness
/// tolerance.
const NOISE_MM: f64 = EXACT_TOLERANCE_MM / 10.0;

/// Turn a candidate into whole steps, leg by leg: pivot walks around the forbidden discs of
/// robot pairs, tumbles split over at most two headings.
pub fn build_plan(inst: &Instance, cand: &Candidate) -> Result<Plan, PlanError> {
    let robots = &cand.choice.robots;
    let cont = &cand.continuous;
    let seps: Vec<f64> = robots.iter().map(|r| r.primary_separation()).collect();
    let tumbles: Vec<f64> = robots.iter().map(|r| r.tumble_length).collect();
    let margins: Vec<f64> = robots
        .iter()
        .map(|r| Instance::reach(r) + r.primary_separation() * inst.zigzag())
        .collect();
    let mut builder = synthesis::Builder::new(inst, &seps, &tumbles, &cont.starts, margins);
    // Legs far shorter than a step are solver noise or not worth their turns (a split tumble of
    // almost nothing is a round trip of two whole tumbles): fold each into the longest leg of
    // its kind. Walk legs under 0.02 and tumble legs under 0.05 unit robots are folded; a net
    // leg that moves no robot by NOISE_MM is dropped.
    let mut legs = cont.legs.clone();
    for walk in [true, false] {
        let small = if walk { 0.02 } else { 0.05 };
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
        builder.region = cand.choice.leg_boxes.as_ref().map(|b| b[k]);
        if leg.walk {
            a_target += leg.d;
            // Waypoints from here, relative to the robots' current places.
            let here: Vec<Point> = (0..robots.len())
                .map(|i| cont.starts[i] + seps[i] * builder.a + tumbles[i] * builder.b)
                .collect();
            let discs = path::discs(
                &seps,
                &here,
                inst.limits.min_distance_mm,
                inst.zigzag() + 1e-6,
            );
            let origin = builder.a;
            let ways = path::waypoints(a_target - origin, &discs).ok_or_else(|| {
                PlanError::Failed("no pivot walk keeps the minimum distance between robots (a station lies too close)".to_string())
            })?;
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
            let ways = path::waypoints(b_target - origin, &discs)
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

/// Reasons a problem has no plan whatever the planner: checked before planning.
pub fn precheck(inst: &Instance) -> Option<String> {
    let r_min = continuous::min_radius(inst);
    if r_min > inst.radius.max * (1.0 + 1e-12) {
        let spacing = inst.min_vertex_spacing() * inst.radius.max;
        return Some(format!(
            "the pattern's vertices are {spacing:.3} mm apart at its largest radius ({} mm), closer than the minimum distance {} mm",
            inst.radius.max, inst.limits.min_distance_mm
        ));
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

/// Plan `problem` with `planner`, then verify by simulation.
pub fn solve(problem: &Problem, planner: &dyn Planner) -> Report {
    let first = solve_with_room(problem, planner, 0.0);
    // Repair: a plan whose split tumbles strayed out of the workspace is planned again with
    // room for them at every tumble leg.
    let strayed = first.status == Status::FailedVerification
        && first.verification.as_ref().is_some_and(|v| {
            v.broke(verify::ViolationKind::Workspace) || v.broke(verify::ViolationKind::Obstacle)
        });
    if !strayed {
        return first;
    }
    let mut second = solve_with_room(problem, planner, 0.5);
    second.solve_ms += first.solve_ms;
    if matches!(second.status, Status::Solved | Status::Approximate) {
        second.notes.push(
            "re-planned with room for split tumbles after the first plan left the workspace".into(),
        );
        second
    } else {
        first
    }
}

fn solve_with_room(problem: &Problem, planner: &dyn Planner, tumble_room: f64) -> Report {
    let clock = Instant::now();
    let mut inst = Instance::new(problem);
    inst.tumble_room = tumble_room;
    let name = planner.name();
    let ms = |c: &Instant| c.elapsed().as_secs_f64() * 1e3;
    if let Some(why) = precheck(&inst) {
        return Report::without_plan(&problem.name, name, Status::Infeasible, why, ms(&clock));
    }
    let cand = match planner.plan(&inst) {
        Ok(c) => c,
        Err(e) => return Report::failed(&problem.name, name, e, ms(&clock)),
    };
    // The planner's choice and its runners-up: each in whole steps and verified; the best
    // verified plan wins (step rounding and turns can reorder them).
    let mut options = vec![cand.clone()];
    for (choice, continuous) in cand.alternatives.iter().cloned() {
        options.push(Candidate {
            choice,
            continuous,
            optimal: false,
            alternatives: Vec::new(),
            ..cand.clone()
        });
    }
    let rank = |r: &Report| match r.status {
        Status::Solved => 0,
        Status::Approximate => 1,
        Status::FailedVerification => 2,
        _ => 3,
    };
    let mut best: Option<(usize, Report)> = None;
    for (k, option) in options.iter().enumerate() {
        let r = whole_steps(problem, &inst, name, option, ms(&clock));
        let wins = best.as_ref().is_none_or(|(_, b)| {
            (rank(&r), r.objective.unwrap_or(f64::INFINITY))
                < (rank(b), b.objective.unwrap_or(f64::INFINITY) - 1e-9)
        });
        if wins {
            best = Some((k, r));
        }
    }
    let (k, mut report) = best.expect("the planner's own choice");
    if k > 0 {
        report.notes.push(format!(
            "runner-up {k} of {} in the continuous model made the best whole-step plan",
            options.len() - 1
        ));
    }
    report.solve_ms = ms(&clock);
    report
}

/// Whole steps, verification and report for one candidate.
fn whole_steps(
    problem: &Problem,
    inst: &Instance,
    name: &str,
    cand: &Candidate,
    solve_ms: f64,
) -> Report {
    let plan = match build_plan(inst, cand) {
        Ok(p) => p,
        Err(e) => return Report::failed(&problem.name, name, e, solve_ms),
    };
    let robot_steps = plan.robots.len().saturating_mul(plan.schedule.len());
    if robot_steps > MAX_PLAN_ROBOT_STEPS {
        return Report::without_plan(
            &problem.name,
            name,
            Status::TooLarge,
            format!(
                "the plan has {} steps for {} robots ({robot_steps} robot-steps), more than the {MAX_PLAN_ROBOT_STEPS} verified and exported",
                plan.schedule.len(),
                plan.robots.len()
            ),
            solve_ms,
        );
    }
    let planned_error = cand
        .continuous
        .errors
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max);
    let exact = cand.continuous.error_sq == 0.0;
    let req = Requirements {
        workspace: problem.workspace,
        obstacles: &problem.obstacles,
        limits: problem.limits,
        start_region: problem
            .start_region
            .map(|r| (r, problem.slots.iter().map(|s| s.start.is_none()).collect())),
        error_tolerance_mm: if exact {
            EXACT_TOLERANCE_MM
        } else {
            planned_error + EXACT_TOLERANCE_MM
        },
    };
    let (verification, trajectory) = match verify::verify(
        &plan.robots,
        &plan.start_state(),
        &plan.targets,
        &plan.schedule,
        &req,
    ) {
        Ok(v) => v,
        Err(e) => {
            return Report::without_plan(
                &problem.name,
                name,
                Status::Failed,
                format!("simulation: {e}"),
                solve_ms,
            )
        }
    };
    // The field that drives the plan, within the coils' current limit.
    let settings = field::FieldSettings::from_limits(&problem.limits);
    let coil = field::coil_schedule(&plan.schedule, plan.heading_deg, &settings, &problem.coils);
    let (status, reason) = if !verification.passed() {
        (Status::FailedVerification, Some(verification.describe()))
    } else if let Err(e) = &coil {
        (Status::FailedVerification, Some(format!("coils: {e}")))
    } else if exact {
        (Status::Solved, None)
    } else {
        (Status::Approximate, Some(format!("targets out of exact reach: least pattern error {planned_error:.4} mm (max over robots)")))
    };
    let n = plan.robots.len() as f64;
    let rms = (cand.continuous.error_sq / n).sqrt();
    let (objective, lower_bound) = if exact {
        let duration = plan.schedule.duration_s();
        (
            duration,
            cand.lower_bound
                .map(|steps| steps / problem.limits.step_rate_hz),
        )
    } else {
        (rms, cand.lower_bound.map(|sq| (sq / n).sqrt()))
    };
    let gap = lower_bound.map(|lb| {
        if objective > 0.0 {
            ((objective - lb) / objective).max(0.0)
        } else {
            0.0
        }
    });
    Report {
        problem: problem.name.clone(),
        planner: name.to_string(),
        status,
        reason,
        plan: Some(plan),
        verification: Some(verification),
        trajectory: Some(trajectory),
        field: coil.ok(),
        objective: Some(objective),
        lower_bound,
        gap,
        optimal: cand.optimal,
        notes: cand.notes.clone(),
        solve_ms,
    }
}
