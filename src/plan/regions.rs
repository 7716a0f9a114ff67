//! Convex free regions of the workspace: maximal axis-aligned boxes that keep the obstacle
//! clearance from every obstacle.
//!
//! The workspace is cut into a grid at the obstacles' vertices and at points along their slanted
//! edges (each shifted by the clearance either way); a cell is free when it keeps the clearance
//! from every obstacle polygon, and the maximal rectangles of free cells are the regions: exact
//! for rectilinear obstacles (an L-shaped wall), a staircase along slanted edges. A leg of
//! motion whose two end stations lie in one region keeps every robot inside it, since each
//! robot moves along a straight segment.
//!
//! A robot's centre keeps its footprint's reach from a region's sides where it may turn or
//! walk ([`Box2::shrunk`] by the disc margin). A region too narrow for that is a *passage*
//! ([`LegRegion`]): only tumbling goes through it, along its long axis, and a tumbling body
//! stays in its rectangle aligned with the motion (half its width across, half its length
//! along).

use crate::geometry::Point;
use crate::geometry::Polygon;
use crate::problem::{Obstacle, Workspace};
use crate::robot::Footprint;

/// An axis of the workspace.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
}

/// A free region as one leg of motion uses it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegRegion {
    pub region: Box2,
    /// `Some(axis)`: a passage, too narrow for a footprint at every heading. The leg tumbles
    /// along `axis`, the bodies lengthwise.
    pub passage: Option<Axis>,
}

impl LegRegion {
    /// Where the centre of a robot with `footprint` and disc margin `disc` may be at the leg's
    /// end stations; `None` when the region is too narrow for it.
    pub fn centre_box(&self, footprint: Footprint, disc: f64) -> Option<Box2> {
        let (across, along) = (footprint.width / 2.0, footprint.length / 2.0);
        match self.passage {
            None => self.region.shrunk(disc),
            Some(Axis::X) => self.region.shrunk_xy(Point::new(along, across)),
            Some(Axis::Y) => self.region.shrunk_xy(Point::new(across, along)),
        }
    }

    /// How `region` serves the robots with `footprints` and disc `margins`: open to every
    /// motion, a passage for tumbling along its long axis, or (`None`) too narrow for one of
    /// them either way.
    pub fn classify(region: Box2, footprints: &[Footprint], margins: &[f64]) -> Option<LegRegion> {
        let fits = |r: &LegRegion| {
            footprints
                .iter()
                .zip(margins)
                .all(|(&f, &m)| r.centre_box(f, m).is_some())
        };
        let long = if region.max.x - region.min.x >= region.max.y - region.min.y {
            Axis::X
        } else {
            Axis::Y
        };
        [None, Some(long)]
            .into_iter()
            .map(|passage| LegRegion { region, passage })
            .find(fits)
    }
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Box2 {
    pub min: Point,
    pub max: Point,
}

impl Box2 {
    /// The box shrunk by `margin` on every side, if anything is left.
    pub fn shrunk(&self, margin: f64) -> Option<Box2> {
        let b = Box2 {
            min: self.min.add_scalar(margin),
            max: self.max.add_scalar(-margin),
        };
        (b.min.x <= b.max.x && b.min.y <= b.max.y).then_some(b)
    }

    /// The box shrunk by `margin.x` on its left and right and `margin.y` at its bottom and
    /// top, if anything is left.
    pub fn shrunk_xy(&self, margin: Point) -> Option<Box2> {
        let b = Box2 {
            min: self.min + margin,
            max: self.max - margin,
        };
        (b.min.x <= b.max.x && b.min.y <= b.max.y).then_some(b)
    }

    pub fn contains(&self, p: Point, tol: f64) -> bool {
        p.x >= self.min.x - tol
            && p.x <= self.max.x + tol
            && p.y >= self.min.y - tol
            && p.y <= self.max.y + tol
    }

    pub fn intersection(&self, other: &Box2) -> Option<Box2> {
        let b = Box2 {
            min: self.min.sup(&other.min),
            max: self.max.inf(&other.max),
        };
        (b.min.x <= b.max.x && b.min.y <= b.max.y).then_some(b)
    }

    pub fn width(&self) -> f64 {
        (self.max.x - self.min.x).min(self.max.y - self.min.y)
    }
}

fn bounds(p: &Polygon) -> Box2 {
    let (min, max) = p.bounds();
    Box2 { min, max }
}

/// Points added along each slanted obstacle edge to cut the grid of [`free_boxes`], so its free
/// cells follow the edge as a staircase.
const SLANT_CUTS: usize = 7;
/// Most grid lines per axis in [`free_boxes`] (the obstacles' vertices and slanted edges cut
/// it): beyond this the cuts of slanted edges are dropped, and if the vertices alone pass it,
/// no free box is found.
pub const MAX_GRID_LINES: usize = 400;

/// The maximal boxes of the workspace at least `clearance` from every obstacle.
///
/// The grid is cut at every obstacle vertex, and at points along slanted edges, shifted by the
/// clearance either way; a cell is free when its Euclidean distance to every obstacle polygon is
/// at least the clearance (exact for rectilinear obstacles, a staircase along slanted edges).
pub fn free_boxes(ws: &Workspace, obstacles: &[Obstacle], clearance: f64) -> Vec<Box2> {
    let (hw, hh) = (ws.width / 2.0, ws.height / 2.0);
    let cuts = |slanted: bool| {
        let mut xs = vec![-hw, hw];
        let mut ys = vec![-hh, hh];
        for o in obstacles {
            for (a, b) in o.polygon.edges() {
                let steps = if slanted && a.x != b.x && a.y != b.y {
                    SLANT_CUTS + 1
                } else {
                    1
                };
                for k in 0..steps {
                    let p = a + (b - a) * (k as f64 / steps as f64);
                    xs.extend([p.x - clearance, p.x + clearance].map(|x| x.clamp(-hw, hw)));
                    ys.extend([p.y - clearance, p.y + clearance].map(|y| y.clamp(-hh, hh)));
                }
            }
        }
        for v in [&mut xs, &mut ys] {
            v.sort_by(f64::total_cmp);
            v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        }
        (xs, ys)
    };
    let (mut xs, mut ys) = cuts(true);
    if xs.len().max(ys.len()) > MAX_GRID_LINES {
        (xs, ys) = cuts(false);
    }
    if xs.len().max(ys.len()) > MAX_GRID_LINES {
        return Vec::new();
    }
    let (nx, ny) = (xs.len() - 1, ys.len() - 1);
    let free = |i: usize, j: usize| {
        let corners = |e: f64| {
            Polygon::new(vec![
                Point::new(xs[i] + e, ys[j] + e),
                Point::new(xs[i + 1] - e, ys[j] + e),
                Point::new(xs[i + 1] - e, ys[j + 1] - e),
                Point::new(xs[i] + e, ys[j + 1] - e),
            ])
        };
        // The cell keeps the clearance (which it cannot while it overlaps the obstacle); without
        // one, its interior misses the obstacle.
        if clearance > 1e-9 {
            let cell = corners(0.0);
            obstacles
                .iter()
                .all(|o| cell.distance(&o.polygon) >= clearance - 1e-9)
        } else {
            let inner = corners(1e-9);
            obstacles.iter().all(|o| !inner.overlaps(&o.polygon))
        }
    };
    let grid: Vec<Vec<bool>> = (0..nx)
        .map(|i| (0..ny).map(|j| free(i, j)).collect())
        .collect();
    // Free cells from (i, j) upwards, and blocked cells per row before column i.
    let mut up = vec![vec![0usize; ny + 1]; nx];
    for (i, column) in grid.iter().enumerate() {
        for j in (0..ny).rev() {
            up[i][j] = if column[j] { up[i][j + 1] + 1 } else { 0 };
        }
    }
    let mut blocked_before = vec![vec![0usize; nx + 1]; ny];
    for (j, row) in blocked_before.iter_mut().enumerate() {
        for i in 0..nx {
            row[i + 1] = row[i] + usize::from(!grid[i][j]);
        }
    }
    // A rectangle of columns i0..=i1 from row j up, as high as its lowest column: maximal when
    // no side can move out.
    let mut out = Vec::new();
    for j in 0..ny {
        for i0 in 0..nx {
            let mut height = usize::MAX;
            for i1 in i0..nx {
                height = height.min(up[i1][j]);
                if height == 0 {
                    break;
                }
                let left = i0 == 0 || up[i0 - 1][j] < height;
                let right = i1 + 1 == nx || up[i1 + 1][j] < height;
                let down = j == 0 || blocked_before[j - 1][i1 + 1] > blocked_before[j - 1][i0];
                if left && right && down {
                    out.push(Box2 {
                        min: Point::new(xs[i0], ys[j]),
                        max: Point::new(xs[i1 + 1], ys[j + height]),
                    });
                }
            }
        }
    }
    out
}

/// Most grid cells along a side in [`connected`]: coarser cells on large workspaces.
pub const MAX_CELLS_PER_SIDE: usize = 2000;
/// Finest grid cell of [`connected`] (mm).
const FINEST_CELL_MM: f64 = 0.05;

/// Whether a disc of `radius` may move from `from` to `to` inside the workspace without coming
/// closer than `radius` to an obstacle, decided on a grid of cells that *may* hold such a
/// centre (a superset of the free space, joined through corners too): `false` proves that no
/// such motion exists, as every body whose narrow side is `2 radius` covers that disc.
pub fn connected(
    ws: &Workspace,
    obstacles: &[Obstacle],
    radius: f64,
    from: Point,
    to: Point,
) -> bool {
    let h = FINEST_CELL_MM.max(ws.width.max(ws.height) / MAX_CELLS_PER_SIDE as f64);
    let nx = ((ws.width / h).ceil() as usize).max(1);
    let ny = ((ws.height / h).ceil() as usize).max(1);
    let origin = Point::new(-ws.width / 2.0, -ws.height / 2.0);
    let cell_of = |p: Point| {
        let i = ((p.x - origin.x) / h).floor().clamp(0.0, (nx - 1) as f64) as usize;
        let j = ((p.y - origin.y) / h).floor().clamp(0.0, (ny - 1) as f64) as usize;
        (i, j)
    };
    // Every point of a cell lies within half its diagonal of its centre.
    let slack = radius - h * std::f64::consts::FRAC_1_SQRT_2 - 1e-9;
    let grown: Vec<Box2> = obstacles
        .iter()
        .map(|o| {
            let b = bounds(&o.polygon);
            Box2 {
                min: b.min.add_scalar(-slack.max(0.0)),
                max: b.max.add_scalar(slack.max(0.0)),
            }
        })
        .collect();
    let may_be_free = |i: usize, j: usize| {
        let c = origin + Point::new((i as f64 + 0.5) * h, (j as f64 + 0.5) * h);
        obstacles
            .iter()
            .zip(&grown)
            .all(|(o, g)| !g.contains(c, 0.0) || o.polygon.point_distance(c) >= slack)
    };
    let (start, goal) = (cell_of(from), cell_of(to));
    if !may_be_free(start.0, start.1) {
        return false;
    }
    let mut seen = vec![false; nx * ny];
    seen[start.1 * nx + start.0] = true;
    // Depth first, each cell's neighbours nearest the goal first: the same cells are reachable
    // in any order, and where the goal is reachable this finds it after far fewer of them than
    // a breadth-first search; where it is not, it visits as many, each a little dearer (the sort).
    let away = |(i, j): (usize, usize)| {
        let (di, dj) = (i.abs_diff(goal.0), j.abs_diff(goal.1));
        di * di + dj * dj
    };
    let mut stack = vec![start];
    let mut next: Vec<(usize, usize)> = Vec::with_capacity(8);
    while let Some((i, j)) = stack.pop() {
        if (i, j) == goal {
            return true;
        }
        next.clear();
        for (di, dj) in [
            (-1, -1),
            (-1, 0),
            (-1, 1),
            (0, -1),
            (0, 1),
            (1, -1),
            (1, 0),
            (1, 1),
        ] {
            let (a, b) = (i as i64 + di, j as i64 + dj);
            if a < 0 || b < 0 || a >= nx as i64 || b >= ny as i64 {
                continue;
            }
            let (a, b) = (a as usize, b as usize);
            if !seen[b * nx + a] && may_be_free(a, b) {
                seen[b * nx + a] = true;
                next.push((a, b));
            }
        }
        // The nearest on top.
        next.sort_unstable_by_key(|&c| std::cmp::Reverse(away(c)));
        stack.extend_from_slice(&next);
    }
    false
}

/// The gaps narrower than `width` between two obstacles, as "'a' and 'b' (3.5 mm apart)".
pub fn gaps_below(obstacles: &[Obstacle], width: f64) -> Vec<String> {
    let mut out = Vec::new();
    for (k, a) in obstacles.iter().enumerate() {
        for b in &obstacles[k + 1..] {
            let d = a.polygon.distance(&b.polygon);
            if d > 0.0 && d < width {
                out.push(format!("'{}' and '{}' {d:.2} mm apart", a.name, b.name));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Obstacle {
        let v = vec![
            Point::new(x0, y0),
            Point::new(x1, y0),
            Point::new(x1, y1),
            Point::new(x0, y1),
        ];
        Obstacle {
            name: "o".into(),
            polygon: Polygon::new(v),
        }
    }

    #[test]
    fn a_channel_between_two_blocks_gives_three_regions() {
        let ws = Workspace::default();
        let boxes = free_boxes(
            &ws,
            &[rect(-60.0, -4.0, -6.0, 4.0), rect(6.0, -4.0, 60.0, 4.0)],
            0.0,
        );
        assert_eq!(boxes.len(), 3, "{boxes:?}");
        let column = boxes
            .iter()
            .find(|b| (b.max.x - b.min.x - 12.0).abs() < 1e-9)
            .unwrap();
        assert!((column.max.y - column.min.y - 120.0).abs() < 1e-9);
        assert!(boxes
            .iter()
            .any(|b| (b.min.y - 4.0).abs() < 1e-9 && (b.max.x - b.min.x - 120.0).abs() < 1e-9));
        assert!(column.shrunk(6.5).is_none());
    }

    #[test]
    fn no_obstacles_one_region() {
        let boxes = free_boxes(&Workspace::default(), &[], 0.5);
        assert_eq!(
            boxes,
            vec![Box2 {
                min: Point::new(-60.0, -60.0),
                max: Point::new(60.0, 60.0)
            }]
        );
    }

    #[test]
    fn a_channel_connects_exactly_the_discs_that_fit() {
        let ws = Workspace::default();
        let channel = |w: f64| {
            [
                rect(-60.0, -4.0, -w / 2.0, 4.0),
                rect(w / 2.0, -4.0, 60.0, 4.0),
            ]
        };
        let (above, below) = (Point::new(0.0, 30.0), Point::new(0.0, -30.0));
        // A 3 mm body 0.25 mm clear of the walls: a disc of radius 1.75.
        assert!(!connected(&ws, &channel(3.4), 1.75, above, below));
        assert!(connected(&ws, &channel(3.6), 1.75, above, below));
        assert!(connected(
            &ws,
            &channel(3.4),
            1.75,
            above,
            Point::new(40.0, 20.0)
        ));
        assert_eq!(
            gaps_below(&channel(3.4), 3.5),
            vec!["'o' and 'o' 3.40 mm apart"]
        );
    }

    #[test]
    fn a_box_too_narrow_to_turn_in_is_a_passage_along_its_length() {
        let column = Box2 {
            min: Point::new(-2.0, -60.0),
            max: Point::new(2.0, 60.0),
        };
        let body = Footprint {
            length: 10.0,
            width: 3.0,
        };
        let r = LegRegion::classify(column, &[body], &[5.3]).unwrap();
        assert_eq!(r.passage, Some(Axis::Y));
        let centre = r.centre_box(body, 5.3).unwrap();
        assert!((centre.min.x + 0.5).abs() < 1e-12 && (centre.max.y - 55.0).abs() < 1e-12);
        let slit = Box2 {
            min: Point::new(-1.0, -60.0),
            max: Point::new(1.0, 60.0),
        };
        assert!(LegRegion::classify(slit, &[body], &[5.3]).is_none());
        let open = Box2 {
            min: Point::new(-20.0, -20.0),
            max: Point::new(20.0, 20.0),
        };
        assert_eq!(
            LegRegion::classify(open, &[body], &[5.3]).unwrap().passage,
            None
        );
    }
}
