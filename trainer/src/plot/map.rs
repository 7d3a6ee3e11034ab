//! Stability maps: the paper's Fig. 5 (top right) region plot for Case 1;
//! for Case 2 the paper's six slices at fixed `τD` and a seventh panel that
//! summarises every `τD` of the grid.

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
/// 0, 2, …, 10), each on its nearest grid value — the one nearest the
/// first marker (the optimum) moved onto the optimum's own grid value, so
/// the optimum is drawn where it is, not on a neighbour.
fn slices(figure: &MapFigure<'_>) -> [f32; 6] {
    let grid = &figure.grid;
    let r = grid.ranges.td;
    let step = grid.steps[2];
    let snap = |td: f32| {
        let i = ((td - r.min) / step).round();
        (f64::from(r.min) + f64::from(i) * f64::from(step)) as f32
    };
    let mut slices: [f32; 6] =
        core::array::from_fn(|k| snap(r.min + k as f32 * (r.max - r.min) / 5.0));
    if let Some((_, optimum, _)) = figure.markers.first() {
        let own = snap(optimum.td());
        if let Some(nearest) = slices
            .iter_mut()
            .min_by(|a, b| (**a - own).abs().total_cmp(&(**b - own).abs()))
        {
            *nearest = own;
        }
    }
    slices
}

/// What one panel draws.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Panel {
    /// Case 1's plane (`τD = 2τI/3`).
    Coupled,
    /// The grid points at this `τD`.
    Slice(f32),
    /// Every `τD` at once: each `(Kp, τI)` cell in the most stable class
    /// any of its `τD` reaches, its cost the least over them (the six
    /// slices show 6 of the grid's `τD` values; this shows the rest).
    EveryTd,
}

/// How far a point is from stable and robust: its class's rank, 0 for a
/// point drawn white, and its colour.
fn class(p: &PointResult) -> (u8, Option<RGBColor>) {
    match (p.heuristic_unstable, p.exact_unstable) {
        (true, true) => (4, Some(BOTH)),
        (false, true) => (3, Some(EXACT_ONLY)),
        (true, false) => (2, Some(HEURISTIC_ONLY)),
        (false, false) if p.violates_robustness => (1, Some(NOT_ROBUST)),
        (false, false) => (0, None),
    }
}

/// Cost contours: these multiples of the least cost of a stable grid point.
const CONTOURS: [f32; 4] = [1.1, 1.5, 2.0, 5.0];

/// The contour segments of `level` over one slice's costs (`cost[i][j]` at
/// `Kp` index `i`, `τI` index `j`; `NaN` where unstable), by marching
/// squares with linear interpolation; a saddle cell is drawn as two
/// segments the same way every time.
fn contour(cost: &[Vec<f32>], level: f32, x: &[f64], y: &[f64]) -> Vec<[(f64, f64); 2]> {
    let mut segments = Vec::new();
    let at = |a: f32, b: f32| f64::from(((level - a) / (b - a)).clamp(0.0, 1.0));
    for i in 0..cost.len().saturating_sub(1) {
        for j in 0..cost[i].len().saturating_sub(1) {
            let c = [
                cost[i][j],
                cost[i + 1][j],
                cost[i + 1][j + 1],
                cost[i][j + 1],
            ];
            if c.iter().any(|v| !v.is_finite()) {
                continue;
            }
            let corners = [
                (x[i], y[j]),
                (x[i + 1], y[j]),
                (x[i + 1], y[j + 1]),
                (x[i], y[j + 1]),
            ];
            // The crossing on each edge k (corner k to k + 1) the level passes.
            let crossings: Vec<(f64, f64)> = (0..4)
                .filter_map(|k| {
                    let (a, b) = (c[k], c[(k + 1) % 4]);
                    ((a < level) != (b < level)).then(|| {
                        let s = at(a, b);
                        let (p, q) = (corners[k], corners[(k + 1) % 4]);
                        (p.0 + s * (q.0 - p.0), p.1 + s * (q.1 - p.1))
                    })
                })
                .collect();
            for pair in crossings.chunks_exact(2) {
                segments.push([pair[0], pair[1]]);
            }
        }
    }
    segments
}

/// Whether `v` lies on an end of `[min, max]` (within 0.5 % of its width).
fn on_bound(v: f32, min: f32, max: f32) -> Option<&'static str> {
    let tolerance = 0.005 * (max - min);
    if v - min <= tolerance {
        Some("min")
    } else if max - v <= tolerance {
        Some("max")
    } else {
        None
    }
}

/// The least cost of a stable point of the map.
fn least_cost(figure: &MapFigure<'_>) -> Option<f32> {
    figure
        .points
        .iter()
        .filter(|p| !p.exact_unstable && p.mse.is_finite())
        .map(|p| p.mse)
        .min_by(f32::total_cmp)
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
        Case::Two => (2000, 1000),
    };
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root
        .titled(&figure.title, (FONT, 26).into_font())
        .map_err(plot_error)?;
    match figure.case {
        Case::One => {
            // As tall as its rows need: the last row of tune's copy was cut.
            let rows = u32::try_from(legend_entries(figure).len().div_ceil(2)).unwrap_or(8);
            let height = root.dim_in_pixel().1;
            let (body, legend) = root.split_vertically(height.saturating_sub(24 * rows + 16));
            panel(&body, figure, Panel::Coupled)?;
            draw_legend(&legend, figure, 2)?;
        }
        Case::Two => {
            // Six slices, the panel of every τD, and the legend: 2 × 4.
            let areas = root.split_evenly((2, 4));
            let panels = slices(figure)
                .map(Panel::Slice)
                .into_iter()
                .chain([Panel::EveryTd]);
            for (area, which) in areas.iter().zip(panels) {
                panel(area, figure, which)?;
            }
            if let Some(legend) = areas.last() {
                draw_legend(legend, figure, 1)?;
            }
        }
    }
    root.present().map_err(plot_error)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    figure: &MapFigure<'_>,
    which: Panel,
) -> Result<(), FigureError> {
    let grid = &figure.grid;
    let [kp_step, ti_step, td_step] = grid.steps;
    let (half_x, half_y) = (f64::from(kp_step) / 2.0, f64::from(ti_step) / 2.0);
    let on_slice = |g: &Gains| match which {
        Panel::Slice(td) => (g.td() - td).abs() < td_step / 2.0,
        Panel::Coupled | Panel::EveryTd => true,
    };
    let drawn = slices(figure);
    let nearest = |td: f32| {
        drawn
            .into_iter()
            .min_by(|a, b| (a - td).abs().total_cmp(&(b - td).abs()))
    };
    // A marker or cloud point is drawn on its nearest slice, and on the
    // panels of every τD.
    let shown = |td: f32| match which {
        Panel::Slice(slice) => nearest(td) == Some(slice),
        Panel::Coupled | Panel::EveryTd => true,
    };
    let td_values = {
        let r = grid.ranges.td;
        ((r.max - r.min) / td_step).round() as usize + 1
    };
    let caption = match which {
        Panel::Coupled => "Kp, τI (τD = 2τI/3)".to_string(),
        Panel::Slice(td) => format!("τD = {} s", seconds(td)),
        Panel::EveryTd => format!("every τD ({td_values} values): each cell's best, every marker"),
    };
    let (kp, ti) = (grid.ranges.kp, grid.ranges.ti);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        // Room above τI's bound for a marker drawn on it.
        .build_cartesian_2d(
            f64::from(kp.min) - half_x..f64::from(kp.max) + half_x,
            f64::from(ti.min)..f64::from(ti.max) + 0.04 * f64::from(ti.max - ti.min),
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
    let index = |v: f32, min: f32, step: f32| ((v - min) / step).round() as usize;
    let (nx, ny) = (
        index(kp.max, kp.min, kp_step) + 1,
        index(ti.max, ti.min, ti_step) + 1,
    );
    // Each (Kp, τI) cell: its class, its cost (NaN where unstable). On a
    // slice one point per cell; over every τD the most stable class and
    // the least stable cost of the cell's points.
    let mut cells: Vec<Vec<(u8, Option<RGBColor>, f32)>> =
        vec![vec![(u8::MAX, None, f32::NAN); ny]; nx];
    for p in figure.points.iter().filter(|p| on_slice(&p.gains)) {
        let (i, j) = (
            index(p.gains.kp(), kp.min, kp_step),
            index(p.gains.ti(), ti.min, ti_step),
        );
        let Some(cell) = cells.get_mut(i).and_then(|c| c.get_mut(j)) else {
            continue;
        };
        let (rank, color) = class(p);
        if rank < cell.0 {
            (cell.0, cell.1) = (rank, color);
        }
        if !p.exact_unstable && (cell.2.is_nan() || p.mse < cell.2) {
            cell.2 = p.mse;
        }
    }
    chart
        .draw_series(cells.iter().enumerate().flat_map(|(i, column)| {
            column
                .iter()
                .enumerate()
                .filter_map(move |(j, &(_, color, _))| {
                    let x = f64::from(kp.min) + i as f64 * f64::from(kp_step);
                    let y = f64::from(ti.min) + j as f64 * f64::from(ti_step);
                    Some(Rectangle::new(
                        [(x - half_x, y - half_y), (x + half_x, y + half_y)],
                        color?.filled(),
                    ))
                })
        }))
        .map_err(plot_error)?;
    // Cost contours over the stable points of the panel.
    if let Some(least) = least_cost(figure) {
        let cost: Vec<Vec<f32>> = cells
            .iter()
            .map(|column| column.iter().map(|c| c.2).collect())
            .collect();
        let xs: Vec<f64> = (0..nx)
            .map(|i| f64::from(kp.min) + i as f64 * f64::from(kp_step))
            .collect();
        let ys: Vec<f64> = (0..ny)
            .map(|j| f64::from(ti.min) + j as f64 * f64::from(ti_step))
            .collect();
        for (k, multiple) in CONTOURS.iter().enumerate() {
            let shade = RGBColor(40, 40, 40).mix(0.85 - 0.15 * k as f64);
            chart
                .draw_series(
                    contour(&cost, least * multiple, &xs, &ys)
                        .into_iter()
                        .map(|segment| PathElement::new(segment.to_vec(), shade.stroke_width(1))),
                )
                .map_err(plot_error)?;
        }
    }
    for (_, cloud, color) in &figure.clouds {
        chart
            .draw_series(
                cloud.iter().filter(|g| shown(g.td())).map(|g| {
                    Circle::new((f64::from(g.kp()), f64::from(g.ti())), 2, color.filled())
                }),
            )
            .map_err(plot_error)?;
    }
    for (_, gains, color) in &figure.markers {
        if shown(gains.td()) {
            let at = (f64::from(gains.kp()), f64::from(gains.ti()));
            chart
                .draw_series([Cross::new(at, 9, color.stroke_width(3))])
                .map_err(plot_error)?;
            chart
                .draw_series([Circle::new(at, 9, color.stroke_width(2))])
                .map_err(plot_error)?;
            // A marker on a range's end says so: the bound decides there.
            let bounds: Vec<String> = [
                on_bound(gains.kp(), kp.min, kp.max).map(|e| format!("Kp {e}")),
                on_bound(gains.ti(), ti.min, ti.max).map(|e| format!("τI {e}")),
            ]
            .into_iter()
            .flatten()
            .collect();
            if !bounds.is_empty() {
                chart
                    .draw_series([Text::new(
                        format!("on the {} bound", bounds.join(", ")),
                        (
                            at.0 + 0.03 * f64::from(kp.max - kp.min),
                            at.1 - 0.06 * f64::from(ti.max - ti.min),
                        ),
                        (FONT, 14).into_font().color(color),
                    )])
                    .map_err(plot_error)?;
            }
        }
    }
    Ok(())
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    figure: &MapFigure<'_>,
    columns: i32,
) -> Result<(), FigureError> {
    let entries = legend_entries(figure);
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
            (FONT, if columns == 1 { 14 } else { 15 }).into_font(),
        ))
        .map_err(plot_error)?;
    }
    Ok(())
}

/// The legend's entries: label, colour, filled.
fn legend_entries(figure: &MapFigure<'_>) -> Vec<(String, RGBColor, bool)> {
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
    for (k, (label, _, color)) in figure.markers.iter().enumerate() {
        let where_ = match (figure.case, k) {
            (Case::One, _) => "",
            (Case::Two, 0) => " (on its own slice)",
            (Case::Two, _) => " (on nearest slice)",
        };
        entries.push((format!("{label}{where_}"), *color, false));
    }
    for (label, _, color) in &figure.clouds {
        entries.push((label.clone(), *color, true));
    }
    if let Some(least) = least_cost(figure) {
        entries.push((
            format!(
                "contours: {} × the least MSE ({least:.4}), darkest nearest",
                CONTOURS.map(|c| c.to_string()).join(", ")
            ),
            RGBColor(40, 40, 40),
            false,
        ));
    }
    entries
}
