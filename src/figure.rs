//! SVG figures of plans, drawn like the paper's: the workspace, the obstacles, every robot's
//! path of centres (sampled inside steps, so the zigzag of pivot walking shows), starts as
//! squares, targets as circles and the final simulated positions as dots inside the robots'
//! final footprints.
//!
//! Axes are in millimetres with equal scaling and y up. Text is drawn by plotters' SVG backend
//! as plain `<text>` elements (no font files are needed: the browser lays the text out); the
//! figure also carries a `<title>` and `<desc>` for viewers and screen readers.

use crate::geometry::Point;
use crate::geometry::{self, Polygon};
use crate::pipeline::{Report, Status};
use crate::problem::{Problem, Targets};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use thiserror::Error;

/// Why no figure was drawn.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FigureError {
    /// The report does not fit the problem (or itself): e.g. a trajectory sample with another
    /// number of robots than the plan.
    #[error("the report does not fit the figure: {0}")]
    Inconsistent(String),
    /// A coordinate to draw is infinite or NaN.
    #[error("cannot draw {0}: a coordinate is not finite")]
    NonFinite(String),
    /// The drawing backend failed.
    #[error("drawing the figure: {0}")]
    Draw(String),
}

/// Side of the square plotting area (px).
const PLOT_PX: u32 = 520;
const MARGIN_PX: u32 = 10;
const Y_LABEL_PX: u32 = 50;
const X_LABEL_PX: u32 = 40;
/// Height of the title band above the chart (px).
const TITLE_PX: u32 = 44;
/// Size of the whole figure (px): the square plotting area and the bands around it.
pub const SIZE: (u32, u32) = (
    MARGIN_PX + Y_LABEL_PX + PLOT_PX + MARGIN_PX,
    TITLE_PX + MARGIN_PX + PLOT_PX + X_LABEL_PX + MARGIN_PX,
);
/// Free border around the workspace (mm).
const PAD_MM: f64 = 4.0;
/// Longest title and subtitle (characters) before they are cut with an ellipsis.
const TITLE_CHARS: usize = 70;
const SUBTITLE_CHARS: usize = 95;

/// Colours of the robots, by index (cycled); grey is left for obstacles.
const PALETTE: [(u8, u8, u8); 9] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
];

/// The colour (r, g, b) of robot `index`'s path and markers.
pub fn robot_colour(index: usize) -> (u8, u8, u8) {
    PALETTE[index % PALETTE.len()]
}

/// The colour of robot `index` as SVG writes it, e.g. `#1F77B4`.
pub fn robot_colour_hex(index: usize) -> String {
    let (r, g, b) = robot_colour(index);
    format!("#{r:02X}{g:02X}{b:02X}")
}

fn colour(index: usize) -> RGBColor {
    let (r, g, b) = robot_colour(index);
    RGBColor(r, g, b)
}

const OBSTACLE_FILL: RGBColor = RGBColor(150, 150, 150);
const OBSTACLE_EDGE: RGBColor = RGBColor(90, 90, 90);
const WORKSPACE_FILL: RGBColor = RGBColor(250, 250, 247);
const UNASSIGNED: RGBColor = RGBColor(60, 60, 60);

/// Marker sizes (px).
const START_HALF_PX: i32 = 5;
const TARGET_RADIUS_PX: i32 = 7;
const FINAL_RADIUS_PX: i32 = 3;

/// One robot as drawn.
struct RobotFigure {
    label: String,
    colour: RGBColor,
    start: Option<Point>,
    target: Option<Point>,
    /// Centres over time (empty without a trajectory).
    path: Vec<Point>,
    /// Final centre and heading (deg).
    last: Option<(Point, f64)>,
    /// Footprint (length, width), mm.
    footprint: Option<(f64, f64)>,
    start_heading_deg: Option<f64>,
}

/// Everything the figure shows, in mm.
struct Scene {
    title: String,
    subtitle: String,
    robots: Vec<RobotFigure>,
    /// Targets not tied to a robot (no plan, targets free or unmatched).
    loose_targets: Vec<Point>,
    obstacles: Vec<(String, Polygon)>,
    half_w: f64,
    half_h: f64,
}

/// An SVG figure (about 600 x 600 px) of `report`'s plan for `problem`.
///
/// Without a plan (infeasible, failed) the figure still shows the workspace, the obstacles, the
/// given starts and the targets when the problem fixes them (explicit points, or a pattern whose
/// radius, centre and rotation are all fixed); the title gives the status and reason.
pub fn plan_svg(problem: &Problem, report: &Report) -> Result<String, FigureError> {
    let scene = scene(problem, report)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw(&root, &scene).map_err(|e| FigureError::Draw(e.to_string()))?;
        root.present()
            .map_err(|e| FigureError::Draw(e.to_string()))?;
    }
    Ok(add_title(&svg, &scene))
}

fn scene(problem: &Problem, report: &Report) -> Result<Scene, FigureError> {
    let mut robots = Vec::new();
    let mut loose_targets = Vec::new();
    if let Some(plan) = &report.plan {
        let n = plan.robots.len();
        if plan.starts.len() != n || plan.targets.len() != n {
            return Err(FigureError::Inconsistent(format!(
                "the plan has {n} robots, {} starts and {} targets",
                plan.starts.len(),
                plan.targets.len()
            )));
        }
        let samples = report.trajectory.as_ref().map_or(&[][..], |t| &t.samples);
        if let Some(k) = samples.iter().position(|s| s.positions.len() != n) {
            return Err(FigureError::Inconsistent(format!(
                "trajectory sample {k} has {} positions for {n} robots",
                samples[k].positions.len()
            )));
        }
        for (i, robot) in plan.robots.iter().enumerate() {
            let seps = robot
                .pivot_separations
                .iter()
                .map(|s| format!("{s}"))
                .collect::<Vec<_>>()
                .join("/");
            robots.push(RobotFigure {
                label: format!("{} (s = {seps} mm)", clean(&robot.name)),
                colour: colour(i),
                start: Some(plan.starts[i]),
                target: Some(plan.targets[i]),
                path: samples.iter().map(|s| s.positions[i]).collect(),
                last: samples.last().map(|s| (s.positions[i], s.heading_deg)),
                footprint: Some((robot.footprint.length, robot.footprint.width)),
                start_heading_deg: Some(plan.heading_deg),
            });
        }
    } else {
        let targets = fixed_targets(problem);
        // Targets go with slots only when robot k must take target k.
        let paired = problem.assignment == crate::problem::Assignment::Fixed
            && targets
                .as_ref()
                .is_some_and(|t| t.len() == problem.slots.len());
        for (i, slot) in problem.slots.iter().enumerate() {
            robots.push(RobotFigure {
                label: match &slot.robot {
                    Some(r) => format!("{} (s = {} mm)", clean(&slot.name), r.primary_separation()),
                    None => clean(&slot.name),
                },
                colour: colour(i),
                start: slot.start,
                target: if paired {
                    targets.as_ref().map(|t| t[i])
                } else {
                    None
                },
                path: Vec::new(),
                last: None,
                footprint: slot
                    .robot
                    .as_ref()
                    .map(|r| (r.footprint.length, r.footprint.width)),
                start_heading_deg: Some(problem.heading_deg),
            });
        }
        if !paired {
            loose_targets = targets.unwrap_or_default();
        }
    }
    for (i, r) in robots.iter().enumerate() {
        let points = r
            .start
            .iter()
            .chain(r.target.iter())
            .chain(r.path.iter())
            .chain(r.last.iter().map(|(p, _)| p));
        if points.clone().any(|p| !finite(*p)) || r.last.is_some_and(|(_, h)| !h.is_finite()) {
            return Err(FigureError::NonFinite(format!("robot {i} ('{}')", r.label)));
        }
    }
    if loose_targets.iter().any(|p| !finite(*p)) {
        return Err(FigureError::NonFinite("the targets".into()));
    }
    let obstacles: Vec<(String, Polygon)> = problem
        .obstacles
        .iter()
        .map(|o| (clean(&o.name), o.polygon.clone()))
        .collect();
    if let Some((name, _)) = obstacles
        .iter()
        .find(|(_, p)| p.vertices.iter().any(|v| !finite(*v)))
    {
        return Err(FigureError::NonFinite(format!("obstacle '{name}'")));
    }
    let ws = problem.workspace;
    if !(ws.width.is_finite() && ws.height.is_finite() && ws.width > 0.0 && ws.height > 0.0) {
        return Err(FigureError::NonFinite("the workspace".into()));
    }
    let name = if report.problem.is_empty() {
        &problem.name
    } else {
        &report.problem
    };
    let title = cut(
        &format!(
            "{}: {} ({})",
            clean(name),
            report.status.as_str(),
            clean(&report.planner)
        ),
        TITLE_CHARS,
    );
    let subtitle = cut(&subtitle(report), SUBTITLE_CHARS);
    Ok(Scene {
        title,
        subtitle,
        robots,
        loose_targets,
        obstacles,
        half_w: ws.width / 2.0,
        half_h: ws.height / 2.0,
    })
}

fn subtitle(report: &Report) -> String {
    let mut parts = Vec::new();
    if report.plan.is_some() {
        let (pivots, tumbles, turns) = report.counts();
        parts.push(format!(
            "{pivots} pivot steps, {tumbles} tumbles, {turns} turns, {:.1} s",
            report.duration_s()
        ));
        if report.status == Status::Approximate {
            if let Some(rms) = report.objective {
                parts.push(format!("RMS pattern error {rms:.3} mm"));
            }
        }
    }
    if report.status != Status::Approximate || report.plan.is_none() {
        if let Some(reason) = &report.reason {
            parts.push(clean(reason));
        }
    }
    parts.join("; ")
}

/// Targets the problem fixes without a plan: explicit points, or a wholly fixed pattern.
fn fixed_targets(problem: &Problem) -> Option<Vec<Point>> {
    match &problem.targets {
        Targets::Points(p) => Some(p.clone()),
        Targets::Pattern(pat) => {
            if pat.radius.is_fixed() && pat.centre.is_fixed() && pat.rotation_deg.is_fixed() {
                let centre = Point::new(pat.centre.x.min, pat.centre.y.min);
                Some(
                    pat.shape
                        .vertices(centre, pat.radius.min, pat.rotation_deg.min),
                )
            } else {
                None
            }
        }
    }
}

/// An axis tick label: whole millimetres without decimals.
fn tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() + 0.0)
    } else {
        format!("{v:.1}")
    }
}

fn finite(p: Point) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

/// Text without control characters (which XML 1.0 cannot carry) and on one line.
fn clean(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// `s` cut to at most `max` characters, with an ellipsis when cut.
fn cut(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(max.saturating_sub(1)).collect();
        out.push('…');
        out
    }
}

/// The square range (mm) shown: the workspace and everything drawn, padded.
fn view(scene: &Scene) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1) = (-scene.half_w, scene.half_w);
    let (mut y0, mut y1) = (-scene.half_h, scene.half_h);
    let mut include = |p: &Point| {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    };
    for r in &scene.robots {
        r.start.iter().for_each(&mut include);
        r.target.iter().for_each(&mut include);
        r.path.iter().for_each(&mut include);
    }
    scene.loose_targets.iter().for_each(&mut include);
    for (_, poly) in &scene.obstacles {
        poly.vertices.iter().for_each(&mut include);
    }
    let half = ((x1 - x0).max(y1 - y0)) / 2.0 + PAD_MM;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    ((cx - half, cx + half), (cy - half, cy + half))
}

/// The legend's corner: the one of the four with the fewest drawn points near it.
fn legend_corner(scene: &Scene, (xr, yr): ((f64, f64), (f64, f64))) -> SeriesLabelPosition {
    // The legend covers roughly this much of the view, from its corner.
    let (fx, fy) = (0.45, 0.08 + 0.045 * (scene.robots.len() + 3) as f64);
    let (w, h) = (xr.1 - xr.0, yr.1 - yr.0);
    let points: Vec<Point> = scene
        .robots
        .iter()
        .flat_map(|r| {
            r.path
                .iter()
                .chain(r.start.iter())
                .chain(r.target.iter())
                .copied()
        })
        .chain(scene.loose_targets.iter().copied())
        .chain(
            scene
                .obstacles
                .iter()
                .flat_map(|(_, p)| p.vertices.iter().copied()),
        )
        .collect();
    let count = |right: bool, upper: bool| {
        points
            .iter()
            .filter(|p| {
                let u = (p.x - xr.0) / w;
                let v = (p.y - yr.0) / h;
                let in_x = if right { u >= 1.0 - fx } else { u <= fx };
                let in_y = if upper { v >= 1.0 - fy } else { v <= fy };
                in_x && in_y
            })
            .count()
    };
    [
        (SeriesLabelPosition::UpperRight, count(true, true)),
        (SeriesLabelPosition::UpperLeft, count(false, true)),
        (SeriesLabelPosition::LowerRight, count(true, false)),
        (SeriesLabelPosition::LowerLeft, count(false, false)),
    ]
    .into_iter()
    .min_by_key(|&(_, c)| c)
    .map(|(pos, _)| pos)
    .unwrap_or(SeriesLabelPosition::UpperRight)
}

type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

fn draw(root: &DrawingArea<SVGBackend<'_>, Shift>, scene: &Scene) -> DrawResult {
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(TITLE_PX);
    let centre_x = (SIZE.0 / 2) as i32;
    top.draw(&Text::new(
        scene.title.clone(),
        (centre_x, 8),
        ("sans-serif", 20)
            .into_font()
            .style(FontStyle::Bold)
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    if !scene.subtitle.is_empty() {
        top.draw(&Text::new(
            scene.subtitle.clone(),
            (centre_x, 30),
            ("sans-serif", 14)
                .into_font()
                .color(&RGBColor(70, 70, 70))
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))?;
    }
    let (xr, yr) = view(scene);
    let mut chart = ChartBuilder::on(&body)
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABEL_PX)
        .y_label_area_size(Y_LABEL_PX)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    chart
        .configure_mesh()
        .x_desc("x (mm)")
        .y_desc("y (mm)")
        .x_labels(9)
        .y_labels(9)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .max_light_lines(0)
        .bold_line_style(RGBColor(225, 225, 225))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()?;
    draw_workspace(&mut chart, scene)?;
    draw_robots(&mut chart, scene)?;
    chart
        .configure_series_labels()
        .position(legend_corner(scene, (xr, yr)))
        .margin(8)
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .draw()?;
    Ok(())
}

fn draw_workspace<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, scene: &Scene) -> DrawResult {
    let (w, h) = (scene.half_w, scene.half_h);
    chart.draw_series(std::iter::once(Rectangle::new(
        [(-w, -h), (w, h)],
        WORKSPACE_FILL.filled(),
    )))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(-w, -h), (w, h)],
        BLACK.stroke_width(2),
    )))?;
    for (_, poly) in &scene.obstacles {
        let v: Vec<(f64, f64)> = poly.vertices.iter().map(|p| (p.x, p.y)).collect();
        if v.is_empty() {
            continue;
        }
        chart.draw_series(std::iter::once(plotters::element::Polygon::new(
            v.clone(),
            OBSTACLE_FILL.mix(0.8).filled(),
        )))?;
        let mut closed = v.clone();
        closed.push(v[0]);
        chart.draw_series(std::iter::once(PathElement::new(
            closed,
            OBSTACLE_EDGE.stroke_width(1),
        )))?;
    }
    if !scene.obstacles.is_empty() {
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label("obstacle")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], OBSTACLE_FILL.filled()));
    }
    Ok(())
}

fn draw_robots<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, scene: &Scene) -> DrawResult {
    // Footprints at the start (faint) and at the end.
    for r in &scene.robots {
        let Some((length, width)) = r.footprint else {
            continue;
        };
        let mut outline = |centre: Point, heading: f64, style: ShapeStyle| {
            let rect = geometry::rectangle(centre, length, width, heading);
            let mut v: Vec<(f64, f64)> = rect.vertices.iter().map(|p| (p.x, p.y)).collect();
            v.push(v[0]);
            chart
                .draw_series(std::iter::once(PathElement::new(v, style)))
                .map(|_| ())
        };
        if let (Some(start), Some(heading)) = (r.start, r.start_heading_deg) {
            outline(start, heading, r.colour.mix(0.35).stroke_width(1))?;
        }
        if let Some((last, heading)) = r.last {
            outline(last, heading, r.colour.stroke_width(2))?;
        }
    }
    // Paths, one polyline per robot, labelled for the legend.
    for r in &scene.robots {
        let colour = r.colour;
        let legend = move |(x, y): (i32, i32)| {
            EmptyElement::at((x + 8, y))
                + Rectangle::new(
                    [
                        (-START_HALF_PX + 1, -START_HALF_PX + 1),
                        (START_HALF_PX - 1, START_HALF_PX - 1),
                    ],
                    colour.stroke_width(2),
                )
        };
        if r.path.is_empty() {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label(r.label.clone())
                .legend(legend);
        } else {
            chart
                .draw_series(LineSeries::new(
                    r.path.iter().map(|p| (p.x, p.y)),
                    colour.stroke_width(2),
                ))?
                .label(r.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
                });
        }
    }
    // Markers: targets (circles), starts (squares), final positions (dots).
    for r in &scene.robots {
        if let Some(t) = r.target {
            chart.draw_series(std::iter::once(Circle::new(
                (t.x, t.y),
                TARGET_RADIUS_PX,
                r.colour.stroke_width(2),
            )))?;
        }
    }
    for &t in &scene.loose_targets {
        chart.draw_series(std::iter::once(Circle::new(
            (t.x, t.y),
            TARGET_RADIUS_PX,
            UNASSIGNED.stroke_width(2),
        )))?;
    }
    for r in &scene.robots {
        if let Some(s) = r.start {
            chart.draw_series(std::iter::once(
                EmptyElement::at((s.x, s.y))
                    + Rectangle::new(
                        [
                            (-START_HALF_PX, -START_HALF_PX),
                            (START_HALF_PX, START_HALF_PX),
                        ],
                        WHITE.filled(),
                    )
                    + Rectangle::new(
                        [
                            (-START_HALF_PX, -START_HALF_PX),
                            (START_HALF_PX, START_HALF_PX),
                        ],
                        r.colour.stroke_width(2),
                    ),
            ))?;
        }
    }
    for r in &scene.robots {
        if let Some((p, _)) = r.last {
            chart.draw_series(std::iter::once(Circle::new(
                (p.x, p.y),
                FINAL_RADIUS_PX,
                r.colour.filled(),
            )))?;
        }
    }
    // Marker key.
    let key = RGBColor(40, 40, 40);
    chart
        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
        .label("start")
        .legend(move |(x, y)| {
            EmptyElement::at((x + 8, y))
                + Rectangle::new(
                    [
                        (-START_HALF_PX, -START_HALF_PX),
                        (START_HALF_PX, START_HALF_PX),
                    ],
                    key.stroke_width(2),
                )
        });
    if scene.robots.iter().any(|r| r.target.is_some()) || !scene.loose_targets.is_empty() {
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label("target")
            .legend(move |(x, y)| {
                Circle::new((x + 8, y), TARGET_RADIUS_PX - 1, key.stroke_width(2))
            });
    }
    if scene.robots.iter().any(|r| r.last.is_some()) {
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label("final (simulated)")
            .legend(move |(x, y)| Circle::new((x + 8, y), FINAL_RADIUS_PX, key.filled()));
    }
    Ok(())
}

/// Escape text for XML character data and attribute values.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// `svg` with a `<title>` and `<desc>` first inside the root `<svg>` element (for viewers and
/// screen readers).
pub(crate) fn with_title(svg: &str, title: &str, desc: &str) -> String {
    let insert_at = svg
        .find("<svg")
        .and_then(|start| svg[start..].find('>').map(|end| start + end + 1));
    let Some(at) = insert_at else {
        return svg.to_string();
    };
    let mut out = String::with_capacity(svg.len() + 256);
    out.push_str(&svg[..at]);
    out.push_str("\n<title>");
    out.push_str(&escape(title));
    out.push_str("</title>\n<desc>");
    out.push_str(&escape(desc));
    out.push_str("</desc>");
    out.push_str(&svg[at..]);
    out
}

/// The plan figure with its title and a description of what it shows.
fn add_title(svg: &str, scene: &Scene) -> String {
    let mut desc = String::from(
        "Workspace and obstacles in mm (y up); each robot's path of centres, start (square), \
         target (circle) and final simulated position (dot).",
    );
    if !scene.subtitle.is_empty() {
        desc.push(' ');
        desc.push_str(&scene.subtitle);
    }
    with_title(svg, &scene.title, &desc)
}
