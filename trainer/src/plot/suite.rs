//! The suite's step responses: one small panel per process.

use super::palette;
use super::{FONT, FigureError, plot_error, register_font};
use plotters::prelude::*;
use std::path::Path;

/// One process's panel.
#[derive(Clone, Debug)]
pub struct SuitePanel<'a> {
    /// Caption.
    pub title: String,
    /// `Δt` (s).
    pub sample_time: f64,
    /// `y` of the baseline, the constrained tuning, the free tuning.
    pub responses: &'a [Vec<f32>; 3],
}

const COLORS: [RGBColor; 3] = [palette::GREY, palette::BLUE, palette::RED];

/// Draws the panels in a grid of four columns into `path`.
///
/// # Errors
/// The file cannot be written.
pub fn suite_figure(
    path: &Path,
    title: &str,
    panels: &[SuitePanel<'_>],
) -> Result<(), FigureError> {
    register_font();
    let rows = panels.len().div_ceil(4).max(1);
    let size = (1600, 80 + 330 * rows as u32);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root
        .titled(title, (FONT, 24).into_font())
        .map_err(plot_error)?;
    for (area, panel) in root.split_evenly((rows, 4)).iter().zip(panels) {
        let len = panel
            .responses
            .iter()
            .map(Vec::len)
            .max()
            .unwrap_or(1)
            .max(1);
        let t_end = len as f64 * panel.sample_time;
        let (lo, hi) = panel
            .responses
            .iter()
            .flatten()
            .fold((0.0f32, 1.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        let pad = 0.05 * (hi - lo).max(0.1);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, (FONT, 14))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..t_end, f64::from(lo - pad)..f64::from(hi + pad))
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .label_style((FONT, 11))
            .draw()
            .map_err(plot_error)?;
        chart
            .draw_series(LineSeries::new([(0.0, 1.0), (t_end, 1.0)], BLACK.mix(0.5)))
            .map_err(plot_error)?;
        for (y, color) in panel.responses.iter().zip(COLORS) {
            chart
                .draw_series(LineSeries::new(
                    y.iter()
                        .enumerate()
                        .map(|(n, &v)| (n as f64 * panel.sample_time, f64::from(v))),
                    color.stroke_width(2),
                ))
                .map_err(plot_error)?;
        }
    }
    root.present().map_err(plot_error)
}
