//! The step the experiment loop calls: a re-plan from measured positions
//! (`robustness::replan`: the continuation problem, planned by `relaxed`, in whole steps and
//! verified), for the library's two-robot problem and its designed-start patterns. The
//! measured positions are the plan's starts moved by a fixed 0.4 mm, as slip and a camera
//! would leave them.

use criterion::{criterion_group, criterion_main, Criterion};
use magswarm::pipeline::solve;
use magswarm::plan::planner;
use magswarm::robustness::replan;
use magswarm::Point;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

const PROBLEMS: [&str; 5] = ["two_robots", "triangle", "square", "pentagon", "hexagon"];

fn bench(c: &mut Criterion) {
    let relaxed = planner("relaxed").expect("relaxed");
    let mut group = c.benchmark_group("replan");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for name in PROBLEMS {
        let file = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(format!("{name}.toml"));
        let problem = magswarm::load_problem(&file).expect("a library problem");
        let plan = solve(&problem, relaxed.as_ref()).plan.expect("a plan");
        let measured: Vec<Point> = plan
            .starts
            .iter()
            .map(|p| p + Point::new(0.3, -0.265))
            .collect();
        group.bench_function(name, |b| {
            b.iter(|| {
                replan(
                    &problem,
                    &plan,
                    black_box(&measured),
                    plan.heading_deg,
                    relaxed.as_ref(),
                )
                .expect("valid positions")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
