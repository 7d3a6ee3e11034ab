//! The arithmetic of SEMANTICS §3 for one sample, generic over [`Lane`]: the
//! general law that [`crate::Pid`] runs on `f32` (saturation, manual mode,
//! rebase, the first sample) and [`crate::PidLanes`] on SIMD lanes. Written
//! once, so every lane computes what `Pid` computes, operation for operation.

// The lint guards integer overflow and does not flag `f32`; it cannot tell
// that `L: Lane` is `f32` arithmetic lane by lane (the trait's contract),
// which neither panics nor wraps.
#![allow(clippy::arithmetic_side_effects)]

use crate::error::{ConfigError, Param};
use crate::{Gains, Lane, PidConfig};

/// Coefficients of the discrete law derived from [`Gains`] and the
/// configuration, kept so that an update costs multiplications only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Coefficients<L> {
    pub(crate) kp: L,
    /// `Kp·Δt/τI`, 0 when `τI = 0`.
    pub(crate) ki: L,
    /// `(1 − pole)·Kp·τD/Δt`: the weight of the measurement change in `D`
    /// (`Kp·τD/Δt` without a filter).
    pub(crate) kd: L,
}

impl Coefficients<f32> {
    pub(crate) fn new(gains: Gains, config: &PidConfig) -> Result<Self, ConfigError> {
        let sample_time = config.sample_time();
        let kp = gains.kp();
        let ki = if gains.ti() == 0.0 {
            0.0
        } else {
            kp * sample_time / gains.ti()
        };
        let unfiltered_kd = kp * gains.td() / sample_time;
        // Valid gains can still overflow here (τI = 1e-40, τD = 1e38).
        if !ki.is_finite() {
            return Err(ConfigError::NonFinite(Param::Ti));
        }
        if !unfiltered_kd.is_finite() {
            return Err(ConfigError::NonFinite(Param::Td));
        }
        Ok(Self {
            kp,
            ki,
            kd: (1.0 - config.filter_pole()) * unfiltered_kd,
        })
    }
}

/// What the proportional term multiplies: `b·r − y` with feature
/// `controller-form`, else the error `r − y` itself, already computed for the
/// integral (so the plain law costs nothing more). With `b = 1` both are the
/// same bits: `1·r = r`.
#[inline(always)]
pub(crate) fn proportional_input<L: Lane>(
    config: &PidConfig,
    setpoint: L,
    measurement: L,
    error: L,
) -> L {
    if cfg!(feature = "controller-form") {
        L::splat(config.setpoint_weight()) * setpoint - measurement
    } else {
        error
    }
}

/// What evolves from sample to sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct State<L> {
    /// The integral term `I`, in output units.
    pub(crate) integral: L,
    pub(crate) previous_measurement: L,
    pub(crate) previous_derivative: L,
    /// The last output `u_{n−1}`.
    pub(crate) output: L,
}

impl<L: Lane> State<L> {
    /// At rest: zero integral, output `0` saturated into the limits.
    pub(crate) fn rest(config: &PidConfig) -> Self {
        let zero = L::splat(0.0);
        Self {
            integral: zero,
            previous_measurement: zero,
            previous_derivative: zero,
            output: L::splat(config.rest_output()),
        }
    }
}

/// The sample's result, before the caller commits it.
pub(crate) struct Step<L: Lane> {
    pub(crate) integral: L,
    pub(crate) derivative: L,
    /// Clamped into the limits.
    pub(crate) output: L,
    /// Inputs and terms finite: the sample may enter the state.
    pub(crate) finite: L::Mask,
}

/// The conditions a sample runs under. `fresh` and `rebase` are per lane (a
/// fault restarts one lane's derivative); manual mode is the operator's, for
/// every lane at once.
pub(crate) struct SampleConditions<L: Lane> {
    /// No previous measurement: `D` takes no difference (start, reset, fault).
    pub(crate) fresh: L::Mask,
    /// Set `I` so that the output is unchanged (`I = u_{n−1} − P − D`).
    pub(crate) rebase: L::Mask,
    /// The output holds; the law only tracks.
    pub(crate) manual: bool,
}

/// One sample of the law.
#[inline]
pub(crate) fn step<L: Lane>(
    coefficients: &Coefficients<L>,
    state: &State<L>,
    config: &PidConfig,
    conditions: &SampleConditions<L>,
    setpoint: L,
    measurement: L,
) -> Step<L> {
    let Coefficients { kp, ki, kd } = *coefficients;
    let zero = L::splat(0.0);
    let error = setpoint - measurement;
    let change = L::select(
        conditions.fresh,
        zero,
        state.previous_measurement - measurement,
    );
    // Without a filter the pole is 0 and `kd` is `Kp·τD/Δt`, so this is
    // exactly `kd·change`, with no branch.
    let derivative = L::splat(config.filter_pole()) * state.previous_derivative + kd * change;
    let proportional = kp * proportional_input(config, setpoint, measurement, error);
    let limits = config.limits();
    let (max, min) = (L::splat(limits.max()), L::splat(limits.min()));
    let (integral, output) = if conditions.manual {
        (state.integral, state.output)
    } else {
        let increment = ki * error;
        let integrated = state.integral + increment;
        let unsaturated = proportional + integrated + derivative;
        // SEMANTICS §3's sign-aware conditional integration: while the output
        // would saturate, the integral does not move further into
        // saturation, but may move out.
        let winds_up =
            (unsaturated.gt(max) & increment.gt(zero)) | (unsaturated.lt(min) & increment.lt(zero));
        let integral = L::select(winds_up, state.integral, integrated);
        // = P + (I + inc) + D, or P + I + D when the integral holds.
        let automatic = proportional + integral + derivative;
        // Tested for any lane first: a rebase is rare (after a manual spell,
        // a fault, a bumpless gain change), so the common case skips it.
        if L::any(conditions.rebase) {
            let rebased = state.output - proportional - derivative;
            (
                L::select(conditions.rebase, rebased, integral),
                L::select(conditions.rebase, state.output, automatic),
            )
        } else {
            (integral, automatic)
        }
    };
    // A fault is a non-finite input or state term: NaN or ±∞ in `e` (so in
    // `r` or `y`), the integral or the derivative, an overflow of either
    // included — what must not enter the state. `P` and the sum are not
    // state: finite terms whose sum overflows, or a `Kp·e` that does, make
    // `±∞`, which saturates like any output beyond the limits (the common
    // path of `Pid::update` sends it here, and the clamp below agrees).
    // Faulting on such a sum instead would repeat at every later sample
    // from the same state: a fault that sticks. (NaN in the sum needs a
    // non-finite term, so it is a fault.)
    let finite = error.is_finite() & integral.is_finite() & derivative.is_finite();
    let below_max = L::select(output.gt(max), max, output);
    Step {
        integral,
        derivative,
        output: L::select(below_max.lt(min), min, below_max),
        finite,
    }
}
