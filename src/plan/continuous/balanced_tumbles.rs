//! Tumble legs on one line made whole in balance: each one run of whole tumbles, turned off
//! the line so that their sum stays the solution's.

use super::model::LegRule;
use super::Leg;
use crate::geometry::Point;

/// Most variants [`tilted_in_balance`] returns.
const BALANCED_VARIANTS: usize = 16;

/// Two or three tumble legs along one line, not all of whole length, made whole and turned
/// off the line so that their sum is the same: each leg `k` has `n_k` tumbles (its length
/// rounded up), `c_k` of them along the line and `sigma_k sqrt(n_k^2 - c_k^2)` across it, with
/// `sum c_k` the solution's and the parts across in balance. Each is then one run of tumbles,
/// where each fractional leg would be two runs and a turn between. The along-line parts stay
/// near the solution's (whose stations keep the walls): one leg gives to another, `c_j + t`,
/// `c_k - t`, with the least `|t|` that balances them, over the sides and pairs; the
/// [`BALANCED_VARIANTS`] nearest are returned, as few of them may keep the walls (legs of
/// 3.95, 1.70 and 1.85 units, say, make 4, 2 and 2 whole tumbles). None where the legs are not
/// on one line. The walk legs stay free.
pub(super) fn tilted_in_balance(legs: &[Leg], noise: f64) -> Vec<Vec<(usize, LegRule)>> {
    let tumbling: Vec<usize> = (0..legs.len())
        .filter(|&k| !legs[k].walk && legs[k].d.norm() > noise)
        .collect();
    let count = tumbling.len();
    if !(2..=3).contains(&count) {
        return Vec::new();
    }
    let b: Point = tumbling.iter().map(|&k| legs[k].d).sum();
    let u = b / b.norm();
    let across = crate::geometry::rotate(u, 90.0);
    let along: Vec<f64> = tumbling.iter().map(|&k| legs[k].d.dot(&u)).collect();
    let whole: Vec<f64> = tumbling
        .iter()
        .map(|&k| (legs[k].d.norm() - 1e-9).ceil())
        .collect();
    let on_line = tumbling
        .iter()
        .all(|&k| legs[k].d.dot(&u) > 0.0 && across.dot(&legs[k].d).abs() <= noise);
    let fractional = tumbling
        .iter()
        .zip(&whole)
        .any(|(&k, n)| n - legs[k].d.norm() > noise);
    if !on_line || !fractional {
        return Vec::new();
    }
    // The parts across the line, signed, for along-line parts `c`.
    let imbalance = |c: &[f64], sigma: &[f64]| -> f64 {
        (0..count)
            .map(|i| sigma[i] * (whole[i] * whole[i] - c[i] * c[i]).max(0.0).sqrt())
            .sum()
    };
    let mut found: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::new();
    for mask in 0..1usize << (count - 1) {
        let sigma: Vec<f64> = (0..count)
            .map(|i| {
                if i > 0 && mask >> (i - 1) & 1 == 1 {
                    -1.0
                } else {
                    1.0
                }
            })
            .collect();
        for j in 0..count {
            for k in (0..count).filter(|&k| k != j) {
                let shifted = |t: f64| {
                    let mut c = along.clone();
                    c[j] += t;
                    c[k] -= t;
                    c
                };
                let (lo, hi) = (
                    (-along[j]).max(along[k] - whole[k]),
                    (whole[j] - along[j]).min(along[k]),
                );
                // The root nearest t = 0 on either side: a sign change between samples, then
                // bisection.
                const SAMPLES: usize = 64;
                let f = |t: f64| imbalance(&shifted(t), &sigma);
                for end in [hi, lo] {
                    let mut prev = 0.0;
                    for s in 1..=SAMPLES {
                        let t = end * s as f64 / SAMPLES as f64;
                        if f(prev).signum() != f(t).signum() {
                            let (mut a, mut z) = (prev, t);
                            for _ in 0..60 {
                                let mid = 0.5 * (a + z);
                                if f(a).signum() == f(mid).signum() {
                                    a = mid;
                                } else {
                                    z = mid;
                                }
                            }
                            found.push((a.abs(), shifted(a), sigma.clone()));
                            break;
                        }
                        prev = t;
                    }
                }
            }
        }
    }
    found.sort_by(|x, y| x.0.total_cmp(&y.0));
    // One leg giving t to another is the other giving -t.
    found.dedup_by(|x, y| x.2 == y.2 && x.1.iter().zip(&y.1).all(|(a, b)| (a - b).abs() <= 1e-9));
    found
        .into_iter()
        .take(BALANCED_VARIANTS)
        .map(|(_, c, sigma)| {
            let mut fixed: Vec<(usize, LegRule)> = (0..legs.len())
                .filter(|&k| !legs[k].walk && !tumbling.contains(&k))
                .map(|k| (k, LegRule::Fixed(Point::zeros())))
                .collect();
            for (i, &k) in tumbling.iter().enumerate() {
                let y = sigma[i] * (whole[i] * whole[i] - c[i] * c[i]).max(0.0).sqrt();
                fixed.push((k, LegRule::Fixed(c[i] * u + y * across)));
            }
            fixed.sort_by_key(|&(k, _)| k);
            fixed
        })
        .collect()
}
