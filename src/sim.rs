//! Exact swarm simulation of motion schedules (MODEL.md's rigid model).
//!
//! Every primitive moves robot i by `s_i dA + t_i dB`, where (dA, dB) is what it does to a
//! unit-separation, unit-tumble robot. The simulator applies that to every robot's centre,
//! sampled inside steps along the true rigid arcs.

use crate::motion::{Primitive, Schedule};
use crate::robot::{PivotMode, Robot};
use thiserror::Error;

use crate::geometry::{heading_vector, rotate, Point};

pub mod slip;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    #[error("robot '{robot}' has no pivot mode {mode} (step {step})")]
    NoSuchPivotMode {
        robot: String,
        mode: PivotMode,
        step: usize,
    },
    #[error("the start state has {given} positions for {expected} robots")]
    StateSize { given: usize, expected: usize },
    #[error("samples per step must be at least 1")]
    NoSamples,
}

/// What a primitive, executed up to `fraction` in [0, 1] from heading `heading_deg`, does to a
/// unit robot: pivot displacement dA, tumble displacement dB, and the heading at that instant.
///
/// Inside a tumble the centre's floor projection moves as `(1 - cos(pi f)) / 2` of the way
/// (the body rolls end over end at a constant rate) and the heading flips at half-way, where the
/// body stands upright.
pub fn unit_motion(primitive: &Primitive, heading_deg: f64, fraction: f64) -> (Point, Point, f64) {
    let u = heading_vector(heading_deg);
    match *primitive {
        Primitive::Pivot { end, sweep_deg, .. } => {
            let swept = sweep_deg * fraction;
            let da = -end.offset() * (rotate(u, swept) - u);
            (da, Point::zeros(), heading_deg + swept)
        }
        Primitive::Tumble { sense } => {
            let progress = if fraction >= 1.0 {
                1.0
            } else {
                0.5 * (1.0 - (std::f64::consts::PI * fraction).cos())
            };
            let heading = if fraction >= 0.5 {
                heading_deg + 180.0
            } else {
                heading_deg
            };
            (Point::zeros(), sense.sign() * progress * u, heading)
        }
        Primitive::Turn { angle_deg } => (
            Point::zeros(),
            Point::zeros(),
            heading_deg + angle_deg * fraction,
        ),
    }
}

/// Robot centres and the shared heading (degrees, not wrapped: it is the running sum of turns).
#[derive(Debug, Clone, PartialEq)]
pub struct SwarmState {
    pub positions: Vec<Point>,
    pub heading_deg: f64,
}

/// The swarm's four coordinates (A, B) and heading: robot i is at `p_i(0) + s_i A + t_i B`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitState {
    pub a: Point,
    pub b: Point,
    pub heading_deg: f64,
}

impl UnitState {
    pub fn new(heading_deg: f64) -> Self {
        UnitState {
            a: Point::zeros(),
            b: Point::zeros(),
            heading_deg,
        }
    }

    /// State after the whole of `primitive`.
    pub fn after(self, primitive: &Primitive) -> UnitState {
        let (da, db, heading_deg) = unit_motion(primitive, self.heading_deg, 1.0);
        UnitState {
            a: self.a + da,
            b: self.b + db,
            heading_deg,
        }
    }

    /// (A, B, heading) after every step of `schedule` from `self`.
    pub fn after_schedule(self, schedule: &Schedule) -> UnitState {
        schedule
            .steps
            .iter()
            .fold(self, |st, step| st.after(&step.primitive))
    }
}

/// One sample of a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub t_s: f64,
    /// Index of the step this sample lies in; `None` for the start.
    pub step: Option<usize>,
    pub heading_deg: f64,
    pub positions: Vec<Point>,
}

/// A simulated trajectory: the start, then `samples_per_step` samples per step (the last at the
/// step's end).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub samples: Vec<Sample>,
}

impl Trajectory {
    pub fn final_state(&self) -> SwarmState {
        let last = self
            .samples
            .last()
            .expect("a trajectory has its start sample");
        SwarmState {
            positions: last.positions.clone(),
            heading_deg: last.heading_deg,
        }
    }
}

/// A simulator for one set of robots: separations and tumble lengths laid out per mode.
#[derive(Debug, Clone)]
pub struct Simulator {
    names: Vec<String>,
    /// `separations[mode][i]`; NaN where robot i lacks the mode.
    separations: Vec<Vec<f64>>,
    tumble_lengths: Vec<f64>,
}

impl Simulator {
    pub fn new(robots: &[Robot]) -> Self {
        let modes = robots
            .iter()
            .map(|r| r.pivot_separations.len())
            .max()
            .unwrap_or(1);
        let separations = (0..modes)
            .map(|m| {
                robots
                    .iter()
                    .map(|r| r.pivot_separation(m).unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        Simulator {
            names: robots.iter().map(|r| r.name.clone()).collect(),
            separations,
            tumble_lengths: robots.iter().map(|r| r.tumble_length).collect(),
        }
    }

    pub fn robots(&self) -> usize {
        self.tumble_lengths.len()
    }

    fn separations_for(&self, primitive: &Primitive, step: usize) -> Result<&[f64], SimError> {
        let mode = match *primitive {
            Primitive::Pivot { mode, .. } => mode,
            _ => 0,
        };
        let missing = |i: usize| SimError::NoSuchPivotMode {
            robot: self.names[i].clone(),
            mode,
            step,
        };
        let seps = self.separations.get(mode).ok_or_else(|| missing(0))?;
        match seps.iter().position(|s| s.is_nan()) {
            Some(i) => Err(missing(i)),
            None => Ok(seps),
        }
    }

    fn check_state(&self, state: &SwarmState) -> Result<(), SimError> {
        if state.positions.len() != self.robots() {
            return Err(SimError::StateSize {
                given: state.positions.len(),
                expected: self.robots(),
            });
        }
        Ok(())
    }

    /// Positions after `fraction` of `primitive`, written into `out`.
    fn place(
        &self,
        seps: &[f64],
        from: &[Point],
        primitive: &Primitive,
        heading: f64,
        fraction: f64,
        out: &mut [Point],
    ) -> f64 {
        let (da, db, heading_deg) = unit_motion(primitive, heading, fraction);
        for (((o, p), s), t) in out.iter_mut().zip(from).zip(seps).zip(&self.tumble_lengths) {
            *o = p + *s * da + *t * db;
        }
        heading_deg
    }

    /// Apply one whole primitive to `state`.
    pub fn apply(&self, state: &mut SwarmState, primitive: &Primitive) -> Result<(), SimError> {
        self.check_state(state)?;
        let seps = self.separations_for(primitive, 0)?;
        let (da, db, heading) = unit_motion(primitive, state.heading_deg, 1.0);
        for ((p, s), t) in state
            .positions
            .iter_mut()
            .zip(seps)
            .zip(&self.tumble_lengths)
        {
            *p += *s * da + *t * db;
        }
        state.heading_deg = heading;
        Ok(())
    }

    /// Final state of `schedule` from `start`, without sampling.
    pub fn run(&self, start: &SwarmState, schedule: &Schedule) -> Result<SwarmState, SimError> {
        let mut state = start.clone();
        self.check_state(&state)?;
        for (k, step) in schedule.steps.iter().enumerate() {
            self.separations_for(&step.primitive, k)?;
            self.apply(&mut state, &step.primitive)?;
        }
        Ok(state)
    }

    /// Trajectory of `schedule` from `start`, with `samples_per_step` samples inside each step
    /// at equal fractions of its duration (the last one at its end).
    pub fn simulate(
        &self,
        start: &SwarmState,
        schedule: &Schedule,
        samples_per_step: usize,
    ) -> Result<Trajectory, SimError> {
        let mut samples = Vec::with_capacity(1 + schedule.len().saturating_mul(samples_per_step));
        self.for_each_sample(start, schedule, samples_per_step, |s| {
            samples.push(s.clone());
            Ok::<(), SimError>(())
        })?;
        Ok(Trajectory { samples })
    }

    /// The samples of [`Simulator::simulate`], handed to `visit` one at a time instead of
    /// kept: memory stays one sample whatever the schedule's length. The first error, of the
    /// simulation or of `visit`, ends the run.
    pub fn for_each_sample<E: From<SimError>>(
        &self,
        start: &SwarmState,
        schedule: &Schedule,
        samples_per_step: usize,
        mut visit: impl FnMut(&Sample) -> Result<(), E>,
    ) -> Result<(), E> {
        self.check_state(start)?;
        if samples_per_step == 0 {
            return Err(SimError::NoSamples.into());
        }
        let mut sample = Sample {
            t_s: 0.0,
            step: None,
            heading_deg: start.heading_deg,
            positions: start.positions.clone(),
        };
        visit(&sample)?;
        let mut state = start.clone();
        let mut t0 = 0.0;
        for (k, step) in schedule.steps.iter().enumerate() {
            let seps = self.separations_for(&step.primitive, k)?;
            for j in 1..=samples_per_step {
                let fraction = j as f64 / samples_per_step as f64;
                sample.heading_deg = self.place(
                    seps,
                    &state.positions,
                    &step.primitive,
                    state.heading_deg,
                    fraction,
                    &mut sample.positions,
                );
                sample.t_s = t0 + fraction * step.duration_s;
                sample.step = Some(k);
                visit(&sample)?;
            }
            state.positions.copy_from_slice(&sample.positions);
            state.heading_deg = sample.heading_deg;
            t0 += step.duration_s;
        }
        Ok(())
    }
}
