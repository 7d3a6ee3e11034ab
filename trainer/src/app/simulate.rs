//! One step test of a loop, with its metrics and stability verdicts.

use crate::error::Result;
use crate::fs::atomically;
use crate::plot::palette;
use crate::plot::{
    Annotations, FrequencyFigure, Trace, annotated_response_figure, frequency_figure,
};
use crate::report::Robustness;
use loop_file::LoopDefinition;
use pid_core::Gains;
use plotters::style::RGBColor;
use serde::Serialize;
use sim::Metrics;
use std::path::Path;

/// What `simulate` reports (and prints as JSON).
#[derive(Serialize, Debug)]
pub struct SimulateReport {
    /// The step test's figures (`mse` is the supervisor's f32 running
    /// reward, as the device reports it), flattened into the report.
    #[serde(flatten)]
    pub metrics: Metrics,
    /// `Σe²/T` summed in f64 on the host: the exact figure beside the
    /// device's f32 `mse` (SEMANTICS §5 bounds their difference).
    pub mse_exact: f64,
    /// Whether the supervisor ran.
    pub supervised: bool,
    /// `R_bmk` in force.
    pub r_bmk: f32,
    /// The supervisor's switch rule.
    pub rule: &'static str,
    /// Sample of the switch.
    pub switched_at: Option<u32>,
    /// `RR` at the switch.
    pub reward_at_switch: Option<f32>,
    /// The gains the episode started with.
    pub explored: Gains,
    /// The gains in force at its end.
    pub implemented: Gains,
    /// Spectral radius of the explored gains' sampled closed loop.
    pub spectral_radius: f64,
    /// `ρ ≥ 1`.
    pub exact_unstable: bool,
    /// Cost above `R_bmk` with overshoot.
    pub heuristic_unstable: bool,
    /// Margins and `Ms` of the explored gains on the exact sampled loop.
    pub margins: Robustness,
    /// The worst case over the loop's model set, beside the nominal
    /// margins; absent without a set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<super::tune::RobustJson>,
    /// IAE of the recovery from a load step of 10 % of the output range at
    /// the plant input, after the setpoint step (`null` for an unstable
    /// loop; `LoopDefinition::load_response`).
    pub load_iae: Option<f64>,
    /// RMS of `u` per unit RMS of white measurement noise (`∞` for an
    /// unstable loop, written `null`; `ClosedLoop::noise_gain`).
    pub noise_gain: Option<f64>,
    /// Measured `y` per sample.
    pub y: Vec<f32>,
    /// `u` per sample.
    pub u: Vec<f32>,
}

/// The settling band `simulate --plot` draws: ±2 % of the setpoint.
const SETTLING_BAND: f32 = 0.02;

/// `v` to four significant digits, as a title shows a gain (3.822, not
/// 3.822314).
fn significant(v: f32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
    format!("{v:.digits$}")
}

/// How much of an episode the figure shows: two and a half times the time
/// `y` takes to stay within [`SETTLING_BAND`] of `setpoint`, and past any
/// switch; the whole episode when it never settles (a response over by
/// 300 s was drawn to 1612 s).
fn shown_time(y: &[f32], setpoint: f32, dt: f64, marks: &[(usize, RGBColor)]) -> f64 {
    let whole = y.len() as f64 * dt;
    let band = SETTLING_BAND * setpoint.abs();
    let Some(last_out) = y.iter().rposition(|v| (v - setpoint).abs() > band) else {
        return whole;
    };
    if last_out + 1 >= y.len() {
        return whole;
    }
    let switched = marks.iter().map(|&(n, _)| n).max().unwrap_or(0);
    let settle = (last_out.max(switched) + 1) as f64 * dt;
    (2.5 * settle).clamp(10.0 * dt, whole)
}

/// Runs one episode of `definition` with `gains`; draws it into `plot`
/// when given, and the loop's frequency response beside it
/// ([`frequency_path`]).
///
/// # Errors
/// The loop cannot be built or the figure written.
pub fn simulate(
    definition: &LoopDefinition,
    gains: Gains,
    plot: Option<&Path>,
    rest: Option<[f64; 2]>,
) -> Result<SimulateReport> {
    // Gains the controller refuses would run the baseline instead, beside
    // the requested gains' margins.
    loop_file::check_gains_fit(&definition.setup, gains)?;
    let mut sim = definition.simulator()?;
    let episode = sim.episode(gains);
    let closed_loop = definition.closed_loop()?;
    let spectral_radius = closed_loop.spectral_radius(episode.explored);
    let margins = Robustness::of(&closed_loop, episode.explored);
    let m = episode.metrics;
    let setpoint = definition.setup.test.setpoint;
    if let Some(path) = plot {
        let marks: Vec<(usize, RGBColor)> = episode
            .record
            .switched_at
            .map(|n| (n as usize, palette::PURPLE))
            .into_iter()
            .collect();
        let title = format!(
            "Step response, Kp = {}, τI = {} s, τD = {} s (MSE {:.3})",
            significant(gains.kp()),
            significant(gains.ti()),
            significant(gains.td()),
            m.mse
        );
        let dt = definition.setup.sample_time;
        let limits = definition.setup.limits;
        // In the plant's own units when the loop file holds its rest
        // (`loop.rest`, written by identify), as identify's figure draws
        // the record; else in deviations from rest, said on the axes.
        let [u0, y0] = rest.map_or([0.0, 0.0], |[u, y]| [u as f32, y as f32]);
        let (y_desc, u_desc) = match rest {
            Some(_) => (
                format!("output y (rest {y0}, plant units)"),
                format!("controller output u (rest {u0})"),
            ),
            None => (
                "output y (from rest; the loop file's units)".into(),
                "controller output u (from rest)".into(),
            ),
        };
        let y: Vec<f32> = episode.y.iter().map(|v| v + y0).collect();
        let u: Vec<f32> = episode.u.iter().map(|v| v + u0).collect();
        let annotations = Annotations {
            y_desc,
            u_desc,
            t_end: shown_time(&episode.y, setpoint, dt, &marks),
            band: (
                SETTLING_BAND * setpoint.abs(),
                format!("±{:.0} % settling band", 100.0 * SETTLING_BAND),
            ),
            u_limits: (limits.min() + u0, limits.max() + u0),
        };
        let trace = Trace {
            label: "PID".into(),
            y: &y,
            u: &u,
            color: palette::BLUE,
        };
        atomically(path, |temporary| {
            Ok(annotated_response_figure(
                temporary,
                &title,
                &[trace],
                setpoint + y0,
                dt,
                &marks,
                &annotations,
            )?)
        })?;
        let nyquist = std::f64::consts::PI / definition.setup.sample_time;
        let omegas: Vec<f64> = (0..=800)
            .map(|i| nyquist * 1e-4f64.powf(1.0 - f64::from(i) / 800.0))
            .collect();
        let response: Vec<_> = omegas
            .iter()
            .map(|&w| closed_loop.loop_response(episode.explored, w))
            .collect();
        let figure = FrequencyFigure {
            title: format!(
                "Loop frequency response, Kp = {}, τI = {} s, τD = {} s: {}",
                significant(episode.explored.kp()),
                significant(episode.explored.ti()),
                significant(episode.explored.td()),
                margins.describe()
            ),
            omegas: &omegas,
            response: &response,
            max_sensitivity: margins.margins.max_sensitivity,
        };
        atomically(&frequency_path(path), |temporary| {
            Ok(frequency_figure(temporary, &figure)?)
        })?;
    }
    Ok(SimulateReport {
        metrics: m,
        mse_exact: m.ise / f64::from(definition.setup.test.samples),
        supervised: definition.setup.supervised,
        r_bmk: sim.benchmark_mse(),
        rule: definition.setup.rule.name(),
        switched_at: episode.record.switched_at,
        reward_at_switch: episode.record.reward_at_switch,
        explored: episode.explored,
        implemented: episode.implemented,
        spectral_radius,
        exact_unstable: spectral_radius >= 1.0,
        heuristic_unstable: m.heuristic_unstable(setpoint, sim.benchmark_mse()),
        margins,
        robust: super::tune::RobustJson::of(definition, &closed_loop, episode.explored),
        load_iae: (spectral_radius < 1.0)
            .then(|| definition.load_response(episode.explored).map(|l| l.iae))
            .transpose()?,
        noise_gain: Some(closed_loop.noise_gain(episode.explored)).filter(|g| g.is_finite()),
        y: episode.y,
        u: episode.u,
    })
}

/// Where `simulate --plot PATH` draws the frequency response:
/// `PATH` with `-frequency` before its extension.
///
/// ```
/// use std::path::Path;
/// let p = trainer::app::simulate::frequency_path(Path::new("runs/step.png"));
/// assert_eq!(p, Path::new("runs/step-frequency.png"));
/// ```
pub fn frequency_path(path: &Path) -> std::path::PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(|| "plot".into(), |s| s.to_string_lossy().into_owned());
    path.with_file_name(format!("{stem}-frequency.png"))
}

/// Writes an episode as CSV `t,u,y`, one row per sample.
///
/// # Errors
/// [`crate::Error::Csv`].
pub fn write_record(path: &Path, report: &SimulateReport, sample_time: f64) -> Result<()> {
    write_trajectory(path, &report.y, &report.u, sample_time)
}

/// Writes `y` and `u` as CSV `t,u,y` (what `pidtune identify` reads), one
/// row per sample `Δt` apart.
///
/// # Errors
/// [`crate::Error::Csv`].
pub fn write_trajectory(path: &Path, y: &[f32], u: &[f32], sample_time: f64) -> Result<()> {
    let fail = |e: csv::Error| crate::Error::Csv {
        path: path.to_path_buf(),
        source: e,
    };
    atomically(path, |temporary| {
        let mut csv = csv::Writer::from_path(temporary).map_err(fail)?;
        csv.write_record(["t", "u", "y"]).map_err(fail)?;
        for (n, (u, y)) in u.iter().zip(y).enumerate() {
            let t = n as f64 * sample_time;
            csv.write_record([t.to_string(), u.to_string(), y.to_string()])
                .map_err(fail)?;
        }
        csv.flush().map_err(|e| fail(e.into()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_figure_shows_the_response_not_the_whole_episode() {
        // Settled (within 2 % of r = 1) from sample 40 of 1000 at Δt = 0.5:
        // shown to 2.5 × 20 s.
        let y: Vec<f32> = (0..1000).map(|n| if n < 40 { 0.5 } else { 1.0 }).collect();
        assert_eq!(shown_time(&y, 1.0, 0.5, &[]), 50.0);
        // Past a switch.
        assert_eq!(shown_time(&y, 1.0, 0.5, &[(99, palette::PURPLE)]), 125.0);
        // Never settled: all of it.
        let diverging: Vec<f32> = (0..1000).map(|n| n as f32).collect();
        assert_eq!(shown_time(&diverging, 1.0, 0.5, &[]), 500.0);
        assert_eq!(significant(3.822_314), "3.822");
        assert_eq!(significant(98.658_93), "98.66");
        assert_eq!(significant(0.001_234_5), "0.001234");
    }
}
