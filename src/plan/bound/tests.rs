//! Unit tests of the step bounds: sectors and symmetry, the closed-form floor, designed
//! starts kept apart, lazily solved bounds and plans that must turn.

use super::kept_apart::kept_apart;
use super::region_program::solve;
use super::*;
use crate::geometry::Point;

fn instance(file: &str) -> Instance {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    Instance::new(&crate::input::parse_problem(&path, &text).unwrap())
}

#[test]
fn a_freely_turning_square_has_a_quarter_turn_symmetry_and_sectors_over_it() {
    let inst = instance("square_given.toml");
    let sym = symmetry(&inst).expect("a square turning freely");
    assert!((sym.period_deg - 90.0).abs() < 1e-12);
    let mut image = sym.image.clone();
    image.sort_unstable();
    assert_eq!(image, vec![0, 1, 2, 3]);
    assert!(sym.image.iter().enumerate().all(|(k, &j)| k != j));
    let (sectors, symmetry) = sectors(&inst);
    assert!(symmetry.is_some());
    // Three sectors of 30 deg cover the period from the rotation range's start.
    assert_eq!(sectors.len(), 3);
    let first = sectors[0].unwrap();
    let last = sectors[2].unwrap();
    assert!((first.from_deg - inst.rotation_deg.min).abs() < 1e-9);
    assert!((last.to_deg - (inst.rotation_deg.min + 90.0)).abs() < 1e-9);
}

#[test]
fn a_fixed_pose_needs_no_sectors() {
    let inst = instance("square.toml");
    assert!(symmetry(&inst).is_none());
    let (sectors, _) = sectors(&inst);
    assert_eq!(sectors, vec![None]);
}

#[test]
fn the_closed_form_floor_stays_below_every_choices_bound_program() {
    for file in [
        "triangle.toml",
        "square.toml",
        "pentagon.toml",
        "hexagon.toml",
    ] {
        let inst = instance(file);
        let (choices, whole) = crate::plan::enumeration::all_choices(&inst, 5_000);
        assert!(whole, "{file}");
        let choices: Vec<&Choice> = choices.iter().collect();
        let values = relaxed_values(&inst, &choices, 0.0);
        let mut positive = 0;
        for (c, v) in choices.iter().zip(&values) {
            let floor = pivot_bound(&inst, c);
            if let Ok((value, _)) = v {
                assert!(floor <= value + 1e-9, "{file}: floor {floor} above {value}");
            } else {
                // An infeasible bound program may have any floor; a finite one is fine.
                assert!(v == &Err(BoundFailure::Infeasible) || floor == 0.0);
            }
            positive += usize::from(floor > 0.0);
        }
        assert!(positive > 0, "{file}: the floor says something");
    }
}

/// Two robots (s = 3, 9) with designed starts on the line y = -40 and targets 12 mm
/// apart one above the other: the starts differ by `(0, 12) + 6 A`, so the line needs
/// `A_y = -2`, and 11 mm between the starts needs `|6 A_x| >= 11` (B, up to 10 tumbles,
/// takes up the rest).
fn designed_pair() -> Instance {
    let text = r#"
format = 1
[swarm]
design = "secondary"
[[swarm.robot]]
name = "small"
pivot_separation_mm = 3
[[swarm.robot]]
name = "large"
pivot_separation_mm = 9
[start_region]
from_mm = [-50, -40]
to_mm = [50, -40]
[targets]
points_mm = [[0, 20], [0, 8]]
[limits]
sweep_max_deg = 40
min_distance_mm = 11
"#;
    let path = std::path::Path::new("pair.toml");
    Instance::new(&crate::input::parse_problem(path, text).unwrap())
}

#[test]
fn designed_starts_kept_apart_raise_the_bound_to_the_least_a_that_parts_them() {
    let inst = designed_pair();
    let (choices, _) = crate::plan::enumeration::all_choices(&inst, 10);
    let part = Part {
        choice: &choices[0],
        sector: None,
    };
    let root = solve(&inst, part, 0.0, Goal::Tumbles(10)).unwrap();
    // Without the distance the starts coincide: |A| = 2.
    assert!((root.value - 2.0).abs() < 1e-6, "{}", root.value);
    let (g, sides) = kept_apart(
        &inst,
        part,
        0.0,
        Goal::Tumbles(10),
        root,
        f64::INFINITY,
        400,
    )
    .unwrap();
    let least = 2.0f64.hypot(11.0 / 6.0);
    assert!(
        g <= least + 1e-6,
        "a bound: {g} above the true least {least}"
    );
    assert!(g > least - 0.02, "tight within 1 %: {g} vs {least}");
    assert_eq!(sides.len(), 1);
    let (i, j, dir) = sides[0];
    assert_eq!((i, j), (0, 1));
    assert!(
        dir.y.abs() < 1e-3 && (dir.x.abs() - 1.0).abs() < 1e-3,
        "{dir}"
    );
    // Stopped early, the search still bounds from below.
    let root = solve(&inst, part, 0.0, Goal::Tumbles(10)).unwrap();
    let (early, _) = kept_apart(&inst, part, 0.0, Goal::Tumbles(10), root, 2.2, 400).unwrap();
    assert!((2.2 - 1e-9..=g + 1e-9).contains(&early), "{early}");
}

#[test]
fn lazily_solved_bounds_give_the_same_duration_bound() {
    let inst = instance("pentagon.toml");
    let (choices, _) = crate::plan::enumeration::all_choices(&inst, 5_000);
    let choices: Vec<&Choice> = choices.iter().collect();
    let eager = least_step_bound(&inst, &choices, 0.0, None).unwrap();
    let lazy = RelaxedValues::new(&inst, &choices, 0.0);
    let lazily = least_step_bound(&inst, &choices, 0.0, Some(lazy)).unwrap();
    assert!(eager.is_some());
    assert_eq!(eager, lazily);
}
/// A problem of robots `(s, start)` (secondary design) with explicit targets.
fn given(robots: &[(f64, Point)], targets: &[Point]) -> Instance {
    let mut text = String::from("format = 1\n[swarm]\ndesign = \"secondary\"\n");
    for (i, (s, p)) in robots.iter().enumerate() {
        text += &format!(
            "[[swarm.robot]]\nname = \"r{i}\"\npivot_separation_mm = {s}\nstart_mm = [{:?}, {:?}]\n",
            p.x, p.y
        );
    }
    let points: Vec<String> = targets
        .iter()
        .map(|q| format!("[{:?}, {:?}]", q.x, q.y))
        .collect();
    text += &format!(
        "[targets]\npoints_mm = [{}]\n[limits]\nsweep_min_deg = 10\nsweep_max_deg = 40\nmin_distance_mm = 1\n",
        points.join(", ")
    );
    Instance::new(&crate::input::parse_problem(std::path::Path::new("given.toml"), &text).unwrap())
}

fn least_over_choices(inst: &Instance) -> usize {
    let (choices, whole) = crate::plan::enumeration::all_choices(inst, 100);
    assert!(whole);
    let choices: Vec<&Choice> = choices.iter().collect();
    least_step_bound(inst, &choices, 0.0, None)
        .unwrap()
        .unwrap()
}

#[test]
fn tumbling_across_the_initial_heading_after_a_straight_walk_needs_a_turn() {
    // A along y at 98 % of six full steps: every heading stays near the x axis, so
    // three tumbles cannot carry B = (0, 3) without a turn; nine primitives become ten.
    let reach = 20f64.to_radians().sin();
    let (a, b) = (Point::new(0.0, 5.9 * reach), Point::new(0.0, 3.0));
    let robots = [
        (3.0, Point::new(-20.0, -40.0)),
        (9.0, Point::new(20.0, -40.0)),
    ];
    let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
    assert_eq!(least_over_choices(&given(&robots, &targets)), 10);
    // Nor without one from heading 0 when B = (3, 0): the first sweep starts at the
    // heading, so six steps reach at most about 5.7 full steps across it.
    let b = Point::new(3.0, 0.0);
    let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
    assert_eq!(least_over_choices(&given(&robots, &targets)), 10);
    // At 4.9 full steps, five pivot steps and three tumbles would do, but five steps
    // from heading 0 reach about 4.7 across it: eight become nine, which three tumbles,
    // a turn by -20 deg and five sweeps of +-40 deg meet.
    let a = Point::new(0.0, 4.9 * reach);
    let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
    assert_eq!(least_over_choices(&given(&robots, &targets)), 9);
    // Tumbles along the heading the walk leaves: five steps of +-39 deg from heading 0,
    // then three tumbles at heading 39. Eight stay eight.
    use crate::motion::{PivotEnd, Primitive, TumbleSense};
    let (mut a, mut b, mut h) = (Point::zeros(), Point::zeros(), 0.0);
    let mut prims: Vec<Primitive> = (0..5)
        .map(|j| match j % 2 {
            0 => Primitive::pivot(PivotEnd::S, 39.0),
            _ => Primitive::pivot(PivotEnd::N, -39.0),
        })
        .collect();
    prims.extend(
        [
            TumbleSense::Forward,
            TumbleSense::Backward,
            TumbleSense::Forward,
        ]
        .map(|sense| Primitive::Tumble { sense }),
    );
    for p in &prims {
        let (da, db, next) = crate::sim::unit_motion(p, h, 1.0);
        (a, b, h) = (a + da, b + db, next);
    }
    let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
    assert_eq!(least_over_choices(&given(&robots, &targets)), 8);
}

#[test]
fn no_schedule_without_turns_is_shorter_than_the_bound() {
    use crate::motion::{PivotEnd, Primitive, TumbleSense};
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let (mut done, mut tight) = (0, 0);
    while done < 40 {
        // Near-full sweeps, mostly alternating (some steps bend the heading), and tumble
        // runs between walks: schedules about as short as their (A, B) allow.
        let mut prims = Vec::new();
        let (mut end, mut sign) = (PivotEnd::S, 1.0);
        while prims.len() < 14 {
            if rng.gen_bool(0.5) {
                for _ in 0..rng.gen_range(1..=6) {
                    let sweep = sign * rng.gen_range(34.0..40.0);
                    prims.push(Primitive::pivot(end, sweep));
                    end = end.other();
                    if rng.gen_bool(0.8) {
                        sign = -sign;
                    }
                }
            } else {
                let mut sense = if rng.gen_bool(0.5) {
                    TumbleSense::Forward
                } else {
                    TumbleSense::Backward
                };
                for _ in 0..rng.gen_range(1..=4) {
                    prims.push(Primitive::Tumble { sense });
                    sense = match sense {
                        TumbleSense::Forward => TumbleSense::Backward,
                        TumbleSense::Backward => TumbleSense::Forward,
                    };
                }
            }
            if rng.gen_bool(0.3) {
                break;
            }
        }
        let (mut a, mut b, mut heading) = (Point::zeros(), Point::zeros(), 0.0);
        for p in &prims {
            let (da, db, next) = crate::sim::unit_motion(p, heading, 1.0);
            (a, b, heading) = (a + da, b + db, next);
        }
        let robots = [(3.0, Point::new(-20.0, -5.0)), (9.0, Point::new(20.0, 5.0))];
        let targets: Vec<Point> = robots.iter().map(|&(s, p)| p + s * a + 10.0 * b).collect();
        if targets.iter().any(|q| q.x.abs() > 50.0 || q.y.abs() > 50.0) {
            continue;
        }
        done += 1;
        let bound = least_over_choices(&given(&robots, &targets));
        assert!(bound <= prims.len(), "bound {bound} above {prims:?}");
        tight += usize::from(super::super::compact::least_primitives(a, b, 40.0) == prims.len());
    }
    assert!(
        tight >= 5,
        "only {tight} schedules as short as their (A, B) allow"
    );
}
