//! A bar chart of one value per labelled item (e.g. MSE per tuning rule).

use super::{FONT, FigureError, legend, plot_error, register_font};
use plotters::prelude::*;
use std::path::Path;

/// One bar per `(label, value, colour)`, values printed above the bars.
///
/// # Errors
/// The file cannot be written.
pub fn bar_chart(
    path: &Path,
    title: &str,
    y_desc: &str,
    bars: &[(String, f64, RGBColor)],
) -> Result<(), FigureError> {
    register_font();
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let hi = bars.iter().map(|b| b.1).fold(0.0, f64::max).max(1e-9) * 1.15;
    let n = bars.len().max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..hi)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            // Bars sit at whole numbers; other tick positions get no label.
            let i = x.round();
            if (x - i).abs() < 0.01 && i >= 0.0 {
                bars.get(i as usize)
                    .map(|b| b.0.clone())
                    .unwrap_or_default()
            } else {
                String::new()
            }
        })
        .x_desc("controller")
        .y_desc(y_desc)
        .label_style((FONT, 15))
        .draw()
        .map_err(plot_error)?;
    for (i, (label, value, color)) in bars.iter().enumerate() {
        let x = i as f64;
        let color = *color;
        chart
            .draw_series([Rectangle::new(
                [(x - 0.35, 0.0), (x + 0.35, *value)],
                color.filled(),
            )])
            .map_err(plot_error)?
            .label(format!("{label}: {value:.3}"))
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled()));
        chart
            .draw_series([Text::new(
                format!("{value:.3}"),
                (x - 0.12, value + hi * 0.02),
                (FONT, 16).into_font(),
            )])
            .map_err(plot_error)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 15)?;
    root.present().map_err(plot_error)
}
