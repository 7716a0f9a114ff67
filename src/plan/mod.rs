//! Planning: problem -> instance -> discrete and continuous choices -> whole steps -> verified
//! plan. Planners differ only in how they make the discrete choices; they share the
//! continuous solve, the paths, the step synthesis and the verification.

pub mod choices;
pub mod continuous;
pub mod exact;
pub mod instance;
pub mod leader;
pub mod path;
pub mod relaxed;
pub mod synthesis;

use crate::motion::Schedule;
use crate::problem::Problem;
use crate::robot::Robot;
use crate::sim::{Point, SwarmState, Trajectory};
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
}

/// Why a planner returned nothing.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanError {
    /// No plan exists (for this planner's model), with the reason.
    Infeasible(String),
    /// The planner gave up (solver trouble, budget).
    Failed(String),
}

/// A planner: makes the discrete choices and solves the continuous part.
pub trait Planner: Sync {
    fn name(&self) -> &'static str;
    fn plan(&self, inst: &Instance) -> Result<Candidate, PlanError>;
}

/// The planners by name.
pub const PLANNERS: [&str; 3] = ["leader", "relaxed", "exact"];

/// A planner by name.
pub fn planner(name: &str) -> Option<Box<dyn Planner>> {
    match name {
        "leader" => Some(Box::new(leader::Leader)),
        "relaxed" => Some(Box::new(relaxed::Relaxed::default())),
        "exact" => Some(Box::new(exact::Exact::default())),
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
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Solved => "solved",
            Status::Approximate => "approximate",
            Status::Infeasible => "infeasible",
            Status::FailedVerification => "failed verification",
            Status::Failed => "failed",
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
            objective: None,
            lower_bound: None,
            gap: None,
            optimal: false,
            notes: Vec::new(),
            solve_ms,
        }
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

/// Turn a candidate into whole steps: the A path (with detours), then tumbles.
pub fn build_plan(inst: &Instance, cand: &Candidate) -> Result<Plan, String> {
    let robots = &cand.choice.robots;
    let cont = &cand.continuous;
    let seps: Vec<f64> = robots.iter().map(|r| r.primary_separation()).collect();
    let tumbles: Vec<f64> = robots.iter().map(|r| r.tumble_length).collect();
    // Tumbles that make room, the pivot walk (around the discs of robot pairs), tumbles to the
    // final place.
    let after_pre: Vec<Point> = cont
        .starts
        .iter()
        .zip(&tumbles)
        .map(|(p, &t)| p + t * cont.b_pre)
        .collect();
    let discs = path::discs(
        &seps,
        &after_pre,
        inst.limits.min_distance_mm,
        inst.zigzag() + 1e-6,
    );
    let a_waypoints = path::waypoints(cont.a, &discs).ok_or_else(|| {
        "no pivot walk keeps the minimum distance between robots (the start or formation lies too close)".to_string()
    })?;
    let margins: Vec<f64> = robots
        .iter()
        .map(|r| Instance::reach(r) + r.primary_separation() * inst.zigzag())
        .collect();
    let mut builder = synthesis::Builder::new(inst, &seps, &tumbles, &cont.starts, margins);
    builder.tumble_leg(cont.b_pre, true).map_err(|e| e.0)?;
    for (k, &w) in a_waypoints.iter().enumerate() {
        let last = k + 1 == a_waypoints.len();
        builder.pivot_leg(w - builder.a, !last).map_err(|e| e.0)?;
    }
    let rest = cont.b_pre + cont.b - builder.b;
    builder.tumble_leg(rest, false).map_err(|e| e.0)?;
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

/// Plan `problem` with `planner`, then verify by simulation.
pub fn solve(problem: &Problem, planner: &dyn Planner) -> Report {
    let clock = Instant::now();
    let inst = Instance::new(problem);
    let name = planner.name();
    let ms = |c: &Instant| c.elapsed().as_secs_f64() * 1e3;
    let cand = match planner.plan(&inst) {
        Ok(c) => c,
        Err(PlanError::Infeasible(why)) => {
            return Report::without_plan(&problem.name, name, Status::Infeasible, why, ms(&clock))
        }
        Err(PlanError::Failed(why)) => {
            return Report::without_plan(&problem.name, name, Status::Failed, why, ms(&clock))
        }
    };
    let plan = match build_plan(&inst, &cand) {
        Ok(p) => p,
        Err(why) => {
            return Report::without_plan(&problem.name, name, Status::Infeasible, why, ms(&clock))
        }
    };
    let solve_ms = ms(&clock);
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
    let (status, reason) = if !verification.passed() {
        (
            Status::FailedVerification,
            Some(verification.violations.join("; ")),
        )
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
        objective: Some(objective),
        lower_bound,
        gap,
        optimal: cand.optimal,
        notes: cand.notes,
        solve_ms,
    }
}
