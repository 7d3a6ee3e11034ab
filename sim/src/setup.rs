//! The paper's experiment settings (SPEC §4, §5, §8) in one place.

use pid_core::{ConfigError, Gains, OutputLimits, ParamRanges};

/// The paper's baseline PID `(Kp0, τI0, τD0)`.
pub const PAPER_BASELINE: [f32; 3] = [4.56, 8.85, 5.90];

/// The paper's `R_bmk`, also the MSE threshold of its stability heuristic.
pub const PAPER_BENCHMARK: f32 = 15.0;

/// The paper's tuning ranges: `Kp ∈ [0,10]`, `τI ∈ [0,15]`, `τD ∈ [0,10]`.
pub const PAPER_RANGES: ParamRanges = ParamRanges::PAPER;

/// The paper's baseline as [`Gains`].
pub fn paper_baseline() -> Gains {
    let [kp, ti, td] = PAPER_BASELINE;
    // The constants are finite and positive.
    Gains::new(kp, ti, td).unwrap_or_else(|_| unreachable!("constant baseline is valid"))
}

/// The paper's two tuning cases (SPEC §8.1, §8.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Case {
    /// Two free parameters `(Kp, τI)`, `τD = 2τI/3`, `u ∈ [0, 100]`.
    One,
    /// Three free parameters `(Kp, τI, τD)`, `u ∈ [−20, 100]`.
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

    /// Output limits of the case.
    pub fn limits(self) -> OutputLimits {
        let (min, max) = match self {
            Self::One => (0.0, 100.0),
            Self::Two => (-20.0, 100.0),
        };
        OutputLimits::new(min, max).unwrap_or_else(|_| unreachable!("constant limits are valid"))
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
