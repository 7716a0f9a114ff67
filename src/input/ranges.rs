//! Plausible ranges of every physical quantity a file may give, and the caps on sizes.
//!
//! Millirobots, desk-top coil systems and camera workspaces: values outside these ranges are
//! typing errors, and refusing them keeps every derived number (times, positions, currents,
//! step counts) finite. problems/README.md documents the same table.

/// A closed range of plausible values of one kind of quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausible {
    pub min: f64,
    pub max: f64,
    pub unit: &'static str,
    /// What the range is for, in the refusal message.
    pub what: &'static str,
}

impl Plausible {
    pub fn contains(&self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }
}

/// Pivot separations, tumble lengths, footprint lengths and widths: a micrometre to a metre.
pub const ROBOT_LENGTH_MM: Plausible = Plausible {
    min: 1e-3,
    max: 1e3,
    unit: "mm",
    what: "a robot length",
};
/// Workspace width and height: a millimetre to five metres.
pub const WORKSPACE_MM: Plausible = Plausible {
    min: 1.0,
    max: 5e3,
    unit: "mm",
    what: "a workspace side",
};
/// Coordinates of any point (starts, targets, regions, vertices, pattern centres): within ten
/// metres of the origin.
pub const COORDINATE_MM: Plausible = Plausible {
    min: -1e4,
    max: 1e4,
    unit: "mm",
    what: "a coordinate",
};
/// Pattern radius: a micrometre to a metre.
pub const PATTERN_RADIUS_MM: Plausible = Plausible {
    min: 1e-3,
    max: 1e3,
    unit: "mm",
    what: "a pattern radius",
};
/// Headings, pattern rotations and turns in place: ten turns either way.
pub const ANGLE_DEG: Plausible = Plausible {
    min: -3600.0,
    max: 3600.0,
    unit: "deg",
    what: "an angle",
};
/// Sweep limits of a problem: a hundredth of a degree up to 179.9 degrees.
pub const SWEEP_LIMIT_DEG: Plausible = Plausible {
    min: 0.01,
    max: 179.9,
    unit: "deg",
    what: "a sweep limit",
};
/// The sweep of one pivot step in a schedule file: at most a full turn either way.
pub const SWEEP_DEG: Plausible = Plausible {
    min: -360.0,
    max: 360.0,
    unit: "deg",
    what: "a pivot step's sweep",
};
/// Lift elevation of the field during pivot steps.
pub const LIFT_ELEVATION_DEG: Plausible = Plausible {
    min: 0.1,
    max: 89.9,
    unit: "deg",
    what: "a lift elevation",
};
/// Step rate: one step in over sixteen minutes to a thousand steps a second.
pub const STEP_RATE_HZ: Plausible = Plausible {
    min: 1e-3,
    max: 1e3,
    unit: "Hz",
    what: "a step rate",
};
/// Duration of one primitive: a millisecond to about sixteen minutes.
pub const STEP_DURATION_S: Plausible = Plausible {
    min: 1e-3,
    max: 1e3,
    unit: "s",
    what: "a step duration",
};
/// Field magnitude: a microtesla to a tesla.
pub const FIELD_MT: Plausible = Plausible {
    min: 1e-3,
    max: 1e3,
    unit: "mT",
    what: "a field magnitude",
};
/// Smallest distance between robots: none to a metre.
pub const MIN_DISTANCE_MM: Plausible = Plausible {
    min: 0.0,
    max: 1e3,
    unit: "mm",
    what: "a minimum distance",
};
/// A relative spread of the slip model: none to ten times the motion.
pub const RELATIVE_SPREAD: Plausible = Plausible {
    min: 0.0,
    max: 10.0,
    unit: "",
    what: "a relative spread",
};
/// A slide of the slip model: none to 100 mm per step.
pub const SLIDE_MM: Plausible = Plausible {
    min: 0.0,
    max: 100.0,
    unit: "mm",
    what: "a slide",
};
/// Gap kept from obstacles: none to 100 mm.
pub const OBSTACLE_CLEARANCE_MM: Plausible = Plausible {
    min: 0.0,
    max: 100.0,
    unit: "mm",
    what: "an obstacle clearance",
};
/// Coil current limit: a milliampere to a kiloampere.
pub const CURRENT_A: Plausible = Plausible {
    min: 1e-3,
    max: 1e3,
    unit: "A",
    what: "a current limit",
};
/// Coil radius and pair separation: a millimetre to ten metres.
pub const COIL_MM: Plausible = Plausible {
    min: 1.0,
    max: 1e4,
    unit: "mm",
    what: "a coil dimension",
};
/// Turns per coil.
pub const COIL_TURNS: Plausible = Plausible {
    min: 1.0,
    max: 1e7,
    unit: "turns",
    what: "a coil's turn count",
};

/// Largest input file read (bytes): 16 MiB.
pub const MAX_FILE_BYTES: u64 = 16 << 20;
/// Most robots a problem or schedule file may have.
pub const MAX_ROBOTS: usize = 10_000;
/// Most primitives a schedule file may expand to.
pub const MAX_STEPS: usize = 1_000_000;
/// Most robot-steps (robots x expanded primitives) of a schedule file.
pub const MAX_ROBOT_STEPS: usize = 100_000_000;
/// Most pivot modes (pivot separations) of one robot.
pub const MAX_PIVOT_MODES: usize = 16;
/// Most obstacles a problem may have.
pub const MAX_OBSTACLES: usize = 64;
/// Most obstacle vertices in one problem, over all its obstacles.
pub const MAX_OBSTACLE_VERTICES: usize = 1_000;
/// Longest name (robot, obstacle, problem), in characters.
pub const MAX_NAME_CHARS: usize = 64;
/// Longest description, in characters.
pub const MAX_DESCRIPTION_CHARS: usize = 4_096;
