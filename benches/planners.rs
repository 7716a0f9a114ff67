//! Planning time of `magswarm::plan::solve` (plan, steps, verification by simulation) per
//! planner, instance kind and swarm size, on seeded instances from `magswarm::generate`.
//!
//! Groups are named `PLANNER/KIND/N`, e.g. `relaxed/designed/6`. Before timing, every instance
//! is solved once and its status printed (`solved`, `approximate`, `failed verification`, ...),
//! so the times can be read with what they bought.
//!
//! Sizes: `relaxed` runs n = 2, 3, 4, 5, 6, 10, 20, 50, 100 and a designed-start instance of
//! n = 1000 (`relaxed/designed/1000`), `leader` n = 3 to 100. `exact` runs n = 2..=6 only:
//! it enumerates every kind sequence and (with given starts) every assignment, which is about
//! a second at n = 6 and grows factorially beyond (its 50,000-choice cap would make larger
//! sizes a measure of the cap, not of the planner).
//!
//! The planners solve independent discrete choices, sector relaxations and whole-step
//! options in parallel (rayon's global pool: every core unless `RAYON_NUM_THREADS` says
//! otherwise; `RAYON_NUM_THREADS=1 cargo bench` times one thread).
//!
//! Settings keep the whole run to a few minutes on two cores: 10 samples, 300 ms warm-up, 2 s
//! measurement (criterion extends it for the slowest instances, exact at n = 6).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use magswarm::generate::{generate, InstanceKind};
use magswarm::pipeline::solve;
use magswarm::plan::planner;
use std::hint::black_box;
use std::time::Duration;

/// Seed of every instance.
const SEED: u64 = 1;

/// Planners and the sizes each is timed on.
const PLANS: [(&str, &[usize]); 3] = [
    ("relaxed", &[2, 3, 4, 5, 6, 10, 20, 50, 100]),
    ("exact", &[2, 3, 4, 5, 6]),
    ("leader", &[3, 4, 5, 6, 10, 20, 50, 100]),
];

/// Solve every instance once, outside the timing loop, and print how it ended.
fn print_statuses() {
    println!("instance statuses (seed {SEED}):");
    for (name, sizes) in PLANS {
        let p = planner(name).expect("known planner");
        for kind in InstanceKind::PATTERNS {
            for &n in sizes {
                let problem = generate(kind, n, SEED).expect("valid size");
                let report = solve(&problem, p.as_ref());
                let detail = match (&report.reason, report.objective) {
                    (Some(why), _) => format!(" ({why})"),
                    (None, Some(obj)) => format!(" (duration {obj:.1} s)"),
                    (None, None) => String::new(),
                };
                println!(
                    "  {name}/{kind}/{n}: {}{detail}, {:.1} ms",
                    report.status.as_str(),
                    report.solve_ms
                );
            }
        }
    }
}

fn planners(c: &mut Criterion) {
    print_statuses();
    for (name, sizes) in PLANS {
        let p = planner(name).expect("known planner");
        for kind in InstanceKind::PATTERNS {
            let mut group = c.benchmark_group(format!("{name}/{kind}"));
            for &n in sizes {
                let problem = generate(kind, n, SEED).expect("valid size");
                group.bench_with_input(BenchmarkId::from_parameter(n), &problem, |b, problem| {
                    b.iter(|| solve(black_box(problem), p.as_ref()))
                });
            }
            group.finish();
        }
    }
}

/// Designed-start patterns of a thousand robots (relaxed; target <= 1 s).
fn thousand(c: &mut Criterion) {
    let p = planner("relaxed").expect("known planner");
    let problem = generate(InstanceKind::Designed, 1000, SEED).expect("valid size");
    let report = solve(&problem, p.as_ref());
    println!(
        "  relaxed/designed/1000: {}, {:.1} ms",
        report.status.as_str(),
        report.solve_ms
    );
    let mut group = c.benchmark_group("relaxed/designed");
    group.bench_with_input(BenchmarkId::from_parameter(1000), &problem, |b, problem| {
        b.iter(|| solve(black_box(problem), p.as_ref()))
    });
    group.finish();
}

/// The maneuver library (target: each solved in <= 50 ms).
fn maneuvers(c: &mut Criterion) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/maneuvers");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("maneuver library")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    files.sort();
    let p = planner("maneuver").expect("known planner");
    let mut group = c.benchmark_group("maneuver");
    for file in files {
        let problem = magswarm::load_problem(&file).expect("valid maneuver");
        println!(
            "  maneuver/{}: {}",
            problem.name,
            solve(&problem, p.as_ref()).status.as_str()
        );
        group.bench_with_input(
            BenchmarkId::from_parameter(&problem.name),
            &problem,
            |b, problem| b.iter(|| solve(black_box(problem), p.as_ref())),
        );
    }
    group.finish();
}

/// The ten two-robot problems of `tests/instances/peer_pairs/` (fixed targets, 12 mm apart),
/// on which the strongest public planner takes about 95 ms each: `peer_pairs/PLANNER/pairNN`.
fn peer_pairs(c: &mut Criterion) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/instances/peer_pairs");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("the peer pairs")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    files.sort();
    for name in ["relaxed", "exact"] {
        let p = planner(name).expect("known planner");
        let mut group = c.benchmark_group(format!("peer_pairs/{name}"));
        for file in &files {
            let problem = magswarm::load_problem(file).expect("a valid pair");
            let report = solve(&problem, p.as_ref());
            println!(
                "  peer_pairs/{name}/{}: {}, {} steps",
                problem.name,
                report.status.as_str(),
                report.steps()
            );
            group.bench_with_input(
                BenchmarkId::from_parameter(&problem.name),
                &problem,
                |b, problem| b.iter(|| solve(black_box(problem), p.as_ref())),
            );
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    targets = planners, thousand, maneuvers, peer_pairs
}
criterion_main!(benches);
