//! Whole-step variants: a solution again with its tumble legs made whole (aimed, rounded,
//! turned off their line, or moved before the walks) and the rest re-solved.

use super::balanced_tumbles::tilted_in_balance;
use super::least_time::min_time_apart_in;
use super::linearisation::Linearisation;
use super::model::{Carry, LegRule, Model, Stage, StartRoom};
use super::polish::finish;
use super::{Continuous, Leg};
use crate::geometry::Point;
use crate::plan::choices::Choice;
use crate::plan::instance::Instance;
use crate::problem::StartRegion;
use crate::robot::Robot;

/// Largest swarm whose whole-step variants include tumble legs turned off their line.
const TILTED_UP_TO: usize = 12;

/// One rule of [`whole_step_variants`]: the legs, the first walk's side, whether tumble legs
/// are aimed, how their lengths are rounded, and to which side (+1, -1) they are turned off
/// their line, if they are.
type VariantRule<'a> = (&'a [Leg], f64, bool, Option<bool>, Option<f64>);

/// `sol` again with its tumble legs made whole, the other legs and the pose re-solved for the
/// least time within `sol`'s error. A tumble leg of whole length along a heading the schedule
/// already has is one run of tumbles without a turn; one of fractional length needs two runs
/// and a change of heading between them. Variants: each leg along its own direction, or
/// aimed (along the heading the walk before it leaves, or the initial heading before any
/// walk), with its length rounded up or to the nearest whole; the first walk along its own
/// direction or aimed across the initial heading; and all the tumbling moved before the walks;
/// for small swarms also fractional tumble legs rounded up and turned off their line (where
/// rounded up along it they fail); and tumble legs on one line made whole in balance
/// ([`tilted_in_balance`]). The variants that solve, without repeats.
///
/// Where `sol` keeps a designed start at its margin from a wall across the initial heading,
/// also the plan that walks first from the initial heading, with its starts nearer to that
/// wall ([`StartRoom::WalkFirst`]), and its own variants.
pub fn whole_step_variants(inst: &Instance, choice: &Choice, sol: &Continuous) -> Vec<Continuous> {
    let mut out = variants_in(inst, choice, sol, StartRoom::Reach);
    if let Some(room) = walk_first(inst, choice, sol) {
        let state = Linearisation::default();
        if let Ok(Some(base)) = min_time_apart_in(inst, choice, sol.error_sq, state, None, room) {
            out.extend(variants_in(inst, choice, &base, room));
            out.push(base);
        }
    }
    out
}

/// [`StartRoom::WalkFirst`] where it can shorten `sol`: the initial heading lies along an
/// axis, and some designed start of `sol` is at its margin from a wall across it, where the
/// start region reaches nearer to that wall and a pivot step needs less room.
fn walk_first(inst: &Instance, choice: &Choice, sol: &Continuous) -> Option<StartRoom> {
    let quarter = inst.heading_deg / 90.0;
    let region = inst.start_region?;
    if (quarter - quarter.round()).abs() > 1e-9 {
        return None;
    }
    // Heading along x: the walk goes across it, along y.
    let axis = if quarter.round().rem_euclid(2.0) == 0.0 {
        1
    } else {
        0
    };
    let half = [inst.workspace.width / 2.0, inst.workspace.height / 2.0][axis];
    let (lowest, highest) = match region {
        StartRegion::Rectangle { min, max } => (min[axis], max[axis]),
        StartRegion::Segment { from, to } => (from[axis].min(to[axis]), from[axis].max(to[axis])),
    };
    let pressed =
        choice
            .robots
            .iter()
            .zip(&sol.starts)
            .zip(&inst.slots)
            .any(|((robot, p), slot)| {
                let mar = inst.margin(robot);
                let limit = half - mar;
                let beyond = if p[axis] > 0.0 {
                    highest > limit
                } else {
                    lowest < -limit
                };
                slot.start.is_none()
                    && Instance::pivot_step_room(robot) < mar - 1e-9
                    && p[axis].abs() >= limit - 1e-6
                    && beyond
            });
    pressed.then_some(StartRoom::WalkFirst { axis })
}

/// [`whole_step_variants`] with designed starts kept from the walls as `room` says.
fn variants_in(
    inst: &Instance,
    choice: &Choice,
    sol: &Continuous,
    room: StartRoom,
) -> Vec<Continuous> {
    // Shorter than this, a leg is solver noise and made empty.
    const NOISE: f64 = 1e-4;
    let w = inst.pivot_cost();
    let lim = inst.limits;
    // Half the sweep of the whole-step walk of `d`.
    let walk_half = |d: Point| -> f64 {
        let len = d.norm();
        let m = (len * w - 1e-9).ceil().max(1.0);
        let half = (len / m).min(1.0).asin().to_degrees();
        half.clamp(lim.sweep_min_deg / 2.0, lim.sweep_max_deg / 2.0)
    };
    // The heading lines (unit vectors, either sense) where the walk of `d` may leave the
    // robots: its steps swing the heading to either side of its normal by half its sweep.
    let walk_end = |d: Point| -> [Point; 2] {
        let half = walk_half(d);
        let normal = crate::geometry::rotate(d / d.norm(), 90.0);
        [
            crate::geometry::rotate(normal, half),
            crate::geometry::rotate(normal, -half),
        ]
    };
    // The closest to `along` of the unit vectors `lines`, either sense.
    let nearest_of = |lines: Vec<Point>, along: Point| {
        lines
            .into_iter()
            .map(|u| if u.dot(&along) < 0.0 { -u } else { u })
            .max_by(|a, b| a.dot(&along).total_cmp(&b.dot(&along)))
            .expect("a heading")
    };
    // The solution's legs, and all its tumbling moved before the walks (from the initial
    // heading, whose line it may take without a turn).
    let mut first = sol.legs.clone();
    let tumbling: Point = first.iter().filter(|l| !l.walk).map(|l| l.d).sum();
    for (k, leg) in first.iter_mut().enumerate() {
        if !leg.walk {
            leg.d = if k == 0 { tumbling } else { Point::zeros() };
        }
    }
    // The first walk: along its own direction (0), or half a sweep to one side (+1, -1) of
    // the initial heading's normal; tumble legs along their own directions or aimed; their
    // lengths rounded up (Some(true)), to the nearest (Some(false)), or kept (None).
    // The last (small swarms only): where a limit on a tumble leg's own line pins its length,
    // so that rounded up along that line it fails, rounded up and turned off the line by as
    // much as keeps its reach along it, either way.
    let mut rules: Vec<VariantRule> = Vec::new();
    for side in [0.0, 1.0, -1.0] {
        for aimed in [false, true] {
            for up in [true, false] {
                rules.push((&sol.legs, side, aimed, Some(up), None));
            }
        }
    }
    // With a walk first, no tumbling moves before the walks.
    let tumbles_first = room == StartRoom::Reach;
    if tumbles_first {
        rules.push((&first, 0.0, false, None, None));
        for aimed in [false, true] {
            for up in [true, false] {
                rules.push((&first, 0.0, aimed, Some(up), None));
            }
        }
    }
    if inst.n() <= TILTED_UP_TO {
        for side in [1.0, -1.0] {
            rules.push((&sol.legs, 0.0, false, Some(true), Some(side)));
            if tumbles_first {
                rules.push((&first, 0.0, false, Some(true), Some(side)));
            }
        }
    }
    // Each variant's legs, and for a turned one those of the variant that must have failed.
    type Fixings = Vec<(usize, LegRule)>;
    let mut plans: Vec<(Fixings, Option<Fixings>)> = Vec::new();
    for (legs, walk_side, aimed, whole, tilt) in rules {
        let mut fixed = Vec::new();
        let mut along_line = Vec::new();
        let mut before: Option<Point> = None; // the last walk leg that moves
        for (k, leg) in legs.iter().enumerate() {
            let len = leg.d.norm();
            if leg.walk {
                // The variant keeps the solution's legs: no walk where it had none.
                if len <= NOISE {
                    fixed.push((k, LegRule::Fixed(Point::zeros())));
                } else {
                    // The first walk starts from the initial heading line (tumbles before
                    // it, aimed, keep it): it goes across it, half a sweep off.
                    if walk_side != 0.0 && before.is_none() {
                        let normal = crate::geometry::rotate(
                            crate::geometry::heading_vector(inst.heading_deg),
                            90.0,
                        );
                        let line = crate::geometry::rotate(normal, walk_side * walk_half(leg.d));
                        fixed.push((k, LegRule::Along(nearest_of(vec![line], leg.d / len))));
                    }
                    before = Some(leg.d);
                }
                continue;
            }
            if len <= NOISE {
                fixed.push((k, LegRule::Fixed(Point::zeros())));
                continue;
            }
            let along = leg.d / len;
            if let Some(side) = tilt {
                if len.fract() <= NOISE || len.fract() >= 1.0 - NOISE {
                    // Turned only where every tumble leg is fractional.
                    fixed.clear();
                    break;
                }
                let turn = (len / len.ceil()).acos().to_degrees();
                let dir = crate::geometry::rotate(along, side * turn);
                fixed.push((k, LegRule::Fixed(dir * len.ceil())));
                along_line.push((k, LegRule::Fixed(along * len.ceil())));
                continue;
            }
            let dir = if aimed {
                let lines = match before {
                    Some(walk) => walk_end(walk).to_vec(),
                    None => vec![crate::geometry::heading_vector(inst.heading_deg)],
                };
                nearest_of(lines, along)
            } else {
                along
            };
            let reach = leg.d.dot(&dir).max(0.0);
            let length = match whole {
                Some(true) => reach.ceil(),
                Some(false) => reach.round(),
                None => reach,
            };
            fixed.push((k, LegRule::Fixed(dir * length)));
        }
        if fixed.is_empty() {
            continue;
        }
        // The walk and empty legs are the same in the variant along the line.
        if tilt.is_some() {
            let mut base: Fixings = fixed.clone();
            for &(k, rule) in &along_line {
                if let Some(slot) = base.iter_mut().find(|(j, _)| *j == k) {
                    slot.1 = rule;
                }
            }
            along_line = base;
        }
        let same = |a: &(Fixings, Option<Fixings>)| a.0 == fixed;
        let unchanged = fixed.iter().all(|&(k, rule)| match rule {
            LegRule::Fixed(d) => (sol.legs[k].d - d).norm() <= 1e-9,
            LegRule::Along(_) => false,
        });
        if !unchanged && !plans.iter().any(same) {
            plans.push((fixed, tilt.map(|_| along_line)));
        }
    }
    for fixed in tilted_in_balance(&sol.legs, NOISE) {
        if !plans.iter().any(|p| p.0 == fixed) {
            plans.push((fixed, None));
        }
    }
    let mut solved: Vec<(Fixings, Option<Continuous>)> = Vec::with_capacity(plans.len());
    for (fixed, needs_failed) in plans {
        let base_solved =
            needs_failed.is_some_and(|base| solved.iter().any(|(f, s)| *f == base && s.is_some()));
        if !base_solved {
            let found = solve_with_fixed_legs(inst, choice, sol.error_sq, &fixed, room);
            solved.push((fixed, found));
        }
    }
    solved.into_iter().filter_map(|(_, s)| s).collect()
}

/// The least-time solution with the legs `fixed` (leg, d) within squared error `error_sq`;
/// `None` when it does not solve or forms the pattern outside its centre range.
fn solve_with_fixed_legs(
    inst: &Instance,
    choice: &Choice,
    error_sq: f64,
    fixed: &[(usize, LegRule)],
    room: StartRoom,
) -> Option<Continuous> {
    let model = Model {
        inst,
        choice,
        room,
        carry: Carry::Free,
        fixed_legs: fixed,
    };
    let (mut alt, _) = model
        .solve_stage(Stage::Time { error_sq }, Linearisation::default())
        .ok()?;
    if inst
        .formation_centre
        .is_some_and(|fc| !formed_inside(&alt, &choice.robots, fc))
    {
        return None;
    }
    let mut legs = Vec::new();
    for &(k, rule) in fixed {
        if let LegRule::Fixed(d) = rule {
            alt.legs[k].d = d;
            legs.push(k);
        }
    }
    finish(inst, choice, &mut alt, error_sq, &legs);
    Some(alt)
}

/// Whether the robots' centroid where the whole-step plan forms the pattern lies in `range`:
/// after the last walk leg that the step synthesis keeps (it folds shorter walk legs into the
/// longest); when none is that long, after the first walk leg, which takes them all; with no
/// walk at all, at the starts.
pub(super) fn formed_inside(
    sol: &Continuous,
    robots: &[Robot],
    range: crate::problem::Region2,
) -> bool {
    let moves = sol.legs.iter().any(|l| l.walk && l.d.norm() > 1e-9);
    let last_walk = sol
        .legs
        .iter()
        .rposition(|l| l.walk && l.d.norm() >= crate::plan::WALK_FOLD_UNITS)
        .or_else(|| sol.legs.iter().position(|l| l.walk).filter(|_| moves));
    let at = sol.station(robots, last_walk.map_or(0, |k| k + 1));
    let c = at.iter().sum::<Point>() / at.len().max(1) as f64;
    let within = |r: crate::problem::Interval, v: f64| r.min - 1e-6 <= v && v <= r.max + 1e-6;
    within(range.x, c.x) && within(range.y, c.y)
}
