//! Actuator saturation limits.

use crate::error::{ConfigError, Param};

/// Output limits `u_min < u_max` of the actuator (paper eq. 3).
///
/// ```
/// use pid_core::OutputLimits;
/// let l = OutputLimits::new(-20.0, 100.0)?;
/// assert_eq!(l.clamp(150.0), 100.0);
/// assert!(OutputLimits::new(1.0, 1.0).is_err());
/// # Ok::<(), pid_core::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputLimits {
    min: f32,
    max: f32,
}

impl OutputLimits {
    /// Validates and builds the limits.
    ///
    /// # Errors
    /// [`ConfigError::NonFinite`] for a NaN or infinite bound,
    /// [`ConfigError::EmptyOutputRange`] when `min >= max`.
    pub const fn new(min: f32, max: f32) -> Result<Self, ConfigError> {
        if !min.is_finite() {
            return Err(ConfigError::NonFinite(Param::OutputMin));
        }
        if !max.is_finite() {
            return Err(ConfigError::NonFinite(Param::OutputMax));
        }
        Self::of_finite(min, max)
    }

    /// [`OutputLimits::new`] for finite bounds (the table reader's, which
    /// checks every number finite at once).
    pub(crate) const fn of_finite(min: f32, max: f32) -> Result<Self, ConfigError> {
        if min >= max {
            return Err(ConfigError::EmptyOutputRange);
        }
        Ok(Self { min, max })
    }

    /// Lower limit.
    ///
    /// ```
    /// # use pid_core::OutputLimits;
    /// assert_eq!(OutputLimits::new(0.0, 100.0)?.min(), 0.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub const fn min(&self) -> f32 {
        self.min
    }

    /// Upper limit.
    ///
    /// ```
    /// # use pid_core::OutputLimits;
    /// assert_eq!(OutputLimits::new(0.0, 100.0)?.max(), 100.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub const fn max(&self) -> f32 {
        self.max
    }

    /// Saturates `value` into `[min, max]`. NaN maps to `min`, so the result
    /// is always finite. (`f32::clamp` would pass NaN through.)
    ///
    /// ```
    /// # use pid_core::OutputLimits;
    /// let l = OutputLimits::new(0.0, 100.0)?;
    /// assert_eq!(l.clamp(-3.0), 0.0);
    /// assert_eq!(l.clamp(f32::NAN), 0.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn clamp(&self, value: f32) -> f32 {
        value.max(self.min).min(self.max)
    }

    /// Saturates a finite `value` with two compares, where
    /// [`OutputLimits::clamp`] also handles NaN (and on a Cortex-M4 calls
    /// `fmaxf`/`fminf`).
    pub(crate) const fn saturate(&self, value: f32) -> f32 {
        if value > self.max {
            self.max
        } else if value < self.min {
            self.min
        } else {
            value
        }
    }

    /// Whether `value` lies in `[min, max]`.
    ///
    /// ```
    /// # use pid_core::OutputLimits;
    /// assert!(OutputLimits::new(0.0, 1.0)?.contains(0.5));
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub const fn contains(&self, value: f32) -> bool {
        value >= self.min && value <= self.max
    }
}
