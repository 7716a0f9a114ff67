//! Reading problem and schedule files (TOML), with errors that name the file and the field.

mod plan_dir;
mod positions;
mod problem_file;
mod problem_limits;
mod problem_schema;
mod problem_writer;
pub mod ranges;
mod schedule_file;

pub use plan_dir::{load_plan_dir, load_tracking, PlanFile, Sighting, MAX_TRACKING_ROWS};
pub use positions::load_positions;
pub use problem_file::{
    load_problem, parse_problem, problem_name_problem, RESERVED_NAMES, UNBOUNDED_MM,
};
pub use problem_writer::to_toml;
pub use schedule_file::{load_schedule, parse_schedule, ScheduleFile};

use crate::geometry::Point;
use crate::robot::{Design, Footprint, Robot, DEFAULT_WIDTH_MM};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use thiserror::Error;

pub use ranges::{MAX_ROBOTS, MAX_STEPS};

/// The file format version this build reads.
pub const FORMAT_VERSION: u32 = 1;

/// One thing wrong with one field.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldIssue {
    /// Dotted path of the field, e.g. `swarm.robot[2].start_mm`.
    pub field: String,
    pub reason: String,
}

impl fmt::Display for FieldIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", clipped(&self.field), clipped(&self.reason))
    }
}

/// Most characters of one value an error message quotes: a value longer than this (a quoted
/// span, or a run of characters without a space) is cut there, with its length said.
pub const MAX_QUOTED_CHARS: usize = 80;

/// `text` with every value longer than [`MAX_QUOTED_CHARS`] cut: spans quoted by backticks,
/// double quotes or single quotes (an apostrophe inside a word does not open one), and runs of
/// characters without white space.
pub fn clipped(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len().min(4 * MAX_QUOTED_CHARS));
    let cut = |out: &mut String, value: &[char]| {
        if value.len() > MAX_QUOTED_CHARS {
            out.extend(&value[..MAX_QUOTED_CHARS]);
            out.push_str(&format!("... ({} characters)", value.len()));
        } else {
            out.extend(value);
        }
    };
    let mut k = 0;
    while k < chars.len() {
        let c = chars[k];
        let opens = match c {
            '`' | '"' => true,
            '\'' => k == 0 || !chars[k - 1].is_alphanumeric(),
            _ => false,
        };
        let close = opens
            .then(|| chars[k + 1..].iter().position(|&d| d == c))
            .flatten();
        if let Some(len) = close {
            out.push(c);
            cut(&mut out, &chars[k + 1..k + 1 + len]);
            out.push(c);
            k += len + 2;
        } else if c.is_whitespace() {
            out.push(c);
            k += 1;
        } else {
            let len = chars[k..]
                .iter()
                .position(|d| d.is_whitespace())
                .unwrap_or(chars.len() - k);
            cut(&mut out, &chars[k..k + len]);
            k += len;
        }
    }
    out
}

fn list(issues: &[FieldIssue]) -> String {
    issues
        .iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}

fn at(line: &Option<(usize, usize)>) -> String {
    match line {
        Some((l, c)) => format!(":{l}:{c}"),
        None => String::new(),
    }
}

/// Why an input file was refused.
#[derive(Debug, Error)]
pub enum InputError {
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    /// The file is not valid TOML or does not have the format's shape.
    #[error("{}{}: {}{}", file.display(), at(location), field.as_deref().map(|f| format!("{}: ", clipped(f))).unwrap_or_default(), clipped(message))]
    Syntax {
        file: PathBuf,
        field: Option<String>,
        location: Option<(usize, usize)>,
        message: String,
    },
    /// The file parses but its values are wrong.
    #[error("{}: {}", file.display(), list(issues))]
    Invalid {
        file: PathBuf,
        issues: Vec<FieldIssue>,
    },
}

impl InputError {
    /// The issues of an `Invalid` error (empty for the others).
    pub fn issues(&self) -> &[FieldIssue] {
        match self {
            InputError::Invalid { issues, .. } => issues,
            _ => &[],
        }
    }

    /// The field the error names, for `Syntax` errors.
    pub fn fields(&self) -> Vec<String> {
        match self {
            InputError::Syntax { field, .. } => field.iter().cloned().collect(),
            InputError::Invalid { issues, .. } => issues.iter().map(|i| i.field.clone()).collect(),
            InputError::Io { .. } => Vec::new(),
        }
    }
}

/// Line and column (1-based) of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Deserialize `text` as `T`, naming the field and position of any failure.
fn deserialize<T: DeserializeOwned>(file: &Path, text: &str) -> Result<T, InputError> {
    let syntax = |field: Option<String>, err: toml::de::Error| InputError::Syntax {
        file: file.to_path_buf(),
        field,
        location: err.span().map(|s| line_column(text, s.start)),
        message: err.message().trim().to_string(),
    };
    // The version first, so a newer file is refused for its version, not for its new keys.
    #[derive(Deserialize)]
    struct Version {
        format: Option<toml::Value>,
    }
    let version: Version = toml::from_str(text).map_err(|e| syntax(None, e))?;
    match version.format {
        None => {
            return Err(invalid(
                file,
                "format",
                format!("is missing (this build reads format = {FORMAT_VERSION})"),
            ))
        }
        Some(toml::Value::Integer(v)) if v == i64::from(FORMAT_VERSION) => {}
        Some(v) => {
            return Err(invalid(
                file,
                "format",
                format!("version {v} is not supported (this build reads {FORMAT_VERSION})"),
            ))
        }
    }
    let de = toml::Deserializer::parse(text).map_err(|e| syntax(None, e))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let field = (path != "." && !path.is_empty()).then_some(path);
        syntax(field, e.into_inner())
    })
}

fn invalid(file: &Path, field: &str, reason: String) -> InputError {
    InputError::Invalid {
        file: file.to_path_buf(),
        issues: vec![FieldIssue {
            field: field.into(),
            reason,
        }],
    }
}

/// The rows of a CSV `file` with a header, each with its name for errors (`row K`, from 1):
/// at most `cap` rows, each deserialized as `T`.
fn csv_rows<T: serde::de::DeserializeOwned>(
    file: &Path,
    cap: usize,
) -> Result<Vec<(String, T)>, InputError> {
    let text = read(file)?;
    let mut out = Vec::new();
    for (k, row) in csv::Reader::from_reader(text.as_bytes())
        .deserialize::<T>()
        .enumerate()
    {
        let line = format!("row {}", k + 1);
        if k >= cap {
            return Err(invalid(file, &line, format!("more than {cap} rows")));
        }
        out.push((
            line.clone(),
            row.map_err(|e| invalid(file, &line, e.to_string()))?,
        ));
    }
    Ok(out)
}

/// The file's text, refusing files larger than [`ranges::MAX_FILE_BYTES`] before reading them.
fn read(file: &Path) -> Result<String, InputError> {
    use std::io::Read;
    let io = |source| InputError::Io {
        file: file.to_path_buf(),
        source,
    };
    let f = std::fs::File::open(file).map_err(io)?;
    let mut bytes = Vec::new();
    f.take(ranges::MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > ranges::MAX_FILE_BYTES {
        return Err(invalid(
            file,
            "(file)",
            format!(
                "is larger than {} MiB, the most this build reads",
                ranges::MAX_FILE_BYTES >> 20
            ),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text ({e})"),
        ))
    })
}

/// A number as a message shows it: plain when moderate, in exponent form when tiny or huge.
pub(crate) fn show(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Why `name` cannot be a name, if it cannot: blank, too long, or holding control characters.
pub(crate) fn name_problem(name: &str) -> Option<String> {
    let chars = name.chars().count();
    if name.trim().is_empty() {
        Some("must not be empty".into())
    } else if chars > ranges::MAX_NAME_CHARS {
        Some(format!(
            "is {chars} characters long; names have at most {}",
            ranges::MAX_NAME_CHARS
        ))
    } else if name.chars().any(char::is_control) {
        Some("must not contain control characters (tabs, newlines, ...)".into())
    } else {
        None
    }
}

/// Collects field issues while converting raw values.
#[derive(Debug, Default)]
pub(crate) struct Checker {
    pub issues: Vec<FieldIssue>,
}

impl Checker {
    pub fn fail(&mut self, field: impl Into<String>, reason: impl Into<String>) {
        self.issues.push(FieldIssue {
            field: field.into(),
            reason: reason.into(),
        });
    }

    /// `v` if finite.
    pub fn finite(&mut self, field: &str, v: f64) -> Option<f64> {
        if v.is_finite() {
            Some(v)
        } else {
            self.fail(field, format!("must be a finite number, got {v}"));
            None
        }
    }

    /// `v` if finite and within its plausible range.
    pub fn within(&mut self, field: &str, v: f64, range: &ranges::Plausible) -> Option<f64> {
        let v = self.finite(field, v)?;
        if range.contains(v) {
            Some(v)
        } else if range.min > 0.0 && v <= 0.0 {
            self.fail(field, format!("must be positive, got {}", show(v)));
            None
        } else if range.min == 0.0 && v < 0.0 {
            self.fail(field, format!("must not be negative, got {}", show(v)));
            None
        } else {
            self.fail(field, {
                // " mm" after each number, or nothing for a ratio.
                let unit = if range.unit.is_empty() {
                    String::new()
                } else {
                    format!(" {}", range.unit)
                };
                format!(
                    "{}{unit} is outside the plausible range of {what}, {} to {}{unit}",
                    show(v),
                    show(range.min),
                    show(range.max),
                    what = range.what
                )
            });
            None
        }
    }

    /// A point whose coordinates are finite and within [`ranges::COORDINATE_MM`].
    pub fn point(&mut self, field: &str, p: [f64; 2]) -> Option<Point> {
        match (p[0].is_finite(), p[1].is_finite()) {
            (true, true) => {
                let r = ranges::COORDINATE_MM;
                if r.contains(p[0]) && r.contains(p[1]) {
                    Some(Point::new(p[0], p[1]))
                } else {
                    self.fail(
                        field,
                        format!(
                            "[{}, {}] lies outside the plausible range of coordinates, {} to {} mm",
                            show(p[0]),
                            show(p[1]),
                            show(r.min),
                            show(r.max)
                        ),
                    );
                    None
                }
            }
            _ => {
                self.fail(
                    field,
                    format!("must be two finite numbers, got [{}, {}]", p[0], p[1]),
                );
                None
            }
        }
    }

    /// Refuse a name that is blank, too long or holds control characters.
    pub fn name(&mut self, field: &str, name: &str) -> bool {
        match name_problem(name) {
            Some(why) => {
                self.fail(field, why);
                false
            }
            None => true,
        }
    }

    pub fn finish<T>(self, file: &Path, value: Option<T>) -> Result<T, InputError> {
        match value {
            Some(v) if self.issues.is_empty() => Ok(v),
            _ => Err(InputError::Invalid {
                file: file.to_path_buf(),
                issues: self.issues,
            }),
        }
    }
}

/// A number or a list of numbers (one per pivot mode).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(
    untagged,
    expecting = "a pivot separation in mm, or a list of them (one per pivot mode)"
)]
pub(crate) enum OneOrMany {
    One(f64),
    Many(Vec<f64>),
}

impl OneOrMany {
    fn values(&self) -> Vec<f64> {
        match self {
            OneOrMany::One(v) => vec![*v],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

/// A robot as files describe it; missing values come from its design.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(crate) struct RawRobot {
    pub name: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design: Option<Design>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pivot_separation_mm: Option<OneOrMany>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tumble_length_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub width_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_mm: Option<[f64; 2]>,
}

/// The robot's physical description, shared by robots and inventory items.
pub(crate) struct RobotBody<'a> {
    pub design: Option<Design>,
    pub pivot_separation_mm: &'a OneOrMany,
    pub tumble_length_mm: Option<f64>,
    pub length_mm: Option<f64>,
    pub width_mm: Option<f64>,
}

impl RobotBody<'_> {
    /// Build the robot named `name`; issues are reported under `field`.
    pub fn build(
        &self,
        check: &mut Checker,
        field: &str,
        name: &str,
        default_design: Design,
    ) -> Option<Robot> {
        let design = self.design.unwrap_or(default_design);
        let values = self.pivot_separation_mm.values();
        if values.is_empty() {
            check.fail(
                format!("{field}.pivot_separation_mm"),
                "needs at least one pivot separation",
            );
            return None;
        }
        if values.len() > ranges::MAX_PIVOT_MODES {
            check.fail(
                format!("{field}.pivot_separation_mm"),
                format!(
                    "gives {} pivot modes; a robot has at most {}",
                    values.len(),
                    ranges::MAX_PIVOT_MODES
                ),
            );
            return None;
        }
        let mut seps = Vec::with_capacity(values.len());
        for v in values {
            seps.push(check.within(
                &format!("{field}.pivot_separation_mm"),
                v,
                &ranges::ROBOT_LENGTH_MM,
            ));
        }
        let seps: Option<Vec<f64>> = seps.into_iter().collect();
        let seps = seps?;
        let mut opt = |key: &str, v: Option<f64>, default: f64| match v {
            Some(v) => check.within(&format!("{field}.{key}"), v, &ranges::ROBOT_LENGTH_MM),
            None => Some(default),
        };
        let tumble = opt(
            "tumble_length_mm",
            self.tumble_length_mm,
            design.tumble_length(seps[0]),
        );
        let length = opt("length_mm", self.length_mm, design.body_length(seps[0]));
        let width = opt("width_mm", self.width_mm, DEFAULT_WIDTH_MM);
        Some(Robot {
            name: name.to_string(),
            pivot_separations: seps,
            tumble_length: tumble?,
            footprint: Footprint {
                length: length?,
                width: width?,
            },
        })
    }
}
