//! Writing results: CSV files, written whole or not at all.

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
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
    write(tmp.as_file_mut())?;
    tmp.as_file_mut().flush().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

#[derive(Serialize)]
struct TrajectoryRow<'a> {
    t_s: f64,
    robot: &'a str,
    x_mm: f64,
    y_mm: f64,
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
    let mut w = csv::Writer::from_writer(out);
    for sample in &trajectory.samples {
        for (robot, p) in robots.iter().zip(&sample.positions) {
            w.serialize(TrajectoryRow {
                t_s: sample.t_s,
                robot: &robot.name,
                x_mm: p.x,
                y_mm: p.y,
                heading_deg: sample.heading_deg,
                step: sample.step,
            })?;
        }
    }
    w.flush()?;
    Ok(())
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
