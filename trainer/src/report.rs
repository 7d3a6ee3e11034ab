//! What the subcommands report about a gain set: its cost and its
//! robustness, serialised from the library's own types (`pid_core::Gains`,
//! `sim::stability::Margins` with their `serde` features), and the JSON
//! writer they share.

use pid_core::Gains;
use serde::Serialize;
use sim::stability::{ClosedLoop, Margins};

/// A gain set's robustness on the exact sampled loop (SEMANTICS §7): the
/// closed loop's spectral radius beside its margins.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Robustness {
    /// Spectral radius of the closed loop.
    pub spectral_radius: f64,
    /// Gain, phase and delay margins and `Ms`.
    #[serde(flatten)]
    pub margins: Margins,
}

impl Robustness {
    /// The margins and spectral radius of `gains` on `closed_loop`.
    pub fn of(closed_loop: &ClosedLoop, gains: Gains) -> Self {
        Self {
            spectral_radius: closed_loop.spectral_radius(gains),
            margins: closed_loop.margins(gains),
        }
    }

    /// `GM 10.2 dB, PM 61°, DM 2.1 s, Ms 1.62`.
    pub fn describe(&self) -> String {
        self.margins.describe()
    }
}

/// `{kp, ti, td, mse}`, and the robustness where reported.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ScoredGains {
    /// The gains.
    #[serde(flatten)]
    pub gains: Gains,
    /// The episode's MSE.
    pub mse: f32,
    /// Robustness on the exact sampled loop.
    #[serde(skip_serializing_if = "Option::is_none", rename = "margins")]
    pub robustness: Option<Robustness>,
}

impl ScoredGains {
    /// Gains and their MSE.
    pub fn new(gains: Gains, mse: f32) -> Self {
        Self {
            gains,
            mse,
            robustness: None,
        }
    }

    /// Gains, their MSE and their robustness on `closed_loop`.
    pub fn rated(gains: Gains, mse: f32, closed_loop: &ClosedLoop) -> Self {
        Self {
            robustness: Some(Robustness::of(closed_loop, gains)),
            ..Self::new(gains, mse)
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
