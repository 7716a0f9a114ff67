//! What `magswarm robustness` writes: `robustness.csv` (one row per run, mode and robot),
//! `summary.md` (per problem: open-loop error, closed-loop error and floor side by side, with
//! steps and re-plan times) and `<problem>/cdf.svg` (the worst-robot final errors' CDFs).

use super::{quantiles, Mode, Run};
use crate::export::{finite, finite_opt, write_csv_file, write_rows, write_text, ExportError};
use crate::figure::{with_title, FigureError};
use plotters::prelude::*;
use serde::Serialize;
use std::path::Path;

/// One problem's Monte Carlo.
pub struct Study<'a> {
    pub problem: &'a str,
    pub robots: Vec<String>,
    /// Steps of the open-loop plan.
    pub plan_steps: usize,
    pub runs: Vec<Run>,
    /// The closed loop's success threshold on the worst robot (mm).
    pub within_mm: f64,
}

#[derive(Default, Serialize)]
struct Row<'a> {
    problem: &'a str,
    run: usize,
    mode: &'a str,
    robot: &'a str,
    #[serde(serialize_with = "finite")]
    final_error_mm: f64,
    /// Empty when the floor's program did not solve.
    #[serde(serialize_with = "finite_opt")]
    floor_mm: Option<f64>,
    steps: usize,
    replans: usize,
}

/// Write `robustness.csv`, `summary.md` and each problem's `cdf.svg` into `dir` (a problem's
/// folder only when its name is one plain path component).
pub fn write(dir: &Path, studies: &[Study<'_>]) -> Result<(), OutputError> {
    if let Some(s) = studies
        .iter()
        .find(|s| !crate::batch::is_one_component(s.problem))
    {
        return Err(OutputError::Name(s.problem.to_string()));
    }
    let rows = studies.iter().flat_map(|s| {
        s.runs.iter().flat_map(move |r| {
            r.errors.iter().zip(&s.robots).map(move |(&e, robot)| Row {
                problem: s.problem,
                run: r.run,
                mode: r.mode.as_str(),
                robot,
                final_error_mm: e,
                floor_mm: r.floor_mm.is_finite().then_some(r.floor_mm),
                steps: r.steps,
                replans: r.replans,
            })
        })
    });
    write_csv_file(&dir.join("robustness.csv"), |out| write_rows(out, rows))?;
    write_text(&dir.join("summary.md"), &summary(studies))?;
    for s in studies {
        let svg = cdf_svg(s)?;
        write_text(&dir.join(s.problem).join("cdf.svg"), &svg)?;
    }
    Ok(())
}

/// Why the outputs could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(transparent)]
    Export(#[from] ExportError),
    #[error(transparent)]
    Figure(#[from] FigureError),
    #[error("the problem name '{0}' cannot name an output folder")]
    Name(String),
}

fn of(runs: &[Run], mode: Mode, f: impl Fn(&Run) -> f64) -> Vec<f64> {
    runs.iter().filter(|r| r.mode == mode).map(f).collect()
}

fn cell(values: &[f64]) -> String {
    match quantiles(values) {
        Some((median, p95, max)) => format!("{median:.3} / {p95:.3} / {max:.3}"),
        None => "-".into(),
    }
}

/// The summary table: per problem, medians / 95th percentiles / maxima over the runs.
pub fn summary(studies: &[Study<'_>]) -> String {
    let mut md = String::from(
        "# Slip Monte Carlo\n\nPer problem: the worst robot's final error (mm) of the open-loop plan and of the \
         closed loop, and the floor (the least worst-robot error any noiseless shared input could \
         still reach from the closed loop's final true positions), each as median / 95th percentile / maximum \
         over the runs; closed-loop success (worst robot within the threshold, and within 0.5 mm \
         of its floor), steps and re-plan times.\n\n\
         | problem | runs | open error | closed error | closed floor | open floor | within | within floor + 0.5 | steps (plan; closed median / p95) | re-plans (median) | re-plan ms (median / p95 / max) |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for s in studies {
        let worst = |m| of(&s.runs, m, Run::worst_mm);
        let floor = |m| of(&s.runs, m, |r| r.floor_mm);
        let closed: Vec<&Run> = s.runs.iter().filter(|r| r.mode == Mode::Closed).collect();
        let n = closed.len().max(1) as f64;
        let within = closed
            .iter()
            .filter(|r| r.worst_mm() <= s.within_mm)
            .count() as f64
            / n;
        let near_floor = closed
            .iter()
            .filter(|r| r.worst_mm() <= r.floor_mm + 0.5)
            .count() as f64
            / n;
        let steps = of(&s.runs, Mode::Closed, |r| r.steps as f64);
        let replans = of(&s.runs, Mode::Closed, |r| r.replans as f64);
        let times: Vec<f64> = closed
            .iter()
            .flat_map(|r| r.replan_ms.iter().copied())
            .collect();
        let (steps_med, steps_p95) = quantiles(&steps).map_or((0.0, 0.0), |q| (q.0, q.1));
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {:.1} % (<= {} mm) | {:.1} % | {}; {} / {} | {} | {} |\n",
            s.problem,
            closed.len(),
            cell(&worst(Mode::Open)),
            cell(&worst(Mode::Closed)),
            cell(&floor(Mode::Closed)),
            cell(&floor(Mode::Open)),
            100.0 * within,
            s.within_mm,
            100.0 * near_floor,
            s.plan_steps,
            steps_med,
            steps_p95,
            quantiles(&replans).map_or(0.0, |q| q.0),
            cell(&times),
        );
    }
    md
}

/// Empirical CDFs of the worst robot's final error, open loop and closed loop.
fn cdf_svg(s: &Study<'_>) -> Result<String, FigureError> {
    let curve = |mode| {
        let mut v = of(&s.runs, mode, Run::worst_mm);
        v.retain(|x| x.is_finite());
        v.sort_by(f64::total_cmp);
        let n = v.len().max(1) as f64;
        v.into_iter()
            .enumerate()
            .map(|(k, x)| (x, (k + 1) as f64 / n))
            .collect::<Vec<_>>()
    };
    let (open, closed) = (curve(Mode::Open), curve(Mode::Closed));
    let hi = open
        .iter()
        .chain(&closed)
        .map(|p| p.0)
        .fold(0.0, f64::max)
        .max(1e-3)
        * 1.05;
    let title = format!("{}: worst robot's final error", s.problem);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 420)).into_drawing_area();
        let draw = || -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(
                    &title,
                    ("sans-serif", 16).into_font().style(FontStyle::Bold),
                )
                .margin(16)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..hi, 0.0..1.0)?;
            chart
                .configure_mesh()
                .x_desc("worst robot's final error (mm)")
                .y_desc("share of runs")
                .label_style(("sans-serif", 12))
                .draw()?;
            for (points, colour, label) in [
                (&open, RGBColor(0xD6, 0x27, 0x28), "open loop"),
                (&closed, RGBColor(0x1F, 0x77, 0xB4), "closed loop"),
            ] {
                let mut steps = vec![(0.0, 0.0)];
                let mut last = 0.0;
                for &(x, y) in points {
                    steps.push((x, last));
                    steps.push((x, y));
                    last = y;
                }
                steps.push((hi, last));
                chart
                    .draw_series(LineSeries::new(steps, colour.stroke_width(2)))?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE)
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerRight)
                .draw()?;
            root.present()
        };
        draw().map_err(|e| FigureError::Draw(e.to_string()))?;
    }
    Ok(with_title(
        &svg,
        &title,
        "Empirical cumulative distributions over the runs of the worst robot's final distance to its target, open loop (red) and closed loop (blue)",
    ))
}
