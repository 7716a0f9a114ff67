//! The field schedule (MODEL.md, "The field schedule") and the coil currents behind it.

use magswarm::field::{
    coil_currents, coil_schedule, field_schedule, max_angular_rate_deg_per_s, primitive_direction,
    FieldError, FieldSample, FieldSettings, Phase, DEFAULT_LIFT_FRACTION,
};
use magswarm::motion::{PivotEnd, Primitive, Schedule, TumbleSense};
use magswarm::problem::{CoilPair, CoilSystem};
use magswarm::sim::UnitState;

const TOL: f64 = 1e-9;
const FIELD_MT: f64 = 10.0;
const GAMMA: f64 = 30.0;

/// A mixed schedule: a pivot walk, both tumbles, a turn, a pivot of odd duration.
fn mixed() -> Schedule {
    let mut s = Schedule::new();
    s.push_walk(PivotEnd::S, 24.0, 6, 0.5);
    s.push(
        Primitive::Tumble {
            sense: TumbleSense::Forward,
        },
        0.5,
    );
    s.push(Primitive::Turn { angle_deg: -75.0 }, 0.37);
    s.push(
        Primitive::Tumble {
            sense: TumbleSense::Backward,
        },
        0.8,
    );
    s.push(Primitive::pivot(PivotEnd::N, -33.0), 0.613);
    s.push(Primitive::pivot(PivotEnd::S, 45.0), 0.25);
    s
}

const HEADING: f64 = 17.0;

fn settings() -> FieldSettings {
    FieldSettings::new(FIELD_MT, GAMMA)
}

fn samples() -> Vec<FieldSample> {
    field_schedule(&mixed(), HEADING, &settings()).unwrap()
}

/// Headings before each step and after the last (from the simulator).
fn headings(schedule: &Schedule, start: f64) -> Vec<f64> {
    let mut st = UnitState::new(start);
    let mut h = vec![start];
    for step in &schedule.steps {
        st = st.after(&step.primitive);
        h.push(st.heading_deg);
    }
    h
}

fn angle_deg(a: &FieldSample, b: &FieldSample) -> f64 {
    let (u, v) = (a.field().normalize(), b.field().normalize());
    u.cross(&v).norm().atan2(u.dot(&v)).to_degrees()
}

fn wrap(deg: f64) -> f64 {
    (deg + 180.0).rem_euclid(360.0) - 180.0
}

#[test]
fn magnitude_is_always_the_set_field() {
    let f = samples();
    assert!(f.len() > 100);
    for s in &f {
        assert!(
            (s.field().norm() - FIELD_MT).abs() < 1e-9,
            "|B| = {} at t = {}",
            s.field().norm(),
            s.t_s
        );
    }
}

#[test]
fn sampling_covers_start_and_end_at_the_rate() {
    let schedule = mixed();
    let f = samples();
    assert!(f[0].t_s.abs() < TOL);
    assert_eq!(f[0].step, None);
    assert_eq!(f[0].phase, Phase::Rest);
    let last = f.last().unwrap();
    assert!((last.t_s - schedule.duration_s()).abs() < TOL);
    assert_eq!(last.step, Some(schedule.len() - 1));
    for w in f.windows(2) {
        let dt = w[1].t_s - w[0].t_s;
        assert!(dt > 0.0 && dt <= 0.01 + TOL, "dt = {dt} at {}", w[0].t_s);
    }
    // A different rate changes the count accordingly.
    let coarse = field_schedule(&schedule, HEADING, &settings().with_sample_rate(10.0)).unwrap();
    assert!(coarse.len() < f.len());
    for w in coarse.windows(2) {
        assert!(w[1].t_s - w[0].t_s <= 0.1 + TOL);
    }
}

#[test]
fn start_is_flat_along_the_heading() {
    let s = samples()[0];
    assert!(s.elevation_deg.abs() < TOL);
    let a = HEADING.to_radians();
    assert!((s.bx_mt - FIELD_MT * a.cos()).abs() < TOL);
    assert!((s.by_mt - FIELD_MT * a.sin()).abs() < TOL);
    assert!(s.bz_mt.abs() < TOL);
}

#[test]
fn each_step_ends_flat_along_the_simulated_heading() {
    let schedule = mixed();
    let h = headings(&schedule, HEADING);
    let f = samples();
    for k in 0..schedule.len() {
        let end = f
            .iter()
            .rfind(|s| s.step == Some(k))
            .expect("every step is sampled");
        assert!((end.fraction - 1.0).abs() < TOL);
        assert!(
            (end.azimuth_deg - h[k + 1]).abs() < TOL,
            "step {k}: {} vs {}",
            end.azimuth_deg,
            h[k + 1]
        );
        assert!(end.elevation_deg.abs() < TOL, "step {k}");
        let a = h[k + 1].to_radians();
        assert!((end.bx_mt - FIELD_MT * a.cos()).abs() < 1e-9);
        assert!((end.by_mt - FIELD_MT * a.sin()).abs() < 1e-9);
        assert!(end.bz_mt.abs() < 1e-9);
    }
}

#[test]
fn sweep_phase_elevation_is_plus_gamma_for_s_and_minus_gamma_for_n() {
    let schedule = mixed();
    let f = samples();
    let mut seen = (0, 0);
    for s in &f {
        let Some(k) = s.step else { continue };
        if let Primitive::Pivot { end, .. } = schedule.steps[k].primitive {
            if s.phase == Phase::Sweep {
                let want = match end {
                    PivotEnd::S => {
                        seen.0 += 1;
                        GAMMA
                    }
                    PivotEnd::N => {
                        seen.1 += 1;
                        -GAMMA
                    }
                };
                assert!((s.elevation_deg - want).abs() < TOL);
                assert!((s.bz_mt - FIELD_MT * want.to_radians().sin()).abs() < 1e-9);
            }
            // Never beyond the lift elevation, and on the right side of the floor.
            match end {
                PivotEnd::S => assert!(s.elevation_deg >= -TOL && s.elevation_deg <= GAMMA + TOL),
                PivotEnd::N => assert!(s.elevation_deg <= TOL && s.elevation_deg >= -GAMMA - TOL),
            }
        }
    }
    assert!(seen.0 > 10 && seen.1 > 10);
}

#[test]
fn pivot_sweep_probed_inside_the_step() {
    let p = Primitive::pivot(PivotEnd::S, 24.0);
    let l = DEFAULT_LIFT_FRACTION;
    // Lift at fixed azimuth.
    let d = primitive_direction(&p, 5.0, l / 2.0, GAMMA, l);
    assert_eq!(d.phase, Phase::Lift);
    assert!((d.azimuth_deg - 5.0).abs() < TOL && (d.elevation_deg - GAMMA / 2.0).abs() < TOL);
    // Sweep: azimuth linear from phi to phi + theta.
    for j in 0..=10 {
        let q = j as f64 / 10.0;
        let d = primitive_direction(&p, 5.0, l + q * (1.0 - 2.0 * l), GAMMA, l);
        assert_eq!(d.phase, Phase::Sweep);
        assert!((d.azimuth_deg - (5.0 + 24.0 * q)).abs() < TOL);
        assert!((d.elevation_deg - GAMMA).abs() < TOL);
    }
    // Lower at the final azimuth.
    let d = primitive_direction(&p, 5.0, 1.0 - l / 2.0, GAMMA, l);
    assert_eq!(d.phase, Phase::Lower);
    assert!((d.azimuth_deg - 29.0).abs() < TOL && (d.elevation_deg - GAMMA / 2.0).abs() < TOL);
}

#[test]
fn tumbles_pass_through_minus_z_forward_and_plus_z_backward() {
    let schedule = mixed();
    let f = samples();
    let h = headings(&schedule, HEADING);
    for (k, step) in schedule.steps.iter().enumerate() {
        let Primitive::Tumble { sense } = step.primitive else {
            continue;
        };
        let inside: Vec<&FieldSample> = f.iter().filter(|s| s.step == Some(k)).collect();
        let bz_min = inside.iter().map(|s| s.bz_mt).fold(f64::INFINITY, f64::min);
        let bz_max = inside
            .iter()
            .map(|s| s.bz_mt)
            .fold(f64::NEG_INFINITY, f64::max);
        // Both tumbles start and are half over on the 10 ms grid, so mid-tumble is sampled.
        match sense {
            TumbleSense::Forward => {
                assert!((bz_min + FIELD_MT).abs() < 1e-9, "min bz {bz_min}");
                assert!(bz_max <= 1e-9);
            }
            TumbleSense::Backward => {
                assert!((bz_max - FIELD_MT).abs() < 1e-9, "max bz {bz_max}");
                assert!(bz_min >= -1e-9);
            }
        }
        // The field stays in the vertical plane through u(phi).
        let a = h[k].to_radians();
        for s in &inside {
            let across = -s.bx_mt * a.sin() + s.by_mt * a.cos();
            assert!(across.abs() < 1e-9);
        }
        // Probed exactly half-way.
        let mid = primitive_direction(&step.primitive, h[k], 0.5, GAMMA, DEFAULT_LIFT_FRACTION);
        let want = -sense.sign();
        assert!((mid.unit().z - want).abs() < 1e-12);
    }
}

#[test]
fn turn_is_horizontal_and_linear() {
    let turn = Primitive::Turn { angle_deg: -75.0 };
    for j in 0..=8 {
        let q = j as f64 / 8.0;
        let d = primitive_direction(&turn, 40.0, q, GAMMA, DEFAULT_LIFT_FRACTION);
        assert_eq!(d.phase, Phase::Turn);
        assert!(d.elevation_deg.abs() < TOL);
        assert!((d.azimuth_deg - (40.0 - 75.0 * q)).abs() < TOL);
    }
}

#[test]
fn no_jumps_between_consecutive_samples() {
    let schedule = mixed();
    let f = samples();
    for w in f.windows(2) {
        let k = w[1].step.expect("only the first sample is the start");
        let rate = max_angular_rate_deg_per_s(&schedule.steps[k], GAMMA, DEFAULT_LIFT_FRACTION);
        let dt = w[1].t_s - w[0].t_s;
        let angle = angle_deg(&w[0], &w[1]);
        assert!(
            angle <= rate * dt + 1e-6,
            "step {k}: {angle} deg in {dt} s at most {rate} deg/s"
        );
    }
}

#[test]
fn constant_rate_within_a_phase() {
    // A fine sampling of one pivot step: equal angles between samples inside each phase.
    let mut s = Schedule::new();
    s.push(Primitive::pivot(PivotEnd::N, -40.0), 0.8);
    let f = field_schedule(&s, 0.0, &settings().with_sample_rate(1000.0)).unwrap();
    for phase in [Phase::Lift, Phase::Sweep, Phase::Lower] {
        let steps: Vec<f64> = f
            .windows(2)
            .filter(|w| w[0].phase == phase && w[1].phase == phase)
            .map(|w| angle_deg(&w[0], &w[1]) / (w[1].t_s - w[0].t_s))
            .collect();
        assert!(steps.len() > 100, "{phase:?}");
        let (lo, hi) = steps.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| {
            (lo.min(r), hi.max(r))
        });
        assert!(hi - lo < 1e-3 * hi, "{phase:?}: {lo} .. {hi}");
    }
    // Lift and sweep rates as documented.
    let rate = max_angular_rate_deg_per_s(&s.steps[0], GAMMA, DEFAULT_LIFT_FRACTION);
    let lift = GAMMA / (0.25 * 0.8);
    let sweep = 40.0 * GAMMA.to_radians().cos() / (0.5 * 0.8);
    assert!((rate - lift.max(sweep)).abs() < TOL);
}

#[test]
fn pivot_walk_changes_ends_through_flat_at_constant_rate() {
    // With equal durations, lowering from +gamma and lifting to -gamma make one motion.
    let mut s = Schedule::new();
    s.push_walk(PivotEnd::S, 20.0, 2, 0.5);
    let f = field_schedule(&s, 0.0, &settings().with_sample_rate(200.0)).unwrap();
    let boundary = f
        .iter()
        .position(|x| x.step == Some(0) && (x.fraction - 1.0).abs() < TOL)
        .unwrap();
    let before = angle_deg(&f[boundary - 1], &f[boundary]);
    let after = angle_deg(&f[boundary], &f[boundary + 1]);
    assert!((before - after).abs() < 1e-9);
    assert!(f[boundary - 1].elevation_deg > 0.0 && f[boundary + 1].elevation_deg < 0.0);
    assert!(wrap(f[boundary - 1].azimuth_deg - f[boundary + 1].azimuth_deg).abs() < TOL);
}

#[test]
fn currents_times_field_constants_give_back_the_field() {
    let coils = CoilSystem::paper();
    let (field, currents) = coil_schedule(&mixed(), HEADING, &settings(), &coils).unwrap();
    assert_eq!(field.len(), currents.len());
    let k: Vec<f64> = coils
        .axes
        .iter()
        .map(CoilPair::field_constant_mt_per_a)
        .collect();
    for (b, i) in field.iter().zip(&currents) {
        assert!((b.t_s - i.t_s).abs() < TOL);
        assert_eq!(b.step, i.step);
        assert!((i.ix_a * k[0] - b.bx_mt).abs() < 1e-9);
        assert!((i.iy_a * k[1] - b.by_mt).abs() < 1e-9);
        assert!((i.iz_a * k[2] - b.bz_mt).abs() < 1e-9);
    }
}

#[test]
fn paper_coils_at_ten_millitesla_stay_within_eight_amperes() {
    let coils = CoilSystem::paper();
    assert!((coils.current_limit_a - 8.0).abs() < TOL);
    let (_, currents) = coil_schedule(&mixed(), HEADING, &settings(), &coils).unwrap();
    // A field along each axis is met too: heading 0 (x), 90 (y), tumbles (z).
    let (_, along_axes) = coil_schedule(&mixed(), 0.0, &settings(), &coils).unwrap();
    let mut peak = [0.0f64; 3];
    for i in currents.iter().chain(&along_axes) {
        for (p, c) in peak.iter_mut().zip(i.currents()) {
            assert!(c.abs() <= 8.0 + 1e-9, "{c} A at {}", i.t_s);
            *p = p.max(c.abs());
        }
    }
    // The currents are real: each axis carries a sizeable share of the limit.
    assert!(peak.iter().all(|&p| p > 4.0), "{peak:?}");
}

#[test]
fn too_large_a_field_is_refused_naming_time_and_axis() {
    let coils = CoilSystem::paper();
    let strong = FieldSettings::new(50.0, GAMMA);
    // Heading 0: the start is already 50 mT along x.
    let err = coil_schedule(&mixed(), 0.0, &strong, &coils).unwrap_err();
    match err {
        FieldError::CurrentLimit {
            t_s,
            step,
            axis,
            current_a,
            limit_a,
        } => {
            assert!(t_s.abs() < TOL);
            assert_eq!(step, None);
            assert_eq!(axis, 'x');
            assert!(current_a > 8.0 && (limit_a - 8.0).abs() < TOL);
        }
        other => panic!("unexpected {other:?}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("t = 0.0000 s") && msg.contains(" x "), "{msg}");

    // A field that only the z coils cannot make: 12 mT, within the x limit along a weak
    // heading of 45 deg, too much on z in the first tumble.
    let mut s = Schedule::new();
    s.push(
        Primitive::Tumble {
            sense: TumbleSense::Forward,
        },
        0.5,
    );
    let k: Vec<f64> = coils
        .axes
        .iter()
        .map(CoilPair::field_constant_mt_per_a)
        .collect();
    let field = 8.0 * k[2] * 1.1;
    assert!(field * 45f64.to_radians().cos() < 8.0 * k[0].min(k[1]));
    let f = field_schedule(&s, 45.0, &FieldSettings::new(field, GAMMA)).unwrap();
    match coil_currents(&f, &coils).unwrap_err() {
        FieldError::CurrentLimit {
            t_s,
            step,
            axis,
            current_a,
            ..
        } => {
            assert_eq!(axis, 'z');
            assert_eq!(step, Some(0));
            // First sample past 8 A: |sin(pi t / 0.5)| > 1 / 1.1.
            let bound = (1.0f64 / 1.1).asin() / std::f64::consts::PI * 0.5;
            assert!(t_s > bound && t_s < bound + 0.01 + TOL, "t = {t_s}");
            assert!(current_a < -8.0);
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn bad_settings_are_refused() {
    let s = mixed();
    for rate in [0.0, -5.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            field_schedule(&s, 0.0, &settings().with_sample_rate(rate)),
            Err(FieldError::SampleRate(_))
        ));
    }
    for b in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            field_schedule(&s, 0.0, &FieldSettings::new(b, GAMMA)),
            Err(FieldError::FieldMagnitude(_))
        ));
    }
    for g in [0.0, 90.0, -10.0, f64::NAN] {
        assert!(matches!(
            field_schedule(&s, 0.0, &FieldSettings::new(FIELD_MT, g)),
            Err(FieldError::LiftElevation(_))
        ));
    }
    for l in [0.0, 0.5, 0.7] {
        assert!(matches!(
            field_schedule(&s, 0.0, &settings().with_lift_fraction(l)),
            Err(FieldError::LiftFraction(_))
        ));
    }
    let mut bad = Schedule::new();
    bad.push(Primitive::Turn { angle_deg: 10.0 }, 0.0);
    assert!(matches!(
        field_schedule(&bad, 0.0, &settings()),
        Err(FieldError::Duration { step: 0, .. })
    ));
    assert!(matches!(
        field_schedule(&s, f64::NAN, &settings()),
        Err(FieldError::Heading(_))
    ));
    assert!(matches!(
        field_schedule(&s, 0.0, &settings().with_sample_rate(1e12)),
        Err(FieldError::TooManySamples { .. })
    ));
}

#[test]
fn other_lift_fractions_stay_continuous() {
    let schedule = mixed();
    for l in [0.1, 0.4] {
        let st = settings().with_lift_fraction(l).with_sample_rate(400.0);
        let f = field_schedule(&schedule, HEADING, &st).unwrap();
        for w in f.windows(2) {
            let k = w[1].step.unwrap();
            let rate = max_angular_rate_deg_per_s(&schedule.steps[k], GAMMA, l);
            assert!(angle_deg(&w[0], &w[1]) <= rate * (w[1].t_s - w[0].t_s) + 1e-6);
        }
    }
}
