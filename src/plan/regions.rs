//! Convex free regions of the workspace: maximal axis-aligned boxes that miss every obstacle.
//!
//! The workspace is cut into a grid by the obstacles' bounding-box edges; a cell is free when
//! no bounding box covers it, and the maximal rectangles of free cells are the regions. Obstacles
//! enter by their bounding boxes, which is exact for the rectangles of the maneuver library and
//! conservative for other shapes. A leg of motion whose two end stations lie in one region keeps
//! every robot inside it, since each robot moves along a straight segment.

use crate::geometry::Point;
use crate::geometry::Polygon;
use crate::problem::{Obstacle, Workspace};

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

/// The maximal free boxes of the workspace.
pub fn free_boxes(ws: &Workspace, obstacles: &[Obstacle]) -> Vec<Box2> {
    let (hw, hh) = (ws.width / 2.0, ws.height / 2.0);
    let blocks: Vec<Box2> = obstacles.iter().map(|o| bounds(&o.polygon)).collect();
    let mut xs = vec![-hw, hw];
    let mut ys = vec![-hh, hh];
    for b in &blocks {
        xs.extend([b.min.x.clamp(-hw, hw), b.max.x.clamp(-hw, hw)]);
        ys.extend([b.min.y.clamp(-hh, hh), b.max.y.clamp(-hh, hh)]);
    }
    for v in [&mut xs, &mut ys] {
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    }
    let (nx, ny) = (xs.len() - 1, ys.len() - 1);
    let free = |i: usize, j: usize| {
        let c = Point::new(0.5 * (xs[i] + xs[i + 1]), 0.5 * (ys[j] + ys[j + 1]));
        !blocks.iter().any(|b| b.contains(c, 0.0))
    };
    let grid: Vec<Vec<bool>> = (0..nx)
        .map(|i| (0..ny).map(|j| free(i, j)).collect())
        .collect();
    let all_free = |i0: usize, i1: usize, j0: usize, j1: usize| {
        (i0..=i1).all(|i| (j0..=j1).all(|j| grid[i][j]))
    };
    let mut out = Vec::new();
    for i0 in 0..nx {
        for i1 in i0..nx {
            for j0 in 0..ny {
                for j1 in j0..ny {
                    if !all_free(i0, i1, j0, j1) {
                        continue;
                    }
                    let grows = (i0 > 0 && all_free(i0 - 1, i1, j0, j1))
                        || (i1 + 1 < nx && all_free(i0, i1 + 1, j0, j1))
                        || (j0 > 0 && all_free(i0, i1, j0 - 1, j1))
                        || (j1 + 1 < ny && all_free(i0, i1, j0, j1 + 1));
                    if !grows {
                        out.push(Box2 {
                            min: Point::new(xs[i0], ys[j0]),
                            max: Point::new(xs[i1 + 1], ys[j1 + 1]),
                        });
                    }
                }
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
        let boxes = free_boxes(&Workspace::default(), &[]);
        assert_eq!(
            boxes,
            vec![Box2 {
                min: Point::new(-60.0, -60.0),
                max: Point::new(60.0, 60.0)
            }]
        );
    }
}
