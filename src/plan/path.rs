//! Paths in the pivot-displacement plane (A space) that keep robots apart.
//!
//! Robots i and j with separations s_i != s_j come closer than r while pivot walking exactly
//! when A enters the disc of centre `-(p_i - p_j) / (s_i - s_j)` and radius `r / |s_i - s_j|`
//! (MODEL.md). A straight walk is used when it misses every disc; otherwise the shortest path
//! through the corners of polygons circumscribing the discs.

use crate::geometry::point_segment_distance;
use crate::geometry::Point;
use pathfinding::directed::dijkstra::dijkstra;

/// A forbidden disc in A space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    pub centre: Point,
    pub radius: f64,
}

/// The forbidden discs of robots with separations `seps` and starts `starts` keeping centre
/// distance `r`, each widened by `margin` (A units).
pub fn discs(seps: &[f64], starts: &[Point], r: f64, margin: f64) -> Vec<Disc> {
    let mut out = Vec::new();
    if r <= 0.0 {
        return out;
    }
    for i in 0..seps.len() {
        for j in i + 1..seps.len() {
            let ds = seps[i] - seps[j];
            if ds.abs() < 1e-12 {
                continue;
            }
            out.push(Disc {
                centre: -(starts[i] - starts[j]) / ds,
                radius: r / ds.abs() + margin,
            });
        }
    }
    out
}

fn clear(a: Point, b: Point, discs: &[Disc]) -> bool {
    discs
        .iter()
        .all(|d| point_segment_distance(d.centre, a, b) >= d.radius - 1e-12)
}

const SIDES: usize = 12;

/// Waypoints from the origin to `goal` (the origin excluded, `goal` last) avoiding `discs`,
/// through corners where `allowed` holds (a convex set, such as the box that keeps every robot
/// inside the workspace, so that the segments between them stay in it too); `None` when the
/// ends lie in a disc or no such path exists.
pub fn waypoints(
    goal: Point,
    discs: &[Disc],
    allowed: impl Fn(Point) -> bool,
) -> Option<Vec<Point>> {
    let start = Point::zeros();
    let inside = |p: Point| {
        discs
            .iter()
            .any(|d| (p - d.centre).norm() < d.radius - 1e-9)
    };
    if inside(start) || inside(goal) {
        return None;
    }
    if clear(start, goal, discs) {
        return Some(vec![goal]);
    }
    // Circumscribed polygons, slightly enlarged, so their corners and edges lie outside.
    let grow = 1.0 / (std::f64::consts::PI / SIDES as f64).cos() * (1.0 + 1e-6);
    let mut nodes = vec![start, goal];
    for d in discs {
        for k in 0..SIDES {
            let ang = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / SIDES as f64;
            let p = d.centre + d.radius * grow * Point::new(ang.cos(), ang.sin());
            if !inside(p) && allowed(p) {
                nodes.push(p);
            }
        }
    }
    let cost = |a: Point, b: Point| ((a - b).norm() * 1e9).round() as u64;
    let (path, _) = dijkstra(
        &0usize,
        |&i| {
            let here = nodes[i];
            (0..nodes.len())
                .filter(move |&j| j != i)
                .filter(|&j| clear(here, nodes[j], discs))
                .map(|j| (j, cost(here, nodes[j])))
                .collect::<Vec<_>>()
        },
        |&i| i == 1,
    )?;
    Some(path.into_iter().skip(1).map(|i| nodes[i]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_when_clear_detour_when_blocked() {
        let d = [Disc {
            centre: Point::new(5.0, 0.0),
            radius: 1.0,
        }];
        assert_eq!(
            waypoints(Point::new(0.0, 5.0), &d, |_| true).unwrap(),
            vec![Point::new(0.0, 5.0)]
        );
        let path = waypoints(Point::new(10.0, 0.0), &d, |_| true).unwrap();
        assert!(path.len() >= 2);
        let mut prev = Point::zeros();
        let mut length = 0.0;
        for &p in &path {
            assert!(clear(prev, p, &d));
            length += (p - prev).norm();
            prev = p;
        }
        assert!((prev - Point::new(10.0, 0.0)).norm() < 1e-12);
        // Within a few per cent of the true shortest path around the disc.
        let shortest = 2.0 * (25.0f64 - 1.0).sqrt() + 2.0 * (1.0f64 / 5.0).asin();
        assert!(length < shortest * 1.05, "{length} vs {shortest}");
    }

    #[test]
    fn a_goal_inside_a_disc_has_no_path() {
        let d = [Disc {
            centre: Point::new(5.0, 0.0),
            radius: 1.0,
        }];
        assert!(waypoints(Point::new(5.2, 0.0), &d, |_| true).is_none());
    }

    #[test]
    fn corners_outside_the_allowed_set_are_not_taken() {
        let d = [Disc {
            centre: Point::new(5.0, 0.0),
            radius: 1.0,
        }];
        let goal = Point::new(10.0, 0.0);
        // Either side is as short; with the upper half closed the path goes below.
        let below = waypoints(goal, &d, |p| p.y <= 1e-9).unwrap();
        assert!(below.len() >= 2);
        assert!(below.iter().all(|p| p.y <= 1e-9), "{below:?}");
        // A band too thin to pass the disc leaves no path.
        assert!(waypoints(goal, &d, |p| p.y.abs() <= 0.5).is_none());
    }
}
