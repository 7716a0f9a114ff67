//! The pattern's pose and the designed starts as conic constraints, shared by the continuous
//! programs and the bounds; and the exactness of a planned error.

use super::instance::Instance;
use crate::geometry::{heading_vector, Point};
use crate::problem::StartRegion;
use crate::solver::Program;

/// Squared planned error below which a plan counts as exact (mm^2): the interior-point
/// solver's own accuracy; the polish step then removes the residual.
pub const EXACT_ERROR_SQ: f64 = 1e-9;

/// A designed start `(x[px], x[py])` inside the start region and the box `[lo, hi]` (the
/// workspace shrunk by the robot's margin).
pub fn start_in_region(
    prog: &mut Program,
    region: StartRegion,
    px: usize,
    py: usize,
    lo: Point,
    hi: Point,
) {
    match region {
        StartRegion::Rectangle { min, max } => {
            prog.bound(px, min.x.max(lo.x), max.x.min(hi.x));
            prog.bound(py, min.y.max(lo.y), max.y.min(hi.y));
        }
        StartRegion::Segment { from, to } => {
            let d = to - from;
            let nrm = Point::new(-d.y, d.x);
            prog.eq(vec![(px, nrm.x), (py, nrm.y)], nrm.dot(&from));
            prog.bound_expr(vec![(px, d.x), (py, d.y)], d.dot(&from), d.dot(&to));
        }
    }
}

/// The convex part of the pose bounds on the pose vector `m` (variables `m`, `m + 1`): a fixed
/// rotation pins its direction and bounds its length to [least radius, largest radius]; a free
/// one keeps it in the disc of the largest radius and, when the rotation range is under 180
/// degrees, in its wedge. The least radius of a free rotation (non-convex) is left out.
pub fn pose_bounds(inst: &Instance, prog: &mut Program, m: usize) {
    let rot = inst.rotation_deg;
    if rot.is_fixed() {
        let u = heading_vector(rot.min);
        prog.eq(vec![(m, -u.y), (m + 1, u.x)], 0.0);
        prog.bound_expr(
            vec![(m, u.x), (m + 1, u.y)],
            min_radius(inst),
            inst.radius.max,
        );
    } else {
        prog.norm_le(
            (Vec::new(), inst.radius.max),
            vec![(vec![(m, 1.0)], 0.0), (vec![(m + 1, 1.0)], 0.0)],
        );
        if rot.max - rot.min < 180.0 {
            let (u1, u2) = (heading_vector(rot.min), heading_vector(rot.max));
            // cross(u1, m) >= 0 and cross(m, u2) >= 0.
            prog.ge(vec![(m, -u1.y), (m + 1, u1.x)], 0.0);
            prog.ge(vec![(m, u2.y), (m + 1, -u2.x)], 0.0);
        }
    }
}

/// Smallest scale of the pattern: the problem's, and enough for the minimum distance between
/// vertices.
pub fn min_radius(inst: &Instance) -> f64 {
    let spacing = inst.min_vertex_spacing();
    let by_distance = if spacing.is_finite() && spacing > 0.0 {
        inst.limits.min_distance_mm / spacing
    } else {
        0.0
    };
    inst.radius.min.max(by_distance)
}
