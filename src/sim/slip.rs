//! Slip: the stochastic departure from the rigid model that the paper's open-loop runs show
//! ("un-modeled friction" at the pivots).
//!
//! Per robot and per pivot step the realised sweep is `theta (1 + e)`, `e ~ N(0, sigma_sweep)`,
//! and the pivot point slides by a 2-D `N(0, sigma_pivot^2 I)`; per tumble the advance is
//! `t (1 + e_t)`, `e_t ~ N(0, sigma_tumble)`, plus the same slide. Turns in place do not slip.
//! Headings follow the field: the shared heading after a step is the rigid model's. Draws are
//! independent per robot and step, from the caller's seeded generator.

use super::SwarmState;
use crate::geometry::Point;
use crate::geometry::{heading_vector, rotate};
use crate::motion::{Primitive, Schedule};
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// Default relative spread of a pivot step's sweep.
pub const DEFAULT_SIGMA_SWEEP: f64 = 0.10;
/// Default spread of a pivot point's slide per step (mm, each axis).
pub const DEFAULT_SIGMA_PIVOT_MM: f64 = 0.2;
/// Default relative spread of a tumble's advance.
pub const DEFAULT_SIGMA_TUMBLE: f64 = 0.03;

/// The slip model's spreads (standard deviations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// Relative spread of a pivot step's sweep. Default [`DEFAULT_SIGMA_SWEEP`].
    pub sigma_sweep: f64,
    /// Slide of the pivot point per pivot step and per tumble (mm, each axis). Default
    /// [`DEFAULT_SIGMA_PIVOT_MM`].
    pub sigma_pivot_mm: f64,
    /// Relative spread of a tumble's advance. Default [`DEFAULT_SIGMA_TUMBLE`].
    pub sigma_tumble: f64,
}

impl Default for Slip {
    fn default() -> Self {
        Slip {
            sigma_sweep: DEFAULT_SIGMA_SWEEP,
            sigma_pivot_mm: DEFAULT_SIGMA_PIVOT_MM,
            sigma_tumble: DEFAULT_SIGMA_TUMBLE,
        }
    }
}

/// A standard normal draw.
fn gauss(rng: &mut impl Rng) -> f64 {
    Normal::new(0.0, 1.0).expect("unit normal").sample(rng)
}

impl Slip {
    /// Apply one primitive with slip to `state`: robot `i` has pivot separation
    /// `separations[i]` (of the primitive's mode) and tumble length `tumble_lengths[i]`.
    pub fn apply(
        &self,
        rng: &mut impl Rng,
        state: &mut SwarmState,
        primitive: &Primitive,
        separations: &[f64],
        tumble_lengths: &[f64],
    ) {
        let u = heading_vector(state.heading_deg);
        for ((p, &s), &t) in state
            .positions
            .iter_mut()
            .zip(separations)
            .zip(tumble_lengths)
        {
            match *primitive {
                Primitive::Pivot { end, sweep_deg, .. } => {
                    // The pivot at offset(end) s along u; the centre swings about it.
                    let arm = end.offset() * s * u;
                    let sweep = sweep_deg * (1.0 + self.sigma_sweep * gauss(rng));
                    let slide = self.slide(rng);
                    *p = *p + arm + slide - rotate(arm, sweep);
                }
                Primitive::Tumble { sense } => {
                    let advance = t * (1.0 + self.sigma_tumble * gauss(rng));
                    let slide = self.slide(rng);
                    *p += sense.sign() * advance * u + slide;
                }
                Primitive::Turn { .. } => {}
            }
        }
        state.heading_deg += primitive.heading_change();
    }

    /// The spread (mm, root of the summed variances over both axes) of the worst robot's
    /// final position after `schedule` executed open loop: per pivot step the sweep error
    /// moves the centre by `s sin(theta) / 2` per unit of relative sweep error, per tumble the
    /// advance by `t`, and each adds the slide's two axes.
    pub fn spread_mm(
        &self,
        schedule: &Schedule,
        separations: &[f64],
        tumble_lengths: &[f64],
    ) -> f64 {
        separations
            .iter()
            .zip(tumble_lengths)
            .map(|(&s, &t)| {
                let slide = 2.0 * self.sigma_pivot_mm.powi(2);
                schedule
                    .steps
                    .iter()
                    .map(|step| match step.primitive {
                        Primitive::Pivot { sweep_deg, .. } => {
                            let theta = sweep_deg.to_radians().abs();
                            (self.sigma_sweep * theta * 0.5 * s).powi(2) + slide
                        }
                        Primitive::Tumble { .. } => (self.sigma_tumble * t).powi(2) + slide,
                        Primitive::Turn { .. } => 0.0,
                    })
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max)
    }

    fn slide(&self, rng: &mut impl Rng) -> Point {
        Point::new(gauss(rng), gauss(rng)) * self.sigma_pivot_mm
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{PivotEnd, TumbleSense};
    use crate::sim::Simulator;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn state() -> SwarmState {
        SwarmState {
            positions: vec![Point::new(0.0, 0.0), Point::new(20.0, 5.0)],
            heading_deg: 30.0,
        }
    }

    #[test]
    fn without_spread_slip_is_the_rigid_model() {
        let none = Slip {
            sigma_sweep: 0.0,
            sigma_pivot_mm: 0.0,
            sigma_tumble: 0.0,
        };
        let robots = [
            crate::Design::Secondary.robot("a", 3.0),
            crate::Design::Secondary.robot("b", 9.0),
        ];
        let sim = Simulator::new(&robots);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for p in [
            Primitive::pivot(PivotEnd::N, 25.0),
            Primitive::pivot(PivotEnd::S, -25.0),
            Primitive::Tumble {
                sense: TumbleSense::Backward,
            },
            Primitive::Turn { angle_deg: 40.0 },
        ] {
            let (mut slipped, mut rigid) = (state(), state());
            none.apply(&mut rng, &mut slipped, &p, &[3.0, 9.0], &[10.0, 10.0]);
            sim.apply(&mut rigid, &p).unwrap();
            for (a, b) in slipped.positions.iter().zip(&rigid.positions) {
                assert!((a - b).norm() < 1e-12, "{p:?}: {a} vs {b}");
            }
            assert!((slipped.heading_deg - rigid.heading_deg).abs() < 1e-12);
        }
    }

    #[test]
    fn a_tumble_slips_by_its_spreads() {
        // Many tumbles of one 10 mm robot: the advance's spread is 3 % of 10 mm and the slide
        // adds 0.2 mm on each axis.
        let slip = Slip::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let runs = 20_000;
        let (mut along, mut across) = (Vec::new(), Vec::new());
        for _ in 0..runs {
            let mut s = SwarmState {
                positions: vec![Point::zeros()],
                heading_deg: 0.0,
            };
            let p = Primitive::Tumble {
                sense: TumbleSense::Forward,
            };
            slip.apply(&mut rng, &mut s, &p, &[5.0], &[10.0]);
            along.push(s.positions[0].x);
            across.push(s.positions[0].y);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let sd = |v: &[f64]| {
            let m = mean(v);
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        assert!((mean(&along) - 10.0).abs() < 0.01);
        assert!((sd(&along) - 0.3f64.hypot(0.2)).abs() < 0.01);
        assert!(mean(&across).abs() < 0.01);
        assert!((sd(&across) - 0.2).abs() < 0.01);
    }
}
