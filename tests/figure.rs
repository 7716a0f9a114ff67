//! SVG figures of plans: well-formed XML, one path per robot with every trajectory sample,
//! markers for starts, targets and final positions, and a figure even without a plan.

use magswarm::figure::{plan_svg, robot_colour_hex, FigureError, SIZE};
use magswarm::pipeline::{self, Report, Status};
use magswarm::plan;
use magswarm::problem::Problem;
use std::path::Path;
use std::process::Command;

const TWO_ROBOTS: &str = r#"
format = 1
description = "Two secondary robots, s = 3 and 9 mm, to explicit targets"

[swarm]
design = "secondary"

[[swarm.robot]]
name = "small"
pivot_separation_mm = 3
start_mm = [-20, -30]

[[swarm.robot]]
name = "large"
pivot_separation_mm = 9
start_mm = [20, -30]

[targets]
points_mm = [[10, 25], [-15, 30]]

[limits]
sweep_min_deg = 10
sweep_max_deg = 40
min_distance_mm = 11
"#;

/// Starts 4 mm apart with an 11 mm minimum distance: no pivot walk exists.
const TOO_CLOSE: &str = r#"
format = 1

[swarm]
design = "secondary"

[[swarm.robot]]
name = "a"
pivot_separation_mm = 3
start_mm = [-2, -30]

[[swarm.robot]]
name = "b"
pivot_separation_mm = 9
start_mm = [2, -30]

[targets]
points_mm = [[10, 25], [-15, 30]]

[limits]
min_distance_mm = 11
"#;

fn problem(name: &str, text: &str) -> Problem {
    magswarm::input::parse_problem(Path::new(name), text).expect("valid problem")
}

fn solve(problem: &Problem) -> Report {
    pipeline::solve(problem, plan::planner("relaxed").unwrap().as_ref())
}

/// The opening tags named `name` (e.g. `polyline`), each as its attribute text.
fn elements<'a>(svg: &'a str, name: &str) -> Vec<&'a str> {
    let open = format!("<{name} ");
    svg.match_indices(&open)
        .map(|(i, _)| {
            let rest = &svg[i + open.len()..];
            &rest[..rest.find('>').expect("tag ends")]
        })
        .collect()
}

/// The value of attribute `key` in a tag's attribute text.
fn attr<'a>(tag: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!(" {key}=\"");
    let start = format!(" {tag}").find(&pat)? + pat.len() - 1;
    let rest = &tag[start..];
    Some(&rest[..rest.find('"')?])
}

fn point_count(polyline: &str) -> usize {
    attr(polyline, "points")
        .expect("points")
        .split_whitespace()
        .count()
}

/// A small XML well-formedness check: one root element, balanced and properly nested tags,
/// quoted attributes, no bare `<` or `&` in text.
fn check_xml(svg: &str) -> Result<(), String> {
    let mut stack: Vec<&str> = Vec::new();
    let mut roots = 0;
    let mut rest = svg;
    let check_text = |text: &str| -> Result<(), String> {
        let mut t = text;
        while let Some(i) = t.find('&') {
            t = &t[i + 1..];
            let end = t.find(';').ok_or("unterminated entity")?;
            let ent = &t[..end];
            let ok = matches!(ent, "lt" | "gt" | "amp" | "quot" | "apos")
                || (ent.starts_with('#') && ent.len() > 1);
            if !ok {
                return Err(format!("bad entity &{ent};"));
            }
        }
        if let Some(c) = text
            .chars()
            .find(|&c| c.is_control() && !matches!(c, '\n' | '\r' | '\t'))
        {
            return Err(format!("control character {c:?}"));
        }
        Ok(())
    };
    if let Some(decl) = rest.strip_prefix("<?xml") {
        rest = &decl[decl.find("?>").ok_or("unterminated declaration")? + 2..];
    }
    while let Some(lt) = rest.find('<') {
        let text = &rest[..lt];
        if stack.is_empty() && !text.trim().is_empty() {
            return Err(format!("text outside the root: {text:?}"));
        }
        check_text(text)?;
        rest = &rest[lt + 1..];
        if let Some(comment) = rest.strip_prefix("!--") {
            rest = &comment[comment.find("-->").ok_or("unterminated comment")? + 3..];
            continue;
        }
        // Find the tag's end outside quoted values.
        let mut quote = None;
        let mut end = None;
        for (i, c) in rest.char_indices() {
            match (quote, c) {
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '<') => return Err("'<' inside a tag".into()),
                (None, '>') => {
                    end = Some(i);
                    break;
                }
                _ => {}
            }
        }
        let end = end.ok_or("unterminated tag")?;
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().ok_or(format!("stray </{name}>"))?;
            if open != name.trim() {
                return Err(format!("<{open}> closed by </{name}>"));
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name = body.split_whitespace().next().ok_or("empty tag")?;
        // Attributes: key="value" pairs.
        let mut attrs = body[name.len()..].trim();
        while !attrs.is_empty() {
            let eq = attrs
                .find('=')
                .ok_or(format!("attribute without value in <{name}>"))?;
            let after = attrs[eq + 1..].trim_start();
            let q = after.chars().next().ok_or("missing value")?;
            if q != '"' && q != '\'' {
                return Err(format!("unquoted attribute in <{name}>"));
            }
            let close = after[1..].find(q).ok_or("unterminated value")?;
            let value = &after[1..1 + close];
            if value.contains('<') {
                return Err(format!("'<' in an attribute of <{name}>"));
            }
            check_text(value)?;
            attrs = after[close + 2..].trim_start();
        }
        if stack.is_empty() {
            roots += 1;
        }
        if !self_closing {
            stack.push(name);
        }
    }
    if !rest.trim().is_empty() {
        return Err("text after the root".into());
    }
    if let Some(open) = stack.last() {
        return Err(format!("<{open}> never closed"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(())
}

/// Check `svg` with the checker above and, when python3 is present, with a real XML parser.
fn assert_well_formed(svg: &str) {
    check_xml(svg).unwrap_or_else(|e| panic!("malformed SVG: {e}\n{svg}"));
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("figure.svg");
    std::fs::write(&file, svg).unwrap();
    let parsed = Command::new("python3")
        .arg("-c")
        .arg(
            "import sys, xml.dom.minidom as m\n\
             d = m.parse(sys.argv[1])\n\
             assert d.documentElement.tagName == 'svg', d.documentElement.tagName",
        )
        .arg(&file)
        .output();
    match parsed {
        Ok(out) => assert!(
            out.status.success(),
            "python's XML parser refuses the SVG: {}",
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            eprintln!("python3 missing: only the built-in XML check ran")
        }
        Err(e) => panic!("running python3: {e}"),
    }
}

fn assert_svg_root(svg: &str) {
    let svg_tags = elements(svg, "svg");
    assert_eq!(svg_tags.len(), 1, "one <svg> element");
    assert_eq!(
        attr(svg_tags[0], "width"),
        Some(SIZE.0.to_string().as_str())
    );
    assert_eq!(
        attr(svg_tags[0], "height"),
        Some(SIZE.1.to_string().as_str())
    );
    assert!(svg.trim_start().starts_with("<svg"), "starts with <svg");
    assert!((500..=700).contains(&SIZE.0) && (500..=700).contains(&SIZE.1));
}

#[test]
fn the_checker_refuses_malformed_xml() {
    assert!(check_xml("<svg><g></svg>").is_err());
    assert!(check_xml("<svg><text>a < b</text></svg>").is_err());
    assert!(check_xml("<svg><text>a & b</text></svg>").is_err());
    assert!(check_xml("<svg a=b/>").is_err());
    assert!(check_xml("<svg/><svg/>").is_err());
    assert!(check_xml("<svg x=\"1\"><g/><text>a &amp; b</text></svg>\n").is_ok());
}

#[test]
fn a_solved_plan_draws_one_full_path_per_robot() {
    let problem = problem("two_robots.toml", TWO_ROBOTS);
    let report = solve(&problem);
    assert_eq!(report.status, Status::Solved, "{:?}", report.reason);
    let trajectory = report.trajectory.as_ref().unwrap();
    let samples = trajectory.samples.len();
    assert!(samples > report.steps(), "sub-step samples");

    let svg = plan_svg(&problem, &report).unwrap();
    assert_well_formed(&svg);
    assert_svg_root(&svg);

    let polylines = elements(&svg, "polyline");
    // Exactly one polyline per robot carries the whole trajectory, in the robot's colour.
    let full: Vec<_> = polylines
        .iter()
        .filter(|p| point_count(p) == samples)
        .collect();
    assert_eq!(full.len(), 2, "one full path per robot");
    for i in 0..2 {
        let colour = robot_colour_hex(i);
        let mine: Vec<_> = full
            .iter()
            .filter(|p| attr(p, "stroke") == Some(colour.as_str()))
            .collect();
        assert_eq!(mine.len(), 1, "robot {i}'s path in {colour}");
        assert_eq!(attr(mine[0], "fill"), Some("none"));
        // The zigzag shows: the path visits many distinct pixels, not just the waypoints.
        let points: std::collections::HashSet<&str> = attr(mine[0], "points")
            .unwrap()
            .split_whitespace()
            .collect();
        assert!(
            points.len() > report.steps(),
            "robot {i}: {} pixels",
            points.len()
        );
    }
    assert!(
        polylines.iter().all(|p| point_count(p) <= samples),
        "no path longer than the trajectory"
    );

    // Targets: a circle per robot in its colour; final positions: a filled dot per robot.
    let circles = elements(&svg, "circle");
    for i in 0..2 {
        let colour = robot_colour_hex(i);
        let ours = |fill: &str| {
            circles
                .iter()
                .filter(|c| {
                    attr(c, "stroke") == Some(colour.as_str())
                        || attr(c, "fill") == Some(colour.as_str())
                })
                .filter(|c| attr(c, "fill") == Some(fill))
                .count()
        };
        assert_eq!(ours("none"), 1, "robot {i}: one target circle");
        assert_eq!(ours(colour.as_str()), 1, "robot {i}: one final dot");
    }
    // Starts: a square outline per robot in its colour.
    let squares = elements(&svg, "rect")
        .into_iter()
        .filter(|r| attr(r, "fill") == Some("none"))
        .filter(|r| (0..2).any(|i| attr(r, "stroke") == Some(robot_colour_hex(i).as_str())))
        .count();
    assert!(squares >= 2, "start squares (and legend keys): {squares}");

    // Title, labels and legend.
    assert!(svg.contains("<title>two_robots: solved (relaxed)</title>"));
    assert!(svg.contains("<desc>"));
    let texts = elements(&svg, "text");
    assert!(!texts.is_empty(), "text is drawn");
    for label in [
        "x (mm)",
        "y (mm)",
        "small (s = 3 mm)",
        "large (s = 9 mm)",
        "start",
        "target",
    ] {
        assert!(svg.contains(&format!("\n{label}\n")), "label {label:?}");
    }
}

#[test]
fn the_path_starts_at_the_start_square_and_ends_at_the_target() {
    let problem = problem("two_robots.toml", TWO_ROBOTS);
    let report = solve(&problem);
    let samples = report.trajectory.as_ref().unwrap().samples.len();
    let svg = plan_svg(&problem, &report).unwrap();
    let pixel = |s: &str| -> (f64, f64) {
        let (x, y) = s.split_once(',').unwrap();
        (x.parse().unwrap(), y.parse().unwrap())
    };
    let polylines = elements(&svg, "polyline");
    let circles = elements(&svg, "circle");
    for i in 0..2 {
        let colour = robot_colour_hex(i);
        let path = polylines
            .iter()
            .find(|p| point_count(p) == samples && attr(p, "stroke") == Some(colour.as_str()))
            .unwrap();
        let points: Vec<_> = attr(path, "points")
            .unwrap()
            .split_whitespace()
            .map(pixel)
            .collect();
        let target = circles
            .iter()
            .find(|c| attr(c, "stroke") == Some(colour.as_str()) && attr(c, "fill") == Some("none"))
            .unwrap();
        let centre = (
            attr(target, "cx").unwrap().parse::<f64>().unwrap(),
            attr(target, "cy").unwrap().parse::<f64>().unwrap(),
        );
        let end = points.last().unwrap();
        assert!(
            (end.0 - centre.0).abs() <= 1.0 && (end.1 - centre.1).abs() <= 1.0,
            "robot {i} ends at {end:?}, target drawn at {centre:?}"
        );
        // y up: robots start low (y = -30 mm) and end high (y = 25, 30 mm), so pixel y falls.
        assert!(points[0].1 > end.1 + 100.0, "y axis points up");
    }
    // Equal scaling: 55 mm up for robot 0 and 60 mm for robot 1 (from y = -30), and the
    // horizontal distances 30 and 35 mm, all map at one pixel scale.
    let ends: Vec<(f64, f64, f64, f64)> = (0..2)
        .map(|i| {
            let colour = robot_colour_hex(i);
            let path = polylines
                .iter()
                .find(|p| point_count(p) == samples && attr(p, "stroke") == Some(colour.as_str()))
                .unwrap();
            let pts: Vec<_> = attr(path, "points")
                .unwrap()
                .split_whitespace()
                .map(pixel)
                .collect();
            let (a, b) = (pts[0], *pts.last().unwrap());
            (a.0, a.1, b.0, b.1)
        })
        .collect();
    let sx = (ends[0].2 - ends[0].0) / 30.0; // small: x from -20 to 10 mm
    let sy = (ends[0].1 - ends[0].3) / 55.0; // small: y from -30 to 25 mm
    let sx1 = (ends[1].0 - ends[1].2) / 35.0; // large: x from 20 to -15 mm
    assert!(sx > 3.0, "scale {sx} px/mm");
    assert!(
        (sx - sy).abs() < 0.05 * sx,
        "equal scaling: {sx} vs {sy} px/mm"
    );
    assert!(
        (sx - sx1).abs() < 0.05 * sx,
        "one scale: {sx} vs {sx1} px/mm"
    );
}

#[test]
fn an_infeasible_problem_still_draws_the_workspace_starts_and_targets() {
    let problem = problem("too_close.toml", TOO_CLOSE);
    let report = solve(&problem);
    assert_eq!(report.status, Status::Infeasible);
    assert!(report.plan.is_none() && report.trajectory.is_none());
    let svg = plan_svg(&problem, &report).unwrap();
    assert_well_formed(&svg);
    assert_svg_root(&svg);
    assert!(svg.contains("<title>too_close: infeasible (relaxed)</title>"));
    let reason: String = report
        .reason
        .as_deref()
        .unwrap()
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == ' ')
        .take(30)
        .collect();
    assert!(
        !reason.is_empty() && svg.contains(&reason),
        "the reason is shown"
    );
    // No trajectory: no long polylines, no final dots.
    assert!(elements(&svg, "polyline")
        .iter()
        .all(|p| point_count(p) <= 5));
    let circles = elements(&svg, "circle");
    for i in 0..2 {
        let colour = robot_colour_hex(i);
        // Explicit targets with fixed assignment: robot k's target in its colour.
        assert_eq!(
            circles
                .iter()
                .filter(|c| attr(c, "stroke") == Some(colour.as_str())
                    && attr(c, "fill") == Some("none"))
                .count(),
            1,
            "robot {i}'s target"
        );
        assert!(!circles
            .iter()
            .any(|c| attr(c, "fill") == Some(colour.as_str())));
    }
    // The workspace outline: a black 2 px rectangle.
    assert!(elements(&svg, "rect")
        .iter()
        .any(|r| attr(r, "stroke") == Some("#000000") && attr(r, "fill") == Some("none")));
}

#[test]
fn obstacles_are_filled_polygons() {
    let text = format!(
        "{TWO_ROBOTS}\n[[obstacle]]\nname = \"block\"\nvertices_mm = [[40, 0], [50, 0], [50, 10]]\n\
         [[obstacle]]\nname = \"wall\"\nvertices_mm = [[-50, 0], [-40, 0], [-40, 5], [-50, 5]]\n"
    );
    let problem = problem("obstacles.toml", &text);
    let report = pipeline::solve(&problem, plan::planner("maneuver").unwrap().as_ref());
    assert!(report.plan.is_some(), "{:?}", report.reason);
    let svg = plan_svg(&problem, &report).unwrap();
    assert_well_formed(&svg);
    let polygons = elements(&svg, "polygon");
    // Two obstacles, plus plotters' own polygons if any (none today).
    let counts: Vec<usize> = polygons
        .iter()
        .map(|p| attr(p, "points").unwrap().split_whitespace().count())
        .collect();
    assert!(counts.contains(&3) && counts.contains(&4), "{counts:?}");
    assert!(svg.contains("\nobstacle\n"), "legend entry");
}

/// A report without a plan, as a planner that gave up hands back.
fn failed_report(problem: &Problem, reason: &str) -> Report {
    // Start from a real planless report (so new Report fields need no change here).
    let mut report = solve(&self::problem("too_close.toml", TOO_CLOSE));
    assert!(report.plan.is_none() && report.trajectory.is_none());
    report.problem = problem.name.clone();
    report.status = Status::Failed;
    report.reason = Some(reason.into());
    report
}

#[test]
fn without_a_plan_a_free_pattern_draws_no_targets_and_a_fixed_one_does() {
    let free = r#"
format = 1
[swarm]
design = "secondary"
[[swarm.robot]]
name = "a"
pivot_separation_mm = 3
start_mm = [-20, -30]
[[swarm.robot]]
name = "b"
pivot_separation_mm = 5
start_mm = [0, -30]
[[swarm.robot]]
name = "c"
pivot_separation_mm = 9
start_mm = [20, -30]
[targets.pattern]
shape = "triangle"
radius_mm = { min = 10, max = 20 }
"#;
    let problem_free = problem("free.toml", free);
    let svg = plan_svg(&problem_free, &failed_report(&problem_free, "gave up")).unwrap();
    assert_well_formed(&svg);
    // Only the legend key's circle.
    assert_eq!(
        elements(&svg, "circle")
            .iter()
            .filter(|c| attr(c, "fill") == Some("none"))
            .count(),
        0,
        "no targets for a free pattern"
    );
    assert!(!svg.contains("\ntarget\n"));

    let fixed = free.replace(
        "radius_mm = { min = 10, max = 20 }",
        "radius_mm = 15\ncentre_mm = [0, 20]\nrotation_deg = 0",
    );
    let problem_fixed = problem("fixed.toml", &fixed);
    let svg = plan_svg(&problem_fixed, &failed_report(&problem_fixed, "gave up")).unwrap();
    assert_well_formed(&svg);
    let targets = elements(&svg, "circle")
        .into_iter()
        .filter(|c| attr(c, "fill") == Some("none") && attr(c, "r") == Some("7"))
        .count();
    assert_eq!(targets, 3, "the fixed triangle's vertices");
}

#[test]
fn awkward_names_and_reasons_stay_well_formed() {
    let text = TWO_ROBOTS
        .replace("name = \"small\"", "name = \"<small & \\\"odd\\\">\"")
        .replace("name = \"large\"", "name = \"l\u{e9}arge'\"");
    let problem = problem("awk<ward>&.toml", &text);
    let report = solve(&problem);
    let svg = plan_svg(&problem, &report).unwrap();
    assert_well_formed(&svg);
    assert!(svg.contains("&lt;small &amp; &quot;odd&quot;&gt;"));
    let failed = failed_report(&problem, "a < b & \u{7} c \"quoted\"\nsecond line");
    let svg = plan_svg(&problem, &failed).unwrap();
    assert_well_formed(&svg);
}

#[test]
fn a_report_that_does_not_fit_is_refused() {
    let problem = problem("two_robots.toml", TWO_ROBOTS);
    let mut report = solve(&problem);
    report.trajectory.as_mut().unwrap().samples[3]
        .positions
        .pop();
    assert!(matches!(
        plan_svg(&problem, &report),
        Err(FigureError::Inconsistent(_))
    ));
    let mut report = solve(&problem);
    report.trajectory.as_mut().unwrap().samples[1].positions[0].x = f64::NAN;
    assert!(matches!(
        plan_svg(&problem, &report),
        Err(FigureError::NonFinite(_))
    ));
}

/// Set MAGSWARM_FIGURE_EXAMPLE to a file name to keep an example figure.
#[test]
fn example_figure() {
    // The figure of the two-robot example: well formed, one path per robot; written to
    // $MAGSWARM_FIGURE_EXAMPLE when that is set, to look at.
    let problem = problem("two_robots.toml", TWO_ROBOTS);
    let report = solve(&problem);
    let svg = plan_svg(&problem, &report).unwrap();
    assert_well_formed(&svg);
    assert!(elements(&svg, "polyline").len() >= 2, "a path per robot");
    if let Some(out) = std::env::var_os("MAGSWARM_FIGURE_EXAMPLE") {
        std::fs::write(out, &svg).unwrap();
    }
}
