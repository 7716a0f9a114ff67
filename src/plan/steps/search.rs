//! The shapes tried for a target, shortest first, each with a first guess of its knobs.
//!
//! B is made by at most two runs of tumbles at two headings (two runs of x and y tumbles reach
//! every |B| in [|x - y|, x + y]; the headings follow from the triangle of x, y and |B|, on
//! either side of B). A is made by the pivot walks before, between and after the runs, which
//! also turn the heading to each run's line. So a shape is: walk, run, walk, run, walk, with
//! a turn in place before a run or before the last walk where the walks cannot aim well
//! enough. For one count of primitives, every split of the pivot steps over the walks (on a
//! grid), every run order and side, and both ends of the last walk are guessed: each walk
//! before a run sweeps so that it turns the heading onto the run's line with the largest mean
//! sweep it can, on the end that moves A most toward the target; a turn aims where the next
//! run or walk needs. The guesses are ranked by how far they land from the target and the best
//! few are fitted.

use super::shape::{unit, Item, Knob, Shape, Sweeps};
use crate::geometry::Point;

/// A run of tumbles: how many, and the direction (deg) the run moves B in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Run {
    pub count: usize,
    pub direction_deg: f64,
}

/// The ways of making `b` with `count` tumbles in at most two runs, the most balanced first.
pub fn run_options(b: Point, count: usize, eps: f64) -> Vec<Vec<Run>> {
    let len = b.norm();
    let toward = b.y.atan2(b.x).to_degrees();
    if count == 0 {
        return if len <= eps { vec![vec![]] } else { vec![] };
    }
    let mut out = Vec::new();
    // One run: |B| must be the count (or of its parity, with tumbles that cancel: not used).
    if (len - count as f64).abs() <= eps {
        out.push(vec![Run {
            count,
            direction_deg: toward,
        }]);
    }
    for y in (1..=count / 2).rev() {
        let x = count - y;
        let (xf, yf) = (x as f64, y as f64);
        if len + eps < xf - yf || len > xf + yf + eps || len <= eps && x != y {
            continue;
        }
        // Angles of the runs from B, by the law of cosines (clamped at the ends).
        let (g1, g2) = if len <= eps {
            (90.0, 90.0)
        } else {
            let c1 = ((xf * xf + len * len - yf * yf) / (2.0 * xf * len)).clamp(-1.0, 1.0);
            let c2 = ((yf * yf + len * len - xf * xf) / (2.0 * yf * len)).clamp(-1.0, 1.0);
            (c1.acos().to_degrees(), c2.acos().to_degrees())
        };
        for side in [1.0, -1.0] {
            let first = Run {
                count: x,
                direction_deg: toward + side * g1,
            };
            let second = Run {
                count: y,
                direction_deg: toward - side * g2,
            };
            out.push(vec![first, second]);
            out.push(vec![second, first]);
        }
    }
    out
}

/// `a - b` wrapped into (-90, 90]: the turn from heading `b` onto the line of heading `a`.
pub fn line_turn(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    if d > 90.0 {
        d - 180.0
    } else {
        d
    }
}

/// A shape and its first guess.
#[derive(Debug, Clone)]
pub struct Guess {
    pub shape: Shape,
    pub z: Vec<f64>,
    /// How far the guess lands from the target.
    pub miss: f64,
}

/// Where the turns go in a walk-run-walk-run-walk shape.
#[derive(Debug, Clone, Copy, PartialEq)]
enum TurnAt {
    BeforeRun(usize),
    BeforeLastWalk,
}

/// The first sign and the odd and even sweep magnitudes of a walk of `steps` steps that turns
/// the heading by `rho`, with the largest mean sweep that does it; `None` when none does.
fn aiming(steps: usize, rho: f64, sweeps: &Sweeps) -> Option<(f64, f64, f64)> {
    let (lo, hi) = (sweeps.min_deg, sweeps.max_deg);
    let ok = |m: f64| m >= lo - 1e-12 && m <= hi + 1e-12;
    let q = (steps / 2) as f64;
    let mut best: Option<(f64, f64, f64)> = None;
    for sign in [1.0, -1.0] {
        let r = sign * rho;
        let (mu, nu) = if steps == 1 {
            (r, r)
        } else if steps % 2 == 1 {
            // (q + 1) mu - q nu = r, with the larger of the two at the limit.
            let mu = (r + q * hi) / (q + 1.0);
            if mu <= hi {
                (mu, hi)
            } else {
                (hi, ((q + 1.0) * hi - r) / q)
            }
        } else {
            // q (mu - nu) = r.
            let d = r / q;
            (hi.min(hi + d), hi.min(hi - d))
        };
        if ok(mu) && ok(nu) && best.is_none_or(|b| mu + nu > b.1 + b.2) {
            best = Some((sign, mu.clamp(lo, hi), nu.clamp(lo, hi)));
        }
    }
    best
}

/// The pivot counts tried for a walk of up to `m` steps: none, one or two, half, and all but
/// two, one or none (the fit moves the rest of the split along the walks' lines).
fn counts(m: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (0..=m.min(2)).collect();
    v.push(m / 2);
    v.extend((m.saturating_sub(2))..=m);
    v.sort_unstable();
    v.dedup();
    v
}

/// Every guess of `pivots` pivot steps and `turns` turns around `runs`, from heading `w0`,
/// for the target (A*, B*).
pub fn guesses(
    goal: (Point, Point),
    w0: f64,
    runs: &[Run],
    pivots: usize,
    turns: usize,
    sweeps: &Sweeps,
) -> Vec<Guess> {
    let mut out = Vec::new();
    // Where turns may go.
    let mut places: Vec<TurnAt> = (0..runs.len()).map(TurnAt::BeforeRun).collect();
    places.push(TurnAt::BeforeLastWalk);
    if turns > places.len() {
        return out;
    }
    for chosen in subsets(places.len(), turns) {
        let at: Vec<TurnAt> = chosen.iter().map(|&k| places[k]).collect();
        // Walk lengths: one walk before each run and one after the last.
        let walks = runs.len() + 1;
        for split in splits(pivots, walks) {
            // Each walk before a run on the end that moves A toward the target; the last
            // walk (which the fit bends most) on either.
            for last_end in [1.0, -1.0] {
                if let Some(g) = guess(goal, w0, runs, &split, last_end, &at, sweeps) {
                    out.push(g);
                }
            }
        }
    }
    out
}

/// The `k`-subsets of `0..n`.
fn subsets(n: usize, k: usize) -> Vec<Vec<usize>> {
    (0..(1usize << n))
        .filter(|m| m.count_ones() as usize == k)
        .map(|m| (0..n).filter(|i| m >> i & 1 == 1).collect())
        .collect()
}

/// Splits of `m` pivot steps over `walks` walks, on the grid of [`counts`].
fn splits(m: usize, walks: usize) -> Vec<Vec<usize>> {
    if walks == 1 {
        return vec![vec![m]];
    }
    let mut out = Vec::new();
    for first in counts(m) {
        for mut rest in splits(m - first, walks - 1) {
            rest.insert(0, first);
            out.push(rest);
        }
    }
    out.sort();
    out.dedup();
    out
}

/// One guess: walks of `split` steps around `runs`, the last starting on geometric end
/// `last_end`, turns where `at` says.
fn guess(
    goal: (Point, Point),
    w0: f64,
    runs: &[Run],
    split: &[usize],
    last_end: f64,
    at: &[TurnAt],
    sweeps: &Sweeps,
) -> Option<Guess> {
    let mut shape = Shape::default();
    let mut z = Vec::new();
    let mut w = w0;
    let mut a = Point::zeros();
    let straight = sweeps.max_deg;
    for (k, &steps) in split.iter().enumerate() {
        let last = k == runs.len();
        if last && steps == 0 && last_end < 0.0 {
            return None; // the same empty walk twice
        }
        let mut end = if last { last_end } else { 1.0 };
        if !last {
            // The end whose walk, aimed at the next run, moves A most toward the target.
            let need = goal.0 - a;
            let toward = |e: f64| {
                aiming(steps, line_turn(runs[k].direction_deg, w), sweeps)
                    .map(|(s, mu, nu)| walk_reach(w, e, s, mu, nu, steps).0.dot(&need))
            };
            if let (Some(p), Some(m)) = (toward(1.0), toward(-1.0)) {
                end = if p >= m { 1.0 } else { -1.0 };
            }
        }
        let turn_here = if last {
            at.contains(&TurnAt::BeforeLastWalk)
        } else {
            at.contains(&TurnAt::BeforeRun(k))
        };
        // The walk's sweeps: aimed at the next run's line unless a turn does that.
        let (sign, mu, nu) = if last || turn_here {
            // Straight; the first sign on the side that moves toward what A still needs.
            let need = goal.0 - a;
            let side = |s: f64| {
                let d = 0.5 * end * (unit(w + s * straight) - unit(w));
                d.dot(&need)
            };
            let s = if side(1.0) >= side(-1.0) { 1.0 } else { -1.0 };
            (s, straight, straight)
        } else if steps == 0 {
            if line_turn(runs[k].direction_deg, w).abs() > 1e-9 {
                return None;
            }
            (1.0, straight, straight)
        } else {
            aiming(steps, line_turn(runs[k].direction_deg, w), sweeps)?
        };
        if last && turn_here {
            // Aim the final straight walk at what A still needs: from heading h, on end e with
            // first sign s, it moves along u(h + s theta / 2 + 90 e s).
            let need = goal.0 - a;
            let toward = need.y.atan2(need.x).to_degrees();
            let h = toward - 90.0 * end * sign - sign * straight / 2.0;
            let turn = wrap180(h - w);
            let t = shape.knob(Knob::Turn);
            shape.items.push(Item::Turn { knob: t });
            z.push(turn);
            w += turn;
        }
        if steps > 0 {
            // The first step has a knob of its own, the rest one per parity: a walk before a
            // run both turns the heading onto the run's line and moves A, which two knobs
            // alone could only just do.
            let lead = shape.knob(Knob::Sweep);
            shape.items.push(Item::Walk {
                steps: 1,
                end,
                sign,
                odd: lead,
                even: lead,
            });
            z.push(sweeps.raw(mu));
            if steps >= 2 {
                let (odd, even) = (shape.knob(Knob::Sweep), shape.knob(Knob::Sweep));
                shape.items.push(Item::Walk {
                    steps: steps - 1,
                    end: -end,
                    sign: -sign,
                    odd,
                    even,
                });
                z.push(sweeps.raw(nu));
                z.push(sweeps.raw(mu));
            }
            let (da, dw) = walk_reach(w, end, sign, mu, nu, steps);
            a += da;
            w += dw;
        }
        if !last {
            let run = runs[k];
            if turn_here {
                let turn = line_turn(run.direction_deg, w);
                let t = shape.knob(Knob::Turn);
                shape.items.push(Item::Turn { knob: t });
                z.push(turn);
                w += turn;
            }
            // The run's sense: +1 when the heading points along its direction.
            let sense = if unit(w).dot(&unit(run.direction_deg)) >= 0.0 {
                1.0
            } else {
                -1.0
            };
            shape.items.push(Item::Tumbles {
                count: run.count,
                sense,
            });
        }
    }
    let (ra, rb) = shape.reach(w0, &z, sweeps);
    let miss = (ra - goal.0).norm() + (rb - goal.1).norm();
    Some(Guess { shape, z, miss })
}

/// What a walk of `steps` steps from frame heading `w` adds to A and to the heading.
fn walk_reach(w: f64, end: f64, sign: f64, mu: f64, nu: f64, steps: usize) -> (Point, f64) {
    // The steps alternate two rotations, so two sines serve the whole walk.
    let rotation = |deg: f64| {
        let (s, c) = deg.to_radians().sin_cos();
        move |v: Point| Point::new(c * v.x - s * v.y, s * v.x + c * v.y)
    };
    let (odd, even) = (rotation(sign * mu), rotation(-sign * nu));
    let (mut a, mut u, mut e) = (Point::zeros(), unit(w), end);
    for j in 0..steps {
        let next = if j % 2 == 0 { odd(u) } else { even(u) };
        a += 0.5 * e * (next - u);
        u = next;
        e = -e;
    }
    let q = (steps / 2) as f64;
    let turned = sign * (mu * (q + (steps % 2) as f64) - nu * q);
    (a, turned)
}

/// `x` wrapped into (-180, 180].
pub fn wrap180(x: f64) -> f64 {
    let d = x.rem_euclid(360.0);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}
