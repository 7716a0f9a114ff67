//! `magswarm solve --out`: the files a batch writes, read back and replayed.

use magswarm::geometry::Point;
use magswarm::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use magswarm::robot::{Footprint, Robot};
use magswarm::sim::{Simulator, SwarmState};
use std::path::Path;
use std::process::Command;

use crate::util::{col, read_csv as records, root};

fn num(r: &csv::StringRecord, i: usize) -> f64 {
    r[i].parse().unwrap()
}

#[test]
fn a_batch_writes_every_file_and_survives_a_broken_problem() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    for f in ["two_robots.toml", "triangle.toml"] {
        std::fs::copy(root().join("problems").join(f), input.join(f)).unwrap();
    }
    std::fs::write(
        input.join("broken.toml"),
        "format = 1\n[swarm]\ncount = -3\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let status = Command::new(env!("CARGO_BIN_EXE_magswarm"))
        .args([
            "solve",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--format",
            "brief",
        ])
        .output()
        .unwrap();
    assert_eq!(
        status.status.code(),
        Some(1),
        "a broken file makes the batch exit non-zero"
    );
    let (h, rows) = records(&out.join("summary.csv"));
    for c in [
        "problem",
        "planner",
        "status",
        "robots",
        "steps",
        "duration_s",
        "max_error_mm",
        "min_clearance_mm",
        "pivot_steps",
        "tumbles",
        "turns",
        "lower_bound_s",
        "gap",
        "optimal",
        "rms_error_mm",
        "error_bound_mm",
        "solve_ms",
    ] {
        col(&h, c);
    }
    assert_eq!(rows.len(), 3);
    let status_of = |p: &str| {
        rows.iter()
            .find(|r| &r[0] == p)
            .map(|r| r[col(&h, "status")].to_string())
            .unwrap()
    };
    assert_eq!(status_of("two_robots"), "solved");
    assert_eq!(status_of("triangle"), "solved");
    assert_eq!(status_of("broken"), "invalid");
    // Counts add up to the steps; a proven bound lies below the duration.
    for r in rows.iter().filter(|r| &r[0] != "broken") {
        let n = |c: &str| r[col(&h, c)].parse::<f64>().unwrap();
        assert_eq!(n("pivot_steps") + n("tumbles") + n("turns"), n("steps"));
        assert!(n("lower_bound_s") <= n("duration_s") + 1e-9);
        assert!((0.0..=1.0).contains(&n("gap")));
    }

    for problem in ["two_robots", "triangle"] {
        let d = out.join(problem).join("relaxed");
        for f in [
            "assignment.csv",
            "schedule.csv",
            "field.csv",
            "trajectory.csv",
            "figure.svg",
        ] {
            assert!(d.join(f).exists(), "{problem}/{f}");
        }
        replay(&d);
        let svg = std::fs::read_to_string(d.join("figure.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"));
        if let Ok(o) = Command::new("python3")
            .args([
                "-c",
                "import xml.dom.minidom,sys; xml.dom.minidom.parse(sys.argv[1])",
                d.join("figure.svg").to_str().unwrap(),
            ])
            .output()
        {
            assert!(
                o.status.success(),
                "figure.svg is not well-formed XML: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        // No temporary files left behind.
        for e in std::fs::read_dir(&d).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.starts_with(".tmp"), "left {name}");
        }
    }
}

/// Re-simulate schedule.csv from assignment.csv's starts: it must land on the final columns.
fn replay(d: &Path) {
    let (ha, assign) = records(&d.join("assignment.csv"));
    let robots: Vec<Robot> = assign
        .iter()
        .map(|r| {
            Robot::new(
                &r[0],
                num(r, col(&ha, "pivot_separation_mm")),
                num(r, col(&ha, "tumble_length_mm")),
                Footprint {
                    length: 10.0,
                    width: 3.0,
                },
            )
        })
        .collect();
    let starts: Vec<Point> = assign
        .iter()
        .map(|r| {
            Point::new(
                num(r, col(&ha, "start_x_mm")),
                num(r, col(&ha, "start_y_mm")),
            )
        })
        .collect();
    let (hs, steps) = records(&d.join("schedule.csv"));
    let mut schedule = Schedule::new();
    let heading0 = num(&steps[0], col(&hs, "heading_deg"));
    for s in &steps {
        let dt = num(s, col(&hs, "t_end_s")) - num(s, col(&hs, "t_start_s"));
        let p = match &s[col(&hs, "primitive")] {
            "pivot" => Primitive::pivot(
                if &s[col(&hs, "pivot")] == "S" {
                    PivotEnd::S
                } else {
                    PivotEnd::N
                },
                num(s, col(&hs, "angle_deg")),
            ),
            "tumble" => Primitive::Tumble {
                sense: if &s[col(&hs, "sense")] == "1" {
                    TumbleSense::Forward
                } else {
                    TumbleSense::Backward
                },
            },
            "turn" => Primitive::Turn {
                angle_deg: num(s, col(&hs, "angle_deg")),
            },
            other => panic!("unknown primitive {other}"),
        };
        schedule.push(p, dt);
    }
    let end = Simulator::new(&robots)
        .run(
            &SwarmState {
                positions: starts,
                heading_deg: heading0,
            },
            &schedule,
        )
        .unwrap();
    for (p, r) in end.positions.iter().zip(&assign) {
        let f = Point::new(
            num(r, col(&ha, "final_x_mm")),
            num(r, col(&ha, "final_y_mm")),
        );
        assert!(
            (p - f).norm() < 1e-6,
            "replay lands {:.3e} mm off",
            (p - f).norm()
        );
        assert!(num(r, col(&ha, "error_mm")) < 1e-6);
    }
    // Trajectory and field parse and cover the schedule.
    let (ht, traj) = records(&d.join("trajectory.csv"));
    let t_end = num(steps.last().unwrap(), col(&hs, "t_end_s"));
    assert!((num(traj.last().unwrap(), col(&ht, "t_s")) - t_end).abs() < 1e-9);
    let (hf, field) = records(&d.join("field.csv"));
    for r in &field {
        let b = (num(r, col(&hf, "bx_mT")).powi(2)
            + num(r, col(&hf, "by_mT")).powi(2)
            + num(r, col(&hf, "bz_mT")).powi(2))
        .sqrt();
        assert!((b - 10.0).abs() < 1e-9, "field magnitude {b}");
        for c in ["ix_A", "iy_A", "iz_A"] {
            assert!(num(r, col(&hf, c)).abs() <= 8.0 + 1e-9);
        }
    }
}
