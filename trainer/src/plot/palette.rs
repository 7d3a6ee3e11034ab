//! The colours of every figure, in one place: the Tableau 10 colours
//! (matplotlib's default cycle, which a reader of control papers knows),
//! each with the role it plays so a colour means the same in every figure.

use plotters::style::RGBColor;

/// The response, the loop, the first series.
pub const BLUE: RGBColor = RGBColor(31, 119, 180);
/// An alternative model, a third series.
pub const ORANGE: RGBColor = RGBColor(255, 127, 14);
/// Explored gains, a fit, a second series.
pub const GREEN: RGBColor = RGBColor(44, 160, 44);
/// The baseline, a switch, an instability, the optimum.
pub const RED: RGBColor = RGBColor(214, 39, 40);
/// Implemented gains, a fourth series.
pub const PURPLE: RGBColor = RGBColor(148, 103, 189);
/// A fifth fit (identify's figure draws one per structure).
pub const BROWN: RGBColor = RGBColor(140, 86, 75);
/// A reference (the baseline's response in the suite, a band).
pub const GREY: RGBColor = RGBColor(127, 127, 127);
/// The setpoint and the record itself.
pub const BLACK: RGBColor = RGBColor(0, 0, 0);
/// Light red: unstable by the paper's rule only (the map).
pub const LIGHT_RED: RGBColor = RGBColor(255, 152, 150);
/// Light orange: unstable by the spectral radius only (the map).
pub const LIGHT_ORANGE: RGBColor = RGBColor(255, 187, 120);
/// Light blue: stable but outside the robustness constraint (the map).
pub const LIGHT_BLUE: RGBColor = RGBColor(199, 215, 232);
/// Light grey: a stable point, a seed band.
pub const LIGHT_GREY: RGBColor = RGBColor(200, 200, 200);
/// Mid grey: the band of seeds in the tuner comparison.
pub const MID_GREY: RGBColor = RGBColor(120, 120, 120);

/// Series in order: a figure of several runs colours its `k`-th run
/// `SERIES[k % 4]`.
pub const SERIES: [RGBColor; 4] = [BLUE, RED, GREEN, PURPLE];
