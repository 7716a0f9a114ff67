//! The reverse-maneuver kind ([`super::InstanceKind::Reverse`]): two secondary robots of
//! different separations above a wall with one channel, to end below it (the paper's Fig. 10).
//!
//! The wall lies across the default 120 x 120 mm workspace at `|y| <= h` (h in 3..6 mm) with a
//! channel of width 4..24 mm centred at x in -15..15 mm; the robots (two different separations
//! of 3, 5, 7, 9 mm) start 20..45 mm above the middle line and must end 20..45 mm below it,
//! each pair 2 mm more than the minimum distance (9..12 mm) to 32 mm apart, in the same
//! left-to-right order. The footprints are 10 x 3 mm: every channel is wider than 3.5 mm (the
//! width plus the default clearance of 0.25 mm a side); through one narrower than 10.4 mm (the
//! diagonal) the robots tumble in single file.

use super::{half, milli, uniform};
use crate::geometry::{Point, Polygon};
use crate::problem::{Assignment, Limits, Obstacle, Problem, RobotSlot, Targets};
use crate::robot::{Design, PAPER_SEPARATIONS_MM};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The instance named `name` drawn from `rng`.
pub(super) fn reverse(rng: &mut ChaCha8Rng, name: String, seed: u64) -> Problem {
    let first = rng.gen_range(0..4);
    let second = (first + 1 + rng.gen_range(0..3)) % 4;
    let seps = [PAPER_SEPARATIONS_MM[first], PAPER_SEPARATIONS_MM[second]];
    let width = half(uniform(rng, 4.0, 24.0));
    let centre = half(uniform(rng, -15.0, 15.0));
    let h = half(uniform(rng, 3.0, 6.0));
    let min_distance = half(uniform(rng, 9.0, 12.0));
    let pair = |rng: &mut ChaCha8Rng, sign: f64| {
        let y = sign * milli(uniform(rng, 20.0, 45.0));
        let apart = uniform(rng, min_distance + 2.0, 32.0);
        let mid = uniform(rng, -20.0, 20.0);
        [
            Point::new(milli(mid - apart / 2.0), y),
            Point::new(milli(mid + apart / 2.0), y),
        ]
    };
    let starts = pair(rng, 1.0);
    let targets = pair(rng, -1.0);
    let wall = |x0: f64, x1: f64| {
        Polygon::new(vec![
            Point::new(x0, -h),
            Point::new(x1, -h),
            Point::new(x1, h),
            Point::new(x0, h),
        ])
    };
    let (left, right) = (centre - width / 2.0, centre + width / 2.0);
    let slots = (0..2)
        .map(|k| {
            let name = format!("r{}", k + 1);
            RobotSlot {
                robot: Some(Design::Secondary.robot(name.clone(), seps[k])),
                name,
                start: Some(starts[k]),
            }
        })
        .collect();
    Problem {
        name,
        description: format!(
            "generated: reverse through a {width} mm channel, secondary robots s = {} and {} mm, seed {seed}",
            seps[0], seps[1]
        ),
        planner: None,
        workspace: Default::default(),
        slots,
        inventory: Vec::new(),
        heading_deg: 0.0,
        start_region: None,
        targets: Targets::Points(targets.to_vec()),
        assignment: Assignment::Fixed,
        final_place: None,
        obstacles: vec![
            Obstacle {
                name: "left".into(),
                polygon: wall(-60.0, left),
            },
            Obstacle {
                name: "right".into(),
                polygon: wall(right, 60.0),
            },
        ],
        limits: Limits {
            sweep_min_deg: 10.0,
            sweep_max_deg: 40.0,
            min_distance_mm: min_distance,
            ..Limits::default()
        },
        coils: Default::default(),
        slip: Default::default(),
        expect: Default::default(),
    }
}

#[cfg(test)]
mod tests {
    use crate::generate::{generate_file, InstanceKind};

    #[test]
    fn reverse_instances_are_valid_and_reproducible() {
        let read = |n, seed| generate_file(InstanceKind::Reverse, n, seed).map(|(_, p)| p);
        for seed in 0..200 {
            let a = read(2, seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            assert_eq!(a, read(9, seed).unwrap(), "n is ignored");
            assert_eq!(a.slots.len(), 2);
            assert_eq!(a.obstacles.len(), 2);
        }
        assert_ne!(read(2, 1).unwrap().obstacles, read(2, 2).unwrap().obstacles);
    }
}
