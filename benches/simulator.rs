//! Simulator throughput in robot-steps per second (target: >= 5e7 at n = 1000 on one core).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use magswarm::geometry::Point;
use magswarm::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use magswarm::robot::{Design, PAPER_SEPARATIONS_MM};
use magswarm::sim::{Simulator, SwarmState};
use std::hint::black_box;

fn schedule(steps: usize) -> Schedule {
    let mut s = Schedule::new();
    while s.len() < steps {
        s.push_walk(PivotEnd::S, 24.0, 10, 0.5);
        s.push(
            Primitive::Tumble {
                sense: TumbleSense::Forward,
            },
            0.5,
        );
        s.push(Primitive::Turn { angle_deg: 15.0 }, 0.5);
    }
    s.steps.truncate(steps);
    s
}

fn throughput(c: &mut Criterion) {
    let mut group = c.benchmark_group("simulate_final_state");
    let steps = 1200;
    let sched = schedule(steps);
    for n in [2usize, 6, 50, 1000] {
        let robots: Vec<_> = (0..n)
            .map(|i| Design::Secondary.robot(format!("r{i}"), PAPER_SEPARATIONS_MM[i % 4]))
            .collect();
        let start = SwarmState {
            positions: (0..n).map(|i| Point::new(i as f64 * 0.01, 0.0)).collect(),
            heading_deg: 0.0,
        };
        let sim = Simulator::new(&robots);
        group.throughput(Throughput::Elements((n * steps) as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| sim.run(black_box(&start), black_box(&sched)).unwrap())
        });
    }
    group.finish();

    let mut group = c.benchmark_group("simulate_trajectory_8_samples");
    for n in [6usize, 1000] {
        let robots: Vec<_> = (0..n)
            .map(|i| Design::Secondary.robot(format!("r{i}"), PAPER_SEPARATIONS_MM[i % 4]))
            .collect();
        let start = SwarmState {
            positions: vec![Point::zeros(); n],
            heading_deg: 0.0,
        };
        let sim = Simulator::new(&robots);
        let sched = schedule(100);
        group.throughput(Throughput::Elements((n * 100) as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                sim.simulate(black_box(&start), black_box(&sched), 8)
                    .unwrap()
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(2));
    targets = throughput
}
criterion_main!(benches);
