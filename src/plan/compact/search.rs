//! The refit cache, the public refits of a schedule, and the [`shorten`] search over shorter
//! shapes with its limits.

use super::fit::refit;
use super::moves::shorter;
use super::shape::{from_schedule, schedule_of, Prim};
use super::Goal;
use crate::geometry::Point;
use crate::motion::Schedule;
use std::collections::HashMap;
use std::sync::Mutex;

/// Longest schedule [`shorten`] works on (both the fits and their cost grow with its length).
pub const MAX_PRIMITIVES: usize = 120;
/// Largest pairs of robots x primitives [`shorten`] works on with a [`Room`](super::Room) (each
/// evaluation checks every pair at every primitive's end).
pub const MAX_ROOM_WORK: usize = 20_000;

/// Refits already made, shared by the searches of one problem: the same shape from the same
/// start often comes up again (both move orders begin alike, and options share schedules),
/// and a refit depends on nothing else. Holds at most what the searches' fit budgets allow.
#[derive(Debug, Default)]
pub struct FitCache {
    fits: Mutex<HashMap<Vec<u64>, Option<Vec<f64>>>>,
}

impl FitCache {
    pub fn new() -> Self {
        FitCache::default()
    }

    /// Forget every refit.
    pub fn clear(&self) {
        if let Ok(mut m) = self.fits.lock() {
            *m = HashMap::new();
        }
    }

    /// [`refit`], remembered.
    fn refit(&self, prims: &[Prim], z0: Vec<f64>, goal: &Goal) -> Option<Vec<f64>> {
        let key = fit_key(prims, &z0, goal);
        if let Some(found) = self.fits.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return found;
        }
        let found = refit(prims, z0, goal, false);
        if let Ok(mut m) = self.fits.lock() {
            m.insert(key, found.clone());
        }
        found
    }
}

/// Everything a refit depends on, bit for bit.
fn fit_key(prims: &[Prim], z0: &[f64], goal: &Goal) -> Vec<u64> {
    let mut key: Vec<u64> = [
        goal.a.x,
        goal.a.y,
        goal.b.x,
        goal.b.y,
        goal.heading_deg,
        goal.sweep_min_deg,
        goal.sweep_max_deg,
    ]
    .iter()
    .map(|v| v.to_bits())
    .collect();
    for p in prims {
        key.extend(match *p {
            Prim::Pivot { end, sign } => [0, end.to_bits(), sign.to_bits()],
            Prim::Tumble { sense } => [1, sense.to_bits(), 0],
            Prim::Turn => [2, 0, 0],
        });
    }
    key.extend(z0.iter().map(|v| v.to_bits()));
    if let Some(room) = &goal.room {
        let points = room.starts.iter().chain(&room.half);
        key.extend(points.flat_map(|p| [p.x.to_bits(), p.y.to_bits()]));
        key.extend(room.seps.iter().chain(room.tumbles).map(|v| v.to_bits()));
        key.push(room.min_distance_mm.to_bits());
        key.push(room.along_primitives as u64);
        key.push(room.patient as u64);
    }
    key
}

/// `schedule`'s shape with its sweeps and turns refitted to make `goal` exactly (from the
/// goal's heading); `None` when the shape cannot, or is longer than [`MAX_PRIMITIVES`].
pub fn refit_schedule(goal: &Goal, schedule: &Schedule) -> Option<Schedule> {
    if schedule.len() > MAX_PRIMITIVES {
        return None;
    }
    let (prims, z0) = from_schedule(schedule, goal);
    let z = refit(&prims, z0, goal, false)?;
    Some(schedule_of(&prims, &z, goal))
}

/// `schedule`'s shape with its sweeps and turns refitted to come as near `goal` as the fit
/// gets (least squares in (A, B) unit displacements, exact where the shape can); `None` when
/// the fit does not run or the shape is longer than [`MAX_PRIMITIVES`].
pub fn refit_nearest(goal: &Goal, schedule: &Schedule) -> Option<Schedule> {
    if schedule.len() > MAX_PRIMITIVES {
        return None;
    }
    let (prims, z0) = from_schedule(schedule, goal);
    let z = refit(&prims, z0, goal, true)?;
    Some(schedule_of(&prims, &z, goal))
}

/// Which moves of a round [`shorten`] tries first. The search takes the first move that fits
/// and is accepted, so the order can lead it to different ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// Dropping a primitive before merging a turn into a pivot step.
    DropsFirst,
    /// Merging a turn into a pivot step before dropping a primitive.
    MergesFirst,
}

/// Schedules that fit but are refused (each costs the caller a verification) before the
/// search gives up.
const MAX_REFUSED: usize = 4;

/// Shorten `schedule` (which makes `goal`) one primitive at a time, while a shorter shape
/// refits exactly and `accept` takes its schedule, trying each round's moves in `order`; at
/// most `max_fits` refits and [`MAX_REFUSED`] refused schedules, and none after `deadline`
/// (the shortest accepted so far is kept).
pub fn shorten(
    goal: &Goal,
    schedule: &Schedule,
    order: Order,
    max_fits: usize,
    cache: &FitCache,
    deadline: Option<std::time::Instant>,
    accept: &mut dyn FnMut(&Schedule) -> bool,
) -> Shortened {
    let mut out = Shortened {
        schedule: None,
        refused: false,
    };
    if schedule.len() > MAX_PRIMITIVES {
        return out;
    }
    let (mut prims, mut z) = from_schedule(schedule, goal);
    let (mut fits, mut refused) = (0, 0);
    'rounds: loop {
        for (p, v) in shorter(&prims, &z, goal, order) {
            if fits >= max_fits || refused >= MAX_REFUSED {
                break 'rounds;
            }
            if deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                break 'rounds;
            }
            fits += 1;
            if let Some(v) = cache.refit(&p, v, goal) {
                let s = schedule_of(&p, &v, goal);
                if accept(&s) {
                    (prims, z) = (p, v);
                    out.schedule = Some(s);
                    continue 'rounds;
                }
                refused += 1;
                out.refused = true;
            }
        }
        break;
    }
    out
}

/// The fewest primitives of any schedule that makes (A, B): a pivot step moves the unit
/// robot's A by at most sin(theta_max / 2), a tumble its B by exactly one; turns count none.
pub fn least_primitives(a: Point, b: Point, sweep_max_deg: f64) -> usize {
    let reach = (0.5 * sweep_max_deg).to_radians().sin();
    let up = |x: f64| (x - 1e-9).ceil().max(0.0) as usize;
    up(a.norm() / reach) + up(b.norm())
}

/// What [`shorten`] found.
#[derive(Debug, Clone)]
pub struct Shortened {
    /// The shortest accepted schedule, if one is shorter than the given one.
    pub schedule: Option<Schedule>,
    /// Whether `accept` refused a schedule that fitted (a search with a [`Room`](super::Room) may do
    /// better).
    pub refused: bool,
}
