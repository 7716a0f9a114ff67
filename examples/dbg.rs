use magswarm::plan::{self, instance::Instance, Planner};
fn main() {
    let p =
        magswarm::load_problem(std::path::Path::new(&std::env::args().nth(1).unwrap())).unwrap();
    let inst = Instance::new(&p);
    let c = plan::relaxed::Relaxed::default().plan(&inst).unwrap();
    println!(
        "A {:?} B {:?} starts {:?} targets {:?} err {}",
        c.continuous.a,
        c.continuous.b,
        c.continuous.starts,
        c.continuous.targets,
        c.continuous.error_sq
    );
    let seps: Vec<f64> = c
        .choice
        .robots
        .iter()
        .map(|r| r.primary_separation())
        .collect();
    println!(
        "{:?}",
        plan::path::discs(
            &seps,
            &c.continuous.starts,
            inst.limits.min_distance_mm,
            inst.zigzag()
        )
    );
}
