//! The pipeline from a problem to a verified report: plan (any [`Planner`]), whole steps,
//! verification by simulation, the coil field and currents, and the report with its status,
//! objective, bound and gap.

use crate::field;
use crate::geometry::Point;
use crate::plan::instance::{zigzag, Instance};
use crate::plan::synthesis::SplitOrder;
use crate::plan::{
    build_plan, compact, continuous, precheck, steps, Candidate, Plan, PlanError, Planner,
    MAX_PLAN_ROBOT_STEPS,
};
use crate::problem::{Problem, EXACT_TOLERANCE_MM};
use crate::sim::Trajectory;
use crate::verify::{self, Requirements, Verification};
use rayon::prelude::*;
use std::time::Instant;

pub use crate::status::Status;

/// Relative tolerance within which a bound meeting the objective proves a plan optimal.
pub const OPTIMALITY_TOLERANCE: f64 = 1e-9;

/// The repairs of a plan whose split tumbles left the workspace, one after the other: room (in
/// tumble lengths) kept from the walls at every tumble leg (a split tumble strays from its
/// chord by sin(gamma) tumble lengths, its two headings gamma off the chord), and tumbles a
/// split may take beyond the fewest.
const REPAIRS: [(f64, usize); 4] = [(0.5, 0), (1.0, 0), (0.0, 2), (0.5, 2)];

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
            lower_bound_s: None,
            gap: None,
            error_bound_mm: None,
            optimal: false,
            notes: Vec::new(),
            solve_ms,
            strayed: false,
        }
    }

    /// The report of a planner (or of the step synthesis) that made no plan.
    fn failed(problem: &str, planner: &str, e: PlanError, solve_ms: f64) -> Report {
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
}

/// Plan `problem` with `planner`, then verify by simulation.
pub fn solve(problem: &Problem, planner: &dyn Planner) -> Report {
    solve_within(problem, planner, None)
}

/// What the planners of one problem may share: conic solutions and schedule refits, both
/// keyed by everything they depend on, so a planner given them answers as it would alone
/// (a batch hands one to every planner of a problem).
#[derive(Debug, Default)]
pub struct Shared {
    memo: std::sync::Arc<crate::solver::Memo>,
    fits: compact::FitCache,
}

impl Shared {
    pub fn new() -> Self {
        Shared::default()
    }

    /// Forget what it holds (the memory goes back once the problem's planners are done).
    pub fn release(&self) {
        self.memo.clear();
        self.fits.clear();
    }
}

/// [`solve`] with a budget: planning stops at `deadline` (every conic solve gets the time
/// left as Clarabel's time limit, and the searches return their best so far), then the plan is
/// made in whole steps and verified as always; past it, whole-step variants and the shortening
/// of schedules stop too, and the first verified plan is the answer.
pub fn solve_within(problem: &Problem, planner: &dyn Planner, deadline: Option<Instant>) -> Report {
    solve_shared(problem, planner, deadline, &Shared::new())
}

/// [`solve_within`], with the solutions and refits of `shared` (those of the problem's other
/// planners) at hand, and this planner's added to them.
pub fn solve_shared(
    problem: &Problem,
    planner: &dyn Planner,
    deadline: Option<Instant>,
    shared: &Shared,
) -> Report {
    if let Some(why) = planner.not_applicable(problem) {
        return Report::without_plan(
            &problem.name,
            planner.name(),
            Status::NotApplicable,
            why,
            0.0,
        );
    }
    let first = solve_with_room(problem, planner, (0.0, 0), deadline, shared);
    // Repair: a plan whose split tumbles strayed out of the workspace (or would have) is
    // planned again with room for them at every tumble leg.
    if !first.strayed {
        return first;
    }
    let mut spent = first.solve_ms;
    for (room, extra) in REPAIRS {
        let mut again = solve_with_room(problem, planner, (room, extra), deadline, shared);
        spent += again.solve_ms;
        if matches!(again.status, Status::Solved | Status::Approximate) {
            again.solve_ms = spent;
            again.notes.push(format!(
                "re-planned with {room} tumble lengths of room for split tumbles (and up to {extra} more tumbles per split) after the first plan left the workspace"
            ));
            return again;
        }
    }
    Report {
        solve_ms: spent,
        ..first
    }
}

fn solve_with_room(
    problem: &Problem,
    planner: &dyn Planner,
    (tumble_room, extra_split_tumbles): (f64, usize),
    deadline: Option<Instant>,
    shared: &Shared,
) -> Report {
    let clock = Instant::now();
    let mut inst = Instance::new(problem);
    inst.memo = shared.memo.clone();
    inst.tumble_room = tumble_room;
    inst.extra_split_tumbles = extra_split_tumbles;
    inst.deadline = deadline;
    let name = planner.name();
    let ms = |c: &Instant| c.elapsed().as_secs_f64() * 1e3;
    if let Some(why) = precheck(&inst) {
        return Report::without_plan(&problem.name, name, Status::Infeasible, why, ms(&clock));
    }
    if let Some(e) = planner.refuses(&inst) {
        return Report::failed(&problem.name, name, e, ms(&clock));
    }
    // Nothing to choose: the core plans the one (A, B) there is.
    if planner.whole_step_variants().is_some() {
        if let Some((cand, goals)) = steps::goal::fixed_candidate(&inst) {
            let best = goals
                .into_iter()
                .filter_map(|goal| core_report(problem, &inst, name, &cand, goal, 0.0))
                .reduce(|a, b| if better(&b, &a) { b } else { a });
            if let Some(mut report) = best {
                // Above the core's bound, the full bound (turns, the robots' detours) may be
                // higher.
                if cand.step_bound.is_none_or(|b| report.steps() > b) {
                    if let Ok(full) = crate::plan::bound::step_bound(&inst, &cand.choice, 0.0) {
                        raise_bound(&mut report, full, problem.limits.step_rate_hz);
                    }
                }
                report.solve_ms = ms(&clock);
                return report;
            }
        }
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
            alternatives: Vec::new(),
            ..cand.clone()
        });
    }
    // Variants made for whole steps, ranked and shortened on their own, so they never take an
    // original's place: for swarms up to the planner's limit, and for larger ones when no
    // original verifies.
    let originals = options.len();
    let variants_up_to = planner.whole_step_variants();
    let variants = |options: &[Candidate]| -> Vec<Candidate> {
        options
            .par_iter()
            .flat_map_iter(|o| {
                continuous::whole_step_variants(&inst, &o.choice, &o.continuous)
                    .into_iter()
                    .map(|c| Candidate {
                        continuous: c,
                        ..o.clone()
                    })
            })
            .collect()
    };
    let may_vary = variants_up_to.is_some() && cand.choice.leg_regions.is_none();
    let small = variants_up_to.is_some_and(|k| inst.n() <= k);
    if may_vary && small {
        let whole = variants(&options);
        options.extend(whole);
    }
    // Each group in whole steps with either way of splitting legs (planners that take the
    // variants: the search that shortens them is greedy).
    let splits: &[SplitOrder] = if variants_up_to.is_some() {
        &[SplitOrder::Mirror, SplitOrder::LeastTurn]
    } else {
        &[SplitOrder::Mirror]
    };
    let mut reports: Vec<(usize, Report)> = Vec::with_capacity(options.len() * splits.len());
    let mut tried: Vec<(crate::motion::Schedule, Vec<crate::geometry::Point>)> = Vec::new();
    // Refits shared by every shortening of this problem's plans.
    let fits = &shared.fits;
    for (second, &split) in [false, true]
        .into_iter()
        .flat_map(|g| splits.iter().map(move |s| (g, s)))
    {
        // Past the deadline, the first verified plan is the answer.
        if inst.out_of_time() && reports.iter().any(|(_, r)| r.status.verified()) {
            break;
        }
        if second && split == splits[0] && may_vary && !small {
            if reports.iter().any(|(_, r)| r.status.verified()) {
                break;
            }
            let whole = variants(&options);
            options.extend(whole);
        }
        let group = if second {
            originals..options.len()
        } else {
            0..originals
        };
        let mut ranked: Vec<(usize, Report)> = group
            .clone()
            .into_par_iter()
            .map(|k| {
                let report =
                    whole_steps(problem, &inst, name, &options[k], split, None, ms(&clock));
                (k, report)
            })
            .collect();
        // Best first (a selection: `better` has a tolerance, so it is no total order); ties
        // keep the planner's order.
        for i in 0..ranked.len() {
            let mut best = i;
            for j in i + 1..ranked.len() {
                if better(&ranked[j].1, &ranked[best].1) {
                    best = j;
                }
            }
            ranked[i..=best].rotate_right(1);
        }
        // The best few (of the planner's own options; of the variants, the best), shortened
        // where a shorter schedule with the same (A, B) verifies; each plan once, as both ways
        // of splitting often make the same one.
        let few = if !second {
            planner.shortened(inst.n())
        } else {
            1
        };
        let mut todo = Vec::with_capacity(few);
        for (at, (_, report)) in ranked.iter().enumerate().take(few) {
            let key = report
                .plan
                .as_ref()
                .map(|p| (p.schedule.clone(), p.starts.clone()));
            if key.as_ref().is_some_and(|key| tried.contains(key)) {
                continue;
            }
            tried.extend(key);
            // Shortening keeps the error and (A, B), so a plan the best outranks by its error,
            // or whose (A, B) needs as many primitives as the best has, cannot win.
            let floor = report.plan.as_ref().map_or(0, |p| {
                compact::least_primitives(p.a, p.b, problem.limits.sweep_max_deg)
            });
            let may_win =
                outranks(&ranked[0].1, report) != Some(true) && floor < ranked[0].1.steps();
            if report.status.verified() && may_win {
                todo.push(at);
            }
        }
        let shortened: Vec<(usize, Report)> = todo
            .into_par_iter()
            .map(|at| {
                let k = ranked[at].0;
                let shorter = whole_steps(
                    problem,
                    &inst,
                    name,
                    &options[k],
                    split,
                    Some(fits),
                    ms(&clock),
                );
                (at, shorter)
            })
            .collect();
        for (at, shorter) in shortened {
            let report = &mut ranked[at].1;
            if shorter.status == report.status && shorter.steps() < report.steps() {
                *report = shorter;
            }
        }
        reports.extend(ranked);
    }
    let (k, mut report) = reports
        .into_iter()
        .reduce(|a, b| if better(&b.1, &a.1) { b } else { a })
        .expect("the planner's own choice");
    if k >= originals {
        report
            .notes
            .push("a variant made for whole steps (whole tumble legs, aimed legs) made the best whole-step plan".into());
    } else if k > 0 {
        report.notes.push(format!(
            "runner-up {k} of {} in the continuous model made the best whole-step plan",
            originals - 1
        ));
    }
    report.solve_ms = ms(&clock);
    report
}

/// An exact plan's report with its bound raised to `steps` primitives where that is higher.
fn raise_bound(report: &mut Report, steps: usize, rate_hz: f64) {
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
fn better(a: &Report, b: &Report) -> bool {
    outranks(a, b).unwrap_or_else(|| a.duration_s() < b.duration_s() - 1e-9)
}

/// Whether `a` is better than `b` before durations are compared (status, then the error of
/// approximate plans); `None` when they tie there.
fn outranks(a: &Report, b: &Report) -> Option<bool> {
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

/// Refits per plan step of the local search that shortens a plan ([`compact::shorten`]), for a
/// swarm of `n` robots: 9 for two robots, 3 for more. Measured (release, `relaxed` and
/// `exact`): at 9 two_robots gets 47 -> 45 steps and 2 of 50 generated two-robot problems a
/// step shorter for +40 % wall time of that set; at 6 three robots get 2 of 50 a step
/// shorter for +40 % median planning time, so they keep 3.
fn fits_per_step(n: usize) -> usize {
    if n <= 2 {
        9
    } else {
        3
    }
}

/// The patient pass of [`shorten`] gets this fraction of a pass's fits. Measured on the
/// library: at 1/4 and 1/8 order_change gets 73 -> 67 steps (at 1/16 68, at 1/40 72), and
/// l_shaped_corner 34 -> 33 and reverse_w12 40 -> 38 at every share; the library's wall time
/// +0.4 s at 1/4 against +0.9 s at 1.
const PATIENT_SHARE: usize = 4;

/// Shorten a plan's schedule with the same (A, B) where a shorter one passes verification and
/// the coils' limits (turns give way to aiming pivot steps, surplus tumbles and steps go):
/// first fitting (A, B) alone; where verification refused what that found, again from its
/// result with the robots' distances and walls in the fit (up to [`compact::MAX_ROOM_WORK`]):
/// at primitive ends, and where that is refused too, along the primitives; after that, once
/// more from its result with fits that go on past 30 iterations ([`compact::Room::patient`]).
fn shorten(
    problem: &Problem,
    plan: &mut Plan,
    req: &Requirements,
    cache: &compact::FitCache,
    deadline: Option<Instant>,
) {
    let single_mode = plan.schedule.steps.iter().all(|s| match s.primitive {
        crate::motion::Primitive::Pivot { mode, .. } => mode == 0,
        _ => true,
    });
    let rate = problem.limits.step_rate_hz;
    if !single_mode || plan.schedule.len() > compact::MAX_PRIMITIVES || plan.schedule.is_empty() {
        return;
    }
    let starts = plan.starts.clone();
    let seps: Vec<f64> = plan.robots.iter().map(|r| r.primary_separation()).collect();
    let tumbles: Vec<f64> = plan.robots.iter().map(|r| r.tumble_length).collect();
    let at_rest = plan
        .robots
        .iter()
        .map(|r| Instance::rest_limit(problem.workspace, r))
        .collect();
    let moving: Vec<Point> = plan
        .robots
        .iter()
        .map(|r| {
            let margin =
                Instance::reach(r) + r.primary_separation() * zigzag(problem.limits.sweep_max_deg);
            Point::new(
                problem.workspace.width / 2.0 - margin,
                problem.workspace.height / 2.0 - margin,
            )
        })
        .collect();
    let plain = compact::Goal {
        a: plan.a,
        b: plan.b,
        heading_deg: plan.heading_deg,
        sweep_min_deg: problem.limits.sweep_min_deg,
        sweep_max_deg: problem.limits.sweep_max_deg,
        step_s: 1.0 / rate,
        room: None,
    };
    let room = |half, along_primitives, patient| compact::Goal {
        room: Some(compact::Room {
            starts: &starts,
            seps: &seps,
            tumbles: &tumbles,
            min_distance_mm: problem.limits.min_distance_mm,
            half,
            along_primitives,
            patient,
        }),
        ..plain.clone()
    };
    // The limits at primitive ends first (the least they can be), then along the primitives;
    // after those, along the primitives again with fits that go on past 30 iterations.
    let rooms = [
        room(at_rest, false, false),
        room(moving.clone(), true, false),
    ];
    let patient = room(moving, true, true);
    let settings = field::FieldSettings::from_limits(&problem.limits);
    let start = plan.start_state();
    let mut accept = |s: &crate::motion::Schedule| {
        let passed = verify::passes(&plan.robots, &start, &plan.targets, s, req);
        passed && field::coil_schedule(s, plan.heading_deg, &settings, &problem.coils).is_ok()
    };
    let fits = fits_per_step(plan.robots.len()) * plan.schedule.len();
    // Both move orders (the search is greedy, and either can end shorter); the shorter wins.
    let mut best: Option<crate::motion::Schedule> = None;
    let mut refused = false;
    for order in [compact::Order::DropsFirst, compact::Order::MergesFirst] {
        let found = compact::shorten(
            &plain,
            &plan.schedule,
            order,
            fits,
            cache,
            deadline,
            &mut accept,
        );
        refused |= found.refused;
        if let Some(s) = found.schedule {
            if best.as_ref().is_none_or(|b| s.len() < b.len()) {
                best = Some(s);
            }
        }
    }
    let n = plan.robots.len();
    let pair_work = plan.schedule.len() * n * n.saturating_sub(1) / 2;
    let order = compact::Order::DropsFirst;
    let mut along = false;
    for with_room in &rooms {
        if !refused || pair_work > compact::MAX_ROOM_WORK {
            break;
        }
        let from = best.as_ref().unwrap_or(&plan.schedule);
        let found = compact::shorten(with_room, from, order, fits, cache, deadline, &mut accept);
        refused = found.refused;
        along = with_room.room.as_ref().is_some_and(|r| r.along_primitives);
        if let Some(s) = found.schedule {
            best = Some(s);
        }
    }
    // From where those stopped, so it only shortens what they found.
    if along {
        let from = best.as_ref().unwrap_or(&plan.schedule);
        let fits = fits / PATIENT_SHARE;
        let found = compact::shorten(&patient, from, order, fits, cache, deadline, &mut accept);
        if let Some(s) = found.schedule {
            best = Some(s);
        }
    }
    if let Some(short) = best {
        plan.schedule = short;
        // The walk's waypoints in A space: A at the end of each run of pivot steps.
        let mut unit = crate::sim::UnitState::new(plan.heading_deg);
        let mut ways = Vec::new();
        let steps = &plan.schedule.steps;
        for (k, step) in steps.iter().enumerate() {
            unit = unit.after(&step.primitive);
            let pivot =
                |j: usize| matches!(steps[j].primitive, crate::motion::Primitive::Pivot { .. });
            if pivot(k) && (k + 1 == steps.len() || !pivot(k + 1)) {
                ways.push(unit.a);
            }
        }
        plan.a_waypoints = ways;
    }
}

/// Whole steps, verification and report for one candidate.
fn whole_steps(
    problem: &Problem,
    inst: &Instance,
    name: &str,
    cand: &Candidate,
    split: SplitOrder,
    shorten_with: Option<&compact::FitCache>,
    solve_ms: f64,
) -> Report {
    let mut plan = match build_plan(inst, cand, split) {
        Ok(p) => p,
        Err(e) => return Report::failed(&problem.name, name, e, solve_ms),
    };
    let req = requirements(problem, inst, cand);
    if let Some(cache) = shorten_with {
        shorten(problem, &mut plan, &req, cache, inst.deadline);
    }
    report_plan(problem, inst, name, cand, plan, solve_ms)
}

/// The largest planned final error of a candidate's robots (mm).
fn planned_error(cand: &Candidate) -> f64 {
    cand.continuous
        .errors
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max)
}

/// What verification asks of a candidate's plans: the problem's limits, and the candidate's
/// planned error for approximate plans.
fn requirements<'a>(problem: &'a Problem, inst: &Instance, cand: &Candidate) -> Requirements<'a> {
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

/// Primitives beyond its bound the core tries before the pipeline plans the candidate the
/// older way (continuous legs made whole, then shortened).
const CORE_EXTRA_STEPS: usize = 2;

/// The whole-step core's plan of a candidate: the shortest schedule it finds to the
/// candidate's (A, B) that passes verification; `None` when it finds none.
fn core_report(
    problem: &Problem,
    inst: &Instance,
    name: &str,
    cand: &Candidate,
    goal: (Point, Point),
    solve_ms: f64,
) -> Option<Report> {
    let req = requirements(problem, inst, cand);
    let robots = &cand.choice.robots;
    let start = crate::sim::SwarmState {
        positions: cand.continuous.starts.clone(),
        heading_deg: inst.heading_deg,
    };
    let targets = &cand.continuous.targets;
    let limits = steps::StepLimits {
        sweeps: steps::shape::Sweeps {
            min_deg: problem.limits.sweep_min_deg,
            max_deg: problem.limits.sweep_max_deg,
        },
        turns: problem.limits.turn_in_place,
        step_s: 1.0 / problem.limits.step_rate_hz,
    };
    let mut accept = |s: &crate::motion::Schedule| {
        robots.len().saturating_mul(s.len()) <= MAX_PLAN_ROBOT_STEPS
            && verify::passes(robots, &start, targets, s, &req)
    };
    let room = steps::room(inst, robots, &start.positions);
    let settings = steps::CoreSettings {
        extra_steps: CORE_EXTRA_STEPS,
        ..Default::default()
    };
    let found = steps::reach(
        goal.0,
        goal.1,
        inst.heading_deg,
        &limits,
        &settings,
        &room,
        &mut accept,
    )?;
    let plan = Plan {
        robots: robots.clone(),
        starts: cand.continuous.starts.clone(),
        targets: targets.clone(),
        heading_deg: inst.heading_deg,
        schedule: found.schedule,
        a: goal.0,
        b: goal.1,
        a_waypoints: vec![goal.0],
    };
    Some(report_plan(problem, inst, name, cand, plan, solve_ms))
}

/// Verification, coils and report of a plan made for `cand`.
fn report_plan(
    problem: &Problem,
    inst: &Instance,
    name: &str,
    cand: &Candidate,
    plan: Plan,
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
    }
}
