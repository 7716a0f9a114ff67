use magswarm::plan::{choices, continuous, exact, instance::Instance};
fn main() {
    let p = magswarm::load_problem(std::path::Path::new(&std::env::args().nth(1).unwrap())).unwrap();
    let inst = Instance::new(&p);
    let (all, _) = exact::all_choices(&inst, 100000);
    println!("{} choices", all.len());
    let mut ok = 0;
    for c in all.iter().take(2000) {
        match continuous::solve(&inst, c) {
            Ok(s) => { ok += 1; if ok < 3 { println!("ok {:?} t={:.3} convex {}", c.robots.iter().map(|r| r.primary_separation()).collect::<Vec<_>>(), s.time_steps, s.convex); } }
            Err(e) => { if ok == 0 { println!("err {:?} {:?}", c.robots.iter().map(|r| r.primary_separation()).collect::<Vec<_>>(), e); } }
        }
    }
    println!("{ok} feasible");
    let _ = choices::interchangeable(&inst);
}
