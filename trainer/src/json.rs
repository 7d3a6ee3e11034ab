//! JSON shapes shared by the subcommands.

use pid_core::Gains;
use serde::Serialize;
use sim::stability::{ClosedLoop, Margins};

/// `{kp, ti, td}`.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct GainsJson {
    /// `Kp`.
    pub kp: f32,
    /// `τI` (s).
    pub ti: f32,
    /// `τD` (s).
    pub td: f32,
}

impl From<Gains> for GainsJson {
    fn from(g: Gains) -> Self {
        Self {
            kp: g.kp(),
            ti: g.ti(),
            td: g.td(),
        }
    }
}

/// The robustness of a gain set on the exact sampled loop (SEMANTICS §7).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct MarginsJson {
    /// Spectral radius of the closed loop.
    pub spectral_radius: f64,
    /// Gain margin (factor); `null` without a phase crossover.
    pub gain_margin: Option<f64>,
    /// Gain margin in dB.
    pub gain_margin_db: Option<f64>,
    /// Phase crossover frequency (rad/s).
    pub phase_crossover: Option<f64>,
    /// Phase margin (degrees).
    pub phase_margin_deg: Option<f64>,
    /// Gain crossover frequency (rad/s).
    pub gain_crossover: Option<f64>,
    /// Delay margin (s).
    pub delay_margin: Option<f64>,
    /// Maximum sensitivity `Ms`.
    pub max_sensitivity: f64,
    /// Frequency of `Ms` (rad/s).
    pub max_sensitivity_frequency: f64,
}

impl MarginsJson {
    /// The margins and spectral radius of `gains` on `closed_loop`.
    pub fn of(closed_loop: &ClosedLoop, gains: Gains) -> Self {
        let m: Margins = closed_loop.margins(gains);
        Self {
            spectral_radius: closed_loop.spectral_radius(gains),
            gain_margin: m.gain_margin,
            gain_margin_db: m.gain_margin_db(),
            phase_crossover: m.phase_crossover,
            phase_margin_deg: m.phase_margin_deg,
            gain_crossover: m.gain_crossover,
            delay_margin: m.delay_margin,
            max_sensitivity: m.max_sensitivity,
            max_sensitivity_frequency: m.max_sensitivity_frequency,
        }
    }

    /// `GM 10.2 dB, PM 61°, DM 2.1 s, Ms 1.62`.
    pub fn describe(&self) -> String {
        let or_none = |v: Option<f64>, unit: &str, digits: usize| {
            v.map_or("—".to_string(), |x| format!("{x:.digits$}{unit}"))
        };
        format!(
            "GM {}, PM {}, DM {}, Ms {:.2}",
            or_none(self.gain_margin_db, " dB", 1),
            or_none(self.phase_margin_deg, "°", 0),
            or_none(self.delay_margin, " s", 2),
            self.max_sensitivity
        )
    }
}

/// `{kp, ti, td, mse}`, and the margins where reported.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ScoredGains {
    /// `Kp`.
    pub kp: f32,
    /// `τI` (s).
    pub ti: f32,
    /// `τD` (s).
    pub td: f32,
    /// The episode's MSE.
    pub mse: f32,
    /// Robustness on the exact sampled loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margins: Option<MarginsJson>,
}

impl ScoredGains {
    /// Gains and their MSE.
    pub fn new(g: Gains, mse: f32) -> Self {
        Self {
            kp: g.kp(),
            ti: g.ti(),
            td: g.td(),
            mse,
            margins: None,
        }
    }

    /// Gains, their MSE and their margins on `closed_loop`.
    pub fn rated(g: Gains, mse: f32, closed_loop: &ClosedLoop) -> Self {
        Self {
            margins: Some(MarginsJson::of(closed_loop, g)),
            ..Self::new(g, mse)
        }
    }
}

/// Pretty JSON.
///
/// # Errors
/// [`crate::Error::Json`] (a map with non-string keys, a failing
/// `Serialize`).
pub fn to_string<T: Serialize>(value: &T) -> crate::Result<String> {
    Ok(serde_json::to_string_pretty(value)?)
}
