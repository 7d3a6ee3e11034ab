//! Step responses: `y` against the setpoint above, `u` below.

use super::{FONT, FigureError, SIZE, legend, plot_error, register_font};
use plotters::coord::Shift;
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

/// A horizontal or vertical reference line of a panel.
enum Guide {
    Level(f32, String),
    /// A dashed level (a band's edge, an output limit) in grey.
    Dashed(f32, String),
    Time(f64, String, RGBColor),
}

/// What a step response figure of one loop says beyond its traces
/// (`simulate --plot`): the axes' meaning, the time that matters, the
/// settling band and the output limits.
#[derive(Clone, Debug)]
pub struct Annotations {
    /// The output axis' description (what `y` is measured from).
    pub y_desc: String,
    /// The input axis' description.
    pub u_desc: String,
    /// The time axis' end (s): the response, not the whole episode.
    pub t_end: f64,
    /// The settling band's half width around the setpoint (y's units) and
    /// its legend label.
    pub band: (f32, String),
    /// The controller's output limits, drawn on the input panel.
    pub u_limits: (f32, f32),
}

/// Draws `traces` against `setpoint` (when there is one) with sample time
/// `dt` (s) into `path`;
/// `switch_marks` are samples (and colours) where a supervisor switched.
///
/// # Errors
/// The file cannot be written.
pub fn response_figure(
    path: &Path,
    title: &str,
    traces: &[Trace<'_>],
    setpoint: Option<f32>,
    dt: f64,
    switch_marks: &[(usize, RGBColor)],
) -> Result<(), FigureError> {
    draw(path, title, traces, setpoint, dt, switch_marks, None)
}

/// [`response_figure`] of one loop's step with its [`Annotations`].
///
/// # Errors
/// The file cannot be written.
pub fn annotated_response_figure(
    path: &Path,
    title: &str,
    traces: &[Trace<'_>],
    setpoint: f32,
    dt: f64,
    switch_marks: &[(usize, RGBColor)],
    annotations: &Annotations,
) -> Result<(), FigureError> {
    draw(
        path,
        title,
        traces,
        Some(setpoint),
        dt,
        switch_marks,
        Some(annotations),
    )
}

fn draw(
    path: &Path,
    title: &str,
    traces: &[Trace<'_>],
    setpoint: Option<f32>,
    dt: f64,
    switch_marks: &[(usize, RGBColor)],
    annotations: Option<&Annotations>,
) -> Result<(), FigureError> {
    register_font();
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root
        .titled(title, (FONT, 26).into_font())
        .map_err(plot_error)?;
    let len = traces.iter().map(|t| t.y.len()).max().unwrap_or(1).max(1);
    let t_end = annotations.map_or(len as f64 * dt, |a| a.t_end);

    let mut guides: Vec<Guide> = setpoint
        .map(|r| Guide::Level(r, "setpoint r".into()))
        .into_iter()
        .collect();
    if let (Some(a), Some(r)) = (annotations, setpoint) {
        let (half, label) = &a.band;
        guides.push(Guide::Dashed(r + half, label.clone()));
        guides.push(Guide::Dashed(r - half, String::new()));
    }
    let setpoint = setpoint.unwrap_or(0.0);
    let (y_desc, u_desc) = annotations.map_or(("output y", "controller output u"), |a| {
        (a.y_desc.as_str(), a.u_desc.as_str())
    });
    let limits: Vec<Guide> = annotations
        .map(|a| {
            vec![
                Guide::Dashed(a.u_limits.0, "output limits".into()),
                Guide::Dashed(a.u_limits.1, String::new()),
            ]
        })
        .unwrap_or_default();
    // The levels each panel's axis reaches: 0 (rest, in deviations) with
    // the setpoint; with annotations, the setpoint and the output limits
    // (the signals may be in the plant's units, far from 0).
    let (output_levels, input_levels) = match annotations {
        Some(a) => (vec![setpoint], vec![a.u_limits.0, a.u_limits.1]),
        None => (vec![setpoint, 0.0], vec![0.0]),
    };
    guides.extend(switch_marks.iter().map(|&(at, color)| {
        let t = at as f64 * dt;
        Guide::Time(t, format!("switch to baseline at t = {t:.0} s"), color)
    }));
    let outputs: Vec<(String, &[f32], RGBColor)> = traces
        .iter()
        .map(|t| (format!("y: {}", t.label), t.y, t.color))
        .collect();
    // Traces without u (output-only comparisons) get the whole figure.
    let inputs: Vec<(String, &[f32], RGBColor)> = traces
        .iter()
        .filter(|t| !t.u.is_empty())
        .map(|t| (format!("u: {}", t.label), t.u, t.color))
        .collect();
    if inputs.is_empty() {
        panel(&root, y_desc, t_end, dt, &outputs, &guides, &output_levels)?;
    } else {
        let (top, bottom) = root.split_vertically(SIZE.1 * 55 / 100);
        panel(&top, y_desc, t_end, dt, &outputs, &guides, &output_levels)?;
        panel(&bottom, u_desc, t_end, dt, &inputs, &limits, &input_levels)?;
    }
    root.present().map_err(plot_error)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    y_desc: &str,
    t_end: f64,
    dt: f64,
    series: &[(String, &[f32], RGBColor)],
    guides: &[Guide],
    include: &[f32],
) -> Result<(), FigureError> {
    let shown = (t_end / dt).ceil() as usize + 1;
    let (lo, hi) = series
        .iter()
        .flat_map(|(_, values, _)| values.iter().take(shown).copied())
        .chain(include.iter().copied())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    let pad = ((hi - lo) * 0.05).max(0.1);
    let (lo, hi) = (f64::from(lo - pad), f64::from(hi + pad));
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .margin_right(30)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .label_style((FONT, 16))
        .draw()
        .map_err(plot_error)?;
    for guide in guides {
        match guide {
            Guide::Level(level, label) => {
                let level = f64::from(*level);
                chart
                    .draw_series(LineSeries::new(
                        [(0.0, level), (t_end, level)],
                        BLACK.stroke_width(1),
                    ))
                    .map_err(plot_error)?
                    .label(label.clone())
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
            }
            Guide::Dashed(level, label) => {
                let level = f64::from(*level);
                let grey = RGBColor(110, 110, 110);
                let drawn = chart
                    .draw_series(DashedLineSeries::new(
                        [(0.0, level), (t_end, level)],
                        8,
                        5,
                        grey.stroke_width(1),
                    ))
                    .map_err(plot_error)?;
                if !label.is_empty() {
                    drawn
                        .label(label.clone())
                        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], grey));
                }
            }
            Guide::Time(t, label, color) => {
                let color = *color;
                chart
                    .draw_series(DashedLineSeries::new(
                        [(*t, lo), (*t, hi)],
                        6,
                        4,
                        color.stroke_width(1),
                    ))
                    .map_err(plot_error)?
                    .label(label.clone())
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color));
            }
        }
    }
    for (label, values, color) in series {
        let color = *color;
        chart
            .draw_series(LineSeries::new(
                values
                    .iter()
                    .take(shown)
                    .enumerate()
                    .map(|(n, &v)| (n as f64 * dt, f64::from(v))),
                color.stroke_width(2),
            ))
            .map_err(plot_error)?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 15)
}
