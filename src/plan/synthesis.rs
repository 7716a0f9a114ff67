//! From displacements in (A, B) space to whole steps with exact sweep angles.
//!
//! Every step of a pivot walk P(e, theta), P(e', -theta), ... moves a unit robot by the same
//! vector, of length sin(|theta|/2), at 90 + theta/2 degrees from the heading it starts at (S
//! first; other ends and signs mirror it). So `m` steps cover `m sin(theta/2)` exactly, and a
//! continuous sweep within [theta_min, theta_max] absorbs the rounding of `m`. Where no single
//! walk fits (short legs, or a fixed sweep), the leg is split over two headings: two walks of
//! lengths L1, L2 reach any |d| in [|L1 - L2|, L1 + L2]. Tumbles move exactly one unit each,
//! likewise split over two headings. Turns in place set headings; where they are forbidden, a
//! turn by delta is made of pivot steps P(S, a), P(N, b), P(S, a) with
//! b = 2 asin(sin(delta/2) / 2) and a = (delta - b) / 2, which leave every centre in place.

use super::instance::Instance;
use crate::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use crate::sim::{heading_vector, Point};

/// Wrap an angle to (-180, 180].
pub fn wrap_deg(a: f64) -> f64 {
    let mut x = a % 360.0;
    if x <= -180.0 {
        x += 360.0;
    } else if x > 180.0 {
        x -= 360.0;
    }
    x
}

fn angle_of(v: Point) -> f64 {
    v.y.atan2(v.x).to_degrees()
}

/// Builds a schedule while tracking the heading and the unit displacements.
pub struct Builder<'a> {
    inst: &'a Instance,
    /// Robot separations and starts, to keep split apexes inside the workspace.
    seps: &'a [f64],
    tumbles: &'a [f64],
    starts: &'a [Point],
    margins: Vec<f64>,
    pub schedule: Schedule,
    pub heading: f64,
    pub a: Point,
    pub b: Point,
    dt: f64,
}

/// Why a displacement could not be turned into steps.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthesisError(pub String);

const EPS: f64 = 1e-12;

impl<'a> Builder<'a> {
    pub fn new(
        inst: &'a Instance,
        seps: &'a [f64],
        tumbles: &'a [f64],
        starts: &'a [Point],
        margins: Vec<f64>,
    ) -> Self {
        Builder {
            inst,
            seps,
            tumbles,
            starts,
            margins,
            schedule: Schedule::new(),
            heading: inst.heading_deg,
            a: Point::zeros(),
            b: Point::zeros(),
            dt: 1.0 / inst.limits.step_rate_hz,
        }
    }

    fn sin_half(deg: f64) -> f64 {
        (deg / 2.0).to_radians().sin()
    }

    /// Turn the heading to `target` (mod 360).
    fn turn_to(&mut self, target: f64) -> Result<(), SynthesisError> {
        let delta = wrap_deg(target - self.heading);
        if delta.abs() < 1e-10 {
            return Ok(());
        }
        if self.inst.limits.turn_in_place {
            self.schedule
                .push(Primitive::Turn { angle_deg: delta }, self.dt);
            self.heading += delta;
            return Ok(());
        }
        let pieces = turn_gadget_pieces(delta, self.inst.limits.sweep_min_deg, self.inst.limits.sweep_max_deg)
            .ok_or_else(|| SynthesisError(format!("no pivot-step sequence turns the heading by {delta:.3} deg within the sweep limits")))?;
        for piece in pieces {
            let (a, b) = gadget_angles(piece);
            for (end, sweep) in [(PivotEnd::S, a), (PivotEnd::N, b), (PivotEnd::S, a)] {
                self.push_pivot(end, sweep);
            }
        }
        Ok(())
    }

    fn push_pivot(&mut self, end: PivotEnd, sweep: f64) {
        let p = Primitive::pivot(end, sweep);
        let (da, _, heading) = crate::sim::unit_motion(&p, self.heading, 1.0);
        self.a += da;
        self.heading = heading;
        self.schedule.push(p, self.dt);
    }

    /// A walk of `m` steps with sweep `theta` (> 0) moving along `dir` (unit vector).
    fn walk(&mut self, dir: Point, theta: f64, m: usize) -> Result<(), SynthesisError> {
        let base = angle_of(dir);
        // (first end, sweep sign, direction offset from the heading).
        let variants = [
            (PivotEnd::S, 1.0, 90.0 + theta / 2.0),
            (PivotEnd::S, -1.0, -90.0 - theta / 2.0),
            (PivotEnd::N, 1.0, -90.0 + theta / 2.0),
            (PivotEnd::N, -1.0, 90.0 - theta / 2.0),
        ];
        let (end, sign, offset) = variants
            .into_iter()
            .min_by(|x, y| {
                let tx = wrap_deg(base - x.2 - self.heading).abs();
                let ty = wrap_deg(base - y.2 - self.heading).abs();
                tx.total_cmp(&ty)
            })
            .expect("four variants");
        self.turn_to(base - offset)?;
        let (mut e, mut sweep) = (end, sign * theta);
        for _ in 0..m {
            self.push_pivot(e, sweep);
            e = e.other();
            sweep = -sweep;
        }
        Ok(())
    }

    fn tumble_group(&mut self, dir: Point, m: usize) -> Result<(), SynthesisError> {
        let base = angle_of(dir);
        // Heading along dir: T(+1), T(-1), ...; heading against dir: T(-1), T(+1), ...
        let forward = wrap_deg(base - self.heading).abs() <= 90.0;
        self.turn_to(if forward { base } else { base + 180.0 })?;
        let mut sense = if forward {
            TumbleSense::Forward
        } else {
            TumbleSense::Backward
        };
        for _ in 0..m {
            let p = Primitive::Tumble { sense };
            let (_, db, heading) = crate::sim::unit_motion(&p, self.heading, 1.0);
            self.b += db;
            self.heading = heading;
            self.schedule.push(p, self.dt);
            sense = match sense {
                TumbleSense::Forward => TumbleSense::Backward,
                TumbleSense::Backward => TumbleSense::Forward,
            };
        }
        Ok(())
    }

    /// Whether every robot at unit displacements (a, b) is inside the workspace.
    fn inside(&self, a: Point, b: Point) -> bool {
        self.starts.iter().enumerate().all(|(i, p)| {
            let q = p + self.seps[i] * a + self.tumbles[i] * b;
            self.inst.workspace.contains(q, self.margins[i] - 1e-6)
        })
    }

    /// Directions u1, u2 with L1 u1 + L2 u2 = d; of the two mirror solutions the one whose
    /// apex keeps the robots inside (`apex_ok`), else the first.
    fn split(d: Point, l1: f64, l2: f64, apex_ok: impl Fn(Point) -> bool) -> (Point, Point) {
        let len = d.norm();
        let base = angle_of(d);
        let cos = ((len * len + l1 * l1 - l2 * l2) / (2.0 * len * l1)).clamp(-1.0, 1.0);
        let gamma = cos.acos().to_degrees();
        let mut best = None;
        for g in [gamma, -gamma] {
            let u1 = heading_vector(base + g);
            let rest = d - l1 * u1;
            let u2 = if rest.norm() > EPS {
                rest / rest.norm()
            } else {
                u1
            };
            if best.is_none() || apex_ok(l1 * u1) {
                let ok = apex_ok(l1 * u1);
                best = Some((u1, u2));
                if ok {
                    break;
                }
            }
        }
        best.expect("two candidates")
    }

    /// Pivot walk(s) adding `d` to A exactly; a `skippable` leg shorter than 1e-6 is left to a
    /// later leg.
    pub fn pivot_leg(&mut self, d: Point, skippable: bool) -> Result<(), SynthesisError> {
        let len = d.norm();
        if len < 1e-13 || (skippable && len < 1e-6) {
            return Ok(());
        }
        let lim = self.inst.limits;
        let (smin, smax) = (
            Self::sin_half(lim.sweep_min_deg),
            Self::sin_half(lim.sweep_max_deg),
        );
        let m = ((len / smax) - 1e-9).ceil().max(1.0) as usize;
        let c = len / m as f64;
        if c >= smin - 1e-15 {
            let theta = 2.0 * c.min(1.0).asin().to_degrees();
            return self.walk(
                d / len,
                theta.clamp(lim.sweep_min_deg, lim.sweep_max_deg),
                m,
            );
        }
        // Two headings, the same sweep; M steps in all.
        let mut total = m.max(2);
        let mut c = (len / total as f64).max(smin);
        if total % 2 == 1 && c > len {
            total += 1;
            c = (len / total as f64).max(smin);
        }
        let (m1, m2) = (total.div_ceil(2), total / 2);
        let theta = 2.0 * c.min(1.0).asin().to_degrees();
        let (l1, l2) = (m1 as f64 * c, m2 as f64 * c);
        let (a0, b0) = (self.a, self.b);
        let (u1, u2) = Self::split(d, l1, l2, |apex| self.inside(a0 + apex, b0));
        self.walk(u1, theta, m1)?;
        self.walk(u2, theta, m2)
    }

    /// Tumbles adding `d` to B exactly. A `skippable` leg shorter than 1e-6 (solver noise) is
    /// left to a later leg.
    pub fn tumble_leg(&mut self, d: Point, skippable: bool) -> Result<(), SynthesisError> {
        let len = d.norm();
        if len < 1e-13 || (skippable && len < 1e-6) {
            return Ok(());
        }
        let whole = len.round();
        if whole >= 1.0 && (len - whole).abs() < 1e-9 {
            return self.tumble_group(d / len, whole as usize);
        }
        let total = (len.ceil() as usize).max(2);
        let (m1, m2) = (total.div_ceil(2), total / 2);
        let (a0, b0) = (self.a, self.b);
        let (u1, u2) = Self::split(d, m1 as f64, m2 as f64, |apex| self.inside(a0, b0 + apex));
        self.tumble_group(u1, m1)?;
        self.tumble_group(u2, m2)
    }
}

/// Sweeps (a, b) of the in-place turn P(S, a), P(N, b), P(S, a) by `delta` degrees.
pub fn gadget_angles(delta: f64) -> (f64, f64) {
    let b = 2.0 * ((delta / 2.0).to_radians().sin() / 2.0).asin().to_degrees();
    ((delta - b) / 2.0, b)
}

fn gadget_ok(delta: f64, lo: f64, hi: f64) -> bool {
    let (a, b) = gadget_angles(delta);
    let ok = |x: f64| x.abs() >= lo - 1e-9 && x.abs() <= hi + 1e-9;
    ok(a) && ok(b)
}

/// Split a turn into gadget turns whose sweeps all lie in [lo, hi]; `None` when none is found.
pub fn turn_gadget_pieces(delta: f64, lo: f64, hi: f64) -> Option<Vec<f64>> {
    for q in 1..=8 {
        let piece = delta / q as f64;
        if gadget_ok(piece, lo, hi) {
            return Some(vec![piece; q]);
        }
    }
    // Two unequal pieces, possibly of opposite signs.
    for k in 1..=720 {
        let x = -180.0 + 0.5 * k as f64;
        if gadget_ok(x, lo, hi) && gadget_ok(delta - x, lo, hi) {
            return Some(vec![x, delta - x]);
        }
    }
    None
}
