//! The paper's closed forms for pivot-walking paths, and the circle they left underived.
//!
//! All functions take a robot of pivot separation `s` (mm) starting at the origin with heading 0;
//! rotate and translate the result for other starts. Angles in degrees.

use crate::geometry::Point;

fn floor_half(i: i64) -> f64 {
    i.div_euclid(2) as f64
}

fn sign(i: i64) -> f64 {
    if i.rem_euclid(2) == 0 {
        1.0
    } else {
        -1.0
    }
}

/// The paper's Eqs. (3)-(4), exactly as printed: centre after `k` steps whose odd steps are
/// P(S, +theta1) and even steps P(N, -theta2), from heading 0 at the origin.
///
/// Eq. (3) (x) agrees with the rigid model for all angles. Eq. (4) (y) agrees only when
/// theta1 = theta2 (MODEL.md's erratum); use the simulator for anything else.
pub fn paper_eq34(s: f64, theta1_deg: f64, theta2_deg: f64, k: usize) -> Point {
    let (t1, t2) = (theta1_deg.to_radians(), theta2_deg.to_radians());
    let mut p = Point::zeros();
    for i in 1..=k as i64 {
        let a1 = sign(i) * floor_half(i) * t1 + sign(i - 1) * floor_half(i - 1) * t2;
        let a2 = sign(i - 1) * floor_half(i + 1) * t1 + sign(i) * floor_half(i) * t2;
        p.x += sign(i) * a1.cos() + sign(i - 1) * a2.cos();
        p.y += sign(i) * a1.sin() + sign(i - 1) * a2.sin();
    }
    p * (s / 2.0)
}

/// Straight path: P(S, theta/2), then `k - 1` full steps alternating ends and signs, then a last
/// half step that brings the heading back to 0 (`k` full-step equivalents, `k >= 1`).
///
/// The centre moves `k s sin(theta/2)` at right angles to the heading. For odd `k` the last half
/// step falls on the north end and leaves a drift of `s (cos(theta/2) - 1)` along the heading;
/// for even `k` the path is exactly straight.
pub fn straight_path(s: f64, theta_deg: f64, k: usize) -> Point {
    let half = (theta_deg / 2.0).to_radians();
    let across = k as f64 * s * half.sin();
    let along = if k % 2 == 1 {
        s * (half.cos() - 1.0)
    } else {
        0.0
    };
    Point::new(along, across)
}

/// The triangular path: `k` steps P(S, +theta), P(N, -theta), ... then `k` steps P(S, -theta),
/// P(N, +theta), ... (`k` even). The centre returns to its start line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrianglePath {
    /// Base d = 2 k s sin^2(theta/2), walked against the heading (towards -x).
    pub base: f64,
    /// Height h = (d/2) cot(theta/2), reached after the first `k` steps.
    pub height: f64,
}

impl TrianglePath {
    pub fn new(s: f64, theta_deg: f64, k: usize) -> Self {
        let half = (theta_deg / 2.0).to_radians();
        let base = 2.0 * k as f64 * s * half.sin().powi(2);
        TrianglePath {
            base,
            height: base / 2.0 / half.tan(),
        }
    }

    /// Centre at the apex (after the first `k` steps).
    pub fn apex(&self) -> Point {
        Point::new(-self.base / 2.0, self.height)
    }

    /// Centre at the end (after all `2k` steps).
    pub fn end(&self) -> Point {
        Point::new(-self.base, 0.0)
    }
}

/// The circular path: steps alternate P(S, +theta1), P(N, -theta2) with theta1 != theta2.
///
/// Each complete step (the pair) is the same body-fixed rigid motion, a rotation by
/// theta1 - theta2 about one fixed point; so the centre after every complete step lies on a
/// circle about that point. Composing the two pivot rotations (complex numbers,
/// a = e^{-i theta2}, b = e^{i theta1}, pivots at -s/2 and +s/2) puts the circle's centre at
/// `c = (s/2) (2b - 1 - ab) / (1 - ab)` from the start, and its radius is
///
/// `r_c = (s/2) sqrt(6 - 4 cos theta1 - 4 cos theta2 + 2 cos(theta1 - theta2)) / (2 |sin((theta1 - theta2)/2)|)`.
///
/// For theta2 = 0 this is s/2 (a pure rotation about the south pivot); as theta2 -> theta1 it
/// grows without bound (the straight line).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CirclePath {
    pub centre: Point,
    pub radius: f64,
}

impl CirclePath {
    /// `None` when theta1 = theta2 (the path is a line).
    pub fn new(s: f64, theta1_deg: f64, theta2_deg: f64) -> Option<Self> {
        let (t1, t2) = (theta1_deg.to_radians(), theta2_deg.to_radians());
        let denom = (0.5 * (t1 - t2)).sin().abs();
        if denom < 1e-12 {
            return None;
        }
        let radius = 0.5
            * s
            * (6.0 - 4.0 * t1.cos() - 4.0 * t2.cos() + 2.0 * (t1 - t2).cos())
                .max(0.0)
                .sqrt()
            / (2.0 * denom);
        // c = (s/2) (2b - 1 - ab) / (1 - ab), complex arithmetic by hand.
        let (nr, ni) = (
            2.0 * t1.cos() - 1.0 - (t1 - t2).cos(),
            2.0 * t1.sin() - (t1 - t2).sin(),
        );
        let (dr, di) = (1.0 - (t1 - t2).cos(), -(t1 - t2).sin());
        let d2 = dr * dr + di * di;
        let centre = Point::new((nr * dr + ni * di) / d2, (ni * dr - nr * di) / d2) * (0.5 * s);
        Some(CirclePath { centre, radius })
    }
}
