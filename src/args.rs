//! The command line of the `magswarm` binary (not part of the library): the subcommands, their
//! arguments and defaults, parsed by clap.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "magswarm",
    version,
    about = "Plan and simulate swarms of magnetically actuated millirobots"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Validate problem files and schedule files (`*.schedule.toml`): a file named here is
    /// read whatever its extension; folders are searched recursively for `*.toml`.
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
        /// Samples inside each step, the last at its end (1 to 1000).
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=1000))]
        samples_per_step: u32,
    },
    /// Plan problem files (or folders of them), verify every plan by simulation, and with
    /// --out write each plan's CSV files and figure plus summary.csv. Exits 0 when every result
    /// is what its file's `[expect]` says (default: solved), 1 on a surprise.
    Solve {
        /// Problem files or folders.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// Planners, comma-separated: leader, relaxed, exact, maneuver (default: the file's
        /// `planner`, else relaxed).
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
    /// Monte Carlo of plans executed with slip: each problem planned once, then `--runs` runs
    /// open loop and closed loop (measured with camera noise every `--replan-every` steps and
    /// re-planned from the measurement). Writes DIR/robustness.csv, DIR/summary.md and
    /// DIR/<problem>/cdf.svg (see results/README.md).
    Robustness {
        /// Problem files or folders.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// The planner of the plan and of every re-plan.
        #[arg(long, default_value = "relaxed")]
        planner: String,
        /// Runs per problem, each open and closed (1 to 100,000).
        #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        runs: u32,
        /// Seed of run 0 (run k: seed + k).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Steps between two measurements in the closed loop (1 to 1000).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
        replan_every: u32,
        /// Camera noise per axis (mm).
        #[arg(long, default_value_t = 0.1)]
        camera_sigma: f64,
        /// Relative spread of a pivot step's sweep (default: the file's `[slip]`, else the model's default).
        #[arg(long)]
        sigma_sweep: Option<f64>,
        /// Slide of the pivot point per step (mm, each axis) (default: the file's `[slip]`, else the model's default).
        #[arg(long)]
        sigma_pivot: Option<f64>,
        /// Relative spread of a tumble's advance (default: the file's `[slip]`, else the model's default).
        #[arg(long)]
        sigma_tumble: Option<f64>,
        /// The closed loop stops once every robot is measured this close to its target (mm).
        #[arg(long, default_value_t = 0.3)]
        tolerance: f64,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Re-plan from measured positions: plan PROBLEM (as `solve` does), then plan on from the
    /// positions in `--measured` (`robot,x_mm,y_mm`, names as in assignment.csv) to the same
    /// targets, and write the continuation plan's files (assignment, schedule, field,
    /// trajectory, figure) into DIR. Exits 0 when the continuation is verified.
    Replan {
        /// The problem file.
        problem: PathBuf,
        /// Measured positions (CSV: robot,x_mm,y_mm).
        #[arg(long)]
        measured: PathBuf,
        /// The shared heading now (deg; default: the plan's at its start).
        #[arg(long)]
        heading: Option<f64>,
        /// The planner of the plan and of the continuation.
        #[arg(long, default_value = "relaxed")]
        planner: String,
        /// Time for the continuation (ms, 1 to 600000): planning and shortening stop then and
        /// the best verified plan so far is written (default: no limit).
        #[arg(long)]
        budget_ms: Option<f64>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Fit the model to tracking data: from a plan folder (assignment.csv, schedule.csv) and
    /// the experiment's tracking file (`t_s,robot,x_mm,y_mm`, camera frame), each robot's
    /// effective pivot separation and tumble length and the camera's similarity transform, by
    /// nonlinear least squares. Writes DIR/calibration.csv, DIR/camera.csv, DIR/fit.svg and,
    /// with --problem, DIR/calibrated.toml.
    Calibrate {
        /// A plan folder as `solve` writes it.
        #[arg(long)]
        plan: PathBuf,
        /// The tracking file.
        #[arg(long)]
        tracking: PathBuf,
        /// The plan's problem file, to write with the calibrated robots.
        #[arg(long)]
        problem: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Compare planners: run each on every problem (files, folders, generated instances), one
    /// row per run in DIR/runs.csv, aggregates per planner in DIR/compare.csv and
    /// DIR/compare.md, box plots DIR/time.svg and DIR/steps.svg (see results/README.md).
    /// Exits 0 once they are written, whatever the runs' statuses.
    Compare {
        /// Problem files or folders (searched recursively; schedule files are skipped).
        paths: Vec<PathBuf>,
        /// Planners, comma-separated (default: all).
        #[arg(long, value_delimiter = ',')]
        planners: Vec<String>,
        /// Runs of every planner on every problem.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
        runs: u32,
        /// Per-run time limit (s); a run that passes it is recorded as `timeout`.
        #[arg(long)]
        time_limit: Option<f64>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Runs in parallel (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Generated instance kinds, comma-separated: designed, given, reverse.
        #[arg(long, value_delimiter = ',')]
        kind: Vec<String>,
        /// Robots of the generated instances, comma-separated (2..=1000; reverse: always 2).
        #[arg(long, value_delimiter = ',')]
        n: Vec<usize>,
        /// First seed of the generated instances.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Generated instances per kind and size (seeds SEED..SEED+COUNT; default 1 with --kind).
        #[arg(long)]
        count: Option<u64>,
        /// Size caps, comma-separated PLANNER=N: the planner is not run on larger problems.
        #[arg(long, value_delimiter = ',')]
        max_robots: Vec<String>,
    },
    /// Write seeded random problem files DIR/KIND-nN-sSEED.toml: pattern instances (designed,
    /// given) and reverse maneuvers; the same arguments always write the same files.
    Generate {
        /// Kinds, comma-separated: designed, given, reverse.
        #[arg(long, value_delimiter = ',', required = true)]
        kind: Vec<String>,
        /// Robots, comma-separated (2..=1000; reverse: always 2).
        #[arg(long, value_delimiter = ',', default_value = "6")]
        n: Vec<usize>,
        /// First seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Instances per kind and size (seeds SEED..SEED+COUNT).
        #[arg(long, default_value_t = 1)]
        count: u64,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print the swarm's input matrix and its rank for a problem file's robots.
    Controllability {
        /// Problem file.
        file: PathBuf,
    },
}

#[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
pub enum Format {
    /// A readable report per problem.
    Text,
    /// One line per problem and planner.
    Brief,
}
