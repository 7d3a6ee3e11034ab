//! The open-loop bump test: a step of the output from rest, held for a
//! number of samples, whose record an identification fits.

use crate::{Abort, ExperimentError, Progress, Ring, Sample};
use pid_core::OutputLimits;

/// A validated bump test: the output goes from `rest` to `rest + size` for
/// `samples` samples, then back.
///
/// ```
/// use commission_core::{Bump, BumpConfig, Progress};
/// use pid_core::OutputLimits;
/// let config = BumpConfig::new(OutputLimits::new(0.0, 100.0)?, 20.0, 10.0, 3)?;
/// let (mut y, mut u) = ([0.0; 8], [0.0; 8]);
/// let mut bump = Bump::new(&config, &mut y, &mut u)?;
/// assert_eq!(bump.update(0.0).output, 30.0);
/// assert_eq!(bump.update(0.1).output, 30.0);
/// let last = bump.update(0.3);
/// assert_eq!((last.output, last.progress), (20.0, Progress::Done(3)));
/// assert_eq!(bump.record().iter().map(|(y, _)| y).collect::<Vec<_>>(), [0.0, 0.1, 0.3]);
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BumpConfig {
    rest: f32,
    size: f32,
    samples: u32,
    band: [f32; 2],
}

impl BumpConfig {
    /// A bump of `size` from `rest` for `samples` samples, both outputs
    /// within `limits`; no safety band.
    ///
    /// # Errors
    /// [`ExperimentError::NonFinite`], [`ExperimentError::Amplitude`] (size
    /// 0), [`ExperimentError::OutsideLimits`], [`ExperimentError::Samples`]
    /// (0 samples).
    pub const fn new(
        limits: OutputLimits,
        rest: f32,
        size: f32,
        samples: u32,
    ) -> Result<Self, ExperimentError> {
        if !rest.is_finite() || !size.is_finite() {
            return Err(ExperimentError::NonFinite);
        }
        if size == 0.0 {
            return Err(ExperimentError::Amplitude);
        }
        if !limits.contains(rest) || !limits.contains(rest + size) {
            return Err(ExperimentError::OutsideLimits);
        }
        if samples == 0 {
            return Err(ExperimentError::Samples);
        }
        Ok(Self {
            rest,
            size,
            samples,
            band: [f32::NEG_INFINITY, f32::INFINITY],
        })
    }

    /// The measurement must stay within `[low, high]`, else the test stops.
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

    /// The output before and after the bump.
    pub const fn rest_output(&self) -> f32 {
        self.rest
    }

    /// The bump's size.
    pub const fn size(&self) -> f32 {
        self.size
    }

    /// Samples of the bump.
    pub const fn samples(&self) -> u32 {
        self.samples
    }
}

/// A bump test recording into buffers the caller lends.
#[derive(Debug)]
pub struct Bump<'a> {
    config: &'a BumpConfig,
    samples: u32,
    record: Ring<'a>,
    outcome: Option<Progress<u32>>,
}

impl<'a> Bump<'a> {
    /// A bump test of `config`, not started, recording into `y` and `u`.
    ///
    /// # Errors
    /// [`ExperimentError::Samples`] when the buffers cannot hold the bump.
    pub fn new(
        config: &'a BumpConfig,
        y: &'a mut [f32],
        u: &'a mut [f32],
    ) -> Result<Self, ExperimentError> {
        let record = Ring::new(y, u);
        if config.samples as usize > record.capacity() {
            return Err(ExperimentError::Samples);
        }
        Ok(Self {
            config,
            samples: 0,
            record,
            outcome: None,
        })
    }

    /// The samples so far, `(y, u)`.
    pub const fn record(&self) -> &Ring<'a> {
        &self.record
    }

    /// One sample: `measurement` is `y_n`; the output is `u_n`. Ends with
    /// [`Progress::Done`] holding the samples recorded.
    pub fn update(&mut self, measurement: f32) -> Sample<u32> {
        let rest = self.config.rest;
        if let Some(progress) = self.outcome {
            return Sample {
                output: rest,
                progress,
            };
        }
        let [low, high] = self.config.band;
        let abort = if !measurement.is_finite() {
            Some(Abort::NonFinite)
        } else if !(low..=high).contains(&measurement) {
            Some(Abort::OutOfBand)
        } else {
            None
        };
        if let Some(why) = abort {
            self.outcome = Some(Progress::Aborted(why));
            return Sample {
                output: rest,
                progress: Progress::Aborted(why),
            };
        }
        let bumped = rest + self.config.size;
        self.record.push(measurement, bumped);
        self.samples = self.samples.saturating_add(1);
        if self.samples >= self.config.samples {
            self.outcome = Some(Progress::Done(self.samples));
            return Sample {
                output: rest,
                progress: Progress::Done(self.samples),
            };
        }
        Sample {
            output: bumped,
            progress: Progress::Running,
        }
    }
}
