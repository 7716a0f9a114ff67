//! The problem file's schema: the raw TOML tables as serde reads and writes them, before any
//! value is checked. `problem_file` validates them into a [`crate::problem::Problem`];
//! `problem_writer` builds them from one, so reader and writer share one schema.

use super::{OneOrMany, RawRobot};
use crate::problem::{Assignment, Shape, Workspace};
use crate::robot::Design;
use crate::status::Status;
use serde::{Deserialize, Serialize};

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawProblem {
    #[serde(rename = "format")]
    pub(super) _format: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) name: Option<String>,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub(super) description: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) planner: Option<String>,
    #[serde(default)]
    pub(super) workspace: RawWorkspace,
    pub(super) swarm: RawSwarm,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) start_region: Option<RawStartRegion>,
    pub(super) targets: RawTargets,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) final_place: Option<RawFinalPlace>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) obstacle: Vec<RawObstacle>,
    #[serde(default)]
    pub(super) limits: RawLimits,
    #[serde(default, skip_serializing_if = "RawCoils::is_unset")]
    pub(super) coils: RawCoils,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) slip: Option<RawSlip>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) expect: Option<std::collections::BTreeMap<String, Status>>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawWorkspace {
    pub(super) width_mm: f64,
    pub(super) height_mm: f64,
}

impl Default for RawWorkspace {
    fn default() -> Self {
        let w = Workspace::default();
        RawWorkspace {
            width_mm: w.width,
            height_mm: w.height,
        }
    }
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawSwarm {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) design: Option<Design>,
    #[serde(default)]
    pub(super) heading_deg: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) count: Option<usize>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) robot: Vec<RawRobot>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) inventory: Vec<RawInventoryItem>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawInventoryItem {
    pub(super) pivot_separation_mm: OneOrMany,
    pub(super) count: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) design: Option<Design>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) tumble_length_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) length_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) width_mm: Option<f64>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawStartRegion {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) min_mm: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) max_mm: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) from_mm: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) to_mm: Option<[f64; 2]>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawTargets {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) points_mm: Option<Vec<[f64; 2]>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) pattern: Option<RawPattern>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) assignment: Option<Assignment>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(
    untagged,
    deny_unknown_fields,
    expecting = "a number (fixed) or an inline table {min, max} (free)"
)]
pub(super) enum RawRange {
    Fixed(f64),
    Free { min: f64, max: f64 },
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(
    untagged,
    deny_unknown_fields,
    expecting = "a point [x, y] (fixed) or an inline table {min = [x, y], max = [x, y]} (free)"
)]
pub(super) enum RawRange2 {
    Fixed([f64; 2]),
    Free { min: [f64; 2], max: [f64; 2] },
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawPattern {
    pub(super) shape: Shape,
    pub(super) radius_mm: RawRange,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) centre_mm: Option<RawRange2>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) rotation_deg: Option<RawRange>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawFinalPlace {
    pub(super) centre_mm: [f64; 2],
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawObstacle {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) name: Option<String>,
    pub(super) vertices_mm: Vec<[f64; 2]>,
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawLimits {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) sweep_min_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) sweep_max_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) turn_in_place: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) step_rate_hz: Option<f64>,
    #[serde(rename = "field_mT", skip_serializing_if = "Option::is_none")]
    pub(super) field_mt: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) lift_elevation_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) min_distance_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) obstacle_clearance_mm: Option<f64>,
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawSlip {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) sigma_sweep: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) sigma_pivot_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) sigma_tumble: Option<f64>,
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawCoils {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) preset: Option<String>,
    #[serde(rename = "current_limit_A", skip_serializing_if = "Option::is_none")]
    pub(super) current_limit_a: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) x: Option<RawCoilPair>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) y: Option<RawCoilPair>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) z: Option<RawCoilPair>,
}

impl RawCoils {
    /// Nothing given: the paper's coils.
    fn is_unset(&self) -> bool {
        self.preset.is_none()
            && self.current_limit_a.is_none()
            && self.x.is_none()
            && self.y.is_none()
            && self.z.is_none()
    }
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawCoilPair {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) radius_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) separation_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) turns: Option<f64>,
}
