//! Shortest paths in the plane around open discs, for lower bounds.
//!
//! A shortest path that stays outside a set of open discs is made of straight segments tangent
//! to the discs (or ending at its end points) and arcs of the discs' circles. The visibility
//! graph of those tangent points holds it, so Dijkstra on that graph finds its length. Every
//! tolerance here errs towards a shorter answer: discs are dropped and edges kept when in doubt.

use crate::geometry::{point_segment_distance, Point};
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::TAU;

/// Most discs the graph is built on; beyond it the discs nearest the segment from `from` to
/// `to` are kept (dropping a disc never lengthens the shortest path).
pub(crate) const MAX_DETOUR_DISCS: usize = 60;

/// Tolerance of the geometric tests, relative to the largest coordinate.
const REL_TOL: f64 = 1e-9;

/// The length of the shortest path from `from` to `to` in the plane that stays outside every
/// open disc (centre, radius) of `discs`, or a lower bound on it: never more than the true length.
///
/// Discs with a non-finite or non-positive radius or a non-finite centre, discs holding `from`
/// or `to` (or within the tolerance of doing so), discs inside another disc and discs beyond
/// [`MAX_DETOUR_DISCS`] are dropped. When `to` cannot be reached, the straight distance is
/// returned. The answer is never less than the straight distance.
pub(crate) fn shortest_path_around_discs(from: Point, to: Point, discs: &[(Point, f64)]) -> f64 {
    let straight = (to - from).norm();
    if !straight.is_finite() {
        return straight;
    }
    let finite = |p: Point| p.x.is_finite() && p.y.is_finite();
    let mut valid: Vec<(Point, f64)> = discs
        .iter()
        .copied()
        .filter(|&(c, r)| finite(c) && r.is_finite() && r > 0.0)
        .collect();
    let scale = valid
        .iter()
        .fold(from.amax().max(to.amax()), |s, &(c, r)| s.max(c.amax() + r));
    if !(scale > 0.0 && scale.is_finite()) {
        return straight;
    }
    let tol = REL_TOL * scale;
    valid.retain(|&(c, r)| (from - c).norm() > r + tol && (to - c).norm() > r + tol);
    // Largest first, so that a disc is dropped when it lies in one kept before it.
    valid.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut kept: Vec<(Point, f64)> = Vec::with_capacity(valid.len());
    for (c, r) in valid {
        if !kept.iter().any(|&(c2, r2)| (c - c2).norm() + r <= r2 + tol) {
            kept.push((c, r));
        }
    }
    if kept.len() > MAX_DETOUR_DISCS {
        let gap = |&(c, r): &(Point, f64)| point_segment_distance(c, from, to) - r;
        kept.sort_by(|a, b| gap(a).total_cmp(&gap(b)));
        kept.truncate(MAX_DETOUR_DISCS);
    }
    let graph = Graph {
        discs: kept,
        tol,
        nodes: vec![from, to],
        edges: vec![Vec::new(), Vec::new()],
        on_circle: Vec::new(),
    };
    if graph.segment_free(from, to) {
        return straight;
    }
    let length = graph.build().dijkstra(0, 1);
    if length.is_finite() {
        length.max(straight)
    } else {
        straight
    }
}

/// The visibility graph: nodes are `from` (0), `to` (1) and tangent points on the circles.
struct Graph {
    discs: Vec<(Point, f64)>,
    tol: f64,
    nodes: Vec<Point>,
    /// Undirected edges with their lengths, both ways.
    edges: Vec<Vec<(usize, f64)>>,
    /// Per disc: its nodes as (angle about the centre, node).
    on_circle: Vec<Vec<(f64, usize)>>,
}

impl Graph {
    /// Whether the segment [a, b] misses every disc's open interior (within the tolerance).
    fn segment_free(&self, a: Point, b: Point) -> bool {
        self.discs
            .iter()
            .all(|&(c, r)| point_segment_distance(c, a, b) >= r - self.tol)
    }

    /// A node at `p` on disc `k`'s circle, unless `p` lies clearly inside another disc.
    fn add_point(&mut self, p: Point, k: usize) -> Option<usize> {
        let inside = self
            .discs
            .iter()
            .enumerate()
            .any(|(j, &(c, r))| j != k && (p - c).norm() < r - self.tol);
        if inside || !(p.x.is_finite() && p.y.is_finite()) {
            return None;
        }
        let id = self.nodes.len();
        self.nodes.push(p);
        self.edges.push(Vec::new());
        let c = self.discs[k].0;
        self.on_circle[k].push(((p.y - c.y).atan2(p.x - c.x), id));
        Some(id)
    }

    fn add_edge(&mut self, a: usize, b: usize, length: f64) {
        self.edges[a].push((b, length));
        self.edges[b].push((a, length));
    }

    /// The segment edge between nodes a and b, when it is free.
    fn add_segment(&mut self, a: Option<usize>, b: Option<usize>) {
        if let (Some(a), Some(b)) = (a, b) {
            let (p, q) = (self.nodes[a], self.nodes[b]);
            if self.segment_free(p, q) {
                self.add_edge(a, b, (q - p).norm());
            }
        }
    }

    /// Whether the arc of disc `k`'s circle from angle `start` counter-clockwise by `span`
    /// misses every other disc's open interior (within the tolerance).
    fn arc_free(&self, k: usize, start: f64, span: f64) -> bool {
        if span <= 0.0 {
            return true;
        }
        let (ck, rk) = self.discs[k];
        self.discs.iter().enumerate().all(|(j, &(cj, rj))| {
            let d = (cj - ck).norm();
            if j == k || d >= rk + rj - self.tol || d <= 0.0 {
                return true;
            }
            // Disc j's interior meets the circle in the angles within `half` of `dir`.
            let cos = ((d * d + rk * rk - rj * rj) / (2.0 * d * rk)).clamp(-1.0, 1.0);
            let half = cos.acos() - self.tol / rk;
            if half.is_nan() || half <= 0.0 {
                return true;
            }
            let dir = (cj.y - ck.y).atan2(cj.x - ck.x);
            let s = (dir - half - start).rem_euclid(TAU);
            !(s < span || s + 2.0 * half > TAU)
        })
    }

    /// Adds the tangent points, segments and arcs.
    fn build(mut self) -> Self {
        let n = self.discs.len();
        self.on_circle = vec![Vec::new(); n];
        // Tangents from `from` and `to`.
        for end in [0, 1] {
            let p = self.nodes[end];
            for k in 0..n {
                let (c, r) = self.discs[k];
                let d = (p - c).norm();
                let u = (p - c) / d;
                let beta = (r / d).min(1.0).acos();
                for sign in [1.0, -1.0] {
                    let t = self.add_point(c + r * rotate(u, sign * beta), k);
                    self.add_segment(Some(end), t);
                }
            }
        }
        // Bitangents: outer always (no disc lies in another), inner when the discs are apart
        // or touch (within the tolerance; they then meet where the discs touch).
        for i in 0..n {
            for j in i + 1..n {
                let ((ci, ri), (cj, rj)) = (self.discs[i], self.discs[j]);
                let d = (cj - ci).norm();
                if d.is_nan() || d <= 0.0 {
                    continue;
                }
                let u = (cj - ci) / d;
                let outer = ((ri - rj) / d).clamp(-1.0, 1.0).acos();
                for sign in [1.0, -1.0] {
                    let m = rotate(u, sign * outer);
                    let a = self.add_point(ci + ri * m, i);
                    let b = self.add_point(cj + rj * m, j);
                    self.add_segment(a, b);
                }
                if d >= ri + rj - self.tol {
                    let inner = ((ri + rj) / d).min(1.0).acos();
                    for sign in [1.0, -1.0] {
                        let m = rotate(u, sign * inner);
                        let a = self.add_point(ci + ri * m, i);
                        let b = self.add_point(cj - rj * m, j);
                        self.add_segment(a, b);
                    }
                }
            }
        }
        // Arcs between angular neighbours on each circle.
        for k in 0..n {
            let mut around = std::mem::take(&mut self.on_circle[k]);
            around.sort_by(|a, b| a.0.total_cmp(&b.0));
            let m = around.len();
            if m >= 2 {
                for idx in 0..m {
                    let (start, a) = around[idx];
                    let (end, b) = around[(idx + 1) % m];
                    let span = if idx + 1 == m {
                        end + TAU - start
                    } else {
                        end - start
                    };
                    if self.arc_free(k, start, span) {
                        self.add_edge(a, b, self.discs[k].1 * span);
                    }
                }
            }
            self.on_circle[k] = around;
        }
        self
    }

    /// The length of the shortest path from node `source` to node `target` (infinite when it
    /// cannot be reached).
    fn dijkstra(&self, source: usize, target: usize) -> f64 {
        let mut dist = vec![f64::INFINITY; self.nodes.len()];
        let mut heap = BinaryHeap::new();
        dist[source] = 0.0;
        heap.push(Entry(0.0, source));
        while let Some(Entry(d, v)) = heap.pop() {
            if v == target {
                return d;
            }
            if d > dist[v] {
                continue;
            }
            for &(w, length) in &self.edges[v] {
                let next = d + length;
                if next < dist[w] {
                    dist[w] = next;
                    heap.push(Entry(next, w));
                }
            }
        }
        dist[target]
    }
}

/// `u` turned counter-clockwise by `angle`.
fn rotate(u: Point, angle: f64) -> Point {
    let (sin, cos) = angle.sin_cos();
    Point::new(u.x * cos - u.y * sin, u.x * sin + u.y * cos)
}

/// A heap entry ordered by least distance first.
struct Entry(f64, usize);

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn p(x: f64, y: f64) -> Point {
        Point::new(x, y)
    }

    fn close(got: f64, want: f64) {
        assert!(
            (got - want).abs() <= 1e-9 * want.abs().max(1.0),
            "got {got}, want {want}"
        );
    }

    /// The length of a polyline, after checking that it misses every open disc.
    fn feasible_length(path: &[Point], discs: &[(Point, f64)]) -> f64 {
        let mut length = 0.0;
        for w in path.windows(2) {
            for &(c, r) in discs {
                assert!(
                    point_segment_distance(c, w[0], w[1]) >= r,
                    "hand-built path {:?} -> {:?} enters the disc {c:?}, {r}",
                    w[0],
                    w[1]
                );
            }
            length += (w[1] - w[0]).norm();
        }
        length
    }

    /// Checks straight <= result <= the hand-built feasible path's length, and returns result.
    fn between(path: &[Point], discs: &[(Point, f64)]) -> f64 {
        let (from, to) = (path[0], path[path.len() - 1]);
        let got = shortest_path_around_discs(from, to, discs);
        let straight = (to - from).norm();
        let upper = feasible_length(path, discs);
        assert!(got >= straight - 1e-12, "{got} < straight {straight}");
        assert!(got <= upper + 1e-12, "{got} > feasible {upper}");
        got
    }

    /// The shortest path from `a` to `b` around one disc on a given side: two tangents and the
    /// arc between their points, `angle` being the angle at the centre from `a` to `b` the way
    /// the path goes.
    fn around_one(a: Point, b: Point, (c, r): (Point, f64), angle: f64) -> f64 {
        let (da, db) = ((a - c).norm(), (b - c).norm());
        let arc = angle - (r / da).acos() - (r / db).acos();
        assert!(arc >= 0.0);
        (da * da - r * r).sqrt() + (db * db - r * r).sqrt() + r * arc
    }

    #[test]
    fn no_discs_is_straight() {
        close(
            shortest_path_around_discs(p(1.0, 2.0), p(4.0, 6.0), &[]),
            5.0,
        );
    }

    #[test]
    fn disc_off_the_segment_is_straight() {
        let discs = [(p(0.0, 2.0), 1.0)];
        close(
            shortest_path_around_discs(p(-3.0, 0.0), p(3.0, 0.0), &discs),
            6.0,
        );
    }

    #[test]
    fn one_disc_on_the_segment() {
        let discs = [(p(0.0, 0.0), 1.0)];
        let got = shortest_path_around_discs(p(-3.0, 0.0), p(3.0, 0.0), &discs);
        close(got, 2.0 * 8f64.sqrt() + (PI - 2.0 * (1.0f64 / 3.0).acos()));
        between(&[p(-3.0, 0.0), p(0.0, 1.5), p(3.0, 0.0)], &discs);
    }

    #[test]
    fn order_change_example() {
        // The middle disc lies in the big one and is dropped; the right one overlaps the big
        // one and touches the tangent from the origin to it, so it does not lengthen the path.
        let discs = [
            (p(-7.5, 0.0), 5.5),
            (p(-5.0, 0.0), 11.0 / 6.0),
            (p(-3.75, 0.0), 2.75),
        ];
        let got = shortest_path_around_discs(p(0.0, 0.0), p(-14.0, 0.0), &discs);
        let want = (7.5f64 * 7.5 - 5.5 * 5.5).sqrt()
            + (6.5f64 * 6.5 - 5.5 * 5.5).sqrt()
            + 5.5 * (PI - (5.5f64 / 7.5).acos() - (5.5f64 / 6.5).acos());
        close(got, want);
        close(got, around_one(p(0.0, 0.0), p(-14.0, 0.0), discs[0], PI));
        assert!((got - 18.6).abs() < 0.05);
    }

    #[test]
    fn two_discs_side_by_side() {
        // Over both: tangent, arc, the top outer bitangent, arc, tangent.
        let discs = [(p(-1.5, 0.0), 1.0), (p(1.5, 0.0), 1.0)];
        let beta = (1.0f64 / 3.5).acos();
        let want = 2.0 * (3.5f64 * 3.5 - 1.0).sqrt() + 2.0 * (PI / 2.0 - beta) + 3.0;
        let path = [p(-5.0, 0.0), p(-2.5, 1.5), p(2.5, 1.5), p(5.0, 0.0)];
        close(between(&path, &discs), want);
    }

    #[test]
    fn staggered_discs_take_the_inner_bitangent() {
        // Under the left disc and over the right one; by symmetry about the origin the inner
        // bitangent passes through it.
        let discs = [(p(-1.5, 0.6), 1.0), (p(1.5, -0.6), 1.0)];
        let (a, c) = (p(-5.0, 0.0) - discs[0].0, -discs[0].0);
        let half = around_one(
            p(-5.0, 0.0),
            p(0.0, 0.0),
            discs[0],
            (a.dot(&c) / (a.norm() * c.norm())).acos(),
        );
        let path = [p(-5.0, 0.0), p(-1.5, -0.5), p(1.5, 0.5), p(5.0, 0.0)];
        close(between(&path, &discs), 2.0 * half);
    }

    #[test]
    fn overlapping_wall_is_passed_around_its_end() {
        // The discs overlap: no path between them; over the top one.
        let discs = [(p(0.0, -0.8), 1.0), (p(0.0, 0.8), 1.0)];
        let (a, b) = (p(-5.0, 0.0), p(5.0, 0.0));
        let (u, v) = (a - discs[1].0, b - discs[1].0);
        let below = (u.dot(&v) / (u.norm() * v.norm())).acos();
        let want = around_one(a, b, discs[1], TAU - below);
        let path = [a, p(-1.0, 2.0), p(1.0, 2.0), b];
        close(between(&path, &discs), want);
    }

    #[test]
    fn touching_discs_are_passed_where_they_touch() {
        // The discs touch at the origin; the path winds through it in an S.
        let discs = [(p(-1.0, 0.0), 1.0), (p(1.0, 0.0), 1.0)];
        let got = shortest_path_around_discs(p(-1.0, -3.0), p(1.0, 3.0), &discs);
        let third = (1.0f64 / 3.0).acos();
        close(got, 2.0 * 8f64.sqrt() + PI - 2.0 * third);
        // Straight through the touching point when the segment goes through it.
        close(
            shortest_path_around_discs(p(0.0, -3.0), p(0.0, 3.0), &discs),
            6.0,
        );
    }

    #[test]
    fn hand_picked_configurations_lie_between_bounds() {
        // A row of three discs, passed over.
        let row = [(p(-2.0, 0.0), 1.0), (p(0.0, 0.3), 0.9), (p(2.0, -0.2), 1.1)];
        between(
            &[p(-6.0, 0.0), p(-2.0, 1.5), p(2.0, 1.5), p(6.0, 0.0)],
            &row,
        );
        // A gap between two discs that the path goes through.
        let gap = [(p(0.0, 1.3), 1.0), (p(0.0, -1.3), 1.0), (p(3.0, 0.0), 0.5)];
        between(&[p(-5.0, 0.0), p(2.0, 0.0), p(3.0, 0.7), p(6.0, 0.0)], &gap);
        // A cup of three overlapping discs opening towards the start.
        let pocket = [(p(2.0, 0.0), 1.2), (p(1.4, 1.6), 1.0), (p(1.4, -1.6), 1.0)];
        between(
            &[p(0.0, 0.0), p(0.0, 3.0), p(4.0, 3.0), p(5.0, 0.0)],
            &pocket,
        );
        // Unequal discs far apart, one on each side of the segment's line.
        let spread = [(p(-3.0, 0.5), 2.0), (p(4.0, -1.0), 1.5), (p(0.5, 3.0), 0.7)];
        between(
            &[p(-8.0, 0.0), p(-3.0, -2.5), p(4.0, 1.0), p(8.0, 0.0)],
            &spread,
        );
    }

    #[test]
    fn disc_containing_an_end_is_dropped() {
        let discs = [(p(0.0, 0.0), 2.0)];
        close(
            shortest_path_around_discs(p(0.0, 0.0), p(5.0, 0.0), &discs),
            5.0,
        );
        close(
            shortest_path_around_discs(p(-5.0, 0.0), p(1.0, 1.0), &discs),
            (p(6.0, 1.0)).norm(),
        );
        // An end on the circle counts as inside.
        close(
            shortest_path_around_discs(p(-2.0, 0.0), p(3.0, 0.0), &discs),
            5.0,
        );
    }

    #[test]
    fn unreachable_end_gives_the_straight_distance() {
        // A closed ring of overlapping discs about the start.
        let ring: Vec<(Point, f64)> = (0..8)
            .map(|k| {
                let a = k as f64 * TAU / 8.0;
                (2.0 * p(a.cos(), a.sin()), 1.0)
            })
            .collect();
        close(
            shortest_path_around_discs(p(0.0, 0.0), p(10.0, 0.0), &ring),
            10.0,
        );
    }

    #[test]
    fn bad_discs_are_dropped() {
        let discs = [
            (p(0.0, 0.0), 0.0),
            (p(0.0, 0.0), -1.0),
            (p(f64::NAN, 0.0), 1.0),
            (p(0.0, 0.0), f64::NAN),
            (p(0.0, 0.0), f64::INFINITY),
        ];
        close(
            shortest_path_around_discs(p(-3.0, 0.0), p(3.0, 0.0), &discs),
            6.0,
        );
    }

    #[test]
    fn many_discs_keep_the_nearest() {
        let mut discs: Vec<(Point, f64)> = (0..100)
            .map(|k| (p(k as f64 - 50.0, 40.0 + (k % 7) as f64), 0.4))
            .collect();
        discs.push((p(0.0, 0.0), 1.0));
        let got = shortest_path_around_discs(p(-3.0, 0.0), p(3.0, 0.0), &discs);
        close(got, 2.0 * 8f64.sqrt() + (PI - 2.0 * (1.0f64 / 3.0).acos()));
    }
}
