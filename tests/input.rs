//! Input files: every kind of bad input is refused with a message that names the file, the field
//! and the reason; no input makes the loader panic; good files (the problem library, the
//! examples in problems/README.md, and the inline files below) are accepted.

use magswarm::input::{load_problem, load_schedule, parse_problem, parse_schedule, InputError};
use magswarm::problem::{Shape, StartRegion, Targets};
use magswarm::{PivotEnd, Primitive, TumbleSense};
use std::collections::BTreeSet;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

const TOL: f64 = 1e-9;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= TOL * (1.0 + a.abs().max(b.abs()))
}

macro_rules! assert_close {
    ($a:expr, $b:expr) => {{
        let (a, b): (f64, f64) = ($a, $b);
        assert!(
            close(a, b),
            "{} = {a} differs from {} = {b}",
            stringify!($a),
            stringify!($b)
        );
    }};
}

/// Whether the file is refused while deserializing (a TOML or shape error, which must carry a
/// line and column) or while validating values.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Syntax,
    Invalid,
}

/// One bad input file and what its error must say.
struct Bad {
    file: &'static str,
    /// The field path the error names (for a syntax error outside any field, a word of the
    /// message that names the field, e.g. the missing key).
    field: &'static str,
    /// A word of the reason.
    reason: &'static str,
    kind: Kind,
    /// For syntax errors: text on the line the error must point at.
    line_of: Option<&'static str>,
}

const fn bad(file: &'static str, field: &'static str, reason: &'static str) -> Bad {
    Bad {
        file,
        field,
        reason,
        kind: Kind::Invalid,
        line_of: None,
    }
}

const fn syntax(
    file: &'static str,
    field: &'static str,
    reason: &'static str,
    line_of: Option<&'static str>,
) -> Bad {
    Bad {
        file,
        field,
        reason,
        kind: Kind::Syntax,
        line_of,
    }
}

/// Every file in tests/bad_problems, with the field and reason its error must name.
const BAD: &[Bad] = &[
    // Syntax and shape.
    syntax(
        "unknown_key.toml",
        "swarm.robot[0].colour",
        "unknown field",
        Some("colour ="),
    ),
    syntax(
        "wrong_type.toml",
        "swarm.heading_deg",
        "invalid type",
        Some("heading_deg ="),
    ),
    syntax(
        "malformed_toml.toml",
        "",
        "unclosed table",
        Some("[swarm\n"),
    ),
    syntax("missing_targets.toml", "targets", "missing field", None),
    syntax(
        "unknown_pattern_shape.toml",
        "targets.pattern.shape",
        "unknown variant",
        Some("octagon"),
    ),
    // Numbers.
    bad("nan_number.toml", "targets.points_mm[1]", "finite"),
    bad("infinite_number.toml", "limits.step_rate_hz", "finite"),
    bad(
        "negative_length.toml",
        "swarm.robot[1].pivot_separation_mm",
        "positive",
    ),
    bad("zero_length.toml", "workspace.height_mm", "positive"),
    bad("unsupported_format_version.toml", "format", "not supported"),
    // Robots.
    bad(
        "duplicate_robot_names.toml",
        "swarm.robot[1].name",
        "duplicate",
    ),
    bad(
        "more_robots_than_inventory.toml",
        "swarm.inventory",
        "holds only 2",
    ),
    bad(
        "inventory_count_zero.toml",
        "swarm.inventory[0].count",
        "at least 1",
    ),
    bad(
        "missing_start_region.toml",
        "start_region",
        "start region is needed",
    ),
    // Targets.
    bad("empty_pattern.toml", "targets.points_mm", "empty"),
    bad("duplicate_targets.toml", "targets.points_mm[1]", "repeats"),
    bad(
        "pattern_robot_count_mismatch.toml",
        "targets.pattern.shape",
        "4 targets for 3 robots",
    ),
    bad(
        "pattern_radius_min_above_max.toml",
        "targets.pattern.radius_mm",
        "larger than max",
    ),
    // Places and obstacles.
    bad(
        "start_outside_workspace.toml",
        "swarm.robot[0].start_mm",
        "outside",
    ),
    bad(
        "target_outside_workspace.toml",
        "targets.points_mm[1]",
        "outside",
    ),
    bad(
        "start_inside_obstacle.toml",
        "swarm.robot[1].start_mm",
        "inside obstacle 'block'",
    ),
    bad(
        "target_inside_obstacle.toml",
        "targets.points_mm[0]",
        "inside obstacle 'block'",
    ),
    bad(
        "self_intersecting_obstacle.toml",
        "obstacle[0].vertices_mm",
        "intersects itself",
    ),
    bad(
        "obstacle_two_vertices.toml",
        "obstacle[0].vertices_mm",
        "at least 3 vertices",
    ),
    bad(
        "start_region_inverted.toml",
        "start_region",
        "below and left",
    ),
    // Limits and coils.
    bad("sweep_min_above_max.toml", "limits.sweep_min_deg", "larger"),
    bad("sweep_max_180.toml", "limits.sweep_max_deg", "below 180"),
    bad(
        "lift_elevation_90.toml",
        "limits.lift_elevation_deg",
        "below 90",
    ),
    bad(
        "negative_obstacle_clearance.toml",
        "limits.obstacle_clearance_mm",
        "must not be negative",
    ),
    bad(
        "slip_spread_too_large.toml",
        "slip.sigma_sweep",
        "50 is outside the plausible range of a relative spread, 0 to 10",
    ),
    bad("unknown_coil_preset.toml", "coils.preset", "unknown preset"),
    bad("coil_turns_zero.toml", "coils.z.turns", "positive"),
    // Schedule files.
    bad("tumble_two.schedule.toml", "step[1].tumble", "+1 or -1"),
    bad("pivot_and_tumble.schedule.toml", "step[1]", "exactly one"),
    bad(
        "walk_zero_steps.schedule.toml",
        "step[0].steps",
        "steps >= 1",
    ),
    bad(
        "pivot_missing_sweep.schedule.toml",
        "step[0].sweep_deg",
        "required",
    ),
    bad(
        "robot_missing_start.schedule.toml",
        "robot[1].start_mm",
        "required",
    ),
    bad(
        "pivot_mode_out_of_range.schedule.toml",
        "step[0].mode",
        "does not exist",
    ),
    bad(
        "sweep_on_tumble.schedule.toml",
        "step[1].sweep_deg",
        "does not apply",
    ),
    syntax(
        "unknown_pivot_end.schedule.toml",
        "step[0].walk",
        "unknown variant",
        Some("south"),
    ),
];

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn bad_dir() -> PathBuf {
    manifest_dir().join("tests").join("bad_problems")
}

fn is_schedule(path: &Path) -> bool {
    path.to_string_lossy().ends_with(".schedule.toml")
}

/// Load `path` as a schedule or a problem (by its name), catching any panic.
fn load(path: &Path) -> Result<Result<(), InputError>, String> {
    catch_unwind(|| {
        if is_schedule(path) {
            load_schedule(path).map(|_| ())
        } else {
            load_problem(path).map(|_| ())
        }
    })
    .map_err(panic_message)
}

/// Parse `text` as a schedule or a problem named `name`, catching any panic.
fn parse(name: &str, text: &str) -> Result<Result<(), InputError>, String> {
    let path = Path::new(name);
    catch_unwind(AssertUnwindSafe(|| {
        if is_schedule(path) {
            parse_schedule(path, text).map(|_| ())
        } else {
            parse_problem(path, text).map(|_| ())
        }
    }))
    .map_err(panic_message)
}

fn panic_message(payload: Box<dyn std::any::Any + Send>) -> String {
    payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "panic".into())
}

/// All `*.toml` files under `dir`, recursively, sorted.
fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for entry in entries {
        let path = entry.expect("readable folder entry").path();
        if path.is_dir() {
            out.extend(toml_files(&path));
        } else if path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
    out.sort();
    out
}

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle:?} not in the file"));
    text[..at].matches('\n').count() + 1
}

fn check_bad(case: &Bad) -> Result<(), String> {
    let path = bad_dir().join(case.file);
    let err = match load(&path) {
        Err(panic) => return Err(format!("the loader panicked: {panic}")),
        Ok(Ok(())) => return Err("was accepted".into()),
        Ok(Err(e)) => e,
    };
    let msg = err.to_string();
    let fail = |what: String| Err(format!("{what}\n    message: {msg}"));
    if !msg.contains(case.file) {
        return fail("the message does not name the file".into());
    }
    if !msg.contains(case.field) {
        return fail(format!("the message does not name {}", case.field));
    }
    if !msg.contains(case.reason) {
        return fail(format!("the message does not say {:?}", case.reason));
    }
    match (&err, case.kind) {
        (
            InputError::Syntax {
                field,
                location,
                message,
                ..
            },
            Kind::Syntax,
        ) => {
            let Some((line, column)) = *location else {
                return fail("a syntax error without line:column".into());
            };
            if !msg.contains(&format!("{}:{line}:{column}:", case.file)) {
                return fail(format!("the message does not show :{line}:{column}:"));
            }
            if let Some(needle) = case.line_of {
                let text = std::fs::read_to_string(&path).expect("readable file");
                let want = line_of(&text, needle);
                if line != want {
                    return fail(format!("points at line {line}, expected line {want}"));
                }
            }
            match field {
                Some(f) if f != case.field => {
                    return fail(format!("names field {f}, expected {}", case.field));
                }
                None if case.field.contains('.') || case.field.contains('[') => {
                    return fail(format!("names no field, expected {}", case.field));
                }
                _ => {}
            }
            if !message.contains(case.reason) {
                return fail(format!("the reason does not say {:?}", case.reason));
            }
        }
        (InputError::Invalid { issues, .. }, Kind::Invalid) => {
            let hit = issues
                .iter()
                .any(|i| i.field == case.field && i.reason.contains(case.reason));
            if !hit {
                return fail(format!(
                    "no issue for field {} saying {:?}",
                    case.field, case.reason
                ));
            }
        }
        (other, kind) => {
            return fail(format!("expected a {kind:?} error, got {other:?}"));
        }
    }
    Ok(())
}

#[test]
fn bad_files_are_refused_naming_file_field_and_reason() {
    let failures: Vec<String> = BAD
        .iter()
        .filter_map(|case| check_bad(case).err().map(|e| format!("{}: {e}", case.file)))
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} bad files misbehave:\n{}",
        failures.len(),
        BAD.len(),
        failures.join("\n")
    );
}

#[test]
fn every_bad_file_is_in_the_table() {
    let on_disk: BTreeSet<String> = std::fs::read_dir(bad_dir())
        .expect("tests/bad_problems exists")
        .map(|e| {
            e.expect("readable entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let in_table: BTreeSet<String> = BAD.iter().map(|b| b.file.to_string()).collect();
    assert_eq!(in_table.len(), BAD.len(), "a file is listed twice");
    let untested: Vec<_> = on_disk.difference(&in_table).collect();
    let missing: Vec<_> = in_table.difference(&on_disk).collect();
    assert!(
        untested.is_empty(),
        "files in tests/bad_problems not in the table: {untested:?}"
    );
    assert!(
        missing.is_empty(),
        "table entries with no file in tests/bad_problems: {missing:?}"
    );
}

#[test]
fn unreadable_file_is_refused_naming_it() {
    let path = bad_dir().join("no_such_file.toml");
    let err = load_problem(&path).expect_err("a missing file is refused");
    assert!(matches!(err, InputError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("no_such_file.toml"), "{err}");
    let err = load_schedule(&path).expect_err("a missing file is refused");
    assert!(err.to_string().contains("no_such_file.toml"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// Valid inline inputs.

/// A problem using every table: a pentagon with free pose, robots from an inventory (one with a
/// given separation), a start rectangle, an obstacle, limits and coils.
const VALID_PROBLEM: &str = r#"
format = 1
description = "inline test problem"
planner = "leader-follower"

[workspace]
width_mm = 120
height_mm = 100

[swarm]
design = "secondary"
heading_deg = 15

[[swarm.robot]]
name = "lead"
pivot_separation_mm = 5
start_mm = [-30, -30]

[[swarm.robot]]
name = "p"
design = "primary"
pivot_separation_mm = [7, 4]
start_mm = [-20, -30]

[[swarm.robot]]
name = "f1"

[[swarm.robot]]
name = "f2"

[[swarm.robot]]
name = "f3"

[[swarm.inventory]]
pivot_separation_mm = 3
count = 2

[[swarm.inventory]]
pivot_separation_mm = 9
count = 2
design = "primary"
width_mm = 2.5

[start_region]
min_mm = [-50, -45]
max_mm = [-10, -35]

[targets.pattern]
shape = "pentagon"
radius_mm = { min = 10, max = 18.5 }
centre_mm = { min = [-10, 0], max = [20, 25] }
rotation_deg = { min = -36, max = 36 }

[final_place]
centre_mm = [30, 30]

[[obstacle]]
name = "wedge"
vertices_mm = [[40, -40], [55, -40], [45, -20]]

[[obstacle]]
vertices_mm = [[-55, 30], [-40, 30], [-40, 45], [-55, 45]]

[limits]
sweep_min_deg = 4
sweep_max_deg = 40
turn_in_place = false
step_rate_hz = 1.5
field_mT = 8
lift_elevation_deg = 25
min_distance_mm = 4.5

[coils]
preset = "paper"
current_limit_A = 6

[coils.x]
turns = 500

[coils.z]
radius_mm = 100
separation_mm = 100
"#;

#[test]
fn valid_inline_problem_is_accepted_with_its_values() {
    let p = parse_problem(Path::new("some/dir/inline.toml"), VALID_PROBLEM)
        .unwrap_or_else(|e| panic!("refused: {e}"));
    assert_eq!(p.name, "inline", "the name defaults to the file stem");
    assert_eq!(p.description, "inline test problem");
    assert_eq!(p.planner.as_deref(), Some("leader-follower"));
    assert_close!(p.workspace.width, 120.0);
    assert_close!(p.workspace.height, 100.0);
    assert_close!(p.heading_deg, 15.0);

    // Robots: two given, three from the inventory; designs give the defaults.
    let names: Vec<_> = p.slots.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["lead", "p", "f1", "f2", "f3"]);
    let lead = p.slots[0].robot.as_ref().expect("lead has a separation");
    assert_eq!(lead.pivot_separations.len(), 1);
    assert_close!(lead.pivot_separations[0], 5.0);
    assert_close!(lead.tumble_length, 10.0);
    assert_close!(lead.footprint.length, 10.0);
    assert_close!(lead.footprint.width, 3.0);
    let primary = p.slots[1].robot.as_ref().expect("p has separations");
    assert_eq!(primary.pivot_separations.len(), 2);
    assert_close!(primary.pivot_separations[0], 7.0);
    assert_close!(primary.pivot_separations[1], 4.0);
    assert_close!(primary.tumble_length, 7.0);
    assert_close!(primary.footprint.length, 7.0);
    let start = p.slots[1].start.expect("p has a start");
    assert_close!(start.x, -20.0);
    assert_close!(start.y, -30.0);
    for slot in &p.slots[2..] {
        assert!(slot.robot.is_none() && slot.start.is_none(), "{slot:?}");
    }
    assert!(p.given_robots().is_none() && p.given_starts().is_none());
    assert_eq!(p.inventory.len(), 2);
    let (s3, s9) = (&p.inventory[0], &p.inventory[1]);
    assert_eq!((s3.count, s9.count), (2, 2));
    assert_eq!(s3.prototype.name, "s3");
    assert_close!(s3.prototype.tumble_length, 10.0);
    assert_close!(s3.prototype.footprint.width, 3.0);
    assert_eq!(s9.prototype.name, "s9");
    assert_close!(s9.prototype.tumble_length, 9.0);
    assert_close!(s9.prototype.footprint.length, 9.0);
    assert_close!(s9.prototype.footprint.width, 2.5);

    match p.start_region {
        Some(StartRegion::Rectangle { min, max }) => {
            assert_close!(min.x, -50.0);
            assert_close!(min.y, -45.0);
            assert_close!(max.x, -10.0);
            assert_close!(max.y, -35.0);
        }
        other => panic!("expected a rectangle, got {other:?}"),
    }

    // A pentagon with a free pose.
    let Targets::Pattern(pat) = &p.targets else {
        panic!("expected a pattern, got {:?}", p.targets);
    };
    assert_eq!(pat.shape, Shape::Pentagon);
    assert_eq!(p.targets.len(), 5);
    assert!(!pat.radius.is_fixed() && !pat.centre.is_fixed() && !pat.rotation_deg.is_fixed());
    assert_close!(pat.radius.min, 10.0);
    assert_close!(pat.radius.max, 18.5);
    assert_close!(pat.centre.x.min, -10.0);
    assert_close!(pat.centre.x.max, 20.0);
    assert_close!(pat.centre.y.min, 0.0);
    assert_close!(pat.centre.y.max, 25.0);
    assert_close!(pat.rotation_deg.min, -36.0);
    assert_close!(pat.rotation_deg.max, 36.0);
    let fp = p.final_place.expect("final place");
    assert_close!(fp.x, 30.0);
    assert_close!(fp.y, 30.0);

    assert_eq!(p.obstacles.len(), 2);
    assert_eq!(p.obstacles[0].name, "wedge");
    assert_eq!(p.obstacles[1].name, "obstacle 1", "default obstacle name");
    assert_close!(p.obstacles[0].polygon.signed_area().abs(), 150.0);

    let l = &p.limits;
    assert_close!(l.sweep_min_deg, 4.0);
    assert_close!(l.sweep_max_deg, 40.0);
    assert!(!l.turn_in_place);
    assert_close!(l.step_rate_hz, 1.5);
    assert_close!(l.field_mt, 8.0);
    assert_close!(l.lift_elevation_deg, 25.0);
    assert_close!(l.min_distance_mm, 4.5);

    // Coils: x keeps the paper's geometry with the given turns; y is the paper's axis with
    // turns for 10 mT at 6 A; z has its own geometry and turns for 10 mT at 6 A.
    let c = &p.coils;
    assert_close!(c.current_limit_a, 6.0);
    let [x, y, z] = c.axes;
    assert_close!(x.radius_mm, 195.0);
    assert_close!(x.separation_mm, 240.0);
    assert_close!(x.turns, 500.0);
    assert_close!(y.radius_mm, 152.5);
    assert_close!(y.separation_mm, 190.0);
    assert_close!(z.radius_mm, 100.0);
    assert_close!(z.separation_mm, 100.0);
    for axis in [y, z] {
        assert_close!(axis.turns, axis.turns.round());
        let per_turn = axis.field_constant_mt_per_a() / axis.turns;
        let at_limit = axis.field_constant_mt_per_a() * c.current_limit_a;
        assert!(at_limit >= 10.0 - 1e-9, "{axis:?} gives {at_limit} mT");
        assert!(
            at_limit - per_turn * c.current_limit_a < 10.0,
            "{axis:?} has more turns than needed"
        );
    }
}

#[test]
fn minimal_problem_gets_the_documented_defaults() {
    let text = r#"
format = 1
[swarm]
[[swarm.robot]]
name = "a"
pivot_separation_mm = 3
start_mm = [0, 0]
[targets]
points_mm = [[0, 20]]
"#;
    let p = parse_problem(Path::new("minimal.toml"), text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(p.name, "minimal");
    assert!(p.description.is_empty() && p.planner.is_none());
    assert_close!(p.workspace.width, 120.0);
    assert_close!(p.workspace.height, 120.0);
    assert_close!(p.heading_deg, 0.0);
    let robot = p.slots[0].robot.as_ref().expect("given robot");
    assert_close!(robot.tumble_length, 10.0);
    assert_close!(robot.footprint.length, 10.0);
    assert_close!(robot.footprint.width, 3.0);
    assert!(p.start_region.is_none() && p.final_place.is_none() && p.obstacles.is_empty());
    let l = &p.limits;
    assert_close!(l.sweep_min_deg, 5.0);
    assert_close!(l.sweep_max_deg, 45.0);
    assert!(l.turn_in_place);
    assert_close!(l.step_rate_hz, 2.0);
    assert_close!(l.field_mt, 10.0);
    assert_close!(l.lift_elevation_deg, 30.0);
    assert_close!(l.min_distance_mm, 0.0);
    assert_close!(p.coils.current_limit_a, 8.0);
    let turns: Vec<f64> = p.coils.axes.iter().map(|a| a.turns).collect();
    for (got, want) in turns.iter().zip([315.0, 249.0, 155.0]) {
        assert_close!(*got, want);
    }
}

#[test]
fn fixed_pattern_vertices_follow_the_documented_placement() {
    // A fixed triangle just fits: vertex 0 straight above the centre.
    let text = r#"
format = 1
[swarm]
count = 3
[[swarm.inventory]]
pivot_separation_mm = 3
count = 3
[start_region]
from_mm = [-40, -40]
to_mm = [40, -40]
[targets.pattern]
shape = "triangle"
radius_mm = 10
centre_mm = [0, 49]
"#;
    let p = parse_problem(Path::new("fits.toml"), text).unwrap_or_else(|e| panic!("{e}"));
    let Targets::Pattern(pat) = p.targets else {
        panic!("pattern expected");
    };
    let c = magswarm::Point::new(pat.centre.x.min, pat.centre.y.min);
    let v = pat.shape.vertices(c, pat.radius.min, pat.rotation_deg.min);
    let expected = [
        (0.0, 59.0),
        (-8.660254037844386, 44.0),
        (8.660254037844386, 44.0),
    ];
    for (p, (x, y)) in v.iter().zip(expected) {
        assert_close!(p.x, x);
        assert_close!(p.y, y);
    }
    // Moved up by 2 mm, vertex 0 leaves the workspace.
    let err = parse_problem(
        Path::new("too_high.toml"),
        &text.replace("[0, 49]", "[0, 51]"),
    )
    .expect_err("vertex 0 at y = 61 is outside");
    let msg = err.to_string();
    assert!(
        msg.contains("too_high.toml") && msg.contains("vertex 0") && msg.contains("outside"),
        "{msg}"
    );
}

const VALID_SCHEDULE: &str = r#"
format = 1
heading_deg = 0
step_rate_hz = 4
design = "secondary"

[[robot]]
name = "a"
pivot_separation_mm = 3
start_mm = [0, 0]

[[robot]]
name = "b"
design = "primary"
pivot_separation_mm = 9
start_mm = [20, 0]

[[step]]
walk = "S"
sweep_deg = 24
steps = 4

[[step]]
tumble = -1
duration_s = 1

[[step]]
pivot = "N"
sweep_deg = -20

[[step]]
turn_deg = 90
duration_s = 0.75
"#;

#[test]
fn valid_inline_schedule_is_accepted_with_its_values() {
    let s = parse_schedule(Path::new("inline.schedule.toml"), VALID_SCHEDULE)
        .unwrap_or_else(|e| panic!("refused: {e}"));
    assert_eq!(s.robots.len(), 2);
    assert_close!(s.robots[0].tumble_length, 10.0);
    assert_close!(s.robots[1].tumble_length, 9.0);
    assert_close!(s.start.heading_deg, 0.0);
    assert_close!(s.start.positions[1].x, 20.0);
    let steps = &s.schedule.steps;
    assert_eq!(steps.len(), 4 + 1 + 1 + 1);
    // The walk alternates ends and sweep signs.
    for (k, step) in steps[..4].iter().enumerate() {
        let Primitive::Pivot {
            end,
            sweep_deg,
            mode,
        } = step.primitive
        else {
            panic!("step {k} is {:?}", step.primitive);
        };
        let (want_end, want_sweep) = if k % 2 == 0 {
            (PivotEnd::S, 24.0)
        } else {
            (PivotEnd::N, -24.0)
        };
        assert_eq!((end, mode), (want_end, 0));
        assert_close!(sweep_deg, want_sweep);
        assert_close!(step.duration_s, 0.25);
    }
    assert!(matches!(
        steps[4].primitive,
        Primitive::Tumble {
            sense: TumbleSense::Backward
        }
    ));
    assert!(matches!(
        steps[5].primitive,
        Primitive::Pivot {
            end: PivotEnd::N,
            ..
        }
    ));
    match steps[6].primitive {
        Primitive::Turn { angle_deg } => assert_close!(angle_deg, 90.0),
        other => panic!("expected a turn, got {other:?}"),
    }
    assert_close!(s.schedule.duration_s(), 4.0 * 0.25 + 1.0 + 0.25 + 0.75);
}

// ---------------------------------------------------------------------------------------------
// Good files on disk.

#[test]
fn problem_library_is_accepted() {
    let files = toml_files(&manifest_dir().join("problems"));
    let refused: Vec<String> = files
        .iter()
        .filter_map(|f| match load(f) {
            Ok(Ok(())) => None,
            Ok(Err(e)) => Some(format!("refused {e}")),
            Err(panic) => Some(format!("{}: panicked: {panic}", f.display())),
        })
        .collect();
    assert!(
        refused.is_empty(),
        "{} of {} files under problems/:\n{}",
        refused.len(),
        files.len(),
        refused.join("\n")
    );
}

/// Complete examples in problems/README.md: ```toml blocks whose first line is `# file: NAME`.
#[test]
fn readme_examples_are_accepted() {
    let readme = manifest_dir().join("problems").join("README.md");
    let text = std::fs::read_to_string(&readme).expect("problems/README.md exists");
    let mut examples = Vec::new();
    let mut rest = text.as_str();
    while let Some(start) = rest.find("```toml\n") {
        let body = &rest[start + "```toml\n".len()..];
        let end = body.find("```").expect("closed code block");
        if let Some(name) = body.lines().next().and_then(|l| l.strip_prefix("# file:")) {
            examples.push((name.trim().to_string(), body[..end].to_string()));
        }
        rest = &body[end + 3..];
    }
    assert!(
        examples.iter().any(|(n, _)| !n.ends_with(".schedule.toml"))
            && examples.iter().any(|(n, _)| n.ends_with(".schedule.toml")),
        "the README shows a complete problem and a complete schedule"
    );
    for (name, body) in &examples {
        match parse(name, body) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => panic!("README example refused: {e}"),
            Err(panic) => panic!("README example {name} panicked: {panic}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// No input panics.

/// Values that replace each number in a valid file. Huge integers are left out: they hit known
/// panics (see `known_panicking_inputs`).
const NASTY: &[&str] = &[
    "nan",
    "-nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-308",
    "\"x\"",
    "[]",
    "{}",
    "true",
    "[1, 2, 3]",
];

/// Byte ranges of the number literals in `text`.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit()
            && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_'));
        if starts {
            let mut j = i;
            while j < bytes.len() && (bytes[j].is_ascii_digit() || bytes[j] == b'.') {
                j += 1;
            }
            let begin = if i > 0 && bytes[i - 1] == b'-' {
                i - 1
            } else {
                i
            };
            spans.push((begin, j));
            i = j;
        } else {
            i += 1;
        }
    }
    spans
}

fn assert_never_panics(name: &str, text: &str) -> usize {
    let mut tried = 0;
    let mut panics = Vec::new();
    let mut try_one = |variant: String, what: String| {
        tried += 1;
        if let Err(p) = parse(name, &variant) {
            panics.push(format!("{what}: {p}"));
        }
    };
    // Every prefix (cut at a character boundary).
    for cut in (0..text.len()).filter(|&c| text.is_char_boundary(c)) {
        try_one(text[..cut].to_string(), format!("prefix of {cut} bytes"));
    }
    // Every number replaced by each nasty value.
    for (a, b) in number_spans(text) {
        for v in NASTY {
            let variant = format!("{}{v}{}", &text[..a], &text[b..]);
            try_one(variant, format!("{:?} -> {v}", &text[a..b]));
        }
    }
    // Every line removed.
    let lines: Vec<&str> = text.lines().collect();
    for k in 0..lines.len() {
        let variant: Vec<&str> = lines
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != k)
            .map(|(_, l)| *l)
            .collect();
        try_one(variant.join("\n"), format!("without line {}", k + 1));
    }
    assert!(panics.is_empty(), "{name} panicked:\n{}", panics.join("\n"));
    tried
}

#[test]
fn no_input_panics() {
    // The bad files: refused, never a panic.
    for case in BAD {
        let path = bad_dir().join(case.file);
        match load(&path) {
            Ok(Err(_)) => {}
            Ok(Ok(())) => panic!("{} was accepted", case.file),
            Err(p) => panic!("{} panicked: {p}", case.file),
        }
    }
    // Mutations of valid files: accepted or refused, never a panic.
    let mut tried = assert_never_panics("inline.toml", VALID_PROBLEM);
    tried += assert_never_panics("inline.schedule.toml", VALID_SCHEDULE);
    for case in BAD {
        let path = bad_dir().join(case.file);
        let text = std::fs::read_to_string(&path).expect("readable bad file");
        tried += assert_never_panics(case.file, &text);
    }
    assert!(tried > 1000, "only {tried} variants tried");
    // Degenerate texts.
    for text in [
        "",
        "\n",
        "format = 1",
        "format = 1\n[swarm]\n[targets]\n",
        "\u{feff}",
    ] {
        for name in ["x.toml", "x.schedule.toml"] {
            match parse(name, text) {
                Ok(Err(_)) => {}
                Ok(Ok(())) => panic!("{text:?} accepted as {name}"),
                Err(p) => panic!("{text:?} as {name} panicked: {p}"),
            }
        }
    }
}

/// Huge counts are refused, not a panic or an exhausted memory.
#[test]
fn huge_counts_are_refused() {
    let head = "format = 1\n[start_region]\nmin_mm = [-50, -50]\nmax_mm = [-10, -10]\n\
                [targets.pattern]\nshape = \"triangle\"\nradius_mm = 10\n[swarm]\n";
    let max = i64::MAX;
    let cases = [
        (
            "inventory counts overflow their sum (debug builds)",
            format!(
                "{head}count = 3\n[[swarm.inventory]]\npivot_separation_mm = 3\ncount = {max}\n\
                 [[swarm.inventory]]\npivot_separation_mm = 5\ncount = {max}\n\
                 [[swarm.inventory]]\npivot_separation_mm = 7\ncount = {max}\n"
            ),
        ),
        (
            "a huge swarm.count overflows the slot vector's capacity",
            format!(
                "{head}count = {max}\n[[swarm.inventory]]\npivot_separation_mm = 3\ncount = 3\n"
            ),
        ),
    ];
    for (what, text) in cases {
        match parse("huge.toml", &text) {
            Ok(Err(_)) => {}
            Ok(Ok(())) => panic!("{what}: accepted"),
            Err(p) => panic!("{what}: panicked: {p}"),
        }
    }
}
