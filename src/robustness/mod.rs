//! Closing the loop: plans executed with slip ([`crate::sim::slip`]), open loop and closed loop
//! (measure the robots with camera noise, re-plan from the measured positions, go on), and the
//! floor that no shared input can pass.
//!
//! With one pivot mode robot i moves only by `s_i A + t_i B`: from any state the reachable set
//! is four-dimensional, so for three robots or more the part of the slip outside that span can
//! never be removed, however often one re-plans. [`floor_mm`] is that part for the worst robot:
//! the least worst-robot error any noiseless shared input can still reach from the true
//! positions.

use crate::geometry::Point;
use crate::motion::Schedule;
use crate::pipeline::{self, Report};
use crate::plan::{Plan, Planner};
use crate::problem::{Assignment, Problem, RobotSlot, Targets};
use crate::sim::slip::Slip;
use crate::sim::SwarmState;
use crate::solver::{Program, SolveStatus};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::time::Instant;
use thiserror::Error;

/// Most Monte Carlo runs per problem.
pub const MAX_RUNS: usize = 100_000;

/// Why a re-plan from measured positions was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ReplanError {
    #[error("{given} measured positions for {expected} robots")]
    Count { given: usize, expected: usize },
    #[error("robot '{robot}' is measured at ({x}, {y}), not a finite point")]
    NotFinite { robot: String, x: f64, y: f64 },
    #[error("robot '{robot}' is measured at ({x:.3}, {y:.3}), outside the workspace")]
    Outside { robot: String, x: f64, y: f64 },
    #[error("robots '{a}' and '{b}' are measured {distance_mm:.3} mm apart: their bodies overlap")]
    Overlap {
        a: String,
        b: String,
        distance_mm: f64,
    },
    #[error("the heading {0} deg is not finite")]
    Heading(f64),
}

/// The problem of going on from `measured` positions (slot order of `plan`) at `heading_deg`
/// to the plan's targets, with the plan's robots: given starts, fixed separations, targets as
/// points in the plan's assignment.
pub fn continuation(
    problem: &Problem,
    plan: &Plan,
    measured: &[Point],
    heading_deg: f64,
) -> Result<Problem, ReplanError> {
    if measured.len() != plan.robots.len() {
        return Err(ReplanError::Count {
            given: measured.len(),
            expected: plan.robots.len(),
        });
    }
    if !heading_deg.is_finite() {
        return Err(ReplanError::Heading(heading_deg));
    }
    for (r, p) in plan.robots.iter().zip(measured) {
        let (robot, x, y) = (r.name.clone(), p.x, p.y);
        if !(x.is_finite() && y.is_finite()) {
            return Err(ReplanError::NotFinite { robot, x, y });
        }
        if !problem.workspace.contains(*p, 0.0) {
            return Err(ReplanError::Outside { robot, x, y });
        }
    }
    for i in 0..measured.len() {
        for j in i + 1..measured.len() {
            let d = (measured[i] - measured[j]).norm();
            let (ri, rj) = (&plan.robots[i], &plan.robots[j]);
            // Closer than both narrow sides: the bodies overlap at any heading.
            if d < 0.5 * (ri.footprint.width + rj.footprint.width) {
                return Err(ReplanError::Overlap {
                    a: ri.name.clone(),
                    b: rj.name.clone(),
                    distance_mm: d,
                });
            }
        }
    }
    let mut next = problem.clone();
    next.slots = plan
        .robots
        .iter()
        .zip(measured)
        .map(|(r, &p)| RobotSlot {
            name: r.name.clone(),
            robot: Some(r.clone()),
            start: Some(p),
        })
        .collect();
    next.inventory = Vec::new();
    next.start_region = None;
    next.heading_deg = heading_deg;
    next.targets = Targets::Points(plan.targets.clone());
    next.assignment = Assignment::Fixed;
    next.final_place = None;
    next.limits = limits_from(problem.limits, measured, &plan.robots);
    Ok(next)
}

/// Re-plan from measured positions: [`continuation`], planned and verified by `planner`.
/// With a `budget`, the search (discrete choices, whole-step variants, shortening) stops once
/// it is spent and the first verified plan found is the answer; each conic solve still gets
/// at least 1 ms and the plan is still made in whole steps and verified, so the call takes
/// longer than the budget where the first plan does.
pub fn replan(
    problem: &Problem,
    plan: &Plan,
    measured: &[Point],
    heading_deg: f64,
    planner: &dyn Planner,
    budget: Option<std::time::Duration>,
) -> Result<Report, ReplanError> {
    let next = continuation(problem, plan, measured, heading_deg)?;
    let deadline = budget.map(|b| Instant::now() + b);
    Ok(pipeline::solve_within(&next, planner, deadline))
}

/// The least worst-robot distance to `targets` that any shared input (A, B) can still reach
/// from `positions` (robots with pivot separations `seps` and tumble lengths `tumbles`): one
/// second-order cone program; `None` when Clarabel does not solve it.
pub fn floor_mm(
    positions: &[Point],
    seps: &[f64],
    tumbles: &[f64],
    targets: &[Point],
) -> Option<f64> {
    closest_move(positions, (seps, tumbles), targets, None).map(|(floor, ..)| floor)
}

/// The shared input (A, B) that brings robots at `positions` nearest their `targets` by the
/// worst robot's distance (what [`floor_mm`] measures), with that distance; with `tumble` given,
/// B is that and only A is chosen. One second-order cone program; `None` when Clarabel does not
/// solve it.
fn closest_move(
    positions: &[Point],
    (seps, tumbles): (&[f64], &[f64]),
    targets: &[Point],
    tumble: Option<Point>,
) -> Option<(f64, Point, Point)> {
    let mut prog = Program::new();
    let a = prog.add_vars(2);
    let b = tumble.is_none().then(|| prog.add_vars(2));
    let r = prog.add_vars(1);
    prog.cost(r, 1.0);
    for (((p, &s), &t), q) in positions.iter().zip(seps).zip(tumbles).zip(targets) {
        let d = p - q + t * tumble.unwrap_or_else(Point::zeros);
        let axis = |k: usize, c: f64| {
            let mut terms = vec![(a + k, s)];
            terms.extend(b.map(|b| (b + k, t)));
            (terms, c)
        };
        prog.norm_le((vec![(r, 1.0)], 0.0), vec![axis(0, d.x), axis(1, d.y)]);
    }
    let sol = prog.solve();
    (sol.status == SolveStatus::Solved).then(|| {
        let at = |k: usize| Point::new(sol.x[k], sol.x[k + 1]);
        let tumble = b.map_or_else(|| tumble.unwrap_or_else(Point::zeros), at);
        (sol.x[r].max(0.0), at(a), tumble)
    })
}

/// How a Monte Carlo run is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The plan as made, executed with slip.
    Open,
    /// Measured and re-planned every few steps.
    Closed,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Open => "open",
            Mode::Closed => "closed",
        }
    }
}

/// Settings of a Monte Carlo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub slip: Slip,
    /// Runs (each open and closed). Default 100; at most [`MAX_RUNS`].
    pub runs: usize,
    /// Seed of run 0; run k draws from seed + k. Default 1.
    pub seed: u64,
    /// Steps executed between two measurements in the closed loop. Default 1.
    pub replan_every: usize,
    /// Camera noise per axis (mm). Default 0.1.
    pub camera_sigma_mm: f64,
    /// The closed loop stops once every robot is measured this close to its target (mm).
    /// Default 0.3.
    pub tolerance_mm: f64,
    /// Steps the closed loop may take, as a multiple of the plan's (plus 20). Default 3.
    pub step_budget_factor: usize,
    /// The last steps of a new plan whose slip counts against what it gains (the refits of
    /// the plan's rest absorb the correctable part of the others' slip). Default 4: in 300
    /// runs each, 2 let too many two-robot corrections start (two_robots within 1 mm 97 %);
    /// counting a pattern's whole plan instead stopped corrections early (triangle 90.7 %
    /// within floor + 0.5 mm, against 97.3 % with 4).
    pub settle_steps: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            slip: Slip::default(),
            runs: 100,
            seed: 1,
            replan_every: 1,
            camera_sigma_mm: 0.1,
            tolerance_mm: 0.3,
            step_budget_factor: 3,
            settle_steps: 4,
        }
    }
}

/// One run's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    pub run: usize,
    pub mode: Mode,
    /// Final true distance of each robot (slot order) to its target (mm).
    pub errors: Vec<f64>,
    /// [`floor_mm`] from the final true positions.
    pub floor_mm: f64,
    pub steps: usize,
    /// New plans made from measurements.
    pub replans: usize,
    /// Measurements where the plan's rest was refitted instead.
    pub refits: usize,
    /// Wall time of each re-plan (ms).
    pub replan_ms: Vec<f64>,
}

impl Run {
    pub fn worst_mm(&self) -> f64 {
        self.errors.iter().cloned().fold(0.0, f64::max)
    }
}

struct Robots {
    seps: Vec<f64>,
    tumbles: Vec<f64>,
}

impl Robots {
    fn of(plan: &Plan) -> Robots {
        Robots {
            seps: plan.robots.iter().map(|r| r.primary_separation()).collect(),
            tumbles: plan.robots.iter().map(|r| r.tumble_length).collect(),
        }
    }

    /// `primitive` executed with `slip`.
    fn slip(
        &self,
        slip: &Slip,
        rng: &mut impl Rng,
        state: &mut SwarmState,
        primitive: &crate::motion::Primitive,
    ) {
        slip.apply(rng, state, primitive, &self.seps, &self.tumbles);
    }

    fn finish(&self, run: usize, mode: Mode, state: &SwarmState, plan: &Plan) -> Run {
        let errors = state
            .positions
            .iter()
            .zip(&plan.targets)
            .map(|(p, q)| (p - q).norm())
            .collect();
        let floor = floor_mm(&state.positions, &self.seps, &self.tumbles, &plan.targets)
            .unwrap_or(f64::NAN);
        Run {
            run,
            mode,
            errors,
            floor_mm: floor,
            steps: 0,
            replans: 0,
            refits: 0,
            replan_ms: Vec::new(),
        }
    }
}

/// The open-loop run `run` of `plan`: every step with slip.
pub fn open_loop(plan: &Plan, settings: &Settings, run: usize) -> Run {
    let robots = Robots::of(plan);
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed.wrapping_add(run as u64));
    let mut state = SwarmState {
        positions: plan.starts.clone(),
        heading_deg: plan.heading_deg,
    };
    for step in &plan.schedule.steps {
        robots.slip(&settings.slip, &mut rng, &mut state, &step.primitive);
    }
    Run {
        steps: plan.schedule.len(),
        ..robots.finish(run, Mode::Open, &state, plan)
    }
}

/// The closed-loop run `run` of `plan` for `problem`: execute `replan_every` steps with slip
/// and measure (camera noise); stop when every robot is measured within the tolerance; else
/// refit the plan's rest to the measurement (its sweeps and turns, the same primitives; kept
/// as it is where that cannot be) and go on; once the plan is done, re-plan from the
/// measurement with `planner`, unless the measured error is within the tolerance of the
/// least any shared input can reach ([`floor_mm`] of the measurement). Also stop when a
/// re-plan finds no step to take or fails, when its own slip would undo what it can gain
/// ([`Slip::spread_mm`] of its slides and tumble advances, the share a shared input corrects),
/// or when the step budget is spent
/// (a plan under way is finished).
pub fn closed_loop(
    problem: &Problem,
    plan: &Plan,
    planner: &dyn Planner,
    settings: &Settings,
    run: usize,
) -> Run {
    let robots = Robots::of(plan);
    // A stream of its own, so the open and closed runs of one index see different slip.
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed.wrapping_add(run as u64) ^ 0x5eed_c105);
    let budget = settings.step_budget_factor * plan.schedule.len() + 20;
    let mut state = SwarmState {
        positions: plan.starts.clone(),
        heading_deg: plan.heading_deg,
    };
    let mut current = plan.schedule.clone();
    let (mut at, mut steps, mut replans, mut refits) = (0, 0, 0, 0);
    let mut replan_ms = Vec::new();
    // The budget bounds the steps before a new plan starts; a plan under way is finished.
    while at < current.len() {
        let end = (at + settings.replan_every.max(1)).min(current.len());
        for step in &current.steps[at..end] {
            robots.slip(&settings.slip, &mut rng, &mut state, &step.primitive);
            steps += 1;
        }
        at = end;
        let measured = measure(&mut rng, &state.positions, settings.camera_sigma_mm);
        let miss = |finals: &[Point]| {
            finals
                .iter()
                .zip(&plan.targets)
                .map(|(m, q)| (m - q).norm())
                .fold(0.0, f64::max)
        };
        let seen = miss(&measured);
        if seen <= settings.tolerance_mm {
            break;
        }
        // The plan's rest, its sweeps and turns refitted to what the camera sees (kept as it is
        // where it cannot be); a new plan once it is done.
        if at < current.len() {
            let rest = Schedule {
                steps: current.steps[at..].to_vec(),
            };
            if let Some(s) = refit_rest(problem, plan, &robots, &measured, state.heading_deg, &rest)
            {
                (current, at) = (s, 0);
                refits += 1;
            }
            continue;
        }
        // Done with the plan: stop where no shared input gets the measured positions closer
        // than the tolerance beyond what they can reach at all.
        let reachable = floor_mm(&measured, &robots.seps, &robots.tumbles, &plan.targets);
        if steps >= budget || reachable.is_some_and(|f| seen <= f + settings.tolerance_mm) {
            break;
        }
        let clock = Instant::now();
        let report = replan(problem, plan, &measured, state.heading_deg, planner, None);
        replan_ms.push(clock.elapsed().as_secs_f64() * 1e3);
        replans += 1;
        // A new plan whose own slip would undo what it gains is not worth its steps. Its sweep
        // errors are refitted away as it runs: its slides and tumble advances count. Of that
        // slip's 2n dimensions about 4 fall in the span a shared input corrects (all for two
        // robots); the rest add to the floor and are no gain to lose. The refits of the plan's
        // rest absorb the correctable part of what its steps slip but for its last few: only
        // their slip counts (`Settings::settle_steps`).
        let uncorrected = Slip {
            sigma_sweep: 0.0,
            ..settings.slip
        };
        let gain = seen - reachable.unwrap_or(0.0);
        let share = (4.0 / (2 * measured.len()) as f64).min(1.0).sqrt();
        let loss = |s: &Schedule| {
            let last = Schedule {
                steps: s.steps[s.len().saturating_sub(settings.settle_steps)..].to_vec(),
            };
            share * uncorrected.spread_mm(&last, &robots.seps, &robots.tumbles)
        };
        let report = report
            .ok()
            .and_then(|r| r.status.verified().then_some(r.plan).flatten());
        match report {
            Some(next) if !next.schedule.is_empty() && loss(&next.schedule) < gain => {
                current = next.schedule;
                at = 0;
            }
            _ => break,
        }
    }
    Run {
        steps,
        replans,
        refits,
        replan_ms,
        ..robots.finish(run, Mode::Closed, &state, plan)
    }
}

/// `rest` refitted (sweeps and turns, [`crate::plan::compact::refit_schedule`]) to make the
/// move that brings the worst robot nearest from the `measured` positions at `heading_deg`
/// (else the nearest the rest's shape comes to it, where that beats the rest as it is), if
/// the result passes verification from there.
fn refit_rest(
    problem: &Problem,
    plan: &Plan,
    robots: &Robots,
    measured: &[Point],
    heading_deg: f64,
    rest: &Schedule,
) -> Option<Schedule> {
    use crate::plan::compact::{refit_nearest, refit_schedule, Goal};
    let lim = problem.limits;
    let goal = |a, b| Goal {
        a,
        b,
        heading_deg,
        sweep_min_deg: lim.sweep_min_deg,
        sweep_max_deg: lim.sweep_max_deg,
        step_s: 1.0 / lim.step_rate_hz,
        room: None,
    };
    // The move that brings the worst robot nearest (the floor's own measure); else (a tumble
    // run's length cannot change) the rest's own tumbling and the pivot displacement that best
    // goes with it.
    let kinds = (&robots.seps[..], &robots.tumbles[..]);
    let (_, a, b) = closest_move(measured, kinds, &plan.targets, None)?;
    let schedule = refit_schedule(&goal(a, b), rest)
        .or_else(|| {
            let b = crate::sim::UnitState::new(heading_deg)
                .after_schedule(rest)
                .b;
            let (_, a, b) = closest_move(measured, kinds, &plan.targets, Some(b))?;
            refit_schedule(&goal(a, b), rest)
        })
        .or_else(|| {
            // No exact fit (a short rest has too few sweeps and turns): the nearest, where it
            // brings the worst robot closer than the rest as it is.
            let near = refit_nearest(&goal(a, b), rest)?;
            let worst = |s: &Schedule| {
                let u = crate::sim::UnitState::new(heading_deg).after_schedule(s);
                measured
                    .iter()
                    .zip(kinds.0.iter().zip(kinds.1))
                    .zip(&plan.targets)
                    .map(|((m, (&sep, &t)), q)| (m + sep * u.a + t * u.b - q).norm())
                    .fold(0.0, f64::max)
            };
            (worst(&near) < worst(rest)).then_some(near)
        })?;
    let start = SwarmState {
        positions: measured.to_vec(),
        heading_deg,
    };
    let req = crate::verify::Requirements {
        workspace: problem.workspace,
        obstacles: &problem.obstacles,
        limits: limits_from(lim, measured, &plan.robots),
        error_tolerance_mm: f64::INFINITY,
        start_region: None,
        formation_centre: None,
    };
    crate::verify::passes(&plan.robots, &start, &plan.targets, &schedule, &req).then_some(schedule)
}

/// `limits` for going on from `measured` positions of `robots`: slip may have brought robots
/// closer than the minimum distance, so they keep what is left of it, less what a pivot walk's
/// zigzag adds to a pair's relative motion (planning keeps that much more at its stations, the
/// starts among them).
fn limits_from(
    limits: crate::problem::Limits,
    measured: &[Point],
    robots: &[crate::robot::Robot],
) -> crate::problem::Limits {
    let seps = robots.iter().map(|r| r.primary_separation());
    let spread =
        seps.clone().fold(f64::NEG_INFINITY, f64::max) - seps.fold(f64::INFINITY, f64::min);
    let slack = spread.max(0.0) * crate::plan::instance::zigzag(limits.sweep_max_deg) + 1e-4;
    let left = (closest(measured) * (1.0 - 1e-6) - slack).max(0.0);
    crate::problem::Limits {
        min_distance_mm: limits.min_distance_mm.min(left),
        ..limits
    }
}

/// The smallest distance between two of `points` (infinite for fewer than two).
fn closest(points: &[Point]) -> f64 {
    (0..points.len())
        .flat_map(|i| (i + 1..points.len()).map(move |j| (i, j)))
        .map(|(i, j)| (points[i] - points[j]).norm())
        .fold(f64::INFINITY, f64::min)
}

/// A measured value's median and 95th percentile (nearest rank) and maximum.
pub fn quantiles(values: &[f64]) -> Option<(f64, f64, f64)> {
    let mut v: Vec<f64> = values.iter().cloned().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let rank = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
    Some((rank(0.5), rank(0.95), *v.last().expect("non-empty")))
}

/// What the camera sees: `positions` with noise of spread `sigma_mm` on each axis.
fn measure(rng: &mut impl Rng, positions: &[Point], sigma_mm: f64) -> Vec<Point> {
    let camera = Normal::new(0.0, sigma_mm.max(0.0)).expect("a finite spread");
    positions
        .iter()
        .map(|p| p + Point::new(camera.sample(rng), camera.sample(rng)))
        .collect()
}

/// Why a problem's Monte Carlo could not run.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StudyError {
    #[error("{problem}: no verified plan to execute ({status}: {reason})")]
    NoPlan {
        problem: String,
        status: String,
        reason: String,
    },
    #[error("{problem}: {runs} runs asked for, at most {MAX_RUNS}")]
    TooManyRuns { problem: String, runs: usize },
}

/// Plan `problem` with `planner`, then run `settings.runs` open-loop and closed-loop runs
/// (in parallel, each from its own seed), calling `done` after each pair; re-plans use
/// `planner` too.
pub fn study(
    problem: &Problem,
    planner: &dyn Planner,
    settings: &Settings,
    done: &(dyn Fn() + Sync),
) -> Result<(Plan, Vec<Run>), StudyError> {
    use rayon::prelude::*;
    if settings.runs > MAX_RUNS {
        return Err(StudyError::TooManyRuns {
            problem: problem.name.clone(),
            runs: settings.runs,
        });
    }
    let report = pipeline::solve(problem, planner);
    let plan = match (&report.plan, report.status.verified()) {
        (Some(plan), true) => plan.clone(),
        _ => {
            return Err(StudyError::NoPlan {
                problem: problem.name.clone(),
                status: report.status.to_string(),
                reason: report.reason.clone().unwrap_or_default(),
            })
        }
    };
    let runs: Vec<Run> = (0..settings.runs)
        .into_par_iter()
        .flat_map_iter(|k| {
            let pair = [
                open_loop(&plan, settings, k),
                closed_loop(problem, &plan, planner, settings, k),
            ];
            done();
            pair
        })
        .collect();
    Ok((plan, runs))
}

pub mod output;
