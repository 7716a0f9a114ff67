//! The conic bound program of one region: A, |A|, B, |B|, centre, pose, starts and errors,
//! with a rotation sector and the pairs of designed starts kept within their sectors.

use super::kept_apart::{kept_distance, Apart};
use super::{BoundFailure, Goal, Part};
use crate::geometry::heading_vector;
use crate::geometry::Point;
use crate::plan::instance::Instance;
use crate::plan::pose::{min_radius, pose_bounds, start_in_region, EXACT_ERROR_SQ};
use crate::solver::{Linear, Program, SolveStatus};

/// One region of a bound program: its pairs' sectors and its solution.
pub(super) struct Region {
    pub(super) apart: Vec<Apart>,
    pub(super) value: f64,
    pub(super) b_norm: f64,
    pub(super) starts: Vec<Point>,
}

/// One bound program as it is (the robots' start distances left out: a convex relaxation).
pub(super) fn solve(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    goal: Goal,
) -> Result<Region, BoundFailure> {
    solve_region(inst, part, error_sq, goal, &[])
}

/// A vector `v` (`dot(x, y)` its linear form `x v_x + y v_y`) in the sector of directions
/// from `from_deg` to `to_deg` (narrower than 180 degrees) with `|v| >= radius`, relaxed to
/// `cross(u1, v) >= 0`, `cross(v, u2) >= 0` and `v . mid >= radius cos(w / 2)`.
fn in_sector(
    prog: &mut Program,
    dot: impl Fn(f64, f64) -> Linear,
    from_deg: f64,
    to_deg: f64,
    radius: f64,
) {
    let (u1, u2) = (heading_vector(from_deg), heading_vector(to_deg));
    let mid = heading_vector(0.5 * (from_deg + to_deg));
    let half_width = 0.5 * (to_deg - from_deg).to_radians();
    prog.ge(dot(-u1.y, u1.x), 0.0);
    prog.ge(dot(u2.y, -u2.x), 0.0);
    prog.ge(dot(mid.x, mid.y), radius * half_width.cos());
}

/// One bound program: variables A, |A|, B, |B|, centre, pose, starts, errors; the pairs in
/// `apart` kept within their sectors.
pub(super) fn solve_region(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    goal: Goal,
    apart: &[Apart],
) -> Result<Region, BoundFailure> {
    let (prog, vars) = region_program(inst, part, error_sq, goal, apart);
    let RegionVars { a, b, p } = vars;
    let n = inst.n();
    let sol = inst.solve_substituted(&prog);
    match sol.status {
        SolveStatus::Solved => {
            let norm = |i: usize| sol.x[i].hypot(sol.x[i + 1]);
            let value = match goal {
                Goal::Relaxed => inst.pivot_cost() * norm(a) + norm(b),
                Goal::Tumbles(_) => norm(a),
                Goal::Extent { axis, .. } => sol.x[a + axis],
                Goal::Within { .. } => 0.0,
            };
            Ok(Region {
                apart: apart.to_vec(),
                value,
                b_norm: norm(b),
                starts: (0..n)
                    .map(|i| Point::new(sol.x[p + 2 * i], sol.x[p + 2 * i + 1]))
                    .collect(),
            })
        }
        SolveStatus::Infeasible => Err(BoundFailure::Infeasible),
        _ => Err(BoundFailure::Solver(sol.detail)),
    }
}

/// Where a bound program keeps A, B and the starts.
#[derive(Debug, Clone, Copy)]
pub(super) struct RegionVars {
    pub(super) a: usize,
    pub(super) b: usize,
    pub(super) p: usize,
}

/// The program [`solve_region`] solves.
pub(super) fn region_program(
    inst: &Instance,
    part: Part,
    error_sq: f64,
    goal: Goal,
    apart: &[Apart],
) -> (Program, RegionVars) {
    let choice = part.choice;
    let n = inst.n();
    let mut prog = Program::new();
    let (a, ta, b, tb) = (
        prog.add_vars(2),
        prog.add_vars(1),
        prog.add_vars(2),
        prog.add_vars(1),
    );
    let (c, m, p, e) = (
        prog.add_vars(2),
        prog.add_vars(2),
        prog.add_vars(2 * n),
        prog.add_vars(2 * n),
    );
    let var = |i: usize| -> Linear { vec![(i, 1.0)] };
    prog.norm_le((var(ta), 0.0), vec![(var(a), 0.0), (var(a + 1), 0.0)]);
    prog.norm_le((var(tb), 0.0), vec![(var(b), 0.0), (var(b + 1), 0.0)]);
    match goal {
        Goal::Relaxed => {
            prog.cost(ta, inst.pivot_cost());
            prog.cost(tb, 1.0);
        }
        Goal::Tumbles(k) => {
            prog.cost(ta, 1.0);
            prog.le(var(tb), k as f64);
        }
        Goal::Extent { axis, sign } => prog.cost(a + axis, sign),
        Goal::Within { k, m } => {
            prog.le(var(tb), k as f64);
            prog.le(var(ta), m as f64 / inst.pivot_cost());
        }
    }
    if error_sq <= EXACT_ERROR_SQ {
        (0..2 * n).for_each(|k| prog.eq(var(e + k), 0.0));
    } else {
        let parts = (0..2 * n).map(|k| (var(e + k), 0.0)).collect();
        prog.norm_le((Vec::new(), error_sq.sqrt() * (1.0 + 1e-6) + 1e-6), parts);
    }
    for (i, robot) in choice.robots.iter().enumerate() {
        let hi = Instance::rest_limit(inst.workspace, robot);
        let vk = inst.vertices[choice.vertex_of[i]];
        let (s, t) = (robot.primary_separation(), robot.tumble_length);
        let (px, py) = (p + 2 * i, p + 2 * i + 1);
        for axis in 0..2 {
            let h = if axis == 0 { hi.x } else { hi.y };
            prog.bound(p + 2 * i + axis, -h, h);
            let fin: Linear = vec![(p + 2 * i + axis, 1.0), (a + axis, s), (b + axis, t)];
            prog.bound_expr(fin.clone(), -h, h);
            // The end is the pattern plus the error: c + M(m) v_k + e_i.
            let mut eq = fin;
            eq.extend([(c + axis, -1.0), (e + 2 * i + axis, -1.0)]);
            if axis == 0 {
                eq.extend([(m, -vk.x), (m + 1, vk.y)]);
            } else {
                eq.extend([(m, -vk.y), (m + 1, -vk.x)]);
            }
            prog.eq(eq, 0.0);
        }
        match (inst.slots[i].start, inst.start_region) {
            (Some(p0), _) => {
                prog.eq(var(px), p0.x);
                prog.eq(var(py), p0.y);
            }
            (None, Some(region)) => start_in_region(&mut prog, region, px, py, -hi, hi),
            (None, None) => {}
        }
    }
    prog.bound(c, inst.centre.x.min, inst.centre.x.max);
    prog.bound(c + 1, inst.centre.y.min, inst.centre.y.max);
    pose_bounds(inst, &mut prog, m);
    if let Some(sector) = part.sector {
        let pose = |x: f64, y: f64| -> Linear { vec![(m, x), (m + 1, y)] };
        in_sector(
            &mut prog,
            pose,
            sector.from_deg,
            sector.to_deg,
            min_radius(inst),
        );
    }
    let d = kept_distance(inst);
    for sector in apart {
        let (pi, pj) = (p + 2 * sector.i, p + 2 * sector.j);
        let v = |x: f64, y: f64| -> Linear { vec![(pi, x), (pi + 1, y), (pj, -x), (pj + 1, -y)] };
        in_sector(&mut prog, v, sector.from_deg, sector.to_deg, d);
    }
    (prog, RegionVars { a, b, p })
}
