//! Box plots of the runs per planner (`time.svg`, `steps.svg`), drawn by plotters' SVG backend
//! into a string: median, quartiles, Tukey whiskers ([`box_stats`]), outliers as small circles
//! and the count under each label.

use super::box_stats;
use crate::figure::{with_title, FigureError};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Width of one planner's column (px).
const COLUMN_PX: u32 = 110;
/// Plot height (px) and the bands around the plotting area.
const HEIGHT_PX: u32 = 420;
const Y_LABEL_PX: u32 = 70;
const X_LABEL_PX: u32 = 50;
const MARGIN_PX: u32 = 16;
/// Box width as a share of the column.
const BOX_SHARE: f64 = 0.5;

const BOX_FILL: RGBColor = RGBColor(0xDC, 0xE9, 0xF5);
const BOX_EDGE: RGBColor = RGBColor(0x1F, 0x77, 0xB4);
const MEDIAN: RGBColor = RGBColor(0xD6, 0x27, 0x28);
const OUTLIER: RGBColor = RGBColor(0x55, 0x55, 0x55);

/// One column: its label, how many values it has and their box statistics (none when empty).
struct Column {
    label: String,
    count: usize,
    stats: Option<(f64, f64, f64, f64, f64, Vec<f64>)>,
}

/// A box plot with one box per group (label, values); `log` draws the value axis in log10 and
/// takes the box statistics of the logarithms (values must then be positive; others are left
/// out).
pub fn box_plot_svg(
    title: &str,
    axis: &str,
    groups: &[(String, Vec<f64>)],
    log: bool,
) -> Result<String, FigureError> {
    let columns: Vec<Column> = groups
        .iter()
        .map(|(label, values)| Column {
            label: label.clone(),
            count: values.len(),
            stats: if log {
                let logs: Vec<f64> = values
                    .iter()
                    .filter(|v| **v > 0.0)
                    .map(|v| v.log10())
                    .collect();
                box_stats(&logs).map(|(a, b, c, d, e, o)| {
                    let up = |x: f64| 10f64.powf(x);
                    (
                        up(a),
                        up(b),
                        up(c),
                        up(d),
                        up(e),
                        o.into_iter().map(up).collect(),
                    )
                })
            } else {
                box_stats(values)
            },
        })
        .collect();
    let values = groups
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .filter(|v| v.is_finite() && (!log || *v > 0.0));
    let lo = values.clone().fold(f64::INFINITY, f64::min);
    let hi = values.fold(f64::NEG_INFINITY, f64::max);
    let size = (
        Y_LABEL_PX + 2 * MARGIN_PX + COLUMN_PX * groups.len().max(1) as u32,
        HEIGHT_PX,
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        let drawn = if log {
            let (lo, hi) = if lo.is_finite() {
                let (a, b) = (lo.log10().floor(), hi.log10().ceil());
                (10f64.powf(a), 10f64.powf(b.max(a + 1.0)))
            } else {
                (1.0, 10.0)
            };
            draw(&root, title, axis, &columns, (lo..hi).log_scale())
        } else {
            let lo = if lo.is_finite() { lo.min(0.0) } else { 0.0 };
            let hi = if hi.is_finite() && hi > lo {
                hi * 1.05
            } else {
                lo + 1.0
            };
            draw(&root, title, axis, &columns, lo..hi)
        };
        drawn
            .and_then(|()| root.present())
            .map_err(|e| FigureError::Draw(e.to_string()))?;
    }
    let desc = format!(
        "Box plot per planner: median, quartiles, whiskers at the furthest values within 1.5 IQR, \
         outliers as circles; {}",
        if log {
            "log10 axis, statistics of the logarithms"
        } else {
            "linear axis"
        }
    );
    Ok(with_title(&svg, title, &desc))
}

type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

/// Draw the columns on a value axis `y` (linear or logarithmic).
fn draw<Y>(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    axis: &str,
    columns: &[Column],
    y: Y,
) -> DrawResult
where
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    root.fill(&WHITE)?;
    let width = columns.len().max(1) as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 16).into_font().style(FontStyle::Bold))
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABEL_PX)
        .y_label_area_size(Y_LABEL_PX)
        .build_cartesian_2d(0.0..width, y)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc(axis)
        .y_label_formatter(&|v| tick(*v))
        .max_light_lines(0)
        .bold_line_style(RGBColor(221, 221, 221))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 12))
        .draw()?;
    let bottom = chart.y_range().start;
    let half = BOX_SHARE / 2.0;
    for (k, column) in columns.iter().enumerate() {
        let cx = k as f64 + 0.5;
        let (x, y) = chart.backend_coord(&(cx, bottom));
        let text = |s: String, dy: i32, colour: RGBColor| {
            Text::new(
                s,
                (x, y + dy),
                ("sans-serif", 12)
                    .into_font()
                    .color(&colour)
                    .pos(Pos::new(HPos::Center, VPos::Top)),
            )
        };
        root.draw(&text(column.label.clone(), 8, BLACK))?;
        root.draw(&text(format!("n = {}", column.count), 26, OUTLIER))?;
        let Some((wlo, q1, med, q3, whi, outliers)) = &column.stats else {
            continue;
        };
        let line = |points: Vec<(f64, f64)>| PathElement::new(points, BOX_EDGE.stroke_width(1));
        let cap = half / 2.0;
        chart.draw_series([
            line(vec![(cx, *whi), (cx, *q3)]),
            line(vec![(cx, *q1), (cx, *wlo)]),
            line(vec![(cx - cap, *whi), (cx + cap, *whi)]),
            line(vec![(cx - cap, *wlo), (cx + cap, *wlo)]),
        ])?;
        chart.draw_series([
            Rectangle::new([(cx - half, *q3), (cx + half, *q1)], BOX_FILL.filled()),
            Rectangle::new(
                [(cx - half, *q3), (cx + half, *q1)],
                BOX_EDGE.stroke_width(1),
            ),
        ])?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(cx - half, *med), (cx + half, *med)],
            MEDIAN.stroke_width(2),
        )))?;
        chart.draw_series(
            outliers
                .iter()
                .map(|&o| Circle::new((cx, o), 2, OUTLIER.stroke_width(1))),
        )?;
    }
    Ok(())
}

/// A tick label with at most six decimals and no trailing zeros.
fn tick(v: f64) -> String {
    format!("{}", (v * 1e6).round() / 1e6)
}
