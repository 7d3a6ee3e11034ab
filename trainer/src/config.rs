//! Training configuration: the two presets, and TOML files that override
//! any of their keys and define the loop.
//!
//! A file is laid over the chosen preset key by key, then read back into
//! [`TrainConfig`] with unknown keys refused, then every value is checked
//! against its range; each failure names the key.

use crate::error::{Error, Result};
use loop_file::{
    BaselineKeys, ControllerKeys, KeyError, LoopDefinition, LoopFile, LoopKeys, ModelSetKeys,
    ObjectiveKeys, PlantSpec, RangesKeys, SupervisorKeys, TuningKeys,
};
use serde::{Deserialize, Serialize};
use sim::Case;
use std::path::Path;
use tuners::ddpg::{Deployment, Hyperparameters};
use tuners::{DdpgSettings, RewardScale, SafeBoSettings};

/// Which tuner proposes the gains (docs/TUNERS.md).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TunerKind {
    /// The paper's DDPG agent (`[agent]`).
    #[default]
    Ddpg,
    /// Safe Bayesian optimisation (`[safe_bo]`).
    SafeBo,
}

impl TunerKind {
    /// `ddpg` or `safe-bo`, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ddpg => "ddpg",
            Self::SafeBo => "safe-bo",
        }
    }
}

/// Everything a training run depends on: the preset's training keys and
/// the loop file's tables (docs/TRAINING.md, docs/LOOP.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Name of the preset the run started from.
    pub preset: String,
    /// 1 (`Kp, τI`, `τD = 2τI/3`) or 2 (three gains).
    #[serde(with = "case_number")]
    pub case: Case,
    /// The tuner: `ddpg` or `safe-bo`.
    #[serde(default)]
    pub tuner: TunerKind,
    /// Training episodes.
    pub episodes: usize,
    /// Seed of the networks, the replay sampling and the exploration.
    pub seed: u64,
    /// Reward scale.
    pub reward: RewardScale,
    /// Divide `y` by `|r|` and `u` by `max(|u_min|, |u_max|)` in the RL state.
    pub state_scaling: bool,
    /// The DDPG agent.
    pub agent: Hyperparameters,
    /// `[safe_bo]`: the safe Bayesian-optimisation tuner.
    #[serde(default)]
    pub safe_bo: SafeBoSettings,
    /// `[plant]`; absent: the paper's loop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<PlantSpec>,
    /// `[[plant.alternatives]]` and `[plant.uncertainty]` of the file,
    /// kept apart from `[plant]`'s own keys (as `plant_set` in JSON).
    #[serde(default, skip_serializing_if = "ModelSetKeys::is_empty")]
    pub plant_set: ModelSetKeys,
    /// `[loop]`.
    #[serde(rename = "loop", default)]
    pub control: LoopKeys,
    /// `[controller]`: setpoint weight and derivative filter.
    #[serde(default, skip_serializing_if = "ControllerKeys::is_empty")]
    pub controller: ControllerKeys,
    /// `[objective]`: the weights of the episode's setpoint and load steps.
    #[serde(default, skip_serializing_if = "ObjectiveKeys::is_empty")]
    pub objective: ObjectiveKeys,
    /// `[baseline]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<BaselineKeys>,
    /// `[ranges]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ranges: Option<RangesKeys>,
    /// `[supervisor]`.
    #[serde(default)]
    pub supervisor: SupervisorKeys,
    /// `[tuning]`: the robustness constraint.
    #[serde(default)]
    pub tuning: TuningKeys,
}

/// `case = 1 | 2` in TOML and JSON.
mod case_number {
    use serde::{Deserialize, Deserializer, Serializer, de::Error as _};
    use sim::Case;

    pub(super) fn serialize<S: Serializer>(case: &Case, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(case.number())
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Case, D::Error> {
        let n = i64::deserialize(d)?;
        u8::try_from(n)
            .ok()
            .and_then(Case::from_number)
            .ok_or_else(|| D::Error::custom(format!("{n} must be 1 or 2")))
    }
}

/// Largest config file read.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Most training episodes of one run, and most pretraining episodes: a
/// DDPG update takes about 0.05 ms (docs/BENCHMARKS.md), so a million
/// episodes are about a minute of updates besides their simulation, which
/// [`crate::app::tune::check_work`] bounds.
pub const MAX_EPISODES: usize = 1_000_000;
/// Largest replay buffer (transitions of 30-number states).
pub const MAX_BUFFER: usize = 1_000_000;
/// Largest minibatch.
pub const MAX_BATCH: usize = 65_536;
/// Most hidden layers of a network.
pub const MAX_LAYERS: usize = 8;
/// Most parameters of a network: about 400 MB for the actor, the critic,
/// their targets and Adam's moments in f64.
pub const MAX_PARAMETERS: usize = 5_000_000;
/// Most gradient updates per episode.
pub const MAX_UPDATES: usize = 10_000;
/// The most memory the agent's settings may ask for ([`agent_memory`]).
pub const MAX_AGENT_BYTES: usize = 2 << 30;

/// An estimate of the memory (bytes) DDPG's settings ask for: the replay
/// buffer's transitions, each network's parameters with its target, Adam's
/// two moments and a gradient, and a minibatch's activations as the
/// backward pass keeps them (each layer's input and normalised input) for
/// the critic's two passes and the actor's, all f64. The largest sizes one
/// by one pass their own checks and together exhaust a host (a batch of
/// 65 536 through layers of 4096 units keeps gigabytes per layer).
pub fn agent_memory(a: &Hyperparameters, widths: &[usize], action_dim: usize) -> usize {
    const WORD: usize = 8;
    let transition = (2 * sim::STATE_LEN + action_dim + 1) * WORD;
    let parameters: usize = widths.windows(2).map(|w| w[0] * w[1] + w[1]).sum();
    let activations: usize = widths.iter().sum::<usize>() * 2 * a.batch * WORD;
    a.buffer.saturating_mul(transition)
        + 2 * 5 * parameters * WORD
        + 3usize.saturating_mul(activations)
}

/// Most episodes of a safe-bo run: its process conditions on every one.
pub const MAX_SAFE_BO_EPISODES: usize = 1000;

/// Most candidate points of the safe Bayesian-optimisation tuner.
pub const MAX_CANDIDATES: usize = 100_000;

/// Names of the presets: three of DDPG, one of safe Bayesian optimisation.
pub const PRESETS: [&str; 4] = ["default", "model-free", "paper", "safe-bo"];

impl TrainConfig {
    /// A preset by name, for `case`, on the paper's loop.
    ///
    /// # Errors
    /// An unknown name.
    pub fn preset(name: &str, case: Case) -> Result<Self> {
        let paper_agent = Hyperparameters::paper();
        let model_free_agent = Hyperparameters::model_free;
        let (tuner, episodes, agent, reward, state_scaling) = match name {
            "paper" => (TunerKind::Ddpg, 2000, paper_agent, RewardScale::Mse, false),
            // Why each differs from the paper: docs/TRAINING.md.
            "default" => (
                TunerKind::Ddpg,
                2000,
                Hyperparameters {
                    deploy: Deployment::Target,
                    pretrain_episodes: 1500,
                    ..model_free_agent()
                },
                RewardScale::LogMseOverBaseline,
                true,
            ),
            // From scratch, as the paper's experiments learn (`reproduce`).
            "model-free" => (
                TunerKind::Ddpg,
                2000,
                model_free_agent(),
                RewardScale::LogMseOverBaseline,
                true,
            ),
            // Tens of episodes: docs/TUNERS.md.
            "safe-bo" => (
                TunerKind::SafeBo,
                50,
                model_free_agent(),
                RewardScale::LogMseOverBaseline,
                true,
            ),
            other => {
                return Err(Error::invalid(format!(
                    "unknown preset '{other}': use one of {}",
                    PRESETS.join(", ")
                )));
            }
        };
        Ok(Self {
            preset: name.to_string(),
            case,
            tuner,
            episodes,
            seed: 1,
            reward,
            state_scaling,
            agent,
            safe_bo: SafeBoSettings::default(),
            plant: None,
            plant_set: ModelSetKeys::default(),
            control: LoopKeys::default(),
            controller: ControllerKeys::default(),
            objective: ObjectiveKeys::default(),
            baseline: None,
            ranges: None,
            supervisor: SupervisorKeys::default(),
            tuning: TuningKeys::default(),
        })
    }

    /// The preset named in `path` (or `preset`), with the file's keys laid
    /// over it; the loop is checked too.
    ///
    /// # Errors
    /// [`Error::Config`] naming the file and the key.
    pub fn from_file(path: &Path, preset: &str, case: Case) -> Result<Self> {
        let fail = |message: String| Error::Config {
            path: path.to_path_buf(),
            message,
        };
        let bytes = crate::fs::read_capped(path, MAX_CONFIG_BYTES, "a config file")
            .map_err(|e| fail(e.to_string()))?;
        let text = String::from_utf8(bytes).map_err(|_| fail("not UTF-8 text".into()))?;
        Self::from_text(&text, path, preset, case)
    }

    /// [`TrainConfig::from_file`] on a file's text; `path` names it in
    /// errors.
    ///
    /// # Errors
    /// [`Error::Config`] naming `path` and the key.
    pub fn from_text(text: &str, path: &Path, preset: &str, case: Case) -> Result<Self> {
        Self::resolved_from_text(text, path, preset, case).map(|(config, _)| config)
    }

    /// [`TrainConfig::from_text`], with the loop it derived on the way
    /// (the check of every key derives it), for a caller that needs it.
    ///
    /// # Errors
    /// As [`TrainConfig::from_text`].
    pub fn resolved_from_text(
        text: &str,
        path: &Path,
        preset: &str,
        case: Case,
    ) -> Result<(Self, LoopDefinition)> {
        let fail = |message: String| Error::Config {
            path: path.to_path_buf(),
            message,
        };
        let mut file: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| fail(toml_message(text, &e)))?;
        // The model set is written inside [plant] and kept beside it: the
        // plant's own keys are one kind's, checked as such.
        if let Some(toml::Value::Table(plant)) = file.get_mut("plant") {
            let mut set = toml::Table::new();
            for key in ["alternatives", "uncertainty"] {
                if let Some(v) = plant.remove(key) {
                    set.insert(key.into(), v);
                }
            }
            if !set.is_empty() {
                file.insert("plant_set".into(), toml::Value::Table(set));
            }
        }
        let preset = file
            .get("preset")
            .and_then(|v| v.as_str())
            .unwrap_or(preset);
        let base =
            toml::Table::try_from(Self::preset(preset, case).map_err(|e| fail(e.to_string()))?)
                .map_err(|e| fail(e.to_string()))?;
        // A tuner other than the preset's would run on the preset's
        // episodes and agent; refused here by name, not by the episode
        // bound it then breaks.
        if let (Some(asked), Some(own)) = (
            file.get("tuner").and_then(|v| v.as_str()),
            base.get("tuner").and_then(|v| v.as_str()),
        ) && asked != own
        {
            let presets = if asked == TunerKind::SafeBo.name() {
                "preset = \"safe-bo\""
            } else {
                "preset = \"default\", \"model-free\" or \"paper\""
            };
            return Err(fail(format!(
                "key 'tuner' = \"{asked}\" clashes with preset \"{preset}\", whose tuner is {own}: \
                 choose a preset of that tuner ({presets}) and drop the key"
            )));
        }
        let merged = overlay(base, file);
        // serde_path_to_error names the key of a type error, which toml's
        // own error loses once the file is merged into a value.
        let config: Self =
            serde_path_to_error::deserialize(toml::Value::Table(merged)).map_err(|e| {
                let key = e.path().to_string();
                let inner = e.into_inner().message().to_string();
                if key == "." {
                    fail(inner)
                } else {
                    fail(format!("key '{key}': {inner}"))
                }
            })?;
        config.validate().map_err(|e| fail(e.to_string()))?;
        let definition = config.loop_definition().map_err(|e| fail(e.to_string()))?;
        Ok((config, definition))
    }

    /// The DDPG tuner's settings of the config: `[agent]`, `reward` and
    /// `state_scaling`.
    pub fn ddpg_settings(&self) -> DdpgSettings {
        DdpgSettings {
            agent: self.agent.clone(),
            reward: self.reward,
            state_scaling: self.state_scaling,
        }
    }

    /// The `[plant]` of the loop file at `path` as a model, read for `case`
    /// (`--loop plant:FILE`: a process the tuned loop's model is not).
    ///
    /// # Errors
    /// [`Error::Config`] for a file that does not read or has no `[plant]`.
    pub fn plant_of(path: &Path, case: Case) -> Result<sim::PlantModel> {
        let config = Self::from_file(path, "default", case)?;
        let spec = config.plant.ok_or_else(|| Error::Config {
            path: path.to_path_buf(),
            message: "--loop plant: needs a [plant] table in the file".into(),
        })?;
        spec.model().map_err(|e| Error::Config {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// The loop tables of the config.
    pub fn loop_file(&self) -> LoopFile {
        LoopFile {
            plant: self.plant.clone(),
            plant_set: self.plant_set.clone(),
            control: self.control.clone(),
            controller: self.controller,
            objective: self.objective,
            baseline: self.baseline,
            ranges: self.ranges,
            supervisor: self.supervisor.clone(),
            tuning: self.tuning.clone(),
            plant_gain: None,
            noise_seed: self.seed,
        }
    }

    /// The loop, resolved and checked, for the config's case.
    ///
    /// # Errors
    /// [`Error`] naming the key.
    pub fn loop_definition(&self) -> Result<LoopDefinition> {
        self.loop_definition_at(None)
    }

    /// [`TrainConfig::loop_definition`] with the plant's gain replaced by
    /// `plant_gain` when given (`--plant-gain`).
    ///
    /// # Errors
    /// As [`TrainConfig::loop_definition`].
    pub fn loop_definition_at(&self, plant_gain: Option<f64>) -> Result<LoopDefinition> {
        let mut file = self.loop_file();
        file.plant_gain = plant_gain;
        Ok(file.resolve(self.case)?)
    }

    /// Checks every training value against its range, naming the first bad
    /// key (the loop is checked by [`TrainConfig::loop_definition`]).
    ///
    /// # Errors
    /// [`Error::Loop`], with a [`KeyError`] that names the key.
    pub fn validate(&self) -> Result<()> {
        // Typed, as the loop file's keys are: a range the value must lie in,
        // or what the value asks that a run cannot give.
        let out_of_range = |key: &str, limit: &str| {
            Err(loop_file::Error::from(KeyError::limit(key, limit)).into())
        };
        let at_odds =
            |key: &str, why: &str| Err(loop_file::Error::from(KeyError::at_odds(key, why)).into());
        let a = &self.agent;
        // The networks learn in f32: a rate must be a positive f32.
        let rate = |v: f64| (f64::from(f32::MIN_POSITIVE)..=f64::from(f32::MAX)).contains(&v);
        let rate_range = "be > 0 and at most 3.4e38 (the networks are f32)";
        if !rate(a.actor_lr) {
            return out_of_range("agent.actor_lr", rate_range);
        }
        if !rate(a.critic_lr) {
            return out_of_range("agent.critic_lr", rate_range);
        }
        if !(1..=MAX_BUFFER).contains(&a.buffer) {
            return out_of_range("agent.buffer", &format!("lie in 1..={MAX_BUFFER}"));
        }
        if !(1..=MAX_BATCH).contains(&a.batch) {
            return out_of_range("agent.batch", &format!("lie in 1..={MAX_BATCH}"));
        }
        if !(1..=MAX_UPDATES).contains(&a.updates_per_episode) {
            return out_of_range(
                "agent.updates_per_episode",
                &format!("lie in 1..={MAX_UPDATES} (0 would train nothing)"),
            );
        }
        if !(0.0..=1.0).contains(&a.gamma) {
            return out_of_range("agent.gamma", "lie in [0, 1]");
        }
        if !(0.0..=1.0).contains(&a.polyak) {
            return out_of_range("agent.polyak", "lie in [0, 1]");
        }
        if a.hidden.is_empty()
            || a.hidden.len() > MAX_LAYERS
            || a.hidden.iter().any(|&h| h == 0 || h > 4096)
        {
            return out_of_range(
                "agent.hidden",
                &format!("list 1 to {MAX_LAYERS} layers of 1 to 4096 units"),
            );
        }
        // Dense weights and biases of the larger network, the critic.
        let widths: Vec<usize> = std::iter::once(sim::STATE_LEN + self.case.dims())
            .chain(a.hidden.iter().copied())
            .chain(std::iter::once(1))
            .collect();
        let parameters: usize = widths.windows(2).map(|w| w[0] * w[1] + w[1]).sum();
        if parameters > MAX_PARAMETERS {
            return at_odds(
                "agent.hidden",
                &format!("gives {parameters} parameters per network, more than {MAX_PARAMETERS}"),
            );
        }
        let memory = agent_memory(a, &widths, self.case.dims());
        if memory > MAX_AGENT_BYTES {
            return at_odds(
                "agent",
                &format!(
                    "asks for about {} MiB (buffer {}, batch {}, hidden {:?}), more than {} MiB",
                    memory >> 20,
                    a.buffer,
                    a.batch,
                    a.hidden,
                    MAX_AGENT_BYTES >> 20
                ),
            );
        }
        if !(a.noise_variance.is_finite() && a.noise_variance >= 0.0) {
            return out_of_range("agent.noise_variance", "be ≥ 0");
        }
        if !(0.0..1.0).contains(&a.noise_decay) {
            return out_of_range("agent.noise_decay", "lie in [0, 1)");
        }
        if a.pretrain_episodes > MAX_EPISODES {
            return out_of_range(
                "agent.pretrain_episodes",
                &format!("lie in 0..={MAX_EPISODES}"),
            );
        }
        let b = &self.safe_bo;
        if !(b.beta.is_finite() && b.beta >= 0.0) {
            return out_of_range("safe_bo.beta", "be ≥ 0");
        }
        if !(b.explore.is_finite() && b.explore >= 0.0) {
            return out_of_range("safe_bo.explore", "be ≥ 0");
        }
        if !(b.safe_fraction.is_finite() && b.safe_fraction > 0.0 && b.safe_fraction <= 1.0) {
            return out_of_range("safe_bo.safe_fraction", "lie in (0, 1]");
        }
        if !(1..=MAX_CANDIDATES).contains(&b.candidates) {
            return out_of_range(
                "safe_bo.candidates",
                &format!("lie in 1..={MAX_CANDIDATES}"),
            );
        }
        if self.tuner == TunerKind::SafeBo && !(1..=MAX_SAFE_BO_EPISODES).contains(&self.episodes) {
            return out_of_range(
                "episodes",
                &format!(
                    "lie in 1..={MAX_SAFE_BO_EPISODES} for the safe-bo tuner (its Gaussian process grows with every episode)"
                ),
            );
        }
        if !(1..=MAX_EPISODES).contains(&self.episodes) {
            return out_of_range("episodes", &format!("lie in 1..={MAX_EPISODES}"));
        }
        Ok(())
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

/// A TOML syntax error in one line: where (`line N`) and what, with the
/// text it points at (toml's own message of a duplicate key names neither).
fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let Some(span) = e.span() else {
        return e.message().to_string();
    };
    let start = span.start.min(text.len());
    let line = text[..start].matches('\n').count() + 1;
    let at = text
        .get(span.clone())
        .map(str::trim)
        .filter(|t| !t.is_empty() && t.len() <= 60 && !t.contains('\n'));
    match at {
        Some(at) => format!("line {line}: {} (at `{at}`)", e.message().trim_end()),
        None => format!("line {line}: {}", e.message().trim_end()),
    }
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
        assert!(default.loop_definition().unwrap().paper);
    }

    /// A bad training key is a typed error naming the key and its limit,
    /// not a formatted string; the line printed is the loop file's form.
    #[test]
    fn a_bad_training_key_is_a_typed_key_error() {
        let mut c = TrainConfig::preset("default", Case::Two).unwrap();
        c.agent.gamma = 1.5;
        match c.validate() {
            Err(Error::Loop(loop_file::Error::Key(e))) => {
                assert_eq!(e.key, "agent.gamma");
                assert_eq!(
                    e.reason,
                    loop_file::Reason::OutOfRange {
                        limit: "lie in [0, 1]".into(),
                        why: None
                    }
                );
                assert_eq!(e.to_string(), "key 'agent.gamma' must lie in [0, 1]");
            }
            other => panic!("{other:?}"),
        }
        let mut c = TrainConfig::preset("default", Case::Two).unwrap();
        c.agent.hidden = vec![4096, 4096, 4096];
        match c.validate() {
            Err(Error::Loop(loop_file::Error::Key(e))) => {
                assert_eq!(e.key, "agent.hidden");
                assert!(matches!(e.reason, loop_file::Reason::AtOdds { .. }), "{e}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_file_overrides_keys_of_its_preset() {
        let f = file(
            "preset = \"paper\"\ncase = 1\nepisodes = 30\n[agent]\nbatch = 8\n[supervisor]\nlambda = 1.5\n",
        );
        let c = TrainConfig::from_file(f.path(), "default", Case::Two).unwrap();
        assert_eq!(
            (c.preset.as_str(), c.case, c.episodes),
            ("paper", Case::One, 30)
        );
        assert_eq!((c.agent.batch, c.agent.actor_lr), (8, 2e-4));
        let definition = c.loop_definition().unwrap();
        assert_eq!(definition.setup.lambda, 1.5);
        assert_eq!(definition.setup.limits, sim::paper_limits(Case::One));
    }

    #[test]
    fn a_file_with_a_plant_derives_the_rest() {
        let f = file(
            "[plant]\nkind = \"fopdt\"\ngain = 2.0\ntime_constant = 10.0\ndead_time = 3.2\n\
             [loop]\nsample_time = 0.5\nsamples = 200\nsetpoint = 50.0\nu_limits = [0.0, 100.0]\n",
        );
        let c = TrainConfig::from_file(f.path(), "default", Case::Two).unwrap();
        let d = c.loop_definition().unwrap();
        assert!(!d.paper);
        assert!(matches!(
            d.baseline_origin,
            loop_file::BaselineOrigin::Derived(_)
        ));
        assert_ne!(d.setup.baseline, sim::paper_baseline());
        let expected = loop_file::DEFAULT_R_BMK_FACTOR * d.baseline_mse;
        assert_eq!(d.benchmark_mse(), expected);
    }

    #[test]
    fn bad_files_name_the_key() {
        let err = |text: &str| {
            TrainConfig::from_file(file(text).path(), "default", Case::Two)
                .unwrap_err()
                .to_string()
        };
        assert!(err("[agent]\nlearning_rate = 1\n").contains("learning_rate"));
        assert!(err("episodez = 3\n").contains("episodez"));
        assert!(err("[agent]\nbatch = 0\n").contains("agent.batch"));
        assert!(err("[agent]\nactor_lr = 1e39\n").contains("the networks are f32"));
        assert!(err("[agent]\ncritic_lr = 1e-50\n").contains("agent.critic_lr"));
        assert!(err("[agent]\ngamma = 2.0\n").contains("agent.gamma"));
        assert!(err("[supervisor]\nlambda = 0.5\n").contains("supervisor.lambda"));
        assert!(
            err("[ranges]\nkp = [5.0, 1.0]\nti = [0.0, 15.0]\ntd = [0.0, 10.0]\n")
                .contains("ranges.kp")
        );
        assert!(err("[plant]\ndead_time = 2.5\n").contains("plant"));
        assert!(
            err("[plant]\nkind = \"fopdt\"\ngain = 1.0\ntime_constant = 1.0\n")
                .contains("loop.sample_time")
        );
        assert!(err("case = 3\n").contains("case"));
        assert!(err("[tuning]\nmax_ms = 0.5\n").contains("tuning.max_ms"));
        assert!(err("[agent]\nbuffer = 10000000000\n").contains("agent.buffer"));
        assert!(err("[agent]\nbatch = 100000000000\n").contains("agent.batch"));
        assert!(err("[agent]\nupdates_per_episode = 0\n").contains("updates_per_episode"));
        assert!(err("[agent]\nhidden = [4096, 4096, 4096]\n").contains("parameters"));
        assert!(err("episodes = 100000000000\n").contains("episodes"));
        assert!(err("[tuning]\nmin_phase_margin = 200.0\n").contains("tuning.min_phase_margin"));
        assert!(err("[agent]\nbatch = \"many\"\n").contains("agent.batch"));
        assert!(err("this is not toml").contains("config"));
        // An unstable given baseline: every command can look at it, tune refuses it.
        let unstable = TrainConfig::from_file(
            file("[baseline]\nkp = 9.0\nti = 3.0\ntd = 1.0\n").path(),
            "default",
            Case::Two,
        )
        .unwrap();
        let refused = crate::app::tune::check_trainable(&unstable.loop_definition().unwrap());
        assert!(refused.unwrap_err().to_string().contains("unstable"));
        let missing =
            TrainConfig::from_file(Path::new("/nonexistent/x.toml"), "default", Case::Two)
                .unwrap_err()
                .to_string();
        assert!(missing.contains("/nonexistent/x.toml"));
        for e in [err("[agent]\nlearning_rate = 1\n"), missing] {
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }
}
