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
    let u = heading_vector(heading_deg) * (length / 2.0);
    let v = heading_vector(heading_deg + 90.0) * (width / 2.0);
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

/// Buffers of [`close_pairs`], kept from one call to the next.
#[derive(Debug, Default)]
pub(crate) struct Cells {
    /// Where each cell's robots start in `members` (one more entry than cells).
    first: Vec<usize>,
    /// Robots by cell, in index order within a cell.
    members: Vec<usize>,
    /// Each robot's cell.
    cell_of: Vec<usize>,
    /// Where the next robot of each cell goes while `members` is filled.
    next: Vec<usize>,
}

/// Pairs of robots closer than `window`, found on a grid of cells at least `window` wide (a
/// pair that close lies in one cell or in two neighbouring ones): calls `close(i, j, d)` for
/// each such pair, `window` shrinking to what it returns. At most about a cell per robot.
pub(crate) fn close_pairs(
    pos: &[Point],
    cells: &mut Cells,
    mut window: f64,
    mut close: impl FnMut(usize, usize, f64) -> f64,
) {
    let n = pos.len();
    let (lo, hi) = bounding_box(pos);
    let span = hi - lo;
    // Cells per axis: `window` wide, fewer where that would make more than one per robot; one
    // cell where the positions are not finite.
    let most = n + 16;
    let mut width = window.max(1e-9);
    let count = |w: f64, s: f64| (s / w).floor() + 1.0;
    if !(span.x.is_finite() && span.y.is_finite()) {
        width = f64::INFINITY;
    } else {
        while count(width, span.x) * count(width, span.y) > most as f64 {
            width *= 2.0;
        }
    }
    let (nx, ny) = if width.is_finite() {
        (count(width, span.x) as usize, count(width, span.y) as usize)
    } else {
        (1, 1)
    };
    let cell = |p: Point| -> usize {
        if nx * ny == 1 {
            return 0;
        }
        let cx = (((p.x - lo.x) / width) as usize).min(nx - 1);
        let cy = (((p.y - lo.y) / width) as usize).min(ny - 1);
        cy * nx + cx
    };
    // Robots by cell (a counting sort, so index order within each cell).
    cells.first.clear();
    cells.first.resize(nx * ny + 1, 0);
    cells.cell_of.clear();
    cells.cell_of.extend(pos.iter().map(|&p| cell(p)));
    for &c in &cells.cell_of {
        cells.first[c + 1] += 1;
    }
    for c in 0..nx * ny {
        cells.first[c + 1] += cells.first[c];
    }
    cells.members.clear();
    cells.members.resize(n, 0);
    cells.next.clear();
    cells.next.extend_from_slice(&cells.first[..nx * ny]);
    for (i, &c) in cells.cell_of.iter().enumerate() {
        cells.members[cells.next[c]] = i;
        cells.next[c] += 1;
    }
    let Cells { first, members, .. } = &*cells;
    let in_cell = |c: usize| &members[first[c]..first[c + 1]];
    for cy in 0..ny {
        for cx in 0..nx {
            let here = in_cell(cy * nx + cx);
            if here.is_empty() {
                continue;
            }
            // This cell's own pairs, then those with the neighbours after it (right, and the
            // row above from left to right): each neighbouring pair of cells once.
            let after = [(1, 0), (-1, 1), (0, 1), (1, 1)].into_iter().filter_map(
                |(dx, dy): (isize, isize)| {
                    let (x, y) = (cx as isize + dx, cy as isize + dy);
                    (x >= 0 && (x as usize) < nx && (y as usize) < ny)
                        .then(|| y as usize * nx + x as usize)
                },
            );
            for (k, &i) in here.iter().enumerate() {
                for &j in &here[k + 1..] {
                    let d = (pos[i] - pos[j]).norm();
                    if d <= window {
                        window = close(i.min(j), i.max(j), d);
                    }
                }
            }
            for other in after {
                for &i in here {
                    for &j in in_cell(other) {
                        let d = (pos[i] - pos[j]).norm();
                        if d <= window {
                            window = close(i.min(j), i.max(j), d);
                        }
                    }
                }
            }
        }
    }
}

/// Unit vector u(phi) of a heading in degrees.
pub fn heading_vector(heading_deg: f64) -> Point {
    let (s, c) = heading_deg.to_radians().sin_cos();
    Point::new(c, s)
}

/// Rotate `v` counter-clockwise by `angle_deg`.
pub fn rotate(v: Point, angle_deg: f64) -> Point {
    let (s, c) = angle_deg.to_radians().sin_cos();
    Point::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_grid_finds_every_pair_within_the_window_as_comparing_all_would() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut cells = Cells::default();
        for case in 0..200 {
            let n = rng.gen_range(0..60);
            let spread = [1.0, 30.0, 500.0][case % 3];
            let mut pos: Vec<Point> = (0..n)
                .map(|_| Point::new(rng.gen_range(-spread..spread), rng.gen_range(0.0..spread)))
                .collect();
            // Some on one line, some on one spot.
            if case % 5 == 0 && n > 2 {
                pos[1] = pos[0];
                pos[2].y = pos[0].y;
            }
            let window = [0.0, 3.0, 11.0, f64::INFINITY][case % 4];
            let mut found = Vec::new();
            close_pairs(&pos, &mut cells, window, |i, j, d| {
                found.push((i, j, d));
                window
            });
            found.sort_by_key(|&(i, j, _)| (i, j));
            let mut all = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    let d = (pos[i] - pos[j]).norm();
                    if d <= window {
                        all.push((i, j, d));
                    }
                }
            }
            let pairs =
                |v: &[(usize, usize, f64)]| v.iter().map(|&(i, j, _)| (i, j)).collect::<Vec<_>>();
            assert_eq!(
                pairs(&found),
                pairs(&all),
                "case {case}: n = {n}, window {window}"
            );
            for (a, b) in found.iter().zip(&all) {
                assert!(
                    (a.2 - b.2).abs() <= 1e-12,
                    "case {case}: {} against {}",
                    a.2,
                    b.2
                );
            }
        }
    }
}
