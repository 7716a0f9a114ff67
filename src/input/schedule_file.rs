//! The schedule file format read by `magswarm simulate` (see problems/README.md).

use super::ranges::{self, MAX_ROBOTS, MAX_ROBOT_STEPS, MAX_STEPS};
use super::{deserialize, read, Checker, InputError, RawRobot, RobotBody};
use crate::geometry::Point;
use crate::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use crate::robot::{Design, Robot};
use crate::sim::SwarmState;
use serde::Deserialize;
use std::collections::HashSet;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
struct RawSchedule {
    #[serde(rename = "format")]
    _format: u32,
    #[serde(default)]
    heading_deg: f64,
    step_rate_hz: Option<f64>,
    design: Option<Design>,
    robot: Vec<RawRobot>,
    #[serde(default)]
    step: Vec<RawStep>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
struct RawStep {
    pivot: Option<PivotEnd>,
    walk: Option<PivotEnd>,
    sweep_deg: Option<f64>,
    steps: Option<usize>,
    mode: Option<usize>,
    tumble: Option<i64>,
    turn_deg: Option<f64>,
    duration_s: Option<f64>,
}

/// A schedule file: robots, their starts, and the schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleFile {
    pub robots: Vec<Robot>,
    pub start: SwarmState,
    pub schedule: Schedule,
}

/// Read and validate the schedule file at `path`.
pub fn load_schedule(path: &Path) -> Result<ScheduleFile, InputError> {
    let text = read(path)?;
    parse_schedule(path, &text)
}

/// Validate schedule text; `file` names it in errors.
pub fn parse_schedule(file: &Path, text: &str) -> Result<ScheduleFile, InputError> {
    let raw: RawSchedule = deserialize(file, text)?;
    let mut check = Checker::default();
    let out = convert(&mut check, raw);
    check.finish(file, out)
}

fn convert(check: &mut Checker, raw: RawSchedule) -> Option<ScheduleFile> {
    let heading_deg = check.within("heading_deg", raw.heading_deg, &ranges::ANGLE_DEG);
    let rate = match raw.step_rate_hz {
        Some(r) => check.within("step_rate_hz", r, &ranges::STEP_RATE_HZ),
        None => Some(2.0),
    };
    let design = raw.design.unwrap_or(Design::Secondary);
    if raw.robot.is_empty() {
        check.fail("robot", "has no robots: give [[robot]] entries");
    }
    if raw.robot.len() > MAX_ROBOTS {
        check.fail(
            "robot",
            format!(
                "{} robots; a schedule file has at most {MAX_ROBOTS}",
                raw.robot.len()
            ),
        );
        return None;
    }
    let mut names = HashSet::new();
    let mut robots = Vec::new();
    let mut positions = Vec::new();
    for (i, r) in raw.robot.iter().enumerate() {
        let field = format!("robot[{i}]");
        if check.name(&format!("{field}.name"), &r.name) && !names.insert(r.name.clone()) {
            check.fail(
                format!("{field}.name"),
                format!("duplicate robot name '{}'", r.name),
            );
        }
        let Some(seps) = &r.pivot_separation_mm else {
            check.fail(
                format!("{field}.pivot_separation_mm"),
                "is required in a schedule file",
            );
            continue;
        };
        let body = RobotBody {
            design: r.design,
            pivot_separation_mm: seps,
            tumble_length_mm: r.tumble_length_mm,
            length_mm: r.length_mm,
            width_mm: r.width_mm,
        };
        let robot = body.build(check, &field, &r.name, design);
        let start = match r.start_mm {
            Some(p) => check.point(&format!("{field}.start_mm"), p),
            None => {
                check.fail(
                    format!("{field}.start_mm"),
                    "is required in a schedule file",
                );
                None
            }
        };
        if let (Some(robot), Some(start)) = (robot, start) {
            robots.push(robot);
            positions.push(start);
        }
    }
    let modes = robots
        .iter()
        .map(|r| r.pivot_separations.len())
        .min()
        .unwrap_or(1);
    let default_duration = 1.0 / rate.unwrap_or(2.0);
    // Expanded primitives: no more than MAX_STEPS, nor MAX_ROBOT_STEPS robot-steps.
    let cap = MAX_STEPS.min(MAX_ROBOT_STEPS / raw.robot.len().max(1));
    let mut expanded = 0usize;
    for (i, s) in raw.step.iter().enumerate() {
        let count = if s.walk.is_some() {
            s.steps.unwrap_or(0)
        } else {
            1
        };
        expanded = expanded.saturating_add(count);
        if expanded > cap {
            let why = if cap < MAX_STEPS {
                format!(
                    "the schedule expands to more than {cap} primitives, the most for {} robots ({MAX_ROBOT_STEPS} robot-steps)",
                    raw.robot.len()
                )
            } else {
                format!("the schedule expands to more than {MAX_STEPS} primitives")
            };
            check.fail(format!("step[{i}]"), why);
            return None;
        }
    }
    let mut schedule = Schedule::new();
    for (i, s) in raw.step.iter().enumerate() {
        step(
            check,
            &format!("step[{i}]"),
            s,
            modes,
            default_duration,
            &mut schedule,
        );
    }
    Some(ScheduleFile {
        robots,
        start: SwarmState {
            positions: positions.into_iter().collect::<Vec<Point>>(),
            heading_deg: heading_deg?,
        },
        schedule,
    })
}

fn step(
    check: &mut Checker,
    field: &str,
    s: &RawStep,
    modes: usize,
    default_duration: f64,
    out: &mut Schedule,
) {
    let kinds = [
        s.pivot.is_some(),
        s.walk.is_some(),
        s.tumble.is_some(),
        s.turn_deg.is_some(),
    ];
    if kinds.iter().filter(|&&k| k).count() != 1 {
        check.fail(field, "give exactly one of pivot, walk, tumble or turn_deg");
        return;
    }
    let duration = match s.duration_s {
        Some(d) => check.within(&format!("{field}.duration_s"), d, &ranges::STEP_DURATION_S),
        None => Some(default_duration),
    };
    let mode = s.mode.unwrap_or(0);
    if mode >= modes {
        check.fail(
            format!("{field}.mode"),
            format!("pivot mode {mode} does not exist (robots have {modes})"),
        );
    }
    let unused = |check: &mut Checker, key: &str, present: bool| {
        if present {
            check.fail(
                format!("{field}.{key}"),
                "does not apply to this kind of step",
            );
        }
    };
    if let Some(end) = s.pivot.or(s.walk) {
        let sweep = match s.sweep_deg {
            Some(v) => check.within(&format!("{field}.sweep_deg"), v, &ranges::SWEEP_DEG),
            None => {
                check.fail(
                    format!("{field}.sweep_deg"),
                    "is required for a pivot step or walk",
                );
                None
            }
        };
        let count = if s.walk.is_some() {
            match s.steps {
                Some(0) | None => {
                    check.fail(format!("{field}.steps"), "a walk needs steps >= 1");
                    None
                }
                Some(n) if n > MAX_STEPS => {
                    check.fail(
                        format!("{field}.steps"),
                        format!("{n} steps is more than a schedule may hold ({MAX_STEPS})"),
                    );
                    None
                }
                Some(n) => Some(n),
            }
        } else {
            unused(check, "steps", s.steps.is_some());
            Some(1)
        };
        if let (Some(sweep), Some(count), Some(d)) = (sweep, count, duration) {
            let mut angle = sweep;
            let mut e = end;
            for _ in 0..count {
                out.push(
                    Primitive::Pivot {
                        end: e,
                        sweep_deg: angle,
                        mode,
                    },
                    d,
                );
                e = e.other();
                angle = -angle;
            }
        }
        return;
    }
    unused(check, "sweep_deg", s.sweep_deg.is_some());
    unused(check, "steps", s.steps.is_some());
    unused(check, "mode", s.mode.is_some());
    if let Some(sign) = s.tumble {
        match (TumbleSense::from_sign(sign), duration) {
            (Some(sense), Some(d)) => out.push(Primitive::Tumble { sense }, d),
            (None, _) => check.fail(
                format!("{field}.tumble"),
                format!("must be +1 or -1, got {sign}"),
            ),
            _ => {}
        }
    } else if let Some(angle) = s.turn_deg {
        let angle = check.within(&format!("{field}.turn_deg"), angle, &ranges::ANGLE_DEG);
        if let (Some(a), Some(d)) = (angle, duration) {
            out.push(Primitive::Turn { angle_deg: a }, d);
        }
    }
}
