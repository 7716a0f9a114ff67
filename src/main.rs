//! The `magswarm` command: a thin layer over the library.

use clap::Parser;
use magswarm::generate::{self, InstanceKind};
use magswarm::{batch, compare, controllability, export, input, sim::Simulator};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod args;

use args::{Cli, Command, Format};

/// Everything that can make a command fail, mapped to exit codes in `exit_code`.
#[derive(Debug, thiserror::Error)]
enum Failure {
    #[error("{0}")]
    Input(#[from] input::InputError),
    #[error("{0}")]
    Export(#[from] export::ExportError),
    #[error("{0}")]
    Sim(#[from] magswarm::SimError),
    #[error("{0}")]
    Usage(String),
    #[error("{0} of {1} files refused")]
    Refused(usize, usize),
    #[error("{0} of {1} results not as their files expect (summary.csv: as_expected)")]
    Surprises(usize, usize),
    #[error("{0}")]
    Nothing(String),
    #[error("{0}")]
    Batch(#[from] batch::BatchError),
    #[error("{0} of {1} plans could not be written")]
    ExportFailed(usize, usize),
    #[error("{0}")]
    Output(#[from] magswarm::robustness::output::OutputError),
    #[error("{0}")]
    Calibration(#[from] magswarm::calibrate::OutputError),
}

/// `magswarm calibrate`: read, fit, write.
fn calibrate(
    plan_dir: &Path,
    tracking: &Path,
    problem: Option<&Path>,
    out: &Path,
) -> Result<(), Failure> {
    let plan = input::load_plan_dir(plan_dir)?;
    let sightings = input::load_tracking(tracking, &plan.names)?;
    let problem = problem.map(magswarm::load_problem).transpose()?;
    let cal = magswarm::calibrate::calibrate(&plan, &sightings)
        .map_err(|e| Failure::Nothing(format!("{}: {e}", tracking.display())))?;
    magswarm::calibrate::write(out, &plan, &cal, &sightings, problem.as_ref())?;
    println!(
        "camera: rotation {:.4} deg, scale {:.5}, offset ({:.3}, {:.3}) mm",
        cal.rotation_deg, cal.scale, cal.offset.x, cal.offset.y
    );
    for (i, name) in plan.names.iter().enumerate() {
        println!(
            "{name}: pivot separation {:.4} mm (nominal {}), tumble length {:.4} mm (nominal {}), rms residual {:.3} mm",
            cal.separations[i], plan.separations[i], cal.tumble_lengths[i], plan.tumble_lengths[i], cal.rms_residual_mm[i]
        );
    }
    Ok(())
}

/// The planner called `name`, or a usage error naming the planners there are.
fn planner_named(name: &str) -> Result<Box<dyn magswarm::plan::Planner>, Failure> {
    magswarm::plan::planner(name).ok_or_else(|| {
        Failure::Usage(format!(
            "unknown planner '{name}' ({})",
            magswarm::plan::PLANNERS.join(", ")
        ))
    })
}

/// `magswarm replan`: the plan, then its continuation from the measured positions.
fn replan(
    problem_file: &Path,
    measured: &Path,
    heading: Option<f64>,
    planner_name: &str,
    budget_ms: Option<f64>,
    out: &Path,
) -> Result<(), Failure> {
    use magswarm::pipeline;
    let planner = planner_named(planner_name)?;
    let budget = match budget_ms {
        Some(ms) if !(1.0..=600_000.0).contains(&ms) => {
            return Err(Failure::Usage(format!(
                "--budget-ms {ms}: must be 1 to 600000 ms"
            )))
        }
        Some(ms) => Some(std::time::Duration::from_secs_f64(ms / 1e3)),
        None => None,
    };
    let problem = magswarm::load_problem(problem_file)?;
    let first = pipeline::solve(&problem, planner.as_ref());
    let plan = match (&first.plan, first.status.verified()) {
        (Some(plan), true) => plan,
        _ => {
            return Err(Failure::Nothing(format!(
                "{}: no verified plan to go on from ({}: {})",
                problem_file.display(),
                first.status,
                first.reason.clone().unwrap_or_default()
            )))
        }
    };
    let names: Vec<String> = plan.robots.iter().map(|r| r.name.clone()).collect();
    let positions = input::load_positions(measured, &names)?;
    let heading = heading.unwrap_or(plan.heading_deg);
    let next = magswarm::robustness::continuation(&problem, plan, &positions, heading)
        .map_err(|e| Failure::Usage(format!("{}: {e}", measured.display())))?;
    let deadline = budget.map(|b| std::time::Instant::now() + b);
    let report = pipeline::solve_within(&next, planner.as_ref(), deadline);
    export::write_report_dir(out, &next, &report)?;
    print!("{}", magswarm::report::text(&report));
    if !report.status.verified() {
        return Err(Failure::Nothing(format!(
            "the continuation is {}: {}",
            report.status,
            report.reason.clone().unwrap_or_default()
        )));
    }
    Ok(())
}

/// Slip spreads given on the command line, over the files' `[slip]`.
struct SlipFlags {
    sigma_sweep: Option<f64>,
    sigma_pivot: Option<f64>,
    sigma_tumble: Option<f64>,
}

/// `magswarm robustness`: every problem's Monte Carlo, then the outputs.
fn robustness(
    paths: &[PathBuf],
    planner_name: &str,
    settings: &magswarm::robustness::Settings,
    flags: SlipFlags,
    out: &Path,
) -> Result<(), Failure> {
    use magswarm::robustness::{self as rb, output::Study};
    let planner = planner_named(planner_name)?;
    for (what, v, lo, hi) in [
        ("--camera-sigma", settings.camera_sigma_mm, 0.0, 100.0),
        ("--sigma-sweep", flags.sigma_sweep.unwrap_or(0.0), 0.0, 10.0),
        (
            "--sigma-pivot",
            flags.sigma_pivot.unwrap_or(0.0),
            0.0,
            100.0,
        ),
        (
            "--sigma-tumble",
            flags.sigma_tumble.unwrap_or(0.0),
            0.0,
            10.0,
        ),
        ("--tolerance", settings.tolerance_mm, 0.0, 1000.0),
    ] {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            return Err(Failure::Usage(format!("{what} {v} is not in {lo} to {hi}")));
        }
    }
    let files: Vec<PathBuf> = files_of(paths)?
        .into_iter()
        .filter(|f| !batch::is_schedule(f))
        .collect();
    let mut problems = Vec::with_capacity(files.len());
    for f in &files {
        let p = magswarm::load_problem(f)?;
        if !batch::is_one_component(&p.name)
            || problems
                .iter()
                .any(|q: &magswarm::Problem| q.name.eq_ignore_ascii_case(&p.name))
        {
            return Err(Failure::Usage(format!(
                "{}: name: '{}' cannot name an output folder (or names another problem too)",
                f.display(),
                p.name
            )));
        }
        problems.push(p);
    }
    if problems.is_empty() {
        return Err(Failure::Nothing("no problem files were given".into()));
    }
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new((problems.len() * settings.runs) as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut studies = Vec::new();
    let mut failed = 0;
    for p in &problems {
        let slip = magswarm::sim::slip::Slip {
            sigma_sweep: flags.sigma_sweep.unwrap_or(p.slip.sigma_sweep),
            sigma_pivot_mm: flags.sigma_pivot.unwrap_or(p.slip.sigma_pivot_mm),
            sigma_tumble: flags.sigma_tumble.unwrap_or(p.slip.sigma_tumble),
        };
        let settings = rb::Settings { slip, ..*settings };
        match rb::study(p, planner.as_ref(), &settings, &|| bar.inc(1)) {
            Ok((plan, runs)) => studies.push(Study {
                problem: &p.name,
                robots: plan.robots.iter().map(|r| r.name.clone()).collect(),
                plan_steps: plan.schedule.len(),
                runs,
                within_mm: 1.0,
            }),
            Err(e) => {
                failed += 1;
                eprintln!("error: {e}");
            }
        }
    }
    bar.finish_and_clear();
    rb::output::write(out, &studies)?;
    print!("{}", rb::output::summary(&studies));
    if failed > 0 {
        return Err(Failure::Nothing(format!(
            "{failed} of {} problems had no plan to execute",
            problems.len()
        )));
    }
    Ok(())
}

fn exit_code(failure: &Failure) -> u8 {
    use batch::BatchError;
    match failure {
        Failure::Input(_) | Failure::Refused(..) | Failure::Surprises(..) | Failure::Nothing(_) => {
            1
        }
        Failure::Usage(_)
        | Failure::Batch(BatchError::List { .. })
        | Failure::Batch(BatchError::UnknownPlanner(_))
        | Failure::Batch(BatchError::Jobs(_)) => 2,
        Failure::Sim(_) => 3,
        Failure::Export(_)
        | Failure::Output(_)
        | Failure::Calibration(_)
        | Failure::ExportFailed(..)
        | Failure::Batch(BatchError::OutputFolder { .. })
        | Failure::Batch(BatchError::Summary(_)) => 4,
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check { paths } => check(&paths),
        Command::Simulate {
            schedule,
            out,
            samples_per_step,
        } => simulate(&schedule, out.as_deref(), samples_per_step as usize),
        Command::Solve {
            paths,
            planner,
            out,
            jobs,
            format,
        } => solve(&paths, &planner, out.as_deref(), jobs, format),
        Command::Calibrate {
            plan,
            tracking,
            problem,
            out,
        } => calibrate(&plan, &tracking, problem.as_deref(), &out),
        Command::Replan {
            problem,
            measured,
            heading,
            planner,
            budget_ms,
            out,
        } => replan(&problem, &measured, heading, &planner, budget_ms, &out),
        Command::Robustness {
            paths,
            planner,
            runs,
            seed,
            replan_every,
            camera_sigma,
            sigma_sweep,
            sigma_pivot,
            sigma_tumble,
            tolerance,
            out,
        } => {
            let settings = magswarm::robustness::Settings {
                runs: runs as usize,
                seed,
                replan_every: replan_every as usize,
                camera_sigma_mm: camera_sigma,
                tolerance_mm: tolerance,
                ..Default::default()
            };
            let slip = SlipFlags {
                sigma_sweep,
                sigma_pivot,
                sigma_tumble,
            };
            robustness(&paths, &planner, &settings, slip, &out)
        }
        Command::Compare {
            paths,
            planners,
            runs,
            time_limit,
            out,
            jobs,
            kind,
            n,
            seed,
            count,
            max_robots,
        } => parse_kinds(&kind).and_then(|kinds| {
            compare(compare::Job {
                paths,
                planners,
                runs: runs as usize,
                time_limit_s: time_limit,
                out,
                jobs,
                kinds,
                sizes: n,
                seed,
                count,
                max_robots,
                command: String::new(),
            })
        }),
        Command::Generate {
            kind,
            n,
            seed,
            count,
            out,
        } => generate(&kind, &n, seed, count, &out),
        Command::Controllability { file } => controllability(&file),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("error: {failure}");
            ExitCode::from(exit_code(&failure))
        }
    }
}

/// The files of `paths` (see [`batch::collect`]); none at all is an error.
fn files_of(paths: &[PathBuf]) -> Result<Vec<PathBuf>, Failure> {
    let files = batch::collect(paths)?;
    if files.is_empty() {
        let named: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        return Err(Failure::Nothing(format!(
            "no .toml files in {}: nothing was read",
            named.join(", ")
        )));
    }
    Ok(files)
}

fn check(paths: &[PathBuf]) -> Result<(), Failure> {
    let files = files_of(paths)?;
    let mut refused = 0;
    for file in &files {
        let outcome = if batch::is_schedule(file) {
            input::load_schedule(file).map(|s| {
                format!(
                    "schedule, {} robots, {} steps",
                    s.robots.len(),
                    s.schedule.len()
                )
            })
        } else {
            input::load_problem(file)
                .map(|p| format!("problem '{}', {} robots", p.name, p.slots.len()))
        };
        match outcome {
            Ok(summary) => println!("ok {}: {summary}", file.display()),
            Err(e) => {
                refused += 1;
                eprintln!("refused {e}");
            }
        }
    }
    if refused > 0 {
        return Err(Failure::Refused(refused, files.len()));
    }
    Ok(())
}

fn solve(
    paths: &[PathBuf],
    planners: &[String],
    out: Option<&Path>,
    jobs: Option<usize>,
    format: Format,
) -> Result<(), Failure> {
    let files = files_of(paths)?;
    if files.iter().all(|f| batch::is_schedule(f)) {
        return Err(Failure::Nothing(
            "only schedule files were given: nothing to solve".into(),
        ));
    }
    let settings = batch::Settings {
        planners: planners.to_vec(),
        out: out.map(Path::to_path_buf),
        jobs: jobs.unwrap_or(0),
        ..Default::default()
    };
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let jobs = files.len() * planners.len().max(1);
        indicatif::ProgressBar::new(jobs as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let result = batch::solve(&files, &settings, &|| bar.inc(1))?;
    bar.finish_and_clear();
    for o in &result.outcomes {
        if format == Format::Text {
            print!("{}", o.text);
        } else {
            let r = &o.row;
            println!(
                "{} [{}]: {} ({} steps, {:.1} s){}",
                r.problem,
                r.planner,
                r.status,
                r.steps,
                r.duration_s,
                if r.as_expected {
                    ""
                } else {
                    ", not as expected"
                }
            );
        }
        if let Some(why) = &o.export_error {
            eprintln!(
                "error: {} [{}]: export failed: {why}",
                o.row.problem, o.row.planner
            );
        }
    }
    if let Some(path) = &result.summary {
        eprintln!("wrote {}", path.display());
    }
    let total = result.outcomes.len();
    eprintln!(
        "{} of {total} verified, {} as their files expect",
        total - result.unsolved(),
        total - result.surprises()
    );
    if result.export_failures() > 0 {
        return Err(Failure::ExportFailed(result.export_failures(), total));
    }
    if result.surprises() > 0 {
        return Err(Failure::Surprises(result.surprises(), total));
    }
    Ok(())
}

fn parse_kinds(kinds: &[String]) -> Result<Vec<InstanceKind>, Failure> {
    kinds
        .iter()
        .map(|k| k.parse().map_err(|e| Failure::Usage(format!("{e}"))))
        .collect()
}

fn compare(mut job: compare::Job) -> Result<(), Failure> {
    let started = std::time::Instant::now();
    let argv: Vec<String> = std::env::args().skip(1).collect();
    job.command = format!("magswarm {}", argv.join(" "));
    let failure = |e: compare::JobError| match e {
        compare::JobError::Usage(why) => Failure::Usage(why),
        compare::JobError::Batch(e) => Failure::Batch(e),
        compare::JobError::Export(e) => Failure::Export(e),
    };
    let cases = job.cases().map_err(failure)?;
    for case in &cases {
        if let Err(why) = &case.problem {
            eprintln!("refused {why}");
        }
    }
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(0)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let done = job
        .run(&cases, started, &|done, planned| {
            bar.set_length(planned as u64);
            bar.set_position(done as u64)
        })
        .map_err(failure)?;
    bar.finish_and_clear();
    for a in done.aggregates.iter().filter(|a| a.scope == "all") {
        println!(
            "{}: {}/{} verified ({:.1}%), {} timeouts, median {:.1} ms",
            a.planner,
            a.solved,
            a.runs,
            100.0 * a.success_rate,
            a.timeout,
            a.median_time_ms.unwrap_or(0.0)
        );
    }
    eprintln!(
        "wrote {} ({} runs, {:.1} s)",
        job.out.join("compare.md").display(),
        done.rows.len(),
        done.wall_s
    );
    Ok(())
}

fn generate(
    kinds: &[String],
    sizes: &[usize],
    seed: u64,
    count: u64,
    out: &Path,
) -> Result<(), Failure> {
    let kinds = parse_kinds(kinds)?;
    let written = generate::write_files(&kinds, sizes, seed, count, out).map_err(|e| match e {
        generate::WriteError::Generate(e) => Failure::Usage(e.to_string()),
        generate::WriteError::Export(e) => Failure::Export(e),
    })?;
    eprintln!("wrote {written} problem files to {}", out.display());
    Ok(())
}

fn simulate(schedule: &Path, out: Option<&Path>, samples_per_step: usize) -> Result<(), Failure> {
    let file = input::load_schedule(schedule)?;
    let rows = (file.schedule.len() as u64 * samples_per_step as u64 + 1)
        .saturating_mul(file.robots.len() as u64);
    if rows > export::MAX_TRAJECTORY_ROWS {
        return Err(Failure::Usage(format!(
            "{}: {} steps x {samples_per_step} samples x {} robots make {rows} rows, more than the {} a trajectory may have; lower --samples-per-step",
            schedule.display(),
            file.schedule.len(),
            file.robots.len(),
            export::MAX_TRAJECTORY_ROWS
        )));
    }
    let sim = Simulator::new(&file.robots);
    // The final state first: it checks the whole schedule before any row is written.
    let end = sim.run(&file.start, &file.schedule)?;
    let stream = |w: &mut dyn std::io::Write| -> Result<(), csv::Error> {
        let mut rows = export::TrajectoryWriter::new(w, &file.robots)?;
        sim.for_each_sample(&file.start, &file.schedule, samples_per_step, |s| {
            rows.sample(s).map_err(Streamed::Csv)
        })
        .map_err(|e| match e {
            Streamed::Csv(e) => e,
            Streamed::Sim(e) => csv::Error::from(std::io::Error::other(e.to_string())),
        })?;
        rows.finish()
    };
    match out {
        Some(path) => {
            export::write_csv_file(path, stream)?;
            eprintln!(
                "wrote {} ({} samples, {:.3} s)",
                path.display(),
                1 + file.schedule.len() * samples_per_step,
                file.schedule.duration_s()
            );
            for (r, p) in file.robots.iter().zip(&end.positions) {
                eprintln!("  {}: ({:.6}, {:.6}) mm", r.name, p.x, p.y);
            }
            eprintln!("  heading {:.6} deg", end.heading_deg);
        }
        None => {
            let stdout = std::io::stdout();
            let mut lock = stdout.lock();
            stream(&mut lock).map_err(|source| export::ExportError::Csv {
                path: "<stdout>".into(),
                source,
            })?;
        }
    }
    Ok(())
}

/// What can stop a trajectory streamed into a CSV.
enum Streamed {
    Csv(csv::Error),
    Sim(magswarm::SimError),
}

impl From<magswarm::SimError> for Streamed {
    fn from(e: magswarm::SimError) -> Self {
        Streamed::Sim(e)
    }
}

fn controllability(file: &Path) -> Result<(), Failure> {
    let problem = input::load_problem(file)?;
    let (robots, what) = match problem.given_robots() {
        Some(r) => (r, "the problem's robots"),
        None => (
            problem
                .inventory
                .iter()
                .map(|i| i.prototype.clone())
                .collect(),
            "one robot of each inventory kind",
        ),
    };
    if robots.is_empty() {
        return Err(Failure::Usage(format!(
            "{}: no robots with known pivot separations",
            file.display()
        )));
    }
    let b = controllability::input_matrix(&robots);
    println!("{}: {what}", problem.name);
    println!(
        "rank {} (of {} states, {} inputs)",
        controllability::rank(&b),
        b.nrows(),
        b.ncols()
    );
    println!("input matrix B (rows x_i, y_i per robot):");
    for (i, row) in b.row_iter().enumerate() {
        let label = format!(
            "{} {}",
            robots[i / 2].name,
            if i % 2 == 0 { "x" } else { "y" }
        );
        let cells: Vec<String> = row.iter().map(|v| format!("{v:>9.4}")).collect();
        println!("  {label:<12} [{}]", cells.join(" "));
    }
    Ok(())
}
