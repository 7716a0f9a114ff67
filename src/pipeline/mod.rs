//! The pipeline from a problem to a verified report: plan (any [`Planner`]), whole steps,
//! verification by simulation, the coil field and currents, and the report with its status,
//! objective, bound and gap.

mod report;

use crate::field;
use crate::geometry::Point;
use crate::plan::instance::{zigzag, Instance};
use crate::plan::synthesis::SplitOrder;
use crate::plan::{
    build_plan, compact, continuous, maneuver, precheck, steps, Candidate, Plan, Planner,
    MAX_PLAN_ROBOT_STEPS,
};
use crate::problem::Problem;
use crate::verify::{self, Requirements};
use rayon::prelude::*;
use report::{better, outranks, raise_bound, report_plan, requirements};
use std::time::Instant;

pub use crate::plan::Pass;
pub use crate::status::Status;
pub use report::Report;

/// Relative tolerance within which a bound meeting the objective proves a plan optimal.
pub const OPTIMALITY_TOLERANCE: f64 = 1e-9;

/// The repairs of a plan whose split tumbles left the workspace, one after the other: room (in
/// tumble lengths) kept from the walls at every tumble leg (a split tumble strays from its
/// chord by sin(gamma) tumble lengths, its two headings gamma off the chord), and tumbles a
/// split may take beyond the fewest.
const REPAIRS: [(f64, usize); 4] = [(0.5, 0), (1.0, 0), (0.0, 2), (0.5, 2)];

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
            again.passes.push(Pass::Repair);
            again.passes.sort();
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
    inst.prove_turns = planner.thorough();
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
                .map(|(report, _)| report)
                .reduce(|a, b| if better(&b, &a) { b } else { a });
            if let Some(mut report) = best {
                // Above the core's bound, a thorough planner's full bound (turns) may be
                // higher; without a core bound (a rigid group), the full bound is the bound.
                let above = |b: usize| planner.thorough() && report.steps() > b;
                if cand.step_bound.is_none_or(above) {
                    if let Ok(full) = crate::plan::bound::step_bound(&inst, &cand.choice, 0.0) {
                        raise_bound(&mut report, full, problem.limits.step_rate_hz);
                    }
                }
                report.solve_ms = ms(&clock);
                return report;
            }
        }
    }
    // A maneuver wraps the planners that plan around obstacles.
    let planned = if !inst.obstacles.is_empty() && planner.plans_around_obstacles() {
        maneuver::plan_around(planner, &inst, maneuver::MAX_CHAINS)
    } else {
        planner.plan(&inst)
    };
    let cand = match planned {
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
            passes: Vec::new(),
            ..cand.clone()
        });
    }
    let originals = options.len();
    let variants_up_to = planner.whole_step_variants();
    // The report of option `k`, named by the pass it came from.
    let from_option = |mut report: Report, k: usize| {
        report.passes.push(if k == 0 {
            Pass::Choice
        } else if k < originals {
            Pass::RunnerUp
        } else {
            Pass::Variant
        });
        report.passes.sort();
        report
    };
    // Where the starts are given, the choice fixes (A, B), and the core's plan of the
    // planner's choice to it competes with the older path below, which splits the same legs
    // otherwise. For a planner that is not thorough, a core plan within `CORE_SLACK_STEPS` of
    // the core's bound for that (A, B) is the answer: no plan to the same (A, B) is shorter
    // by more, and the runners-up and variants are not tried.
    let given_starts = inst.slots.iter().all(|s| s.start.is_some());
    let core = (given_starts && variants_up_to.is_some() && cand.choice.leg_regions.is_none())
        .then(|| {
            let goal = (cand.continuous.a(), cand.continuous.b());
            core_report(problem, &inst, name, &cand, goal, 0.0)
        })
        .flatten()
        .filter(|(r, _)| r.status.verified());
    let core = match core {
        Some((mut report, above)) if !planner.thorough() && above <= CORE_SLACK_STEPS => {
            report.solve_ms = ms(&clock);
            return report;
        }
        other => other.map(|(report, _)| report),
    };
    // Variants made for whole steps, ranked and shortened on their own, so they never take an
    // original's place: for swarms up to the planner's limit, and for larger ones when no
    // original verifies.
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
    let mut reports: Vec<(usize, Report)> = core.into_iter().map(|r| (0, r)).collect();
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
                (k, from_option(report, k))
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
                (at, from_option(shorter, k))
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

/// Refits per plan step of the local search that shortens a plan ([`compact::shorten`]), for a
/// swarm of `n` robots: 9 for two robots, 3 for more. More refits can find shorter schedules
/// at more planning time; for larger swarms the steps they save seldom repay that time.
fn fits_per_step(n: usize) -> usize {
    if n <= 2 {
        9
    } else {
        3
    }
}

/// The patient pass of [`shorten`] gets a pass's fits divided by this: a share of them finds
/// about the schedules all of them would, in less time; too small a share misses shorter ones.
const PATIENT_SHARE: usize = 4;

/// Shorten a plan's schedule with the same (A, B) where a shorter one passes verification and
/// the coils' limits (turns give way to aiming pivot steps, surplus tumbles and steps go):
/// first fitting (A, B) alone; where verification refused what that found, again from its
/// result with the robots' distances and walls in the fit (up to [`compact::MAX_ROOM_WORK`]):
/// at primitive ends, and where that is refused too, along the primitives; after that, once
/// more from its result with fits that go on past 30 iterations ([`compact::Room::patient`]).
/// Returns the pass that found the schedule kept, if any did.
fn shorten(
    problem: &Problem,
    plan: &mut Plan,
    req: &Requirements,
    cache: &compact::FitCache,
    deadline: Option<Instant>,
) -> Option<Pass> {
    let single_mode = plan.schedule.steps.iter().all(|s| match s.primitive {
        crate::motion::Primitive::Pivot { mode, .. } => mode == 0,
        _ => true,
    });
    let rate = problem.limits.step_rate_hz;
    if !single_mode || plan.schedule.len() > compact::MAX_PRIMITIVES || plan.schedule.is_empty() {
        return None;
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
    let mut best: Option<(crate::motion::Schedule, Pass)> = None;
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
            if best.as_ref().is_none_or(|(b, _)| s.len() < b.len()) {
                best = Some((s, Pass::Shortening));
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
        let from = best.as_ref().map_or(&plan.schedule, |(s, _)| s);
        let found = compact::shorten(with_room, from, order, fits, cache, deadline, &mut accept);
        refused = found.refused;
        along = with_room.room.as_ref().is_some_and(|r| r.along_primitives);
        if let Some(s) = found.schedule {
            best = Some((s, Pass::ShorteningWithRoom));
        }
    }
    // From where those stopped, so it only shortens what they found.
    if along {
        let from = best.as_ref().map_or(&plan.schedule, |(s, _)| s);
        let fits = fits / PATIENT_SHARE;
        let found = compact::shorten(&patient, from, order, fits, cache, deadline, &mut accept);
        if let Some(s) = found.schedule {
            best = Some((s, Pass::PatientShortening));
        }
    }
    let (short, pass) = best?;
    plan.schedule = short;
    // The walk's waypoints in A space: A at the end of each run of pivot steps.
    let mut unit = crate::sim::UnitState::new(plan.heading_deg);
    let mut ways = Vec::new();
    let steps = &plan.schedule.steps;
    for (k, step) in steps.iter().enumerate() {
        unit = unit.after(&step.primitive);
        let pivot = |j: usize| matches!(steps[j].primitive, crate::motion::Primitive::Pivot { .. });
        if pivot(k) && (k + 1 == steps.len() || !pivot(k + 1)) {
            ways.push(unit.a);
        }
    }
    plan.a_waypoints = ways;
    Some(pass)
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
    let mut passes = cand.passes.clone();
    if split == SplitOrder::LeastTurn {
        passes.push(Pass::LeastTurnSplit);
    }
    if let Some(cache) = shorten_with {
        passes.extend(shorten(problem, &mut plan, &req, cache, inst.deadline));
    }
    report_plan(problem, inst, name, cand, plan, passes, solve_ms)
}

/// Primitives beyond its bound the core tries before the pipeline plans the candidate the
/// older way (continuous legs made whole, then shortened).
const CORE_EXTRA_STEPS: usize = 2;

/// Steps above the core's bound at which a planner that is not thorough takes the core's
/// plan without trying the older path: it is then at most this much longer than any plan to
/// the same (A, B).
const CORE_SLACK_STEPS: usize = 1;

/// The whole-step core's plan of a candidate: the shortest schedule it finds to the
/// candidate's (A, B) that passes verification, and by how many steps it exceeds the core's
/// bound for that (A, B), which no schedule to it that keeps the robots apart beats; `None`
/// when it finds none.
fn core_report(
    problem: &Problem,
    inst: &Instance,
    name: &str,
    cand: &Candidate,
    goal: (Point, Point),
    solve_ms: f64,
) -> Option<(Report, usize)> {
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
    let above = found.schedule.len().saturating_sub(found.bound);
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
    let mut passes = cand.passes.clone();
    passes.push(Pass::Core);
    passes.sort();
    let report = report_plan(problem, inst, name, cand, plan, passes, solve_ms);
    Some((report, above))
}
