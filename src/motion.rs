//! Motion primitives and schedules (MODEL.md, "The three motion primitives").

use crate::robot::PivotMode;
use serde::{Deserialize, Serialize};

/// The end a robot stands on during a pivot step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PivotEnd {
    /// South end: the field's elevation is +gamma, the north end is lifted.
    S,
    /// North end: elevation -gamma, the south end is lifted.
    N,
}

impl PivotEnd {
    pub fn other(self) -> PivotEnd {
        match self {
            PivotEnd::S => PivotEnd::N,
            PivotEnd::N => PivotEnd::S,
        }
    }

    /// Signed offset of the pivot from the centre along u(phi), per unit separation:
    /// S at -1/2, N at +1/2.
    pub fn offset(self) -> f64 {
        match self {
            PivotEnd::S => -0.5,
            PivotEnd::N => 0.5,
        }
    }
}

/// Sense of a tumble: +1 rolls over the north end (field through -z), -1 over the south end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TumbleSense {
    Forward,
    Backward,
}

impl TumbleSense {
    pub fn sign(self) -> f64 {
        match self {
            TumbleSense::Forward => 1.0,
            TumbleSense::Backward => -1.0,
        }
    }

    pub fn from_sign(sign: i64) -> Option<TumbleSense> {
        match sign {
            1 => Some(TumbleSense::Forward),
            -1 => Some(TumbleSense::Backward),
            _ => None,
        }
    }
}

/// One motion primitive. Angles in degrees, counter-clockwise positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive {
    /// P(end, theta): every robot rotates rigidly by `sweep_deg` about its own pivot.
    Pivot {
        end: PivotEnd,
        sweep_deg: f64,
        mode: PivotMode,
    },
    /// T(sigma): every robot moves sigma * t_i along u(phi); the heading turns by 180.
    Tumble { sense: TumbleSense },
    /// R(delta): every robot spins about its centre by `angle_deg`.
    Turn { angle_deg: f64 },
}

impl Primitive {
    pub fn pivot(end: PivotEnd, sweep_deg: f64) -> Primitive {
        Primitive::Pivot {
            end,
            sweep_deg,
            mode: 0,
        }
    }

    /// Change of the shared heading (degrees).
    pub fn heading_change(&self) -> f64 {
        match *self {
            Primitive::Pivot { sweep_deg, .. } => sweep_deg,
            Primitive::Tumble { .. } => 180.0,
            Primitive::Turn { angle_deg } => angle_deg,
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Primitive::Pivot { .. } => "pivot",
            Primitive::Tumble { .. } => "tumble",
            Primitive::Turn { .. } => "turn",
        }
    }
}

/// A primitive and the time it takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub primitive: Primitive,
    /// Seconds; positive.
    pub duration_s: f64,
}

/// A motion schedule: primitives executed one after the other.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Schedule {
    pub steps: Vec<Step>,
}

impl Schedule {
    pub fn new() -> Self {
        Schedule::default()
    }

    pub fn push(&mut self, primitive: Primitive, duration_s: f64) {
        self.steps.push(Step {
            primitive,
            duration_s,
        });
    }

    /// Append `count` pivot steps alternating ends and sweep signs, starting with
    /// P(first, sweep_deg): the paper's pivot walk.
    pub fn push_walk(&mut self, first: PivotEnd, sweep_deg: f64, count: usize, duration_s: f64) {
        let mut end = first;
        let mut sweep = sweep_deg;
        for _ in 0..count {
            self.push(Primitive::pivot(end, sweep), duration_s);
            end = end.other();
            sweep = -sweep;
        }
    }

    /// Total duration in seconds.
    pub fn duration_s(&self) -> f64 {
        // A fold from +0.0: an empty sum of f64 is -0.0.
        self.steps.iter().fold(0.0, |t, s| t + s.duration_s)
    }

    /// Counts of (pivot steps, tumbles, turns).
    pub fn counts(&self) -> (usize, usize, usize) {
        let mut c = (0, 0, 0);
        for s in &self.steps {
            match s.primitive {
                Primitive::Pivot { .. } => c.0 += 1,
                Primitive::Tumble { .. } => c.1 += 1,
                Primitive::Turn { .. } => c.2 += 1,
            }
        }
        c
    }

    pub fn len(&self) -> usize {
        self.steps.len()
    }

    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }
}
