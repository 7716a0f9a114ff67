//! The problem file format (see problems/README.md).

use super::problem_limits::{coils, limits};
use super::problem_schema::{
    RawObstacle, RawProblem, RawRange, RawRange2, RawSlip, RawStartRegion, RawSwarm, RawTargets,
};
use super::ranges::{self, MAX_ROBOTS};

use super::{deserialize, read, Checker, InputError, OneOrMany, RobotBody};
use crate::geometry::Point;
use crate::geometry::Polygon;
use crate::problem::{
    Assignment, Expectation, Interval, InventoryItem, Obstacle, Pattern, Problem, Region2,
    RobotSlot, StartRegion, Targets, Workspace,
};
use crate::robot::Design;
use crate::sim::slip::Slip;
use crate::status::Status;
use std::collections::HashSet;
use std::path::Path;

/// The half-width of the box a pattern's centre may lie in when the file gives no
/// `centre_mm` (mm): anywhere, in effect.
pub const UNBOUNDED_MM: f64 = 1e9;

/// Read and validate the problem file at `path`.
pub fn load_problem(path: &Path) -> Result<Problem, InputError> {
    let text = read(path)?;
    parse_problem(path, &text)
}

/// Validate problem text; `file` names it in errors. The problem's name defaults to the file stem.
pub fn parse_problem(file: &Path, text: &str) -> Result<Problem, InputError> {
    let raw: RawProblem = deserialize(file, text)?;
    let mut check = Checker::default();
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "problem".into());
    let problem = convert(&mut check, raw, stem);
    check.finish(file, problem)
}

fn convert(check: &mut Checker, raw: RawProblem, stem: String) -> Option<Problem> {
    let workspace = Workspace {
        width: check
            .within(
                "workspace.width_mm",
                raw.workspace.width_mm,
                &ranges::WORKSPACE_MM,
            )
            .unwrap_or(f64::NAN),
        height: check
            .within(
                "workspace.height_mm",
                raw.workspace.height_mm,
                &ranges::WORKSPACE_MM,
            )
            .unwrap_or(f64::NAN),
    };
    let (name, origin) = match raw.name {
        Some(n) => (n, "name"),
        None => (stem, "name (from the file's stem)"),
    };
    if let Some(why) = problem_name_problem(&name) {
        check.fail(origin, why);
    }
    let chars = raw.description.chars().count();
    if chars > ranges::MAX_DESCRIPTION_CHARS {
        check.fail(
            "description",
            format!(
                "is {chars} characters long; at most {} are read",
                ranges::MAX_DESCRIPTION_CHARS
            ),
        );
    }
    let obstacles = obstacles(check, &raw.obstacle, &workspace);
    let (slots, inventory) = swarm(check, &raw.swarm);
    let heading_deg = check
        .within(
            "swarm.heading_deg",
            raw.swarm.heading_deg,
            &ranges::ANGLE_DEG,
        )
        .unwrap_or(0.0);
    let limits = limits(check, &raw.limits);
    if let Some(l) = &limits {
        packing(check, &workspace, slots.len(), l.min_distance_mm);
    }
    let coils = coils(check, &raw.coils);
    let slip = slip(check, raw.slip.as_ref());
    let start_region = raw
        .start_region
        .as_ref()
        .and_then(|r| start_region(check, r));
    let targets = targets(check, &raw.targets, slots.len());
    let final_place = raw
        .final_place
        .as_ref()
        .and_then(|f| check.point("final_place.centre_mm", f.centre_mm));

    // Places: inside the workspace, outside every obstacle.
    let place = |check: &mut Checker, field: &str, what: &str, p: Point| {
        check_place(check, &workspace, &obstacles, field, what, p)
    };
    for (i, slot) in slots.iter().enumerate() {
        if let Some(p) = slot.start {
            place(check, &format!("swarm.robot[{i}].start_mm"), "", p);
        }
    }
    match &targets {
        Some(Targets::Points(points)) => {
            for (i, &p) in points.iter().enumerate() {
                place(check, &format!("targets.points_mm[{i}]"), "", p);
            }
        }
        Some(Targets::Pattern(pat)) => {
            let c = &pat.centre;
            let (hw, hh) = (workspace.width / 2.0, workspace.height / 2.0);
            if pat.centre.is_fixed() && pat.radius.is_fixed() && pat.rotation_deg.is_fixed() {
                let centre = Point::new(c.x.min, c.y.min);
                let vertices = pat
                    .shape
                    .vertices(centre, pat.radius.min, pat.rotation_deg.min);
                for (k, p) in vertices.into_iter().enumerate() {
                    place(
                        check,
                        "targets.pattern.centre_mm",
                        &format!("vertex {k} at "),
                        p,
                    );
                }
            } else if c.x.max < -hw || c.x.min > hw || c.y.max < -hh || c.y.min > hh {
                check.fail(
                    "targets.pattern.centre_mm",
                    "lies wholly outside the workspace",
                );
            }
            if 2.0 * pat.radius.min > workspace.width.min(workspace.height) {
                check.fail(
                    "targets.pattern.radius_mm",
                    format!(
                        "a pattern of radius {} mm cannot fit in the workspace",
                        pat.radius.min
                    ),
                );
            }
        }
        None => {}
    }
    if let Some(c) = final_place {
        place(check, "final_place.centre_mm", "", c);
    }
    match start_region {
        Some(StartRegion::Rectangle { min, max }) => {
            place(check, "start_region.min_mm", "", min);
            place(check, "start_region.max_mm", "", max);
        }
        Some(StartRegion::Segment { from, to }) => {
            place(check, "start_region.from_mm", "", from);
            place(check, "start_region.to_mm", "", to);
        }
        None => {}
    }
    if raw.start_region.is_none() && slots.iter().any(|s| s.start.is_none()) {
        check.fail(
            "start_region",
            "some robots have no start_mm, so a start region is needed to design their starts",
        );
    }
    let expect = expectation(check, raw.expect.as_ref());
    if let Some(planner) = &raw.planner {
        if planner.trim().is_empty() {
            check.fail("planner", "must name a planner");
        }
    }
    Some(Problem {
        name,
        description: raw.description,
        planner: raw.planner,
        workspace,
        slots,
        inventory,
        heading_deg,
        start_region,
        assignment: raw
            .targets
            .assignment
            .unwrap_or(if raw.targets.pattern.is_some() {
                Assignment::Free
            } else {
                Assignment::Fixed
            }),
        targets: targets?,
        final_place,
        obstacles,
        limits: limits?,
        coils: coils?,
        slip: slip?,
        expect,
    })
}

/// Refuses a swarm that cannot lie in the workspace with its robots `r` apart: discs of radius
/// `r / 2` about the centres are disjoint and lie in the workspace grown by `r / 2`, so at most
/// `(W H + (W + H) r + pi r^2 / 4) / (pi r^2 / 4)` robots fit.
fn packing(check: &mut Checker, workspace: &Workspace, n: usize, r: f64) {
    let (w, h) = (workspace.width, workspace.height);
    if !(r > 0.0 && w.is_finite() && h.is_finite()) {
        return;
    }
    let disc = std::f64::consts::PI * r * r / 4.0;
    let capacity = ((w * h + (w + h) * r + disc) / disc).floor();
    if n as f64 > capacity {
        check.fail(
            "swarm",
            format!(
                "{n} robots cannot lie {r} mm apart (limits.min_distance_mm) in the {w} x {h} mm workspace: at most {capacity} fit"
            ),
        );
    }
}

/// `[slip]`: the spreads of the slip model, each defaulted.
fn slip(check: &mut Checker, raw: Option<&RawSlip>) -> Option<Slip> {
    let d = Slip::default();
    let Some(raw) = raw else { return Some(d) };
    let mut get = |key: &str, v: Option<f64>, default: f64, range: &ranges::Plausible| match v {
        None => Some(default),
        Some(v) => check.within(&format!("slip.{key}"), v, range),
    };
    let sweep = get(
        "sigma_sweep",
        raw.sigma_sweep,
        d.sigma_sweep,
        &ranges::RELATIVE_SPREAD,
    );
    let pivot = get(
        "sigma_pivot_mm",
        raw.sigma_pivot_mm,
        d.sigma_pivot_mm,
        &ranges::SLIDE_MM,
    );
    let tumble = get(
        "sigma_tumble",
        raw.sigma_tumble,
        d.sigma_tumble,
        &ranges::RELATIVE_SPREAD,
    );
    Some(Slip {
        sigma_sweep: sweep?,
        sigma_pivot_mm: pivot?,
        sigma_tumble: tumble?,
    })
}

/// `[expect]`: `status` for every planner, or a planner's name for that planner.
fn expectation(
    check: &mut Checker,
    raw: Option<&std::collections::BTreeMap<String, Status>>,
) -> Expectation {
    let mut out = Expectation::default();
    for (key, &status) in raw.into_iter().flatten() {
        if key == "status" {
            out.all = Some(status);
        } else if crate::plan::PLANNERS.contains(&key.as_str()) {
            out.by_planner.push((key.clone(), status));
        } else {
            check.fail(
                format!("expect.{key}"),
                format!(
                    "is neither `status` nor a planner ({})",
                    crate::plan::PLANNERS.join(", ")
                ),
            );
        }
    }
    out
}

/// Refuse a place outside the workspace or inside an obstacle.
fn check_place(
    check: &mut Checker,
    workspace: &Workspace,
    obstacles: &[Obstacle],
    field: &str,
    what: &str,
    p: Point,
) {
    if workspace.width.is_finite() && workspace.height.is_finite() && !workspace.contains(p, 0.0) {
        check.fail(
            field,
            format!(
                "{what}({}, {}) lies outside the {} x {} mm workspace",
                p.x, p.y, workspace.width, workspace.height
            ),
        );
    }
    if let Some(o) = obstacles.iter().find(|o| o.polygon.contains(p)) {
        check.fail(
            field,
            format!("{what}({}, {}) lies inside obstacle '{}'", p.x, p.y, o.name),
        );
    }
}

fn swarm(check: &mut Checker, raw: &RawSwarm) -> (Vec<RobotSlot>, Vec<InventoryItem>) {
    let default_design = raw.design.unwrap_or(Design::Secondary);
    let mut inventory = Vec::new();
    for (i, item) in raw.inventory.iter().enumerate() {
        let field = format!("swarm.inventory[{i}]");
        let body = RobotBody {
            design: item.design,
            pivot_separation_mm: &item.pivot_separation_mm,
            tumble_length_mm: item.tumble_length_mm,
            length_mm: item.length_mm,
            width_mm: item.width_mm,
        };
        let label = match &item.pivot_separation_mm {
            OneOrMany::One(s) => format!("s{s}"),
            OneOrMany::Many(v) => format!(
                "s{}",
                v.iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join("/")
            ),
        };
        if item.count > MAX_ROBOTS {
            check.fail(
                format!("{field}.count"),
                format!(
                    "{} is more than this build plans for ({MAX_ROBOTS})",
                    item.count
                ),
            );
        }
        if item.count == 0 {
            check.fail(format!("{field}.count"), "must be at least 1");
        }
        if let Some(prototype) = body.build(check, &field, &label, default_design) {
            inventory.push(InventoryItem {
                prototype,
                count: item.count,
            });
        }
    }

    let mut slots = Vec::new();
    let mut names = HashSet::new();
    if raw.robot.len() > MAX_ROBOTS {
        check.fail(
            "swarm.robot",
            format!(
                "{} robots is more than this build plans for ({MAX_ROBOTS})",
                raw.robot.len()
            ),
        );
    }
    for (i, r) in raw.robot.iter().enumerate() {
        let field = format!("swarm.robot[{i}]");
        if check.name(&format!("{field}.name"), &r.name) && !names.insert(r.name.clone()) {
            check.fail(
                format!("{field}.name"),
                format!("duplicate robot name '{}'", r.name),
            );
        }
        let robot = r.pivot_separation_mm.as_ref().and_then(|seps| {
            let body = RobotBody {
                design: r.design,
                pivot_separation_mm: seps,
                tumble_length_mm: r.tumble_length_mm,
                length_mm: r.length_mm,
                width_mm: r.width_mm,
            };
            body.build(check, &field, &r.name, default_design)
        });
        if r.pivot_separation_mm.is_none()
            && (r.tumble_length_mm.is_some() || r.length_mm.is_some() || r.width_mm.is_some())
        {
            check.fail(field.clone(), "a robot chosen from the inventory takes its body from the inventory: drop tumble_length_mm, length_mm and width_mm, or give pivot_separation_mm");
        }
        let start = r
            .start_mm
            .and_then(|p| check.point(&format!("{field}.start_mm"), p));
        slots.push(RobotSlot {
            name: r.name.clone(),
            robot,
            start,
        });
    }
    if let Some(count) = raw.count.filter(|&c| c > MAX_ROBOTS) {
        check.fail(
            "swarm.count",
            format!("{count} robots is more than this build plans for ({MAX_ROBOTS})"),
        );
    }
    if let Some(count) = raw.count.filter(|&c| c <= MAX_ROBOTS) {
        if !raw.robot.is_empty() {
            check.fail(
                "swarm.count",
                "give either swarm.count or [[swarm.robot]] entries, not both",
            );
        } else {
            slots.extend((1..=count).map(|k| RobotSlot {
                name: format!("r{k}"),
                robot: None,
                start: None,
            }));
        }
    }
    if slots.is_empty() {
        check.fail(
            "swarm",
            "has no robots: give [[swarm.robot]] entries or swarm.count",
        );
    }
    let open = raw
        .robot
        .iter()
        .filter(|r| r.pivot_separation_mm.is_none())
        .count()
        + if raw.robot.is_empty() {
            raw.count.unwrap_or(0)
        } else {
            0
        };
    let stock = raw
        .inventory
        .iter()
        .fold(0usize, |a, i| a.saturating_add(i.count));
    if open > stock {
        let field = "swarm.inventory";
        check.fail(field, format!("{open} robots need a pivot separation from the inventory, which holds only {stock}"));
    }
    (slots, inventory)
}

fn range(
    check: &mut Checker,
    field: &str,
    raw: &RawRange,
    plausible: &ranges::Plausible,
) -> Option<Interval> {
    let (min, max) = match *raw {
        RawRange::Fixed(v) => (v, v),
        RawRange::Free { min, max } => (min, max),
    };
    let check_one = |c: &mut Checker, v| c.within(field, v, plausible);
    let (min, max) = (check_one(check, min)?, check_one(check, max)?);
    if min > max {
        check.fail(field, format!("min {min} is larger than max {max}"));
        return None;
    }
    Some(Interval { min, max })
}

fn targets(check: &mut Checker, raw: &RawTargets, robots: usize) -> Option<Targets> {
    let targets = match (&raw.points_mm, &raw.pattern) {
        (Some(_), Some(_)) => {
            check.fail("targets", "give either points_mm or pattern, not both");
            return None;
        }
        (None, None) => {
            check.fail("targets", "give points_mm or a pattern");
            return None;
        }
        (Some(points), None) => {
            if points.is_empty() {
                check.fail("targets.points_mm", "is empty: give one target per robot");
                return None;
            }
            let pts: Option<Vec<Point>> = points
                .iter()
                .enumerate()
                .map(|(i, &p)| check.point(&format!("targets.points_mm[{i}]"), p))
                .collect();
            let pts = pts?;
            for i in 0..pts.len() {
                for j in i + 1..pts.len() {
                    if (pts[i] - pts[j]).norm() == 0.0 {
                        check.fail(
                            format!("targets.points_mm[{j}]"),
                            format!("repeats targets.points_mm[{i}]"),
                        );
                    }
                }
            }
            Targets::Points(pts)
        }
        (None, Some(p)) => {
            let radius = range(
                check,
                "targets.pattern.radius_mm",
                &p.radius_mm,
                &ranges::PATTERN_RADIUS_MM,
            );
            let centre = match &p.centre_mm {
                None => Some(Region2 {
                    x: Interval {
                        min: -UNBOUNDED_MM,
                        max: UNBOUNDED_MM,
                    },
                    y: Interval {
                        min: -UNBOUNDED_MM,
                        max: UNBOUNDED_MM,
                    },
                }),
                Some(RawRange2::Fixed(c)) => check
                    .point("targets.pattern.centre_mm", *c)
                    .map(Region2::fixed),
                Some(RawRange2::Free { min, max }) => {
                    let x = range(
                        check,
                        "targets.pattern.centre_mm",
                        &RawRange::Free {
                            min: min[0],
                            max: max[0],
                        },
                        &ranges::COORDINATE_MM,
                    );
                    let y = range(
                        check,
                        "targets.pattern.centre_mm",
                        &RawRange::Free {
                            min: min[1],
                            max: max[1],
                        },
                        &ranges::COORDINATE_MM,
                    );
                    x.zip(y).map(|(x, y)| Region2 { x, y })
                }
            };
            let rotation = match &p.rotation_deg {
                None => Some(Interval::fixed(0.0)),
                Some(r) => range(check, "targets.pattern.rotation_deg", r, &ranges::ANGLE_DEG),
            };
            Targets::Pattern(Pattern {
                shape: p.shape,
                radius: radius?,
                centre: centre?,
                rotation_deg: rotation?,
            })
        }
    };
    if targets.len() != robots && robots > 0 {
        let field = if raw.pattern.is_some() {
            "targets.pattern.shape"
        } else {
            "targets.points_mm"
        };
        check.fail(
            field,
            format!("gives {} targets for {robots} robots", targets.len()),
        );
    }
    Some(targets)
}

fn start_region(check: &mut Checker, raw: &RawStartRegion) -> Option<StartRegion> {
    match (raw.min_mm, raw.max_mm, raw.from_mm, raw.to_mm) {
        (Some(min), Some(max), None, None) => {
            let (min, max) = (
                check.point("start_region.min_mm", min)?,
                check.point("start_region.max_mm", max)?,
            );
            if min.x >= max.x || min.y >= max.y {
                check.fail(
                    "start_region",
                    "min_mm must lie below and left of max_mm (a rectangle of positive area)",
                );
                return None;
            }
            Some(StartRegion::Rectangle { min, max })
        }
        (None, None, Some(from), Some(to)) => {
            let (from, to) = (
                check.point("start_region.from_mm", from)?,
                check.point("start_region.to_mm", to)?,
            );
            if (to - from).norm() == 0.0 {
                check.fail(
                    "start_region",
                    "from_mm and to_mm must differ (a segment of positive length)",
                );
                return None;
            }
            Some(StartRegion::Segment { from, to })
        }
        _ => {
            check.fail(
                "start_region",
                "give min_mm and max_mm (a rectangle) or from_mm and to_mm (a segment)",
            );
            None
        }
    }
}

fn obstacles(check: &mut Checker, raw: &[RawObstacle], workspace: &Workspace) -> Vec<Obstacle> {
    let mut out = Vec::new();
    if raw.len() > ranges::MAX_OBSTACLES {
        check.fail(
            "obstacle",
            format!(
                "{} obstacles; a problem has at most {}",
                raw.len(),
                ranges::MAX_OBSTACLES
            ),
        );
        return out;
    }
    let vertices: usize = raw.iter().map(|o| o.vertices_mm.len()).sum();
    if vertices > ranges::MAX_OBSTACLE_VERTICES {
        check.fail(
            "obstacle",
            format!(
                "{vertices} vertices in all; a problem's obstacles have at most {}",
                ranges::MAX_OBSTACLE_VERTICES
            ),
        );
        return out;
    }
    let mut names = HashSet::new();
    for (i, o) in raw.iter().enumerate() {
        let field = format!("obstacle[{i}]");
        let name = o.name.clone().unwrap_or_else(|| format!("obstacle {i}"));
        if check.name(&format!("{field}.name"), &name) && !names.insert(name.clone()) {
            check.fail(
                format!("{field}.name"),
                format!("duplicate obstacle name '{name}'"),
            );
        }
        let pts: Option<Vec<Point>> = o
            .vertices_mm
            .iter()
            .enumerate()
            .map(|(k, &p)| check.point(&format!("{field}.vertices_mm[{k}]"), p))
            .collect();
        let Some(pts) = pts else { continue };
        if pts.len() < 3 {
            check.fail(
                format!("{field}.vertices_mm"),
                format!("a polygon needs at least 3 vertices, got {}", pts.len()),
            );
            continue;
        }
        let polygon = Polygon::new(pts);
        let v = &polygon.vertices;
        if let Some(k) = (0..v.len()).find(|&k| v[k] == v[(k + 1) % v.len()]) {
            check.fail(
                format!("{field}.vertices_mm"),
                format!("vertex {} repeats vertex {k}", (k + 1) % v.len()),
            );
            continue;
        }
        if v.iter()
            .all(|&p| crate::geometry::cross(v[0], v[1], p) == 0.0)
        {
            check.fail(
                format!("{field}.vertices_mm"),
                "the polygon has no area (its vertices are collinear)",
            );
            continue;
        }
        if let Some((a, b)) = polygon.self_intersection() {
            check.fail(
                format!("{field}.vertices_mm"),
                format!("the polygon intersects itself (edges {a} and {b} cross)"),
            );
            continue;
        }
        if polygon.signed_area().abs() < 1e-9 {
            check.fail(format!("{field}.vertices_mm"), "the polygon has no area");
            continue;
        }
        let (lo, hi) = polygon.bounds();
        if workspace.width.is_finite()
            && (lo.x.max(-workspace.width / 2.0) > hi.x.min(workspace.width / 2.0)
                || lo.y.max(-workspace.height / 2.0) > hi.y.min(workspace.height / 2.0))
        {
            check.fail(
                format!("{field}.vertices_mm"),
                "the obstacle lies wholly outside the workspace",
            );
        }
        out.push(Obstacle { name, polygon });
    }
    out
}

/// Names that would collide with what a batch writes beside the problems' folders.
pub const RESERVED_NAMES: [&str; 1] = ["summary.csv"];

/// Why `name` cannot name a problem, if it cannot. A problem's name becomes its output folder,
/// so beyond the rules for every name it must be one plain path component: no `/` or `\`, not
/// `.` or `..`, no leading or trailing spaces, not a name the batch writes itself.
pub fn problem_name_problem(name: &str) -> Option<String> {
    if let Some(why) = super::name_problem(name) {
        return Some(why);
    }
    if name.contains(['/', '\\']) {
        Some(format!(
            "'{name}' holds a path separator; a problem's name is its output folder's name"
        ))
    } else if name == "." || name == ".." {
        Some(format!("'{name}' cannot name an output folder"))
    } else if name.trim() != name {
        Some(format!("'{name}' starts or ends with white space"))
    } else if RESERVED_NAMES.iter().any(|r| r.eq_ignore_ascii_case(name)) {
        Some(format!("'{name}' is the name of a file the batch writes"))
    } else {
        None
    }
}
