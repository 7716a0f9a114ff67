//! The target (A, B) of a swarm: where robot i must end is `p_i + s_i A + t_i B`, linear in
//! (A, B), so the least-squares (A, B) of given starts and targets is a 4 x 4 solve, and it is
//! unique exactly when the robots' (s_i, t_i) are not all proportional (MODEL.md's rank 4).

use crate::geometry::Point;
use crate::plan::choices::Choice;
use crate::plan::continuous::{Continuous, Leg};
use crate::plan::instance::Instance;
use crate::plan::Candidate;
use crate::robot::Robot;
use nalgebra::{Matrix4, Vector4};

/// The (A, B) nearest `seed` that takes robots of `(s_i, t_i)` from `starts` to `targets` in
/// the least-squares sense, and whether it is the only least-squares (A, B).
pub fn least_squares(
    seps: &[f64],
    tumbles: &[f64],
    starts: &[Point],
    targets: &[Point],
    seed: (Point, Point),
) -> ((Point, Point), bool) {
    // Normal equations of the 2n residuals p_i + s_i A + t_i B - q_i; x and y decouple, so
    // one 2 x 2 block [sum s^2, sum s t; sum s t, sum t^2] serves both coordinates.
    let (mut ss, mut st, mut tt) = (0.0, 0.0, 0.0);
    let (mut rs, mut rt) = (Point::zeros(), Point::zeros());
    for i in 0..seps.len() {
        let (s, t) = (seps[i], tumbles[i]);
        let d = targets[i] - starts[i];
        ss += s * s;
        st += s * t;
        tt += t * t;
        rs += s * d;
        rt += t * d;
    }
    let det = ss * tt - st * st;
    let scale = (ss * tt).max(1e-300);
    if det > 1e-12 * scale {
        let a = (tt * rs - st * rt) / det;
        let b = (ss * rt - st * rs) / det;
        return ((a, b), true);
    }
    // Proportional (s, t): only s A + t B along (s, t) is fixed; move the seed least to meet it.
    let m = Matrix4::new(
        ss, 0.0, st, 0.0, 0.0, ss, 0.0, st, st, 0.0, tt, 0.0, 0.0, st, 0.0, tt,
    );
    let x0 = Vector4::new(seed.0.x, seed.0.y, seed.1.x, seed.1.y);
    let r = Vector4::new(rs.x, rs.y, rt.x, rt.y) - m * x0;
    let step = m
        .pseudo_inverse(1e-12 * scale.sqrt())
        .map(|p| p * r)
        .unwrap_or_else(|_| Vector4::zeros());
    let x = x0 + step;
    ((Point::new(x[0], x[1]), Point::new(x[2], x[3])), false)
}

/// The candidate of an instance that leaves nothing to choose: every robot and start given,
/// explicit targets in fixed order, reached exactly by some (A, B). With (A, B) unique, that
/// one goal, and the candidate's step bound is the core's bound of it, which every plan must
/// meet. Where the robots' (s_i, t_i) are proportional (one separation and tumble length for
/// all, a rigid group), only `s A + t B` is fixed: the goals are that family's ends, all by
/// pivot steps and all by tumbles, and the candidate carries no bound of its own.
pub fn fixed_candidate(inst: &Instance) -> Option<(Candidate, Vec<(Point, Point)>)> {
    if inst.assignment_free || !inst.obstacles.is_empty() || inst.formation_centre.is_some() {
        return None;
    }
    let robots: Option<Vec<Robot>> = inst.slots.iter().map(|s| s.robot.clone()).collect();
    let starts: Option<Vec<Point>> = inst.slots.iter().map(|s| s.start).collect();
    let (robots, starts) = (robots?, starts?);
    if !inst.pose_fixed() || !inst.centre.is_fixed() {
        return None;
    }
    let c = Point::new(inst.centre.x.min, inst.centre.y.min);
    let (c, m) = inst.snap(c, Point::zeros());
    let targets: Vec<Point> = (0..inst.n()).map(|k| inst.target(k, c, m)).collect();
    let seps: Vec<f64> = robots.iter().map(|r| r.primary_separation()).collect();
    let tumbles: Vec<f64> = robots.iter().map(|r| r.tumble_length).collect();
    let reaches = |(a, b): (Point, Point)| {
        (0..inst.n()).all(|i| {
            (starts[i] + seps[i] * a + tumbles[i] * b - targets[i]).norm()
                <= crate::problem::EXACT_TOLERANCE_MM / 10.0
        })
    };
    let (goal, unique) = least_squares(&seps, &tumbles, &starts, &targets, Default::default());
    let goals: Vec<(Point, Point)> = if unique {
        vec![goal]
    } else {
        // The least-squares A with B = 0, and B with A = 0.
        let fit = |w: &[f64]| {
            let (num, den) = (0..inst.n()).fold((Point::zeros(), 0.0), |(p, q), i| {
                (p + w[i] * (targets[i] - starts[i]), q + w[i] * w[i])
            });
            num / den.max(1e-300)
        };
        vec![
            (fit(&seps), Point::zeros()),
            (Point::zeros(), fit(&tumbles)),
            goal,
        ]
    };
    let goals: Vec<(Point, Point)> = goals.into_iter().filter(|&g| reaches(g)).collect();
    let &(a, b) = goals.first()?;
    let n = inst.n();
    let sweeps = super::shape::Sweeps {
        min_deg: inst.limits.sweep_min_deg,
        max_deg: inst.limits.sweep_max_deg,
    };
    // Every plan keeps the robots apart, so A goes around their discs.
    let d = inst.limits.min_distance_mm;
    let mut pairs = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let dt = tumbles[i] - tumbles[j];
            pairs.push((starts[i] - starts[j], seps[i] - seps[j], dt, d));
        }
    }
    let discs = super::close_discs(&pairs);
    let bound = unique.then(|| super::detour_floor(a, &discs, &sweeps) + super::tumble_floor(b));
    let continuous = Continuous {
        legs: vec![Leg { walk: true, d: a }, Leg { walk: false, d: b }],
        starts,
        targets,
        errors: vec![Point::zeros(); n],
        time_steps: super::step_bound(a, b, &sweeps) as f64,
        error_sq: 0.0,
        convex: true,
    };
    let candidate = Candidate {
        choice: Choice {
            robots,
            vertex_of: (0..n).collect(),
            leg_regions: None,
        },
        continuous,
        step_bound: bound,
        error_bound: Some(0.0),
        exhaustive: true,
        notes: Vec::new(),
        alternatives: Vec::new(),
        stop: Default::default(),
        passes: Vec::new(),
    };
    Some((candidate, goals))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_squares_recovers_a_planted_pair_and_knows_when_it_is_unique() {
        let (a, b) = (Point::new(1.5, -2.0), Point::new(0.3, 4.0));
        let starts = [
            Point::new(0.0, 0.0),
            Point::new(20.0, 5.0),
            Point::new(-7.0, 3.0),
        ];
        for (seps, tumbles, unique) in [
            ([3.0, 9.0, 5.0], [10.0, 10.0, 10.0], true),
            ([3.0, 6.0, 9.0], [3.0, 6.0, 9.0], false),
        ] {
            let targets: Vec<Point> = (0..3)
                .map(|i| starts[i] + seps[i] * a + tumbles[i] * b)
                .collect();
            let ((ga, gb), u) = least_squares(&seps, &tumbles, &starts, &targets, (a, b));
            assert_eq!(u, unique);
            for i in 0..3 {
                let end = starts[i] + seps[i] * ga + tumbles[i] * gb;
                assert!((end - targets[i]).norm() < 1e-9, "{unique}: robot {i}");
            }
        }
    }
}
