//! What the subcommands report about a gain set: its cost and its
//! robustness, serialised from the library's own types (`pid_core::Gains`,
//! `sim::stability::Margins` with their `serde` features), and the JSON
//! writer they share.

use loop_file::LoopDefinition;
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

/// `{kp, ti, td, mse}`, and the robustness and what the gains do all day
/// where reported.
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
    /// IAE of the recovery from a load step of 10 % of the output range
    /// ([`LoopDefinition::load_response`]); stable loops, where reported.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub load_iae: Option<f64>,
    /// RMS of `u` per unit RMS of white measurement noise
    /// ([`ClosedLoop::noise_gain`]); stable loops, where reported.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_gain: Option<f64>,
}

impl ScoredGains {
    /// Gains and their MSE.
    pub fn new(gains: Gains, mse: f32) -> Self {
        Self {
            gains,
            mse,
            robustness: None,
            load_iae: None,
            noise_gain: None,
        }
    }

    /// With the load-step IAE and the noise gain on `definition`'s loop
    /// (its exact loop `closed_loop`), when that loop is stable.
    ///
    /// # Errors
    /// The loop with the load step cannot be built.
    pub fn all_day(
        mut self,
        definition: &LoopDefinition,
        closed_loop: &ClosedLoop,
    ) -> crate::Result<Self> {
        // The robustness, when rated, already holds the spectral radius.
        let rho = self.robustness.map_or_else(
            || closed_loop.spectral_radius(self.gains),
            |r| r.spectral_radius,
        );
        if rho < 1.0 {
            self.load_iae = Some(definition.load_response(self.gains)?.iae);
            self.noise_gain = Some(closed_loop.noise_gain(self.gains));
        }
        Ok(self)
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
