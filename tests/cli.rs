//! Drive the real `magswarm` executable in temporary folders.

use crate::util::{magswarm, root, text};

#[test]
fn check_accepts_the_problem_library() {
    let out = magswarm(&["check", "problems"], &root());
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    assert!(text(&out.stdout).contains("ok problems/hexagon.toml"));
}

#[test]
fn check_refuses_broken_files_with_the_field_and_a_nonzero_exit() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        "format = 1\n[swarm]\ncount = 2\nbogus = 3\n",
    )
    .unwrap();
    std::fs::copy(
        root().join("problems/two_robots.toml"),
        dir.path().join("good.toml"),
    )
    .unwrap();
    let out = magswarm(&["check", "bad.toml", "good.toml"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("bad.toml:4:1") && err.contains("bogus"),
        "{err}"
    );
    assert!(text(&out.stdout).contains("ok good.toml"));
}

#[test]
fn simulate_writes_the_trajectory_csv() {
    let dir = tempfile::tempdir().unwrap();
    let schedule = root().join("problems/schedules/three_robots.schedule.toml");
    let out = magswarm(
        &[
            "simulate",
            schedule.to_str().unwrap(),
            "--out",
            "out/traj.csv",
            "--samples-per-step",
            "4",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    let mut reader = csv::Reader::from_path(dir.path().join("out/traj.csv")).unwrap();
    let headers = reader.headers().unwrap().clone();
    assert_eq!(
        &headers.iter().take(5).collect::<Vec<_>>(),
        &["t_s", "robot", "x_mm", "y_mm", "heading_deg"]
    );
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 3 * (1 + 14 * 4));
    let last = &rows[rows.len() - 1];
    assert_eq!(&last[1], "s9");
    let (x, y): (f64, f64) = (last[2].parse().unwrap(), last[3].parse().unwrap());
    assert!((x - 45.602838).abs() < 1e-6 && (y - 20.424688).abs() < 1e-6);
    assert!((last[0].parse::<f64>().unwrap() - 7.0).abs() < 1e-9);
}

#[test]
fn simulate_of_a_broken_schedule_fails_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.schedule.toml"), "format = 1\n[[robot]]\nname = \"a\"\npivot_separation_mm = 3\nstart_mm = [0, 0]\n[[step]]\ntumble = 2\n").unwrap();
    let out = magswarm(
        &["simulate", "s.schedule.toml", "--out", "t.csv"],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("step[0].tumble"),
        "{}",
        text(&out.stderr)
    );
    assert!(!dir.path().join("t.csv").exists());
}

#[test]
fn controllability_prints_the_rank() {
    let out = magswarm(&["controllability", "problems/two_robots.toml"], &root());
    assert!(out.status.success());
    assert!(text(&out.stdout).contains("rank 4"));
}

#[test]
fn every_subcommand_has_help() {
    let subcommands = [
        "check",
        "simulate",
        "solve",
        "compare",
        "generate",
        "controllability",
    ];
    let top = magswarm(&["--help"], &root());
    for sub in subcommands {
        assert!(
            text(&top.stdout).contains(sub),
            "magswarm --help lists {sub}"
        );
        let out = magswarm(&[sub, "--help"], &root());
        assert!(out.status.success(), "{sub} --help");
        assert!(text(&out.stdout).contains("Usage"));
    }
    let out = magswarm(&["no-such-command"], &root());
    assert!(!out.status.success());
}
