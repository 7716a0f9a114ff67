//! A plan folder as `solve` writes it (`assignment.csv`, `schedule.csv`) and an experiment's
//! tracking file (`t_s,robot,x_mm,y_mm`), as `magswarm calibrate` reads them.

use super::{csv_rows as rows, invalid, InputError, MAX_ROBOTS, MAX_STEPS};
use crate::geometry::Point;
use crate::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use std::path::Path;

/// Most rows of a tracking file.
pub const MAX_TRACKING_ROWS: usize = 1_000_000;

/// What a plan folder says: robots (name, pivot separation, tumble length, start), the
/// heading at the start, and the schedule (with its steps' durations).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanFile {
    pub names: Vec<String>,
    pub separations: Vec<f64>,
    pub tumble_lengths: Vec<f64>,
    pub starts: Vec<Point>,
    pub heading_deg: f64,
    pub schedule: Schedule,
}

#[derive(serde::Deserialize)]
struct AssignmentRow {
    robot: String,
    pivot_separation_mm: f64,
    tumble_length_mm: f64,
    start_x_mm: f64,
    start_y_mm: f64,
}

#[derive(serde::Deserialize)]
struct ScheduleRow {
    primitive: String,
    pivot: Option<String>,
    angle_deg: Option<f64>,
    sense: Option<i64>,
    heading_deg: f64,
    t_start_s: f64,
    t_end_s: f64,
}

fn finite(file: &Path, field: &str, v: f64) -> Result<f64, InputError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(file, field, format!("{v} is not a finite number")))
    }
}

/// Read `dir/assignment.csv` and `dir/schedule.csv`.
pub fn load_plan_dir(dir: &Path) -> Result<PlanFile, InputError> {
    let file = dir.join("assignment.csv");
    let mut plan = PlanFile {
        names: Vec::new(),
        separations: Vec::new(),
        tumble_lengths: Vec::new(),
        starts: Vec::new(),
        heading_deg: 0.0,
        schedule: Schedule::new(),
    };
    for (line, r) in rows::<AssignmentRow>(&file, MAX_ROBOTS)? {
        if plan.names.contains(&r.robot) {
            return Err(invalid(
                &file,
                &format!("{line}: robot"),
                format!("'{}' appears twice", r.robot),
            ));
        }
        let s = finite(
            &file,
            &format!("{line}: pivot_separation_mm"),
            r.pivot_separation_mm,
        )?;
        let t = finite(
            &file,
            &format!("{line}: tumble_length_mm"),
            r.tumble_length_mm,
        )?;
        let x = finite(&file, &format!("{line}: start_x_mm"), r.start_x_mm)?;
        let y = finite(&file, &format!("{line}: start_y_mm"), r.start_y_mm)?;
        if s <= 0.0 || t <= 0.0 {
            return Err(invalid(
                &file,
                &line,
                "separations and tumble lengths must be positive".into(),
            ));
        }
        plan.names.push(r.robot);
        plan.separations.push(s);
        plan.tumble_lengths.push(t);
        plan.starts.push(Point::new(x, y));
    }
    if plan.names.is_empty() {
        return Err(invalid(&file, "(file)", "no robots".into()));
    }
    let file = dir.join("schedule.csv");
    let mut clock = 0.0;
    for (k, (line, r)) in rows::<ScheduleRow>(&file, MAX_STEPS)?
        .into_iter()
        .enumerate()
    {
        let heading = finite(&file, &format!("{line}: heading_deg"), r.heading_deg)?;
        if k == 0 {
            plan.heading_deg = heading;
        }
        let (t0, t1) = (
            finite(&file, &format!("{line}: t_start_s"), r.t_start_s)?,
            finite(&file, &format!("{line}: t_end_s"), r.t_end_s)?,
        );
        if t1 <= t0 || (t0 - clock).abs() > 1e-6 {
            return Err(invalid(
                &file,
                &format!("{line}: t_start_s, t_end_s"),
                format!("[{t0}, {t1}] does not follow the step before (which ends at {clock})"),
            ));
        }
        clock = t1;
        let angle = |what: &str| {
            r.angle_deg.filter(|a| a.is_finite()).ok_or_else(|| {
                invalid(
                    &file,
                    &format!("{line}: angle_deg"),
                    format!("a {what} needs a finite angle"),
                )
            })
        };
        let primitive = match r.primitive.as_str() {
            "pivot" => {
                let end = match r.pivot.as_deref() {
                    Some("S") => PivotEnd::S,
                    Some("N") => PivotEnd::N,
                    other => {
                        return Err(invalid(
                            &file,
                            &format!("{line}: pivot"),
                            format!("{other:?} is not S or N"),
                        ))
                    }
                };
                Primitive::pivot(end, angle("pivot step")?)
            }
            "tumble" => Primitive::Tumble {
                sense: r.sense.and_then(TumbleSense::from_sign).ok_or_else(|| {
                    invalid(
                        &file,
                        &format!("{line}: sense"),
                        "a tumble needs sense 1 or -1".into(),
                    )
                })?,
            },
            "turn" => Primitive::Turn {
                angle_deg: angle("turn")?,
            },
            other => {
                return Err(invalid(
                    &file,
                    &format!("{line}: primitive"),
                    format!("'{other}' is not pivot, tumble or turn"),
                ))
            }
        };
        plan.schedule.push(primitive, t1 - t0);
    }
    Ok(plan)
}

/// One camera sample: time since the schedule started, robot (index into the plan's names)
/// and its measured centre in the camera's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    pub t_s: f64,
    pub robot: usize,
    pub at: Point,
}

#[derive(serde::Deserialize)]
struct TrackingRow {
    t_s: f64,
    robot: String,
    x_mm: f64,
    y_mm: f64,
}

/// Read a tracking file for the robots `names`: finite values, known robots, times from 0.
pub fn load_tracking(file: &Path, names: &[String]) -> Result<Vec<Sighting>, InputError> {
    let mut out = Vec::new();
    for (line, r) in rows::<TrackingRow>(file, MAX_TRACKING_ROWS)? {
        let Some(robot) = names.iter().position(|n| *n == r.robot) else {
            return Err(invalid(
                file,
                &format!("{line}: robot"),
                format!(
                    "'{}' is not a robot of the plan ({})",
                    r.robot,
                    names.join(", ")
                ),
            ));
        };
        let t_s = finite(file, &format!("{line}: t_s"), r.t_s)?;
        if t_s < 0.0 {
            return Err(invalid(
                file,
                &format!("{line}: t_s"),
                format!("{t_s} is before the schedule starts"),
            ));
        }
        let x = finite(file, &format!("{line}: x_mm"), r.x_mm)?;
        let y = finite(file, &format!("{line}: y_mm"), r.y_mm)?;
        out.push(Sighting {
            t_s,
            robot,
            at: Point::new(x, y),
        });
    }
    Ok(out)
}
