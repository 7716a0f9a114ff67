//! The report of one planner on one problem, and how a plan becomes one: verification by
//! simulation, the coil field and currents, status, objective, bound and gap.

use super::{Pass, Status, OPTIMALITY_TOLERANCE};
use crate::field;
use crate::plan::instance::Instance;
use crate::plan::{Candidate, Plan, PlanError, MAX_PLAN_ROBOT_STEPS};
use crate::problem::{Problem, EXACT_TOLERANCE_MM};
use crate::sim::Trajectory;
use crate::verify::{self, Requirements, Verification};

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
    /// A lower bound on the duration (s) of every plan at least as accurate as this one,
    /// where the planner proves one ([`crate::plan::bound`]).
    pub lower_bound_s: Option<f64>,
    /// (duration - lower_bound_s) / duration (0 for a plan of no steps).
    pub gap: Option<f64>,
    /// A lower bound on the RMS pattern error (mm) of every plan, where the planner proves
    /// one (0 when the targets are exactly reachable).
    pub error_bound_mm: Option<f64>,
    /// Proven optimal: the duration meets its bound within [`OPTIMALITY_TOLERANCE`] and, for
    /// an approximate plan, its error meets the error bound.
    pub optimal: bool,
    pub notes: Vec<String>,
    /// Planning time (discrete and continuous choices, paths, steps), ms.
    pub solve_ms: f64,
    /// The plan left the workspace or an obstacle's clearance in verification, or the step
    /// synthesis found no split of a leg that would not (then the status is failed).
    pub strayed: bool,
    /// The passes that made the plan, in [`Pass`] order (empty without a plan).
    pub passes: Vec<Pass>,
}

impl Report {
    pub(super) fn without_plan(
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
            lower_bound_s: None,
            gap: None,
            error_bound_mm: None,
            optimal: false,
            notes: Vec::new(),
            solve_ms,
            strayed: false,
            passes: Vec::new(),
        }
    }

    /// The report of a planner (or of the step synthesis) that made no plan.
    pub(super) fn failed(problem: &str, planner: &str, e: PlanError, solve_ms: f64) -> Report {
        let strayed = matches!(e, PlanError::Strayed(_));
        let (status, why) = match e {
            PlanError::Infeasible(why) => (Status::Infeasible, why),
            PlanError::Failed(why) => (Status::Failed, why),
            PlanError::TooLarge(why) => (Status::TooLarge, why),
            PlanError::Strayed(why) => (Status::Failed, why),
        };
        Report {
            strayed,
            ..Report::without_plan(problem, planner, status, why, solve_ms)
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

    /// The passes that made the plan, joined by `+` (`choice+shortening`).
    pub fn pass_label(&self) -> String {
        let words: Vec<&str> = self.passes.iter().map(|p| p.as_str()).collect();
        words.join("+")
    }
}

/// An exact plan's report with its bound raised to `steps` primitives where that is higher.
pub(super) fn raise_bound(report: &mut Report, steps: usize, rate_hz: f64) {
    let lb = steps as f64 / rate_hz;
    if report.lower_bound_s.is_some_and(|old| old >= lb) {
        return;
    }
    let duration = report.duration_s();
    report.lower_bound_s = Some(lb);
    report.gap = Some(if duration > 0.0 {
        ((duration - lb) / duration).max(0.0)
    } else {
        0.0
    });
    report.optimal = duration - lb <= OPTIMALITY_TOLERANCE * duration.max(1.0);
}

/// Whether report `a` is better than `b`: verified before failed, exact before approximate;
/// then less error (beyond a relative 1e-6, the solver's accuracy) for approximate plans;
/// then a shorter duration.
pub(super) fn better(a: &Report, b: &Report) -> bool {
    outranks(a, b).unwrap_or_else(|| a.duration_s() < b.duration_s() - 1e-9)
}

/// Whether `a` is better than `b` before durations are compared (status, then the error of
/// approximate plans); `None` when they tie there.
pub(super) fn outranks(a: &Report, b: &Report) -> Option<bool> {
    let rank = |r: &Report| match r.status {
        Status::Solved => 0,
        Status::Approximate => 1,
        Status::FailedVerification => 2,
        _ => 3,
    };
    if rank(a) != rank(b) {
        return Some(rank(a) < rank(b));
    }
    if a.status == Status::Approximate {
        let (ea, eb) = (
            a.objective.unwrap_or(f64::INFINITY),
            b.objective.unwrap_or(f64::INFINITY),
        );
        let tol = 1e-6 * eb.abs() + 1e-9;
        if ea < eb - tol {
            return Some(true);
        }
        if ea > eb + tol {
            return Some(false);
        }
    }
    None
}

/// The largest planned final error of a candidate's robots (mm).
pub(super) fn planned_error(cand: &Candidate) -> f64 {
    cand.continuous
        .errors
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max)
}

/// What verification asks of a candidate's plans: the problem's limits, and the candidate's
/// planned error for approximate plans.
pub(super) fn requirements<'a>(
    problem: &'a Problem,
    inst: &Instance,
    cand: &Candidate,
) -> Requirements<'a> {
    let planned_error = planned_error(cand);
    let exact = cand.continuous.error_sq == 0.0;
    Requirements {
        formation_centre: inst.formation_centre,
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
    }
}

/// Verification, coils and report of a plan made for `cand`.
pub(super) fn report_plan(
    problem: &Problem,
    inst: &Instance,
    name: &str,
    cand: &Candidate,
    plan: Plan,
    passes: Vec<Pass>,
    solve_ms: f64,
) -> Report {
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
    let planned_error = planned_error(cand);
    let exact = cand.continuous.error_sq == 0.0;
    let req = requirements(problem, inst, cand);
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
        // Only a planner that searched every choice may say the targets are out of reach.
        let why = if cand.exhaustive {
            format!("targets out of exact reach: least pattern error {planned_error:.4} mm (max over robots)")
        } else {
            format!("pattern error {planned_error:.4} mm (max over robots); this planner does not decide whether the targets are exactly reachable")
        };
        (Status::Approximate, Some(why))
    };
    let strayed = verification.broke(verify::ViolationKind::Workspace)
        || verification.broke(verify::ViolationKind::Obstacle);
    let n = plan.robots.len() as f64;
    let rms = (cand.continuous.error_sq / n).sqrt();
    let duration = plan.schedule.duration_s();
    let objective = if exact { duration } else { rms };
    let lower_bound_s = cand
        .step_bound
        .map(|steps| steps as f64 / problem.limits.step_rate_hz);
    let error_bound_mm = cand.error_bound.map(|sq| (sq / n).sqrt());
    let notes = cand.notes.clone();
    // Optimal only with a proof in the plan's own units: the duration meets its bound, and an
    // approximate plan's error meets the least error of all choices.
    let duration_met =
        lower_bound_s.is_some_and(|lb| duration - lb <= OPTIMALITY_TOLERANCE * duration.max(1.0));
    let error_met = exact
        || (cand.exhaustive && error_bound_mm.is_some_and(|lb| rms <= lb * (1.0 + 1e-6) + 1e-9));
    let gap = lower_bound_s.map(|lb| {
        if duration > 0.0 {
            ((duration - lb) / duration).max(0.0)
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
        lower_bound_s,
        gap,
        error_bound_mm,
        optimal: duration_met && error_met,
        notes,
        solve_ms,
        strayed,
        passes,
    }
}
