//! PNG figures. Text is drawn with DejaVu Sans embedded in the binary, so
//! figures render the same on a machine with no system fonts.

mod bars;
mod frequency;
mod identify;
mod map;
pub mod palette;
mod response;
mod suite;
mod tradeoff;
mod training;
mod tuners;

pub use bars::bar_chart;
pub use frequency::{FrequencyFigure, frequency_figure};
pub use identify::{FitCurve, IdentifyFigure, identify_figure};
pub use map::{MapFigure, map_figure};
pub use response::{Annotations, Trace, annotated_response_figure, response_figure};
pub use suite::{SuitePanel, suite_figure};
pub use tradeoff::{TradeoffFigure, TradeoffSeries, tradeoff_figure};
pub use training::{Curve, GainSeries, gains_over_episodes, learning_curve, moving_average};
pub use tuners::{TunerRuns, tuner_comparison};

use std::sync::Once;

/// Figure size in pixels.
pub const SIZE: (u32, u32) = (1000, 700);

/// The font family name every figure uses.
pub const FONT: &str = "sans-serif";

static FONT_REGISTERED: Once = Once::new();

/// Registers the embedded font with plotters (once per process).
pub fn register_font() {
    FONT_REGISTERED.call_once(|| {
        // Cannot fail for the bundled, valid TTF; a failure would only leave
        // text undrawn, which the figure tests would catch.
        let _ = plotters::style::register_font(
            FONT,
            plotters::style::FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font(
            FONT,
            plotters::style::FontStyle::Bold,
            dejavu::sans::bold(),
        );
    });
}

/// Draws a chart's series labels in the style every figure shares.
pub fn legend<'a, DB, CT>(
    chart: &mut plotters::prelude::ChartContext<'a, DB, CT>,
    position: plotters::chart::SeriesLabelPosition,
    font_size: u32,
) -> Result<(), FigureError>
where
    DB: plotters::prelude::DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    use plotters::style::{BLACK, Color, WHITE};
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, font_size))
        .position(position)
        .draw()
        .map_err(plot_error)
}

/// A figure that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw figure: {0}")]
pub struct FigureError(String);

/// A plotting failure as a [`FigureError`].
pub fn plot_error(e: impl std::fmt::Display) -> FigureError {
    FigureError(e.to_string())
}
