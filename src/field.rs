//! The field the coils must make for a motion schedule, and the coil currents behind it
//! (MODEL.md, "The field schedule").
//!
//! Units: seconds (s), millitesla (mT), amperes (A), degrees (deg), hertz (Hz).
//!
//! # Field direction
//! The field is `B = |B| (cos e cos a, cos e sin a, sin e)` with azimuth `a` and elevation `e`.
//! Its magnitude is always `|B|`: the field only rotates. Azimuths are not wrapped: like the
//! simulator's heading ([`crate::sim`]) they are the running sum of the heading changes, so the
//! azimuth at the end of every step equals the heading after it.
//!
//! Every step starts and ends with the robot lying flat, field horizontal along its heading
//! (`a = phi`, `e = 0`). Within a step, at fraction `f` of its duration (`0 <= f <= 1`):
//!
//! * **Pivot step** P(end, theta), split into three phases by the lift fraction `l`
//!   ([`FieldSettings::lift_fraction`], default [`DEFAULT_LIFT_FRACTION`] = 1/4):
//!   - *lift*, `0 <= f < l`: `a = phi`, `e` rises linearly from 0 to `+gamma` (S) or `-gamma` (N);
//!   - *sweep*, `l <= f <= 1 - l`: `e = +/-gamma`, `a` goes linearly from `phi` to `phi + theta`;
//!   - *lower*, `1 - l < f <= 1`: `a = phi + theta`, `e` returns linearly to 0.
//!
//!   With the default 1/4 : 1/2 : 1/4 split and equal step durations, the lower phase of one
//!   step and the lift phase of the next form one motion at constant rate straight through
//!   `e = 0`: in a pivot walk (S, N, S, ...) the elevation goes from `+gamma` directly to
//!   `-gamma` at fixed azimuth, and the robot passes through lying flat, both pivots on the
//!   floor, exactly at the step boundary. That is the moment the pivot changes ends, so the flat
//!   state at every boundary is physically necessary, not only a convention; it also matches the
//!   simulator's step-boundary states.
//! * **Tumble** T(sigma): the field turns at a constant rate along the half great circle in the
//!   vertical plane through `u(phi)`, direction `cos(pi f) u(phi) - sigma sin(pi f) z`: through
//!   `-z` for sigma = +1, through `+z` for sigma = -1. As azimuth/elevation: `a = phi` for
//!   `f < 1/2` and `phi + 180` from `f = 1/2` on (where the field is vertical and the simulator
//!   flips the heading), `e = -sigma 180 min(f, 1 - f)`.
//! * **Turn in place** R(delta): `e = 0`, `a` goes linearly from `phi` to `phi + delta`.
//!
//! Within each phase the field turns at a constant angular rate, and the direction is
//! continuous everywhere (inside steps, and across step boundaries, where it is always flat
//! along the heading). [`max_angular_rate_deg_per_s`] gives the largest rate of a step.
//!
//! Note: the simulator ([`crate::sim::unit_motion`]) spreads a pivot step's rotation linearly
//! over the whole step, whereas the field here sweeps only in the middle phase; the states at
//! step boundaries agree exactly, the instants inside a pivot step do not.
//!
//! # Sampling
//! [`field_schedule`] samples the field at `t = 0` (the start, flat along the initial heading),
//! at every grid time `k / rate` inside the schedule, and at every step's end (a grid time
//! within 1 ns of a step's end is replaced by the end). So consecutive samples are never more
//! than `1 / rate` apart, every step's end and the schedule's end are sampled, and a sample
//! attributed to step `k` lies in `(start_k, end_k]`.
//!
//! # Coils
//! Each axis carries the current `I = B_axis / k_axis`, with `k_axis` the pair's centre field
//! per ampere ([`CoilPair::field_constant_mt_per_a`]). [`coil_currents`] refuses a schedule
//! that needs more than the coil system's current limit on any axis at any sample.

use crate::motion::{PivotEnd, Primitive, Schedule, Step};
use crate::problem::{CoilPair, CoilSystem, Limits};
use nalgebra::Vector3;
use serde::Serialize;
use thiserror::Error;

/// Default sample rate of a field schedule (Hz).
pub const DEFAULT_SAMPLE_RATE_HZ: f64 = 100.0;
/// Default share of a pivot step's duration spent lifting (and, equally, lowering).
pub const DEFAULT_LIFT_FRACTION: f64 = 0.25;
/// Largest number of samples [`field_schedule`] makes.
pub const MAX_SAMPLES: usize = 10_000_000;
/// Grid times this close to a step's end (s) are replaced by the step's end.
const TIME_EPS_S: f64 = 1e-9;
/// Relative tolerance on the current limit (rounding of the field's components).
const LIMIT_REL_TOL: f64 = 1e-9;

/// Why a field or current schedule cannot be made.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FieldError {
    #[error("the sample rate must be positive and finite, got {0} Hz")]
    SampleRate(f64),
    #[error("the field magnitude must be positive and finite, got {0} mT")]
    FieldMagnitude(f64),
    #[error("the lift elevation must be strictly between 0 and 90 degrees, got {0}")]
    LiftElevation(f64),
    #[error("the lift fraction of a pivot step must be strictly between 0 and 0.5, got {0}")]
    LiftFraction(f64),
    #[error("the initial heading must be finite, got {0} deg")]
    Heading(f64),
    #[error("step {step} has duration {duration_s} s; it must be positive and finite")]
    Duration { step: usize, duration_s: f64 },
    #[error("step {step} has a non-finite angle {angle_deg} deg")]
    Angle { step: usize, angle_deg: f64 },
    #[error(
        "the schedule needs {needed} samples, more than the maximum {max}; lower the sample rate"
    )]
    TooManySamples { needed: f64, max: usize },
    #[error("coil axis {axis} has field constant {constant_mt_per_a} mT/A; it must be positive and finite")]
    FieldConstant { axis: char, constant_mt_per_a: f64 },
    #[error("the current limit must be positive, got {0} A")]
    LimitValue(f64),
    #[error(
        "at t = {t_s:.4} s the {axis} coils need {current_a:.4} A, more than the limit {limit_a} A"
    )]
    CurrentLimit {
        t_s: f64,
        /// Step the sample lies in; `None` for the start.
        step: Option<usize>,
        axis: char,
        current_a: f64,
        limit_a: f64,
    },
}

/// How the field schedule is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldSettings {
    /// Field magnitude |B| (mT); positive.
    pub field_mt: f64,
    /// Lift elevation gamma of pivot steps (deg); strictly between 0 and 90.
    pub lift_elevation_deg: f64,
    /// Samples per second (Hz); positive.
    pub sample_rate_hz: f64,
    /// Share of a pivot step's duration spent lifting, and again lowering; in (0, 0.5). The
    /// sweep takes the remaining `1 - 2 lift_fraction`.
    pub lift_fraction: f64,
}

impl FieldSettings {
    /// Settings for |B| = `field_mt` and gamma = `lift_elevation_deg`, with the default sample
    /// rate and lift fraction.
    pub fn new(field_mt: f64, lift_elevation_deg: f64) -> Self {
        FieldSettings {
            field_mt,
            lift_elevation_deg,
            sample_rate_hz: DEFAULT_SAMPLE_RATE_HZ,
            lift_fraction: DEFAULT_LIFT_FRACTION,
        }
    }

    /// Field magnitude and lift elevation from a problem's limits.
    pub fn from_limits(limits: &Limits) -> Self {
        FieldSettings::new(limits.field_mt, limits.lift_elevation_deg)
    }

    pub fn with_sample_rate(self, sample_rate_hz: f64) -> Self {
        FieldSettings {
            sample_rate_hz,
            ..self
        }
    }

    pub fn with_lift_fraction(self, lift_fraction: f64) -> Self {
        FieldSettings {
            lift_fraction,
            ..self
        }
    }

    /// Check every value.
    pub fn validate(&self) -> Result<(), FieldError> {
        if !(self.sample_rate_hz.is_finite() && self.sample_rate_hz > 0.0) {
            return Err(FieldError::SampleRate(self.sample_rate_hz));
        }
        if !(self.field_mt.is_finite() && self.field_mt > 0.0) {
            return Err(FieldError::FieldMagnitude(self.field_mt));
        }
        if !(self.lift_elevation_deg > 0.0 && self.lift_elevation_deg < 90.0) {
            return Err(FieldError::LiftElevation(self.lift_elevation_deg));
        }
        if !(self.lift_fraction > 0.0 && self.lift_fraction < 0.5) {
            return Err(FieldError::LiftFraction(self.lift_fraction));
        }
        Ok(())
    }
}

impl Default for FieldSettings {
    /// The defaults of [`Limits`] (10 mT, 30 deg), 100 Hz, lift fraction 1/4.
    fn default() -> Self {
        FieldSettings::from_limits(&Limits::default())
    }
}

/// The phase of the motion a field sample belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// The start: flat along the initial heading.
    Rest,
    /// Pivot step: elevation going from 0 to +/-gamma at fixed azimuth.
    Lift,
    /// Pivot step: azimuth sweeping at elevation +/-gamma.
    Sweep,
    /// Pivot step: elevation going back to 0 at fixed azimuth.
    Lower,
    /// Tumble: half great circle through -z or +z.
    Tumble,
    /// Turn in place: horizontal field turning.
    Turn,
}

/// A field direction: azimuth and elevation (deg) and the phase it belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldDirection {
    /// Azimuth (deg), not wrapped.
    pub azimuth_deg: f64,
    /// Elevation (deg), in [-90, 90].
    pub elevation_deg: f64,
    pub phase: Phase,
}

impl FieldDirection {
    /// Flat along `heading_deg`.
    pub fn flat(heading_deg: f64) -> Self {
        FieldDirection {
            azimuth_deg: heading_deg,
            elevation_deg: 0.0,
            phase: Phase::Rest,
        }
    }

    /// Unit vector (cos e cos a, cos e sin a, sin e).
    pub fn unit(&self) -> Vector3<f64> {
        let (sa, ca) = self.azimuth_deg.to_radians().sin_cos();
        let (se, ce) = self.elevation_deg.to_radians().sin_cos();
        Vector3::new(ce * ca, ce * sa, se)
    }
}

/// Field direction `fraction` (clamped to [0, 1]) of the way through `primitive`, started
/// from heading `heading_deg`, with lift elevation `lift_elevation_deg` and pivot lift fraction
/// `lift_fraction` (see the module documentation for the phases).
pub fn primitive_direction(
    primitive: &Primitive,
    heading_deg: f64,
    fraction: f64,
    lift_elevation_deg: f64,
    lift_fraction: f64,
) -> FieldDirection {
    let f = fraction.clamp(0.0, 1.0);
    match *primitive {
        Primitive::Pivot { end, sweep_deg, .. } => {
            let gamma = match end {
                PivotEnd::S => lift_elevation_deg,
                PivotEnd::N => -lift_elevation_deg,
            };
            let l = lift_fraction;
            if f < l {
                FieldDirection {
                    azimuth_deg: heading_deg,
                    elevation_deg: gamma * (f / l),
                    phase: Phase::Lift,
                }
            } else if f <= 1.0 - l {
                let progress = ((f - l) / (1.0 - 2.0 * l)).clamp(0.0, 1.0);
                FieldDirection {
                    azimuth_deg: heading_deg + sweep_deg * progress,
                    elevation_deg: gamma,
                    phase: Phase::Sweep,
                }
            } else {
                FieldDirection {
                    azimuth_deg: heading_deg + sweep_deg,
                    elevation_deg: gamma * ((1.0 - f) / l),
                    phase: Phase::Lower,
                }
            }
        }
        Primitive::Tumble { sense } => FieldDirection {
            azimuth_deg: if f >= 0.5 {
                heading_deg + 180.0
            } else {
                heading_deg
            },
            elevation_deg: -sense.sign() * 180.0 * f.min(1.0 - f),
            phase: Phase::Tumble,
        },
        Primitive::Turn { angle_deg } => FieldDirection {
            azimuth_deg: heading_deg + angle_deg * f,
            elevation_deg: 0.0,
            phase: Phase::Turn,
        },
    }
}

/// Largest angular rate (deg/s) of the field direction during `step`: the rate of the lift
/// and lower phases and of the sweep (azimuth rate times cos gamma) for a pivot step, 180 deg
/// over the duration for a tumble, |delta| over the duration for a turn.
pub fn max_angular_rate_deg_per_s(step: &Step, lift_elevation_deg: f64, lift_fraction: f64) -> f64 {
    let d = step.duration_s;
    match step.primitive {
        Primitive::Pivot { sweep_deg, .. } => {
            let lift = lift_elevation_deg.abs() / (lift_fraction * d);
            let sweep = sweep_deg.abs() * lift_elevation_deg.to_radians().cos()
                / ((1.0 - 2.0 * lift_fraction) * d);
            lift.max(sweep)
        }
        Primitive::Tumble { .. } => 180.0 / d,
        Primitive::Turn { angle_deg } => angle_deg.abs() / d,
    }
}

/// One sample of the field schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FieldSample {
    /// Time from the schedule's start (s).
    pub t_s: f64,
    /// Step the sample lies in (the step that ends there for a step's end); `None` for the
    /// start.
    pub step: Option<usize>,
    /// Fraction of the step's duration elapsed, in (0, 1]; 0 for the start.
    pub fraction: f64,
    pub phase: Phase,
    /// Azimuth (deg), not wrapped.
    pub azimuth_deg: f64,
    /// Elevation (deg).
    pub elevation_deg: f64,
    pub bx_mt: f64,
    pub by_mt: f64,
    pub bz_mt: f64,
}

impl FieldSample {
    fn new(
        t_s: f64,
        step: Option<usize>,
        fraction: f64,
        dir: FieldDirection,
        field_mt: f64,
    ) -> Self {
        let b = field_mt * dir.unit();
        FieldSample {
            t_s,
            step,
            fraction,
            phase: dir.phase,
            azimuth_deg: dir.azimuth_deg,
            elevation_deg: dir.elevation_deg,
            bx_mt: b.x,
            by_mt: b.y,
            bz_mt: b.z,
        }
    }

    /// The field vector (mT).
    pub fn field(&self) -> Vector3<f64> {
        Vector3::new(self.bx_mt, self.by_mt, self.bz_mt)
    }
}

fn check_schedule(schedule: &Schedule, heading_deg: f64) -> Result<(), FieldError> {
    if !heading_deg.is_finite() {
        return Err(FieldError::Heading(heading_deg));
    }
    for (k, step) in schedule.steps.iter().enumerate() {
        if !(step.duration_s.is_finite() && step.duration_s > 0.0) {
            return Err(FieldError::Duration {
                step: k,
                duration_s: step.duration_s,
            });
        }
        let angle = step.primitive.heading_change();
        if !angle.is_finite() {
            return Err(FieldError::Angle {
                step: k,
                angle_deg: angle,
            });
        }
    }
    Ok(())
}

/// The field the coils must make for `schedule`, started from heading `heading_deg` (deg),
/// sampled as described in the module documentation: the start at `t = 0`, the grid
/// `k / settings.sample_rate_hz`, and every step's end.
pub fn field_schedule(
    schedule: &Schedule,
    heading_deg: f64,
    settings: &FieldSettings,
) -> Result<Vec<FieldSample>, FieldError> {
    settings.validate()?;
    check_schedule(schedule, heading_deg)?;
    let rate = settings.sample_rate_hz;
    let needed = schedule.duration_s() * rate + schedule.len() as f64 + 1.0;
    if needed.is_nan() || needed > MAX_SAMPLES as f64 {
        return Err(FieldError::TooManySamples {
            needed,
            max: MAX_SAMPLES,
        });
    }
    let mut samples = Vec::with_capacity(needed as usize + 1);
    samples.push(FieldSample::new(
        0.0,
        None,
        0.0,
        FieldDirection::flat(heading_deg),
        settings.field_mt,
    ));
    let mut heading = heading_deg;
    let mut t0 = 0.0;
    // Next grid index to place.
    let mut k: u64 = 1;
    for (index, step) in schedule.steps.iter().enumerate() {
        let t1 = t0 + step.duration_s;
        let mut push = |t: f64, fraction: f64| {
            let dir = primitive_direction(
                &step.primitive,
                heading,
                fraction,
                settings.lift_elevation_deg,
                settings.lift_fraction,
            );
            samples.push(FieldSample::new(
                t,
                Some(index),
                fraction,
                dir,
                settings.field_mt,
            ));
        };
        loop {
            let t = k as f64 / rate;
            if t > t1 - TIME_EPS_S {
                break;
            }
            if t > t0 {
                push(t, ((t - t0) / step.duration_s).clamp(0.0, 1.0));
            }
            k += 1;
        }
        push(t1, 1.0);
        // Skip a grid time that coincides with this step's end.
        while (k as f64 / rate) <= t1 + TIME_EPS_S {
            k += 1;
        }
        heading += step.primitive.heading_change();
        t0 = t1;
    }
    Ok(samples)
}

/// Coil currents (A) at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurrentSample {
    pub t_s: f64,
    pub step: Option<usize>,
    pub ix_a: f64,
    pub iy_a: f64,
    pub iz_a: f64,
}

impl CurrentSample {
    pub fn currents(&self) -> [f64; 3] {
        [self.ix_a, self.iy_a, self.iz_a]
    }
}

const AXES: [char; 3] = ['x', 'y', 'z'];

fn field_constants(coils: &CoilSystem) -> Result<[f64; 3], FieldError> {
    let mut k = [0.0; 3];
    for (i, pair) in coils.axes.iter().enumerate() {
        let c = CoilPair::field_constant_mt_per_a(pair);
        if !(c.is_finite() && c > 0.0) {
            return Err(FieldError::FieldConstant {
                axis: AXES[i],
                constant_mt_per_a: c,
            });
        }
        k[i] = c;
    }
    Ok(k)
}

/// Currents (A) on the x, y, z coil pairs for the field `b_mt` (mT): component / field
/// constant. No limit check.
pub fn axis_currents(coils: &CoilSystem, b_mt: [f64; 3]) -> Result<[f64; 3], FieldError> {
    let k = field_constants(coils)?;
    Ok([b_mt[0] / k[0], b_mt[1] / k[1], b_mt[2] / k[2]])
}

/// Coil currents for every field sample; refuses the first sample (in time) that needs more
/// than `coils.current_limit_a` on any axis, naming its time and axis.
pub fn coil_currents(
    samples: &[FieldSample],
    coils: &CoilSystem,
) -> Result<Vec<CurrentSample>, FieldError> {
    let k = field_constants(coils)?;
    let limit = coils.current_limit_a;
    if limit.is_nan() || limit <= 0.0 {
        return Err(FieldError::LimitValue(limit));
    }
    let allowed = limit * (1.0 + LIMIT_REL_TOL);
    samples
        .iter()
        .map(|s| {
            let i = [s.bx_mt / k[0], s.by_mt / k[1], s.bz_mt / k[2]];
            for (axis, &current_a) in AXES.iter().zip(&i) {
                if current_a.is_nan() || current_a.abs() > allowed {
                    return Err(FieldError::CurrentLimit {
                        t_s: s.t_s,
                        step: s.step,
                        axis: *axis,
                        current_a,
                        limit_a: limit,
                    });
                }
            }
            Ok(CurrentSample {
                t_s: s.t_s,
                step: s.step,
                ix_a: i[0],
                iy_a: i[1],
                iz_a: i[2],
            })
        })
        .collect()
}

/// Field and currents of `schedule` in one go: [`field_schedule`] then [`coil_currents`].
pub fn coil_schedule(
    schedule: &Schedule,
    heading_deg: f64,
    settings: &FieldSettings,
    coils: &CoilSystem,
) -> Result<(Vec<FieldSample>, Vec<CurrentSample>), FieldError> {
    let field = field_schedule(schedule, heading_deg, settings)?;
    let currents = coil_currents(&field, coils)?;
    Ok((field, currents))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::TumbleSense;

    const TOL: f64 = 1e-9;

    #[test]
    fn pivot_phases() {
        let p = Primitive::pivot(PivotEnd::N, 40.0);
        let d = primitive_direction(&p, 10.0, 0.125, 30.0, 0.25);
        assert_eq!(d.phase, Phase::Lift);
        assert!((d.elevation_deg + 15.0).abs() < TOL && (d.azimuth_deg - 10.0).abs() < TOL);
        let d = primitive_direction(&p, 10.0, 0.5, 30.0, 0.25);
        assert_eq!(d.phase, Phase::Sweep);
        assert!((d.elevation_deg + 30.0).abs() < TOL && (d.azimuth_deg - 30.0).abs() < TOL);
        let d = primitive_direction(&p, 10.0, 1.0, 30.0, 0.25);
        assert!(d.elevation_deg.abs() < TOL && (d.azimuth_deg - 50.0).abs() < TOL);
    }

    #[test]
    fn tumble_is_vertical_half_way() {
        let t = Primitive::Tumble {
            sense: TumbleSense::Backward,
        };
        let d = primitive_direction(&t, 0.0, 0.5, 30.0, 0.25);
        let u = d.unit();
        assert!((u.z - 1.0).abs() < TOL);
        let end = primitive_direction(&t, 0.0, 1.0, 30.0, 0.25);
        assert!((end.unit() - Vector3::new(-1.0, 0.0, 0.0)).norm() < TOL);
    }

    #[test]
    fn grid_and_step_ends() {
        let mut s = Schedule::new();
        s.push(Primitive::Turn { angle_deg: 90.0 }, 0.015);
        s.push(Primitive::Turn { angle_deg: 90.0 }, 0.02);
        let f = field_schedule(&s, 0.0, &FieldSettings::default()).unwrap();
        let times: Vec<f64> = f.iter().map(|x| x.t_s).collect();
        let want = [0.0, 0.01, 0.015, 0.02, 0.03, 0.035];
        assert_eq!(times.len(), want.len(), "{times:?}");
        for (a, b) in times.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{times:?}");
        }
        assert_eq!(f[2].step, Some(0));
        assert_eq!(f[3].step, Some(1));
    }

    #[test]
    fn empty_schedule_is_the_start() {
        let f = field_schedule(&Schedule::new(), 45.0, &FieldSettings::default()).unwrap();
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].phase, Phase::Rest);
    }
}
