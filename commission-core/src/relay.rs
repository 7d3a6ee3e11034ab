//! The device's relay, one call per sample.

use crate::{Abort, ExperimentError, Progress, RelayConfig, Sample};
use pid_core::OutputLimits;

/// A relay run on the device, recording into buffers the caller lends:
/// sample `n` (counted from 0) lands at `n − record_from` while it fits.
///
/// Each [`update`](Self::update) takes the sample's measurement and gives
/// the output to apply: `bias ± amplitude` for the configured samples,
/// then the rest output with [`Progress::Done`] (the samples recorded).
/// A measurement that is not finite or leaves the safety band stops it:
/// the rest output, [`Progress::Aborted`], and so on every call after.
/// Every output lies within the limits, whatever the measurements.
///
/// ```
/// use commission_core::{Progress, Relay, RelayConfig};
/// use pid_core::OutputLimits;
/// // Around y = 1 with hysteresis 0.1, for 4 samples.
/// let config = RelayConfig::new(0.0, 0.5, 4).around(1.0, 0.1);
/// let (mut y, mut u) = ([0.0; 4], [0.0; 4]);
/// let mut relay = Relay::new(&config, OutputLimits::new(-1.0, 1.0)?, &mut y, &mut u)?;
/// let outputs: Vec<f32> = [0.5, 1.2, 1.05, 0.8].iter().map(|&m| relay.update(m).output).collect();
/// assert_eq!(outputs, [0.5, -0.5, -0.5, 0.5]);
/// let end = relay.update(1.0);
/// assert_eq!((end.output, end.progress), (0.0, Progress::Done(4)));
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Relay<'a> {
    config: &'a RelayConfig,
    // The two outputs, computed as the check computed them, so within the
    // limits (a clamp would cost the device `fminf` and `fmaxf` for
    // nothing).
    high_output: f32,
    low_output: f32,
    high: bool,
    previous: Option<f32>,
    ran: u32,
    y: &'a mut [f32],
    u: &'a mut [f32],
    ended: Option<Progress<u32>>,
}

impl<'a> Relay<'a> {
    /// The relay of `config` on a device with output `limits`, recording
    /// into `y` and `u`; it starts high.
    ///
    /// # Errors
    /// What [`RelayConfig::check`] refuses.
    pub fn new(
        config: &'a RelayConfig,
        limits: OutputLimits,
        y: &'a mut [f32],
        u: &'a mut [f32],
    ) -> Result<Self, ExperimentError> {
        config.check(limits)?;
        Ok(Self {
            config,
            high_output: config.bias() + config.amplitude(),
            low_output: config.bias() - config.amplitude(),
            high: true,
            previous: None,
            ran: 0,
            y,
            u,
            ended: None,
        })
    }

    /// The samples recorded so far.
    pub fn recorded(&self) -> usize {
        let held = self.y.len().min(self.u.len());
        (self.ran.saturating_sub(self.config.record_from()) as usize).min(held)
    }

    /// One sample: `measurement` is `y_n`; the output is `u_n`.
    pub fn update(&mut self, measurement: f32) -> Sample<u32> {
        if let Some(progress) = self.ended {
            return self.rest(progress);
        }
        let c = self.config;
        let [low, high] = c.safety_band();
        let why = if !measurement.is_finite() {
            Some(Abort::NonFinite)
        } else if !(low..=high).contains(&measurement) {
            Some(Abort::OutOfBand)
        } else {
            None
        };
        if let Some(why) = why {
            return self.finish(Progress::Aborted(why));
        }
        if self.ran >= c.samples() {
            let recorded = u32::try_from(self.recorded()).unwrap_or(u32::MAX);
            return self.finish(Progress::Done(recorded));
        }
        let previous = self.previous.unwrap_or(measurement);
        self.previous = Some(measurement);
        let mut above = measurement + c.lead() * (measurement - previous) - c.centre();
        if c.is_reverse_acting() {
            above = -above;
        }
        if above > c.hysteresis() {
            self.high = false;
        } else if above < -c.hysteresis() {
            self.high = true;
        }
        let output = if self.high {
            self.high_output
        } else {
            self.low_output
        };
        let at = self.ran.checked_sub(c.record_from()).map(|n| n as usize);
        if let Some(at) = at
            && let (Some(y), Some(u)) = (self.y.get_mut(at), self.u.get_mut(at))
        {
            *y = measurement;
            *u = output;
        }
        self.ran = self.ran.saturating_add(1);
        Sample {
            output,
            progress: Progress::Running,
        }
    }

    /// Samples run so far.
    pub const fn ran(&self) -> u32 {
        self.ran
    }

    fn finish(&mut self, progress: Progress<u32>) -> Sample<u32> {
        self.ended = Some(progress);
        self.rest(progress)
    }

    fn rest(&self, progress: Progress<u32>) -> Sample<u32> {
        Sample {
            output: self.config.rest_output(),
            progress,
        }
    }
}
