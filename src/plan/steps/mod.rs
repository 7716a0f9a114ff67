//! The whole-step core: for a target (A, B) of the swarm's own space and a starting heading, a
//! short schedule that reaches it exactly, and a lower bound on the primitives of any schedule
//! that does.
//!
//! Every robot ends at `p_i + s_i A + t_i B` (MODEL.md), so the core plans one unit robot. A
//! pivot step moves it at most `sin(theta_max / 2)` and a tumble exactly one unit, which gives
//! the bound ([`step_bound`]). Schedules are made in whole steps from the start: a [`shape`]
//! fixes the primitives (walks, runs of tumbles, turns) and its sweeps and turn angles are
//! fitted to the target exactly; [`search`] proposes the shapes of each length, shortest
//! first. The caller judges each schedule (robots apart, inside the workspace) and takes the
//! first it accepts.

pub mod goal;
pub mod search;
pub mod shape;

use super::settings::{at_most, positive_up_to, within, SettingsError};
use crate::geometry::Point;
use crate::motion::Schedule;
use search::{guesses, run_options};
use shape::{Room, Sweeps};

/// What the core may use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLimits {
    pub sweeps: Sweeps,
    /// Whether turns in place may be used.
    pub turns: bool,
    /// Seconds per primitive.
    pub step_s: f64,
}

/// Settings of the core's search, with their defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoreSettings {
    /// Primitives beyond the bound tried before the core gives up (default 6).
    pub extra_steps: usize,
    /// Guesses fitted per length and turn count, the closest first (default 24).
    pub fits_per_length: usize,
    /// Largest distance (unit robot) from the target that counts as on it (default 1e-11).
    pub tolerance: f64,
}

impl CoreSettings {
    /// Whether every setting is within its range: `extra_steps` at most
    /// [`MAX_EXTRA_STEPS`], `fits_per_length` from 1 to [`MAX_FITS_PER_LENGTH`], `tolerance`
    /// above 0 and at most 1e-6.
    pub fn validate(&self) -> Result<(), SettingsError> {
        at_most("extra_steps", self.extra_steps, MAX_EXTRA_STEPS)?;
        within(
            "fits_per_length",
            self.fits_per_length,
            1,
            MAX_FITS_PER_LENGTH,
        )?;
        positive_up_to("tolerance", self.tolerance, 1e-6)
    }
}

/// Most primitives beyond the bound the core may try: each length tries every shape again.
pub const MAX_EXTRA_STEPS: usize = 24;

/// Most guesses fitted per length and turn count.
pub const MAX_FITS_PER_LENGTH: usize = 1_000;

impl Default for CoreSettings {
    fn default() -> Self {
        CoreSettings {
            extra_steps: 6,
            fits_per_length: 24,
            tolerance: 1e-11,
        }
    }
}

/// Guesses ranked by their room, per guess fitted: the rest, farther from the target, are
/// dropped before their room is measured.
const RANKED_PER_FIT: usize = 4;

/// Distance below which a displacement counts as none (unit robot).
const NONE: f64 = 1e-9;

/// Pivot steps at least needed for `a`: each moves the unit robot by `sin(|theta| / 2)`, at
/// most `sin(theta_max / 2)` and at least `sin(theta_min / 2)` (so one step cannot make less).
pub fn pivot_floor(a: Point, sweeps: &Sweeps) -> usize {
    let len = a.norm();
    if len <= NONE {
        return 0;
    }
    let most = (sweeps.max_deg / 2.0).to_radians().sin();
    let least = (sweeps.min_deg / 2.0).to_radians().sin();
    let k = (len / most - 1e-9).ceil().max(1.0) as usize;
    if k == 1 && len < least - 1e-12 {
        2
    } else {
        k
    }
}

/// Tumbles at least needed for `b`: each adds a unit vector, so `|B|` of them, and one only for
/// `|B| = 1`.
pub fn tumble_floor(b: Point) -> usize {
    let len = b.norm();
    if len <= NONE {
        0
    } else if (len - 1.0).abs() <= NONE {
        1
    } else {
        ((len - 1e-9).ceil() as usize).max(2)
    }
}

/// A lower bound on the primitives of every schedule that reaches (A, B).
pub fn step_bound(a: Point, b: Point, sweeps: &Sweeps) -> usize {
    pivot_floor(a, sweeps) + tumble_floor(b)
}

/// Pivot steps at least needed for `a` when the A path must stay out of the open `discs`
/// (centre, radius): pairs of robots with equal tumble lengths closer than their distance
/// (MODEL.md). A pivot step carries A along an arc of radius 1/2 through its sweep, at most
/// `theta_max / 2` long, over a chord of at most `sin(theta_max / 2)` that lies within the
/// arc's sagitta of it: so both the shortest path around the discs, in arcs, and the one
/// around the discs shrunk by the sagitta, in chords, bound the steps.
pub fn detour_floor(a: Point, discs: &[(Point, f64)], sweeps: &Sweeps) -> usize {
    let half = (sweeps.max_deg / 2.0).to_radians();
    let sagitta = crate::plan::instance::zigzag(sweeps.max_deg);
    let path = |less: f64| {
        let shrunk: Vec<(Point, f64)> = (discs.iter())
            .filter(|&&(_, r)| r > less)
            .map(|&(c, r)| (c, r - less))
            .collect();
        crate::plan::detour::shortest_path_around_discs(Point::zeros(), a, &shrunk)
    };
    let steps = (path(0.0) / half).max(path(sagitta) / half.sin());
    // The floor of a straight A, with its one-step special case, holds too.
    ((steps - 1e-9).ceil().max(0.0) as usize).max(pivot_floor(a, sweeps))
}

/// The discs of A where two of `pairs` ((p_i - p_j, s_i - s_j, t_i - t_j, distance)) are
/// too close, for the pairs whose tumble lengths are equal (the others' relative position
/// moves with B too).
pub fn close_discs(pairs: &[(Point, f64, f64, f64)]) -> Vec<(Point, f64)> {
    pairs
        .iter()
        .filter(|&&(_, ds, dt, r)| ds.abs() > 1e-9 && dt.abs() <= 1e-9 && r > 0.0)
        .map(|&(dp, ds, _, r)| (-dp / ds, r / ds.abs()))
        .collect()
}

/// Room (mm) a plan keeps beyond the verifier's limits: the core checks the room at quarter
/// sweeps, and a pair's relative path bows between them by less than this (at 9 mm of
/// separation difference and sweeps to 90 degrees, 0.04 mm).
pub const PLAN_MARGIN_MM: f64 = 0.05;

/// The room of robots `robots` starting at `starts`: every pair the minimum distance apart,
/// every centre its footprint's half diagonal inside the workspace, each with
/// [`PLAN_MARGIN_MM`] to spare.
pub fn room(
    inst: &crate::plan::instance::Instance,
    robots: &[crate::robot::Robot],
    starts: &[Point],
) -> Room {
    let r = inst.limits.min_distance_mm;
    let mut pairs = Vec::new();
    if r > 0.0 {
        for i in 0..robots.len() {
            for j in i + 1..robots.len() {
                let (ri, rj) = (&robots[i], &robots[j]);
                pairs.push((
                    starts[i] - starts[j],
                    ri.primary_separation() - rj.primary_separation(),
                    ri.tumble_length - rj.tumble_length,
                    r + PLAN_MARGIN_MM,
                ));
            }
        }
    }
    let (hw, hh) = (inst.workspace.width / 2.0, inst.workspace.height / 2.0);
    let robots = robots
        .iter()
        .zip(starts)
        .map(|(robot, &p)| {
            let m = crate::plan::instance::Instance::reach(robot) + PLAN_MARGIN_MM;
            (
                p,
                robot.primary_separation(),
                robot.tumble_length,
                Point::new(-hw + m, -hh + m),
                Point::new(hw - m, hh - m),
            )
        })
        .collect();
    Room { pairs, robots }
}

/// What the core found.
#[derive(Debug, Clone)]
pub struct Found {
    pub schedule: Schedule,
    /// The bound of [`step_bound`], with the pivot steps of [`detour_floor`] around the
    /// room's discs (less [`PLAN_MARGIN_MM`]): no schedule to (A, B) that keeps the robots
    /// apart is shorter.
    pub bound: usize,
}

/// The shortest schedule the core finds from heading `heading_deg` to (A, B) that `accept`
/// takes, trying lengths from the bound up to `settings.extra_steps` more; `None` also when
/// the settings are invalid ([`CoreSettings::validate`]).
pub fn reach(
    a: Point,
    b: Point,
    heading_deg: f64,
    limits: &StepLimits,
    settings: &CoreSettings,
    room: &Room,
    accept: &mut dyn FnMut(&Schedule) -> bool,
) -> Option<Found> {
    settings.validate().ok()?;
    let sweeps = &limits.sweeps;
    // The robots' distances may force A around their discs: more pivot steps. The room
    // keeps `PLAN_MARGIN_MM` more than every plan must; the bound takes the distance every
    // plan keeps.
    let kept: Vec<_> = (room.pairs.iter())
        .map(|&(dp, ds, dt, r)| (dp, ds, dt, r - PLAN_MARGIN_MM))
        .collect();
    let m0 = detour_floor(a, &close_discs(&kept), sweeps);
    let k0 = tumble_floor(b);
    let bound = m0 + k0;
    let max_turns = if limits.turns { 3 } else { 0 };
    for total in bound..=bound + settings.extra_steps {
        for turns in 0..=max_turns.min(total - bound) {
            let mut pool = Vec::new();
            for tumbles in k0..=k0 + 1 {
                let Some(pivots) = total.checked_sub(tumbles + turns) else {
                    continue;
                };
                if pivots < m0 {
                    continue;
                }
                for runs in run_options(b, tumbles, NONE) {
                    pool.extend(guesses((a, b), heading_deg, &runs, pivots, turns, sweeps));
                }
            }
            // Closest first, counting how far each breaks the room (for the closest
            // `RANKED_PER_FIT` times as many as are fitted: the room costs more than the miss).
            pool.sort_by(|x, y| x.miss.total_cmp(&y.miss));
            pool.truncate(RANKED_PER_FIT * settings.fits_per_length);
            for g in &mut pool {
                g.miss += g.shape.violation(heading_deg, &g.z, sweeps, room);
            }
            pool.sort_by(|x, y| x.miss.total_cmp(&y.miss));
            for g in pool.into_iter().take(settings.fits_per_length) {
                let Some(z) =
                    g.shape
                        .fit(heading_deg, g.z, sweeps, (a, b), room, settings.tolerance)
                else {
                    continue;
                };
                let schedule = g.shape.schedule(&z, sweeps, limits.step_s);
                if accept(&schedule) {
                    return Some(Found { schedule, bound });
                }
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{PivotEnd, Primitive, TumbleSense};
    use crate::sim::UnitState;
    use rand::{Rng, SeedableRng};

    /// Sweeps from 5 degrees to `max_deg`, turns allowed, half a second a step.
    fn limits(max_deg: f64) -> StepLimits {
        StepLimits {
            sweeps: Sweeps {
                min_deg: 5.0,
                max_deg,
            },
            turns: true,
            step_s: 0.5,
        }
    }

    /// A random schedule of pivot groups and tumbles (no turns).
    fn planted(rng: &mut rand_chacha::ChaCha8Rng, sweeps: &Sweeps) -> Schedule {
        let mut s = Schedule::new();
        for _ in 0..rng.gen_range(1..4) {
            let mut end = if rng.gen() { PivotEnd::S } else { PivotEnd::N };
            let mut sign = if rng.gen() { 1.0 } else { -1.0 };
            for _ in 0..rng.gen_range(0..8) {
                let m = rng.gen_range(sweeps.min_deg..=sweeps.max_deg);
                s.push(Primitive::pivot(end, sign * m), 0.5);
                end = end.other();
                sign = -sign;
            }
            for _ in 0..rng.gen_range(0..3) {
                let sense = if rng.gen() {
                    TumbleSense::Forward
                } else {
                    TumbleSense::Backward
                };
                s.push(Primitive::Tumble { sense }, 0.5);
            }
        }
        s
    }

    #[test]
    fn planted_targets_are_reached_exactly_and_the_bound_holds() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let limits = limits(45.0);
        let sweeps = limits.sweeps;
        let (mut longer, mut total) = (0, 0);
        let (mut extra, mut planted_extra) = (0, 0);
        for case in 0..60 {
            let plan = planted(&mut rng, &sweeps);
            let heading = rng.gen_range(-180.0..180.0);
            let end = UnitState::new(heading).after_schedule(&plan);
            let bound = step_bound(end.a, end.b, &sweeps);
            assert!(
                bound <= plan.len(),
                "{case}: bound {bound} > {}",
                plan.len()
            );
            let found = reach(
                end.a,
                end.b,
                heading,
                &limits,
                &CoreSettings {
                    extra_steps: 8,
                    ..Default::default()
                },
                &Room::default(),
                &mut |_| true,
            )
            .unwrap_or_else(|| panic!("{case}: no schedule for {plan:?}"));
            let got = UnitState::new(heading).after_schedule(&found.schedule);
            assert!(
                (got.a - end.a).norm() + (got.b - end.b).norm() < 1e-9,
                "{case}"
            );
            for step in &found.schedule.steps {
                if let Primitive::Pivot { sweep_deg, .. } = step.primitive {
                    let m = sweep_deg.abs();
                    assert!(
                        m >= sweeps.min_deg - 1e-9 && m <= sweeps.max_deg + 1e-9,
                        "{case}: {m}"
                    );
                }
            }
            total += 1;
            extra += found.schedule.len() - bound;
            planted_extra += plan.len() - bound;
            if found.schedule.len() > plan.len() {
                longer += 1;
            }
        }
        // Planted schedules are random, so most are far above the bound; the core's are not.
        assert!(
            longer * 10 <= total,
            "{longer} of {total} longer than planted"
        );
        assert!(
            2 * extra <= planted_extra,
            "{extra} steps above the bounds, planted {planted_extra}"
        );
    }

    #[test]
    fn a_disc_across_the_way_raises_the_floor_and_the_core_goes_around_it() {
        let limits = limits(40.0);
        let sweeps = limits.sweeps;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut planned = 0;
        for case in 0..12 {
            let len = rng.gen_range(3.0..6.0);
            let dir = rng.gen_range(-180.0..180.0_f64).to_radians();
            let a = Point::new(len * dir.cos(), len * dir.sin());
            // A disc on the straight way, off its middle to one side.
            let side = Point::new(-a.y, a.x) / len * rng.gen_range(-0.2..0.2);
            let (centre, radius) = (0.5 * a + side, 0.3 * len);
            let floor = detour_floor(a, &[(centre, radius)], &sweeps);
            assert!(floor > pivot_floor(a, &sweeps), "{case}: {floor}");
            // A pair of robots whose separations differ by 1 is too close exactly in that
            // disc; the room keeps the plan margin more.
            let room = Room {
                pairs: vec![(-centre, 1.0, 0.0, radius + PLAN_MARGIN_MM)],
                robots: Vec::new(),
            };
            let Some(found) = reach(
                a,
                Point::zeros(),
                0.0,
                &limits,
                &CoreSettings::default(),
                &room,
                &mut |_| true,
            ) else {
                continue;
            };
            planned += 1;
            assert!(found.bound >= floor, "{case}");
            let mut state = UnitState::new(0.0);
            let mut pivots = 0;
            for step in &found.schedule.steps {
                state = state.after(&step.primitive);
                pivots += usize::from(matches!(step.primitive, Primitive::Pivot { .. }));
                assert!(
                    (state.a - centre).norm() >= radius,
                    "{case}: inside the disc"
                );
            }
            assert!(
                pivots >= floor,
                "{case}: {pivots} pivot steps, floor {floor}"
            );
        }
        assert!(planned >= 8, "{planned} of 12 planned");
    }
}
