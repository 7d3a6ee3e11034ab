//! The loop's frequency response: Bode magnitude of `L` and `S = 1/(1 + L)`
//! and the phase of `L` on the left, the gain and phase crossovers marked
//! with the margins they give, the Nyquist curve of `L` near −1 with the
//! `Ms` circle on the right.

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

/// Where `|L|` first falls through 1 (the gain crossover, with the phase
/// margin there) and `∠L` first falls through −180° (the phase crossover,
/// with the gain margin), each by linear interpolation between the
/// frequencies given.
struct Crossovers {
    gain: Option<(f64, f64)>,
    phase: Option<(f64, f64)>,
}

impl Crossovers {
    /// Each crossover's frequency and its label.
    fn marks(&self) -> Vec<(f64, String)> {
        let mut marks = Vec::new();
        if let Some((w, pm)) = self.gain {
            marks.push((w, format!("ωc {w:.3}: PM {pm:.0}°")));
        }
        if let Some((w, gm)) = self.phase {
            marks.push((w, format!("ω180 {w:.3}: GM {gm:.1} dB")));
        }
        marks
    }
}

fn crossovers(omegas: &[f64], response: &[Complex<f64>]) -> Crossovers {
    let phase = unwrapped_phase(response);
    let between = |a: f64, b: f64, fa: f64, fb: f64| {
        // Interpolated on log ω, as the axis draws it.
        let s = if fb == fa { 0.0 } else { fa / (fa - fb) };
        (a.ln() + s * (b.ln() - a.ln())).exp()
    };
    let mut out = Crossovers {
        gain: None,
        phase: None,
    };
    for k in 1..omegas.len().min(response.len()) {
        let (m0, m1) = (response[k - 1].norm().ln(), response[k].norm().ln());
        if out.gain.is_none() && m0 >= 0.0 && m1 < 0.0 {
            let w = between(omegas[k - 1], omegas[k], m0, m1);
            let s = m0 / (m0 - m1);
            out.gain = Some((w, 180.0 + phase[k - 1] + s * (phase[k] - phase[k - 1])));
        }
        let (p0, p1) = (phase[k - 1] + 180.0, phase[k] + 180.0);
        if out.phase.is_none() && p0 >= 0.0 && p1 < 0.0 {
            let w = between(omegas[k - 1], omegas[k], p0, p1);
            let s = p0 / (p0 - p1);
            let db = 20.0 * (m0 + s * (m1 - m0)) / std::f64::consts::LN_10;
            out.phase = Some((w, -db));
        }
    }
    out
}

/// `∠L` in degrees, unwrapped so that it never jumps by more than 180°
/// from one frequency to the next.
fn unwrapped_phase(response: &[Complex<f64>]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(response.len());
    for l in response {
        let raw = l.im.atan2(l.re).to_degrees();
        let value = match out.last() {
            None => raw,
            Some(&previous) => raw + 360.0 * ((previous - raw) / 360.0).round(),
        };
        out.push(value);
    }
    out
}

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
    let (bode, phase_area) = bode.split_vertically(330);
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
    let crossings = crossovers(figure.omegas, figure.response);
    let mut chart = ChartBuilder::on(&bode)
        .caption("Bode magnitude and phase", (FONT, 18))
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
    // The labels on two rows: close crossovers would overlap on one.
    for ((w, label), row) in crossings.marks().into_iter().zip([52.0, 42.0]) {
        chart
            .draw_series(DashedLineSeries::new(
                [(w, -60.0), (w, 60.0)],
                6,
                4,
                BLACK.mix(0.6).stroke_width(1),
            ))
            .map_err(plot_error)?;
        chart
            .draw_series([Text::new(label, (w * 1.08, row), (FONT, 14))])
            .map_err(plot_error)?;
    }
    legend(&mut chart, SeriesLabelPosition::LowerLeft, 15)?;

    // The phase of L, unwrapped from the lowest frequency: the phase
    // margin is its distance above −180° where |L| = 1.
    let phase = unwrapped_phase(figure.response);
    let lowest = phase.iter().copied().fold(0.0f64, f64::min).max(-720.0);
    let highest = phase.iter().copied().fold(-180.0f64, f64::max).min(360.0);
    let (p_lo, p_hi) = (
        (lowest / 90.0).floor() * 90.0,
        (highest / 90.0).ceil() * 90.0 + 10.0,
    );
    let mut chart = ChartBuilder::on(&phase_area)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d((w_lo..w_hi).log_scale(), p_lo..p_hi)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("ω (rad/s)")
        .y_desc("phase of L (°)")
        .label_style((FONT, 14))
        .draw()
        .map_err(plot_error)?;
    chart
        .draw_series(LineSeries::new(
            [(w_lo, -180.0), (w_hi, -180.0)],
            BLACK.mix(0.4).stroke_width(1),
        ))
        .map_err(plot_error)?;
    chart
        .draw_series(LineSeries::new(
            figure.omegas.iter().copied().zip(phase.iter().copied()),
            LOOP.stroke_width(2),
        ))
        .map_err(plot_error)?
        .label("∠L")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], LOOP.stroke_width(2)));
    for (w, _) in crossings.marks() {
        chart
            .draw_series(DashedLineSeries::new(
                [(w, p_lo), (w, p_hi)],
                6,
                4,
                BLACK.mix(0.6).stroke_width(1),
            ))
            .map_err(plot_error)?;
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossovers_give_the_margins_of_a_known_loop() {
        // L = 2/(jω + 1)³: |L| = 1 at ω = √(2^(2/3) − 1), where the phase is
        // −3·atan(ω), so PM = 180° − 3·atan(0.7664) = 67.60°; the phase is
        // −180° at ω = √3, where |L| = 2/8, so GM = 20·log10(4) = 12.04 dB.
        let omegas: Vec<f64> = (0..=4000)
            .map(|i| 10f64.powf(-2.0 + 3.0 * f64::from(i) / 4000.0))
            .collect();
        let response: Vec<Complex<f64>> = omegas
            .iter()
            .map(|&w| Complex::new(2.0, 0.0) / Complex::new(1.0, w).powi(3))
            .collect();
        let c = crossovers(&omegas, &response);
        let (wc, pm) = c.gain.unwrap();
        let (w180, gm) = c.phase.unwrap();
        assert!(
            (wc - (2f64.powf(2.0 / 3.0) - 1.0).sqrt()).abs() < 1e-3,
            "{wc}"
        );
        assert!(
            (pm - (180.0 - 3.0 * wc.atan().to_degrees())).abs() < 0.05,
            "{pm}"
        );
        assert!((pm - 67.60).abs() < 0.05, "{pm}");
        assert!((w180 - 3f64.sqrt()).abs() < 1e-3, "{w180}");
        assert!((gm - 20.0 * 4f64.log10()).abs() < 0.01, "{gm}");
        // Unwrapped: no jump of 360° where atan2 wraps.
        let phase = unwrapped_phase(&response);
        assert!(phase.windows(2).all(|p| (p[1] - p[0]).abs() < 10.0));
        assert!((phase.last().unwrap() + 3.0 * 10f64.atan().to_degrees()).abs() < 1e-6);
    }
}
