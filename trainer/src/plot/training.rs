//! Figures of a training run: learning curves, gains over episodes.

use super::palette;
use super::{FONT, FigureError, legend, plot_error, register_font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One run's rewards for a learning-curve figure.
#[derive(Clone, Debug)]
pub struct Curve<'a> {
    /// Legend label.
    pub label: String,
    /// Reward per episode.
    pub rewards: &'a [f64],
    /// Colour of the moving average (the raw curve is drawn lighter).
    pub color: RGBColor,
}

/// Mean of the last `window` values at each point.
pub fn moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(1);
    let mut sum = 0.0;
    values
        .iter()
        .enumerate()
        .map(|(i, v)| {
            sum += v;
            if i >= window {
                sum -= values[i - window];
            }
            sum / (i + 1).min(window) as f64
        })
        .collect()
}

/// Raw rewards (thin, light) and their moving average (thick) per episode.
///
/// # Errors
/// The file cannot be written.
pub fn learning_curve(
    path: &Path,
    title: &str,
    y_desc: &str,
    curves: &[Curve<'_>],
    window: usize,
) -> Result<(), FigureError> {
    register_font();
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let episodes = curves
        .iter()
        .map(|c| c.rewards.len())
        .max()
        .unwrap_or(1)
        .max(1);
    let (lo, hi) = curves
        .iter()
        .flat_map(|c| c.rewards.iter().copied())
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    // At least 2 % of the values' size tall: a run whose every episode is
    // within 0.1 % of the others (a tuner that starts at the optimum) is
    // drawn flat, not as a swing across the whole figure.
    let floor = 0.02 * lo.abs().max(hi.abs());
    let (lo, hi) = if lo < hi && hi - lo >= floor {
        (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
    } else if floor > 0.0 {
        let mid = 0.5 * (lo + hi);
        (mid - 0.5 * floor, mid + 0.5 * floor)
    } else {
        (lo - 1.0, lo + 1.0)
    };
    // A window longer than the run averages all of it.
    let window = window.min(episodes).max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..episodes as f64, lo..hi)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("episode")
        .y_desc(y_desc)
        .label_style((FONT, 16))
        .draw()
        .map_err(plot_error)?;
    for curve in curves {
        let color = curve.color;
        chart
            .draw_series(LineSeries::new(
                curve
                    .rewards
                    .iter()
                    .enumerate()
                    .map(|(k, &r)| (k as f64, r)),
                color.mix(0.3).stroke_width(1),
            ))
            .map_err(plot_error)?
            .label(format!("{} (raw)", curve.label))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.mix(0.3)));
        let averaged = moving_average(curve.rewards, window);
        chart
            .draw_series(LineSeries::new(
                averaged.iter().enumerate().map(|(k, &r)| (k as f64, r)),
                color.stroke_width(3),
            ))
            .map_err(plot_error)?
            .label(format!("{} (moving average of {window})", curve.label))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(3)));
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight, 15)?;
    root.present().map_err(plot_error)
}

/// Explored and implemented values of each gain over the episodes.
#[derive(Clone, Debug)]
pub struct GainSeries<'a> {
    /// Explored `[Kp, τI, τD]` per episode.
    pub explored: &'a [[f32; 3]],
    /// Implemented `[Kp, τI, τD]` per episode.
    pub implemented: &'a [[f32; 3]],
    /// Reference `[Kp, τI, τD]` drawn as a line (the optimum).
    pub optimum: [f32; 3],
}

/// Three panels, `Kp`, `τI`, `τD` over the episodes: explored (green) and
/// implemented (purple), with the optimum.
///
/// # Errors
/// The file cannot be written.
pub fn gains_over_episodes(
    path: &Path,
    title: &str,
    series: &GainSeries<'_>,
) -> Result<(), FigureError> {
    register_font();
    let root = BitMapBackend::new(path, (1000, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root
        .titled(title, (FONT, 24).into_font())
        .map_err(plot_error)?;
    let panels = root.split_evenly((3, 1));
    let names = ["Kp", "τI (s)", "τD (s)"];
    for (i, area) in panels.iter().enumerate() {
        gain_panel(area, names[i], i, series)?;
    }
    root.present().map_err(plot_error)
}

fn gain_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    name: &str,
    i: usize,
    s: &GainSeries<'_>,
) -> Result<(), FigureError> {
    const EXPLORED: RGBColor = palette::GREEN;
    const IMPLEMENTED: RGBColor = palette::PURPLE;
    let episodes = s.explored.len().max(1) as f64;
    let hi = s
        .explored
        .iter()
        .chain(s.implemented)
        .map(|g| f64::from(g[i]))
        .fold(f64::from(s.optimum[i]), f64::max)
        * 1.05
        + 0.1;
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..episodes, 0.0..hi)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("episode")
        .y_desc(name)
        .label_style((FONT, 14))
        .draw()
        .map_err(plot_error)?;
    chart
        .draw_series(
            s.explored
                .iter()
                .enumerate()
                .map(|(k, g)| Circle::new((k as f64, f64::from(g[i])), 2, EXPLORED.filled())),
        )
        .map_err(plot_error)?
        .label("explored")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, EXPLORED.filled()));
    chart
        .draw_series(
            s.implemented
                .iter()
                .enumerate()
                .map(|(k, g)| Circle::new((k as f64, f64::from(g[i])), 1, IMPLEMENTED.filled())),
        )
        .map_err(plot_error)?
        .label("implemented")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, IMPLEMENTED.filled()));
    let opt = f64::from(s.optimum[i]);
    chart
        .draw_series(DashedLineSeries::new(
            [(0.0, opt), (episodes, opt)],
            8,
            5,
            BLACK.stroke_width(2),
        ))
        .map_err(plot_error)?
        .label("global optimum")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    legend(&mut chart, SeriesLabelPosition::UpperRight, 13)
}
