//! The tables of a loop file as they are written (serde): `[plant]` by
//! kind, `[loop]`, `[controller]`, `[baseline]`, `[ranges]`, `[supervisor]`,
//! `[tuning]`.

use crate::error::{KeyError, Reason, Result};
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
    /// [`Error::Model`], or [`Error::Key`] for an SOPDT given neither or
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
                    return Err(KeyError::malformed(
                        "plant",
                        "an sopdt takes time_constants = [τ1, τ2], or omega and zeta",
                    )
                    .into());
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

/// `[[plant.alternatives]]` and `[plant.uncertainty]`: the other plants the
/// data cannot tell from `[plant]` (docs/LOOP.md, "Model sets").
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSetKeys {
    /// Other models, each with the keys of `[plant]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub alternatives: Vec<PlantSpec>,
    /// Relative half-widths of `[plant]`'s parameters: each lies in
    /// `p (1 ± r)`; the set holds the box's corners and two interior points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<UncertaintyKeys>,
}

impl ModelSetKeys {
    /// Whether the set adds no model.
    pub fn is_empty(&self) -> bool {
        self.alternatives.is_empty() && self.uncertainty.is_none()
    }
}

/// `[plant.uncertainty]`: a relative half-width `0 ≤ r < 1` per parameter
/// of `[plant]` (those of its kind only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintyKeys {
    /// `K` (every kind; a `tf`'s numerator).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain: Option<f64>,
    /// An FOPDT's `τ`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_constant: Option<f64>,
    /// An SOPDT's `τ1`, `τ2`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_constants: Option<[f64; 2]>,
    /// An SOPDT's `ω`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega: Option<f64>,
    /// An SOPDT's `ζ`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zeta: Option<f64>,
    /// An integrating plant's lag.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lag: Option<f64>,
    /// `θ` (every kind).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dead_time: Option<f64>,
}

/// Largest count of uncertain parameters: the box's corners number 2ⁿ.
const MAX_UNCERTAIN: usize = 5;

impl UncertaintyKeys {
    /// The plants of the box around `spec`: its 2ⁿ corners and two interior
    /// points (every parameter at `p (1 − r/2)`, and at `p (1 + r/2)`).
    ///
    /// # Errors
    /// [`Error::Key`] naming the key: a width outside `[0, 1)`, or a
    /// parameter `spec`'s kind does not have.
    pub fn plants(&self, spec: &PlantSpec) -> Result<Vec<PlantSpec>> {
        let key = |name: &str| format!("plant.uncertainty.{name}");
        let width = |name: &str, r: Option<f64>| -> Result<Option<f64>> {
            match r {
                Some(r) if !(r.is_finite() && (0.0..1.0).contains(&r)) => Err(
                    KeyError::limit_because(key(name), "lie in [0, 1)", "a relative half-width")
                        .into(),
                ),
                other => Ok(other.filter(|&r| r > 0.0)),
            }
        };
        let kind = match spec {
            PlantSpec::Fopdt { .. } => "fopdt",
            PlantSpec::Sopdt { .. } => "sopdt",
            PlantSpec::Integrating { .. } => "integrating",
            PlantSpec::Tf { .. } => "tf",
        };
        let sopdt_lags = matches!(
            spec,
            PlantSpec::Sopdt {
                time_constants: Some(_),
                ..
            }
        );
        let sopdt_omega = matches!(spec, PlantSpec::Sopdt { omega: Some(_), .. });
        let allowed = |name: &str| match name {
            "gain" | "dead_time" => true,
            "time_constant" => kind == "fopdt",
            "time_constants" => sopdt_lags,
            "omega" | "zeta" => sopdt_omega,
            "lag" => kind == "integrating",
            _ => false,
        };
        // (parameter, width) pairs, in a fixed order.
        let mut axes: Vec<(&str, usize, f64)> = Vec::new();
        let singles = [
            ("gain", self.gain),
            ("time_constant", self.time_constant),
            ("omega", self.omega),
            ("zeta", self.zeta),
            ("lag", self.lag),
            ("dead_time", self.dead_time),
        ];
        for (name, r) in singles {
            if r.is_some() && !allowed(name) {
                return Err(KeyError::new(key(name), Reason::NotApplicable { kind }).into());
            }
            if let Some(r) = width(name, r)? {
                axes.push((name, 0, r));
            }
        }
        if let Some([a, b]) = self.time_constants {
            if !allowed("time_constants") {
                return Err(
                    KeyError::new(key("time_constants"), Reason::NotApplicable { kind }).into(),
                );
            }
            for (i, r) in [a, b].into_iter().enumerate() {
                if let Some(r) = width("time_constants", Some(r))? {
                    axes.push(("time_constants", i, r));
                }
            }
        }
        if axes.len() > MAX_UNCERTAIN {
            return Err(KeyError::limit_because(
                "plant.uncertainty",
                format!("hold at most {MAX_UNCERTAIN} uncertain parameters"),
                "the box has 2ⁿ corners",
            )
            .into());
        }
        let scaled = |factors: &[f64]| -> PlantSpec {
            let mut out = spec.clone();
            for (&(name, index, _), &f) in axes.iter().zip(factors) {
                scale(&mut out, name, index, f);
            }
            out
        };
        let mut plants = Vec::new();
        for corner in 0..(1usize << axes.len()) {
            let factors: Vec<f64> = axes
                .iter()
                .enumerate()
                .map(|(k, &(_, _, r))| {
                    if corner >> k & 1 == 1 {
                        1.0 + r
                    } else {
                        1.0 - r
                    }
                })
                .collect();
            plants.push(scaled(&factors));
        }
        // Two interior samples: every parameter half-way to the lower
        // corner, and half-way to the upper one.
        for sign in [-1.0, 1.0] {
            let factors: Vec<f64> = axes.iter().map(|&(_, _, r)| 1.0 + sign * r / 2.0).collect();
            plants.push(scaled(&factors));
        }
        Ok(plants)
    }
}

/// Multiplies parameter `name` (element `index` of a pair) of `spec` by `f`.
fn scale(spec: &mut PlantSpec, name: &str, index: usize, f: f64) {
    match (spec, name) {
        (PlantSpec::Fopdt { gain, .. }, "gain")
        | (PlantSpec::Sopdt { gain, .. }, "gain")
        | (PlantSpec::Integrating { gain, .. }, "gain") => *gain *= f,
        (PlantSpec::Tf { num, .. }, "gain") => num.iter_mut().for_each(|c| *c *= f),
        (PlantSpec::Fopdt { dead_time, .. }, "dead_time")
        | (PlantSpec::Sopdt { dead_time, .. }, "dead_time")
        | (PlantSpec::Integrating { dead_time, .. }, "dead_time")
        | (PlantSpec::Tf { dead_time, .. }, "dead_time") => *dead_time *= f,
        (PlantSpec::Fopdt { time_constant, .. }, "time_constant") => *time_constant *= f,
        (
            PlantSpec::Sopdt {
                time_constants: Some(t),
                ..
            },
            "time_constants",
        ) => t[index] *= f,
        (PlantSpec::Sopdt { omega: Some(w), .. }, "omega") => *w *= f,
        (PlantSpec::Sopdt { zeta: Some(z), .. }, "zeta") => *z *= f,
        (PlantSpec::Integrating { lag, .. }, "lag") => *lag *= f,
        _ => {}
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
    /// `[u, y]` at rest in the plant's own units: what every signal of the
    /// loop is a deviation from (`identify` writes the record's first
    /// row). The loop runs in deviations either way; figures show absolute
    /// units, and a device that reports absolute measurements is sent it
    /// (protocol 4) to convert them on its side.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest: Option<[f64; 2]>,
}

/// A `[controller]` value: a number, fixed for the loop, or `"tuned"`:
/// chosen on the model for the final gains once the tuner has found them
/// (docs/LOOP.md, `[controller]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum FormValue {
    /// The value every episode runs.
    Fixed(f32),
    /// `"tuned"`.
    Tuned(Tuned),
}

/// Written by hand rather than derived (`untagged`): a value that is
/// neither gets a line that says what is accepted, not serde's "did not
/// match any variant".
impl<'de> Deserialize<'de> for FormValue {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = FormValue;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number or \"tuned\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<FormValue, E> {
                Ok(FormValue::Fixed(v as f32))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<FormValue, E> {
                Ok(FormValue::Fixed(v as f32))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<FormValue, E> {
                Ok(FormValue::Fixed(v as f32))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<FormValue, E> {
                if v == "tuned" {
                    Ok(FormValue::Tuned(Tuned::Tuned))
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// The word `"tuned"` of a [`FormValue`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Tuned {
    /// Chosen for the final gains.
    Tuned,
}

/// Which parts of the controller's form are tuned (`"tuned"` in
/// `[controller]`) rather than fixed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct TunedForm {
    /// `setpoint_weight = "tuned"`.
    pub setpoint_weight: bool,
    /// `derivative_filter = "tuned"`.
    pub derivative_filter: bool,
}

impl TunedForm {
    /// Whether either is tuned.
    pub fn any(&self) -> bool {
        self.setpoint_weight || self.derivative_filter
    }
}

/// `[controller]`: the law's form beyond the gains (SEMANTICS §3). A fixed
/// value holds for the loop: every gain set a tuner proposes runs with it,
/// the exact loop and the margins hold the filter, and the gain table
/// carries both. A tuned one runs its plain value (`b = 1`, no filter)
/// while the tuner searches and is then chosen for the final gains.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerKeys {
    /// Proportional setpoint weight `b` in `[0, 1]`: `P = Kp·(b·r − y)`
    /// (default 1, the paper's law). Less overshoot on a setpoint step;
    /// no change to stability or to load rejection.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setpoint_weight: Option<FormValue>,
    /// Time constant `τf` (s) of the first-order filter on the derivative
    /// term (default 0: none). It cuts the derivative's amplification of
    /// measurement noise, at a cost in phase margin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub derivative_filter: Option<FormValue>,
}

impl ControllerKeys {
    /// Whether no key is given.
    pub fn is_empty(&self) -> bool {
        self.setpoint_weight.is_none() && self.derivative_filter.is_none()
    }

    /// Fixed `settings`, as keys: the loop as deployed once a tuned form
    /// has been chosen.
    pub fn fixed(settings: pid_core::ControllerSettings) -> Self {
        Self {
            setpoint_weight: Some(FormValue::Fixed(settings.setpoint_weight)),
            derivative_filter: Some(FormValue::Fixed(settings.derivative_filter)),
        }
    }

    /// Which parts are `"tuned"`.
    pub fn tuned(&self) -> TunedForm {
        let tuned = |v: Option<FormValue>| matches!(v, Some(FormValue::Tuned(_)));
        TunedForm {
            setpoint_weight: tuned(self.setpoint_weight),
            derivative_filter: tuned(self.derivative_filter),
        }
    }

    /// The settings the episodes run, checked: a tuned part runs its plain
    /// value.
    ///
    /// # Errors
    /// [`Error::Key`] naming the key: `b` outside `[0, 1]`, a negative or
    /// non-finite filter.
    pub fn settings(&self) -> Result<pid_core::ControllerSettings> {
        let plain = pid_core::ControllerSettings::PLAIN;
        let value = |v: Option<FormValue>, plain: f32| match v {
            Some(FormValue::Fixed(x)) => x,
            None | Some(FormValue::Tuned(_)) => plain,
        };
        let setpoint_weight = value(self.setpoint_weight, plain.setpoint_weight);
        if !(0.0..=1.0).contains(&setpoint_weight) {
            return Err(KeyError::limit_because(
                "controller.setpoint_weight",
                "lie in [0, 1]",
                "a weight of the setpoint in the proportional term",
            )
            .into());
        }
        let derivative_filter = value(self.derivative_filter, plain.derivative_filter);
        if !(derivative_filter.is_finite() && derivative_filter >= 0.0) {
            return Err(
                KeyError::limit("controller.derivative_filter", "be finite and ≥ 0").into(),
            );
        }
        Ok(pid_core::ControllerSettings {
            setpoint_weight,
            derivative_filter,
        })
    }
}

/// `[objective]`: what an episode's cost weighs (docs/LOOP.md, "What the
/// tuners minimise"). Absent: the setpoint step alone, the paper's cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveKeys {
    /// Weight of the setpoint step's cost (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setpoint: Option<f64>,
    /// Weight of a load step's cost, both normalised by the baseline's own
    /// (default 0: no load step in the episode).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<f64>,
    /// Weight of the controller's noise amplification (its noise gain
    /// squared, normalised by the baseline's), against the setpoint step's
    /// cost (default 0: not weighed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort: Option<f64>,
}

impl ObjectiveKeys {
    /// Whether no key is given.
    pub fn is_empty(&self) -> bool {
        self.setpoint.is_none() && self.load.is_none() && self.effort.is_none()
    }

    /// The setpoint weight (1 when absent); [`Self::weights`] checks it.
    pub fn weights_setpoint(&self) -> f64 {
        self.setpoint.unwrap_or(1.0)
    }

    /// The effort weight, checked; `None`: not weighed (absent or 0).
    ///
    /// # Errors
    /// [`Error::Key`]: a weight not finite or negative.
    pub fn effort_weight(&self) -> Result<Option<f64>> {
        let effort = self.effort.unwrap_or(0.0);
        if !(effort.is_finite() && effort >= 0.0) {
            return Err(KeyError::limit("objective.effort", "be finite and ≥ 0").into());
        }
        Ok((effort > 0.0).then_some(effort))
    }

    /// `(setpoint, load)` weights, checked; `None`: the paper's cost (no
    /// load weight).
    ///
    /// # Errors
    /// [`Error::Key`] naming the key: a weight not finite, negative, or a
    /// setpoint weight of 0 (the episode starts with its step).
    pub fn weights(&self) -> Result<Option<(f64, f64)>> {
        let setpoint = self.setpoint.unwrap_or(1.0);
        if !(setpoint.is_finite() && setpoint > 0.0) {
            return Err(KeyError::limit_because(
                "objective.setpoint",
                "be finite and > 0",
                "every episode starts with the setpoint step",
            )
            .into());
        }
        let load = self.load.unwrap_or(0.0);
        if !(load.is_finite() && load >= 0.0) {
            return Err(KeyError::limit("objective.load", "be finite and ≥ 0").into());
        }
        Ok((load > 0.0).then_some((setpoint, load)))
    }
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
