//! The (A, B) that schedules without turns can make, through their support function.
//!
//! Without turns the heading changes only by the pivot steps' sweeps and the tumbles' half
//! turns. From heading `phi`, a pivot step of sweep `theta` adds `+-(u(phi + theta) -
//! u(phi)) / 2` to A (the sign is the pivot end's, free) and turns the heading by theta; a
//! tumble adds `+-u(phi)` to B (the sign is its sense's, free) and turns it by 180, which
//! changes no later step's line. So for weights `(l_A, l_B)`, the most `l_A . A + l_B . B`
//! of any schedule with `m` pivot steps, `k` tumbles and no turn is the most, over heading
//! paths `phi_0, ..., phi_m` (`phi_0` the initial heading, sweeps in `[theta_min,
//! theta_max]`), of `sum_j |l_A . (u(phi_j) - u(phi_{j-1}))| / 2 + k max_j |l_B . u(phi_j)|`:
//! every tumble goes where the heading serves `l_B` best.
//!
//! That maximum is bounded by dynamic programming over cells of headings of width `delta`
//! (modulo 180 degrees, where both terms repeat), the initial heading at a cell's centre.
//! A step from cell a to cell b has its sweep within `delta` of their offset and its mean
//! heading within `delta / 2` of their centres' mean; its term is at most the largest reach
//! `sin(|theta| / 2)` over that sweep range (within the limits) times the largest `|l_A .
//! u(mean + 90)|` over that mean range, and a tumble's likewise over its cell. Every path
//! visits a sequence of cells whose steps the grid allows, so the grid's maximum bounds the
//! true one ([`Support::upper`]). Its excess is first order in `delta`, of the order of what
//! rounding each heading to the grid would allow.

use crate::geometry::heading_vector;
use crate::geometry::Point;

/// Schedules without turns of `m` pivot steps and `k` tumbles from one heading.
#[derive(Debug, Clone)]
pub(crate) struct TurnFree {
    pub heading_deg: f64,
    pub sweep_min_deg: f64,
    pub sweep_max_deg: f64,
    pub m: usize,
    pub k: usize,
    /// Grid points over 180 degrees.
    pub bins: usize,
}

/// The support function at one pair of weights.
#[derive(Debug, Clone)]
pub(crate) struct Support {
    /// At least the most `l_A . A + l_B . B` of any schedule without turns.
    pub upper: f64,
    /// How far `upper` lies above the (A, B) below: a grid of spacing `delta` leaves about
    /// `delta / 2` per step where the weights cross the headings.
    pub slack: f64,
    /// The (A, B) of [`Support::sweeps_deg`]: a point of the set.
    pub a: Point,
    pub b: Point,
    /// A schedule near the best: the grid's best path with its sweeps moved into the limits
    /// (read by the tests). `a` and `b` are its. Empty, and `a` and `b` zero, when
    /// [`TurnFree::support_below`] skipped every path (it skips none when `m` is 0).
    #[allow(dead_code)]
    pub sweeps_deg: Vec<f64>,
    /// How many of its pivot steps come before its tumbles (read by the tests).
    #[allow(dead_code)]
    pub tumbles_after: usize,
}

/// Most pivot steps [`TurnFree::support`] takes (its tables grow with them).
pub(crate) const MAX_STEPS: usize = 200;

/// One grid's bounds on each step's and the tumbles' terms.
struct Tables {
    delta: f64,
    /// Grid offsets a step may take: `lo..=hi` either way.
    lo: usize,
    hi: usize,
    /// The largest reach over each offset's sweeps, by its size.
    reach: Vec<f64>,
    /// Largest `|l_A . u(mean + 90)|` over each cell of mean headings on the half grid, over
    /// two periods from -90 degrees, so that `2 i + o + n` indexes it.
    across: Vec<f64>,
    /// Largest `k |l_B . u(phi)|` over each cell.
    tumble: Vec<f64>,
}

impl Tables {
    /// One step pulled into each cell: `dst[b]` = the most over offsets `o` of `src[b - o]`
    /// (cells modulo the grid) plus the step's bound `reach(|o|) across[2 b - o + n]`, and
    /// in `arg` the offset taken. The backward step (from `b` by `o` to `b + o`) is the same
    /// pull by `-o`, and the offsets are symmetric.
    fn relax(&self, src: &[f64], pad: &mut Vec<f64>, dst: &mut [f64], mut arg: Option<&mut [i32]>) {
        let (n, lo, hi) = (src.len(), self.lo, self.hi);
        // src[(i - hi) mod n] at pad[i].
        pad.clear();
        pad.extend((0..n + 2 * hi).map(|i| src[(i + n - hi % n) % n]));
        for b in 0..n {
            let (mut best, mut taken) = (f64::NEG_INFINITY, 0i32);
            for j in lo..=hi {
                let r = self.reach[j];
                // o = +j: from b - j, mean index 2 b - j + n.
                let w = pad[b + hi - j] + r * self.across[2 * b + n - j];
                if w > best {
                    (best, taken) = (w, j as i32);
                }
                if j > 0 {
                    let w = pad[b + hi + j] + r * self.across[2 * b + n + j];
                    if w > best {
                        (best, taken) = (w, -(j as i32));
                    }
                }
            }
            dst[b] = best;
            if let Some(arg) = arg.as_deref_mut() {
                arg[b] = taken;
            }
        }
    }

    /// One step pushed from cell `a` (value `v`): to each cell `a + o` (modulo the grid), for
    /// offsets `o = +-j`, `j` in `lo..=hi`, the value `v + reach(j) across[2 a + o + n]`, kept
    /// where it beats the cell's (and `o` in `arg`; of equal values the first, offsets taken
    /// +j then -j for j up). With offsets narrower than half the grid each cell is met once,
    /// so the runs of cells are taken whole (which the compiler vectorises).
    fn push(&self, a: usize, v: f64, dst: &mut [f64], arg: &mut [(i32, bool)]) {
        let (n, lo, hi) = (dst.len(), self.lo, self.hi);
        let c = 2 * a + n;
        if 2 * hi >= n {
            // Sweeps past 90 degrees: a cell can be met twice, in this order.
            for j in lo..=hi {
                let r = self.reach[j];
                let mut to = |b: usize, w: f64, o: i32| {
                    let b = b % n;
                    if w > dst[b] {
                        dst[b] = w;
                        arg[b] = (o, false);
                    }
                };
                to(a + j, v + r * self.across[c + j], j as i32);
                if j > 0 {
                    to(a + n - j, v + r * self.across[c - j], -(j as i32));
                }
            }
            return;
        }
        // A run of offsets j in `js` landing on the cells from `b0` up (forward) or down.
        let mut run = |js: std::ops::RangeInclusive<usize>, b0: usize, forward: bool| {
            let (j0, j1) = (*js.start(), *js.end());
            if j0 > j1 {
                return;
            }
            let len = j1 - j0 + 1;
            let reach = &self.reach[j0..=j1];
            if forward {
                let across = &self.across[c + j0..=c + j1];
                let (d, g) = (&mut dst[b0..b0 + len], &mut arg[b0..b0 + len]);
                for k in 0..len {
                    let w = v + reach[k] * across[k];
                    if w > d[k] {
                        d[k] = w;
                        g[k] = ((j0 + k) as i32, false);
                    }
                }
            } else {
                // Cells b0 - k for j0 + k: taken from the lowest cell up.
                let across = &self.across[c - j1..=c - j0];
                let first = b0 + 1 - len;
                let (d, g) = (&mut dst[first..=b0], &mut arg[first..=b0]);
                for k in 0..len {
                    let j = len - 1 - k;
                    let w = v + reach[j] * across[k];
                    if w > d[k] {
                        d[k] = w;
                        g[k] = (-((j0 + j) as i32), false);
                    }
                }
            }
        };
        // Forward: cells a + j, wrapping once past n - 1.
        let wrap = n - a;
        run(lo..=hi.min(wrap - 1), a + lo, true);
        run(lo.max(wrap)..=hi, (a + lo.max(wrap)) - n, true);
        // Backward (j > 0): cells a - j, wrapping once below 0.
        let lo = lo.max(1);
        run(lo..=hi.min(a), a.wrapping_sub(lo), false);
        run(lo.max(a + 1)..=hi, a + n - lo.max(a + 1), false);
    }
}

/// The most any path can add from each state on: `[step][flag][cell]`, flag 1 once the
/// tumbles are placed.
pub(crate) struct ToGo {
    bins: usize,
    value: Vec<[Vec<f64>; 2]>,
}

impl TurnFree {
    fn tables(&self, n: usize, la: Point, lb: Point) -> Tables {
        let delta = 180.0 / n as f64;
        let lo = ((self.sweep_min_deg - delta) / delta).ceil().max(0.0) as i64;
        let hi = (((self.sweep_max_deg + delta) / delta).floor() as i64).min(n as i64 - 1);
        let (lo, hi) = (lo as usize, hi.max(0) as usize);
        let reach = (0..=hi)
            .map(|j| {
                let top = (j as f64 * delta + delta).min(self.sweep_max_deg);
                (0.5 * top.to_radians()).sin()
            })
            .collect();
        let (la_norm, la_deg) = (la.norm(), la.y.atan2(la.x).to_degrees());
        let across = (0..4 * n)
            .map(|h| {
                let mean = self.heading_deg + (h as f64 - n as f64) * 0.5 * delta;
                la_norm * max_abs_cos(mean + 90.0 - la_deg, 0.5 * delta)
            })
            .collect();
        let (lb_norm, lb_deg) = (lb.norm(), lb.y.atan2(lb.x).to_degrees());
        let k = self.k as f64;
        let tumble = (0..n)
            .map(|i| {
                let phi = self.heading_deg + i as f64 * delta;
                k * lb_norm * max_abs_cos(phi - lb_deg, 0.5 * delta)
            })
            .collect();
        Tables {
            delta,
            lo,
            hi,
            reach,
            across,
            tumble,
        }
    }

    /// The bounds of every state's continuation on this grid, for [`TurnFree::support_below`].
    pub fn to_go(&self, la: Point, lb: Point) -> Option<ToGo> {
        let (n, m) = (self.bins.max(4), self.m);
        if m > MAX_STEPS {
            return None;
        }
        let t = self.tables(n, la, lb);
        let mut value: Vec<[Vec<f64>; 2]> = Vec::with_capacity(m + 1);
        value.push([t.tumble.clone(), vec![0.0; n]]);
        let mut pad = Vec::new();
        for _ in 0..m {
            let after = value.last().expect("a layer");
            let mut here = [vec![f64::NEG_INFINITY; n], vec![f64::NEG_INFINITY; n]];
            for flag in 0..2 {
                // A step by o from a reaches a + o: the same as the forward pull by -o.
                t.relax(&after[flag], &mut pad, &mut here[flag], None);
            }
            let [free, placed] = &mut here;
            for ((f, p), tumble) in free.iter_mut().zip(placed.iter()).zip(&t.tumble) {
                *f = f.max(tumble + p);
            }
            value.push(here);
        }
        value.reverse();
        Some(ToGo { bins: n, value })
    }

    /// The support function at `(la, lb)`; `None` beyond [`MAX_STEPS`].
    pub fn support(&self, la: Point, lb: Point) -> Option<Support> {
        self.support_below(la, lb, None)
    }

    /// [`TurnFree::support`], with `prune = (level, coarse)` skipping every state whose
    /// value so far plus the coarser grid's bound on its continuation (its cell must lie
    /// within a cell of `coarse`: this grid an odd multiple of it) is below `level`; the
    /// bound returned is then the larger of the rest's and of what was skipped.
    pub fn support_below(
        &self,
        la: Point,
        lb: Point,
        prune: Option<(f64, &ToGo)>,
    ) -> Option<Support> {
        let (n, m) = (self.bins.max(4), self.m);
        if m > MAX_STEPS {
            return None;
        }
        let ratio = prune.map_or(1, |(_, c)| n / c.bins);
        if prune.is_some_and(|(_, c)| n % c.bins != 0 || ratio % 2 == 0) {
            return None;
        }
        // A fine cell's coarse cell: centres at multiples of the ratio.
        let coarse = |i: usize| ((i + ratio / 2) / ratio) % (n / ratio);
        let t = self.tables(n, la, lb);
        let delta = t.delta;
        // value[flag][i]: the best sum reaching grid heading i, flag 1 once the tumbles are
        // placed; from[step][flag][i]: the offset taken and whether the tumbles came there.
        let none = f64::NEG_INFINITY;
        let mut value = [vec![none; n], vec![none; n]];
        value[0][0] = 0.0;
        value[1][0] = t.tumble[0];
        let mut skipped = none;
        let mut from: Vec<[Vec<(i32, bool)>; 2]> = Vec::with_capacity(m);
        let mut pad = Vec::new();
        for step in 0..m {
            if let Some((level, c)) = prune {
                for (flag, layer) in value.iter_mut().enumerate() {
                    for (a, v) in layer.iter_mut().enumerate() {
                        let bound = *v + c.value[step][flag][coarse(a)];
                        if *v != none && bound < level {
                            skipped = skipped.max(bound);
                            *v = none;
                        }
                    }
                }
            }
            let mut next = [vec![none; n], vec![none; n]];
            let mut back = [vec![(0i32, false); n], vec![(0i32, false); n]];
            for flag in 0..2 {
                if prune.is_none() {
                    let mut arg = vec![0i32; n];
                    t.relax(&value[flag], &mut pad, &mut next[flag], Some(&mut arg));
                    for (slot, o) in back[flag].iter_mut().zip(arg) {
                        slot.0 = o;
                    }
                    continue;
                }
                // Pruned: pushed from the states left, which are few.
                let (dst, arg) = (&mut next[flag], &mut back[flag]);
                for a in (0..n).filter(|&a| value[flag][a] != none) {
                    let v = value[flag][a];
                    t.push(a, v, dst, arg);
                }
            }
            for i in 0..n {
                let placed = next[0][i] + t.tumble[i];
                if placed > next[1][i] {
                    next[1][i] = placed;
                    back[1][i] = (back[0][i].0, true);
                }
            }
            value = next;
            from.push(back);
        }
        let (mut at, best) = (0..n)
            .map(|i| (i, value[1][i]))
            .max_by(|x, y| x.1.total_cmp(&y.1))?;
        if !best.is_finite() {
            // Every path was skipped: below the level.
            return Some(Support {
                upper: skipped,
                slack: 0.0,
                a: Point::zeros(),
                b: Point::zeros(),
                sweeps_deg: Vec::new(),
                tumbles_after: 0,
            });
        }
        // The best path, backwards: its sweeps and where its tumbles go.
        let mut sweeps_deg = vec![0.0; m];
        let mut tumbles_after = 0;
        let mut flag = 1;
        for step in (0..m).rev() {
            let (mut o, placed) = from[step][flag][at];
            if flag == 1 && placed {
                tumbles_after = step + 1;
                flag = 0;
                o = from[step][0][at].0;
            }
            let o = o as i64;
            sweeps_deg[step] = o as f64 * delta;
            at = (at as i64 - o).rem_euclid(n as i64) as usize;
        }
        // Its sweeps made a schedule (within the limits), and its (A, B), each primitive's
        // sign serving (la, lb).
        let (lo_deg, hi_deg) = (self.sweep_min_deg, self.sweep_max_deg);
        let k = self.k as f64;
        sweeps_deg
            .iter_mut()
            .for_each(|t| *t = if *t < 0.0 { -1.0 } else { 1.0 } * t.abs().clamp(lo_deg, hi_deg));
        let (mut a, mut b, mut h) = (Point::zeros(), Point::zeros(), self.heading_deg);
        let serve = |l: Point, d: Point| if l.dot(&d) < 0.0 { -d } else { d };
        for (j, &theta) in sweeps_deg.iter().enumerate() {
            if j == tumbles_after {
                b = k * serve(lb, heading_vector(h));
            }
            let d = heading_vector(h + 0.5 * theta + 90.0) * (0.5 * theta.abs()).to_radians().sin();
            a += serve(la, d);
            h += theta;
        }
        if tumbles_after == m {
            b = k * serve(lb, heading_vector(h));
        }
        Some(Support {
            upper: best.max(skipped),
            slack: (best - la.dot(&a) - lb.dot(&b)).max(0.0),
            a,
            b,
            sweeps_deg,
            tumbles_after,
        })
    }
}

/// The largest `|cos(x)|` over `[x - w, x + w]` (deg), `w` below 90.
fn max_abs_cos(x_deg: f64, w_deg: f64) -> f64 {
    let x = (x_deg + 90.0).rem_euclid(180.0) - 90.0;
    if x.abs() <= w_deg {
        1.0
    } else {
        (x - w_deg)
            .to_radians()
            .cos()
            .abs()
            .max((x + w_deg).to_radians().cos().abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{PivotEnd, Primitive, TumbleSense};
    use crate::sim::unit_motion;
    use rand::{Rng, SeedableRng};

    #[test]
    fn pushing_a_state_by_runs_of_cells_matches_pushing_it_cell_by_cell() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        // Narrow sweeps (runs) and sweeps past 90 degrees (cell by cell), on a few grids.
        // Against two references: the pushes offset by offset (the tie order), and, for each
        // cell alone, the most of its start and of every push and offset landing on it.
        for (lo_deg, hi_deg) in [(10.0, 40.0), (0.0, 30.0), (20.0, 120.0), (5.0, 180.0)] {
            for n in [180, 360, 1080] {
                let tf = TurnFree {
                    heading_deg: 0.0,
                    sweep_min_deg: lo_deg,
                    sweep_max_deg: hi_deg,
                    m: 1,
                    k: 1,
                    bins: n,
                };
                let la = Point::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
                let lb = Point::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
                let t = tf.tables(n, la, lb);
                let start: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
                let (mut dst, mut arg) = (start.clone(), vec![(0, false); n]);
                let (mut want, mut want_arg) = (start.clone(), vec![(0, false); n]);
                let pushes: Vec<(usize, f64)> = (0..5)
                    .map(|_| (rng.gen_range(0..n), rng.gen_range(-0.5..0.5)))
                    .collect();
                for &(a, v) in &pushes {
                    t.push(a, v, &mut dst, &mut arg);
                    // As pushes were made before: offset by offset, +j then -j.
                    let c = 2 * a + n;
                    for j in t.lo..=t.hi {
                        let mut to = |b: usize, w: f64, o: i32| {
                            let b = b % n;
                            if w > want[b] {
                                want[b] = w;
                                want_arg[b] = (o, false);
                            }
                        };
                        to(a + j, v + t.reach[j] * t.across[c + j], j as i32);
                        if j > 0 {
                            to(a + n - j, v + t.reach[j] * t.across[c - j], -(j as i32));
                        }
                    }
                }
                assert_eq!(arg, want_arg, "sweeps {lo_deg}..{hi_deg}, {n} cells");
                for (x, y) in dst.iter().zip(&want) {
                    assert!(
                        (x - y).abs() <= 1e-15,
                        "sweeps {lo_deg}..{hi_deg}, {n} cells"
                    );
                }
                // Cell by cell: the signed offsets o with a + o = b (mod n), |o| in lo..=hi.
                let value = |a: usize, v: f64, o: i64| {
                    let j = o.unsigned_abs() as usize;
                    v + t.reach[j] * t.across[(2 * a + n).checked_add_signed(o as isize).unwrap()]
                };
                let lands =
                    |a: usize, o: i64, b: usize| (a as i64 + o).rem_euclid(n as i64) == b as i64;
                for b in 0..n {
                    let mut most = start[b];
                    for &(a, v) in &pushes {
                        for j in t.lo..=t.hi {
                            for o in [j as i64, -(j as i64)] {
                                if lands(a, o, b) {
                                    most = most.max(value(a, v, o));
                                }
                            }
                        }
                    }
                    assert!(
                        (dst[b] - most).abs() <= 1e-15,
                        "sweeps {lo_deg}..{hi_deg}, {n} cells: cell {b} holds {} for {most}",
                        dst[b]
                    );
                    // A cell that a push raised names an offset of one that reaches its value.
                    if dst[b] > start[b] {
                        let o = arg[b].0 as i64;
                        let reached = (o.unsigned_abs() as usize) >= t.lo
                            && pushes.iter().any(|&(a, v)| {
                                lands(a, o, b) && (value(a, v, o) - dst[b]).abs() <= 1e-15
                            });
                        assert!(reached, "sweeps {lo_deg}..{hi_deg}, {n} cells: cell {b}");
                    }
                }
            }
        }
    }

    #[test]
    fn no_schedule_without_turns_goes_past_the_support_function() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..200 {
            let (m, k) = (rng.gen_range(0..8), rng.gen_range(0..5));
            let heading = rng.gen_range(-180.0..180.0);
            let tf = TurnFree {
                heading_deg: heading,
                sweep_min_deg: 10.0,
                sweep_max_deg: 40.0,
                m,
                k,
                bins: 180,
            };
            let la = Point::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            let lb = Point::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            let support = tf.support(la, lb).expect("a support");
            // The grid's own point is no better than the bound.
            assert!(la.dot(&support.a) + lb.dot(&support.b) <= support.upper + 1e-9);
            let mut prims = Vec::new();
            for _ in 0..m {
                let end = if rng.gen_bool(0.5) {
                    PivotEnd::S
                } else {
                    PivotEnd::N
                };
                let sweep = rng.gen_range(10.0..=40.0) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                prims.push(Primitive::pivot(end, sweep));
            }
            for _ in 0..k {
                let sense = if rng.gen_bool(0.5) {
                    TumbleSense::Forward
                } else {
                    TumbleSense::Backward
                };
                let at = rng.gen_range(0..=prims.len());
                prims.insert(at, Primitive::Tumble { sense });
            }
            let (mut a, mut b, mut h) = (Point::zeros(), Point::zeros(), heading);
            for p in &prims {
                let (da, db, next) = unit_motion(p, h, 1.0);
                a += da;
                b += db;
                h = next;
            }
            assert!(
                la.dot(&a) + lb.dot(&b) <= support.upper + 1e-9,
                "{} > {}",
                la.dot(&a) + lb.dot(&b),
                support.upper
            );
        }
    }

    /// The most `la . A + lb . B` of schedules with these sweeps, the tumbles after the
    /// pivot steps numbered in `at`, ends and senses chosen best (each primitive's part
    /// depends only on the heading line, so each is chosen alone).
    fn best_value(heading: f64, sweeps: &[f64], at: &[usize], la: Point, lb: Point) -> f64 {
        let mut h = heading;
        let mut value = 0.0;
        let tumbles = |h: f64| {
            let (_, db, _) = unit_motion(
                &Primitive::Tumble {
                    sense: TumbleSense::Forward,
                },
                h,
                1.0,
            );
            lb.dot(&db).abs()
        };
        value += at.iter().filter(|&&p| p == 0).count() as f64 * tumbles(h);
        for (j, &sweep) in sweeps.iter().enumerate() {
            let best = [PivotEnd::S, PivotEnd::N]
                .into_iter()
                .map(|end| {
                    let (da, _, next) = unit_motion(&Primitive::pivot(end, sweep), h, 1.0);
                    (la.dot(&da), next)
                })
                .max_by(|x, y| x.0.total_cmp(&y.0))
                .unwrap();
            value += best.0;
            h = best.1;
            value += at.iter().filter(|&&p| p == j + 1).count() as f64 * tumbles(h);
        }
        value
    }

    #[test]
    fn schedules_climbing_towards_the_support_function_stay_below_it() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..60 {
            let (m, k) = (rng.gen_range(1..9), rng.gen_range(0..6));
            let heading = rng.gen_range(-180.0..180.0);
            let (lo, hi) = (10.0, 40.0);
            let tf = TurnFree {
                heading_deg: heading,
                sweep_min_deg: lo,
                sweep_max_deg: hi,
                m,
                k,
                bins: 360,
            };
            let la = Point::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            let lb = Point::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            let support = tf.support(la, lb).unwrap();
            let upper = support.upper;
            // The grid's own path, its sweeps clamped to the limits, comes near the bound.
            let own: Vec<f64> = support
                .sweeps_deg
                .iter()
                .map(|t| t.signum() * t.abs().clamp(lo, hi))
                .collect();
            let own_value = best_value(heading, &own, &vec![support.tumbles_after; k], la, lb);
            assert!(
                own_value >= upper - 3.0 * support.slack,
                "{own_value} << {upper}"
            );
            assert!(la.dot(&support.a) + lb.dot(&support.b) >= upper - support.slack - 1e-9);
            // About as tight as rounding each heading to the grid (its Lipschitz bound), with
            // a margin.
            let lipschitz =
                0.5 * 0.5f64.to_radians() * (m as f64 * la.norm() + k as f64 * lb.norm());
            assert!(
                support.slack <= 1.25 * lipschitz,
                "{} > {lipschitz}",
                support.slack
            );
            let sign = |r: &mut rand_chacha::ChaCha8Rng| if r.gen_bool(0.5) { 1.0 } else { -1.0 };
            let mut value = f64::NEG_INFINITY;
            for _ in 0..6 {
                let mut sweeps: Vec<f64> = (0..m)
                    .map(|_| sign(&mut rng) * rng.gen_range(lo..=hi))
                    .collect();
                let mut at: Vec<usize> = (0..k).map(|_| rng.gen_range(0..=m)).collect();
                let mut here = best_value(heading, &sweeps, &at, la, lb);
                for it in 0..2000 {
                    let size = 10.0 * (1.0 - it as f64 / 2000.0) + 0.1;
                    let (old_sweeps, old_at) = (sweeps.clone(), at.clone());
                    if k > 0 && rng.gen_bool(0.2) {
                        at[rng.gen_range(0..k)] = rng.gen_range(0..=m);
                    } else {
                        let j = rng.gen_range(0..m);
                        let flip = if rng.gen_bool(0.1) { -1.0 } else { 1.0 };
                        let mag = (sweeps[j].abs() + rng.gen_range(-size..size)).clamp(lo, hi);
                        sweeps[j] = flip * sweeps[j].signum() * mag;
                    }
                    let next = best_value(heading, &sweeps, &at, la, lb);
                    if next >= here {
                        here = next;
                    } else {
                        (sweeps, at) = (old_sweeps, old_at);
                    }
                }
                value = value.max(here);
            }
            value = value.max(own_value);
            // Pruned by a coarser grid's bounds at any level, still a bound.
            let coarse = TurnFree {
                bins: 120,
                ..tf.clone()
            }
            .to_go(la, lb)
            .unwrap();
            let fine = TurnFree {
                bins: 360,
                ..tf.clone()
            };
            for level in [value - 0.05, value, value + 0.05] {
                let pruned = fine.support_below(la, lb, Some((level, &coarse))).unwrap();
                assert!(pruned.upper >= value - 1e-9, "{} < {value}", pruned.upper);
            }
            assert!(value <= upper + 1e-9, "{value} > {upper}");
        }
    }

    #[test]
    fn a_swinging_walk_and_tumbles_along_the_start_lie_within_the_support_function() {
        let tf = TurnFree {
            heading_deg: 0.0,
            sweep_min_deg: 10.0,
            sweep_max_deg: 40.0,
            m: 6,
            k: 3,
            bins: 720,
        };
        let s = 20f64.to_radians().sin();
        let support = tf
            .support(Point::new(0.0, 1.0), Point::new(1.0, 0.0))
            .unwrap();
        // Sweeps of +-40 from heading 0: every mean heading at 20 degrees, each step s cos 20
        // across the start; the tumbles at heading 0. No step reaches more than s.
        assert!(support.upper >= 6.0 * s * 20f64.to_radians().cos() + 3.0);
        assert!(support.upper <= 6.0 * s + 3.0 + 0.03);
    }
}
