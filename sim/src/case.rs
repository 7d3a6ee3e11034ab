//! Which gains a tuner moves: the paper's two parameterisations.

use pid_core::{ConfigError, Gains};

/// The tuned parameters (the paper's Case 1 and Case 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Case {
    /// Two free parameters `(Kp, τI)`, `τD = 2τI/3`.
    One,
    /// Three free parameters `(Kp, τI, τD)`.
    Two,
}

impl Case {
    /// From the CLI's number.
    pub fn from_number(n: u8) -> Option<Self> {
        match n {
            1 => Some(Self::One),
            2 => Some(Self::Two),
            _ => None,
        }
    }

    /// 1 or 2.
    pub fn number(self) -> u8 {
        match self {
            Self::One => 1,
            Self::Two => 2,
        }
    }

    /// Number of tuned parameters.
    pub fn dims(self) -> usize {
        match self {
            Self::One => 2,
            Self::Two => 3,
        }
    }

    /// The gains of an action: Case 1 ignores `td` and couples `τD = 2τI/3`.
    ///
    /// # Errors
    /// Non-finite or negative values.
    ///
    /// ```
    /// use sim::Case;
    /// let g = Case::One.gains(2.0, 9.0, 123.0)?;
    /// assert_eq!(g.td(), 6.0);
    /// # Ok::<(), pid_core::ConfigError>(())
    /// ```
    pub fn gains(self, kp: f32, ti: f32, td: f32) -> Result<Gains, ConfigError> {
        match self {
            Self::One => Gains::new(kp, ti, 2.0 * ti / 3.0),
            Self::Two => Gains::new(kp, ti, td),
        }
    }
}
