//! What a relay experiment does: around which output, how far, within which
//! band, for how long.

use crate::ExperimentError;
use pid_core::OutputLimits;

/// A validated relay experiment: the output switches between
/// `bias ± amplitude` as the measurement crosses the operating point, with
/// a hysteresis.
///
/// ```
/// use commission_core::{ExperimentError, RelayConfig};
/// use pid_core::OutputLimits;
/// let limits = OutputLimits::new(0.0, 100.0)?;
/// let relay = RelayConfig::new(limits, 40.0, 10.0)?.with_hysteresis(0.2)?;
/// assert_eq!(relay.amplitude(), 10.0);
/// // 40 + 70 leaves the limits.
/// assert_eq!(RelayConfig::new(limits, 40.0, 70.0).err(), Some(ExperimentError::OutsideLimits));
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelayConfig {
    limits: OutputLimits,
    bias: f32,
    amplitude: f32,
    hysteresis: Option<f32>,
    settle: u32,
    listen: u32,
    band: [f32; 2],
    budget: u32,
    rest: f32,
    reverse: bool,
}

/// Samples at the bias before the relay starts, by default: the operating
/// point and the noise band are measured there.
pub const DEFAULT_LISTEN: u32 = 32;

/// Samples in all, by default.
pub const DEFAULT_BUDGET: u32 = 4096;

/// The most samples in all a relay may be given: 2²² (70 minutes at 1 kHz,
/// 48 days at 1 Hz; an oscillation settles within ten of its periods). A
/// request of `u32::MAX` samples kept a device, and the fuzzed wire server,
/// in the experiment for good: one fuzz input ran 10⁸ samples in 104 s.
pub const MAX_BUDGET: u32 = 1 << 22;

/// The hysteresis in noise standard deviations, when it is measured:
/// three keep a Gaussian measurement from switching the relay back within
/// a sample more than once in ~700.
pub const HYSTERESIS_SIGMAS: f32 = 3.0;

impl RelayConfig {
    /// `bias ± amplitude` within `limits`; the rest value is `bias`, the
    /// hysteresis measured ([`HYSTERESIS_SIGMAS`] noise deviations) over
    /// [`DEFAULT_LISTEN`] samples, no safety band, [`DEFAULT_BUDGET`]
    /// samples.
    ///
    /// # Errors
    /// [`ExperimentError::NonFinite`], [`ExperimentError::Amplitude`] (not
    /// > 0), [`ExperimentError::OutsideLimits`].
    pub const fn new(
        limits: OutputLimits,
        bias: f32,
        amplitude: f32,
    ) -> Result<Self, ExperimentError> {
        if !bias.is_finite() || !amplitude.is_finite() {
            return Err(ExperimentError::NonFinite);
        }
        if amplitude <= 0.0 {
            return Err(ExperimentError::Amplitude);
        }
        if !limits.contains(bias + amplitude) || !limits.contains(bias - amplitude) {
            return Err(ExperimentError::OutsideLimits);
        }
        Ok(Self {
            limits,
            bias,
            amplitude,
            hysteresis: None,
            settle: 0,
            listen: DEFAULT_LISTEN,
            band: [f32::NEG_INFINITY, f32::INFINITY],
            budget: DEFAULT_BUDGET,
            rest: bias,
            reverse: false,
        })
    }

    /// A fixed hysteresis, in the measurement's units (0: none).
    ///
    /// # Errors
    /// [`ExperimentError::NonFinite`], [`ExperimentError::Hysteresis`].
    pub const fn with_hysteresis(mut self, hysteresis: f32) -> Result<Self, ExperimentError> {
        if !hysteresis.is_finite() {
            return Err(ExperimentError::NonFinite);
        }
        if hysteresis < 0.0 {
            return Err(ExperimentError::Hysteresis);
        }
        self.hysteresis = Some(hysteresis);
        Ok(self)
    }

    /// Samples at the bias before listening, for the process to come to
    /// rest at the operating point (not recorded; counted in the budget).
    pub const fn with_settle(mut self, samples: u32) -> Self {
        self.settle = samples;
        self
    }

    /// Samples at the bias before the relay starts (the operating point is
    /// their mean, the measured hysteresis from their spread); 0 takes the
    /// first measurement as the operating point.
    pub const fn with_listen(mut self, samples: u32) -> Self {
        self.listen = samples;
        self
    }

    /// The measurement must stay within `[low, high]`, else the experiment
    /// stops.
    ///
    /// # Errors
    /// [`ExperimentError::Band`] for `low ≥ high` or NaN.
    pub const fn with_safety_band(mut self, low: f32, high: f32) -> Result<Self, ExperimentError> {
        match crate::error::band(low, high) {
            Ok(band) => {
                self.band = band;
                Ok(self)
            }
            Err(e) => Err(e),
        }
    }

    /// Samples in all, settling and listening included, before an
    /// oscillation that has not settled stops the experiment.
    ///
    /// # Errors
    /// [`ExperimentError::Samples`] for fewer than 16 or more than
    /// [`MAX_BUDGET`].
    pub const fn with_budget(mut self, samples: u32) -> Result<Self, ExperimentError> {
        if samples < 16 || samples > MAX_BUDGET {
            return Err(ExperimentError::Samples);
        }
        self.budget = samples;
        Ok(self)
    }

    /// The output at the end and after an abort.
    ///
    /// # Errors
    /// [`ExperimentError::NonFinite`], [`ExperimentError::OutsideLimits`].
    pub const fn with_rest_output(mut self, rest: f32) -> Result<Self, ExperimentError> {
        if !rest.is_finite() {
            return Err(ExperimentError::NonFinite);
        }
        if !self.limits.contains(rest) {
            return Err(ExperimentError::OutsideLimits);
        }
        self.rest = rest;
        Ok(self)
    }

    /// For a process whose measurement falls as the output rises: the
    /// relay goes high when the measurement is above the operating point.
    pub const fn reverse_acting(mut self) -> Self {
        self.reverse = true;
        self
    }

    /// The output limits.
    pub const fn limits(&self) -> OutputLimits {
        self.limits
    }

    /// The output the relay switches around.
    pub const fn bias(&self) -> f32 {
        self.bias
    }

    /// How far from the bias the relay switches.
    pub const fn amplitude(&self) -> f32 {
        self.amplitude
    }

    /// The fixed hysteresis; `None`: measured.
    pub const fn hysteresis(&self) -> Option<f32> {
        self.hysteresis
    }

    /// Samples of settling before listening.
    pub const fn settle(&self) -> u32 {
        self.settle
    }

    /// Samples of listening.
    pub const fn listen(&self) -> u32 {
        self.listen
    }

    /// The safety band.
    pub const fn safety_band(&self) -> [f32; 2] {
        self.band
    }

    /// Samples in all.
    pub const fn budget(&self) -> u32 {
        self.budget
    }

    /// The output at the end and after an abort.
    pub const fn rest_output(&self) -> f32 {
        self.rest
    }

    /// Whether the process is reverse acting.
    pub const fn is_reverse_acting(&self) -> bool {
        self.reverse
    }
}
