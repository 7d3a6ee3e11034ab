//! Stability maps: the paper's Fig. 5 (top right) region plot for Case 1,
//! slices at fixed `τD` for Case 2.

use super::palette;
use super::{FONT, FigureError, plot_error, register_font};
use pid_core::Gains;
use plotters::prelude::*;
use sim::Case;
use sim::stability::{GridSpec, PointResult};
use std::path::Path;

/// Unstable by both criteria.
const BOTH: RGBColor = palette::RED;
/// Unstable by the paper's rule only.
const HEURISTIC_ONLY: RGBColor = palette::LIGHT_RED;
/// Unstable by the spectral radius only (growth too slow for the rule).
const EXACT_ONLY: RGBColor = palette::LIGHT_ORANGE;
/// Stable, but outside the robustness constraint.
const NOT_ROBUST: RGBColor = palette::LIGHT_BLUE;

/// What to draw over the map.
#[derive(Clone, Debug)]
pub struct MapFigure<'a> {
    /// Figure title.
    pub title: String,
    /// Case of the map.
    pub case: Case,
    /// The map's grid.
    pub grid: GridSpec,
    /// Cost bound of the paper's rule (`R_bmk`), for the legend.
    pub heuristic_threshold: f32,
    /// Every grid point.
    pub points: &'a [PointResult],
    /// Single marked gain sets: label, gains, colour.
    pub markers: Vec<(String, Gains, RGBColor)>,
    /// Clouds of gain sets (explored, implemented): label, gains, colour.
    pub clouds: Vec<(String, Vec<Gains>, RGBColor)>,
}

/// Slices of τD drawn for Case 2: six, evenly over the range (the paper's
/// 0, 2, …, 10), each on its nearest grid value.
fn slices(grid: &GridSpec) -> [f32; 6] {
    let r = grid.ranges.td;
    let step = grid.steps[2];
    core::array::from_fn(|k| {
        let wanted = r.min + k as f32 * (r.max - r.min) / 5.0;
        let i = ((wanted - r.min) / step).round();
        (f64::from(r.min) + f64::from(i) * f64::from(step)) as f32
    })
}

/// A slice's value as a caption: whole numbers without decimals.
fn seconds(td: f32) -> String {
    if td.fract() == 0.0 {
        format!("{td:.0}")
    } else {
        format!("{td:.2}")
    }
}

/// Draws the map into `path`.
///
/// # Errors
/// The file cannot be written.
pub fn map_figure(path: &Path, figure: &MapFigure<'_>) -> Result<(), FigureError> {
    register_font();
    let size = match figure.case {
        Case::One => (1000, 800),
        Case::Two => (1500, 1000),
    };
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root
        .titled(&figure.title, (FONT, 26).into_font())
        .map_err(plot_error)?;
    let (body, legend) = root.split_vertically(size.1 - 120);
    match figure.case {
        Case::One => panel(&body, figure, None)?,
        Case::Two => {
            for (area, &td) in body.split_evenly((2, 3)).iter().zip(&slices(&figure.grid)) {
                panel(area, figure, Some(td))?;
            }
        }
    }
    draw_legend(&legend, figure)?;
    root.present().map_err(plot_error)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    figure: &MapFigure<'_>,
    slice: Option<f32>,
) -> Result<(), FigureError> {
    let grid = &figure.grid;
    let [kp_step, ti_step, td_step] = grid.steps;
    let (half_x, half_y) = (f64::from(kp_step) / 2.0, f64::from(ti_step) / 2.0);
    let on_slice = |g: &Gains| slice.is_none_or(|td| (g.td() - td).abs() < td_step / 2.0);
    let nearest = |td: f32| {
        slices(grid)
            .into_iter()
            .min_by(|a, b| (a - td).abs().total_cmp(&(b - td).abs()))
    };
    let caption = match slice {
        None => "Kp, τI (τD = 2τI/3)".to_string(),
        Some(td) => format!("τD = {} s", seconds(td)),
    };
    let (kp, ti) = (grid.ranges.kp, grid.ranges.ti);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(
            f64::from(kp.min) - half_x..f64::from(kp.max) + half_x,
            f64::from(ti.min)..f64::from(ti.max) + half_y,
        )
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("Kp")
        .y_desc("τI (s)")
        .label_style((FONT, 14))
        .draw()
        .map_err(plot_error)?;
    chart
        .draw_series(
            figure
                .points
                .iter()
                .filter(|p| on_slice(&p.gains))
                .filter_map(|p| {
                    let color = match (p.heuristic_unstable, p.exact_unstable) {
                        (true, true) => BOTH,
                        (true, false) => HEURISTIC_ONLY,
                        (false, true) => EXACT_ONLY,
                        (false, false) if p.violates_robustness => NOT_ROBUST,
                        (false, false) => return None,
                    };
                    let (x, y) = (f64::from(p.gains.kp()), f64::from(p.gains.ti()));
                    Some(Rectangle::new(
                        [(x - half_x, y - half_y), (x + half_x, y + half_y)],
                        color.filled(),
                    ))
                }),
        )
        .map_err(plot_error)?;
    for (_, cloud, color) in &figure.clouds {
        chart
            .draw_series(
                cloud
                    .iter()
                    .filter(|g| slice.is_none() || nearest(g.td()) == slice)
                    .map(|g| {
                        Circle::new((f64::from(g.kp()), f64::from(g.ti())), 2, color.filled())
                    }),
            )
            .map_err(plot_error)?;
    }
    for (_, gains, color) in &figure.markers {
        if slice.is_none() || nearest(gains.td()) == slice {
            let at = (f64::from(gains.kp()), f64::from(gains.ti()));
            chart
                .draw_series([Cross::new(at, 9, color.stroke_width(3))])
                .map_err(plot_error)?;
            chart
                .draw_series([Circle::new(at, 9, color.stroke_width(2))])
                .map_err(plot_error)?;
        }
    }
    Ok(())
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    figure: &MapFigure<'_>,
) -> Result<(), FigureError> {
    let mut entries: Vec<(String, RGBColor, bool)> = vec![
        ("unstable: both criteria".into(), BOTH, true),
        (
            format!(
                "unstable: paper's rule only (MSE > {} and overshoot)",
                figure.heuristic_threshold
            ),
            HEURISTIC_ONLY,
            true,
        ),
        (
            "unstable: spectral radius ≥ 1 only".into(),
            EXACT_ONLY,
            true,
        ),
        ("stable (white)".into(), palette::LIGHT_GREY, false),
    ];
    if figure.points.iter().any(|p| p.violates_robustness) {
        entries.push((
            "stable, outside the robustness constraint ([tuning])".into(),
            NOT_ROBUST,
            true,
        ));
    }
    for (label, _, color) in &figure.markers {
        let where_ = if figure.case == Case::Two {
            " (on nearest slice)"
        } else {
            ""
        };
        entries.push((format!("{label}{where_}"), *color, false));
    }
    for (label, _, color) in &figure.clouds {
        entries.push((label.clone(), *color, true));
    }
    let columns = 2;
    let width = i32::try_from(area.dim_in_pixel().0).unwrap_or(1000) / columns;
    for (i, (label, color, filled)) in entries.iter().enumerate() {
        let i = i32::try_from(i).unwrap_or(0);
        let (x, y) = (20 + (i % columns) * width, 10 + (i / columns) * 22);
        let style = if *filled {
            color.filled()
        } else {
            color.stroke_width(3)
        };
        area.draw(&Rectangle::new([(x, y), (x + 16, y + 14)], style))
            .map_err(plot_error)?;
        area.draw(&Text::new(
            label.clone(),
            (x + 24, y),
            (FONT, 15).into_font(),
        ))
        .map_err(plot_error)?;
    }
    Ok(())
}
