//! Planted instances: a random short schedule inside the limits, simulated; its end positions
//! become explicit fixed targets. Some swarms repeat a separation, some may not turn. They are
//! exactly reachable by construction, so every pattern planner must reach them within 1e-6 mm
//! of the file's targets.
//!
//! `exact` must never be longer than the planted schedule. A dozen run in every `cargo test`;
//! `MAGSWARM_PLANTED=300 cargo test --release -- --ignored planted` runs more and prints how
//! `exact`'s durations compare with the planted ones.

use magswarm::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use magswarm::pipeline::{self, Status};
use magswarm::{plan, Point, Simulator, SwarmState};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A planted problem file and the planted schedule's duration (s): two to five robots, a
/// third of them (and every five) with a separation repeated, a quarter with turns forbidden.
fn planted(rng: &mut StdRng) -> Option<(String, f64)> {
    let n = rng.gen_range(2..=5);
    let mut seps = vec![3.0, 5.0, 7.0, 9.0];
    seps.truncate(n.min(4));
    if n == 5 || rng.gen_bool(1.0 / 3.0) {
        // One separation twice: robots that never move relative to each other.
        let twice = seps[rng.gen_range(0..seps.len())];
        if seps.len() == n {
            seps.pop();
        }
        seps.push(twice);
    }
    let turns = rng.gen_bool(0.75);
    let robots: Vec<magswarm::Robot> = (0..n)
        .map(|i| {
            let body = magswarm::Footprint {
                length: 10.0,
                width: 3.0,
            };
            magswarm::Robot::new(format!("r{i}"), seps[i], 10.0, body)
        })
        .collect();
    let starts: Vec<Point> = (0..n)
        .map(|i| Point::new(-36.0 + 18.0 * i as f64, rng.gen_range(-30.0..-10.0)))
        .collect();
    let (lo, hi) = (10.0, 40.0);
    let mut schedule = Schedule::new();
    while schedule.len() < 20 {
        match rng.gen_range(0..3) {
            0 => {
                let sweep = rng.gen_range(lo..hi) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                let end = if rng.gen_bool(0.5) {
                    PivotEnd::S
                } else {
                    PivotEnd::N
                };
                schedule.push_walk(end, sweep, rng.gen_range(1..=6), 0.5);
            }
            1 => {
                let sense = if rng.gen_bool(0.5) {
                    TumbleSense::Forward
                } else {
                    TumbleSense::Backward
                };
                schedule.push(Primitive::Tumble { sense }, 0.5);
            }
            _ if turns => schedule.push(
                Primitive::Turn {
                    angle_deg: rng.gen_range(-90.0..90.0),
                },
                0.5,
            ),
            _ => {}
        }
        if rng.gen_bool(0.25) {
            break;
        }
    }
    let start = SwarmState {
        positions: starts.clone(),
        heading_deg: 0.0,
    };
    let traj = Simulator::new(&robots)
        .simulate(&start, &schedule, 8)
        .ok()?;
    // Inside the walls with room for the body, and apart, at every sample.
    for s in &traj.samples {
        for (i, p) in s.positions.iter().enumerate() {
            if p.x.abs() > 52.0 || p.y.abs() > 52.0 {
                return None;
            }
            if s.positions[i + 1..].iter().any(|q| (p - q).norm() < 8.0) {
                return None;
            }
        }
    }
    let end = traj.final_state();
    let mut toml = String::from("format = 1\n[swarm]\n");
    for (r, p) in robots.iter().zip(&starts) {
        toml += &format!(
            "[[swarm.robot]]\nname = \"{}\"\npivot_separation_mm = {}\nstart_mm = [{:?}, {:?}]\n",
            r.name,
            r.primary_separation(),
            p.x,
            p.y
        );
    }
    let points: Vec<String> = end
        .positions
        .iter()
        .map(|q| format!("[{:?}, {:?}]", q.x, q.y))
        .collect();
    toml += &format!(
        "[targets]\npoints_mm = [{}]\n[limits]\nsweep_min_deg = {lo}\nsweep_max_deg = {hi}\nmin_distance_mm = 6\nturn_in_place = {turns}\n",
        points.join(", ")
    );
    Some((toml, schedule.duration_s()))
}

/// Solve `count` planted instances; (instances, exact's durations and its bounds over the
/// planted durations).
fn run(count: usize, seed: u64) -> (usize, Vec<f64>, Vec<f64>) {
    let mut rng = StdRng::seed_from_u64(seed);
    let (mut done, mut ratios, mut bounds) = (0, Vec::new(), Vec::new());
    while done < count {
        let Some((toml, planted_s)) = planted(&mut rng) else {
            continue;
        };
        done += 1;
        let problem = magswarm::input::parse_problem(std::path::Path::new("planted.toml"), &toml)
            .unwrap_or_else(|e| panic!("{e}\n{toml}"));
        for name in ["relaxed", "exact"] {
            let r = pipeline::solve(&problem, plan::planner(name).unwrap().as_ref());
            assert_eq!(r.status, Status::Solved, "{name}: {:?}\n{toml}", r.reason);
            let v = r.verification.as_ref().unwrap();
            assert!(
                v.max_error_mm < 1e-6,
                "{name}: {:.3e} mm\n{toml}",
                v.max_error_mm
            );
            // The planted schedule is a plan: every proven bound lies at or below it, and
            // below the plan's own duration; optimal means the plan meets it.
            if let Some(lb) = r.lower_bound_s {
                assert!(
                    lb <= planted_s + 1e-9 && lb <= r.duration_s() + 1e-9,
                    "{name}: bound {lb} s above the planted {planted_s} s or the plan's {} s\n{toml}",
                    r.duration_s()
                );
            }
            if r.optimal {
                assert!(
                    r.duration_s() <= planted_s + 1e-9,
                    "{name}: optimal but longer than planted\n{toml}"
                );
            }
            if name == "exact" {
                assert!(r.lower_bound_s.is_some(), "exact proves a bound\n{toml}");
                assert!(
                    r.duration_s() <= planted_s + 1e-9,
                    "exact: {} s, longer than the planted {planted_s} s\n{toml}",
                    r.duration_s()
                );
                ratios.push(r.duration_s() / planted_s);
                bounds.push(r.lower_bound_s.unwrap_or(0.0) / planted_s);
            }
        }
    }
    (done, ratios, bounds)
}

#[test]
fn planted_targets_are_reached_exactly() {
    let (done, _, _) = run(12, 3);
    assert_eq!(done, 12);
}

#[test]
#[ignore = "long: MAGSWARM_PLANTED instances (default 300)"]
fn planted_long() {
    let count = std::env::var("MAGSWARM_PLANTED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let (done, mut ratios, mut bounds) = run(count, 11);
    ratios.sort_by(f64::total_cmp);
    bounds.sort_by(f64::total_cmp);
    let longer = ratios.iter().filter(|&&r| r > 1.0 + 1e-9).count();
    eprintln!(
        "{done} planted instances: exact's duration / planted: median {:.3}, max {:.3}; longer than planted on {longer}; exact's bound / planted: median {:.3}, max {:.3}",
        ratios[ratios.len() / 2],
        ratios[ratios.len() - 1],
        bounds[bounds.len() / 2],
        bounds[bounds.len() - 1]
    );
}
