//! Training configuration: the two presets, and TOML files that override
//! any of their keys.
//!
//! A file is laid over the chosen preset key by key, then read back into
//! [`TrainConfig`] with unknown keys refused, then every value is checked
//! against its range; each failure names the key.

use crate::ddpg::Hyperparameters;
use pid_core::{Gains, OutputLimits, ParamRange, ParamRanges};
use serde::{Deserialize, Serialize};
use sim::{Benchmark, Case, LoopSetup, PlantModel, StepTest};
use std::path::Path;

/// How the episode's MSE becomes the reward.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardScale {
    /// `r = −MSE` (the paper).
    Mse,
    /// `r = −MSE / MSE_baseline`: rewards near −1 whatever the plant.
    MseOverBaseline,
    /// `r = −ln(MSE / MSE_baseline)`: the same order of actions, with the
    /// unstable tail compressed and the neighbourhood of the optimum
    /// stretched, where the critic has to resolve differences of 1 %.
    LogMseOverBaseline,
}

/// The plant `K e^(−θ s)/(a2 s² + a1 s + 1)` and the sample time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// Static gain `K`.
    pub gain: f64,
    /// `a2` (s²); 0 makes the plant first order.
    pub a2: f64,
    /// `a1` (s).
    pub a1: f64,
    /// Dead time `θ` (s), a whole number of samples.
    pub dead_time: f64,
    /// Sample time `Δt` (s).
    pub sample_time: f64,
}

/// The step test, the limits and the supervisor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopConfig {
    /// Setpoint `r`.
    pub setpoint: f32,
    /// Episode length `T`.
    pub samples: u32,
    /// Benchmark `R_bmk` (ignored when `r_bmk_auto`).
    pub r_bmk: f32,
    /// Measure `R_bmk` from a baseline episode.
    pub r_bmk_auto: bool,
    /// `λ ≥ 1`.
    pub lambda: f32,
    /// Baseline gains `[Kp0, τI0, τD0]`.
    pub baseline: [f32; 3],
    /// Output limits `[u_min, u_max]`; absent: the case's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_limits: Option<[f32; 2]>,
}

/// Ranges of the tuned parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangesConfig {
    /// `[min, max]` of `Kp`.
    pub kp: [f32; 2],
    /// `[min, max]` of `τI` (s).
    pub ti: [f32; 2],
    /// `[min, max]` of `τD` (s).
    pub td: [f32; 2],
}

/// Everything a training run depends on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Name of the preset the run started from.
    pub preset: String,
    /// 1 (`Kp, τI`, `τD = 2τI/3`) or 2 (three gains).
    pub case: u8,
    /// Training episodes.
    pub episodes: usize,
    /// Seed of the networks, the replay sampling and the exploration.
    pub seed: u64,
    /// Whether the supervisor runs.
    pub supervised: bool,
    /// Reward scale.
    pub reward: RewardScale,
    /// Divide `y` by `r` and `u` by `u_max` in the RL state.
    pub state_scaling: bool,
    /// The agent.
    pub agent: Hyperparameters,
    /// The plant.
    pub plant: PlantConfig,
    /// The loop.
    #[serde(rename = "loop")]
    pub control: LoopConfig,
    /// Parameter ranges.
    pub ranges: RangesConfig,
}

/// Names of the presets.
pub const PRESETS: [&str; 2] = ["default", "paper"];

impl TrainConfig {
    /// A preset by name, for `case`.
    pub fn preset(name: &str, case: Case) -> Result<Self, String> {
        let paper_agent = Hyperparameters {
            actor_lr: 2e-4,
            critic_lr: 2e-4,
            buffer: 1000,
            batch: 32,
            gamma: 0.99,
            polyak: 0.999,
            hidden: vec![40, 30],
            noise_variance: 0.05,
            noise_decay: 0.001,
            updates_per_episode: 1,
            inverting_gradients: false,
        };
        let (agent, reward, state_scaling) = match name {
            "paper" => (paper_agent, RewardScale::Mse, false),
            // Why each differs from the paper: docs/TRAINING.md.
            "default" => (
                Hyperparameters {
                    actor_lr: 1e-3,
                    critic_lr: 3e-3,
                    gamma: 0.0,
                    polyak: 0.995,
                    noise_decay: 0.002,
                    updates_per_episode: 1,
                    inverting_gradients: true,
                    ..paper_agent
                },
                RewardScale::LogMseOverBaseline,
                true,
            ),
            other => {
                return Err(format!(
                    "unknown preset '{other}': use one of {}",
                    PRESETS.join(", ")
                ));
            }
        };
        Ok(Self {
            preset: name.to_string(),
            case: case.number(),
            episodes: 2000,
            seed: 1,
            supervised: true,
            reward,
            state_scaling,
            agent,
            plant: PlantConfig {
                gain: 0.3,
                a2: 25.0,
                a1: 10.0,
                dead_time: 10.0,
                sample_time: 1.0,
            },
            control: LoopConfig {
                setpoint: 7.5,
                samples: 200,
                r_bmk: 15.0,
                r_bmk_auto: false,
                lambda: 1.0,
                baseline: sim::PAPER_BASELINE,
                u_limits: None,
            },
            ranges: RangesConfig {
                kp: [0.0, 10.0],
                ti: [0.0, 15.0],
                td: [0.0, 10.0],
            },
        })
    }

    /// The preset named in `path` (or `preset`), with the file's keys laid
    /// over it.
    pub fn from_file(path: &Path, preset: &str, case: Case) -> Result<Self, String> {
        let text =
            std::fs::read_to_string(path).map_err(|e| format!("config {}: {e}", path.display()))?;
        let file: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| format!("config {}: {}", path.display(), e.message()))?;
        let preset = file
            .get("preset")
            .and_then(|v| v.as_str())
            .unwrap_or(preset);
        let case = match file.get("case").and_then(toml::Value::as_integer) {
            Some(n) => u8::try_from(n)
                .ok()
                .and_then(Case::from_number)
                .ok_or_else(|| {
                    format!("config {}: key 'case' = {n} must be 1 or 2", path.display())
                })?,
            None => case,
        };
        let base = toml::Table::try_from(Self::preset(preset, case)?).map_err(|e| e.to_string())?;
        let merged = overlay(base, file);
        // serde_path_to_error names the key of a type error, which toml's
        // own error loses once the file is merged into a value.
        let config: Self =
            serde_path_to_error::deserialize(toml::Value::Table(merged)).map_err(|e| {
                let key = e.path().to_string();
                let inner = e.into_inner().message().to_string();
                if key == "." {
                    format!("config {}: {inner}", path.display())
                } else {
                    format!("config {}: key '{key}': {inner}", path.display())
                }
            })?;
        config
            .validate()
            .map_err(|e| format!("config {}: {e}", path.display()))?;
        Ok(config)
    }

    /// The case.
    pub fn case(&self) -> Result<Case, String> {
        Case::from_number(self.case)
            .ok_or_else(|| format!("key 'case' = {} must be 1 or 2", self.case))
    }

    /// Checks every value against its range, naming the first bad key.
    pub fn validate(&self) -> Result<(), String> {
        let bad = |key: &str, why: &str| Err(format!("key '{key}' {why}"));
        self.case()?;
        let a = &self.agent;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(a.actor_lr) {
            return bad("agent.actor_lr", "must be > 0");
        }
        if !positive(a.critic_lr) {
            return bad("agent.critic_lr", "must be > 0");
        }
        if a.buffer == 0 {
            return bad("agent.buffer", "must be ≥ 1");
        }
        if a.batch == 0 {
            return bad("agent.batch", "must be ≥ 1");
        }
        if !(0.0..=1.0).contains(&a.gamma) {
            return bad("agent.gamma", "must lie in [0, 1]");
        }
        if !(0.0..=1.0).contains(&a.polyak) {
            return bad("agent.polyak", "must lie in [0, 1]");
        }
        if a.hidden.is_empty() || a.hidden.iter().any(|&h| h == 0 || h > 4096) {
            return bad("agent.hidden", "must list 1 to 4096 units per layer");
        }
        if !(a.noise_variance.is_finite() && a.noise_variance >= 0.0) {
            return bad("agent.noise_variance", "must be ≥ 0");
        }
        if !(0.0..1.0).contains(&a.noise_decay) {
            return bad("agent.noise_decay", "must lie in [0, 1)");
        }
        if self.episodes == 0 {
            return bad("episodes", "must be ≥ 1");
        }
        let c = &self.control;
        if !c.setpoint.is_finite() || c.setpoint == 0.0 {
            return bad("loop.setpoint", "must be finite and not 0");
        }
        if c.samples < 10 {
            return bad(
                "loop.samples",
                "must be ≥ 10 (the RL state samples every T/10)",
            );
        }
        for (key, range) in [
            ("ranges.kp", self.ranges.kp),
            ("ranges.ti", self.ranges.ti),
            ("ranges.td", self.ranges.td),
        ] {
            if !(range[0].is_finite()
                && range[1].is_finite()
                && 0.0 <= range[0]
                && range[0] < range[1])
            {
                return bad(key, "must be [min, max] with 0 ≤ min < max");
            }
        }
        self.loop_setup().map(|_| ())
    }

    /// The parameter ranges.
    pub fn param_ranges(&self) -> ParamRanges {
        let r = |v: [f32; 2]| ParamRange {
            min: v[0],
            max: v[1],
        };
        ParamRanges {
            kp: r(self.ranges.kp),
            ti: r(self.ranges.ti),
            td: r(self.ranges.td),
        }
    }

    /// The output limits (the case's unless given).
    pub fn limits(&self) -> Result<OutputLimits, String> {
        match self.control.u_limits {
            Some([lo, hi]) => {
                OutputLimits::new(lo, hi).map_err(|e| format!("key 'loop.u_limits': {e}"))
            }
            None => Ok(self.case()?.limits()),
        }
    }

    /// The simulated loop.
    pub fn loop_setup(&self) -> Result<LoopSetup, String> {
        let p = &self.plant;
        let model = if p.a2 == 0.0 {
            PlantModel::rational(&[p.gain], &[p.a1, 1.0], p.dead_time)
        } else {
            PlantModel::rational(&[p.gain], &[p.a2, p.a1, 1.0], p.dead_time)
        }
        .map_err(|e| format!("key 'plant': {e}"))?;
        model
            .discretize(p.sample_time)
            .map_err(|e| format!("key 'plant': {e}"))?;
        let c = &self.control;
        let [kp, ti, td] = c.baseline;
        let baseline = Gains::new(kp, ti, td).map_err(|e| format!("key 'loop.baseline': {e}"))?;
        if !(c.lambda.is_finite() && c.lambda >= 1.0) {
            return Err("key 'loop.lambda' must be ≥ 1".into());
        }
        let given = c.r_bmk.is_finite() && c.r_bmk > 0.0;
        if !(c.r_bmk_auto || given) {
            return Err("key 'loop.r_bmk' must be > 0".into());
        }
        Ok(LoopSetup {
            model,
            sample_time: p.sample_time,
            test: StepTest {
                setpoint: c.setpoint,
                samples: c.samples,
            },
            limits: self.limits()?,
            baseline,
            benchmark: if c.r_bmk_auto {
                Benchmark::Auto
            } else {
                Benchmark::Fixed(c.r_bmk)
            },
            lambda: c.lambda,
            supervised: self.supervised,
            noise: None,
            disturbance: None,
        })
    }
}

/// `over` laid onto `base`, recursively for tables.
fn overlay(mut base: toml::Table, over: toml::Table) -> toml::Table {
    for (key, value) in over {
        let merged = match (base.remove(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => {
                toml::Value::Table(overlay(b, o))
            }
            (_, v) => v,
        };
        base.insert(key, merged);
    }
    base
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> tempfile::NamedTempFile {
        let f = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(f.path(), text).unwrap();
        f
    }

    #[test]
    fn presets_are_valid_and_differ() {
        let paper = TrainConfig::preset("paper", Case::Two).unwrap();
        let default = TrainConfig::preset("default", Case::Two).unwrap();
        paper.validate().unwrap();
        default.validate().unwrap();
        assert_eq!(
            (paper.agent.actor_lr, paper.agent.gamma, paper.agent.polyak),
            (2e-4, 0.99, 0.999)
        );
        assert_eq!(
            (
                paper.agent.buffer,
                paper.agent.batch,
                paper.agent.hidden.clone()
            ),
            (1000, 32, vec![40, 30])
        );
        assert_ne!(paper.agent, default.agent);
        assert!(TrainConfig::preset("fast", Case::Two).is_err());
    }

    #[test]
    fn a_file_overrides_keys_of_its_preset() {
        let f = file(
            "preset = \"paper\"\ncase = 1\nepisodes = 30\n[agent]\nbatch = 8\n[loop]\nlambda = 1.5\n",
        );
        let c = TrainConfig::from_file(f.path(), "default", Case::Two).unwrap();
        assert_eq!((c.preset.as_str(), c.case, c.episodes), ("paper", 1, 30));
        assert_eq!((c.agent.batch, c.agent.actor_lr), (8, 2e-4));
        assert_eq!(c.control.lambda, 1.5);
        assert_eq!(c.limits().unwrap(), Case::One.limits());
    }

    #[test]
    fn bad_files_name_the_key() {
        let err = |text: &str| {
            TrainConfig::from_file(file(text).path(), "default", Case::Two).unwrap_err()
        };
        assert!(err("[agent]\nlearning_rate = 1\n").contains("learning_rate"));
        assert!(err("episodez = 3\n").contains("episodez"));
        assert!(err("[agent]\nbatch = 0\n").contains("agent.batch"));
        assert!(err("[agent]\ngamma = 2.0\n").contains("agent.gamma"));
        assert!(err("[loop]\nlambda = 0.5\n").contains("loop.lambda"));
        assert!(err("[ranges]\nkp = [5.0, 1.0]\n").contains("ranges.kp"));
        assert!(err("[plant]\ndead_time = 2.5\n").contains("plant"));
        assert!(err("case = 3\n").contains("case"));
        assert!(err("[agent]\nbatch = \"many\"\n").contains("agent.batch"));
        assert!(err("this is not toml").contains("config"));
        let missing =
            TrainConfig::from_file(Path::new("/nonexistent/x.toml"), "default", Case::Two)
                .unwrap_err();
        assert!(missing.contains("/nonexistent/x.toml"));
        for e in [err("[agent]\nlearning_rate = 1\n"), missing] {
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }
}
