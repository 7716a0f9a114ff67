//! Unit tests of the compact schedules: the fit, its moves and the search.

use super::fit::{reach_of, refit, Evaluation, ShapeFit, GRID_FROM};
use super::moves::shorter;
use super::shape::{from_schedule, items, schedule_of, Prim};
use super::*;
use crate::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use crate::sim::unit_motion;

/// The goal (A, B) from heading 0 with sweeps in [10, 40] deg, no robots to keep apart.
fn plain_goal(a: Point, b: Point) -> Goal<'static> {
    Goal {
        a,
        b,
        heading_deg: 0.0,
        sweep_min_deg: 10.0,
        sweep_max_deg: 40.0,
        step_s: 0.5,
        room: None,
    }
}

fn replay(s: &Schedule, heading: f64) -> (Point, Point) {
    let (mut a, mut b, mut h) = (Point::zeros(), Point::zeros(), heading);
    for step in &s.steps {
        let (da, db, next) = unit_motion(&step.primitive, h, 1.0);
        a += da;
        b += db;
        h = next;
    }
    (a, b)
}

#[test]
fn no_schedule_makes_its_displacement_in_fewer_primitives_than_the_least() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut tight = 0;
    for _ in 0..2000 {
        let mut s = Schedule::new();
        for _ in 0..rng.gen_range(0..=12) {
            let primitive = match rng.gen_range(0..3) {
                0 => {
                    let end = if rng.gen_bool(0.5) {
                        PivotEnd::S
                    } else {
                        PivotEnd::N
                    };
                    // Mostly full sweeps, the case where the floor is met.
                    let sweep = if rng.gen_bool(0.7) {
                        40.0
                    } else {
                        rng.gen_range(10.0..40.0)
                    };
                    Primitive::pivot(end, if rng.gen_bool(0.5) { sweep } else { -sweep })
                }
                1 => Primitive::Tumble {
                    sense: if rng.gen_bool(0.5) {
                        TumbleSense::Forward
                    } else {
                        TumbleSense::Backward
                    },
                },
                _ => Primitive::Turn {
                    angle_deg: rng.gen_range(-180.0..180.0),
                },
            };
            s.push(primitive, 0.5);
        }
        let (a, b) = replay(&s, rng.gen_range(-180.0..180.0));
        let least = least_primitives(a, b, 40.0);
        assert!(least <= s.len(), "{least} > {} for {s:?}", s.len());
        tight += usize::from(least == s.len() && !s.is_empty());
    }
    assert!(tight > 20, "the floor is met by {tight} schedules");
}

#[test]
fn a_shape_that_cannot_make_its_goal_comes_as_near_as_it_can() {
    // One turn and one tumble: B is a unit vector, so B = (2, 0) is out of reach exactly;
    // the nearest is the tumble along +x, one unit short.
    let mut s = Schedule::new();
    s.push(Primitive::Turn { angle_deg: 30.0 }, 0.5);
    s.push(
        Primitive::Tumble {
            sense: TumbleSense::Forward,
        },
        0.5,
    );
    let goal = plain_goal(Point::zeros(), Point::new(2.0, 0.0));
    assert!(refit_schedule(&goal, &s).is_none());
    let near = refit_nearest(&goal, &s).expect("a nearest fit");
    assert_eq!(near.len(), s.len());
    let (a, b) = replay(&near, 0.0);
    assert!(a.norm() < 1e-9);
    assert!((b - Point::new(1.0, 0.0)).norm() < 1e-4, "{b:?}");
    // Where the shape can, the nearest is the exact fit.
    let reachable = plain_goal(Point::zeros(), Point::new(0.0, 1.0));
    let (_, b) = replay(&refit_nearest(&reachable, &s).unwrap(), 0.0);
    assert!((b - Point::new(0.0, 1.0)).norm() < 1e-9, "{b:?}");
}

#[test]
fn turns_give_way_to_aiming_pivot_steps() {
    // Turn, walk, turn, tumbles, turn, tumbles: the shape the step synthesis makes.
    let mut s = Schedule::new();
    s.push(Primitive::Turn { angle_deg: -17.6 }, 0.5);
    s.push_walk(PivotEnd::S, 35.0, 8, 0.5);
    s.push(Primitive::Turn { angle_deg: -52.0 }, 0.5);
    for sense in [
        TumbleSense::Backward,
        TumbleSense::Forward,
        TumbleSense::Backward,
    ] {
        s.push(Primitive::Tumble { sense }, 0.5);
    }
    s.push(Primitive::Turn { angle_deg: -47.0 }, 0.5);
    for sense in [TumbleSense::Backward, TumbleSense::Forward] {
        s.push(Primitive::Tumble { sense }, 0.5);
    }
    let (a, b) = replay(&s, 0.0);
    let goal = plain_goal(a, b);
    let short = shorten(
        &goal,
        &s,
        Order::DropsFirst,
        100,
        &FitCache::new(),
        None,
        &mut |_| true,
    )
    .schedule
    .expect("a shorter schedule");
    assert!(short.len() < s.len(), "{} steps", short.len());
    let (fa, fb) = replay(&short, 0.0);
    assert!((fa - a).norm() < 1e-9 && (fb - b).norm() < 1e-9);
    for step in &short.steps {
        if let Primitive::Pivot { sweep_deg, .. } = step.primitive {
            assert!((10.0 - 1e-9..=40.0 + 1e-9).contains(&sweep_deg.abs()));
        }
    }
}

#[test]
fn a_turn_wider_than_a_sweep_gives_way_to_steps_that_all_turn_its_way() {
    // A walk with room in its sweeps, a 75-degree turn, tumbles: no one pivot step turns
    // the heading by 75 degrees, and an alternating run turns it back and forth.
    let mut s = Schedule::new();
    s.push_walk(PivotEnd::S, 25.0, 8, 0.5);
    s.push(Primitive::Turn { angle_deg: 75.0 }, 0.5);
    for sense in [
        TumbleSense::Forward,
        TumbleSense::Backward,
        TumbleSense::Forward,
    ] {
        s.push(Primitive::Tumble { sense }, 0.5);
    }
    let (a, b) = replay(&s, 0.0);
    let goal = plain_goal(a, b);
    let (prims, z) = from_schedule(&s, &goal);
    let aimed = shorter(&prims, &z, &goal, Order::DropsFirst)
        .into_iter()
        .filter(|(p, _)| !p.iter().any(|q| matches!(q, Prim::Turn)))
        .filter(|(p, v)| {
            // The two steps before the tumbles start as half the turn each, its way.
            let steps: Vec<(f64, f64)> = items(p, v)
                .into_iter()
                .filter_map(|(q, z)| match q {
                    Prim::Pivot { sign, .. } => Some((sign, 25.0 + 15.0 * z?.sin())),
                    _ => None,
                })
                .collect();
            steps.len() == 8
                && steps[6..]
                    .iter()
                    .all(|&(sign, sweep)| sign > 0.0 && (sweep - 37.5).abs() < 1e-9)
        })
        .find_map(|(p, v)| refit(&p, v, &goal, false).map(|v| schedule_of(&p, &v, &goal)))
        .expect("aiming steps in place of the turn fit");
    assert_eq!(aimed.len(), s.len() - 1);
    let (fa, fb) = replay(&aimed, 0.0);
    assert!((fa - a).norm() < 1e-9 && (fb - b).norm() < 1e-9);
    for step in &aimed.steps {
        if let Primitive::Pivot { sweep_deg, .. } = step.primitive {
            assert!((10.0 - 1e-9..=40.0 + 1e-9).contains(&sweep_deg.abs()));
        }
    }
}

#[test]
fn a_turn_inside_a_walk_gives_way_to_its_sweeps() {
    // Walk, turn by 12 deg, walk: the goal is the same walk bending 1 deg per step, which
    // the sweeps take up, merged into a neighbouring step or spread over the walk.
    let mut bent = Schedule::new();
    let mut s = Schedule::new();
    for k in 0..12 {
        let sweep = if k % 2 == 0 { 36.0 } else { -36.0 };
        let end = if k % 2 == 0 { PivotEnd::S } else { PivotEnd::N };
        bent.push(Primitive::pivot(end, sweep + 1.0), 0.5);
        if k == 6 {
            s.push(Primitive::Turn { angle_deg: 12.0 }, 0.5);
        }
        s.push(Primitive::pivot(end, sweep), 0.5);
    }
    let (a, b) = replay(&bent, 0.0);
    let goal = plain_goal(a, b);
    for order in [Order::DropsFirst, Order::MergesFirst] {
        let short = shorten(&goal, &s, order, 100, &FitCache::new(), None, &mut |_| true)
            .schedule
            .expect("a shorter schedule");
        assert!(short.len() <= 12, "{order:?}: {} steps", short.len());
        let (fa, fb) = replay(&short, 0.0);
        assert!((fa - a).norm() < 1e-9 && (fb - b).norm() < 1e-9);
    }
}

#[test]
fn pairs_apart_by_the_pair_distance_at_both_ends_stay_apart_along_the_primitive() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let sweep_max = 40.0;
    let (mut pivots, mut tumbles_checked) = (0, 0);
    for _ in 0..4000 {
        let seps = [3.0, 5.0, 7.0, 9.0];
        let (si, sj) = (seps[rng.gen_range(0..4)], seps[rng.gen_range(0..4)]);
        let (ti, tj) = if rng.gen_bool(0.5) {
            (10.0, 10.0)
        } else {
            (si, sj)
        };
        let starts = [Point::zeros(), Point::zeros()];
        let room = Room {
            starts: &starts,
            seps: &[si, sj],
            tumbles: &[ti, tj],
            min_distance_mm: 11.0,
            half: vec![Point::new(60.0, 60.0); 2],
            along_primitives: true,
            patient: false,
        };
        let need = room.pair_distance(0, 1, sweep_max);
        let psi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        let u = |a: f64| Point::new(a.cos(), a.sin());
        let dir = rng.gen_range(0.0..std::f64::consts::TAU);
        let q0 = need * (1.0 + rng.gen_range(0.0..0.01)) * u(dir);
        // q = p_i - p_j along the primitive, at 400 samples.
        let path: Vec<Point> = if rng.gen_bool(0.5) {
            pivots += 1;
            let end = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let theta = rng.gen_range(-sweep_max..sweep_max).to_radians();
            let c = q0 - end * 0.5 * (si - sj) * u(psi);
            (0..=400)
                .map(|k| c + end * 0.5 * (si - sj) * u(psi + theta * k as f64 / 400.0))
                .collect()
        } else {
            tumbles_checked += 1;
            let sense = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            (0..=400)
                .map(|k| q0 + sense * (ti - tj) * (k as f64 / 400.0) * u(psi))
                .collect()
        };
        if path.last().is_some_and(|q| q.norm() >= need) {
            let least = path.iter().map(|q| q.norm()).fold(f64::INFINITY, f64::min);
            assert!(least >= 11.0 - 1e-9, "{si} {sj} {ti} {tj}: {least}");
        }
    }
    assert!(pivots > 1000 && tumbles_checked > 1000);
}

/// A goal whose room keeps the robots 12 mm apart and within `half` of the centre.
fn goal_with_room<'a>(
    starts: &'a [Point],
    seps: &'a [f64],
    tumbles: &'a [f64],
    half: Vec<Point>,
) -> Goal<'a> {
    Goal {
        a: Point::new(1.0, 2.0),
        b: Point::new(0.5, -0.5),
        heading_deg: 10.0,
        sweep_min_deg: 10.0,
        sweep_max_deg: 40.0,
        step_s: 0.5,
        room: Some(Room {
            starts,
            seps,
            tumbles,
            min_distance_mm: 12.0,
            along_primitives: true,
            patient: false,
            half,
        }),
    }
}

/// The fit of `prims` to `goal` (sweeps 10 to 40 degrees), its pairs on a grid or not.
fn fit_of<'a>(prims: &'a [Prim], goal: &'a Goal<'a>, need: &'a [f64], grid: bool) -> ShapeFit<'a> {
    ShapeFit {
        prims,
        goal,
        need,
        reach: reach_of(need),
        grid,
        mid: 25f64.to_radians(),
        half: 15f64.to_radians(),
        budget: std::cell::Cell::new(usize::MAX),
        last: Default::default(),
        scratch: Default::default(),
    }
}

#[test]
fn a_swarm_s_fit_on_a_grid_sums_the_penalties_of_every_pair() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut s = Schedule::new();
    s.push_walk(PivotEnd::S, 25.0, 4, 0.5);
    s.push(
        Primitive::Tumble {
            sense: TumbleSense::Forward,
        },
        0.5,
    );
    s.push(Primitive::Turn { angle_deg: -40.0 }, 0.5);
    s.push_walk(PivotEnd::N, -30.0, 3, 0.5);
    for n in [GRID_FROM, 40] {
        // Crowded: many pairs closer than they need, and some robots past the walls.
        let starts: Vec<Point> = (0..n)
            .map(|_| Point::new(rng.gen_range(-50.0..50.0), rng.gen_range(-50.0..50.0)))
            .collect();
        let seps: Vec<f64> = (0..n)
            .map(|_| [3.0, 5.0, 7.0, 9.0][rng.gen_range(0..4)])
            .collect();
        let tumbles: Vec<f64> = (0..n).map(|_| rng.gen_range(8.0..10.0)).collect();
        let half = vec![Point::new(50.0, 50.0); n];
        let goal = goal_with_room(&starts, &seps, &tumbles, half);
        let (prims, z) = from_schedule(&s, &goal);
        let need = goal.room.as_ref().unwrap().pair_distances(40.0);
        let fit = |grid| fit_of(&prims, &goal, &need, grid);
        let (on_grid, every) = (fit(true).evaluate(&z), fit(false).evaluate(&z));
        assert!(every.cost > 1.0, "{n}: the penalties are active");
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
        assert!(
            close(on_grid.cost, every.cost),
            "{n}: {} vs {}",
            on_grid.cost,
            every.cost
        );
        for (g, e) in on_grid.grad.iter().zip(&every.grad) {
            assert!(close(*g, *e), "{n}: {g} vs {e}");
        }
    }
}

#[test]
fn the_gradient_matches_finite_differences_with_robots_to_keep_apart() {
    let mut s = Schedule::new();
    s.push(Primitive::Turn { angle_deg: 30.0 }, 0.5);
    s.push_walk(PivotEnd::S, 25.0, 5, 0.5);
    s.push(
        Primitive::Tumble {
            sense: TumbleSense::Forward,
        },
        0.5,
    );
    s.push_walk(PivotEnd::N, -30.0, 3, 0.5);
    let starts = [
        Point::new(0.0, 0.0),
        Point::new(6.0, 1.0),
        Point::new(50.0, 0.0),
    ];
    let (seps, tumbles) = ([3.0, 9.0, 5.0], [10.0, 10.0, 8.0]);
    // Close pairs and a wall near the third robot: penalties are active.
    let half = vec![
        Point::new(55.0, 55.0),
        Point::new(55.0, 55.0),
        Point::new(52.0, 52.0),
    ];
    let goal = goal_with_room(&starts, &seps, &tumbles, half);
    let (prims, z) = from_schedule(&s, &goal);
    let need = goal.room.as_ref().unwrap().pair_distances(40.0);
    let fit = fit_of(&prims, &goal, &need, false);
    let z: Vec<f64> = z
        .iter()
        .enumerate()
        .map(|(k, v)| v + 0.1 * k as f64)
        .collect();
    let Evaluation { cost, grad, .. } = fit.evaluate(&z);
    let bare = Goal {
        room: None,
        ..goal.clone()
    };
    let without = ShapeFit {
        goal: &bare,
        budget: std::cell::Cell::new(usize::MAX),
        last: Default::default(),
        scratch: Default::default(),
        ..fit
    };
    assert!(
        cost > without.evaluate(&z).cost + 1e-3,
        "the penalties are active"
    );
    for v in 0..z.len() {
        let h = 1e-6;
        let (mut up, mut down) = (z.clone(), z.clone());
        up[v] += h;
        down[v] -= h;
        let fd = (fit.evaluate(&up).cost - fit.evaluate(&down).cost) / (2.0 * h);
        assert!(
            (fd - grad[v]).abs() <= 1e-5 * (1.0 + fd.abs()),
            "variable {v}: {fd} vs {}",
            grad[v]
        );
    }
}
