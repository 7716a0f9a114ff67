//! `leader`: the paper's Algorithm 1 as written, a baseline.
//!
//! The leader (the first robot) walks a straight line to its target: with theta_c = theta_max,
//! k_1 whole steps, A = (q_1 - p_1) / s_1. The same inputs move every follower by s_i A, so
//! each follower's separation follows from its own start and target (the least-squares
//! s_i = (q_i - p_i) . A / |A|^2), rounded to the nearest separation still in the inventory.
//! Then tumbling carries the formation to its final place. Designed starts use the paper's
//! reverse solution: the leader walks from the start region's centre to its vertex, and every
//! start is `q_i - s_i A`. The pattern keeps the middle of its pose bounds and robot k takes
//! vertex k. What the baseline misses it reports as error or failure, honestly.

use super::choices::{robot_of_kind, Choice};
use super::continuous::{Continuous, Leg};
use super::instance::Instance;
use super::{Candidate, PlanError, Planner};
use crate::geometry::Point;
use crate::problem::StartRegion;
use crate::robot::Robot;

pub struct Leader;

impl Planner for Leader {
    fn name(&self) -> &'static str {
        "leader"
    }

    fn not_applicable(&self, problem: &crate::problem::Problem) -> Option<String> {
        super::ignores_obstacles(problem)
    }

    fn plan(&self, inst: &Instance) -> Result<Candidate, PlanError> {
        let n = inst.n();
        let mid = |i: crate::problem::Interval| 0.5 * (i.min + i.max);
        let m = Instance::pose(mid(inst.radius), mid(inst.rotation_deg));
        let vertex_of: Vec<usize> = (0..n).collect();
        let mut notes = Vec::new();
        // Where the pattern stands after pivot walking, and where tumbling takes it.
        let final_centre = Point::new(mid(inst.centre.x), mid(inst.centre.y));
        let formation_centre = match inst.formation_centre {
            Some(fc) => Point::new(mid(fc.x), mid(fc.y)),
            None => final_centre,
        };
        let formation: Vec<Point> = (0..n)
            .map(|k| inst.target(k, formation_centre, m))
            .collect();
        let targets: Vec<Point> = (0..n).map(|k| inst.target(k, final_centre, m)).collect();
        let mut stock: Vec<usize> = inst.kinds.iter().map(|k| k.count).collect();
        let mut take = |slot: usize, wanted: f64| -> Option<Robot> {
            let best = (0..inst.kinds.len())
                .filter(|&k| stock[k] > 0)
                .min_by(|&a, &b| {
                    let da = (inst.kinds[a].prototype.primary_separation() - wanted).abs();
                    let db = (inst.kinds[b].prototype.primary_separation() - wanted).abs();
                    da.total_cmp(&db)
                })?;
            stock[best] -= 1;
            Some(robot_of_kind(inst, slot, best))
        };
        let mut robots: Vec<Option<Robot>> = inst.slots.iter().map(|s| s.robot.clone()).collect();
        // The leader: its own robot, else the largest separation in stock.
        let largest = inst
            .kinds
            .iter()
            .map(|k| k.prototype.primary_separation())
            .fold(0.0, f64::max);
        if robots[0].is_none() {
            robots[0] = take(0, largest);
        }
        let leader = robots[0]
            .clone()
            .ok_or_else(|| PlanError::Infeasible("the inventory is empty".into()))?;
        let s1 = leader.primary_separation();
        let start_of = |i: usize| inst.slots[i].start;
        let region_centre = match inst.start_region {
            Some(StartRegion::Rectangle { min, max }) => (min + max) / 2.0,
            Some(StartRegion::Segment { from, to }) => (from + to) / 2.0,
            None => Point::zeros(),
        };
        let p1 = start_of(0).unwrap_or(region_centre);
        let a = (formation[0] - p1) / s1;
        let mut starts = vec![p1; n];
        for i in 1..n {
            if robots[i].is_none() {
                let wanted = match start_of(i) {
                    Some(p) if a.norm() > 1e-12 => (formation[i] - p).dot(&a) / a.norm_squared(),
                    _ => s1,
                };
                robots[i] = take(i, wanted.max(0.0));
            }
        }
        let robots: Vec<Robot> =
            robots
                .into_iter()
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| {
                    PlanError::Infeasible(
                        "more robots need a pivot separation than the inventory holds".into(),
                    )
                })?;
        for i in 1..n {
            starts[i] = match start_of(i) {
                Some(p) => p,
                None => formation[i] - robots[i].primary_separation() * a,
            };
        }
        let t_mean = robots.iter().map(|r| r.tumble_length).sum::<f64>() / n as f64;
        let b = (final_centre - formation_centre) / t_mean;
        let errors: Vec<Point> = (0..n)
            .map(|i| {
                starts[i] + robots[i].primary_separation() * a + robots[i].tumble_length * b
                    - targets[i]
            })
            .collect();
        let error_sq: f64 = errors.iter().map(|e| e.norm_squared()).sum();
        let exact = error_sq <= 1e-12;
        if !exact {
            notes.push(format!(
                "followers' separations rounded to the inventory leave {:.3} mm of error",
                errors.iter().map(|e| e.norm()).fold(0.0, f64::max)
            ));
        }
        if let Some(StartRegion::Rectangle { min, max }) = inst.start_region {
            let outside = (0..n).filter(|&i| start_of(i).is_none()).any(|i| {
                let p = starts[i];
                p.x < min.x || p.x > max.x || p.y < min.y || p.y > max.y
            });
            if outside {
                notes.push("the reverse solution puts some starts outside the start region".into());
            }
        }
        let continuous = Continuous {
            legs: vec![Leg { walk: true, d: a }, Leg { walk: false, d: b }],
            starts,
            targets,
            errors: if exact {
                vec![Point::zeros(); n]
            } else {
                errors
            },
            time_steps: inst.pivot_cost() * a.norm() + b.norm(),
            error_sq: if exact { 0.0 } else { error_sq },
            convex: true,
        };
        Ok(Candidate {
            choice: Choice {
                robots,
                vertex_of,
                leg_regions: None,
            },
            continuous,
            step_bound: None,
            error_bound: None,
            exhaustive: false,
            notes,
            alternatives: Vec::new(),
            stop: Default::default(),
            passes: Vec::new(),
        })
    }
}
