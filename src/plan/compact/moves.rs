//! The moves that make shorter shapes: drop a turn, a tumble or a pivot step, merge a turn
//! into the pivot steps beside it, or replace a turn by pivot steps moved from a walk.

use super::search::Order;
use super::shape::{items, unzip, Item, Prim};
use super::Goal;

/// The shape `all` with its turn at `turn` replaced by `moved`, the steps `a..b` of one of
/// its walks as they will be.
fn moved_to_turn(
    all: &[Item],
    turn: usize,
    (a, b): (usize, usize),
    moved: impl Iterator<Item = Item> + Clone,
) -> (Vec<Prim>, Vec<f64>) {
    let mut v = Vec::with_capacity(all.len() - 1);
    for (k, item) in all.iter().enumerate() {
        if k == turn {
            v.extend(moved.clone());
        } else if !(a..b).contains(&k) {
            v.push(*item);
        }
    }
    unzip(v)
}

/// Longest run of pivot steps moved in place of a turn.
const MAX_MOVED_STEPS: usize = 6;

/// Shapes one primitive shorter than `prims`, each with the variables that remain (a warm
/// start): without one of its turns, without the last tumble of one of its runs, or without
/// the last pivot step of one of its walks; with a turn merged into the sweep of the pivot
/// step beside it, or spread over the whole run of pivot steps beside it; then with a turn
/// replaced by pivot steps moved from the start or the end of a walk that all turn the
/// heading its way, as many as its angle needs; then by up to [`MAX_MOVED_STEPS`] pivot steps
/// moved from a walk as they were, or with ends or sweep signs swapped, so that they aim what
/// follows.
pub(super) fn shorter(
    prims: &[Prim],
    z: &[f64],
    goal: &Goal,
    order: Order,
) -> Vec<(Vec<Prim>, Vec<f64>)> {
    let all = items(prims, z);
    let is_turn = |j: usize| matches!(prims[j], Prim::Turn);
    let is_pivot = |j: usize| matches!(prims[j], Prim::Pivot { .. });
    // A turn merged into the pivot step before or after it: the heading after the pair is
    // the same, and A moves by at most sin(delta / 2), so the refit starts close.
    let (lo, hi) = (
        goal.sweep_min_deg.to_radians(),
        goal.sweep_max_deg.to_radians(),
    );
    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    // A pivot step with `add` (rad) more signed sweep, within the limits.
    let turned = |item: Item, add: f64| -> Item {
        let (Prim::Pivot { end, sign }, Some(z)) = item else {
            return item;
        };
        let sweep = sign * (mid + half * z.sin()) + add;
        let sweep =
            (sweep + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let x = if half > 0.0 {
            ((sweep.abs().clamp(lo, hi) - mid) / half).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let sign = if sweep < 0.0 { -1.0 } else { 1.0 };
        (Prim::Pivot { end, sign }, Some(x.asin()))
    };
    let mut merged: Vec<(Vec<Prim>, Vec<f64>)> = Vec::new();
    for j in (0..prims.len()).filter(|&j| is_turn(j)) {
        let delta = all[j].1.unwrap_or(0.0);
        // The pivot steps next to the turn on each side: the nearest alone, or the whole run
        // (a walk that bends its heading a little per step instead of turning at once).
        let after: Vec<usize> = (j + 1..prims.len()).take_while(|&k| is_pivot(k)).collect();
        let before: Vec<usize> = (0..j).rev().take_while(|&k| is_pivot(k)).collect();
        for side in [after, before] {
            let mut spans = vec![side.len().min(1)];
            if side.len() > 1 {
                spans.push(side.len());
            }
            for span in spans.into_iter().filter(|&m| m > 0) {
                let mut v = all.clone();
                for &k in &side[..span] {
                    v[k] = turned(v[k], delta / span as f64);
                }
                v.remove(j);
                merged.push(unzip(v));
            }
        }
    }
    let mut cut = Vec::new();
    for j in 0..prims.len() {
        let last_of_block = j + 1 == prims.len()
            || std::mem::discriminant(&prims[j]) != std::mem::discriminant(&prims[j + 1]);
        if is_turn(j) || last_of_block {
            cut.push(j);
        }
    }
    // Turns first: they move no robot, so they are the first to go.
    cut.sort_by_key(|&j| !is_turn(j));
    let mut out: Vec<(Vec<Prim>, Vec<f64>)> = cut
        .into_iter()
        .map(|j| {
            let mut v = all.clone();
            v.remove(j);
            unzip(v)
        })
        .collect();
    match order {
        Order::DropsFirst => out.extend(merged),
        Order::MergesFirst => {
            merged.append(&mut out);
            out = merged;
        }
    }
    // Walks: maximal runs of pivot steps [from, to).
    let mut walks = Vec::new();
    let mut j = 0;
    while j < prims.len() {
        if is_pivot(j) {
            let from = j;
            while j < prims.len() && is_pivot(j) {
                j += 1;
            }
            walks.push((from, j));
        } else {
            j += 1;
        }
    }
    // A turn of delta replaced by k = ceil(|delta| / theta_max) pivot steps from the start or
    // the end of a walk, each turning the heading by delta / k the same way (a heading no
    // alternating run of steps reaches).
    for turn in (0..prims.len()).filter(|&j| is_turn(j)) {
        let delta = all[turn].1.unwrap_or(0.0);
        let delta =
            (delta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let k = (delta.abs() / hi).ceil().max(1.0) as usize;
        let sweep = (delta.abs() / k as f64).clamp(lo, hi);
        let x = if half > 0.0 {
            ((sweep - mid) / half).clamp(-1.0, 1.0).asin()
        } else {
            0.0
        };
        let sign = if delta < 0.0 { -1.0 } else { 1.0 };
        for &(from, to) in walks.iter().filter(|&&(from, to)| to - from >= k) {
            for (a, b) in [(from, from + k), (to - k, to)] {
                let aiming = all[a..b].iter().map(|&(p, _)| match p {
                    Prim::Pivot { end, .. } => (Prim::Pivot { end, sign }, Some(x)),
                    other => (other, None),
                });
                out.push(moved_to_turn(&all, turn, (a, b), aiming));
            }
        }
    }
    for turn in (0..prims.len()).filter(|&j| is_turn(j)) {
        for &(from, to) in &walks {
            for len in 1..=(to - from).min(MAX_MOVED_STEPS) {
                let mut segments = vec![(from, from + len)];
                if len < to - from {
                    segments.push((to - len, to));
                }
                // The moved steps as they were, or with their ends or sweep signs swapped
                // (which side of the heading they move to and which way they turn it).
                for (a, b) in segments {
                    for (flip_end, flip_sign) in
                        [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)]
                    {
                        let moved = all[a..b].iter().map(|&(p, z)| match p {
                            Prim::Pivot { end, sign } => (
                                Prim::Pivot {
                                    end: end * flip_end,
                                    sign: sign * flip_sign,
                                },
                                z,
                            ),
                            other => (other, z),
                        });
                        out.push(moved_to_turn(&all, turn, (a, b), moved));
                    }
                }
            }
        }
    }
    out
}
