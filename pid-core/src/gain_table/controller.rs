//! The controller's form beyond its gains, as a version 3 table carries it.

/// How the law turns the gains into an output, beyond the gains themselves:
/// the proportional setpoint weight `b` and the derivative filter's time
/// constant `τf` (SEMANTICS §3). [`ControllerSettings::PLAIN`] — `b = 1`, no
/// filter — is the paper's law; a table of any other form is written as
/// version 3, which older readers refuse rather than run without it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ControllerSettings {
    /// `b` of `P = Kp·(b·r − y)`, in `[0, 1]`.
    pub setpoint_weight: f32,
    /// `τf` in seconds of the first-order filter on the derivative term
    /// (`0` = none).
    pub derivative_filter: f32,
}

impl ControllerSettings {
    /// The plain law: `b = 1`, no derivative filter.
    pub const PLAIN: Self = Self {
        setpoint_weight: 1.0,
        derivative_filter: 0.0,
    };

    /// Whether this is [`ControllerSettings::PLAIN`].
    pub fn is_plain(&self) -> bool {
        *self == Self::PLAIN
    }

    /// `0 ≤ b ≤ 1` and `τf ≥ 0`, both finite (false for NaN), and a filter
    /// pole `τf/(τf+Δt)` that is finite at `sample_time`.
    #[cfg(feature = "controller-form")]
    pub(crate) fn is_valid(&self, sample_time: f32) -> bool {
        let b = self.setpoint_weight;
        let tf = self.derivative_filter;
        (0.0..=1.0).contains(&b)
            && tf >= 0.0
            && tf.is_finite()
            && (tf / (tf + sample_time)).is_finite()
    }
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self::PLAIN
    }
}
