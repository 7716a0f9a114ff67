//! A shape's primitives with their variables (z), and the conversions between a schedule and
//! a shape with its variables.

use super::Goal;
use crate::motion::{PivotEnd, Primitive, Schedule, TumbleSense};

/// One primitive of a shape with its variable, if any.
#[derive(Debug, Clone, Copy)]
pub(super) enum Prim {
    Pivot { end: f64, sign: f64 },
    Tumble { sense: f64 },
    Turn,
}

/// The schedule of a solved shape.
pub(super) fn schedule_of(prims: &[Prim], z: &[f64], goal: &Goal) -> Schedule {
    let (lo, hi) = (goal.sweep_min_deg, goal.sweep_max_deg);
    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    let mut out = Schedule::new();
    let mut k = 0;
    for p in prims {
        let prim = match *p {
            Prim::Pivot { end, sign } => {
                let sweep = sign * (mid + half * z[k].sin());
                k += 1;
                let end = if end > 0.0 { PivotEnd::S } else { PivotEnd::N };
                Primitive::pivot(end, sweep.clamp(-hi, hi))
            }
            Prim::Tumble { sense } => Primitive::Tumble {
                sense: if sense > 0.0 {
                    TumbleSense::Forward
                } else {
                    TumbleSense::Backward
                },
            },
            Prim::Turn => {
                let a = crate::plan::synthesis::wrap_deg(z[k].to_degrees());
                k += 1;
                Primitive::Turn { angle_deg: a }
            }
        };
        out.push(prim, goal.step_s);
    }
    out
}

/// A schedule as primitives of a shape and their variables (z), so it can be refitted.
pub(super) fn from_schedule(s: &Schedule, goal: &Goal) -> (Vec<Prim>, Vec<f64>) {
    let (lo, hi) = (goal.sweep_min_deg, goal.sweep_max_deg);
    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    let mut prims = Vec::with_capacity(s.len());
    let mut z = Vec::new();
    for step in &s.steps {
        match step.primitive {
            Primitive::Pivot { end, sweep_deg, .. } => {
                prims.push(Prim::Pivot {
                    end: if end == PivotEnd::S { 1.0 } else { -1.0 },
                    sign: if sweep_deg < 0.0 { -1.0 } else { 1.0 },
                });
                let x = if half > 0.0 {
                    ((sweep_deg.abs() - mid) / half).clamp(-1.0, 1.0)
                } else {
                    0.0
                };
                z.push(x.asin());
            }
            Primitive::Tumble { sense } => prims.push(Prim::Tumble {
                sense: if sense == TumbleSense::Forward {
                    1.0
                } else {
                    -1.0
                },
            }),
            Primitive::Turn { angle_deg } => {
                prims.push(Prim::Turn);
                z.push(angle_deg.to_radians());
            }
        }
    }
    (prims, z)
}

/// A primitive with its variable (tumbles have none).
pub(super) type Item = (Prim, Option<f64>);

pub(super) fn items(prims: &[Prim], z: &[f64]) -> Vec<Item> {
    let mut vars = z.iter();
    prims
        .iter()
        .map(|p| match p {
            Prim::Tumble { .. } => (*p, None),
            _ => (*p, vars.next().copied()),
        })
        .collect()
}

pub(super) fn unzip(items: Vec<Item>) -> (Vec<Prim>, Vec<f64>) {
    let z = items.iter().filter_map(|i| i.1).collect();
    (items.into_iter().map(|i| i.0).collect(), z)
}
