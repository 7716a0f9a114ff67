//! Whether every plan of the least count must turn: the allowed set separated from every
//! (A, B) that schedules without turns make, by a hyperplane found as Gilbert's algorithm.

use super::kept_apart::{open_regions, Apart, APART_SOLVES};
use super::region_program::{region_program, RegionVars};
use super::tumble_counts::{pivot_floor, tumble_total};
use super::{BoundFailure, Goal, Part, ROUNDING_SLACK};
use crate::geometry::Point;
use crate::plan::instance::Instance;
use crate::plan::turn_free::{Support, TurnFree};
use crate::solver::{Linear, SolveStatus};

/// Whether no schedule of `part` with exactly `k` tumbles, `m` pivot steps and no turn
/// reaches the allowed set (`Ok(false)`: not shown). With designed starts the allowed set is
/// not convex (their distances); it is covered by the regions of [`open_regions`] that `m`
/// pivot steps can reach, and each is separated from what schedules without turns make
/// ([`turn_free_apart`]).
pub(super) fn needs_a_turn(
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

/// Most rounds of one [`turn_free_apart`] whose support is refined to a finer grid: fewer can
/// leave a bound a step short where a finer grid would prove it, more cost time where no grid
/// does.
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
pub(super) fn every_tight_plan_turns(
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
