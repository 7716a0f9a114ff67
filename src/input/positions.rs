//! Measured positions (`robot,x_mm,y_mm`, one row per robot), as `magswarm replan` reads them.

use super::{csv_rows, invalid, InputError};
use crate::geometry::Point;
use std::path::Path;

#[derive(serde::Deserialize)]
struct Row {
    robot: String,
    x_mm: f64,
    y_mm: f64,
}

/// The positions in `file` of the robots `names`, in that order: every robot exactly once,
/// no other, finite coordinates (at most [`super::MAX_ROBOTS`] rows are read).
pub fn load_positions(file: &Path, names: &[String]) -> Result<Vec<Point>, InputError> {
    let mut found: Vec<Option<Point>> = vec![None; names.len()];
    for (line, row) in csv_rows::<Row>(file, super::MAX_ROBOTS)? {
        let Some(i) = names.iter().position(|n| *n == row.robot) else {
            return Err(invalid(
                file,
                &format!("{line}: robot"),
                format!(
                    "'{}' is not a robot of the plan ({})",
                    row.robot,
                    names.join(", ")
                ),
            ));
        };
        if !(row.x_mm.is_finite() && row.y_mm.is_finite()) {
            return Err(invalid(
                file,
                &format!("{line}: x_mm, y_mm"),
                format!("({}, {}) is not a finite point", row.x_mm, row.y_mm),
            ));
        }
        if found[i].replace(Point::new(row.x_mm, row.y_mm)).is_some() {
            return Err(invalid(
                file,
                &format!("{line}: robot"),
                format!("'{}' is measured twice", row.robot),
            ));
        }
    }
    found
        .into_iter()
        .zip(names)
        .map(|(p, n)| p.ok_or_else(|| invalid(file, "robot", format!("'{n}' is not measured"))))
        .collect()
}
