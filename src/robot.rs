//! Millirobots: pivot separations, tumble length, footprint, and the paper's two designs.

use serde::{Deserialize, Serialize};

/// Body length of every secondary-design robot (mm).
pub const SECONDARY_BODY_LENGTH_MM: f64 = 10.0;
/// Pivot separations the paper printed (mm).
pub const PAPER_SEPARATIONS_MM: [f64; 4] = [3.0, 5.0, 7.0, 9.0];
/// Footprint width used when a problem gives none (mm). The paper gives no width.
pub const DEFAULT_WIDTH_MM: f64 = 3.0;

/// Index of a pivot mode. Today's robots have one mode (0); a robot with several pairs of
/// pivot points has one pivot separation per mode.
pub type PivotMode = usize;

/// The rectangle a robot covers on the floor: `length` along its heading, `width` across.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    pub length: f64,
    pub width: f64,
}

/// One millirobot. All lengths in millimetres.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub name: String,
    /// Pivot separation per pivot mode; mode 0 first. Never empty.
    pub pivot_separations: Vec<f64>,
    /// How far the centre moves in one tumble.
    pub tumble_length: f64,
    pub footprint: Footprint,
}

impl Robot {
    /// A robot with one pivot mode.
    pub fn new(
        name: impl Into<String>,
        pivot_separation: f64,
        tumble_length: f64,
        footprint: Footprint,
    ) -> Self {
        Robot {
            name: name.into(),
            pivot_separations: vec![pivot_separation],
            tumble_length,
            footprint,
        }
    }

    /// Pivot separation in `mode`, if the robot has that mode.
    pub fn pivot_separation(&self, mode: PivotMode) -> Option<f64> {
        self.pivot_separations.get(mode).copied()
    }

    /// Pivot separation of mode 0.
    pub fn primary_separation(&self) -> f64 {
        self.pivot_separations[0]
    }
}

/// The paper's two robot designs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Design {
    /// No legs: pivot separation = tumble length = body length.
    Primary,
    /// Two legs: body length 10 mm (the tumble length), pivot separation between the legs.
    Secondary,
}

impl Design {
    /// Tumble length of a robot of this design with the given pivot separation.
    pub fn tumble_length(self, pivot_separation: f64) -> f64 {
        match self {
            Design::Primary => pivot_separation,
            Design::Secondary => SECONDARY_BODY_LENGTH_MM,
        }
    }

    /// Body length (the footprint's length).
    pub fn body_length(self, pivot_separation: f64) -> f64 {
        self.tumble_length(pivot_separation)
    }

    /// A robot of this design with the default footprint width.
    pub fn robot(self, name: impl Into<String>, pivot_separation: f64) -> Robot {
        let footprint = Footprint {
            length: self.body_length(pivot_separation),
            width: DEFAULT_WIDTH_MM,
        };
        Robot::new(
            name,
            pivot_separation,
            self.tumble_length(pivot_separation),
            footprint,
        )
    }
}
