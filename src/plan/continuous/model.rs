//! The conic program for fixed discrete choices: its variables, stages (least error, least
//! time), the legs' rules and the constraints on stations, pose and starts.

use super::linearisation::Linearisation;
use super::{Continuous, Leg, LEG_KINDS, OPTIONAL_LEG};
use crate::geometry::Point;
use crate::plan::choices::Choice;
use crate::plan::instance::Instance;
use crate::plan::pose::{min_radius, pose_bounds, start_in_region, EXACT_ERROR_SQ};
use crate::plan::regions::Axis;
use crate::robot::Robot;
use crate::solver::{Linear, Program};

pub(super) struct Vars {
    /// Per leg: index of its 2-vector and of its norm bound.
    legs: Vec<(usize, usize)>,
    c: usize,
    pub(super) m: usize,
    p: usize,
    e: usize,
}

#[derive(Clone, Copy, PartialEq)]
pub(super) enum Stage {
    /// Minimise squared error.
    Error,
    /// Minimise time with squared error at most the bound.
    Time { error_sq: f64 },
}

fn lin(terms: &[(usize, f64)]) -> Linear {
    terms.to_vec()
}

/// Where tumbling may happen under a final place, whose centre range bounds the pattern where
/// pivot walking forms it: after the last walk that moves, before the last tumble leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Carry {
    /// Any tumble leg; the centre range is imposed before the last tumble leg.
    Free,
    /// No tumble leg between the walks: the pattern stands after the last walk.
    NotBetweenWalks,
    /// Tumbling only after the walks (the pattern also stands at the starts when no walk
    /// moves).
    AfterWalks,
}

/// How far designed starts keep from the walls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum StartRoom {
    /// Every station's margin (reach plus zigzag), whatever the first primitive.
    Reach,
    /// The plan starts with a pivot walk from the initial heading, which lies along the
    /// other axis: on this axis (0: x, 1: y) the starts keep only the room of a pivot step
    /// ([`Instance::pivot_step_room`]); the first tumble leg is empty.
    WalkFirst { axis: usize },
}

pub(super) struct Model<'a> {
    pub(super) inst: &'a Instance,
    pub(super) choice: &'a Choice,
    pub(super) room: StartRoom,
    /// With a final place: which tumble legs before the last may carry the robots (see
    /// [`Carry`]).
    pub(super) carry: Carry,
    /// Legs held to a rule: (leg, rule).
    pub(super) fixed_legs: &'a [(usize, LegRule)],
}

/// What a leg of a whole-step variant must be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum LegRule {
    /// Exactly this displacement.
    Fixed(Point),
    /// Any non-negative multiple of this unit vector.
    Along(Point),
}

impl Model<'_> {
    fn leg_scale(robot: &Robot, walk: bool) -> f64 {
        if walk {
            robot.primary_separation()
        } else {
            robot.tumble_length
        }
    }

    pub(super) fn build(&self, stage: Stage, lin_state: &Linearisation) -> (Program, Vars) {
        let inst = self.inst;
        let n = inst.n();
        let mut prog = Program::new();
        let legs: Vec<(usize, usize)> = LEG_KINDS
            .iter()
            .map(|_| (prog.add_vars(2), prog.add_vars(1)))
            .collect();
        let v = Vars {
            legs,
            c: prog.add_vars(2),
            m: prog.add_vars(2),
            p: prog.add_vars(2 * n),
            e: prog.add_vars(2 * n),
        };
        let w_a = inst.pivot_cost();
        for &(k, rule) in self.fixed_legs {
            let (leg, _) = v.legs[k];
            match rule {
                LegRule::Fixed(d) => {
                    prog.eq(lin(&[(leg, 1.0)]), d.x);
                    prog.eq(lin(&[(leg + 1, 1.0)]), d.y);
                }
                LegRule::Along(u) => {
                    prog.eq(lin(&[(leg, -u.y), (leg + 1, u.x)]), 0.0);
                    prog.ge(lin(&[(leg, u.x), (leg + 1, u.y)]), 0.0);
                }
            }
        }
        // A passage takes tumbling along its axis only.
        for (k, region) in self.choice.leg_regions.iter().flatten().enumerate() {
            let (d, _) = v.legs[k];
            match (region.passage, LEG_KINDS[k]) {
                (None, _) => {}
                (Some(_), true) => {
                    prog.eq(lin(&[(d, 1.0)]), 0.0);
                    prog.eq(lin(&[(d + 1, 1.0)]), 0.0);
                }
                (Some(Axis::X), false) => prog.eq(lin(&[(d + 1, 1.0)]), 0.0),
                (Some(Axis::Y), false) => prog.eq(lin(&[(d, 1.0)]), 0.0),
            }
        }
        for (k, &(d, t)) in v.legs.iter().enumerate() {
            prog.norm_le(
                (lin(&[(t, 1.0)]), 0.0),
                vec![(lin(&[(d, 1.0)]), 0.0), (lin(&[(d + 1, 1.0)]), 0.0)],
            );
            let w = if LEG_KINDS[k] { w_a } else { 1.0 } * (1.0 + OPTIONAL_LEG[k]);
            match stage {
                // A tiny time term picks the fastest among equally good poses.
                Stage::Error => prog.cost(t, 1e-6 * w),
                Stage::Time { .. } => prog.cost(t, w),
            }
        }
        match stage {
            Stage::Error => (0..2 * n).for_each(|k| prog.square_cost(v.e + k, 1.0)),
            Stage::Time { error_sq } if error_sq <= EXACT_ERROR_SQ => {
                (0..2 * n).for_each(|k| prog.eq(lin(&[(v.e + k, 1.0)]), 0.0));
            }
            Stage::Time { error_sq } => {
                let parts = (0..2 * n).map(|k| (lin(&[(v.e + k, 1.0)]), 0.0)).collect();
                prog.norm_le((Vec::new(), error_sq.sqrt() * (1.0 + 1e-6) + 1e-6), parts);
            }
        }
        if let StartRoom::WalkFirst { .. } = self.room {
            let (first, _) = v.legs[0];
            prog.eq(lin(&[(first, 1.0)]), 0.0);
            prog.eq(lin(&[(first + 1, 1.0)]), 0.0);
        }
        for (i, robot) in self.choice.robots.iter().enumerate() {
            let vk = inst.vertices[self.choice.vertex_of[i]];
            let mar = inst.margin(robot);
            let (lo, hi) = self.box_margin(mar);
            // A designed start's box; with a walk first, wider across the initial heading.
            let (start_lo, start_hi) = match (self.room, inst.slots[i].start) {
                (StartRoom::WalkFirst { axis }, None) => {
                    let (mut l, mut h) = (lo, hi);
                    let (wl, wh) = self.box_margin(Instance::pivot_step_room(robot).min(mar));
                    (l[axis], h[axis]) = (wl[axis], wh[axis]);
                    (l, h)
                }
                _ => (lo, hi),
            };
            for axis in 0..2 {
                let p = v.p + 2 * i + axis;
                // Station k: p + sum of the first k legs, scaled for this robot.
                let mut station = lin(&[(p, 1.0)]);
                let mut stations = vec![station.clone()];
                for (k, &(d, _)) in v.legs.iter().enumerate() {
                    station.push((d + axis, Self::leg_scale(robot, LEG_KINDS[k])));
                    // The first leg is empty with a walk first: its end is the start.
                    let (l, h) = if k == 0 {
                        (start_lo[axis], start_hi[axis])
                    } else {
                        (lo[axis], hi[axis])
                    };
                    prog.bound_expr(station.clone(), l, h);
                    stations.push(station.clone());
                }
                // Room for a split tumble leg's zigzag, when asked for.
                if inst.tumble_room > 0.0 {
                    let (lo2, hi2) = self.box_margin(mar + inst.tumble_room * robot.tumble_length);
                    let (l, h) = if axis == 0 {
                        (lo2.x, hi2.x)
                    } else {
                        (lo2.y, hi2.y)
                    };
                    // A given start stays where it is: room only from the next station on;
                    // with a walk first, the first tumble leg is empty.
                    let first = match self.room {
                        StartRoom::WalkFirst { .. } => 2,
                        StartRoom::Reach => usize::from(inst.slots[i].start.is_some()),
                    };
                    for k in (0..LEG_KINDS.len()).filter(|&k| !LEG_KINDS[k]) {
                        for at in [k, k + 1].into_iter().filter(|&at| at >= first) {
                            prog.bound_expr(stations[at].clone(), l, h);
                        }
                    }
                }
                // Each leg's end stations inside its free region.
                if let Some(regions) = &self.choice.leg_regions {
                    for (k, r) in regions.iter().enumerate() {
                        let (l, h) = match r.centre_box(robot.footprint, mar) {
                            Some(s) if axis == 0 => (s.min.x, s.max.x),
                            Some(s) => (s.min.y, s.max.y),
                            // Too narrow for this robot: an empty interval, so infeasible.
                            None => (1.0, 0.0),
                        };
                        prog.bound_expr(stations[k].clone(), l, h);
                        prog.bound_expr(stations[k + 1].clone(), l, h);
                    }
                }
                // The last station is the pattern plus error.
                let mut fin = station;
                fin.extend([(v.c + axis, -1.0), (v.e + 2 * i + axis, -1.0)]);
                if axis == 0 {
                    fin.extend([(v.m, -vk.x), (v.m + 1, vk.y)]);
                } else {
                    fin.extend([(v.m, -vk.y), (v.m + 1, -vk.x)]);
                }
                prog.eq(fin, 0.0);
            }
            let (px, py) = (v.p + 2 * i, v.p + 2 * i + 1);
            match (inst.slots[i].start, inst.start_region) {
                (Some(p0), _) => {
                    prog.eq(lin(&[(px, 1.0)]), p0.x);
                    prog.eq(lin(&[(py, 1.0)]), p0.y);
                }
                (None, Some(region)) => {
                    start_in_region(&mut prog, region, px, py, start_lo, start_hi)
                }
                (None, None) => {}
            }
        }
        // Pose: centre and similarity.
        prog.bound(v.c, inst.centre.x.min, inst.centre.x.max);
        prog.bound(v.c + 1, inst.centre.y.min, inst.centre.y.max);
        if let Some(fc) = inst.formation_centre {
            // Pivot walking forms the pattern and tumbling carries it: the pattern's centre
            // before the last tumble leg within the box, and (as `carry` asks) no tumble leg
            // between or before the walks.
            let zero: &[usize] = match (self.carry, self.room) {
                (Carry::Free, _) => &[],
                // A walk first has the first leg empty already.
                (Carry::NotBetweenWalks, _) | (Carry::AfterWalks, StartRoom::WalkFirst { .. }) => {
                    &[2]
                }
                (Carry::AfterWalks, StartRoom::Reach) => &[0, 2],
            };
            for &k in zero {
                let (leg, _) = v.legs[k];
                prog.eq(lin(&[(leg, 1.0)]), 0.0);
                prog.eq(lin(&[(leg + 1, 1.0)]), 0.0);
            }
            let t = self
                .choice
                .robots
                .iter()
                .map(|r| r.tumble_length)
                .sum::<f64>()
                / n as f64;
            let (last, _) = v.legs[LEG_KINDS.len() - 1];
            prog.bound_expr(lin(&[(v.c, 1.0), (last, -t)]), fc.x.min, fc.x.max);
            prog.bound_expr(lin(&[(v.c + 1, 1.0), (last + 1, -t)]), fc.y.min, fc.y.max);
        }
        let r_min = self.min_radius();
        pose_bounds(inst, &mut prog, v.m);
        if let Some(dir) = lin_state
            .scale_dir
            .filter(|_| !inst.rotation_deg.is_fixed())
        {
            prog.ge(lin(&[(v.m, dir.x), (v.m + 1, dir.y)]), r_min);
        }
        // Linearised pairwise distances.
        for cut in &lin_state.cuts {
            let (ri, rj) = (&self.choice.robots[cut.i], &self.choice.robots[cut.j]);
            let mut e = lin(&[
                (v.p + 2 * cut.i, cut.normal.x),
                (v.p + 2 * cut.i + 1, cut.normal.y),
                (v.p + 2 * cut.j, -cut.normal.x),
                (v.p + 2 * cut.j + 1, -cut.normal.y),
            ]);
            for (k, &(d, _)) in v.legs.iter().enumerate().take(cut.station) {
                let diff = Self::leg_scale(ri, LEG_KINDS[k]) - Self::leg_scale(rj, LEG_KINDS[k]);
                e.push((d, diff * cut.normal.x));
                e.push((d + 1, diff * cut.normal.y));
            }
            let ds = ri.primary_separation() - rj.primary_separation();
            prog.ge(e, self.clearance(ds));
        }
        (prog, v)
    }

    /// Centre distance a pair with separation difference `ds` must keep at the stations: the
    /// minimum distance plus what the pivot walk's zigzag adds to their relative motion.
    pub(super) fn clearance(&self, ds: f64) -> f64 {
        self.inst.limits.min_distance_mm + ds.abs() * self.inst.zigzag() + 1e-5
    }

    /// Workspace box shrunk by `margin`.
    fn box_margin(&self, margin: f64) -> (Point, Point) {
        let ws = self.inst.workspace;
        let h = Point::new(ws.width / 2.0 - margin, ws.height / 2.0 - margin);
        (-h, h)
    }

    /// Smallest scale: the problem's, and enough for the minimum distance between vertices.
    pub(super) fn min_radius(&self) -> f64 {
        min_radius(self.inst)
    }

    pub(super) fn extract(&self, x: &[f64], v: &Vars) -> Continuous {
        let n = self.inst.n();
        let pt = |k: usize| Point::new(x[k], x[k + 1]);
        let (c, m) = self.inst.snap(pt(v.c), pt(v.m));
        let legs: Vec<Leg> = v
            .legs
            .iter()
            .zip(LEG_KINDS)
            .map(|(&(d, _), walk)| Leg { walk, d: pt(d) })
            .collect();
        let targets: Vec<Point> = (0..n)
            .map(|i| self.inst.target(self.choice.vertex_of[i], c, m))
            .collect();
        let starts: Vec<Point> = (0..n)
            .map(|i| self.inst.slots[i].start.unwrap_or_else(|| pt(v.p + 2 * i)))
            .collect();
        let w_a = self.inst.pivot_cost();
        let time_steps = legs
            .iter()
            .map(|l| if l.walk { w_a } else { 1.0 } * l.d.norm())
            .sum();
        let mut out = Continuous {
            legs,
            starts,
            targets,
            errors: Vec::new(),
            time_steps,
            error_sq: 0.0,
            convex: true,
        };
        let finals = out.station(&self.choice.robots, LEG_KINDS.len());
        out.errors = finals
            .iter()
            .zip(&out.targets)
            .map(|(f, q)| f - q)
            .collect();
        out.error_sq = out.errors.iter().map(|e| e.norm_squared()).sum();
        out
    }
}
