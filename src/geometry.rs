//! Planar geometry: polygons, segments, rectangles.

use nalgebra::Vector2;

/// A point or displacement in the workspace plane (mm), or in the (A, B) unit plane.
pub type Point = Vector2<f64>;

/// z-component of (b - a) x (c - a).
pub fn cross(a: Point, b: Point, c: Point) -> f64 {
    (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
}

/// Whether closed segments [a, b] and [c, d] share a point.
pub fn segments_intersect(a: Point, b: Point, c: Point, d: Point) -> bool {
    let on_segment = |p: Point, q: Point, r: Point| {
        r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    let d1 = cross(c, d, a);
    let d2 = cross(c, d, b);
    let d3 = cross(a, b, c);
    let d4 = cross(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(c, d, a))
        || (d2 == 0.0 && on_segment(c, d, b))
        || (d3 == 0.0 && on_segment(a, b, c))
        || (d4 == 0.0 && on_segment(a, b, d))
}

/// Distance from `p` to the segment [a, b].
pub fn point_segment_distance(p: Point, a: Point, b: Point) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + t * ab - p).norm()
}

/// A simple polygon (vertices in order, either orientation, not closed).
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    pub vertices: Vec<Point>,
}

impl Polygon {
    pub fn new(vertices: Vec<Point>) -> Self {
        Polygon { vertices }
    }

    /// Bounding box: (lower-left, upper-right).
    pub fn bounds(&self) -> (Point, Point) {
        bounding_box(&self.vertices)
    }

    /// Edges as (start, end) pairs, the last closing the loop.
    pub fn edges(&self) -> impl Iterator<Item = (Point, Point)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// Signed area (positive when counter-clockwise).
    pub fn signed_area(&self) -> f64 {
        0.5 * self
            .edges()
            .map(|(a, b)| a.x * b.y - b.x * a.y)
            .sum::<f64>()
    }

    /// The first pair of edges (by index) that cross, if any; adjacent edges may only share
    /// their common vertex.
    pub fn self_intersection(&self) -> Option<(usize, usize)> {
        let n = self.vertices.len();
        let edges: Vec<_> = self.edges().collect();
        for i in 0..n {
            for j in i + 1..n {
                let adjacent = j == i + 1 || (i == 0 && j == n - 1);
                let (a, b) = edges[i];
                let (c, d) = edges[j];
                if adjacent {
                    // Adjacent edges overlap only if they fold back onto each other.
                    let (shared, p, q) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                    if cross(shared, p, q) == 0.0 && (p - shared).dot(&(q - shared)) > 0.0 {
                        return Some((i, j));
                    }
                } else if segments_intersect(a, b, c, d) {
                    return Some((i, j));
                }
            }
        }
        None
    }

    /// Whether `p` lies inside or on the boundary.
    pub fn contains(&self, p: Point) -> bool {
        if self
            .edges()
            .any(|(a, b)| point_segment_distance(p, a, b) <= 1e-12)
        {
            return true;
        }
        let mut inside = false;
        for (a, b) in self.edges() {
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x > p.x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Distance from `p` to the polygon's boundary (zero on it).
    pub fn boundary_distance(&self, p: Point) -> f64 {
        self.edges()
            .map(|(a, b)| point_segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Distance between two simple polygons (zero when they overlap).
    pub fn distance(&self, other: &Polygon) -> f64 {
        if self.overlaps(other) {
            return 0.0;
        }
        let one_way = |p: &Polygon, q: &Polygon| {
            p.vertices
                .iter()
                .flat_map(|&v| q.edges().map(move |(x, y)| point_segment_distance(v, x, y)))
                .fold(f64::INFINITY, f64::min)
        };
        one_way(self, other).min(one_way(other, self))
    }

    /// Distance from `p` to the polygon (zero inside or on it).
    pub fn point_distance(&self, p: Point) -> f64 {
        if self.contains(p) {
            0.0
        } else {
            self.boundary_distance(p)
        }
    }

    /// Whether two simple polygons overlap (share any point).
    pub fn overlaps(&self, other: &Polygon) -> bool {
        self.edges()
            .any(|(a, b)| other.edges().any(|(c, d)| segments_intersect(a, b, c, d)))
            || self.vertices.first().is_some_and(|&v| other.contains(v))
            || other.vertices.first().is_some_and(|&v| self.contains(v))
    }
}

/// The corners of a `length` x `width` rectangle centred at `centre`, long side along `heading_deg`.
pub fn rectangle(centre: Point, length: f64, width: f64, heading_deg: f64) -> Polygon {
    let u = crate::sim::heading_vector(heading_deg) * (length / 2.0);
    let v = crate::sim::heading_vector(heading_deg + 90.0) * (width / 2.0);
    Polygon::new(vec![
        centre + u + v,
        centre - u + v,
        centre - u - v,
        centre + u - v,
    ])
}

/// Bounding box of `points`: (lower-left, upper-right); infinite bounds for none.
pub fn bounding_box(points: &[Point]) -> (Point, Point) {
    points.iter().fold(
        (
            Point::repeat(f64::INFINITY),
            Point::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    )
}
