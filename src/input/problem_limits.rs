//! The `[limits]` and `[coils]` tables of a problem file (see problems/README.md).

use super::problem_schema::{RawCoils, RawLimits};
use super::ranges;
use super::Checker;
use crate::problem::{CoilPair, CoilSystem, Limits, PAPER_FIELD_MT};

pub(super) fn limits(check: &mut Checker, raw: &RawLimits) -> Option<Limits> {
    let d = Limits::default();
    // Sweeps of 180 degrees and more, and lifts of 90 and more, are not motions at all: say so
    // before the plausible range does.
    let at_most = |check: &mut Checker, key: &str, v: Option<f64>, bound: f64| match v {
        Some(v) if v >= bound => {
            check.fail(
                format!("limits.{key}"),
                format!("must be below {bound}, got {v}"),
            );
            false
        }
        _ => true,
    };
    let sweep_ok = at_most(check, "sweep_max_deg", raw.sweep_max_deg, 180.0)
        & at_most(check, "sweep_min_deg", raw.sweep_min_deg, 180.0);
    let lift_ok = at_most(check, "lift_elevation_deg", raw.lift_elevation_deg, 90.0);
    let mut get = |key: &str, v: Option<f64>, default: f64, range: &ranges::Plausible| match v {
        None => Some(default),
        Some(v) => check.within(&format!("limits.{key}"), v, range),
    };
    let sweep = &ranges::SWEEP_LIMIT_DEG;
    let (sweep_min_deg, sweep_max_deg) = if sweep_ok {
        (
            get("sweep_min_deg", raw.sweep_min_deg, d.sweep_min_deg, sweep),
            get("sweep_max_deg", raw.sweep_max_deg, d.sweep_max_deg, sweep),
        )
    } else {
        (None, None)
    };
    let step_rate_hz = get(
        "step_rate_hz",
        raw.step_rate_hz,
        d.step_rate_hz,
        &ranges::STEP_RATE_HZ,
    );
    let field_mt = get("field_mT", raw.field_mt, d.field_mt, &ranges::FIELD_MT);
    let lift = if lift_ok {
        get(
            "lift_elevation_deg",
            raw.lift_elevation_deg,
            d.lift_elevation_deg,
            &ranges::LIFT_ELEVATION_DEG,
        )
    } else {
        None
    };
    let min_distance = get(
        "min_distance_mm",
        raw.min_distance_mm,
        d.min_distance_mm,
        &ranges::MIN_DISTANCE_MM,
    );
    let obstacle_clearance = get(
        "obstacle_clearance_mm",
        raw.obstacle_clearance_mm,
        d.obstacle_clearance_mm,
        &ranges::OBSTACLE_CLEARANCE_MM,
    );
    if let (Some(lo), Some(hi)) = (sweep_min_deg, sweep_max_deg) {
        if lo > hi {
            check.fail(
                "limits.sweep_min_deg",
                format!("{lo} is larger than limits.sweep_max_deg {hi}"),
            );
        }
    }
    Some(Limits {
        sweep_min_deg: sweep_min_deg?,
        sweep_max_deg: sweep_max_deg?,
        turn_in_place: raw.turn_in_place.unwrap_or(d.turn_in_place),
        step_rate_hz: step_rate_hz?,
        field_mt: field_mt?,
        lift_elevation_deg: lift?,
        min_distance_mm: min_distance?,
        obstacle_clearance_mm: obstacle_clearance?,
    })
}

pub(super) fn coils(check: &mut Checker, raw: &RawCoils) -> Option<CoilSystem> {
    if let Some(p) = &raw.preset {
        if p != "paper" {
            check.fail(
                "coils.preset",
                format!("unknown preset '{p}' (known: paper)"),
            );
        }
    }
    let base = CoilSystem::paper();
    let current_limit_a = match raw.current_limit_a {
        Some(v) => check.within("coils.current_limit_A", v, &ranges::CURRENT_A),
        None => Some(base.current_limit_a),
    };
    let limit = current_limit_a.unwrap_or(base.current_limit_a);
    // Default turns: enough for 10 mT at the current limit.
    let mut axes = base.axes.map(|a| CoilPair {
        turns: CoilPair::turns_for(a.radius_mm, a.separation_mm, PAPER_FIELD_MT, limit),
        ..a
    });
    let mut ok = true;
    for (k, (name, pair)) in [("x", &raw.x), ("y", &raw.y), ("z", &raw.z)]
        .into_iter()
        .enumerate()
    {
        let default = axes[k];
        let pair = pair.as_ref();
        let mut get = |key: &str, v: Option<f64>, default: f64| match v {
            Some(v) => check.within(&format!("coils.{name}.{key}"), v, &ranges::COIL_MM),
            None => Some(default),
        };
        let radius_mm = get(
            "radius_mm",
            pair.and_then(|p| p.radius_mm),
            default.radius_mm,
        );
        let separation_mm = get(
            "separation_mm",
            pair.and_then(|p| p.separation_mm),
            default.separation_mm,
        );
        let (Some(radius_mm), Some(separation_mm)) = (radius_mm, separation_mm) else {
            ok = false;
            continue;
        };
        let turns = match pair.and_then(|p| p.turns) {
            Some(t) => check.within(&format!("coils.{name}.turns"), t, &ranges::COIL_TURNS),
            None => Some(CoilPair::turns_for(
                radius_mm,
                separation_mm,
                PAPER_FIELD_MT,
                limit,
            )),
        };
        let Some(turns) = turns else {
            ok = false;
            continue;
        };
        axes[k] = CoilPair {
            radius_mm,
            separation_mm,
            turns,
        };
        let constant = axes[k].field_constant_mt_per_a();
        if !(turns.is_finite() && constant.is_finite() && constant > 0.0) {
            check.fail(
                format!("coils.{name}"),
                "radius, separation and current limit give no usable field constant",
            );
            ok = false;
        }
    }
    let current_limit_a = current_limit_a.filter(|_| ok)?;
    Some(CoilSystem {
        axes,
        current_limit_a,
    })
}
