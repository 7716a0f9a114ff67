//! The `magswarm` command: a thin layer over the library.

use clap::{Parser, Subcommand};
use magswarm::{controllability, export, input, plan, report, sim::Simulator};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "magswarm",
    version,
    about = "Plan and simulate swarms of magnetically actuated millirobots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate problem files (`*.toml`) and schedule files (`*.schedule.toml`); folders are
    /// searched for both, other files are skipped.
    Check {
        /// Files or folders.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
    },
    /// Simulate a schedule file and write the trajectory as CSV.
    Simulate {
        /// Schedule file (see problems/README.md).
        schedule: PathBuf,
        /// Output CSV (default: standard output).
        #[arg(short, long)]
        out: Option<PathBuf>,
        /// Samples inside each step, the last at its end.
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=10_000))]
        samples_per_step: u32,
    },
    /// Plan problem files (or folders of them), verify every plan by simulation, and with
    /// --out write each plan's CSV files and figure plus summary.csv.
    Solve {
        /// Problem files or folders.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// Planners, comma-separated: leader, relaxed, exact (default: the file's `planner`,
        /// else relaxed).
        #[arg(long, value_delimiter = ',')]
        planner: Vec<String>,
        /// Folder for DIR/<problem>/<planner>/*.csv, figure.svg and DIR/summary.csv.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Problems solved in parallel (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Output format of the summary on standard output.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Print the swarm's input matrix and its rank for a problem file's robots.
    Controllability {
        /// Problem file.
        file: PathBuf,
    },
}

#[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
enum Format {
    /// A readable report per problem.
    Text,
    /// One line per problem and planner.
    Brief,
}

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
    #[error("{0} of {1} problems not solved")]
    Unsolved(usize, usize),
}

fn exit_code(failure: &Failure) -> u8 {
    match failure {
        Failure::Input(_) | Failure::Refused(..) | Failure::Unsolved(..) => 1,
        Failure::Usage(_) => 2,
        Failure::Sim(_) => 3,
        Failure::Export(_) => 4,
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

fn is_schedule(path: &Path) -> bool {
    path.to_string_lossy().ends_with(".schedule.toml")
}

fn collect_toml(path: &Path, out: &mut Vec<PathBuf>) -> Result<(), Failure> {
    if path.is_dir() {
        let entries = std::fs::read_dir(path)
            .map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))?;
        let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for p in paths {
            if p.is_dir() || p.extension().is_some_and(|e| e == "toml") {
                collect_toml(&p, out)?;
            }
        }
    } else if path.extension().is_some_and(|e| e == "toml") {
        out.push(path.to_path_buf());
    } else if path.exists() {
        eprintln!("skipped {} (not a .toml file)", path.display());
    } else {
        out.push(path.to_path_buf());
    }
    Ok(())
}

fn check(paths: &[PathBuf]) -> Result<(), Failure> {
    let mut files = Vec::new();
    for p in paths {
        collect_toml(p, &mut files)?;
    }
    let mut refused = 0;
    for file in &files {
        let outcome = if is_schedule(file) {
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
    use rayon::prelude::*;
    for name in planners {
        if plan::planner(name).is_none() {
            return Err(Failure::Usage(format!(
                "unknown planner '{name}' (known: {})",
                plan::PLANNERS.join(", ")
            )));
        }
    }
    let mut files = Vec::new();
    for p in paths {
        collect_toml(p, &mut files)?;
    }
    files.retain(|f| !is_schedule(f));
    // Every (file, planner) pair is one job.
    let jobs_list: Vec<(PathBuf, Option<String>)> = files
        .iter()
        .flat_map(|f| {
            if planners.is_empty() {
                vec![(f.clone(), None)]
            } else {
                planners
                    .iter()
                    .map(|p| (f.clone(), Some(p.clone())))
                    .collect()
            }
        })
        .collect();
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(jobs_list.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(|e| Failure::Usage(format!("--jobs: {e}")))?;
    let results: Vec<(export::SummaryRow, String, bool)> = pool.install(|| {
        jobs_list
            .par_iter()
            .map(|(file, planner)| {
                let outcome = solve_one(file, planner.as_deref(), out);
                bar.inc(1);
                outcome
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut unsolved = 0;
    for (row, text, ok) in &results {
        if !ok {
            unsolved += 1;
        }
        if format == Format::Text {
            print!("{text}");
        } else {
            println!(
                "{} [{}]: {} ({} steps, {:.1} s)",
                row.problem, row.planner, row.status, row.steps, row.duration_s
            );
        }
    }
    if let Some(dir) = out {
        let rows: Vec<export::SummaryRow> = results.iter().map(|r| r.0.clone()).collect();
        export::write_csv_file(&dir.join("summary.csv"), |w| {
            export::write_summary_csv(w, &rows)
        })?;
        eprintln!("wrote {}", dir.join("summary.csv").display());
    }
    if unsolved > 0 {
        return Err(Failure::Unsolved(unsolved, results.len()));
    }
    Ok(())
}

/// Solve one file with one planner: its summary row, its text report, and whether it solved.
fn solve_one(
    file: &Path,
    planner: Option<&str>,
    out: Option<&Path>,
) -> (export::SummaryRow, String, bool) {
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let problem = match input::load_problem(file) {
        Ok(p) => p,
        Err(e) => {
            let name = planner.unwrap_or("relaxed");
            return (
                export::SummaryRow::refused(&stem, name, e.to_string()),
                format!("refused {e}\n"),
                false,
            );
        }
    };
    let name = planner
        .or(problem.planner.as_deref())
        .unwrap_or("relaxed")
        .to_string();
    let Some(p) = plan::planner(&name) else {
        let why = format!("{}: planner: unknown planner '{name}'", file.display());
        return (
            export::SummaryRow::refused(&problem.name, &name, why.clone()),
            why + "\n",
            false,
        );
    };
    let report = plan::solve(&problem, p.as_ref());
    let ok = matches!(
        report.status,
        plan::Status::Solved | plan::Status::Approximate
    );
    let mut text = report::text(&report);
    if let Some(dir) = out {
        if let Err(e) =
            export::write_report_dir(&dir.join(&problem.name).join(&name), &problem, &report)
        {
            text.push_str(&format!("  export failed: {e}\n"));
            return (export::SummaryRow::of(&report), text, false);
        }
    }
    (export::SummaryRow::of(&report), text, ok)
}

fn simulate(schedule: &Path, out: Option<&Path>, samples_per_step: usize) -> Result<(), Failure> {
    let file = input::load_schedule(schedule)?;
    let trajectory =
        Simulator::new(&file.robots).simulate(&file.start, &file.schedule, samples_per_step)?;
    match out {
        Some(path) => {
            export::write_csv_file(path, |w| {
                export::write_trajectory_csv(w, &file.robots, &trajectory)
            })?;
            let end = trajectory.final_state();
            eprintln!(
                "wrote {} ({} samples, {:.3} s)",
                path.display(),
                trajectory.samples.len(),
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
            export::write_trajectory_csv(&mut lock, &file.robots, &trajectory).map_err(
                |source| export::ExportError::Csv {
                    path: "<stdout>".into(),
                    source,
                },
            )?;
        }
    }
    Ok(())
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
