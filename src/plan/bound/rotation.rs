//! Rotation sectors of a free rotation with a least radius, and the pattern's rotational
//! symmetry that lets the sectors cover one period of it.

use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::plan::choices;
use crate::plan::choices::Choice;
use crate::plan::instance::Instance;
use crate::plan::pose::min_radius;

/// Widest rotation sector (deg) of a free rotation with a least radius: the relaxation of
/// `|m| >= r` within it is `m . u >= r cos(15 deg)`, 3.4 % below r.
pub(super) const SECTOR_DEG: f64 = 30.0;

/// A range of the pattern's rotation (deg), narrower than 180 degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Sector {
    pub(super) from_deg: f64,
    pub(super) to_deg: f64,
}

/// The sectors a bound is taken over (`[None]` when the pose set is convex as it is), and the
/// pattern's symmetry when the sectors cover only one period of it.
pub(super) fn sectors(inst: &Instance) -> (Vec<Option<Sector>>, Option<Symmetry>) {
    let rot = inst.rotation_deg;
    if rot.is_fixed() || min_radius(inst) <= 0.0 {
        return (vec![None], None);
    }
    let symmetry = symmetry(inst);
    let width = symmetry
        .as_ref()
        .map_or((rot.max - rot.min).min(360.0), |s| s.period_deg);
    let count = (width / SECTOR_DEG).ceil().max(1.0) as usize;
    let step = width / count as f64;
    let sectors = (0..count)
        .map(|k| {
            Some(Sector {
                from_deg: rot.min + k as f64 * step,
                to_deg: rot.min + (k + 1) as f64 * step,
            })
        })
        .collect();
    (sectors, symmetry)
}

/// A rotation that maps the pattern's vertices onto themselves: vertex `v` turned by
/// `period_deg` lands on vertex `image[v]`.
pub(crate) struct Symmetry {
    pub period_deg: f64,
    pub image: Vec<usize>,
}

/// The pattern's rotational symmetry by a turn of 360 / (vertex count), if it has it, its
/// rotation is free over a whole turn, and the vertex-to-robot matching may follow it (the
/// assignment is free, or the slots interchange). A choice turned by one period is then the
/// same plan as its image at the unturned pose.
pub(crate) fn symmetry(inst: &Instance) -> Option<Symmetry> {
    let v = &inst.vertices;
    let rot = inst.rotation_deg;
    if v.len() < 2
        || rot.max - rot.min < 360.0
        || !(choices::assignment_is_free(inst) || choices::interchangeable(inst))
    {
        return None;
    }
    let period_deg = 360.0 / v.len() as f64;
    let turn = heading_vector(period_deg);
    let scale = v.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let image = v
        .iter()
        .map(|p| {
            let q = Point::new(turn.x * p.x - turn.y * p.y, turn.y * p.x + turn.x * p.y);
            v.iter()
                .position(|w| (w - q).norm() <= 1e-9 * scale.max(1.0))
        })
        .collect::<Option<Vec<usize>>>()?;
    // A permutation only: with coinciding vertices the turned pattern is no relabelling.
    let mut seen = vec![false; v.len()];
    for &k in &image {
        if std::mem::replace(&mut seen[k], true) {
            return None;
        }
    }
    Some(Symmetry { period_deg, image })
}

/// `choices` and their images under every power of the symmetry, without repeats: turning a
/// choice by one period is its image at the unturned pose, so a bound over them and one
/// period of rotations covers every rotation of `choices`.
pub(super) fn closure(choices: &[&Choice], symmetry: &Symmetry) -> Vec<Choice> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for &c in choices {
        let mut vertex_of = c.vertex_of.clone();
        for _ in 0..symmetry.image.len() {
            let key: (Vec<usize>, Vec<u64>) = (
                vertex_of.clone(),
                c.robots
                    .iter()
                    .flat_map(|r| [r.primary_separation().to_bits(), r.tumble_length.to_bits()])
                    .collect(),
            );
            if seen.insert(key) {
                out.push(Choice {
                    vertex_of: vertex_of.clone(),
                    ..c.clone()
                });
            }
            vertex_of = vertex_of.iter().map(|&k| symmetry.image[k]).collect();
        }
    }
    out
}
