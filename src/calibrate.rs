//! Calibration from tracking data: per robot its effective pivot separation and tumble length,
//! and the camera's similarity transform, fitted by nonlinear least squares (argmin's L-BFGS).
//!
//! Robot i is at `p_i(0) + s_i A(t) + t_i B(t)` in the workspace, where (A(t), B(t)) is what the
//! schedule has done to a unit robot by time t (inside a step, along its true motion,
//! [`crate::sim::unit_motion`]) and `p_i(0)` is the plan's start. The camera sees
//! `k R(phi) x + o`. The fit minimises the summed squared distance between what the camera saw
//! and that model over `s_i`, `t_i`, `phi`, `ln k` and `o`, from the nominal values and the
//! similarity that best maps the nominal model onto the sightings (closed form).

use crate::geometry::rotate;
use crate::geometry::Point;
use crate::input::{PlanFile, Sighting};
use crate::sim::{unit_motion, UnitState};
use argmin::core::{CostFunction, Error, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use thiserror::Error;

/// Why a calibration was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CalibrationError {
    /// The schedule and the sightings cannot tell this parameter.
    #[error("the schedule cannot identify {0}")]
    Unidentifiable(String),
    #[error("the least-squares fit did not converge: {0}")]
    Fit(String),
}

/// What the fit found.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub separations: Vec<f64>,
    pub tumble_lengths: Vec<f64>,
    /// camera = scale R(rotation) workspace + offset.
    pub rotation_deg: f64,
    pub scale: f64,
    pub offset: Point,
    /// Root mean square distance (mm, camera frame) between sightings and the fit, per robot.
    pub rms_residual_mm: Vec<f64>,
}

/// One sighting with the unit displacements at its time.
struct Sample {
    robot: usize,
    a: Point,
    b: Point,
    at: Point,
}

/// (A, B) of a unit robot at time `t_s` of the plan's schedule.
fn unit_at(plan: &PlanFile, t_s: f64) -> (Point, Point) {
    let mut state = UnitState::new(plan.heading_deg);
    let mut t0 = 0.0;
    for step in &plan.schedule.steps {
        let t1 = t0 + step.duration_s;
        if t_s < t1 {
            let f = ((t_s - t0) / step.duration_s).clamp(0.0, 1.0);
            let (da, db, _) = unit_motion(&step.primitive, state.heading_deg, f);
            return (state.a + da, state.b + db);
        }
        state = state.after(&step.primitive);
        t0 = t1;
    }
    (state.a, state.b)
}

/// The fitted quantities, packed: [phi (rad), ln k, o_x, o_y, s_1.., t_1..].
struct Fit<'a> {
    plan: &'a PlanFile,
    samples: &'a [Sample],
}

impl Fit<'_> {
    fn n(&self) -> usize {
        self.plan.names.len()
    }

    /// Residuals (camera frame) and, if asked, the gradient of half their squared sum.
    fn evaluate(&self, x: &[f64], gradient: Option<&mut Vec<f64>>) -> (f64, Vec<Point>) {
        let n = self.n();
        let (phi, k, o) = (x[0], x[1].exp(), Point::new(x[2], x[3]));
        let deg = phi.to_degrees();
        let mut g = vec![0.0; x.len()];
        let mut cost = 0.0;
        let mut residuals = Vec::with_capacity(self.samples.len());
        for s in self.samples {
            let (sep, tum) = (x[4 + s.robot], x[4 + n + s.robot]);
            let w = self.plan.starts[s.robot] + sep * s.a + tum * s.b;
            let rw = rotate(w, deg);
            let r = k * rw + o - s.at;
            cost += 0.5 * r.norm_squared();
            g[0] += k * rotate(rw, 90.0).dot(&r);
            g[1] += k * rw.dot(&r);
            g[2] += r.x;
            g[3] += r.y;
            g[4 + s.robot] += k * rotate(s.a, deg).dot(&r);
            g[4 + n + s.robot] += k * rotate(s.b, deg).dot(&r);
            residuals.push(r);
        }
        if let Some(out) = gradient {
            *out = g;
        }
        (cost, residuals)
    }
}

impl CostFunction for Fit<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> {
        Ok(self.evaluate(x, None).0)
    }
}

impl Gradient for Fit<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, x: &Vec<f64>) -> Result<Vec<f64>, Error> {
        let mut g = Vec::new();
        self.evaluate(x, Some(&mut g));
        Ok(g)
    }
}

/// The similarity (phi rad, k, o) that best maps `from` onto `to` (least squares, closed form).
fn similarity(from: &[Point], to: &[Point]) -> (f64, f64, Point) {
    let m = from.len().max(1) as f64;
    let (cf, ct) = (from.iter().sum::<Point>() / m, to.iter().sum::<Point>() / m);
    let (mut dot, mut cross, mut norm) = (0.0, 0.0, 0.0);
    for (f, t) in from.iter().zip(to) {
        let (f, t) = (f - cf, t - ct);
        dot += f.dot(&t);
        cross += f.x * t.y - f.y * t.x;
        norm += f.norm_squared();
    }
    let phi = cross.atan2(dot);
    let k = if norm > 0.0 {
        dot.hypot(cross) / norm
    } else {
        1.0
    };
    let o = ct - k * rotate(cf, phi.to_degrees());
    (phi, k, o)
}

/// Most L-BFGS iterations of a calibration.
const MAX_ITERS: u64 = 2_000;

/// Fit `plan`'s robots and the camera to `sightings`.
pub fn calibrate(plan: &PlanFile, sightings: &[Sighting]) -> Result<Calibration, CalibrationError> {
    let n = plan.names.len();
    let samples: Vec<Sample> = sightings
        .iter()
        .map(|s| {
            let (a, b) = unit_at(plan, s.t_s);
            Sample {
                robot: s.robot,
                a,
                b,
                at: s.at,
            }
        })
        .collect();
    // Each robot's separation and tumble length need sightings where pivot walking and
    // tumbling moved it, and moved it differently.
    for (i, name) in plan.names.iter().enumerate() {
        let mine: Vec<&Sample> = samples.iter().filter(|s| s.robot == i).collect();
        let (mut aa, mut bb, mut ab) = (0.0, 0.0, 0.0);
        for s in &mine {
            aa += s.a.norm_squared();
            bb += s.b.norm_squared();
            ab += s.a.dot(&s.b);
        }
        if aa < 1e-6 {
            return Err(CalibrationError::Unidentifiable(format!(
                "the pivot separation of robot '{name}' (no sighting after a pivot step moved it)"
            )));
        }
        if bb < 1e-6 {
            return Err(CalibrationError::Unidentifiable(format!(
                "the tumble length of robot '{name}' (no sighting after a tumble moved it)"
            )));
        }
        if aa * bb - ab * ab < 1e-6 * aa * bb {
            return Err(CalibrationError::Unidentifiable(format!(
                "the pivot separation and tumble length of robot '{name}' apart (its pivot and tumble displacements are parallel in every sighting)"
            )));
        }
    }
    let nominal: Vec<Point> = samples
        .iter()
        .map(|s| {
            plan.starts[s.robot]
                + plan.separations[s.robot] * s.a
                + plan.tumble_lengths[s.robot] * s.b
        })
        .collect();
    let seen: Vec<Point> = samples.iter().map(|s| s.at).collect();
    let (phi, k, o) = similarity(&nominal, &seen);
    if !(k > 0.0 && k.is_finite()) {
        return Err(CalibrationError::Unidentifiable(
            "the camera's scale (every sighting at one place)".into(),
        ));
    }
    let mut x0 = vec![phi, k.ln(), o.x, o.y];
    x0.extend(&plan.separations);
    x0.extend(&plan.tumble_lengths);
    let fit = Fit {
        plan,
        samples: &samples,
    };
    let line = MoreThuenteLineSearch::new();
    let solver = LBFGS::new(line, 10)
        .with_tolerance_grad(1e-12)
        .and_then(|s| s.with_tolerance_cost(1e-16))
        .map_err(|e| CalibrationError::Fit(e.to_string()))?;
    let result = Executor::new(
        Fit {
            plan,
            samples: &samples,
        },
        solver,
    )
    .configure(|s| s.param(x0).max_iters(MAX_ITERS))
    .run()
    .map_err(|e| CalibrationError::Fit(e.to_string()))?;
    let x = result
        .state()
        .get_best_param()
        .cloned()
        .ok_or_else(|| CalibrationError::Fit("no point".into()))?;
    let (_, residuals) = fit.evaluate(&x, None);
    let rms_residual_mm = (0..n)
        .map(|i| {
            let (sum, count) = samples
                .iter()
                .zip(&residuals)
                .filter(|(s, _)| s.robot == i)
                .fold((0.0, 0usize), |(sum, c), (_, r)| {
                    (sum + r.norm_squared(), c + 1)
                });
            (sum / count.max(1) as f64).sqrt()
        })
        .collect();
    Ok(Calibration {
        rotation_deg: x[0].to_degrees(),
        scale: x[1].exp(),
        offset: Point::new(x[2], x[3]),
        separations: x[4..4 + n].to_vec(),
        tumble_lengths: x[4 + n..4 + 2 * n].to_vec(),
        rms_residual_mm,
    })
}

/// Where the calibrated model puts robot `robot` at `t_s`, in the camera's frame.
pub fn predicted(plan: &PlanFile, cal: &Calibration, robot: usize, t_s: f64) -> Point {
    let (a, b) = unit_at(plan, t_s);
    let w = plan.starts[robot] + cal.separations[robot] * a + cal.tumble_lengths[robot] * b;
    cal.scale * rotate(w, cal.rotation_deg) + cal.offset
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::Sighting;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// The hexagon's plan, as its files would say.
    fn plan() -> PlanFile {
        let problem = crate::load_problem(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/hexagon.toml"),
        )
        .unwrap();
        let report =
            crate::pipeline::solve(&problem, crate::plan::planner("relaxed").unwrap().as_ref());
        let p = report.plan.unwrap();
        PlanFile {
            names: p.robots.iter().map(|r| r.name.clone()).collect(),
            separations: p.robots.iter().map(|r| r.primary_separation()).collect(),
            tumble_lengths: p.robots.iter().map(|r| r.tumble_length).collect(),
            starts: p.starts.clone(),
            heading_deg: p.heading_deg,
            schedule: p.schedule.clone(),
        }
    }

    /// Sightings of robots with separations 5-10 % below nominal and tumbles 3 % short, by a
    /// camera turned 3 deg, scaled 1.02 and shifted, with 0.3 mm noise: every robot in every
    /// frame of a 30 frames-per-second camera.
    fn tracking(plan: &PlanFile) -> (Calibration, Vec<Sighting>) {
        let n = plan.names.len();
        let truth = Calibration {
            separations: (0..n)
                .map(|i| plan.separations[i] * (0.90 + 0.05 * (i as f64 / n as f64)))
                .collect(),
            tumble_lengths: plan.tumble_lengths.iter().map(|t| t * 0.97).collect(),
            rotation_deg: 3.0,
            scale: 1.02,
            offset: Point::new(5.0, -3.0),
            rms_residual_mm: vec![0.0; n],
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let noise = Normal::new(0.0, 0.3).unwrap();
        // A camera at 30 frames per second, and every step's end.
        let mut times = Vec::new();
        let mut t = 0.0;
        for step in &plan.schedule.steps {
            let frames = (step.duration_s * 30.0).ceil() as usize;
            times.extend((0..frames).map(|f| t + f as f64 * step.duration_s / frames as f64));
            t += step.duration_s;
        }
        times.push(t);
        let sightings = times
            .iter()
            .flat_map(|&t_s| (0..n).map(move |i| (t_s, i)))
            .map(|(t_s, robot)| Sighting {
                t_s,
                robot,
                at: predicted(plan, &truth, robot, t_s)
                    + Point::new(noise.sample(&mut rng), noise.sample(&mut rng)),
            })
            .collect();
        (truth, sightings)
    }

    #[test]
    fn synthetic_tracking_recovers_separations_and_camera() {
        let plan = plan();
        let (truth, sightings) = tracking(&plan);
        let cal = calibrate(&plan, &sightings).unwrap();
        for (got, want) in cal.separations.iter().zip(&truth.separations) {
            assert!(
                (got / want - 1.0).abs() < 0.01,
                "separation {got} vs {want}"
            );
        }
        for (got, want) in cal.tumble_lengths.iter().zip(&truth.tumble_lengths) {
            assert!(
                (got / want - 1.0).abs() < 0.01,
                "tumble length {got} vs {want}"
            );
        }
        assert!(
            (cal.rotation_deg - truth.rotation_deg).abs() < 0.1,
            "{}",
            cal.rotation_deg
        );
        assert!(
            (cal.scale / truth.scale - 1.0).abs() < 1e-3,
            "{}",
            cal.scale
        );
        assert!((cal.offset - truth.offset).norm() < 0.5, "{}", cal.offset);
        for r in &cal.rms_residual_mm {
            assert!(*r > 0.2 && *r < 0.6, "residuals are the noise: {r}");
        }
    }

    #[test]
    fn a_schedule_without_tumbles_cannot_tell_the_tumble_length() {
        let mut plan = plan();
        plan.schedule
            .steps
            .retain(|s| !matches!(s.primitive, crate::Primitive::Tumble { .. }));
        let (_, sightings) = tracking(&plan);
        let err = calibrate(&plan, &sightings).unwrap_err();
        assert!(
            matches!(&err, CalibrationError::Unidentifiable(what) if what.contains("tumble length")),
            "{err}"
        );
    }
}

/// `calibration.csv`: one row per robot.
#[derive(Default, serde::Serialize)]
struct CalibrationRow<'a> {
    robot: &'a str,
    #[serde(serialize_with = "crate::export::finite")]
    nominal_pivot_separation_mm: f64,
    #[serde(serialize_with = "crate::export::finite")]
    pivot_separation_mm: f64,
    #[serde(serialize_with = "crate::export::finite")]
    nominal_tumble_length_mm: f64,
    #[serde(serialize_with = "crate::export::finite")]
    tumble_length_mm: f64,
    #[serde(serialize_with = "crate::export::finite")]
    rms_residual_mm: f64,
}

/// `camera.csv`: camera = scale R(rotation) workspace + offset.
#[derive(Default, serde::Serialize)]
struct CameraRow {
    #[serde(serialize_with = "crate::export::finite")]
    rotation_deg: f64,
    #[serde(serialize_with = "crate::export::finite")]
    scale: f64,
    #[serde(serialize_with = "crate::export::finite")]
    offset_x_mm: f64,
    #[serde(serialize_with = "crate::export::finite")]
    offset_y_mm: f64,
}

/// Why the outputs could not be written.
#[derive(Debug, Error)]
pub enum OutputError {
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    #[error(transparent)]
    Figure(#[from] crate::figure::FigureError),
    #[error("{0}")]
    Problem(String),
}

/// Write `calibration.csv`, `camera.csv`, `fit.svg` and, with the plan's `problem`,
/// `calibrated.toml` (its robots with the fitted separations and tumble lengths) into `dir`.
pub fn write(
    dir: &std::path::Path,
    plan: &PlanFile,
    cal: &Calibration,
    sightings: &[Sighting],
    problem: Option<&crate::Problem>,
) -> Result<(), OutputError> {
    use crate::export::{write_csv_file, write_rows, write_text};
    let rows = (0..plan.names.len()).map(|i| CalibrationRow {
        robot: &plan.names[i],
        nominal_pivot_separation_mm: plan.separations[i],
        pivot_separation_mm: cal.separations[i],
        nominal_tumble_length_mm: plan.tumble_lengths[i],
        tumble_length_mm: cal.tumble_lengths[i],
        rms_residual_mm: cal.rms_residual_mm[i],
    });
    write_csv_file(&dir.join("calibration.csv"), |w| write_rows(w, rows))?;
    let camera = CameraRow {
        rotation_deg: cal.rotation_deg,
        scale: cal.scale,
        offset_x_mm: cal.offset.x,
        offset_y_mm: cal.offset.y,
    };
    write_csv_file(&dir.join("camera.csv"), |w| write_rows(w, [camera]))?;
    write_text(&dir.join("fit.svg"), &fit_svg(plan, cal, sightings)?)?;
    if let Some(problem) = problem {
        let mut calibrated = problem.clone();
        for slot in &mut calibrated.slots {
            let Some(i) = plan.names.iter().position(|n| *n == slot.name) else {
                return Err(OutputError::Problem(format!(
                    "the problem has robot '{}', the plan has not",
                    slot.name
                )));
            };
            let robot = slot.robot.get_or_insert_with(|| {
                crate::Robot::new(
                    slot.name.clone(),
                    plan.separations[i],
                    plan.tumble_lengths[i],
                    crate::Footprint {
                        length: plan.tumble_lengths[i],
                        width: crate::robot::DEFAULT_WIDTH_MM,
                    },
                )
            });
            robot.pivot_separations = vec![cal.separations[i]];
            robot.tumble_length = cal.tumble_lengths[i];
        }
        calibrated.inventory.clear();
        calibrated.description = format!("{} (calibrated from tracking data)", problem.description);
        write_text(
            &dir.join("calibrated.toml"),
            &crate::input::to_toml(&calibrated),
        )?;
    }
    Ok(())
}

/// The sightings (dots) and the calibrated model's paths (lines), in the camera's frame.
fn fit_svg(
    plan: &PlanFile,
    cal: &Calibration,
    sightings: &[Sighting],
) -> Result<String, crate::figure::FigureError> {
    use plotters::prelude::*;
    let end: f64 = plan.schedule.duration_s();
    let paths: Vec<Vec<(f64, f64)>> = (0..plan.names.len())
        .map(|i| {
            (0..=400)
                .map(|k| predicted(plan, cal, i, end * k as f64 / 400.0))
                .map(|p| (p.x, p.y))
                .collect()
        })
        .collect();
    let all = paths
        .iter()
        .flatten()
        .copied()
        .chain(sightings.iter().map(|s| (s.at.x, s.at.y)));
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for (x, y) in all {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    if !(lo.0.is_finite() && hi.0.is_finite() && lo.1.is_finite() && hi.1.is_finite()) {
        return Err(crate::figure::FigureError::NonFinite("the fit".into()));
    }
    let pad = 0.05 * (hi.0 - lo.0).max(hi.1 - lo.1).max(1.0);
    let title = "tracking: sightings (dots) and the calibrated model (lines), camera frame";
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 640)).into_drawing_area();
        let draw = || -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(
                    "calibration fit",
                    ("sans-serif", 16).into_font().style(FontStyle::Bold),
                )
                .margin(16)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(lo.0 - pad..hi.0 + pad, lo.1 - pad..hi.1 + pad)?;
            chart
                .configure_mesh()
                .x_desc("camera x (mm)")
                .y_desc("camera y (mm)")
                .label_style(("sans-serif", 12))
                .draw()?;
            for (i, path) in paths.iter().enumerate() {
                let colour = Palette99::pick(i).to_rgba();
                chart.draw_series(
                    sightings
                        .iter()
                        .filter(|s| s.robot == i)
                        .map(|s| Circle::new((s.at.x, s.at.y), 1, colour.filled())),
                )?;
                chart
                    .draw_series(LineSeries::new(path.clone(), colour.stroke_width(1)))?
                    .label(plan.names[i].clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE)
                .border_style(BLACK)
                .draw()?;
            root.present()
        };
        draw().map_err(|e| crate::figure::FigureError::Draw(e.to_string()))?;
    }
    Ok(crate::figure::with_title(&svg, title, "Each robot's sightings as dots and the calibrated model's path as a line of the same colour, in the camera's frame"))
}
