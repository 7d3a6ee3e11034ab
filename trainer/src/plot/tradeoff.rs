//! `pidtune tradeoff`'s figure: the step cost and the load-step IAE against
//! `Ms` for the tuned gains and the rules, and the step and load responses
//! of three tuned picks.

use super::palette;
use super::{FONT, FigureError, legend, plot_error, register_font};
use plotters::chart::SeriesLabelPosition;
use plotters::prelude::*;
use std::path::Path;

/// One line of the cost panels.
#[derive(Clone, Debug)]
pub struct TradeoffSeries {
    /// Legend entry.
    pub name: String,
    /// `(Ms, step MSE, load IAE)` per bound.
    pub points: Vec<(f64, f64, f64)>,
}

/// The figure's data.
#[derive(Clone, Debug)]
pub struct TradeoffFigure {
    /// Title.
    pub title: String,
    /// The tuned gains first, then the rules.
    pub series: Vec<TradeoffSeries>,
    /// `Δt` (s).
    pub sample_time: f64,
    /// The step's setpoint.
    pub setpoint: f32,
    /// `(label, y)` of the picks: the step, then the load step.
    pub responses: Vec<(String, Vec<f32>)>,
}

/// The tuned lines (one per load weight) in the series colours, then the
/// rules in grey tones.
fn line_color(k: usize, tuned: usize) -> RGBColor {
    if k < tuned {
        palette::SERIES[k % palette::SERIES.len()]
    } else if k == tuned {
        palette::ORANGE
    } else {
        palette::GREY
    }
}

/// Draws the figure into `path`: three panels side by side.
///
/// # Errors
/// The file cannot be written.
pub fn tradeoff_figure(path: &Path, figure: &TradeoffFigure) -> Result<(), FigureError> {
    register_font();
    let root = BitMapBackend::new(path, (1800, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root
        .titled(&figure.title, (FONT, 22).into_font())
        .map_err(plot_error)?;
    let panels = root.split_evenly((1, 3));
    let all: Vec<(f64, f64, f64)> = figure
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .collect();
    let span = |values: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = values
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        if lo.is_finite() {
            let pad = 0.06 * (hi - lo).max(1e-9 * hi.abs().max(1.0));
            (lo - pad, hi + pad)
        } else {
            (0.0, 1.0)
        }
    };
    let ms_range = span(&mut all.iter().map(|p| p.0));
    for (panel, (pick, label)) in panels.iter().take(2).zip([
        (
            (|p: &(f64, f64, f64)| p.1) as fn(&(f64, f64, f64)) -> f64,
            "setpoint step: MSE",
        ),
        (|p: &(f64, f64, f64)| p.2, "load step: IAE"),
    ]) {
        let y_range = span(&mut all.iter().map(pick));
        let mut chart = ChartBuilder::on(panel)
            .caption(label, (FONT, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(ms_range.0..ms_range.1, y_range.0..y_range.1)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("Ms (maximum sensitivity) on the exact sampled loop")
            .label_style((FONT, 13))
            .draw()
            .map_err(plot_error)?;
        let tuned = figure.series.len().saturating_sub(2);
        for (k, series) in figure.series.iter().enumerate() {
            let color = line_color(k, tuned);
            let line: Vec<(f64, f64)> = series.points.iter().map(|p| (p.0, pick(p))).collect();
            chart
                .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                .map_err(plot_error)?
                .label(series.name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(line.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(plot_error)?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight, 13)?;
    }
    // The responses of the picks.
    let len = figure
        .responses
        .iter()
        .map(|(_, y)| y.len())
        .max()
        .unwrap_or(1)
        .max(1);
    let t_end = len as f64 * figure.sample_time;
    let (lo, hi) = span(
        &mut figure
            .responses
            .iter()
            .flat_map(|(_, y)| y.iter().map(|&v| f64::from(v)))
            .chain([0.0, f64::from(figure.setpoint)]),
    );
    let mut chart = ChartBuilder::on(&panels[2])
        .caption("step, then a load step: tuned picks", (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_end, lo..hi)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .label_style((FONT, 13))
        .draw()
        .map_err(plot_error)?;
    let r = f64::from(figure.setpoint);
    chart
        .draw_series(LineSeries::new(
            [(0.0, r), (t_end, r)],
            palette::BLACK.mix(0.5),
        ))
        .map_err(plot_error)?
        .label("setpoint")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], palette::BLACK.mix(0.5)));
    for (k, (name, y)) in figure.responses.iter().enumerate() {
        let color = palette::SERIES[k % palette::SERIES.len()];
        chart
            .draw_series(LineSeries::new(
                y.iter()
                    .enumerate()
                    .map(|(n, &v)| (n as f64 * figure.sample_time, f64::from(v))),
                color.stroke_width(2),
            ))
            .map_err(plot_error)?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight, 13)?;
    root.present().map_err(plot_error)
}
