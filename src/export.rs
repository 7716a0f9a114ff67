//! Writing results: CSV files, written whole or not at all, always with their header, and
//! never with a non-finite number.

use crate::robot::Robot;
use crate::sim::Trajectory;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ExportError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    Csv { path: PathBuf, source: csv::Error },
}

/// Write `path` through a temporary file in the same folder, renamed into place once complete,
/// so an interrupted run never leaves a partial file.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> Result<(), ExportError>,
) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let mut builder = tempfile::Builder::new();
    // The temporary file's mode survives the rename: ask for the usual 0666, less the umask.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(io)?;
    write(tmp.as_file_mut())?;
    tmp.as_file_mut().flush().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

/// Most rows a trajectory CSV written by `magswarm simulate` may have.
pub const MAX_TRAJECTORY_ROWS: u64 = 100_000_000;

/// Write `text` to `path` atomically (see [`write_atomically`]).
pub fn write_text(path: &Path, text: &str) -> Result<(), ExportError> {
    write_atomically(path, |w| {
        w.write_all(text.as_bytes())
            .map_err(|source| ExportError::Io {
                path: path.to_path_buf(),
                source,
            })
    })
}

/// Serialize a number that must be finite: a non-finite one fails the whole file.
pub fn finite<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else {
        Err(serde::ser::Error::custom(format!(
            "refusing to write the non-finite number {v}"
        )))
    }
}

/// [`finite`] for an optional number (empty when absent).
pub fn finite_opt<S: serde::Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match v {
        Some(v) if !v.is_finite() => Err(serde::ser::Error::custom(format!(
            "refusing to write the non-finite number {v}"
        ))),
        _ => v.serialize(s),
    }
}

/// `rows` as CSV with a header row, also when there are none (the header then comes from a
/// default row).
pub fn write_rows<T: Serialize + Default>(
    out: &mut dyn Write,
    rows: impl IntoIterator<Item = T>,
) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    let mut any = false;
    for row in rows {
        w.serialize(row)?;
        any = true;
    }
    if !any {
        w.write_record(&header_of::<T>()?)?;
    }
    w.flush()?;
    Ok(())
}

/// The CSV header serde gives rows of type `T`, read off a default row.
fn header_of<T: Serialize + Default>() -> Result<csv::StringRecord, csv::Error> {
    let mut probe = csv::Writer::from_writer(Vec::new());
    probe.serialize(T::default())?;
    let bytes = probe
        .into_inner()
        .map_err(|e| csv::Error::from(e.into_error()))?;
    Ok(csv::Reader::from_reader(&bytes[..]).headers()?.clone())
}

#[derive(Default, Serialize)]
struct TrajectoryRow<'a> {
    #[serde(serialize_with = "finite")]
    t_s: f64,
    robot: &'a str,
    #[serde(serialize_with = "finite")]
    x_mm: f64,
    #[serde(serialize_with = "finite")]
    y_mm: f64,
    #[serde(serialize_with = "finite")]
    heading_deg: f64,
    /// Index of the step the sample lies in (empty for the start).
    step: Option<usize>,
}

/// Trajectory as CSV: `t_s, robot, x_mm, y_mm, heading_deg, step`, one row per sample and robot.
pub fn write_trajectory_csv(
    out: &mut dyn Write,
    robots: &[Robot],
    trajectory: &Trajectory,
) -> Result<(), csv::Error> {
    let mut w = TrajectoryWriter::new(out, robots)?;
    for sample in &trajectory.samples {
        w.sample(sample)?;
    }
    w.finish()
}

/// Writes a trajectory CSV sample by sample, so a simulation can stream into it.
pub struct TrajectoryWriter<'a> {
    w: csv::Writer<&'a mut dyn Write>,
    robots: &'a [Robot],
}

impl<'a> TrajectoryWriter<'a> {
    /// A writer that has written the header.
    pub fn new(out: &'a mut dyn Write, robots: &'a [Robot]) -> Result<Self, csv::Error> {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(out);
        w.write_record(&header_of::<TrajectoryRow>()?)?;
        Ok(TrajectoryWriter { w, robots })
    }

    /// One row per robot of `sample`.
    pub fn sample(&mut self, sample: &crate::sim::Sample) -> Result<(), csv::Error> {
        for (robot, p) in self.robots.iter().zip(&sample.positions) {
            self.w.serialize(TrajectoryRow {
                t_s: sample.t_s,
                robot: &robot.name,
                x_mm: p.x,
                y_mm: p.y,
                heading_deg: sample.heading_deg,
                step: sample.step,
            })?;
        }
        Ok(())
    }

    pub fn finish(mut self) -> Result<(), csv::Error> {
        self.w.flush()?;
        Ok(())
    }
}

/// Write a CSV file atomically with `write`.
pub fn write_csv_file(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> Result<(), csv::Error>,
) -> Result<(), ExportError> {
    write_atomically(path, |out| {
        write(out).map_err(|source| ExportError::Csv {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// `assignment.csv`: one row per robot.
#[derive(Default, Serialize)]
struct AssignmentRow<'a> {
    robot: &'a str,
    #[serde(serialize_with = "finite")]
    pivot_separation_mm: f64,
    #[serde(serialize_with = "finite")]
    tumble_length_mm: f64,
    #[serde(serialize_with = "finite")]
    start_x_mm: f64,
    #[serde(serialize_with = "finite")]
    start_y_mm: f64,
    #[serde(serialize_with = "finite")]
    target_x_mm: f64,
    #[serde(serialize_with = "finite")]
    target_y_mm: f64,
    #[serde(serialize_with = "finite")]
    final_x_mm: f64,
    #[serde(serialize_with = "finite")]
    final_y_mm: f64,
    #[serde(serialize_with = "finite")]
    error_mm: f64,
}

/// `assignment.csv` of a verified plan.
pub fn write_assignment_csv(
    out: &mut dyn Write,
    plan: &crate::plan::Plan,
    v: &crate::verify::Verification,
) -> Result<(), csv::Error> {
    let rows = plan.robots.iter().enumerate().map(|(i, r)| AssignmentRow {
        robot: &r.name,
        pivot_separation_mm: r.primary_separation(),
        tumble_length_mm: r.tumble_length,
        start_x_mm: plan.starts[i].x,
        start_y_mm: plan.starts[i].y,
        target_x_mm: plan.targets[i].x,
        target_y_mm: plan.targets[i].y,
        final_x_mm: v.finals[i].x,
        final_y_mm: v.finals[i].y,
        error_mm: v.errors[i],
    });
    write_rows(out, rows)
}

#[derive(Default, Serialize)]
struct ScheduleRow {
    step: usize,
    primitive: &'static str,
    pivot: Option<&'static str>,
    #[serde(serialize_with = "finite_opt")]
    angle_deg: Option<f64>,
    sense: Option<i32>,
    #[serde(serialize_with = "finite")]
    heading_deg: f64,
    #[serde(serialize_with = "finite")]
    t_start_s: f64,
    #[serde(serialize_with = "finite")]
    t_end_s: f64,
}

/// `schedule.csv`: one row per primitive, with the heading before it.
pub fn write_schedule_csv(out: &mut dyn Write, plan: &crate::plan::Plan) -> Result<(), csv::Error> {
    use crate::motion::{PivotEnd, Primitive};
    let mut heading = plan.heading_deg;
    let mut t = 0.0;
    let rows = plan.schedule.steps.iter().enumerate().map(|(k, step)| {
        let (pivot, angle_deg, sense) = match step.primitive {
            Primitive::Pivot { end, sweep_deg, .. } => (
                Some(if end == PivotEnd::S { "S" } else { "N" }),
                Some(sweep_deg),
                None,
            ),
            Primitive::Tumble { sense } => (None, None, Some(sense.sign() as i32)),
            Primitive::Turn { angle_deg } => (None, Some(angle_deg), None),
        };
        let row = ScheduleRow {
            step: k,
            primitive: step.primitive.kind(),
            pivot,
            angle_deg,
            sense,
            heading_deg: heading,
            t_start_s: t,
            t_end_s: t + step.duration_s,
        };
        heading += step.primitive.heading_change();
        t += step.duration_s;
        row
    });
    write_rows(out, rows)
}

#[derive(Default, Serialize)]
struct FieldRow {
    #[serde(serialize_with = "finite")]
    t_s: f64,
    #[serde(rename = "bx_mT", serialize_with = "finite")]
    bx: f64,
    #[serde(rename = "by_mT", serialize_with = "finite")]
    by: f64,
    #[serde(rename = "bz_mT", serialize_with = "finite")]
    bz: f64,
    #[serde(rename = "ix_A", serialize_with = "finite")]
    ix: f64,
    #[serde(rename = "iy_A", serialize_with = "finite")]
    iy: f64,
    #[serde(rename = "iz_A", serialize_with = "finite")]
    iz: f64,
}

/// `field.csv`: the coil field and currents in time.
pub fn write_field_csv(
    out: &mut dyn Write,
    field: &[crate::field::FieldSample],
    currents: &[crate::field::CurrentSample],
) -> Result<(), csv::Error> {
    let rows = field.iter().zip(currents).map(|(f, c)| FieldRow {
        t_s: f.t_s,
        bx: f.bx_mt,
        by: f.by_mt,
        bz: f.bz_mt,
        ix: c.ix_a,
        iy: c.iy_a,
        iz: c.iz_a,
    });
    write_rows(out, rows)
}

/// One row of `summary.csv`.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SummaryRow {
    pub problem: String,
    pub planner: String,
    pub status: crate::status::Status,
    /// What the problem file's `[expect]` says (solved when it says nothing); empty for a
    /// refused file.
    pub expected: Option<crate::status::Status>,
    /// Whether `status` is `expected` (a `not applicable` planner is never a surprise).
    pub as_expected: bool,
    pub robots: usize,
    pub steps: usize,
    pub pivot_steps: usize,
    pub tumbles: usize,
    pub turns: usize,
    #[serde(serialize_with = "finite")]
    pub duration_s: f64,
    /// A lower bound on the duration of every plan at least as accurate, when proven.
    #[serde(serialize_with = "finite_opt")]
    pub lower_bound_s: Option<f64>,
    /// (duration_s - lower_bound_s) / duration_s.
    #[serde(serialize_with = "finite_opt")]
    pub gap: Option<f64>,
    /// Proven optimal (the duration meets its bound; an approximate plan's error meets its).
    pub optimal: bool,
    #[serde(serialize_with = "finite_opt")]
    pub max_error_mm: Option<f64>,
    /// Smallest clearance of a footprint to a wall or obstacle (mm).
    #[serde(serialize_with = "finite_opt")]
    pub min_clearance_mm: Option<f64>,
    /// RMS pattern error (mm) of approximate plans.
    #[serde(serialize_with = "finite_opt")]
    pub rms_error_mm: Option<f64>,
    /// A lower bound on the RMS pattern error of every plan, when proven.
    #[serde(serialize_with = "finite_opt")]
    pub error_bound_mm: Option<f64>,
    #[serde(serialize_with = "finite")]
    pub solve_ms: f64,
    #[serde(serialize_with = "finite_opt")]
    pub min_robot_distance_mm: Option<f64>,
    pub reason: String,
    /// The pipeline's passes that made the plan ([`crate::plan::Pass`]), joined by `+`.
    pub pass: String,
}

impl SummaryRow {
    pub fn of(report: &crate::pipeline::Report) -> SummaryRow {
        let v = report.verification.as_ref();
        let finite = |x: f64| x.is_finite().then_some(x);
        SummaryRow {
            problem: report.problem.clone(),
            planner: report.planner.clone(),
            status: report.status,
            expected: None,
            as_expected: false,
            robots: report.plan.as_ref().map_or(0, |p| p.robots.len()),
            steps: report.steps(),
            pivot_steps: report.counts().0,
            tumbles: report.counts().1,
            turns: report.counts().2,
            duration_s: report.duration_s(),
            lower_bound_s: report.lower_bound_s,
            gap: report.gap,
            optimal: report.optimal,
            max_error_mm: v.map(|v| v.max_error_mm),
            min_clearance_mm: v
                .and_then(|v| finite(v.min_wall_clearance_mm.min(v.min_obstacle_clearance_mm))),
            rms_error_mm: report
                .objective
                .filter(|_| report.status == crate::status::Status::Approximate),
            error_bound_mm: report.error_bound_mm,
            solve_ms: report.solve_ms,
            min_robot_distance_mm: v.and_then(|v| finite(v.min_pair_distance_mm)),
            reason: report.reason.clone().unwrap_or_default(),
            pass: report.pass_label(),
        }
    }

    /// A row for a file that could not be read or planned at all.
    pub fn refused(problem: &str, planner: &str, reason: String) -> SummaryRow {
        SummaryRow {
            problem: problem.into(),
            planner: planner.into(),
            status: crate::status::Status::Invalid,
            reason,
            ..Default::default()
        }
    }
}

/// `summary.csv` for a batch.
pub fn write_summary_csv(out: &mut dyn Write, rows: &[SummaryRow]) -> Result<(), csv::Error> {
    write_rows(out, rows.iter().cloned())
}

/// The CSV files of a plan's folder.
pub const PLAN_FILES: [&str; 4] = [
    "assignment.csv",
    "schedule.csv",
    "trajectory.csv",
    "field.csv",
];

/// Write every output of one report into `dir`: assignment, schedule, field, trajectory (when
/// there is a plan) and the figure (always). Each file is written whole or not at all.
pub fn write_report_dir(
    dir: &Path,
    problem: &crate::problem::Problem,
    report: &crate::pipeline::Report,
) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: dir.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let mut written = Vec::new();
    if let (Some(plan), Some(v)) = (&report.plan, &report.verification) {
        write_csv_file(&dir.join("assignment.csv"), |w| {
            write_assignment_csv(w, plan, v)
        })?;
        write_csv_file(&dir.join("schedule.csv"), |w| write_schedule_csv(w, plan))?;
        written.extend(["assignment.csv", "schedule.csv"]);
        if let Some(t) = &report.trajectory {
            write_csv_file(&dir.join("trajectory.csv"), |w| {
                write_trajectory_csv(w, &plan.robots, t)
            })?;
            written.push("trajectory.csv");
        }
        if let Some((f, c)) = &report.field {
            write_csv_file(&dir.join("field.csv"), |w| write_field_csv(w, f, c))?;
            written.push("field.csv");
        }
    }
    // A plan file of an earlier run that this report has no plan for would be read as this
    // report's: remove it.
    for stale in PLAN_FILES.iter().filter(|f| !written.contains(f)) {
        match std::fs::remove_file(dir.join(stale)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(ExportError::Io {
                    path: dir.join(stale),
                    source: e,
                })
            }
            _ => {}
        }
    }
    let svg = crate::figure::plan_svg(problem, report).map_err(|e| ExportError::Io {
        path: dir.join("figure.svg"),
        source: std::io::Error::other(e.to_string()),
    })?;
    let path = dir.join("figure.svg");
    write_atomically(&path, |w| {
        w.write_all(svg.as_bytes())
            .map_err(|source| ExportError::Io {
                path: path.clone(),
                source,
            })
    })
}
