//! Readable summaries of planning reports.

use crate::motion::Primitive;
use crate::pipeline::Report;
use std::fmt::Write;

/// A text summary: status, numbers, per-robot lines and the schedule in runs.
pub fn text(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{} [{}]: {}", r.problem, r.planner, r.status.as_str());
    if let Some(why) = &r.reason {
        let _ = writeln!(s, "  reason: {why}");
    }
    for note in &r.notes {
        let _ = writeln!(s, "  note: {note}");
    }
    let (pivots, tumbles, turns) = r.counts();
    if let Some(plan) = &r.plan {
        let _ = writeln!(
            s,
            "  steps {} ({pivots} pivot, {tumbles} tumble, {turns} turn), duration {:.1} s, planning {:.2} ms",
            plan.schedule.len(),
            plan.schedule.duration_s(),
            r.solve_ms
        );
    } else {
        let _ = writeln!(s, "  planning {:.2} ms", r.solve_ms);
    }
    if r.objective.is_some() {
        let lb = r
            .lower_bound_s
            .map_or("none".into(), |v| format!("{v:.1} s"));
        let gap = r
            .gap
            .map_or("none".into(), |g| format!("{:.2} %", 100.0 * g));
        let _ = writeln!(
            s,
            "  duration lower bound {lb}, gap {gap}{}",
            if r.optimal { ", optimal" } else { "" }
        );
        if r.status == crate::status::Status::Approximate {
            let eb = r
                .error_bound_mm
                .map_or("none".into(), |v| format!("{v:.4} mm"));
            let _ = writeln!(
                s,
                "  RMS pattern error {:.4} mm, lower bound {eb}",
                r.objective.unwrap_or(0.0)
            );
        }
    }
    if let Some(v) = &r.verification {
        let _ = writeln!(
            s,
            "  simulated: max error {:.2e} mm, min robot distance {:.3} mm, min wall clearance {:.3} mm{}",
            v.max_error_mm,
            v.min_pair_distance_mm,
            v.min_wall_clearance_mm,
            if v.min_obstacle_clearance_mm.is_finite() { format!(", min obstacle clearance {:.3} mm", v.min_obstacle_clearance_mm) } else { String::new() }
        );
    }
    if let (Some(plan), Some(v)) = (&r.plan, &r.verification) {
        for (i, robot) in plan.robots.iter().enumerate() {
            let (p0, q, f) = (plan.starts[i], plan.targets[i], v.finals[i]);
            let _ = writeln!(
                s,
                "  {:<8} s = {} mm, t = {} mm: start ({:.3}, {:.3}) -> target ({:.3}, {:.3}), final ({:.6}, {:.6}), error {:.2e} mm",
                robot.name, robot.primary_separation(), robot.tumble_length, p0.x, p0.y, q.x, q.y, f.x, f.y, v.errors[i]
            );
        }
        let _ = writeln!(s, "  schedule:");
        for line in runs(
            &plan
                .schedule
                .steps
                .iter()
                .map(|st| st.primitive)
                .collect::<Vec<_>>(),
        ) {
            let _ = writeln!(s, "    {line}");
        }
    }
    s
}

/// The schedule in runs: a walk of alternating pivot steps as one line, tumbles likewise.
fn runs(prims: &[Primitive]) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < prims.len() {
        match prims[i] {
            Primitive::Pivot { end, sweep_deg, .. } => {
                // A walk: ends and sweep signs alternate (magnitudes may differ).
                let mut j = i + 1;
                let (mut lo, mut hi) = (sweep_deg.abs(), sweep_deg.abs());
                while let Some(Primitive::Pivot {
                    end: e,
                    sweep_deg: s,
                    ..
                }) = prims.get(j)
                {
                    let (prev_end, prev_sweep) = match prims[j - 1] {
                        Primitive::Pivot { end, sweep_deg, .. } => (end, sweep_deg),
                        _ => unreachable!("a walk holds pivot steps only"),
                    };
                    if *e == prev_end || s.signum() == prev_sweep.signum() {
                        break;
                    }
                    lo = lo.min(s.abs());
                    hi = hi.max(s.abs());
                    j += 1;
                }
                let sweeps = if hi - lo > 1e-9 {
                    format!(", sweeps {lo:.3} to {hi:.3} deg")
                } else {
                    String::new()
                };
                out.push(format!(
                    "walk {} steps from P({end:?}, {sweep_deg:+.6} deg){sweeps}",
                    j - i
                ));
                i = j;
            }
            Primitive::Tumble { sense } => {
                let mut j = i + 1;
                while j < prims.len() && matches!(prims[j], Primitive::Tumble { .. }) {
                    j += 1;
                }
                out.push(format!(
                    "tumble {} times from T({:+})",
                    j - i,
                    sense.sign() as i32
                ));
                i = j;
            }
            Primitive::Turn { angle_deg } => {
                out.push(format!("turn {angle_deg:+.6} deg"));
                i += 1;
            }
        }
    }
    out
}
