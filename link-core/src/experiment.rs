//! The experiments a host asks a device to run on its process to
//! commission a loop (protocol version 2; `commission-core` runs them):
//! their requests, and the end of one.

use commission_core::{Abort, BumpConfig, ExperimentError, RelayConfig, RelayResult};
use pid_core::OutputLimits;
use serde::{Deserialize, Serialize};

/// Run the relay experiment around `bias` on the process.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRelay {
    /// The host's number for it; a repeat is answered from the cache.
    pub id: u32,
    /// The output the relay switches around.
    pub bias: f32,
    /// How far from it.
    pub amplitude: f32,
    /// A fixed hysteresis; `None`: three noise deviations, measured.
    pub hysteresis: Option<f32>,
    /// Samples at the bias before listening.
    pub settle: u32,
    /// Samples of listening (operating point, noise band).
    pub listen: u32,
    /// Samples in all.
    pub budget: u32,
    /// The measurement must stay within `[low, high]`.
    pub band: [f32; 2],
    /// The output at the end and on an abort.
    pub rest: f32,
    /// A reverse-acting process.
    pub reverse: bool,
}

impl RunRelay {
    /// The experiment's configuration on a device with `limits`.
    ///
    /// # Errors
    /// What [`RelayConfig`]'s builders refuse.
    pub fn config(&self, limits: OutputLimits) -> Result<RelayConfig, ExperimentError> {
        let mut config = RelayConfig::new(limits, self.bias, self.amplitude)?
            .with_settle(self.settle)
            .with_listen(self.listen)
            .with_budget(self.budget)?
            .with_rest_output(self.rest)?;
        let [low, high] = self.band;
        if low.is_finite() || high.is_finite() {
            config = config.with_safety_band(low, high)?;
        }
        if let Some(h) = self.hysteresis {
            config = config.with_hysteresis(h)?;
        }
        if self.reverse {
            config = config.reverse_acting();
        }
        Ok(config)
    }
}

/// Run the open-loop bump test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunBump {
    /// The host's number for it; a repeat is answered from the cache.
    pub id: u32,
    /// The output before and after.
    pub rest: f32,
    /// The bump's size.
    pub size: f32,
    /// Samples of the bump.
    pub samples: u32,
    /// The measurement must stay within `[low, high]`.
    pub band: [f32; 2],
}

impl RunBump {
    /// The test's configuration on a device with `limits`.
    ///
    /// # Errors
    /// What [`BumpConfig`]'s builders refuse.
    pub fn config(&self, limits: OutputLimits) -> Result<BumpConfig, ExperimentError> {
        let config = BumpConfig::new(limits, self.rest, self.size, self.samples)?;
        let [low, high] = self.band;
        if low.is_finite() || high.is_finite() {
            return config.with_safety_band(low, high);
        }
        Ok(config)
    }
}

/// How an experiment ended.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ExperimentOutcome {
    /// The relay settled: its estimate.
    Relay(RelayEstimate),
    /// The bump ran all its samples.
    Bump,
    /// It stopped early ([`Abort::code`]).
    Aborted(u8),
}

/// [`RelayResult`] on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelayEstimate {
    /// `Ku`.
    pub ultimate_gain: f32,
    /// `Pu` in samples.
    pub period_samples: f32,
    /// The last oscillation's phase (degrees).
    pub phase_deg: f32,
    /// The operating point.
    pub centre: f32,
    /// The hysteresis in force.
    pub hysteresis: f32,
    /// The measurement's half peak-to-peak over the measured periods.
    pub amplitude: f32,
    /// The last oscillation's lead (samples).
    pub lead: f32,
    /// Oscillations measured.
    pub trials: u8,
}

impl From<RelayResult> for RelayEstimate {
    fn from(r: RelayResult) -> Self {
        Self {
            ultimate_gain: r.ultimate_gain,
            period_samples: r.period_samples,
            phase_deg: r.phase_deg,
            centre: r.centre,
            hysteresis: r.hysteresis,
            amplitude: r.amplitude,
            lead: r.lead,
            trials: r.trials,
        }
    }
}

impl ExperimentOutcome {
    /// An abort on the wire.
    pub const fn aborted(why: Abort) -> Self {
        Self::Aborted(why.code())
    }
}

/// The end of experiment `id`: its outcome, after `samples` recorded
/// samples in chunks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentDone {
    /// The experiment.
    pub id: u32,
    /// Answered from the cache.
    pub cached: bool,
    /// Samples the experiment ran.
    pub ran: u32,
    /// Samples recorded and sent (the last ones, as many as the device
    /// holds).
    pub samples: u32,
    /// How it ended.
    pub outcome: ExperimentOutcome,
}
