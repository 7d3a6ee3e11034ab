//! The tables of a loop file as they are written (serde): `[plant]` by
//! kind, `[loop]`, `[baseline]`, `[ranges]`, `[supervisor]`, `[tuning]`.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use sim::PlantModel;

/// `[plant]`: the process model, by kind.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlantSpec {
    /// `K e^(−θs)/(τs + 1)`.
    Fopdt {
        /// `K`.
        gain: f64,
        /// `τ` (s).
        time_constant: f64,
        /// `θ` (s), any real number ≥ 0.
        #[serde(default)]
        dead_time: f64,
    },
    /// `K e^(−θs)/((τ1 s + 1)(τ2 s + 1))`, or with `omega`, `zeta`:
    /// `K e^(−θs)/(s²/ω² + 2ζs/ω + 1)`.
    Sopdt {
        /// `K`.
        gain: f64,
        /// `[τ1, τ2]` (s).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        time_constants: Option<[f64; 2]>,
        /// `ω` (rad/s).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        omega: Option<f64>,
        /// `ζ`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        zeta: Option<f64>,
        /// `θ` (s).
        #[serde(default)]
        dead_time: f64,
    },
    /// `K e^(−θs)/(s(τs + 1))`.
    Integrating {
        /// Velocity gain `K`.
        gain: f64,
        /// Lag `τ` (s); 0 for a pure integrator.
        #[serde(default)]
        lag: f64,
        /// `θ` (s).
        #[serde(default)]
        dead_time: f64,
    },
    /// `num(s)/den(s) e^(−θs)`, coefficients highest power first.
    Tf {
        /// Numerator.
        num: Vec<f64>,
        /// Denominator.
        den: Vec<f64>,
        /// `θ` (s).
        #[serde(default)]
        dead_time: f64,
    },
}

impl PlantSpec {
    /// The continuous model.
    ///
    /// # Errors
    /// [`Error::Model`], or [`Error::Invalid`] for an SOPDT given neither or
    /// both of its forms.
    pub fn model(&self) -> Result<PlantModel> {
        Ok(match self {
            Self::Fopdt {
                gain,
                time_constant,
                dead_time,
            } => PlantModel::fopdt(*gain, *time_constant, *dead_time)?,
            Self::Sopdt {
                gain,
                time_constants,
                omega,
                zeta,
                dead_time,
            } => match (time_constants, omega, zeta) {
                (Some([t1, t2]), None, None) => PlantModel::sopdt(*gain, *t1, *t2, *dead_time)?,
                (None, Some(w), Some(z)) => PlantModel::oscillatory(*gain, *w, *z, *dead_time)?,
                _ => {
                    return Err(Error::invalid(
                        "key 'plant': an sopdt takes time_constants = [τ1, τ2], or omega and zeta",
                    ));
                }
            },
            Self::Integrating {
                gain,
                lag,
                dead_time,
            } => PlantModel::integrating(*gain, *lag, *dead_time)?,
            Self::Tf {
                num,
                den,
                dead_time,
            } => PlantModel::rational(num, den, *dead_time)?,
        })
    }
}

/// `direction` in `[loop]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DirectionSpec {
    /// From the sign of the plant's low-frequency gain.
    #[default]
    Auto,
    /// `u` up when `y` is below `r`.
    Direct,
    /// `u` up when `y` is above `r`.
    Reverse,
}

/// `[loop]`: the step test and the actuator.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopKeys {
    /// `Δt` (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_time: Option<f64>,
    /// Episode length `T` in samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u32>,
    /// Setpoint `r` of the step from rest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setpoint: Option<f32>,
    /// `[u_min, u_max]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_limits: Option<[f32; 2]>,
    /// Controller action.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<DirectionSpec>,
    /// Standard deviation of Gaussian measurement noise on `y` (its units);
    /// 0 or absent: none. Evaluations, maps and optima stay noise-free.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_std: Option<f32>,
}

/// `[baseline]`: the supervisor's fallback gains.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineKeys {
    /// `Kp0`.
    pub kp: f32,
    /// `τI0` (s).
    pub ti: f32,
    /// `τD0` (s).
    pub td: f32,
}

/// `[ranges]`: the tuned parameters' bounds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangesKeys {
    /// `[min, max]` of `Kp`.
    pub kp: [f32; 2],
    /// `[min, max]` of `τI` (s).
    pub ti: [f32; 2],
    /// `[min, max]` of `τD` (s).
    pub td: [f32; 2],
}

/// `[supervisor]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorKeys {
    /// Whether the supervisor's check runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub enabled: Option<bool>,
    /// `R_bmk` on the MSE scale; absent: `r_bmk_factor` × the baseline's
    /// episode MSE.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_bmk: Option<f32>,
    /// The multiple of the baseline's MSE that `R_bmk` defaults to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_bmk_factor: Option<f32>,
    /// The switch rule: `paper` (default), `trajectory`, `divergence`,
    /// `combined` (docs/SEMANTICS.md §5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rule: Option<String>,
    /// Whether the switch to the baseline is bumpless (default: false, the
    /// paper's: the integral term carries over).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bumpless: Option<bool>,
    /// The divergence detector's half-cycles in a row that switch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_rises: Option<u8>,
    /// The divergence detector's least squared-peak ratio that counts as
    /// not decaying.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_decay: Option<f32>,
    /// The divergence detector's floor, as a fraction of `λ·R_bmk`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_floor: Option<f32>,
    /// `λ ≥ 1`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f32>,
}

/// `[tuning]`: the robustness every gain set a tuner runs must have.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuningKeys {
    /// Largest maximum sensitivity `Ms` (`inf`: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_ms: Option<f64>,
    /// Least phase margin (degrees).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_phase_margin: Option<f64>,
    /// Least gain margin (dB).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_gain_margin: Option<f64>,
    /// Refuse gains whose sampled loop is unstable, whatever the bounds
    /// (default: true with `[plant]`, false in the paper's loop).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub require_stability: Option<bool>,
    /// The shield: refuse gains whose spectral radius on the model is not
    /// below `1 − shield_margin` (default: on with `[plant]`, off in the
    /// paper's loop; docs/LOOP.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield: Option<bool>,
    /// The model the shield checks proposals on: `given` (the loop's
    /// `[plant]`, or the paper's; default) or `identified` (fitted to the
    /// baseline episode's own `y, u`, as on a real process).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield_model: Option<String>,
    /// The shield's margin `1 − ρ_max`, in (0, 1) (default:
    /// `1 − e^{−1/(10T)}`, widened to admit the baseline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield_margin: Option<f64>,
}
