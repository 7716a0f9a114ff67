//! The step the experiment loop calls: a re-plan from measured positions
//! (`robustness::replan`: the continuation problem, planned by `relaxed`, in whole steps and
//! verified), for the library's two-robot problem and its designed-start patterns:
//! `replan/start/NAME` from the plan's starts moved by a fixed 0.4 mm (the whole plan again),
//! `replan/start_in_frame/NAME` the same within a budget of [`FRAME_BUDGET`] (what a camera
//! frame leaves: the best verified plan by then), and `replan/correction/NAME` from its
//! targets moved by 1 mm the same way (what the closed loop asks once a plan is done and slip
//! has left the robots off their targets).

use criterion::{criterion_group, criterion_main, Criterion};
use magswarm::pipeline::solve;
use magswarm::plan::planner;
use magswarm::robustness::replan;
use magswarm::Point;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

const PROBLEMS: [&str; 5] = ["two_robots", "triangle", "square", "pentagon", "hexagon"];

/// The re-plan's share of a 33 ms camera frame.
const FRAME_BUDGET: Duration = Duration::from_millis(25);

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
        let heading_at_end = magswarm::UnitState::new(plan.heading_deg)
            .after_schedule(&plan.schedule)
            .heading_deg;
        let moved =
            |points: &[Point], by: Point| -> Vec<Point> { points.iter().map(|p| p + by).collect() };
        let starts = moved(&plan.starts, Point::new(0.3, -0.265));
        let cases = [
            ("start", starts.clone(), plan.heading_deg, None),
            (
                "start_in_frame",
                starts,
                plan.heading_deg,
                Some(FRAME_BUDGET),
            ),
            (
                "correction",
                moved(&plan.targets, Point::new(0.75, -0.66)),
                heading_at_end,
                None,
            ),
        ];
        for (case, measured, heading, budget) in cases {
            group.bench_function(format!("{case}/{name}"), |b| {
                b.iter(|| {
                    replan(
                        &problem,
                        &plan,
                        black_box(&measured),
                        heading,
                        relaxed.as_ref(),
                        budget,
                    )
                    .expect("valid positions")
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
