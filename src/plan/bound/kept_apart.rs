//! Designed starts kept the minimum distance apart: a branch-and-bound over the sectors of the
//! directions between close starts.

use super::region_program::{solve, solve_region, Region};
use super::relaxation::Piece;
use super::{BoundFailure, Goal, Part};
use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::plan::choices::Choice;
use crate::plan::instance::Instance;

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

/// Most conic solves of one search over the robots' start distances ([`kept_apart`]); past
/// it, the least value of the regions still open is the bound (valid, less tight).
pub(super) const APART_SOLVES: usize = 40;

/// Most conic solves of the search for [`start_sides`]: sides to start a local solve from.
const SIDES_SOLVES: usize = 12;

/// Two robots with designed starts keep the minimum distance `d` there: `v = p_i - p_j` has
/// `|v| >= d`, which is not convex. Within a sector of directions of v from `from_deg` to
/// `to_deg` (narrower than 180 degrees), it implies the half-plane `v . mid >= d cos(w / 2)`,
/// and the sectors of a pair cover every direction: a branch-and-bound over them gives the
/// least value over starts that keep every distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Apart {
    pub(super) i: usize,
    pub(super) j: usize,
    pub(super) from_deg: f64,
    pub(super) to_deg: f64,
}

/// The least value of the bound program whose convex relaxation `root` is, over starts that
/// keep every pair of robots (not both given) the minimum distance apart: a best-first
/// branch-and-bound over the sectors of their directions ([`Apart`]). It stops once the least
/// open region's value reaches `enough` or after `max_solves` solves, with that value
/// (a bound); and the sides of the least region's pairs.
pub(super) fn kept_apart(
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
pub(super) fn open_regions(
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

/// The minimum distance between robots as verification applies it, less the solver's slack.
pub(super) fn kept_distance(inst: &Instance) -> f64 {
    inst.limits.min_distance_mm * (1.0 - 1e-9) - 1e-9
}
