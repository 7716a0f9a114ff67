//! The files of a comparison: `runs.csv`, `compare.csv`, `compare.md`, `time.svg`, `steps.svg`.

use super::{box_plot_svg, markdown, Aggregate, Meta, RunRow};
use crate::export::{write_csv_file, write_text, ExportError};
use serde::Serialize;
use std::path::Path;

/// Write `runs.csv`, `compare.csv`, `compare.md`, `time.svg` and `steps.svg` into `dir`.
pub fn write_outputs(
    dir: &Path,
    rows: &[RunRow],
    aggs: &[Aggregate],
    planners: &[String],
    meta: &Meta,
) -> Result<(), ExportError> {
    write_csv_file(&dir.join("runs.csv"), |w| write_rows(w, rows))?;
    write_csv_file(&dir.join("compare.csv"), |w| write_rows(w, aggs))?;
    write_text(&dir.join("compare.md"), &markdown(rows, aggs, meta))?;
    let group = |f: &dyn Fn(&RunRow) -> Option<f64>| -> Vec<(String, Vec<f64>)> {
        planners
            .iter()
            .filter(|p| rows.iter().any(|r| &r.planner == *p))
            .map(|p| {
                let values = rows.iter().filter(|r| &r.planner == p).filter_map(f);
                (p.clone(), values.collect())
            })
            .collect()
    };
    let plots = [
        (
            "time.svg",
            box_plot_svg(
                "Wall time per run",
                "time (ms, log scale)",
                &group(&|r| r.time_ms),
                true,
            ),
        ),
        (
            "steps.svg",
            box_plot_svg(
                "Steps per verified plan",
                "steps",
                &group(&|r| r.steps.filter(|_| r.solved).map(|s| s as f64)),
                false,
            ),
        ),
    ];
    for (name, svg) in plots {
        let path = dir.join(name);
        let svg = svg.map_err(|e| ExportError::Io {
            path: path.clone(),
            source: std::io::Error::other(e),
        })?;
        write_text(&path, &svg)?;
    }
    Ok(())
}

/// `items` as CSV with a header row (also when there are none).
pub fn write_rows<T: Serialize + Default + Clone>(
    out: &mut dyn std::io::Write,
    items: &[T],
) -> Result<(), csv::Error> {
    crate::export::write_rows(out, items.iter().cloned())
}
