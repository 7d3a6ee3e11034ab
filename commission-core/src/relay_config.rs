//! What the device's relay does: which outputs, switched around which
//! measurement, for how long, recording which samples, within which band.

use crate::ExperimentError;
use pid_core::OutputLimits;

/// A relay run on the device: the output is `bias + amplitude` or
/// `bias − amplitude`, switched as the measurement (judged `lead` samples
/// ahead) leaves `centre ± hysteresis`, for `samples` samples, the record
/// kept from sample `record_from` on; then the rest output.
///
/// Of amplitude 0 it is a hold: a **bump** from rest to `bias` (or, at
/// the bias, a record of the operating point and its noise). The host
/// measures the oscillation and locks its phase ([`crate::Oscillation`],
/// [`crate::PhaseLock`]): the device only switches and records, which is
/// what keeps it small.
///
/// Configuration is data (it arrives over the link);
/// [`check`](Self::check) validates it against the device's limits, and
/// [`crate::Relay::new`] runs only a checked one.
///
/// ```
/// use commission_core::{ExperimentError, RelayConfig};
/// use pid_core::OutputLimits;
/// let limits = OutputLimits::new(0.0, 100.0)?;
/// let relay = RelayConfig::new(40.0, 10.0, 4096).around(12.5, 0.2);
/// assert_eq!(relay.check(limits), Ok(()));
/// // 40 + 70 leaves the limits.
/// assert_eq!(RelayConfig::new(40.0, 70.0, 4096).check(limits), Err(ExperimentError::OutsideLimits));
/// // A bump of 30 from rest 20, for 512 samples.
/// assert_eq!(RelayConfig::bump(20.0, 30.0, 512).check(limits), Ok(()));
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelayConfig {
    bias: f32,
    amplitude: f32,
    centre: f32,
    hysteresis: f32,
    lead: f32,
    samples: u32,
    record_from: u32,
    band: [f32; 2],
    rest: f32,
    reverse: bool,
}

/// The most samples a relay may run: 2²² (70 minutes at 1 kHz, 48 days at
/// 1 Hz). A request of `u32::MAX` samples kept a device, and the fuzzed
/// wire server, in the experiment for good: one fuzz input ran 10⁸ samples
/// in 104 s.
pub const MAX_BUDGET: u32 = 1 << 22;

/// The lead stays within this many samples either way.
pub const MAX_LEAD: f32 = 2.0;

/// Bytes of [`RelayConfig::to_bytes`].
pub const RELAY_CONFIG_LEN: usize = 41;

impl RelayConfig {
    /// `bias ± amplitude` for `samples` samples, switched around 0 without
    /// hysteresis or lead, everything recorded, no safety band, the rest
    /// output `bias`.
    pub const fn new(bias: f32, amplitude: f32, samples: u32) -> Self {
        Self {
            bias,
            amplitude,
            centre: 0.0,
            hysteresis: 0.0,
            lead: 0.0,
            samples,
            record_from: 0,
            band: [f32::NEG_INFINITY, f32::INFINITY],
            rest: bias,
            reverse: false,
        }
    }

    /// The output held at `rest + size` for `samples` samples, then `rest`:
    /// a bump test from rest.
    pub const fn bump(rest: f32, size: f32, samples: u32) -> Self {
        Self::new(rest + size, 0.0, samples).with_rest_output(rest)
    }

    /// Switched as the measurement leaves `centre ± hysteresis`.
    pub const fn around(mut self, centre: f32, hysteresis: f32) -> Self {
        self.centre = centre;
        self.hysteresis = hysteresis;
        self
    }

    /// The switch judges the measurement `lead` samples ahead, extrapolated
    /// from the last two (`y + lead·(y − y_prev)`): the host's handle on
    /// the oscillation's phase.
    pub const fn with_lead(mut self, lead: f32) -> Self {
        self.lead = lead;
        self
    }

    /// Records samples `from ..` (as many as the buffers hold): the last
    /// ones of a long run, or all of a short one from rest.
    pub const fn recording_from(mut self, from: u32) -> Self {
        self.record_from = from;
        self
    }

    /// The measurement must stay within `[low, high]`, else the relay
    /// stops.
    pub const fn with_safety_band(mut self, low: f32, high: f32) -> Self {
        self.band = [low, high];
        self
    }

    /// The output at the end and after an abort.
    pub const fn with_rest_output(mut self, rest: f32) -> Self {
        self.rest = rest;
        self
    }

    /// For a process whose measurement falls as the output rises: the
    /// relay goes high when the measurement is above the centre.
    pub const fn reverse_acting(mut self) -> Self {
        self.reverse = true;
        self
    }

    /// Whether the device can run it with output `limits`.
    ///
    /// # Errors
    /// [`ExperimentError::NonFinite`] (any value but the band's ends),
    /// [`ExperimentError::Amplitude`] (negative),
    /// [`ExperimentError::OutsideLimits`] (`bias ± amplitude` or the rest
    /// output), [`ExperimentError::Hysteresis`] (negative),
    /// [`ExperimentError::Lead`] (beyond [`MAX_LEAD`]),
    /// [`ExperimentError::Band`] (empty), [`ExperimentError::Samples`] (0,
    /// beyond [`MAX_BUDGET`], or nothing recorded).
    pub fn check(&self, limits: OutputLimits) -> Result<(), ExperimentError> {
        let values = [
            self.bias,
            self.amplitude,
            self.centre,
            self.hysteresis,
            self.lead,
            self.rest,
        ];
        if !values.iter().all(|v| v.is_finite()) {
            return Err(ExperimentError::NonFinite);
        }
        if self.amplitude < 0.0 {
            return Err(ExperimentError::Amplitude);
        }
        let outputs = [
            self.bias + self.amplitude,
            self.bias - self.amplitude,
            self.rest,
        ];
        if !outputs.iter().all(|&u| limits.contains(u)) {
            return Err(ExperimentError::OutsideLimits);
        }
        if self.hysteresis < 0.0 {
            return Err(ExperimentError::Hysteresis);
        }
        if self.lead.abs() > MAX_LEAD {
            return Err(ExperimentError::Lead);
        }
        let [low, high] = self.band;
        crate::error::band(low, high)?;
        if self.samples == 0 || self.samples > MAX_BUDGET || self.record_from >= self.samples {
            return Err(ExperimentError::Samples);
        }
        Ok(())
    }

    /// The configuration as bytes, for a link: ten little-endian words
    /// (`bias`, `amplitude`, `centre`, `hysteresis`, `lead` as `f32`;
    /// `samples`, `record_from` as `u32`; the band's ends and the rest
    /// output as `f32`), then `reverse` as 0 or 1.
    ///
    /// Written out rather than derived with `serde`: a device reading the
    /// ten fields through `serde` and `postcard` paid ~0.9 KB more flash
    /// than one reading these bytes (docs/BENCHMARKS.md, "The episode
    /// server").
    pub fn to_bytes(&self) -> [u8; RELAY_CONFIG_LEN] {
        let [low, high] = self.band;
        let words = [
            self.bias.to_bits(),
            self.amplitude.to_bits(),
            self.centre.to_bits(),
            self.hysteresis.to_bits(),
            self.lead.to_bits(),
            self.samples,
            self.record_from,
            low.to_bits(),
            high.to_bits(),
            self.rest.to_bits(),
        ];
        let mut bytes = [0u8; RELAY_CONFIG_LEN];
        for (chunk, word) in bytes.chunks_exact_mut(4).zip(words) {
            chunk.copy_from_slice(&word.to_le_bytes());
        }
        if let Some(last) = bytes.last_mut() {
            *last = u8::from(self.reverse);
        }
        bytes
    }

    /// [`to_bytes`](Self::to_bytes) read back; `None` for another length or
    /// a last byte other than 0 or 1. (The values are checked by
    /// [`check`](Self::check).)
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        let (body, &[reverse]) = bytes.split_last_chunk::<1>()?;
        if body.len() != RELAY_CONFIG_LEN - 1 || reverse > 1 {
            return None;
        }
        let mut words = [0u32; 10];
        for (word, chunk) in words.iter_mut().zip(body.chunks_exact(4)) {
            *word = u32::from_le_bytes(chunk.try_into().ok()?);
        }
        let [
            bias,
            amplitude,
            centre,
            hysteresis,
            lead,
            samples,
            record_from,
            low,
            high,
            rest,
        ] = words;
        Some(Self {
            bias: f32::from_bits(bias),
            amplitude: f32::from_bits(amplitude),
            centre: f32::from_bits(centre),
            hysteresis: f32::from_bits(hysteresis),
            lead: f32::from_bits(lead),
            samples,
            record_from,
            band: [f32::from_bits(low), f32::from_bits(high)],
            rest: f32::from_bits(rest),
            reverse: reverse == 1,
        })
    }

    /// The output the relay switches around.
    pub const fn bias(&self) -> f32 {
        self.bias
    }

    /// How far from the bias it switches.
    pub const fn amplitude(&self) -> f32 {
        self.amplitude
    }

    /// The measurement it switches around.
    pub const fn centre(&self) -> f32 {
        self.centre
    }

    /// The hysteresis.
    pub const fn hysteresis(&self) -> f32 {
        self.hysteresis
    }

    /// How far ahead the switch judges the measurement (samples).
    pub const fn lead(&self) -> f32 {
        self.lead
    }

    /// Samples it runs.
    pub const fn samples(&self) -> u32 {
        self.samples
    }

    /// The first sample recorded.
    pub const fn record_from(&self) -> u32 {
        self.record_from
    }

    /// The safety band.
    pub const fn safety_band(&self) -> [f32; 2] {
        self.band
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
