//! The loop's frequency response: Bode magnitude of `L` and `S = 1/(1 + L)`
//! on the left, the Nyquist curve of `L` near −1 with the `Ms` circle on the
//! right.

use super::palette;
use super::{FONT, FigureError, legend, plot_error, register_font};
use nalgebra::Complex;
use plotters::prelude::*;
use std::path::Path;

/// What the figure shows.
#[derive(Clone, Debug)]
pub struct FrequencyFigure<'a> {
    /// Figure title.
    pub title: String,
    /// Frequencies (rad/s), ascending.
    pub omegas: &'a [f64],
    /// `L(e^{jωΔt})` at each.
    pub response: &'a [Complex<f64>],
    /// `Ms`.
    pub max_sensitivity: f64,
}

const LOOP: RGBColor = palette::BLUE;
const SENSITIVITY: RGBColor = palette::RED;

/// Draws `figure` into `path` (1500 × 650).
///
/// # Errors
/// The file cannot be written.
pub fn frequency_figure(path: &Path, figure: &FrequencyFigure<'_>) -> Result<(), FigureError> {
    register_font();
    let root = BitMapBackend::new(path, (1500, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root
        .titled(&figure.title, (FONT, 24).into_font())
        .map_err(plot_error)?;
    let (bode, nyquist) = root.split_horizontally(800);
    let db = |v: f64| 20.0 * v.max(1e-12).log10();
    let one = Complex::new(1.0, 0.0);
    let magnitude: Vec<(f64, f64)> = figure
        .omegas
        .iter()
        .zip(figure.response)
        .map(|(&w, l)| (w, db(l.norm())))
        .collect();
    let sensitivity: Vec<(f64, f64)> = figure
        .omegas
        .iter()
        .zip(figure.response)
        .map(|(&w, l)| (w, db(1.0 / (one + l).norm())))
        .collect();
    let (w_lo, w_hi) = (
        figure.omegas.first().copied().unwrap_or(1e-3),
        figure.omegas.last().copied().unwrap_or(1.0),
    );
    let mut chart = ChartBuilder::on(&bode)
        .caption("Bode magnitude", (FONT, 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d((w_lo..w_hi).log_scale(), -60.0..60.0)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("ω (rad/s)")
        .y_desc("dB")
        .label_style((FONT, 14))
        .draw()
        .map_err(plot_error)?;
    chart
        .draw_series(LineSeries::new(
            magnitude.iter().map(|&(w, v)| (w, v.clamp(-60.0, 60.0))),
            LOOP.stroke_width(2),
        ))
        .map_err(plot_error)?
        .label("|L|, the loop")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], LOOP.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            sensitivity.iter().map(|&(w, v)| (w, v.clamp(-60.0, 60.0))),
            SENSITIVITY.stroke_width(2),
        ))
        .map_err(plot_error)?
        .label(format!(
            "|S| = |1/(1 + L)|, peak Ms = {:.2}",
            figure.max_sensitivity
        ))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], SENSITIVITY.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            [(w_lo, 0.0), (w_hi, 0.0)],
            BLACK.mix(0.4).stroke_width(1),
        ))
        .map_err(plot_error)?;
    legend(&mut chart, SeriesLabelPosition::LowerLeft, 15)?;

    let mut chart = ChartBuilder::on(&nyquist)
        .caption("Nyquist curve of L near −1", (FONT, 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-3.0..1.0, -2.0..2.0)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("Re L")
        .y_desc("Im L")
        .label_style((FONT, 14))
        .draw()
        .map_err(plot_error)?;
    let inside = |p: &Complex<f64>| p.re > -3.0 && p.re < 1.0 && p.im.abs() < 2.0;
    chart
        .draw_series(LineSeries::new(
            figure
                .response
                .iter()
                .filter(|p| inside(p))
                .map(|p| (p.re, p.im)),
            LOOP.stroke_width(2),
        ))
        .map_err(plot_error)?
        .label("L(e^(jωΔt)), 0 < ω ≤ π/Δt")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], LOOP.stroke_width(2)));
    let radius = 1.0 / figure.max_sensitivity;
    chart
        .draw_series(LineSeries::new(
            (0..=200).map(|i| {
                let a = std::f64::consts::TAU * f64::from(i) / 200.0;
                (-1.0 + radius * a.cos(), radius * a.sin())
            }),
            SENSITIVITY.stroke_width(2),
        ))
        .map_err(plot_error)?
        .label(format!("distance 1/Ms = {radius:.3} from −1"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], SENSITIVITY.stroke_width(2)));
    chart
        .draw_series([Cross::new((-1.0, 0.0), 8, BLACK.stroke_width(2))])
        .map_err(plot_error)?;
    legend(&mut chart, SeriesLabelPosition::UpperLeft, 15)?;
    root.present().map_err(plot_error)
}
