//! Lower bounds on a plan's duration in whole steps, valid for every schedule.
//!
//! Whatever the schedule, robot i ends at `p_i + s_i A + t_i B` (MODEL.md). Each pivot step
//! moves a unit robot at most `sin(theta_max / 2)`, so a schedule needs at least
//! `M >= |A| / sin(theta_max / 2)` pivot steps, and none only when `A = 0`; each tumble moves
//! it exactly one unit, so it needs `K >= |B|` tumbles, and none only when `B = 0`. Turns are
//! counted as zero, except that when every plan of the least count must turn, one is added
//! ([`needs_a_turn`]). Over every (A, B) the problem allows (given or designed starts, the pattern's
//! pose ranges, the start region, every robot inside the workspace at its start and at its end,
//! and the error ball of the plan being bounded), the least `K + M` is a bound on the number of
//! primitives of any plan, hence on its duration.
//!
//! The bound is found by a small branch-and-bound over the tumble count K. With
//! `g(K) = min |A|` over the allowed set with `|B| <= K` (a Clarabel solve), `M(K) =
//! ceil(g(K) / sin(theta_max / 2))`. The continuous `h(K) = K + g(K) / sin(theta_max / 2)` is
//! convex (the value function of a convex program in K) and least at the continuous optimum
//! `|B*|`, so integers are tried outward from `|B*|` until `h` alone passes the best integer
//! value found: every K not tried is pruned by that bound.
//!
//! With given starts, the robots' distance adds a floor on M: the A path must go around the
//! discs where two robots would be too close, and a pivot step moves A along an arc of at most
//! `theta_max / 2`, over a chord of at most `sin(theta_max / 2)` ([`pivot_floor`]).
//!
//! With designed starts, the robots' distance there is not convex either: each tumble count's
//! program is searched over sectors of the directions between close starts ([`kept_apart`]).
//!
//! A free rotation with a least radius makes the pose `m` (radius times the rotation's unit
//! vector) range over an annulus, which is not convex. Its rotation range is split into
//! sectors of at most [`SECTOR_DEG`]; in a sector of width w about direction `u`, `|m| >= r`
//! implies `m . u >= r cos(w / 2)`, a half-plane. The union of the sectors' convex sets holds
//! the annulus, so the least bound over the sectors is valid.

use super::choices;
use super::choices::Choice;
use super::detour;
use super::instance::Instance;
use super::pose::{min_radius, pose_bounds, start_in_region, EXACT_ERROR_SQ};
use super::turn_free::{Support, TurnFree};
use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::problem::StartRegion;
use crate::solver::{Linear, Program, SolveStatus};
use rayon::prelude::*;

/// Slack (in steps) given to the solver's accuracy before rounding up: a bound rounded down
/// by it stays valid.
const ROUNDING_SLACK: f64 = 1e-6;

/// Widest rotation sector (deg) of a free rotation with a least radius: the relaxation of
/// `|m| >= r` within it is `m . u >= r cos(15 deg)`, 3.4 % below r.
const SECTOR_DEG: f64 = 30.0;

/// A range of the pattern's rotation (deg), narrower than 180 degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sector {
    from_deg: f64,
    to_deg: f64,
}

/// The sectors a bound is taken over (`[None]` when the pose set is convex as it is), and the
/// pattern's symmetry when the sectors cover only one period of it.
fn sectors(inst: &Instance) -> (Vec<Option<Sector>>, Option<Symmetry>) {
    let rot = inst.rotation_deg;
    if rot.is_fixed() || min_radius(inst) <= 0.0 {
        return (vec![None], None);
    }
    let symmetry = symmetry(inst);
    let width = symmetry
        .as_ref()
        .map_or((rot.max - rot.min).min(360.0), |s| s.period_deg);
    let count = (width / SECTOR_DEG).ceil().max(1.0) as usize;
    let step = width / count as f64;
    let sectors = (0..count)
        .map(|k| {
            Some(Sector {
                from_deg: rot.min + k as f64 * step,
                to_deg: rot.min + (k + 1) as f64 * step,
            })
        })
        .collect();
    (sectors, symmetry)
}

/// A rotation that maps the pattern's vertices onto themselves: vertex `v` turned by
/// `period_deg` lands on vertex `image[v]`.
pub(crate) struct Symmetry {
    pub period_deg: f64,
    pub image: Vec<usize>,
}

/// The pattern's rotational symmetry by a turn of 360 / (vertex count), if it has it, its
/// rotation is free over a whole turn, and the vertex-to-robot matching may follow it (the
/// assignment is free, or the slots interchange). A choice turned by one period is then the
/// same plan as its image at the unturned pose.
pub(crate) fn symmetry(inst: &Instance) -> Option<Symmetry> {
    let v = &inst.vertices;
    let rot = inst.rotation_deg;
    if v.len() < 2
        || rot.max - rot.min < 360.0
        || !(choices::assignment_is_free(inst) || choices::interchangeable(inst))
    {
        return None;
    }
    let period_deg = 360.0 / v.len() as f64;
    let turn = heading_vector(period_deg);
    let scale = v.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let image = v
        .iter()
        .map(|p| {
            let q = Point::new(turn.x * p.x - turn.y * p.y, turn.y * p.x + turn.x * p.y);
            v.iter()
                .position(|w| (w - q).norm() <= 1e-9 * scale.max(1.0))
        })
        .collect::<Option<Vec<usize>>>()?;
    // A permutation only: with coinciding vertices the turned pattern is no relabelling.
    let mut seen = vec![false; v.len()];
    for &k in &image {
        if std::mem::replace(&mut seen[k], true) {
            return None;
        }
    }
    Some(Symmetry { period_deg, image })
}

/// `choices` and their images under every power of the symmetry, without repeats: turning a
/// choice by one period is its image at the unturned pose, so a bound over them and one
/// period of rotations covers every rotation of `choices`.
fn closure(choices: &[&Choice], symmetry: &Symmetry) -> Vec<Choice> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for &c in choices {
        let mut vertex_of = c.vertex_of.clone();
        for _ in 0..symmetry.image.len() {
            let key: (Vec<usize>, Vec<u64>) = (
                vertex_of.clone(),
                c.robots
                    .iter()
                    .flat_map(|r| [r.primary_separation().to_bits(), r.tumble_length.to_bits()])
                    .collect(),
            );
            if seen.insert(key) {
                out.push(Choice {
                    vertex_of: vertex_of.clone(),
                    ..c.clone()
                });
            }
            vertex_of = vertex_of.iter().map(|&k| symmetry.image[k]).collect();
        }
    }
    out
}

/// Why no bound could be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum BoundFailure {
    /// Clarabel certified that no (A, B) meets the constraints: no plan exists for the choice.
    Infeasible,
    /// A solve did not end cleanly; the reason.
    Solver(String),
}

/// The unit displacement limit of the bound program: `|B| <= K` for a tumble count, or the
/// continuous relaxation's objective.
#[derive(Clone, Copy)]
enum Goal {
    /// Minimise `|A| / sin(theta_max / 2) + |B|`; returns (value, |B|).
    Relaxed,
    /// Minimise `|A|` with `|B| <= k`.
    Tumbles(usize),
    /// Minimise `sign * A[axis]`: one side of the allowed A's bounding box.
    Extent { axis: usize, sign: f64 },
    /// No objective; `|B| <= k` and `|A| <= m sin(theta_max / 2)`.
    Within { k: usize, m: usize },
}

/// The least number of primitives (pivot steps plus tumbles) of any schedule that takes the
/// robots of `choice` from starts the problem allows to their vertices of a pattern pose the
/// problem allows, within squared error `error_sq` (mm^2) of them.
pub fn step_bound(inst: &Instance, choice: &Choice, error_sq: f64) -> Result<usize, BoundFailure> {
    least_step_bound(inst, &[choice], error_sq, None)?.ok_or(BoundFailure::Infeasible)
}

/// The least [`step_bound`] over `choices`; `None` when no choice admits a plan. Choices are
/// taken in the order of their continuous bounds, and the search stops at the first whose
/// continuous bound reaches the best integer bound found. `known`: the choices' continuous
/// bounds as far as they are solved (used when every choice is one piece).
pub fn least_step_bound(
    inst: &Instance,
    choices: &[&Choice],
    error_sq: f64,
    known: Option<RelaxedValues>,
) -> Result<Option<usize>, BoundFailure> {
    let (sectors, symmetry) = sectors(inst);
    let images = symmetry.map(|s| closure(choices, &s));
    let known = known.filter(|k| images.is_none() && sectors == [None] && k.len() == choices.len());
    let choices: Vec<&Choice> = match &images {
        Some(images) => images.iter().collect(),
        None => choices.to_vec(),
    };
    let pieces: Vec<Part> = choices
        .iter()
        .flat_map(|&choice| sectors.iter().map(move |&sector| Part { choice, sector }))
        .collect();
    let mut values = match known {
        Some(values) => values,
        None => RelaxedValues::of_parts(inst, &pieces, error_sq),
    };
    // Refined in order of their continuous bounds, as many at a time as there are threads:
    // each refinement is cut off at the best found before its batch, and a refinement's
    // result is exact below its cutoff, so the outcome is that of one at a time. Pieces not
    // yet solved are solved once their floor is below the best.
    let mut best: Option<usize> = None;
    let batch = rayon::current_num_threads().max(1);
    let mut done = vec![false; pieces.len()];
    loop {
        let cutoff = best.map_or(f64::INFINITY, |b| b as f64);
        // Solved, unrefined pieces that may refine below the best, by value.
        let mut open: Vec<(f64, f64, usize)> = Vec::new();
        for (k, _) in done.iter().enumerate().filter(|(_, d)| !**d) {
            match values.get(k) {
                Some(Ok((value, b_star))) if value - ROUNDING_SLACK < cutoff => {
                    open.push((*value, *b_star, k))
                }
                Some(Err(e)) if *e != BoundFailure::Infeasible => return Err(e.clone()),
                _ => {}
            }
        }
        open.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.2.cmp(&y.2)));
        // Unsolved pieces whose floor is below the next value are solved first.
        let next = values.next_floor().filter(|f| f - ROUNDING_SLACK < cutoff);
        if let Some(f) = next {
            if open.first().is_none_or(|o| f <= o.0) {
                let limit = open.first().map_or(f, |o| o.0);
                values.solve_below(inst, &pieces, limit, batch);
                continue;
            }
        }
        if open.is_empty() {
            break;
        }
        let take = open.len().min(batch);
        let cut = best.unwrap_or(usize::MAX);
        let found: Vec<Result<usize, BoundFailure>> = open[..take]
            .par_iter()
            .map(|&(_, b_star, k)| refine(inst, pieces[k], error_sq, b_star, cut))
            .collect();
        // Taken in order: one that one at a time would have skipped (past the best of those
        // before it) is dropped, its failure too.
        for (&(value, _, k), found) in open.iter().zip(found) {
            if value - ROUNDING_SLACK >= best.map_or(f64::INFINITY, |b| b as f64) {
                break;
            }
            done[k] = true;
            let found = found?;
            best = Some(best.map_or(found, |b| b.min(found)));
        }
    }
    let Some(n) = best else {
        return Ok(None);
    };
    // Every piece that n primitives may serve: one more when each of them needs a turn.
    let limit = n as f64 + ROUNDING_SLACK;
    values.solve_below(inst, &pieces, limit, 0);
    let mut tight: Vec<(usize, f64)> = Vec::new();
    for k in 0..pieces.len() {
        match values.get(k) {
            Some(Ok((v, b_star))) if v - ROUNDING_SLACK <= limit => tight.push((k, *b_star)),
            Some(Err(e)) if *e != BoundFailure::Infeasible => return Ok(Some(n)),
            _ => {}
        }
    }
    let turns = tight.len() <= AIM_PIECES
        && tight.par_iter().all(|&(k, b_star)| {
            every_tight_plan_turns(inst, pieces[k], error_sq, b_star, n).unwrap_or(false)
        });
    Ok(Some(n + usize::from(turns)))
}

/// Most pieces whose tight tumble counts are examined for a turn ([`least_step_bound`]).
const AIM_PIECES: usize = 64;

/// Whether no schedule of `part` with exactly `k` tumbles, `m` pivot steps and no turn
/// reaches the allowed set (`Ok(false)`: not shown). With designed starts the allowed set is
/// not convex (their distances); it is covered by the regions of [`open_regions`] that `m`
/// pivot steps can reach, and each is separated from what schedules without turns make
/// ([`turn_free_apart`]).
fn needs_a_turn(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    k: usize,
    m: usize,
) -> Result<bool, BoundFailure> {
    // The convex relaxation first: it holds every region.
    let mut points = Vec::new();
    if turn_free_apart(inst, part, error_sq, k, m, &[], &mut points)? {
        return Ok(true);
    }
    let limit = (m as f64 + 2.0 * ROUNDING_SLACK) / inst.pivot_cost();
    let regions = open_regions(inst, part, error_sq, Goal::Tumbles(k), limit, APART_SOLVES)?;
    if regions.len() > TURN_FREE_REGIONS || regions.iter().all(|apart| apart.is_empty()) {
        return Ok(false);
    }
    for apart in &regions {
        if !turn_free_apart(inst, part, error_sq, k, m, apart, &mut points)? {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Most regions of designed starts [`needs_a_turn`] separates one by one.
const TURN_FREE_REGIONS: usize = 8;

/// Grid points over 180 degrees of the heading in [`turn_free_apart`]'s support function.
const TURN_FREE_BINS: usize = 360;

/// Finest grid of [`turn_free_apart`]'s support function where only the grid's slack stands
/// in the way of a proof: 31 times [`TURN_FREE_BINS`].
const TURN_FREE_FINEST: usize = 11_160;

/// Most grid points times pivot steps of that support function (its table of steps holds 16
/// bytes per cell).
const TURN_FREE_CELLS: usize = 1 << 20;

/// Ratio of successive distances in [`turn_free_apart`] above which the search has stalled.
const STALLED: f64 = 0.9;

/// Most rounds of one [`turn_free_apart`] whose support is refined to a finer grid. At 6,
/// given-n3-s18 of the comparison run (`generate --kind given --n 3 --seed 1`) lost a step of
/// its bound (18.0 -> 17.5 s); 8 keeps it, at +0.6 s on that instance and no measurable cost
/// on the library or on 72 other generated instances.
const TURN_FREE_REFINES: usize = 8;

/// Most rounds of [`turn_free_apart`] before it gives up.
const TURN_FREE_ROUNDS: usize = 24;

/// Most support points [`turn_free_apart`] holds: they are points of one set, so the search
/// over one region starts from those found for the regions before.
const TURN_FREE_POINTS: usize = 96;

/// Whether no schedule of `part` with `k` tumbles, `m` pivot steps and no turn reaches the
/// allowed set (`Ok(false)`: not shown), by a hyperplane that separates the allowed set from
/// every (A, B) such schedules make ([`TurnFree`]'s support function bounds them). The
/// hyperplane is found as Gilbert's algorithm finds the distance of two convex sets: the
/// closest points of the allowed set and of the hull of the support points found so far (a
/// conic solve), the support point of the direction between them, again. The certificate
/// is a last solve: the least of the hyperplane's function over the allowed set lies above
/// the support function's bound.
fn turn_free_apart(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    k: usize,
    m: usize,
    apart: &[Apart],
    points: &mut Vec<[f64; 4]>,
) -> Result<bool, BoundFailure> {
    let tf = TurnFree {
        heading_deg: inst.heading_deg,
        sweep_min_deg: inst.limits.sweep_min_deg,
        sweep_max_deg: inst.limits.sweep_max_deg,
        m,
        k,
        bins: TURN_FREE_BINS,
    };
    let goal = Goal::Within { k, m };
    let ab = |x: &[f64], v: RegionVars| [x[v.a], x[v.a + 1], x[v.b], x[v.b + 1]];
    let dot = |l: &[f64; 4], x: &[f64; 4]| l.iter().zip(x).map(|(p, q)| p * q).sum::<f64>();
    // The support at l; where only the grid's slack keeps it from below `level`, again on a
    // grid fine enough (the slack is proportional to the spacing), skipping the states this
    // grid's bounds put below the level.
    let finest = (TURN_FREE_CELLS / m.max(1)).clamp(TURN_FREE_BINS, TURN_FREE_FINEST);
    let support = |l: &[f64; 4], level: f64, refine: bool| {
        let (la, lb) = (Point::new(l[0], l[1]), Point::new(l[2], l[3]));
        let point = |s: &Support| [s.a.x, s.a.y, s.b.x, s.b.y];
        let s = tf.support(la, lb)?;
        let room = level - ROUNDING_SLACK - (s.upper - s.slack);
        if !refine || s.upper < level - ROUNDING_SLACK || room <= 0.0 {
            return Some((s.upper, point(&s)));
        }
        let coarse = tf.to_go(la, lb)?;
        let (mut best, mut ratio) = ((s.upper, point(&s)), 1);
        let (mut slack, mut room) = (s.slack, room);
        loop {
            // Odd multiples of this grid, each finer one pruned by this grid's bounds.
            // At most three times finer at once: a finer grid often finds a path above the
            // level, and then no finer one is needed.
            let wanted = ratio * ((slack / (0.7 * room)).ceil() as usize).max(2);
            ratio = (wanted | 1).clamp(ratio + 2, 3 * ratio);
            if ratio * tf.bins > finest {
                return Some(best);
            }
            let fine = TurnFree {
                bins: ratio * tf.bins,
                ..tf.clone()
            };
            let f = fine.support_below(la, lb, Some((level - ROUNDING_SLACK, &coarse)))?;
            // A schedule of its own unless every path was skipped.
            if f.sweeps_deg.len() == m {
                best = (f.upper, point(&f));
            } else {
                best.0 = f.upper;
            }
            room = level - ROUNDING_SLACK - (f.upper - f.slack);
            if f.upper < level - ROUNDING_SLACK || room <= 0.0 {
                return Some(best);
            }
            slack = f.slack;
        }
    };
    let (prog, vars) = region_program(inst, part, error_sq, goal, apart);
    let sol = inst.solve_substituted(&prog);
    let x0 = match sol.status {
        SolveStatus::Solved => ab(&sol.x, vars),
        SolveStatus::Infeasible => return Ok(true),
        _ => return Err(BoundFailure::Solver(sol.detail)),
    };
    let norm0 = dot(&x0, &x0).sqrt();
    let first = if norm0 > 1e-9 {
        x0.map(|c| c / norm0)
    } else {
        [1.0, 0.0, 0.0, 0.0]
    };
    if points.is_empty() {
        let Some((_, y)) = support(&first, f64::NEG_INFINITY, false) else {
            return Ok(false);
        };
        points.push(y);
    }
    let (mut last_dist, mut refines) = (f64::INFINITY, 0);
    for round in 0..TURN_FREE_ROUNDS {
        let (mut prog, vars) = region_program(inst, part, error_sq, goal, apart);
        let mu = prog.add_vars(points.len());
        let t = prog.add_vars(1);
        (0..points.len()).for_each(|i| prog.ge(vec![(mu + i, 1.0)], 0.0));
        prog.eq((0..points.len()).map(|i| (mu + i, 1.0)).collect(), 1.0);
        let at = [vars.a, vars.a + 1, vars.b, vars.b + 1];
        let parts = (0..4)
            .map(|c| {
                let mut e: Linear = vec![(at[c], 1.0)];
                e.extend(points.iter().enumerate().map(|(i, y)| (mu + i, -y[c])));
                (e, 0.0)
            })
            .collect();
        prog.norm_le((vec![(t, 1.0)], 0.0), parts);
        prog.cost(t, 1.0);
        let sol = inst.solve_substituted(&prog);
        match sol.status {
            SolveStatus::Solved => {}
            // The hull is never empty: the allowed set is.
            SolveStatus::Infeasible => return Ok(true),
            _ => return Ok(false),
        }
        let x = ab(&sol.x, vars);
        let mut y = [0.0; 4];
        for (i, p) in points.iter().enumerate() {
            (0..4).for_each(|c| y[c] += sol.x[mu + i] * p[c]);
        }
        let gap: [f64; 4] = std::array::from_fn(|c| x[c] - y[c]);
        let dist = dot(&gap, &gap).sqrt();
        if dist < 1e-7 {
            return Ok(false);
        }
        let l = gap.map(|c| c / dist);
        // A finer grid only once the distance stalls (or at the last round), and a few
        // times: before, the direction is still far from a separating one.
        let stalled = dist > STALLED * last_dist || round + 1 == TURN_FREE_ROUNDS;
        let refine = stalled && refines < TURN_FREE_REFINES;
        refines += usize::from(refine);
        last_dist = dist;
        let Some((upper, y_new)) = support(&l, dot(&l, &x), refine) else {
            return Ok(false);
        };
        if upper < dot(&l, &x) - ROUNDING_SLACK {
            // The certificate: the least of l over the allowed set, below the support's
            // bound (again at that level where the solver's least is a little lower).
            let (mut prog, vars) = region_program(inst, part, error_sq, goal, apart);
            for (c, &i) in [vars.a, vars.a + 1, vars.b, vars.b + 1].iter().enumerate() {
                prog.cost(i, l[c]);
            }
            let sol = inst.solve_substituted(&prog);
            let least = match sol.status {
                SolveStatus::Solved => dot(&l, &ab(&sol.x, vars)),
                SolveStatus::Infeasible => return Ok(true),
                _ => return Ok(false),
            };
            // A solve to reduced accuracy (Clarabel's AlmostSolved: gaps and residuals
            // within 5e-5 and 1e-4) is trusted a thousandth less.
            let margin = if sol.detail == "Solved" {
                ROUNDING_SLACK
            } else {
                1e-3 * (1.0 + least.abs())
            };
            let least = least - margin;
            if upper < least {
                return Ok(true);
            }
            let again = support(&l, least + ROUNDING_SLACK, true).map(|s| s.0);
            return Ok(again.is_some_and(|upper| upper < least));
        }
        if points.len() >= TURN_FREE_POINTS {
            return Ok(false);
        }
        points.push(y_new);
    }
    Ok(false)
}

/// Whether every schedule of `part` with `n` primitives (pivot steps and tumbles) has a
/// turn: each tumble count `k` at which `n` primitives suffice is ruled out without turns
/// ([`needs_a_turn`]). The counts are scanned outward from the continuous optimum's `b_star`
/// while h(K), convex in K, stays at most `n`. `Ok(false)`: not shown.
fn every_tight_plan_turns(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    b_star: f64,
    n: usize,
) -> Result<bool, BoundFailure> {
    // A robot with another pivot mode moves A by other lengths.
    if part
        .choice
        .robots
        .iter()
        .any(|r| r.pivot_separations.len() != 1)
    {
        return Ok(false);
    }
    let floor = pivot_floor(inst, part, error_sq)?;
    // Whether k tumbles are ruled out at n primitives, and whether h(k) passed n.
    let check = |k: usize| -> Result<(bool, bool), BoundFailure> {
        let Some((total, h)) = tumble_total(inst, part, error_sq, floor, k, n + 1)? else {
            return Ok((true, false));
        };
        let past = h - ROUNDING_SLACK > n as f64;
        Ok((
            total > n || needs_a_turn(inst, part, error_sq, k, n - k)?,
            past,
        ))
    };
    let below = ((b_star - ROUNDING_SLACK).floor().max(0.0) as usize).min(n);
    for k in (0..=below).rev() {
        let (ruled_out, past) = check(k)?;
        if !ruled_out {
            return Ok(false);
        }
        if past {
            break;
        }
    }
    for k in below + 1..=n {
        let (ruled_out, past) = check(k)?;
        if !ruled_out {
            return Ok(false);
        }
        if past {
            break;
        }
    }
    Ok(true)
}

/// The continuous bounds of a list of choices ([`relaxed_values`]), solved lazily: each
/// choice has a closed-form floor ([`pivot_bound`]) below its value, and only the choices
/// whose floor is below a limit are solved (in parallel).
#[derive(Debug, Clone)]
pub struct RelaxedValues {
    values: Vec<Option<Result<(f64, f64), BoundFailure>>>,
    floors: Vec<f64>,
    /// Unsolved choices, by floor (then index).
    pending: std::collections::VecDeque<usize>,
    error_sq: f64,
}

impl RelaxedValues {
    /// The bounds of `choices` within squared error `error_sq`, none solved yet.
    pub fn new(inst: &Instance, choices: &[&Choice], error_sq: f64) -> Self {
        let floors: Vec<f64> = choices
            .par_iter()
            .map(|c| {
                if error_sq <= EXACT_ERROR_SQ {
                    pivot_bound(inst, c)
                } else {
                    0.0
                }
            })
            .collect();
        let mut order: Vec<usize> = (0..choices.len()).collect();
        order.sort_by(|&a, &b| floors[a].total_cmp(&floors[b]).then(a.cmp(&b)));
        RelaxedValues {
            values: vec![None; choices.len()],
            floors,
            pending: order.into(),
            error_sq,
        }
    }

    /// Every piece solved at once (no floors).
    fn of_parts(inst: &Instance, parts: &[Part], error_sq: f64) -> Self {
        let values = parts
            .par_iter()
            .map(|&part| Some(relaxed_value(inst, part, error_sq)))
            .collect();
        RelaxedValues {
            values,
            floors: vec![0.0; parts.len()],
            pending: Default::default(),
            error_sq,
        }
    }

    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Choice `k`'s bound, if solved.
    pub fn get(&self, k: usize) -> Option<&Result<(f64, f64), BoundFailure>> {
        self.values[k].as_ref()
    }

    /// The least floor of the unsolved choices.
    pub fn next_floor(&self) -> Option<f64> {
        self.pending.front().map(|&k| self.floors[k])
    }

    /// Solve every unsolved choice whose floor is at most `limit`, and at least `at_least`
    /// of them (the lowest floors first); returns the indices solved.
    pub(crate) fn solve_below<P: Piece>(
        &mut self,
        inst: &Instance,
        choices: &[P],
        limit: f64,
        at_least: usize,
    ) -> Vec<usize> {
        let mut take = Vec::new();
        while let Some(&k) = self.pending.front() {
            if self.floors[k] > limit && take.len() >= at_least {
                break;
            }
            take.push(k);
            self.pending.pop_front();
        }
        let error_sq = self.error_sq;
        let solved: Vec<_> = take
            .par_iter()
            .map(|&k| relaxed_value(inst, choices[k].part(), error_sq))
            .collect();
        for (&k, v) in take.iter().zip(solved) {
            self.values[k] = Some(v);
        }
        take
    }
}

/// What [`RelaxedValues`] solves: a choice (one piece, no sector) or a piece.
pub(crate) trait Piece: Sync {
    fn part(&self) -> Part<'_>;
}

impl Piece for &Choice {
    fn part(&self) -> Part<'_> {
        Part {
            choice: self,
            sector: None,
        }
    }
}

impl Piece for Part<'_> {
    fn part(&self) -> Part<'_> {
        *self
    }
}

/// Each choice's continuous bound (in parallel) without rotation sectors: the least `|A| /
/// sin(theta_max / 2) + |B|` (steps) over what it allows within squared error `error_sq`,
/// and `|B|` there. It never exceeds the choice's least continuous time (the planners'
/// model only adds constraints and splits legs).
pub fn relaxed_values(
    inst: &Instance,
    choices: &[&Choice],
    error_sq: f64,
) -> Vec<Result<(f64, f64), BoundFailure>> {
    choices
        .par_iter()
        .map(|c| relaxed_value(inst, c.part(), error_sq))
        .collect()
}

/// A closed-form lower bound on [`relaxed_values`] (exact plans only): `w |A|` at the least
/// `|A|` the robots' pairwise offsets allow. With equal tumble lengths, `c - t B` is common
/// to all robots, so robots i and j differ only by `r (w_i - w_j) - (s_i - s_j) A` with
/// `w_k` the turned unit vertex; their starts' boxes (a given start, the start region's
/// bounding box within the walls) bound that difference per axis, and so each axis of A to
/// an interval (the pattern's scale relaxed to its range pair by pair). `INFINITY` when the
/// intervals exclude every A; zero where nothing closed-form applies (a free rotation,
/// unequal tumble lengths).
pub fn pivot_bound(inst: &Instance, choice: &Choice) -> f64 {
    let rot = inst.rotation_deg;
    let robots = &choice.robots;
    let t0 = robots.first().map_or(0.0, |r| r.tumble_length);
    if !rot.is_fixed() || robots.iter().any(|r| (r.tumble_length - t0).abs() > 1e-12) {
        return 0.0;
    }
    let u = heading_vector(rot.min);
    let (r_lo, r_hi) = (min_radius(inst), inst.radius.max);
    // Each start's box per axis.
    let boxes: Vec<[(f64, f64); 2]> = robots
        .iter()
        .enumerate()
        .map(|(i, robot)| {
            let h = Instance::rest_limit(inst.workspace, robot);
            let h = [h.x, h.y];
            match (inst.slots[i].start, inst.start_region) {
                (Some(p0), _) => [(p0.x, p0.x), (p0.y, p0.y)],
                (None, Some(region)) => {
                    let (lo, hi) = match region {
                        StartRegion::Rectangle { min, max } => (min, max),
                        StartRegion::Segment { from, to } => (
                            Point::new(from.x.min(to.x), from.y.min(to.y)),
                            Point::new(from.x.max(to.x), from.y.max(to.y)),
                        ),
                    };
                    [
                        (lo.x.max(-h[0]), hi.x.min(h[0])),
                        (lo.y.max(-h[1]), hi.y.min(h[1])),
                    ]
                }
                (None, None) => [(-h[0], h[0]), (-h[1], h[1])],
            }
        })
        .collect();
    let turned: Vec<Point> = choice
        .vertex_of
        .iter()
        .map(|&k| super::instance::similar(u, inst.vertices[k]))
        .collect();
    let mut least = [0.0f64; 2];
    for axis in 0..2 {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..robots.len() {
            for j in i + 1..robots.len() {
                let ds = robots[i].primary_separation() - robots[j].primary_separation();
                let d = turned[i][axis] - turned[j][axis];
                let (rd_lo, rd_hi) = ((r_lo * d).min(r_hi * d), (r_lo * d).max(r_hi * d));
                // ds A = r d - (p_i - p_j), p_i - p_j within the boxes' difference.
                let (bi, bj) = (boxes[i][axis], boxes[j][axis]);
                let (v_lo, v_hi) = (rd_lo - (bi.1 - bj.0), rd_hi - (bi.0 - bj.1));
                if ds.abs() < 1e-12 {
                    if v_lo > 1e-9 || v_hi < -1e-9 {
                        return f64::INFINITY;
                    }
                    continue;
                }
                let (a, b) = (v_lo / ds, v_hi / ds);
                lo = lo.max(a.min(b));
                hi = hi.min(a.max(b));
            }
        }
        if lo > hi + 1e-9 {
            return f64::INFINITY;
        }
        least[axis] = if lo > 0.0 {
            lo
        } else if hi < 0.0 {
            -hi
        } else {
            0.0
        };
    }
    // Slack for the solver's tolerances: the bound must not exceed the solved value.
    (inst.pivot_cost() * least[0].hypot(least[1]) * (1.0 - 1e-6) - 1e-6).max(0.0)
}

/// One convex piece of a choice's allowed set: the choice, and its rotation sector if any.
#[derive(Clone, Copy)]
pub(crate) struct Part<'a> {
    choice: &'a Choice,
    sector: Option<Sector>,
}

/// The integer search over tumble counts for one choice, from the continuous optimum's |B*|;
/// a result at or above `cutoff` may be reported as `cutoff`.
fn refine(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    b_star: f64,
    cutoff: usize,
) -> Result<usize, BoundFailure> {
    let floor = pivot_floor(inst, part, error_sq)?;
    let steps = |k: usize, best: usize| tumble_total(inst, part, error_sq, floor, k, best);
    let mut best = cutoff;
    let below = (b_star - ROUNDING_SLACK).floor().max(0.0) as usize;
    // Downward from |B*|: h grows as K falls; an infeasible K makes every smaller one so.
    for k in (0..=below).rev() {
        let Some((total, h)) = steps(k, best)? else {
            break;
        };
        best = best.min(total);
        if h - ROUNDING_SLACK >= best as f64 {
            break;
        }
    }
    // Upward: h grows with K beyond |B*|, and K alone bounds the total.
    let mut k = below + 1;
    while k < best {
        if let Some((total, h)) = steps(k, best)? {
            best = best.min(total);
            if h - ROUNDING_SLACK >= best as f64 {
                break;
            }
        }
        k += 1;
    }
    if best == usize::MAX {
        // |B*| was feasible, so some K above it is too: only solver trouble lands here.
        return Err(BoundFailure::Solver("no tumble count was feasible".into()));
    }
    Ok(best)
}

/// For `k` tumbles: (primitives, h(K)), the primitives kept apart where they would be below
/// `best` (at or above it they may be reported as they are); `None` when `k` tumbles cannot
/// reach the allowed set. `floor`: [`pivot_floor`].
fn tumble_total(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    floor: f64,
    k: usize,
    best: usize,
) -> Result<Option<(usize, f64)>, BoundFailure> {
    let w = inst.pivot_cost();
    let root = match solve(inst, part, error_sq, Goal::Tumbles(k)) {
        Ok(root) => root,
        Err(BoundFailure::Infeasible) => return Ok(None),
        Err(e) => return Err(e),
    };
    let total = |g: f64| k + ((w * g).max(floor) - ROUNDING_SLACK).ceil().max(0.0) as usize;
    // h of the convex relaxation, convex in K, prunes the K not tried.
    let h = k as f64 + (w * root.value).max(floor);
    if total(root.value) >= best {
        return Ok(Some((total(root.value), h)));
    }
    let enough = best.saturating_sub(k) as f64 / w;
    match kept_apart(
        inst,
        part,
        error_sq,
        Goal::Tumbles(k),
        root,
        enough,
        APART_SOLVES,
    ) {
        Ok((g, _)) => Ok(Some((total(g), h))),
        Err(BoundFailure::Infeasible) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Least pivot steps of any plan of `part` that keeps every pair of robots apart: with given
/// starts and equal tumble lengths, robots i and j are closer than d exactly while A is in
/// the open disc of radius `d / |s_i - s_j|` about `-(p_i - p_j) / (s_i - s_j)` (MODEL.md).
/// A pivot step carries A along an arc of radius 1/2 through theta: of length `theta / 2`,
/// over a chord of `sin(theta / 2)` that lies within its sagitta `(1 - cos(theta / 2)) / 2`
/// of the arc. So the A path, at most `M theta_max / 2` long, goes from 0 around those discs
/// to the final A, and the polyline of its chords, at most `M sin(theta_max / 2)` long,
/// around the discs shrunk by the largest sagitta; the larger of the two floors holds. That
/// A lies in the allowed set's bounding box, within `rho` of its centre `c`; with the discs
/// shrunk by `rho` more, either path continued straight to `c` avoids them, so it is at
/// least the shortest such path to `c` less `rho`. Zero without given starts or without a
/// distance to keep.
fn pivot_floor(inst: &Instance, part: Part, error_sq: f64) -> Result<f64, BoundFailure> {
    let d = inst.limits.min_distance_mm;
    let starts: Option<Vec<Point>> = inst.slots.iter().map(|s| s.start).collect();
    let Some(starts) = starts.filter(|_| d > 0.0) else {
        return Ok(0.0);
    };
    let robots = &part.choice.robots;
    let mut discs = Vec::new();
    for i in 0..robots.len() {
        for j in i + 1..robots.len() {
            let ds = robots[i].primary_separation() - robots[j].primary_separation();
            let dt = robots[i].tumble_length - robots[j].tumble_length;
            if ds.abs() > 1e-9 && dt.abs() <= 1e-12 * robots[i].tumble_length.abs().max(1.0) {
                discs.push((-(starts[i] - starts[j]) / ds, d / ds.abs()));
            }
        }
    }
    if discs.is_empty() {
        return Ok(0.0);
    }
    let mut side = [0.0; 4];
    for (k, slot) in side.iter_mut().enumerate() {
        let (axis, sign) = (k / 2, if k % 2 == 0 { 1.0 } else { -1.0 });
        *slot = solve(inst, part, error_sq, Goal::Extent { axis, sign })?.value;
    }
    let centre = Point::new(0.5 * (side[0] + side[1]), 0.5 * (side[2] + side[3]));
    let rho = 0.5 * (side[1] - side[0]).hypot(side[3] - side[2]) + ROUNDING_SLACK;
    let path = |less: f64| {
        let shrunk: Vec<(Point, f64)> = discs
            .iter()
            .filter(|&&(_, r)| r > rho + less)
            .map(|&(c, r)| (c, r - rho - less))
            .collect();
        detour::shortest_path_around_discs(Point::zeros(), centre, &shrunk) - rho
    };
    let half_sweep = 0.5 * inst.limits.sweep_max_deg.to_radians();
    let arcs = path(0.0) / half_sweep;
    let chords = path(inst.zigzag()) / half_sweep.sin();
    Ok(arcs.max(chords).max(0.0))
}

/// Pairs of robots `(i, j)` with designed starts and the unit direction of `p_i - p_j` on
/// which a bound program's search over start distances ([`kept_apart`]) put them.
pub type Sides = Vec<(usize, usize, Point)>;

/// The sides on which `choice`'s bound program puts its pairs of robots whose designed starts
/// would otherwise be too close (empty when no pair binds), and the least value found with
/// them kept apart (a bound, steps). A continuous solve linearised there starts from the
/// bound's global choice of sides rather than from its own first solution's. The search stops
/// early once its value reaches `enough` (then the value is at least `enough`).
pub fn start_sides(inst: &Instance, choice: &Choice, enough: f64) -> Option<(f64, Sides)> {
    let part = choice.part();
    let goal = Goal::Relaxed;
    let root = solve(inst, part, 0.0, goal).ok()?;
    kept_apart(inst, part, 0.0, goal, root, enough, SIDES_SOLVES).ok()
}

/// A choice's (or piece's) least `|A| / sin(theta_max / 2) + |B|` (steps) and `|B|` there.
fn relaxed_value(inst: &Instance, part: Part, error_sq: f64) -> Result<(f64, f64), BoundFailure> {
    solve(inst, part, error_sq, Goal::Relaxed).map(|r| (r.value, r.b_norm))
}

/// Most conic solves of one search over the robots' start distances ([`kept_apart`]); past
/// it, the least value of the regions still open is the bound (valid, less tight).
const APART_SOLVES: usize = 40;

/// Most conic solves of the search for [`start_sides`]: sides to start a local solve from.
const SIDES_SOLVES: usize = 12;

/// Two robots with designed starts keep the minimum distance `d` there: `v = p_i - p_j` has
/// `|v| >= d`, which is not convex. Within a sector of directions of v from `from_deg` to
/// `to_deg` (narrower than 180 degrees), it implies the half-plane `v . mid >= d cos(w / 2)`,
/// and the sectors of a pair cover every direction: a branch-and-bound over them gives the
/// least value over starts that keep every distance.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Apart {
    i: usize,
    j: usize,
    from_deg: f64,
    to_deg: f64,
}

/// One region of a bound program: its pairs' sectors and its solution.
struct Region {
    apart: Vec<Apart>,
    value: f64,
    b_norm: f64,
    starts: Vec<Point>,
}

/// One bound program as it is (the robots' start distances left out: a convex relaxation).
fn solve(inst: &Instance, part: Part, error_sq: f64, goal: Goal) -> Result<Region, BoundFailure> {
    solve_region(inst, part, error_sq, goal, &[])
}

/// The least value of the bound program whose convex relaxation `root` is, over starts that
/// keep every pair of robots (not both given) the minimum distance apart: a best-first
/// branch-and-bound over the sectors of their directions ([`Apart`]). It stops once the least
/// open region's value reaches `enough` or after `max_solves` solves, with that value
/// (a bound); and the sides of the least region's pairs.
fn kept_apart(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    goal: Goal,
    root: Region,
    enough: f64,
    max_solves: usize,
) -> Result<(f64, Sides), BoundFailure> {
    let d = kept_distance(inst);
    let pairs = designed_pairs(inst);
    if d <= 0.0 || pairs.is_empty() {
        return Ok((root.value, Vec::new()));
    }
    let floor = root.value;
    let mut open = vec![root];
    let mut solves = 1;
    loop {
        // The least open region: its value is a bound over every region.
        let Some(k) = (0..open.len()).min_by(|&a, &b| open[a].value.total_cmp(&open[b].value))
        else {
            return Err(BoundFailure::Infeasible);
        };
        let region = open.swap_remove(k);
        let worst = closest_pair(&region, &pairs, d);
        let Some(pair) = worst.filter(|_| solves < max_solves && region.value < enough) else {
            let sides = (region.apart.iter())
                .map(|a| {
                    let v = region.starts[a.i] - region.starts[a.j];
                    let dir = if v.norm() > 1e-9 {
                        v / v.norm()
                    } else {
                        heading_vector(0.5 * (a.from_deg + a.to_deg))
                    };
                    (a.i, a.j, dir)
                })
                .collect();
            return Ok((region.value.max(floor), sides));
        };
        let (children, count) = children(inst, part, error_sq, goal, &region, pair)?;
        solves += count;
        open.extend(children);
    }
}

/// The pairs of robots whose starts a bound program designs (not both given).
fn designed_pairs(inst: &Instance) -> Vec<(usize, usize)> {
    let n = inst.n();
    (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .filter(|&(i, j)| inst.slots[i].start.is_none() || inst.slots[j].start.is_none())
        .collect()
}

/// The pair of `pairs` whose starts `region` puts closest, when closer than `d`, and their
/// offset.
fn closest_pair(
    region: &Region,
    pairs: &[(usize, usize)],
    d: f64,
) -> Option<(usize, usize, Point)> {
    pairs
        .iter()
        .map(|&(i, j)| (i, j, region.starts[i] - region.starts[j]))
        .filter(|(_, _, v)| v.norm() < d - 1e-6)
        .min_by(|x, y| x.2.norm().total_cmp(&y.2.norm()))
}

/// `region` split over the sectors of pair (i, j) ([`split`]) at its offset `v`: the children
/// that are feasible, and how many solves that took.
fn children(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    goal: Goal,
    region: &Region,
    (i, j, v): (usize, usize, Point),
) -> Result<(Vec<Region>, usize), BoundFailure> {
    let towards = if v.norm() > 1e-9 {
        v.y.atan2(v.x).to_degrees()
    } else {
        0.0
    };
    let sectors = split(&region.apart, i, j, towards);
    let mut out = Vec::with_capacity(sectors.len());
    for &sector in &sectors {
        let mut apart: Vec<Apart> = (region.apart.iter())
            .filter(|a| (a.i, a.j) != (i, j))
            .copied()
            .collect();
        apart.push(sector);
        match solve_region(inst, part, error_sq, goal, &apart) {
            Ok(child) => out.push(child),
            Err(BoundFailure::Infeasible) => {}
            Err(e) => return Err(e),
        }
    }
    Ok((out, sectors.len()))
}

/// The regions of the bound program `goal` (their pairs' sectors) that may hold a point of
/// value below `limit` whose designed starts keep every distance: [`kept_apart`]'s search,
/// depth first, keeping each region it does not split (every pair apart, or the budget of
/// `max_solves` solves spent) and dropping those at or above `limit`. Together they hold every
/// such point.
fn open_regions(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    goal: Goal,
    limit: f64,
    max_solves: usize,
) -> Result<Vec<Vec<Apart>>, BoundFailure> {
    let d = kept_distance(inst);
    let pairs = designed_pairs(inst);
    let root = match solve_region(inst, part, error_sq, goal, &[]) {
        Ok(root) => root,
        Err(BoundFailure::Infeasible) => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let mut todo = vec![root];
    let mut kept = Vec::new();
    let mut solves = 1;
    while let Some(region) = todo.pop() {
        if region.value >= limit {
            continue;
        }
        let worst = closest_pair(&region, &pairs, d);
        let Some(pair) = worst.filter(|_| d > 0.0 && solves < max_solves) else {
            kept.push(region.apart);
            continue;
        };
        let (children, count) = children(inst, part, error_sq, goal, &region, pair)?;
        solves += count;
        todo.extend(children);
    }
    Ok(kept)
}

/// The sectors that replace pair (i, j)'s sector in `apart` (the whole turn when it has
/// none), split at the direction `towards_deg` of its offending offset: four quarters from
/// it, or two halves of the sector (at its middle when the direction is near an edge).
fn split(apart: &[Apart], i: usize, j: usize, towards_deg: f64) -> Vec<Apart> {
    let sector = |from_deg: f64, to_deg: f64| Apart {
        i,
        j,
        from_deg,
        to_deg,
    };
    match apart.iter().find(|a| (a.i, a.j) == (i, j)) {
        None => (0..4)
            .map(|q| {
                let from = towards_deg + 90.0 * q as f64;
                sector(from, from + 90.0)
            })
            .collect(),
        Some(a) => {
            let w = a.to_deg - a.from_deg;
            let at = a.from_deg + (towards_deg - a.from_deg).rem_euclid(360.0);
            let at = if at > a.from_deg + 0.2 * w && at < a.to_deg - 0.2 * w {
                at
            } else {
                a.from_deg + 0.5 * w
            };
            vec![sector(a.from_deg, at), sector(at, a.to_deg)]
        }
    }
}

/// A vector `v` (`dot(x, y)` its linear form `x v_x + y v_y`) in the sector of directions
/// from `from_deg` to `to_deg` (narrower than 180 degrees) with `|v| >= radius`, relaxed to
/// `cross(u1, v) >= 0`, `cross(v, u2) >= 0` and `v . mid >= radius cos(w / 2)`.
fn in_sector(
    prog: &mut Program,
    dot: impl Fn(f64, f64) -> Linear,
    from_deg: f64,
    to_deg: f64,
    radius: f64,
) {
    let (u1, u2) = (heading_vector(from_deg), heading_vector(to_deg));
    let mid = heading_vector(0.5 * (from_deg + to_deg));
    let half_width = 0.5 * (to_deg - from_deg).to_radians();
    prog.ge(dot(-u1.y, u1.x), 0.0);
    prog.ge(dot(u2.y, -u2.x), 0.0);
    prog.ge(dot(mid.x, mid.y), radius * half_width.cos());
}

/// The minimum distance between robots as verification applies it, less the solver's slack.
fn kept_distance(inst: &Instance) -> f64 {
    inst.limits.min_distance_mm * (1.0 - 1e-9) - 1e-9
}

/// One bound program: variables A, |A|, B, |B|, centre, pose, starts, errors; the pairs in
/// `apart` kept within their sectors.
fn solve_region(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    goal: Goal,
    apart: &[Apart],
) -> Result<Region, BoundFailure> {
    let (prog, vars) = region_program(inst, part, error_sq, goal, apart);
    let RegionVars { a, b, p } = vars;
    let n = inst.n();
    let sol = inst.solve_substituted(&prog);
    match sol.status {
        SolveStatus::Solved => {
            let norm = |i: usize| sol.x[i].hypot(sol.x[i + 1]);
            let value = match goal {
                Goal::Relaxed => inst.pivot_cost() * norm(a) + norm(b),
                Goal::Tumbles(_) => norm(a),
                Goal::Extent { axis, .. } => sol.x[a + axis],
                Goal::Within { .. } => 0.0,
            };
            Ok(Region {
                apart: apart.to_vec(),
                value,
                b_norm: norm(b),
                starts: (0..n)
                    .map(|i| Point::new(sol.x[p + 2 * i], sol.x[p + 2 * i + 1]))
                    .collect(),
            })
        }
        SolveStatus::Infeasible => Err(BoundFailure::Infeasible),
        _ => Err(BoundFailure::Solver(sol.detail)),
    }
}

/// Where a bound program keeps A, B and the starts.
#[derive(Debug, Clone, Copy)]
struct RegionVars {
    a: usize,
    b: usize,
    p: usize,
}

/// The program [`solve_region`] solves.
fn region_program(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    goal: Goal,
    apart: &[Apart],
) -> (Program, RegionVars) {
    let choice = part.choice;
    let n = inst.n();
    let mut prog = Program::new();
    let (a, ta, b, tb) = (
        prog.add_vars(2),
        prog.add_vars(1),
        prog.add_vars(2),
        prog.add_vars(1),
    );
    let (c, m, p, e) = (
        prog.add_vars(2),
        prog.add_vars(2),
        prog.add_vars(2 * n),
        prog.add_vars(2 * n),
    );
    let var = |i: usize| -> Linear { vec![(i, 1.0)] };
    prog.norm_le((var(ta), 0.0), vec![(var(a), 0.0), (var(a + 1), 0.0)]);
    prog.norm_le((var(tb), 0.0), vec![(var(b), 0.0), (var(b + 1), 0.0)]);
    match goal {
        Goal::Relaxed => {
            prog.cost(ta, inst.pivot_cost());
            prog.cost(tb, 1.0);
        }
        Goal::Tumbles(k) => {
            prog.cost(ta, 1.0);
            prog.le(var(tb), k as f64);
        }
        Goal::Extent { axis, sign } => prog.cost(a + axis, sign),
        Goal::Within { k, m } => {
            prog.le(var(tb), k as f64);
            prog.le(var(ta), m as f64 / inst.pivot_cost());
        }
    }
    if error_sq <= EXACT_ERROR_SQ {
        (0..2 * n).for_each(|k| prog.eq(var(e + k), 0.0));
    } else {
        let parts = (0..2 * n).map(|k| (var(e + k), 0.0)).collect();
        prog.norm_le((Vec::new(), error_sq.sqrt() * (1.0 + 1e-6) + 1e-6), parts);
    }
    for (i, robot) in choice.robots.iter().enumerate() {
        let hi = Instance::rest_limit(inst.workspace, robot);
        let vk = inst.vertices[choice.vertex_of[i]];
        let (s, t) = (robot.primary_separation(), robot.tumble_length);
        let (px, py) = (p + 2 * i, p + 2 * i + 1);
        for axis in 0..2 {
            let h = if axis == 0 { hi.x } else { hi.y };
            prog.bound(p + 2 * i + axis, -h, h);
            let fin: Linear = vec![(p + 2 * i + axis, 1.0), (a + axis, s), (b + axis, t)];
            prog.bound_expr(fin.clone(), -h, h);
            // The end is the pattern plus the error: c + M(m) v_k + e_i.
            let mut eq = fin;
            eq.extend([(c + axis, -1.0), (e + 2 * i + axis, -1.0)]);
            if axis == 0 {
                eq.extend([(m, -vk.x), (m + 1, vk.y)]);
            } else {
                eq.extend([(m, -vk.y), (m + 1, -vk.x)]);
            }
            prog.eq(eq, 0.0);
        }
        match (inst.slots[i].start, inst.start_region) {
            (Some(p0), _) => {
                prog.eq(var(px), p0.x);
                prog.eq(var(py), p0.y);
            }
            (None, Some(region)) => start_in_region(&mut prog, region, px, py, -hi, hi),
            (None, None) => {}
        }
    }
    prog.bound(c, inst.centre.x.min, inst.centre.x.max);
    prog.bound(c + 1, inst.centre.y.min, inst.centre.y.max);
    pose_bounds(inst, &mut prog, m);
    if let Some(sector) = part.sector {
        let pose = |x: f64, y: f64| -> Linear { vec![(m, x), (m + 1, y)] };
        in_sector(
            &mut prog,
            pose,
            sector.from_deg,
            sector.to_deg,
            min_radius(inst),
        );
    }
    let d = kept_distance(inst);
    for sector in apart {
        let (pi, pj) = (p + 2 * sector.i, p + 2 * sector.j);
        let v = |x: f64, y: f64| -> Linear { vec![(pi, x), (pi + 1, y), (pj, -x), (pj + 1, -y)] };
        in_sector(&mut prog, v, sector.from_deg, sector.to_deg, d);
    }
    (prog, RegionVars { a, b, p })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn instance(file: &str) -> Instance {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        Instance::new(&crate::input::parse_problem(&path, &text).unwrap())
    }

    #[test]
    fn a_freely_turning_square_has_a_quarter_turn_symmetry_and_sectors_over_it() {
        let inst = instance("square_given.toml");
        let sym = symmetry(&inst).expect("a square turning freely");
        assert!((sym.period_deg - 90.0).abs() < 1e-12);
        let mut image = sym.image.clone();
        image.sort_unstable();
        assert_eq!(image, vec![0, 1, 2, 3]);
        assert!(sym.image.iter().enumerate().all(|(k, &j)| k != j));
        let (sectors, symmetry) = sectors(&inst);
        assert!(symmetry.is_some());
        // Three sectors of 30 deg cover the period from the rotation range's start.
        assert_eq!(sectors.len(), 3);
        let first = sectors[0].unwrap();
        let last = sectors[2].unwrap();
        assert!((first.from_deg - inst.rotation_deg.min).abs() < 1e-9);
        assert!((last.to_deg - (inst.rotation_deg.min + 90.0)).abs() < 1e-9);
    }

    #[test]
    fn a_fixed_pose_needs_no_sectors() {
        let inst = instance("square.toml");
        assert!(symmetry(&inst).is_none());
        let (sectors, _) = sectors(&inst);
        assert_eq!(sectors, vec![None]);
    }

    #[test]
    fn the_closed_form_floor_stays_below_every_choices_bound_program() {
        for file in [
            "triangle.toml",
            "square.toml",
            "pentagon.toml",
            "hexagon.toml",
        ] {
            let inst = instance(file);
            let (choices, whole) = crate::plan::enumeration::all_choices(&inst, 5_000);
            assert!(whole, "{file}");
            let choices: Vec<&Choice> = choices.iter().collect();
            let values = relaxed_values(&inst, &choices, 0.0);
            let mut positive = 0;
            for (c, v) in choices.iter().zip(&values) {
                let floor = pivot_bound(&inst, c);
                if let Ok((value, _)) = v {
                    assert!(floor <= value + 1e-9, "{file}: floor {floor} above {value}");
                } else {
                    // An infeasible bound program may have any floor; a finite one is fine.
                    assert!(v == &Err(BoundFailure::Infeasible) || floor == 0.0);
                }
                positive += usize::from(floor > 0.0);
            }
            assert!(positive > 0, "{file}: the floor says something");
        }
    }

    /// Two robots (s = 3, 9) with designed starts on the line y = -40 and targets 12 mm
    /// apart one above the other: the starts differ by `(0, 12) + 6 A`, so the line needs
    /// `A_y = -2`, and 11 mm between the starts needs `|6 A_x| >= 11` (B, up to 10 tumbles,
    /// takes up the rest).
    fn designed_pair() -> Instance {
        let text = r#"
format = 1
[swarm]
design = "secondary"
[[swarm.robot]]
name = "small"
pivot_separation_mm = 3
[[swarm.robot]]
name = "large"
pivot_separation_mm = 9
[start_region]
from_mm = [-50, -40]
to_mm = [50, -40]
[targets]
points_mm = [[0, 20], [0, 8]]
[limits]
sweep_max_deg = 40
min_distance_mm = 11
"#;
        let path = std::path::Path::new("pair.toml");
        Instance::new(&crate::input::parse_problem(path, text).unwrap())
    }

    #[test]
    fn designed_starts_kept_apart_raise_the_bound_to_the_least_a_that_parts_them() {
        let inst = designed_pair();
        let (choices, _) = crate::plan::enumeration::all_choices(&inst, 10);
        let part = Part {
            choice: &choices[0],
            sector: None,
        };
        let root = solve(&inst, part, 0.0, Goal::Tumbles(10)).unwrap();
        // Without the distance the starts coincide: |A| = 2.
        assert!((root.value - 2.0).abs() < 1e-6, "{}", root.value);
        let (g, sides) = kept_apart(
            &inst,
            part,
            0.0,
            Goal::Tumbles(10),
            root,
            f64::INFINITY,
            400,
        )
        .unwrap();
        let least = 2.0f64.hypot(11.0 / 6.0);
        assert!(
            g <= least + 1e-6,
            "a bound: {g} above the true least {least}"
        );
        assert!(g > least - 0.02, "tight within 1 %: {g} vs {least}");
        assert_eq!(sides.len(), 1);
        let (i, j, dir) = sides[0];
        assert_eq!((i, j), (0, 1));
        assert!(
            dir.y.abs() < 1e-3 && (dir.x.abs() - 1.0).abs() < 1e-3,
            "{dir}"
        );
        // Stopped early, the search still bounds from below.
        let root = solve(&inst, part, 0.0, Goal::Tumbles(10)).unwrap();
        let (early, _) = kept_apart(&inst, part, 0.0, Goal::Tumbles(10), root, 2.2, 400).unwrap();
        assert!((2.2 - 1e-9..=g + 1e-9).contains(&early), "{early}");
    }

    #[test]
    fn lazily_solved_bounds_give_the_same_duration_bound() {
        let inst = instance("pentagon.toml");
        let (choices, _) = crate::plan::enumeration::all_choices(&inst, 5_000);
        let choices: Vec<&Choice> = choices.iter().collect();
        let eager = least_step_bound(&inst, &choices, 0.0, None).unwrap();
        let lazy = RelaxedValues::new(&inst, &choices, 0.0);
        let lazily = least_step_bound(&inst, &choices, 0.0, Some(lazy)).unwrap();
        assert!(eager.is_some());
        assert_eq!(eager, lazily);
    }
    /// A problem of robots `(s, start)` (secondary design) with explicit targets.
    fn given(robots: &[(f64, Point)], targets: &[Point]) -> Instance {
        let mut text = String::from("format = 1\n[swarm]\ndesign = \"secondary\"\n");
        for (i, (s, p)) in robots.iter().enumerate() {
            text += &format!(
                "[[swarm.robot]]\nname = \"r{i}\"\npivot_separation_mm = {s}\nstart_mm = [{:?}, {:?}]\n",
                p.x, p.y
            );
        }
        let points: Vec<String> = targets
            .iter()
            .map(|q| format!("[{:?}, {:?}]", q.x, q.y))
            .collect();
        text += &format!(
            "[targets]\npoints_mm = [{}]\n[limits]\nsweep_min_deg = 10\nsweep_max_deg = 40\nmin_distance_mm = 1\n",
            points.join(", ")
        );
        Instance::new(
            &crate::input::parse_problem(std::path::Path::new("given.toml"), &text).unwrap(),
        )
    }

    fn least_over_choices(inst: &Instance) -> usize {
        let (choices, whole) = crate::plan::enumeration::all_choices(inst, 100);
        assert!(whole);
        let choices: Vec<&Choice> = choices.iter().collect();
        least_step_bound(inst, &choices, 0.0, None)
            .unwrap()
            .unwrap()
    }

    #[test]
    fn tumbling_across_the_initial_heading_after_a_straight_walk_needs_a_turn() {
        // A along y at 98 % of six full steps: every heading stays near the x axis, so
        // three tumbles cannot carry B = (0, 3) without a turn; nine primitives become ten.
        let reach = 20f64.to_radians().sin();
        let (a, b) = (Point::new(0.0, 5.9 * reach), Point::new(0.0, 3.0));
        let robots = [
            (3.0, Point::new(-20.0, -40.0)),
            (9.0, Point::new(20.0, -40.0)),
        ];
        let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
        assert_eq!(least_over_choices(&given(&robots, &targets)), 10);
        // Nor without one from heading 0 when B = (3, 0): the first sweep starts at the
        // heading, so six steps reach at most about 5.7 full steps across it.
        let b = Point::new(3.0, 0.0);
        let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
        assert_eq!(least_over_choices(&given(&robots, &targets)), 10);
        // At 4.9 full steps, five pivot steps and three tumbles would do, but five steps
        // from heading 0 reach about 4.7 across it: eight become nine, which three tumbles,
        // a turn by -20 deg and five sweeps of +-40 deg meet.
        let a = Point::new(0.0, 4.9 * reach);
        let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
        assert_eq!(least_over_choices(&given(&robots, &targets)), 9);
        // Tumbles along the heading the walk leaves: five steps of +-39 deg from heading 0,
        // then three tumbles at heading 39. Eight stay eight.
        use crate::motion::{PivotEnd, Primitive, TumbleSense};
        let (mut a, mut b, mut h) = (Point::zeros(), Point::zeros(), 0.0);
        let mut prims: Vec<Primitive> = (0..5)
            .map(|j| match j % 2 {
                0 => Primitive::pivot(PivotEnd::S, 39.0),
                _ => Primitive::pivot(PivotEnd::N, -39.0),
            })
            .collect();
        prims.extend(
            [
                TumbleSense::Forward,
                TumbleSense::Backward,
                TumbleSense::Forward,
            ]
            .map(|sense| Primitive::Tumble { sense }),
        );
        for p in &prims {
            let (da, db, next) = crate::sim::unit_motion(p, h, 1.0);
            (a, b, h) = (a + da, b + db, next);
        }
        let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
        assert_eq!(least_over_choices(&given(&robots, &targets)), 8);
    }

    #[test]
    fn no_schedule_without_turns_is_shorter_than_the_bound() {
        use crate::motion::{PivotEnd, Primitive, TumbleSense};
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let (mut done, mut tight) = (0, 0);
        while done < 40 {
            // Near-full sweeps, mostly alternating (some steps bend the heading), and tumble
            // runs between walks: schedules about as short as their (A, B) allow.
            let mut prims = Vec::new();
            let (mut end, mut sign) = (PivotEnd::S, 1.0);
            while prims.len() < 14 {
                if rng.gen_bool(0.5) {
                    for _ in 0..rng.gen_range(1..=6) {
                        let sweep = sign * rng.gen_range(34.0..40.0);
                        prims.push(Primitive::pivot(end, sweep));
                        end = end.other();
                        if rng.gen_bool(0.8) {
                            sign = -sign;
                        }
                    }
                } else {
                    let mut sense = if rng.gen_bool(0.5) {
                        TumbleSense::Forward
                    } else {
                        TumbleSense::Backward
                    };
                    for _ in 0..rng.gen_range(1..=4) {
                        prims.push(Primitive::Tumble { sense });
                        sense = match sense {
                            TumbleSense::Forward => TumbleSense::Backward,
                            TumbleSense::Backward => TumbleSense::Forward,
                        };
                    }
                }
                if rng.gen_bool(0.3) {
                    break;
                }
            }
            let (mut a, mut b, mut heading) = (Point::zeros(), Point::zeros(), 0.0);
            for p in &prims {
                let (da, db, next) = crate::sim::unit_motion(p, heading, 1.0);
                (a, b, heading) = (a + da, b + db, next);
            }
            let robots = [(3.0, Point::new(-20.0, -5.0)), (9.0, Point::new(20.0, 5.0))];
            let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
            if targets.iter().any(|q| q.x.abs() > 50.0 || q.y.abs() > 50.0) {
                continue;
            }
            done += 1;
            let bound = least_over_choices(&given(&robots, &targets));
            assert!(bound <= prims.len(), "bound {bound} above {prims:?}");
            tight +=
                usize::from(super::super::compact::least_primitives(a, b, 40.0) == prims.len());
        }
        assert!(
            tight >= 5,
            "only {tight} schedules as short as their (A, B) allow"
        );
    }
}
