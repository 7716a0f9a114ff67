//! MODEL.md's reference values, the closed forms against the simulator, the erratum, the ranks.

use magswarm::closed_form::{paper_eq34, straight_path, CirclePath, TrianglePath};
use magswarm::controllability::{input_matrix, rank, swarm_rank};
use magswarm::geometry::rotate;
use magswarm::geometry::Point;
use magswarm::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use magswarm::robot::{Design, Footprint, Robot};
use magswarm::sim::{Simulator, SwarmState, UnitState};

const TOL: f64 = 1e-6;

fn robot(s: f64, t: f64) -> Robot {
    Robot::new(
        format!("s{s}"),
        s,
        t,
        Footprint {
            length: t,
            width: 3.0,
        },
    )
}

fn close(p: Point, x: f64, y: f64) -> bool {
    (p.x - x).abs() < TOL && (p.y - y).abs() < TOL
}

fn run(robots: &[Robot], starts: &[Point], heading: f64, schedule: &Schedule) -> SwarmState {
    let start = SwarmState {
        positions: starts.to_vec(),
        heading_deg: heading,
    };
    Simulator::new(robots).run(&start, schedule).unwrap()
}

fn one_step(primitive: Primitive) -> Schedule {
    let mut s = Schedule::new();
    s.push(primitive, 0.5);
    s
}

#[test]
fn single_pivot_steps_match_reference() {
    let r = [robot(5.0, 5.0)];
    let end = run(
        &r,
        &[Point::zeros()],
        0.0,
        &one_step(Primitive::pivot(PivotEnd::S, 20.0)),
    );
    assert!(
        close(end.positions[0], -0.150768, 0.855050),
        "{:?}",
        end.positions[0]
    );
    assert!((end.heading_deg - 20.0).abs() < 1e-9);
    let end = run(
        &r,
        &[Point::zeros()],
        0.0,
        &one_step(Primitive::pivot(PivotEnd::N, -20.0)),
    );
    assert!(
        close(end.positions[0], 0.150768, 0.855050),
        "{:?}",
        end.positions[0]
    );
    assert!((end.heading_deg + 20.0).abs() < 1e-9);
}

fn straight_schedule(theta: f64, k: usize) -> Schedule {
    // P(S, theta/2), then k - 1 full steps, then the closing half step.
    let mut s = Schedule::new();
    s.push(Primitive::pivot(PivotEnd::S, theta / 2.0), 0.5);
    s.push_walk(PivotEnd::N, -theta, k - 1, 0.5);
    let (end, sign) = if k % 2 == 0 {
        (PivotEnd::S, 1.0)
    } else {
        (PivotEnd::N, -1.0)
    };
    s.push(Primitive::pivot(end, sign * theta / 2.0), 0.5);
    s
}

#[test]
fn straight_line_matches_reference_and_closed_form() {
    let schedule = straight_schedule(30.0, 10);
    let end = run(&[robot(7.0, 7.0)], &[Point::zeros()], 0.0, &schedule);
    assert!(
        close(end.positions[0], 0.0, 18.117333),
        "{:?}",
        end.positions[0]
    );
    assert!(end.heading_deg.abs() < 1e-9);
    for k in 1..=9 {
        for &(s, theta) in &[(3.0, 24.0), (9.0, 40.0), (5.0, -15.0)] {
            let end = run(
                &[robot(s, s)],
                &[Point::zeros()],
                0.0,
                &straight_schedule(theta, k),
            );
            let cf = straight_path(s, theta, k);
            assert!(
                (end.positions[0] - cf).norm() < TOL,
                "k={k} s={s} theta={theta}: {:?} vs {cf:?}",
                end.positions[0]
            );
            assert!(end.heading_deg.abs() < 1e-9);
        }
    }
}

fn triangle_schedule(theta: f64, k: usize) -> Schedule {
    let mut s = Schedule::new();
    s.push_walk(PivotEnd::S, theta, k, 0.5);
    s.push_walk(PivotEnd::S, -theta, k, 0.5);
    s
}

#[test]
fn triangle_matches_reference_and_closed_form() {
    let end = run(
        &[robot(15.0, 15.0)],
        &[Point::zeros()],
        0.0,
        &triangle_schedule(20.0, 8),
    );
    assert!(
        close(end.positions[0], -7.236886, 0.0),
        "{:?}",
        end.positions[0]
    );
    assert!(end.heading_deg.abs() < 1e-9);
    for &(s, theta, k) in &[(15.0, 20.0, 8), (3.0, 24.0, 12), (9.0, 35.0, 4)] {
        let tri = TrianglePath::new(s, theta, k);
        assert!((tri.height - tri.base / 2.0 / (theta / 2.0_f64).to_radians().tan()).abs() < TOL);
        let mut first = Schedule::new();
        first.push_walk(PivotEnd::S, theta, k, 0.5);
        let apex = run(&[robot(s, s)], &[Point::zeros()], 0.0, &first);
        assert!(
            (apex.positions[0] - tri.apex()).norm() < TOL,
            "apex {:?} vs {:?}",
            apex.positions[0],
            tri.apex()
        );
        let end = run(
            &[robot(s, s)],
            &[Point::zeros()],
            0.0,
            &triangle_schedule(theta, k),
        );
        assert!((end.positions[0] - tri.end()).norm() < TOL);
    }
}

#[test]
fn three_robots_walk_then_tumble_match_reference() {
    let robots = [robot(3.0, 10.0), robot(5.0, 10.0), robot(9.0, 10.0)];
    let starts = [
        Point::new(0.0, 0.0),
        Point::new(20.0, 0.0),
        Point::new(40.0, 0.0),
    ];
    let mut s = Schedule::new();
    s.push_walk(PivotEnd::S, 24.0, 12, 0.5);
    s.push(
        Primitive::Tumble {
            sense: TumbleSense::Forward,
        },
        0.5,
    );
    let end = run(&robots, &starts, 0.0, &s);
    let expect = [
        (8.443818, 7.321260),
        (27.406364, 12.202099),
        (45.331455, 21.963779),
    ];
    for (p, &(x, y)) in end.positions.iter().zip(&expect) {
        assert!(close(*p, x, y), "{p:?} vs ({x}, {y})");
    }
    assert!((end.heading_deg - 180.0).abs() < 1e-9);
    s.push(Primitive::pivot(PivotEnd::S, 20.0), 0.5);
    let end = run(&robots, &starts, 0.0, &s);
    let expect = [
        (8.534279, 6.808229),
        (27.557132, 11.347049),
        (45.602838, 20.424688),
    ];
    for (p, &(x, y)) in end.positions.iter().zip(&expect) {
        assert!(close(*p, x, y), "{p:?} vs ({x}, {y})");
    }
    assert!((end.heading_deg - 200.0).abs() < 1e-9);
}

#[test]
fn every_position_is_start_plus_s_a_plus_t_b() {
    let robots = [robot(3.0, 10.0), robot(9.0, 10.0), robot(5.0, 5.0)];
    let starts = [
        Point::new(1.0, 2.0),
        Point::new(-10.0, 4.0),
        Point::new(7.0, -3.0),
    ];
    let mut s = Schedule::new();
    s.push_walk(PivotEnd::N, 17.0, 5, 0.5);
    s.push(Primitive::Turn { angle_deg: 33.0 }, 0.5);
    s.push(
        Primitive::Tumble {
            sense: TumbleSense::Backward,
        },
        0.5,
    );
    s.push_walk(PivotEnd::S, -28.0, 3, 0.5);
    let start = SwarmState {
        positions: starts.to_vec(),
        heading_deg: 12.0,
    };
    let traj = Simulator::new(&robots).simulate(&start, &s, 7).unwrap();
    assert_eq!(traj.samples.len(), 1 + 7 * s.len());
    let unit = UnitState::new(12.0).after_schedule(&s);
    let end = traj.final_state();
    for (i, r) in robots.iter().enumerate() {
        let expect = starts[i] + r.pivot_separations[0] * unit.a + r.tumble_length * unit.b;
        assert!((end.positions[i] - expect).norm() < TOL);
    }
    assert!((end.heading_deg - unit.heading_deg).abs() < 1e-9);
}

#[test]
fn samples_inside_a_pivot_step_lie_on_the_rigid_arc() {
    let r = [robot(5.0, 5.0)];
    let start = SwarmState {
        positions: vec![Point::zeros()],
        heading_deg: 0.0,
    };
    let traj = Simulator::new(&r)
        .simulate(&start, &one_step(Primitive::pivot(PivotEnd::S, 40.0)), 16)
        .unwrap();
    let pivot = Point::new(-2.5, 0.0);
    for (j, sample) in traj.samples.iter().enumerate() {
        assert!(
            ((sample.positions[0] - pivot).norm() - 2.5).abs() < TOL,
            "sample {j} off the arc"
        );
        let expected = pivot + rotate(Point::new(2.5, 0.0), 40.0 * j as f64 / 16.0);
        assert!((sample.positions[0] - expected).norm() < TOL);
        assert!((sample.t_s - 0.5 * j as f64 / 16.0).abs() < 1e-12);
    }
    // A chord would pass inside the arc: the midpoint sample is not on it.
    let mid = traj.samples[8].positions[0];
    let chord_mid = (traj.samples[0].positions[0] + traj.samples[16].positions[0]) / 2.0;
    assert!((mid - chord_mid).norm() > 0.05);
}

#[test]
fn tumble_samples_move_along_the_heading() {
    let r = [robot(3.0, 10.0)];
    let start = SwarmState {
        positions: vec![Point::new(1.0, 1.0)],
        heading_deg: 90.0,
    };
    let traj = Simulator::new(&r)
        .simulate(
            &start,
            &one_step(Primitive::Tumble {
                sense: TumbleSense::Forward,
            }),
            4,
        )
        .unwrap();
    let ys: Vec<f64> = traj.samples.iter().map(|s| s.positions[0].y).collect();
    assert!(ys.windows(2).all(|w| w[1] > w[0]));
    assert!((ys[4] - 11.0).abs() < TOL && (ys[2] - 6.0).abs() < TOL);
    assert!(traj
        .samples
        .iter()
        .all(|s| (s.positions[0].x - 1.0).abs() < TOL));
    assert!((traj.samples[4].heading_deg - 270.0).abs() < 1e-9);
}

#[test]
fn paper_eq3_matches_the_rigid_model() {
    for &(t1, t2) in &[(30.0, 10.0), (24.0, 24.0), (15.0, 40.0)] {
        for k in 1..=9 {
            let mut s = Schedule::new();
            for i in 1..=k {
                let p = if i % 2 == 1 {
                    Primitive::pivot(PivotEnd::S, t1)
                } else {
                    Primitive::pivot(PivotEnd::N, -t2)
                };
                s.push(p, 0.5);
            }
            let rigid = run(&[robot(4.0, 4.0)], &[Point::zeros()], 0.0, &s).positions[0];
            let eq = paper_eq34(4.0, t1, t2, k);
            assert!(
                (rigid.x - eq.x).abs() < TOL,
                "Eq. (3), theta=({t1},{t2}) k={k}"
            );
            if t1 == t2 {
                assert!(
                    (rigid.y - eq.y).abs() < TOL,
                    "Eq. (4) with equal angles, k={k}"
                );
            }
        }
    }
}

/// MODEL.md's erratum: Eq. (4) is wrong for unequal angles; the simulator must not follow it.
#[test]
fn paper_eq4_erratum_is_pinned() {
    let mut s = Schedule::new();
    s.push(Primitive::pivot(PivotEnd::S, 30.0), 0.5);
    s.push(Primitive::pivot(PivotEnd::N, -10.0), 0.5);
    let rigid = run(&[robot(1.0, 1.0)], &[Point::zeros()], 0.0, &s).positions[0];
    // MODEL.md prints x = -0.103817; the rigid model gives
    // x = (cos 30 - 1 + cos 30 - cos 20) / 2 = -0.1038209, so its x is checked to 1e-5.
    assert!(
        (rigid.x + 0.103817).abs() < 1e-5 && (rigid.x + 0.1038209066).abs() < TOL,
        "{rigid:?}"
    );
    assert!((rigid.y - 0.328990).abs() < TOL, "{rigid:?}");
    let eq = paper_eq34(1.0, 30.0, 10.0, 2);
    assert!((eq.x - rigid.x).abs() < TOL);
    assert!(
        (eq.y - 0.671010).abs() < TOL,
        "Eq. (4) as printed gives 0.671010, got {}",
        eq.y
    );
    // No rigid rotation about a pivot at distance s/2 reaches Eq. (4)'s point.
    assert!((eq.y - rigid.y).abs() > 0.3);
}

#[test]
fn circular_path_radius_matches_simulation() {
    for &(s, t1, t2, heading, start) in &[
        (5.0, 30.0, 10.0, 0.0, (0.0, 0.0)),
        (3.0, 20.0, 35.0, 40.0, (10.0, -5.0)),
        (9.0, 25.0, 0.0, -70.0, (0.0, 3.0)),
    ] {
        let circle = CirclePath::new(s, t1, t2).unwrap();
        let start = Point::new(start.0, start.1);
        let centre = start + rotate(circle.centre, heading);
        assert!(((start - centre).norm() - circle.radius).abs() < TOL);
        let mut state = SwarmState {
            positions: vec![start],
            heading_deg: heading,
        };
        let sim = Simulator::new(&[robot(s, s)]);
        for _ in 0..12 {
            sim.apply(&mut state, &Primitive::pivot(PivotEnd::S, t1))
                .unwrap();
            sim.apply(&mut state, &Primitive::pivot(PivotEnd::N, -t2))
                .unwrap();
            let r = (state.positions[0] - centre).norm();
            assert!(
                (r - circle.radius).abs() < TOL,
                "s={s} ({t1},{t2}): {r} vs {}",
                circle.radius
            );
        }
    }
    assert!(CirclePath::new(5.0, 20.0, 20.0).is_none());
    assert!((CirclePath::new(6.0, 30.0, 0.0).unwrap().radius - 3.0).abs() < TOL);
}

#[test]
fn ranks_of_the_input_matrix() {
    let sec = |s| Design::Secondary.robot(format!("s{s}"), s);
    let pri = |s| Design::Primary.robot(format!("s{s}"), s);
    assert_eq!(swarm_rank(&[sec(3.0)]), 2);
    assert_eq!(swarm_rank(&[sec(3.0), sec(9.0)]), 4);
    assert_eq!(
        swarm_rank(&[sec(3.0), sec(5.0), sec(7.0), sec(9.0), sec(3.0)]),
        4
    );
    assert_eq!(swarm_rank(&[sec(5.0), sec(5.0), sec(5.0)]), 2);
    assert_eq!(swarm_rank(&[pri(3.0), pri(5.0), pri(7.0), pri(9.0)]), 2);
    // The paper's layout for the secondary design: nu_i = s_i / 10, tumbling columns -1 and 1.
    let b = input_matrix(&[sec(3.0), sec(9.0)]);
    assert_eq!((b.nrows(), b.ncols()), (4, 4));
    assert!((b[(0, 1)] - 0.3).abs() < 1e-12 && (b[(1, 0)] - 0.3).abs() < 1e-12);
    assert!((b[(2, 2)] + 1.0).abs() < 1e-12 && (b[(3, 3)] - 1.0).abs() < 1e-12);
    assert_eq!(rank(&b), 4);
}

#[test]
fn missing_pivot_mode_is_an_error_not_a_panic() {
    let r = [robot(3.0, 10.0)];
    let start = SwarmState {
        positions: vec![Point::zeros()],
        heading_deg: 0.0,
    };
    let s = one_step(Primitive::Pivot {
        end: PivotEnd::S,
        sweep_deg: 10.0,
        mode: 1,
    });
    assert!(Simulator::new(&r).run(&start, &s).is_err());
    let wrong = SwarmState {
        positions: vec![],
        heading_deg: 0.0,
    };
    assert!(Simulator::new(&r).run(&wrong, &s).is_err());
}
