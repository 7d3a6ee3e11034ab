//! The three tuning parameters of the position-form PID.

use crate::error::{ConfigError, Param, non_negative};

/// PID parameters in the paper's (ISA standard) form: `Kp`, integral time
/// `τI` and derivative time `τD`, both in seconds.
///
/// `τI = 0` means *no integral action*, not a division by zero. The fields
/// are private so that a `Gains` value is always valid: finite and not
/// negative.
///
/// ```
/// use pid_core::Gains;
/// let g = Gains::new(4.56, 8.85, 5.90)?;
/// assert_eq!(g.kp(), 4.56);
/// assert!(Gains::new(-1.0, 8.85, 5.90).is_err());
/// assert!(Gains::new(1.0, f32::NAN, 0.0).is_err());
/// # Ok::<(), pid_core::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Gains {
    kp: f32,
    ti: f32,
    td: f32,
}

impl Gains {
    /// Validates and builds a gain set.
    ///
    /// # Errors
    /// [`ConfigError::NonFinite`] or [`ConfigError::Negative`] naming the
    /// first bad parameter.
    ///
    /// `const`, so that gains written into firmware are checked at compile
    /// time (`static` items evaluate it in the compiler).
    pub const fn new(kp: f32, ti: f32, td: f32) -> Result<Self, ConfigError> {
        // `?` is not available in a `const fn`.
        if let Err(e) = non_negative(kp, Param::Kp) {
            return Err(e);
        }
        if let Err(e) = non_negative(ti, Param::Ti) {
            return Err(e);
        }
        if let Err(e) = non_negative(td, Param::Td) {
            return Err(e);
        }
        Ok(Self { kp, ti, td })
    }

    /// Builds gains the caller has already proven finite and not negative
    /// (a checked table's values, or a convex combination of valid gains):
    /// the table reader would otherwise carry a second copy of the checks.
    pub(crate) const fn from_checked(kp: f32, ti: f32, td: f32) -> Self {
        Self { kp, ti, td }
    }

    /// Proportional gain `Kp`.
    ///
    /// ```
    /// # use pid_core::Gains;
    /// assert_eq!(Gains::new(2.0, 0.0, 0.0)?.kp(), 2.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub const fn kp(&self) -> f32 {
        self.kp
    }

    /// Integral time `τI` in seconds (`0` = no integral action).
    ///
    /// ```
    /// # use pid_core::Gains;
    /// assert_eq!(Gains::new(2.0, 8.0, 0.0)?.ti(), 8.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub const fn ti(&self) -> f32 {
        self.ti
    }

    /// Derivative time `τD` in seconds.
    ///
    /// ```
    /// # use pid_core::Gains;
    /// assert_eq!(Gains::new(2.0, 8.0, 3.0)?.td(), 3.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub const fn td(&self) -> f32 {
        self.td
    }
}
