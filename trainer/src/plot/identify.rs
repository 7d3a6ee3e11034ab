//! `identify --plot`: a step-test record against each fitted model, their
//! residuals, and the input from rest — what a control engineer checks a
//! fit by.

use super::{FONT, FigureError, legend, palette, plot_error, register_font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Figure size: three panels stacked.
const SIZE: (u32, u32) = (1000, 900);

/// Most record points drawn as markers; a longer record is drawn at every
/// k-th row (the fits' lines use every row).
const MAX_MARKERS: usize = 3000;

/// One fitted model's response to the record's input.
#[derive(Clone, Debug)]
pub struct FitCurve<'a> {
    /// Legend label.
    pub label: String,
    /// The model's output per row, in the record's units.
    pub response: &'a [f64],
    /// Line colour.
    pub color: RGBColor,
}

/// What the figure shows.
#[derive(Clone, Debug)]
pub struct IdentifyFigure<'a> {
    /// Time of each row (s).
    pub t: &'a [f64],
    /// The recorded output per row.
    pub y: &'a [f64],
    /// The recorded input per row.
    pub u: &'a [f64],
    /// The input before the record (a step at the first row starts there).
    pub u_rest: f64,
    /// The fits, the chosen one first.
    pub fits: Vec<FitCurve<'a>>,
}

/// The range of `values` padded by 6 % (at least `floor` wide).
fn padded(values: impl Iterator<Item = f64>, floor: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(floor);
    (lo - pad, hi + pad)
}

/// Draws `figure` into `path`: the record (markers, on top) against the
/// fits (lines) with the axis set by the record alone, so a fit that runs
/// away is cut at the panel's edge rather than flattening the record; the
/// residuals `y − ŷ` of each fit; the input from its rest before the first
/// row.
///
/// # Errors
/// The file cannot be written.
pub fn identify_figure(path: &Path, figure: &IdentifyFigure<'_>) -> Result<(), FigureError> {
    register_font();
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root
        .titled(
            "Step test: the record against each fitted model",
            (FONT, 24).into_font(),
        )
        .map_err(plot_error)?;
    let (t0, t1) = match (figure.t.first(), figure.t.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        _ => (0.0, 1.0),
    };
    // The rest before the record, a twentieth of its span: a step at the
    // first row is then seen as a step.
    let lead = (t1 - t0) / 20.0;
    let x = (t0 - lead)..(t1 + lead / 4.0);
    let (top, rest) = root.split_vertically(SIZE.1 * 50 / 100);
    let (middle, bottom) = rest.split_vertically(SIZE.1 * 22 / 100);
    output_panel(&top, figure, x.clone())?;
    residual_panel(&middle, figure, x.clone())?;
    input_panel(&bottom, figure, x)?;
    root.present().map_err(plot_error)
}

fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    x: std::ops::Range<f64>,
    y: (f64, f64),
    y_desc: &str,
    x_desc: &str,
) -> Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    FigureError,
> {
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        // Room for the last time label, which the edge cut before.
        .margin_right(30)
        .x_label_area_size(if x_desc.is_empty() { 25 } else { 40 })
        .y_label_area_size(70)
        .build_cartesian_2d(x, y.0..y.1)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 15))
        .draw()
        .map_err(plot_error)?;
    Ok(chart)
}

fn output_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    figure: &IdentifyFigure<'_>,
    x: std::ops::Range<f64>,
) -> Result<(), FigureError> {
    let range = padded(figure.y.iter().copied(), 1e-9);
    let mut chart = chart(area, x, range, "output y (record's units)", "")?;
    for fit in &figure.fits {
        let color = fit.color;
        chart
            .draw_series(LineSeries::new(
                figure.t.iter().copied().zip(fit.response.iter().copied()),
                color.stroke_width(2),
            ))
            .map_err(plot_error)?
            .label(fit.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    let stride = figure.y.len().div_ceil(MAX_MARKERS).max(1);
    chart
        .draw_series(
            figure
                .t
                .iter()
                .zip(figure.y)
                .step_by(stride)
                .map(|(&t, &y)| Circle::new((t, y), 2, palette::BLACK.mix(0.3).filled())),
        )
        .map_err(plot_error)?
        .label(format!(
            "record ({} rows{})",
            figure.y.len(),
            if stride > 1 {
                format!(", every {stride}th drawn")
            } else {
                String::new()
            }
        ))
        .legend(|(x, y)| Circle::new((x + 10, y), 3, palette::BLACK.mix(0.3).filled()));
    legend(&mut chart, SeriesLabelPosition::LowerRight, 14)
}

fn residual_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    figure: &IdentifyFigure<'_>,
    x: std::ops::Range<f64>,
) -> Result<(), FigureError> {
    let residuals: Vec<Vec<f64>> = figure
        .fits
        .iter()
        .map(|f| {
            figure
                .y
                .iter()
                .zip(f.response)
                .map(|(y, m)| y - m)
                .collect()
        })
        .collect();
    // Symmetric about 0, as wide as the best fit's residuals need times
    // three, never wider than the record's own spread: a fit that misses
    // by the whole response does not squash the others.
    let (lo, hi) = padded(figure.y.iter().copied(), 1e-9);
    let spread = (hi - lo) / 2.0;
    let widest = residuals
        .first()
        .map_or(spread, |r| {
            r.iter().fold(0.0f64, |m, v| m.max(v.abs())) * 3.0
        })
        .clamp(1e-9, spread.max(1e-9));
    let mut chart = chart(area, x.clone(), (-widest, widest), "residual y − ŷ", "")?;
    chart
        .draw_series(LineSeries::new(
            [(x.start, 0.0), (x.end, 0.0)],
            palette::BLACK.stroke_width(1),
        ))
        .map_err(plot_error)?;
    // The chosen fit's residuals last, on top, at full strength.
    for (k, (fit, r)) in figure.fits.iter().zip(&residuals).enumerate().rev() {
        let style = if k == 0 {
            fit.color.stroke_width(2)
        } else {
            fit.color.mix(0.5).stroke_width(1)
        };
        chart
            .draw_series(LineSeries::new(
                figure.t.iter().copied().zip(r.iter().copied()),
                style,
            ))
            .map_err(plot_error)?;
    }
    Ok(())
}

fn input_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    figure: &IdentifyFigure<'_>,
    x: std::ops::Range<f64>,
) -> Result<(), FigureError> {
    let range = padded(
        figure.u.iter().copied().chain([figure.u_rest]),
        (figure.u_rest.abs() * 0.05).max(1e-9),
    );
    let mut chart = chart(
        area,
        x.clone(),
        range,
        "input u (record's units)",
        "time (s)",
    )?;
    // Held from rest until the first row, then each row's value until the
    // next: the input as the plant saw it.
    let mut steps = vec![(x.start, figure.u_rest)];
    let mut previous = figure.u_rest;
    for (&t, &u) in figure.t.iter().zip(figure.u) {
        steps.push((t, previous));
        steps.push((t, u));
        previous = u;
    }
    chart
        .draw_series(LineSeries::new(steps, palette::BLUE.stroke_width(2)))
        .map_err(plot_error)?
        .label("u: open-loop test input, from rest before the record")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], palette::BLUE.stroke_width(2)));
    legend(&mut chart, SeriesLabelPosition::LowerRight, 14)
}
