//! Polishing an exact solution: the interior-point solver's residual removed, so the targets
//! are met to rounding.

use super::Continuous;
use crate::geometry::Point;
use crate::plan::choices::Choice;
use crate::plan::instance::Instance;
use crate::plan::pose::EXACT_ERROR_SQ;

/// An exact solution (`error_sq` at most [`EXACT_ERROR_SQ`]) polished, the legs `fixed` kept,
/// and its errors set to zero; any other left as it is.
pub(super) fn finish(
    inst: &Instance,
    choice: &Choice,
    out: &mut Continuous,
    error_sq: f64,
    fixed: &[usize],
) {
    if error_sq <= EXACT_ERROR_SQ {
        polish(inst, choice, out, fixed);
        out.errors.iter_mut().for_each(|e| *e = Point::zeros());
        out.error_sq = 0.0;
    }
}

/// Rounds of polishing an exact solution (each removes the residual left by the last).
const POLISH_ROUNDS: usize = 2;

/// Remove the interior-point solver's residual (about 1e-8 relative) from an exact solution, so
/// the targets are met to rounding: designed starts absorb it directly; otherwise the last
/// walk and tumble legs and the free pose take the least-norm correction (SVD).
fn polish(inst: &Instance, choice: &Choice, out: &mut Continuous, fixed: &[usize]) {
    let robots = &choice.robots;
    let n = robots.len();
    for _ in 0..POLISH_ROUNDS {
        let residual = out.residuals(robots);
        for ((slot, start), r) in inst.slots.iter().zip(out.starts.iter_mut()).zip(&residual) {
            if slot.start.is_none() {
                *start -= r;
            }
        }
        if inst.slots.iter().all(|s| s.start.is_none()) {
            return;
        }
        let residual = out.residuals(robots);
        let walk = out.legs.iter().rposition(|l| l.walk && l.d.norm() > 1e-9);
        let tumble = (0..out.legs.len())
            .rev()
            .find(|&k| !out.legs[k].walk && out.legs[k].d.norm() > 1e-9 && !fixed.contains(&k));
        // Unknowns: dA (2), dB (2), dc (one per free centre axis), dm (2, if free).
        let c_axes: Vec<usize> = [inst.centre.x, inst.centre.y]
            .iter()
            .enumerate()
            .filter(|(_, r)| !r.is_fixed())
            .map(|(k, _)| k)
            .collect();
        let m_free = !inst.pose_fixed();
        let cols = 4 + c_axes.len() + 2 * usize::from(m_free);
        let mut j = nalgebra::DMatrix::<f64>::zeros(2 * n, cols);
        let mut r = nalgebra::DVector::<f64>::zeros(2 * n);
        for i in 0..n {
            let (s, t) = (robots[i].primary_separation(), robots[i].tumble_length);
            let vk = inst.vertices[choice.vertex_of[i]];
            for axis in 0..2 {
                let row = 2 * i + axis;
                if walk.is_some() {
                    j[(row, axis)] = s;
                }
                if tumble.is_some() {
                    j[(row, 2 + axis)] = t;
                }
                let mut col = 4;
                if let Some(k) = c_axes.iter().position(|&a| a == axis) {
                    j[(row, col + k)] = -1.0;
                }
                col += c_axes.len();
                if m_free {
                    let (cx, cy) = if axis == 0 {
                        (-vk.x, vk.y)
                    } else {
                        (-vk.y, -vk.x)
                    };
                    j[(row, col)] = cx;
                    j[(row, col + 1)] = cy;
                }
                r[row] = -(if axis == 0 {
                    residual[i].x
                } else {
                    residual[i].y
                });
            }
        }
        let Ok(dx) = j.svd(true, true).solve(&r, 1e-12) else {
            return;
        };
        if dx.norm() > 1e-3 {
            return;
        }
        if let Some(w) = walk {
            out.legs[w].d += Point::new(dx[0], dx[1]);
        }
        if let Some(t) = tumble {
            out.legs[t].d += Point::new(dx[2], dx[3]);
        }
        let mut col = 4;
        let mut dc = Point::zeros();
        for &axis in &c_axes {
            dc[axis] = dx[col];
            col += 1;
        }
        let dm = if m_free {
            Point::new(dx[col], dx[col + 1])
        } else {
            Point::zeros()
        };
        for i in 0..n {
            let vk = inst.vertices[choice.vertex_of[i]];
            out.targets[i] += dc + crate::plan::instance::similar(dm, vk);
        }
    }
}
