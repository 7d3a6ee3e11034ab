//! The figure a user chooses a tuner by: the cost of each tuner's
//! deployable gains against episodes, every seed, with the optimum and its
//! 2 % band.

use super::palette;
use super::{FONT, FigureError, legend, plot_error, register_font};
use plotters::coord::combinators::IntoLogRange;
use plotters::prelude::*;
use std::path::Path;

/// One tuner's runs: per seed, the deployable gains' cost after each
/// episode.
#[derive(Clone, Debug)]
pub struct TunerRuns<'a> {
    /// Legend label.
    pub label: String,
    /// Per seed, the cost after each episode.
    pub runs: &'a [Vec<f64>],
    /// Colour.
    pub color: RGBColor,
}

/// The median over the runs at each episode (over the runs that reach it).
fn median_curve(runs: &[Vec<f64>]) -> Vec<f64> {
    let longest = runs.iter().map(Vec::len).max().unwrap_or(0);
    (0..longest)
        .map(|k| {
            let mut at: Vec<f64> = runs.iter().filter_map(|r| r.get(k).copied()).collect();
            at.sort_by(f64::total_cmp);
            // Of an even count, the mean of the middle two (of two seeds,
            // the upper was drawn as the median).
            match at.len() {
                0 => f64::NAN,
                n if n % 2 == 1 => at[n / 2],
                n => 0.5 * (at[n / 2 - 1] + at[n / 2]),
            }
        })
        .collect()
}

/// Deployable gains' cost above the optimum (%, log) against episodes
/// (log), thin per seed and thick for the median, the 2 % band shaded.
/// Each tuner's legend entry gives its median's last measured cost and gap
/// (signed): a run at the optimum, or below it (the optimum is a search's
/// estimate, and a tuner can find less), is drawn on the axis's floor,
/// where no height tells 0 % from −0.1 %. (Drawing the measured cost
/// instead squeezed every tuner near the optimum into one line.)
///
/// # Errors
/// The file cannot be written.
pub fn tuner_comparison(
    path: &Path,
    title: &str,
    tuners: &[TunerRuns<'_>],
    optimum: f64,
) -> Result<(), FigureError> {
    register_font();
    let root = BitMapBackend::new(path, (1000, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let episodes = tuners
        .iter()
        .flat_map(|t| t.runs.iter().map(Vec::len))
        .max()
        .unwrap_or(1)
        .max(2);
    // The gap to the optimum in %, on a log scale from its floor (the
    // optimum itself, and anything that close to it: 0.01 %, lower when a
    // run comes closer) to the decade above the largest gap, at least 10 %
    // and at most 1000 % (beyond, a curve says only "far off"): a run
    // wholly inside the 2 % band was drawn on an axis to 1000 %.
    let gaps: Vec<f64> = tuners
        .iter()
        .flat_map(|t| t.runs.iter().flatten())
        .map(|&c| 100.0 * (c / optimum - 1.0))
        .filter(|g| g.is_finite())
        .collect();
    let decade = |g: f64| 10f64.powf(g.log10().floor());
    let largest = gaps.iter().copied().fold(0.0f64, f64::max);
    let ceiling = (10.0 * decade(largest.max(1.0))).clamp(10.0, 1000.0);
    let closest = gaps
        .iter()
        .copied()
        .filter(|&g| g > 0.0)
        .fold(f64::INFINITY, f64::min);
    let floor = if closest.is_finite() {
        decade(closest).clamp(1e-4, 0.01)
    } else {
        0.01
    };
    // Strictly inside the axis: a point on its end was drawn past it.
    let gap = |c: f64| (100.0 * (c / optimum - 1.0)).clamp(floor * 1.001, ceiling * 0.999);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(
            (1.0..episodes as f64).log_scale(),
            (floor..ceiling).log_scale(),
        )
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("episodes run (log)")
        // Whole episodes: "9.0 10 10.0" ran together on the log axis.
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v}"))
        .y_desc(format!(
            "cost above the optimum MSE {optimum:.4} (%, log; ≤ {floor} % on the floor)"
        ))
        .label_style((FONT, 15))
        .draw()
        .map_err(plot_error)?;
    let band = palette::MID_GREY;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(1.0, floor), (episodes as f64, 2.0)],
            band.mix(0.2).filled(),
        )))
        .map_err(plot_error)?
        .label("within 2 % of the optimum")
        .legend(move |(x, y)| {
            Rectangle::new([(x, y - 5), (x + 20, y + 5)], band.mix(0.3).filled())
        });
    chart
        .draw_series(DashedLineSeries::new(
            [(1.0, 2.0), (episodes as f64, 2.0)],
            8,
            5,
            BLACK.stroke_width(2),
        ))
        .map_err(plot_error)?;
    for tuner in tuners {
        let color = tuner.color;
        // Episode k (from 0) is drawn at k + 1 episodes run.
        let points = |run: &[f64]| -> Vec<(f64, f64)> {
            run.iter()
                .enumerate()
                .filter(|(_, c)| c.is_finite())
                .map(|(k, &c)| ((k + 1) as f64, gap(c)))
                .collect()
        };
        // Each seed in the tuner's colour lightened towards white, opaque:
        // translucent strokes were drawn past the plot's top edge.
        let light = RGBColor(
            (u16::from(color.0) * 3 / 10 + 255 * 7 / 10) as u8,
            (u16::from(color.1) * 3 / 10 + 255 * 7 / 10) as u8,
            (u16::from(color.2) * 3 / 10 + 255 * 7 / 10) as u8,
        );
        for run in tuner.runs {
            chart
                .draw_series(LineSeries::new(points(run), light.stroke_width(1)))
                .map_err(plot_error)?;
        }
        // Segment by segment: a thick polyline's joins at the sharp turns
        // of a jumping median were mitred into spikes past the plot's top.
        let median_costs = median_curve(tuner.runs);
        let median = points(&median_costs);
        chart
            .draw_series(
                median
                    .windows(2)
                    .map(|pair| PathElement::new(pair.to_vec(), color.stroke_width(3))),
            )
            .map_err(plot_error)?
            .label({
                let last = median_costs.iter().copied().rfind(|c| c.is_finite());
                let measured = last.map_or(String::new(), |c| {
                    let gap = 100.0 * (c / optimum - 1.0);
                    let on_floor = if gap < floor { ", on the floor" } else { "" };
                    // Two significant digits of a small gap: −0.00 % read
                    // as none.
                    let decimals = if gap.abs() >= 0.01 || gap == 0.0 {
                        2
                    } else {
                        (1 - gap.abs().log10().floor() as i32).clamp(2, 8) as usize
                    };
                    format!("; last MSE {c:.4}, {gap:+.decimals$} %{on_floor}")
                });
                format!(
                    "{} (median of {} seeds{measured})",
                    tuner.label,
                    tuner.runs.len()
                )
            })
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(3)));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 15)?;
    root.present().map_err(plot_error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_covers_the_longest_run() {
        let runs = vec![vec![3.0, 2.0], vec![1.0, 1.0, 1.0], vec![2.0, 3.0]];
        assert_eq!(median_curve(&runs), vec![2.0, 2.0, 1.0]);
        // Two seeds: their mean, not the upper one.
        assert_eq!(median_curve(&[vec![1.0], vec![3.0]]), vec![2.0]);
    }
}
