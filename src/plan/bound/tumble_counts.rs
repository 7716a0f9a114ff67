//! The integer search over one piece's tumble counts, and the floor on its pivot steps that
//! given starts' distances add.

use super::kept_apart::{kept_apart, APART_SOLVES};
use super::region_program::solve;
use super::{BoundFailure, Goal, Part, ROUNDING_SLACK};
use crate::geometry::Point;
use crate::plan::detour;
use crate::plan::instance::Instance;

/// The integer search over tumble counts for one choice, from the continuous optimum's |B*|;
/// a result at or above `cutoff` may be reported as `cutoff`.
pub(super) fn refine(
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
pub(super) fn tumble_total(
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
pub(super) fn pivot_floor(inst: &Instance, part: Part, error_sq: f64) -> Result<f64, BoundFailure> {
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
