//! The two pattern kinds, for `n` = [`MIN_ROBOTS`]..=[`MAX_ROBOTS`] robots of the secondary
//! design (tumble length and body length 10 mm, footprint 10 x 3 mm), in the default
//! 120 x 120 mm workspace, without obstacles:
//!
//! - [`InstanceKind::Designed`] (the paper's setting): the planner picks every robot from an
//!   inventory of 3, 5, 7 and 9 mm robots (at least `ceil(n / 4)` of each, so always enough)
//!   and designs the starts inside a start band (a rectangle in the lower part of the
//!   workspace); the targets are a regular pattern for `n` in 3..=6 (fixed radius and rotation,
//!   centre free in a box) and random explicit points otherwise; a final place says where
//!   tumbling must carry the formation.
//! - [`InstanceKind::Given`]: robot `k` (from 0) has the pivot separation `[3, 5, 7, 9][k % 4]`
//!   and a given start in the lower half; the targets are random explicit points in the upper
//!   half, except for `n` in 3..=6, where they are a regular pattern whose centre, radius and
//!   rotation are all free within bounds. Two robots (3 and 5 mm) reach any targets in the
//!   (A, B) model, but their separations differ by only 2 mm, so their targets are built from
//!   a short walk and a tumble (`q_i = p_i + s_i A + 10 B`, `|A| <= 6`) to be exactly
//!   reachable inside the workspace; with more robots, explicit targets are in general only
//!   approximately reachable.
//!
//! Feasibility of the designed kind with explicit points: the final targets lie in
//! `[-48, 48] x [0, 48]` and the band covers `y` in `[-55, -5]` (the planner keeps designed
//! starts a robot's reach, about 5.5 mm, from the walls). Sorting the targets by height and
//! giving the lowest quarter 3 mm robots, the next 5, 7 and 9 mm, a vertical walk `A = (0, a)`
//! with `a` between 6.1 and 10.3 puts every start `target - s A` inside the band, and the
//! inventory holds `ceil(n / 4)` robots of each kind, so a plan always exists (before the
//! minimum distance is taken into account, which is why it shrinks with `n`).
//!
//! Minimum distance (`limits.min_distance_mm`) by `n`: a random value in 6..10 mm for up to
//! six robots, 4 mm for 7..=10, 2 mm for 11..=20, and 0 beyond: a hundred robots do not fit
//! 10 mm apart in half of the workspace, and with a positive minimum distance every pair of
//! robots of different separations is a disc the pivot walk must go around in A space
//! (quadratically many; with 2 mm, `leader` needs about 2 s for the given-starts instance at
//! n = 50). Footprints stay the paper's 10 x 3 mm: the planners and the verification check
//! centre distances only (footprints are kept off walls and obstacles), so large instances
//! with a zero minimum distance are a planning stress test, not a physical swarm.
//!
//! Every instance is valid: starts and targets lie in the workspace (with at least 5 mm to
//! spare), given starts are at least the minimum distance plus 2 mm apart (plus 1 mm beyond
//! a hundred robots), and so are the targets (explicit points, or the vertices of a pattern at its smallest radius).
//!
//! [`MIN_ROBOTS`]: super::MIN_ROBOTS
//! [`MAX_ROBOTS`]: super::MAX_ROBOTS
//! [`InstanceKind::Designed`]: super::InstanceKind::Designed
//! [`InstanceKind::Given`]: super::InstanceKind::Given

use crate::geometry::Point;
use crate::problem::{
    Assignment, CoilSystem, Interval, InventoryItem, Limits, Pattern, Problem, Region2, RobotSlot,
    Shape, StartRegion, Targets, Workspace,
};
use crate::robot::{Design, Robot, PAPER_SEPARATIONS_MM};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{half, milli, uniform};

/// Largest |x| and |y| of any generated start or target (mm): 5 mm inside the default
/// workspace's walls, a little more than a 10 x 3 mm robot's reach.
const SAFE_HALF_MM: f64 = 55.0;

/// A secondary-design robot with the paper's footprint.
fn secondary(name: impl Into<String>, s: f64) -> Robot {
    Design::Secondary.robot(name, s)
}

/// The label the problem-file reader gives an inventory kind (`s3`, `s3/7`).
fn inventory_label(seps: &[f64]) -> String {
    let parts: Vec<String> = seps.iter().map(|s| s.to_string()).collect();
    format!("s{}", parts.join("/"))
}

/// Minimum distance for `n` robots (see the module documentation).
fn min_distance_for(rng: &mut ChaCha8Rng, n: usize) -> f64 {
    match n {
        0..=6 => half(uniform(rng, 6.0, 10.0)),
        7..=10 => 4.0,
        11..=20 => 2.0,
        _ => 0.0,
    }
}

fn limits(min_distance_mm: f64) -> Limits {
    Limits {
        sweep_min_deg: 10.0,
        sweep_max_deg: 40.0,
        min_distance_mm,
        ..Limits::default()
    }
}

/// `n` points in the box `[lo, hi]`, pairwise at least `spacing` apart (dart throwing; the
/// spacing shrinks, never below `floor`, when the box is too full).
fn scatter(
    rng: &mut ChaCha8Rng,
    n: usize,
    lo: Point,
    hi: Point,
    mut spacing: f64,
    floor: f64,
) -> Vec<Point> {
    let mut points: Vec<Point> = Vec::with_capacity(n);
    let mut misses = 0usize;
    while points.len() < n {
        let p = Point::new(
            milli(uniform(rng, lo.x, hi.x)),
            milli(uniform(rng, lo.y, hi.y)),
        );
        if points.iter().all(|q| (p - q).norm() >= spacing) {
            points.push(p);
            misses = 0;
        } else {
            misses += 1;
            if misses > 2000 {
                assert!(
                    spacing > floor,
                    "cannot place {n} points {floor} mm apart in the box {lo:?}..{hi:?}"
                );
                spacing = (0.9 * spacing).max(floor);
                misses = 0;
            }
        }
    }
    points
}

/// Least distance between generated starts and between targets: the minimum distance plus 2
/// mm, or plus 1 mm beyond [`DENSE_FROM`] robots (a thousand points 2 mm apart would fill
/// the boxes past what dart throwing reaches).
fn floor_for(n: usize, min_distance: f64) -> f64 {
    min_distance + if n < DENSE_FROM { 2.0 } else { 1.0 }
}

/// Swarms from this size on are spaced by [`floor_for`]'s smaller margin.
const DENSE_FROM: usize = 101;

/// Spacing for dart throwing `n` points in `area`: comfortably below the saturation of random
/// packing, and at least [`floor_for`].
fn spacing_for(n: usize, area: f64, min_distance: f64) -> f64 {
    (0.6 * (area / n as f64).sqrt())
        .min(12.0)
        .max(floor_for(n, min_distance))
}

fn centroid(points: &[Point]) -> Point {
    points.iter().sum::<Point>() / points.len() as f64
}

fn shape_of(n: usize) -> Option<Shape> {
    match n {
        3 => Some(Shape::Triangle),
        4 => Some(Shape::Square),
        5 => Some(Shape::Pentagon),
        6 => Some(Shape::Hexagon),
        _ => None,
    }
}

/// Vertex spacing of a regular `n`-gon of circumradius 1.
fn unit_spacing(n: usize) -> f64 {
    2.0 * (std::f64::consts::PI / n as f64).sin()
}

fn base_problem(name: String, description: String) -> Problem {
    Problem {
        name,
        description,
        planner: None,
        workspace: Workspace::default(),
        slots: Vec::new(),
        inventory: Vec::new(),
        heading_deg: 0.0,
        start_region: None,
        targets: Targets::Points(Vec::new()),
        assignment: Assignment::Fixed,
        final_place: None,
        obstacles: Vec::new(),
        limits: Limits::default(),
        coils: CoilSystem::paper(),
        slip: Default::default(),
        expect: Default::default(),
    }
}

pub(super) fn designed(rng: &mut ChaCha8Rng, n: usize, name: String, seed: u64) -> Problem {
    let min_distance = min_distance_for(rng, n);
    // Inventory: at least ceil(n / 4) of each separation, some kinds one more.
    let base = n.div_ceil(4);
    let inventory: Vec<InventoryItem> = PAPER_SEPARATIONS_MM
        .iter()
        .map(|&s| InventoryItem {
            prototype: secondary(inventory_label(&[s]), s),
            count: base + rng.gen_range(0..2),
        })
        .collect();
    let slots: Vec<RobotSlot> = (1..=n)
        .map(|k| RobotSlot {
            name: format!("r{k}"),
            robot: None,
            start: None,
        })
        .collect();
    let mut p = base_problem(
        name,
        format!("generated: {n} secondary robots from an inventory, starts designed in a band, seed {seed}"),
    );
    p.slots = slots;
    p.inventory = inventory;
    p.limits = limits(min_distance);
    match shape_of(n) {
        Some(shape) => {
            // As the paper's patterns: a narrow band low in the workspace, the pattern free to
            // stand in a box, then tumbled to its final place.
            let bottom = half(uniform(rng, -56.0, -50.0));
            let top = bottom + half(uniform(rng, 14.0, 22.0));
            let width = half(uniform(rng, 50.0, 55.0));
            p.start_region = Some(StartRegion::Rectangle {
                min: Point::new(-width, bottom),
                max: Point::new(width, top),
            });
            let radius = half(uniform(rng, 12.0, 18.0))
                .max(milli((min_distance + 2.0) / unit_spacing(n) + 0.0005));
            let rotation = half(uniform(rng, -30.0, 30.0));
            p.targets = Targets::Pattern(Pattern {
                shape,
                radius: Interval::fixed(radius),
                centre: Region2 {
                    x: Interval {
                        min: -30.0,
                        max: 30.0,
                    },
                    y: Interval {
                        min: -10.0,
                        max: 30.0,
                    },
                },
                rotation_deg: Interval::fixed(rotation),
            });
            let reach = SAFE_HALF_MM - 5.0 - radius;
            p.final_place = Some(Point::new(
                milli(uniform(rng, -reach, reach)),
                milli(uniform(rng, 15.0, reach)),
            ));
            p.assignment = Assignment::Free;
        }
        None => {
            // Random points in a box sized to n inside [-48, 48] x [0, 48]; the final place
            // moves them, staying inside that area.
            let (ax, ay) = (48.0, 48.0);
            let side_x = (14.0 * (n as f64).sqrt()).clamp(30.0, 2.0 * ax);
            let side_y = (8.0 * (n as f64).sqrt()).clamp(20.0, ay);
            let x0 = uniform(rng, -ax, ax - side_x);
            let y0 = uniform(rng, 0.0, ay - side_y);
            let (lo, hi) = (Point::new(x0, y0), Point::new(x0 + side_x, y0 + side_y));
            let spacing = spacing_for(n, side_x * side_y, min_distance);
            let points = scatter(rng, n, lo, hi, spacing, floor_for(n, min_distance));
            let (mut plo, mut phi) = (Point::repeat(f64::INFINITY), Point::repeat(-f64::INFINITY));
            for q in &points {
                plo = plo.inf(q);
                phi = phi.sup(q);
            }
            let shift = Point::new(
                uniform(rng, -ax - plo.x, ax - phi.x),
                uniform(rng, -plo.y, ay - phi.y),
            );
            let c = centroid(&points) + shift;
            // Rounding the final place may move the final targets by 0.0005 mm: keep them
            // inside the area by rounding towards the centroid's side when needed.
            let mut place = Point::new(milli(c.x), milli(c.y));
            let moved = place - centroid(&points);
            if plo.x + moved.x < -ax || phi.x + moved.x > ax {
                place.x = milli(centroid(&points).x);
            }
            if plo.y + moved.y < 0.0 || phi.y + moved.y > ay {
                place.y = milli(centroid(&points).y);
            }
            p.final_place = Some(place);
            p.start_region = Some(StartRegion::Rectangle {
                min: Point::new(-SAFE_HALF_MM, -SAFE_HALF_MM),
                max: Point::new(SAFE_HALF_MM, -5.0),
            });
            p.targets = Targets::Points(points);
            p.assignment = Assignment::Fixed;
        }
    }
    p
}

pub(super) fn given(rng: &mut ChaCha8Rng, n: usize, name: String, seed: u64) -> Problem {
    let min_distance = min_distance_for(rng, n);
    let floor = floor_for(n, min_distance);
    // Starts over the lower half, targets over the upper half, 5 mm off the middle line.
    let (slo, shi) = (Point::new(-50.0, -50.0), Point::new(50.0, -5.0));
    let area = 100.0 * 45.0;
    let starts = scatter(rng, n, slo, shi, spacing_for(n, area, min_distance), floor);
    let slots: Vec<RobotSlot> = starts
        .iter()
        .enumerate()
        .map(|(k, &start)| {
            let name = format!("r{}", k + 1);
            RobotSlot {
                robot: Some(secondary(name.clone(), PAPER_SEPARATIONS_MM[k % 4])),
                name,
                start: Some(start),
            }
        })
        .collect();
    let mut p = base_problem(
        name,
        format!("generated: {n} secondary robots (s = 3, 5, 7, 9 mm in turn) with given starts, seed {seed}"),
    );
    p.slots = slots;
    p.limits = limits(min_distance);
    match shape_of(n) {
        Some(shape) => {
            // Free pose: centre in a box of the upper half, radius and rotation in ranges.
            let r_min = half(uniform(rng, 10.0, 14.0)).max(milli(floor / unit_spacing(n) + 0.0005));
            let r_max = r_min + half(uniform(rng, 6.0, 12.0));
            let rot = half(uniform(rng, -90.0, 90.0));
            let spread = half(uniform(rng, 15.0, 60.0));
            let cx = half(uniform(rng, -10.0, 10.0));
            let cy = half(uniform(rng, 15.0, 25.0));
            p.targets = Targets::Pattern(Pattern {
                shape,
                radius: Interval {
                    min: r_min,
                    max: r_max,
                },
                centre: Region2 {
                    x: Interval {
                        min: cx - 20.0,
                        max: cx + 20.0,
                    },
                    y: Interval {
                        min: cy - 10.0,
                        max: cy + 10.0,
                    },
                },
                rotation_deg: Interval {
                    min: rot - spread,
                    max: rot + spread,
                },
            });
            p.assignment = Assignment::Free;
        }
        None if n == 2 => {
            p.targets = Targets::Points(two_targets(rng, &starts, floor));
            p.assignment = Assignment::Fixed;
        }
        None => {
            let (tlo, thi) = (Point::new(-50.0, 5.0), Point::new(50.0, 50.0));
            let targets = scatter(rng, n, tlo, thi, spacing_for(n, area, min_distance), floor);
            p.targets = Targets::Points(targets);
            p.assignment = Assignment::Fixed;
        }
    }
    p
}

/// Targets in the upper half for two robots (3 and 5 mm) starting at `starts`, reached by a
/// moderate walk: `q_i = p_i + s_i A + 10 B` with `|A| <= 6` and the robots inside the safe box
/// after the walk. Any two targets are reachable in the (A, B) model, but the separations
/// differ by only 2 mm, so far-apart relative moves need walks too long for the workspace;
/// building the targets from a short walk keeps the instance exactly solvable.
fn two_targets(rng: &mut ChaCha8Rng, starts: &[Point], spacing: f64) -> Vec<Point> {
    let seps = [PAPER_SEPARATIONS_MM[0], PAPER_SEPARATIONS_MM[1]];
    let t = crate::robot::SECONDARY_BODY_LENGTH_MM;
    let inside = |q: Point, lo_y: f64| q.x.abs() <= 50.0 && q.y >= lo_y && q.y <= 50.0;
    for _ in 0..10_000 {
        let a = Point::new(uniform(rng, -6.0, 6.0), uniform(rng, -6.0, 6.0));
        if a.norm() > 6.0 {
            continue;
        }
        let b = Point::new(uniform(rng, -8.0, 8.0), uniform(rng, 0.0, 10.0));
        let walked: Vec<Point> = (0..2).map(|i| starts[i] + seps[i] * a).collect();
        let q: Vec<Point> = walked
            .iter()
            .map(|w| {
                let f = w + t * b;
                Point::new(milli(f.x), milli(f.y))
            })
            .collect();
        if walked.iter().all(|&w| inside(w, -50.0))
            && q.iter().all(|&f| inside(f, 5.0))
            && (q[0] - q[1]).norm() >= spacing
        {
            return q;
        }
    }
    // Straight up: the relative position is kept, and the starts lie within 45 mm in height.
    let lo = starts.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let hi = starts.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
    let up = uniform(rng, 5.0 - lo, 50.0 - hi);
    starts
        .iter()
        .map(|p| Point::new(p.x, milli(p.y + up)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, GenerateError, InstanceKind, MAX_ROBOTS, MIN_ROBOTS};
    use crate::geometry::Polygon;
    use crate::input::{parse_problem, to_toml, UNBOUNDED_MM as UNBOUNDED};
    use std::path::Path;

    const SIZES: [usize; 6] = [2, 3, 6, 10, 50, 100];

    fn round_trip(p: &Problem) -> Problem {
        let text = to_toml(p);
        parse_problem(Path::new("generated.toml"), &text)
            .unwrap_or_else(|e| panic!("{} does not read back: {e}\n{text}", p.name))
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
    }

    fn close_points(a: Point, b: Point) -> bool {
        close(a.x, b.x) && close(a.y, b.y)
    }

    fn close_robots(a: &Robot, b: &Robot) -> bool {
        a.name == b.name
            && a.pivot_separations.len() == b.pivot_separations.len()
            && a.pivot_separations
                .iter()
                .zip(&b.pivot_separations)
                .all(|(x, y)| close(*x, *y))
            && close(a.tumble_length, b.tumble_length)
            && close(a.footprint.length, b.footprint.length)
            && close(a.footprint.width, b.footprint.width)
    }

    fn close_intervals(a: Interval, b: Interval) -> bool {
        close(a.min, b.min) && close(a.max, b.max)
    }

    /// Equality within float tolerance.
    fn same(a: &Problem, b: &Problem) -> bool {
        let slots = a.slots.len() == b.slots.len()
            && a.slots.iter().zip(&b.slots).all(|(x, y)| {
                x.name == y.name
                    && match (&x.robot, &y.robot) {
                        (Some(r), Some(s)) => close_robots(r, s),
                        (None, None) => true,
                        _ => false,
                    }
                    && match (x.start, y.start) {
                        (Some(p), Some(q)) => close_points(p, q),
                        (None, None) => true,
                        _ => false,
                    }
            });
        let inventory = a.inventory.len() == b.inventory.len()
            && a.inventory
                .iter()
                .zip(&b.inventory)
                .all(|(x, y)| x.count == y.count && close_robots(&x.prototype, &y.prototype));
        let region = match (a.start_region, b.start_region) {
            (
                Some(StartRegion::Rectangle { min, max }),
                Some(StartRegion::Rectangle { min: m2, max: x2 }),
            ) => close_points(min, m2) && close_points(max, x2),
            (
                Some(StartRegion::Segment { from, to }),
                Some(StartRegion::Segment { from: f2, to: t2 }),
            ) => close_points(from, f2) && close_points(to, t2),
            (None, None) => true,
            _ => false,
        };
        let targets = match (&a.targets, &b.targets) {
            (Targets::Points(p), Targets::Points(q)) => {
                p.len() == q.len() && p.iter().zip(q).all(|(x, y)| close_points(*x, *y))
            }
            (Targets::Pattern(p), Targets::Pattern(q)) => {
                p.shape == q.shape
                    && close_intervals(p.radius, q.radius)
                    && close_intervals(p.centre.x, q.centre.x)
                    && close_intervals(p.centre.y, q.centre.y)
                    && close_intervals(p.rotation_deg, q.rotation_deg)
            }
            _ => false,
        };
        let final_place = match (a.final_place, b.final_place) {
            (Some(p), Some(q)) => close_points(p, q),
            (None, None) => true,
            _ => false,
        };
        let (la, lb) = (a.limits, b.limits);
        let limits = close(la.sweep_min_deg, lb.sweep_min_deg)
            && close(la.sweep_max_deg, lb.sweep_max_deg)
            && la.turn_in_place == lb.turn_in_place
            && close(la.step_rate_hz, lb.step_rate_hz)
            && close(la.field_mt, lb.field_mt)
            && close(la.lift_elevation_deg, lb.lift_elevation_deg)
            && close(la.min_distance_mm, lb.min_distance_mm);
        a.name == b.name
            && a.description == b.description
            && a.planner == b.planner
            && close(a.workspace.width, b.workspace.width)
            && close(a.workspace.height, b.workspace.height)
            && slots
            && inventory
            && close(a.heading_deg, b.heading_deg)
            && region
            && targets
            && a.assignment == b.assignment
            && final_place
            && a.obstacles == b.obstacles
            && limits
            && a.coils == b.coils
    }

    /// What validation does not check but a generated instance promises.
    fn check_spacing(p: &Problem) {
        let r = p.limits.min_distance_mm;
        let apart = |pts: &[Point], what: &str| {
            for i in 0..pts.len() {
                assert!(
                    p.workspace.contains(pts[i], 5.0),
                    "{}: {what} {i} at {:?} is too near a wall",
                    p.name,
                    pts[i]
                );
                for j in i + 1..pts.len() {
                    let d = (pts[i] - pts[j]).norm();
                    assert!(
                        d >= r && d > 0.0,
                        "{}: {what} {i} and {j} {d} mm apart",
                        p.name
                    );
                }
            }
        };
        if let Some(starts) = p.given_starts() {
            apart(&starts, "start");
        }
        match &p.targets {
            Targets::Points(points) => {
                apart(points, "target");
                if let Some(place) = p.final_place {
                    let shift = place - centroid(points);
                    let finals: Vec<Point> = points.iter().map(|q| q + shift).collect();
                    apart(&finals, "final target");
                }
            }
            Targets::Pattern(pat) => {
                let spacing = pat.radius.min * unit_spacing(pat.shape.vertex_count());
                assert!(spacing >= r, "{}: vertices {spacing} mm apart", p.name);
            }
        }
        if let Some(StartRegion::Rectangle { min, max }) = p.start_region {
            assert!(min.x < max.x && min.y < max.y);
        }
    }

    #[test]
    fn same_seed_same_problem() {
        for kind in InstanceKind::PATTERNS {
            for n in SIZES {
                assert_eq!(generate(kind, n, 7).unwrap(), generate(kind, n, 7).unwrap());
            }
        }
    }

    #[test]
    fn different_seeds_differ() {
        for kind in InstanceKind::PATTERNS {
            for n in SIZES {
                let a = generate(kind, n, 1).unwrap();
                let b = generate(kind, n, 2).unwrap();
                assert_ne!(a.name, b.name);
                // Beyond the name: the geometry differs.
                let strip = |mut p: Problem| {
                    p.name.clear();
                    p.description.clear();
                    p
                };
                assert_ne!(strip(a), strip(b), "{kind} n = {n}");
            }
        }
    }

    #[test]
    fn instances_read_back_equal_and_valid() {
        for kind in InstanceKind::PATTERNS {
            for n in SIZES {
                for seed in [0u64, 1, 42, u64::MAX] {
                    let p = generate(kind, n, seed).unwrap();
                    assert_eq!(p.slots.len(), n);
                    assert_eq!(p.targets.len(), n);
                    check_spacing(&p);
                    let back = round_trip(&p);
                    assert!(same(&p, &back), "{}: read back differs", p.name);
                    // The numbers are written in round-trip form, so it is in fact exact.
                    assert_eq!(p, back);
                }
            }
        }
    }

    #[test]
    fn many_seeds_stay_valid() {
        for kind in InstanceKind::PATTERNS {
            let sizes = (MIN_ROBOTS..=100).chain([101, 250, MAX_ROBOTS]);
            for n in sizes {
                for seed in 0..if n <= 100 { 3u64 } else { 1 } {
                    let p = generate(kind, n, seed).unwrap();
                    check_spacing(&p);
                    round_trip(&p);
                }
            }
        }
    }

    #[test]
    fn kinds_and_counts() {
        assert_eq!(
            generate(InstanceKind::Designed, 1, 0),
            Err(GenerateError::RobotCount(1))
        );
        assert_eq!(
            generate(InstanceKind::Given, MAX_ROBOTS + 1, 0),
            Err(GenerateError::RobotCount(MAX_ROBOTS + 1))
        );
        let d = generate(InstanceKind::Designed, 6, 3).unwrap();
        assert!(matches!(d.targets, Targets::Pattern(_)));
        assert!(d.final_place.is_some() && d.start_region.is_some());
        let stock: usize = d.inventory.iter().map(|i| i.count).sum();
        assert!(stock >= 6);
        let g = generate(InstanceKind::Given, 10, 3).unwrap();
        let seps: Vec<f64> = g
            .given_robots()
            .unwrap()
            .iter()
            .map(|r| r.primary_separation())
            .collect();
        assert_eq!(&seps[..5], &[3.0, 5.0, 7.0, 9.0, 3.0]);
        assert!(matches!(g.targets, Targets::Points(_)));
    }

    #[test]
    fn writes_other_problems_too() {
        let mut p = generate(InstanceKind::Given, 4, 9).unwrap();
        p.planner = Some("relaxed".into());
        p.description = "quote \" and backslash \\".into();
        p.start_region = Some(StartRegion::Segment {
            from: Point::new(-10.0, -50.0),
            to: Point::new(10.0, -50.0),
        });
        p.slots[0].robot.as_mut().unwrap().pivot_separations = vec![3.0, 7.5];
        p.obstacles.push(crate::problem::Obstacle {
            name: "post".into(),
            polygon: Polygon::new(vec![
                Point::new(40.0, 40.0),
                Point::new(50.0, 40.0),
                Point::new(50.0, 50.0),
            ]),
        });
        p.coils.current_limit_a = 4.0;
        p.coils.axes[2].turns = 400.0;
        p.assignment = Assignment::Fixed;
        if let Targets::Pattern(pat) = &mut p.targets {
            pat.centre = Region2 {
                x: Interval {
                    min: -UNBOUNDED,
                    max: UNBOUNDED,
                },
                y: Interval {
                    min: -UNBOUNDED,
                    max: UNBOUNDED,
                },
            };
        }
        assert_eq!(round_trip(&p), p);
        let mut q = generate(InstanceKind::Designed, 10, 9).unwrap();
        q.slots[2].name = "x".into();
        q.inventory[0].prototype.pivot_separations = vec![3.0, 7.0];
        q.inventory[0].prototype.name = inventory_label(&[3.0, 7.0]);
        assert_eq!(round_trip(&q), q);
    }
}
