//! Step responses: `y` against the setpoint above, `u` below.

use super::{FONT, SIZE, plot_error, register_font};
use plotters::prelude::*;
use std::path::Path;

/// One curve pair of a response figure.
#[derive(Clone, Debug)]
pub struct Trace<'a> {
    /// Legend label.
    pub label: String,
    /// Output per sample.
    pub y: &'a [f32],
    /// Controller output per sample.
    pub u: &'a [f32],
    /// Line colour.
    pub color: RGBColor,
}

/// Draws `traces` against `setpoint` with sample time `dt` (s) into `path`.
///
/// # Errors
/// The file cannot be written.
pub fn response_figure(
    path: &Path,
    title: &str,
    traces: &[Trace<'_>],
    setpoint: f32,
    dt: f64,
    switch_marks: &[(usize, RGBColor)],
) -> Result<(), String> {
    register_font();
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root
        .titled(title, (FONT, 26).into_font())
        .map_err(plot_error)?;
    let (top, bottom) = root.split_vertically(SIZE.1 * 55 / 100);
    let len = traces.iter().map(|t| t.y.len()).max().unwrap_or(1).max(1);
    let t_end = len as f64 * dt;
    let bounds = |values: &mut dyn Iterator<Item = f32>| {
        let (lo, hi) = values.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let pad = ((hi - lo) * 0.05).max(0.1);
        (f64::from(lo - pad), f64::from(hi + pad))
    };
    let (y_lo, y_hi) = bounds(
        &mut traces
            .iter()
            .flat_map(|t| t.y.iter().copied())
            .chain([0.0, setpoint]),
    );
    let (u_lo, u_hi) = bounds(&mut traces.iter().flat_map(|t| t.u.iter().copied()).chain([0.0]));

    let mut chart = ChartBuilder::on(&top)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, y_lo..y_hi)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("output y")
        .label_style((FONT, 16))
        .draw()
        .map_err(plot_error)?;
    chart
        .draw_series(LineSeries::new(
            [(0.0, f64::from(setpoint)), (t_end, f64::from(setpoint))],
            BLACK.stroke_width(1),
        ))
        .map_err(plot_error)?
        .label("setpoint r")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    for trace in traces {
        let color = trace.color;
        chart
            .draw_series(LineSeries::new(
                trace
                    .y
                    .iter()
                    .enumerate()
                    .map(|(n, &v)| (n as f64 * dt, f64::from(v))),
                color.stroke_width(2),
            ))
            .map_err(plot_error)?
            .label(format!("y: {}", trace.label))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    for &(at, color) in switch_marks {
        let t = at as f64 * dt;
        chart
            .draw_series(DashedLineSeries::new(
                [(t, y_lo), (t, y_hi)],
                6,
                4,
                color.stroke_width(1),
            ))
            .map_err(plot_error)?
            .label(format!("switch to baseline at t = {t:.0} s"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 15))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot_error)?;

    let mut chart = ChartBuilder::on(&bottom)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, u_lo..u_hi)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("controller output u")
        .label_style((FONT, 16))
        .draw()
        .map_err(plot_error)?;
    for trace in traces {
        let color = trace.color;
        chart
            .draw_series(LineSeries::new(
                trace
                    .u
                    .iter()
                    .enumerate()
                    .map(|(n, &v)| (n as f64 * dt, f64::from(v))),
                color.stroke_width(2),
            ))
            .map_err(plot_error)?
            .label(format!("u: {}", trace.label))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 15))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot_error)?;
    root.present().map_err(plot_error)
}
