//! DDPG on the tuner seam: the paper's agent, its RL state and reward
//! (docs/SEMANTICS.md, "Learning").

use super::{Agent, Hyperparameters, Transition};
use crate::error::{Error, Result};
use crate::{Proposal, Tuner};
use loop_file::LoopDefinition;
use pid_core::{Gains, ParamRange, ParamRanges};
use serde::{Deserialize, Serialize};
use sim::{Case, Episode};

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

/// What a [`DdpgTuner`] is made of: its agent, reward and state.
#[derive(Clone, Debug, PartialEq)]
pub struct DdpgSettings {
    /// The agent's networks and learning (`[agent]`).
    pub agent: Hyperparameters,
    /// How the episode's MSE becomes the reward.
    pub reward: RewardScale,
    /// Divide `y` by `|r|` and `u` by `max(|u_min|, |u_max|)` in the RL state.
    pub state_scaling: bool,
}

/// The DDPG agent proposing gains within the loop's ranges.
#[derive(Clone, Debug)]
pub struct DdpgTuner {
    agent: Agent,
    case: Case,
    ranges: ParamRanges,
    reward: RewardScale,
    state_scaling: bool,
    /// `max(|u_min|, |u_max|)`: the scale of `u` in the state.
    u_scale: f32,
    baseline_mse: f32,
    /// The state the next proposal acts on: the last episode's.
    current: Vec<f32>,
    /// The action of the proposal in flight, in `[−1, 1]`.
    pending: Option<Vec<f32>>,
    episodes: usize,
}

impl DdpgTuner {
    /// A fresh agent made from `settings` for the loop of `definition`
    /// (its case, ranges and output limits); `seed` seeds the networks, the
    /// replay sampling and the exploration; `baseline` is the baseline's
    /// episode, the first state.
    pub fn new(
        settings: &DdpgSettings,
        seed: u64,
        definition: &LoopDefinition,
        baseline: &Episode,
    ) -> Self {
        let limits = definition.setup.limits;
        let u_scale = limits.min().abs().max(limits.max().abs());
        let case = definition.case;
        Self {
            agent: Agent::new(sim::STATE_LEN, case.dims(), settings.agent.clone(), seed),
            case,
            ranges: definition.ranges,
            reward: settings.reward,
            state_scaling: settings.state_scaling,
            u_scale,
            baseline_mse: definition.baseline_mse,
            current: state(baseline, settings.state_scaling, u_scale),
            pending: None,
            episodes: 0,
        }
    }

    /// The reward of an episode of cost `mse`, computed in f64 and
    /// rounded once to the networks' f32.
    #[allow(clippy::cast_possible_truncation)] // the networks' precision
    fn reward(&self, mse: f32) -> f32 {
        let baseline = f64::from(self.baseline_mse.max(f32::EPSILON));
        let reward = match self.reward {
            RewardScale::Mse => -f64::from(mse),
            RewardScale::MseOverBaseline => -f64::from(mse) / baseline,
            RewardScale::LogMseOverBaseline => {
                -(f64::from(mse.max(f32::MIN_POSITIVE)) / baseline).ln()
            }
        };
        reward as f32
    }

    /// Stores the transition of the proposal in flight with the reward of
    /// `cost` and `episode` as the next state, and learns from it.
    fn learn(&mut self, cost: f32, episode: &Episode) -> Result<f64> {
        let action = self
            .pending
            .take()
            .ok_or(Error::Unproposed { tuner: "DDPG" })?;
        let reward = self.reward(cost);
        if !reward.is_finite() {
            return Err(Error::NonFinite {
                episode: self.episodes,
                what: "the reward",
            });
        }
        let next = state(episode, self.state_scaling, self.u_scale);
        self.agent.learn(Transition {
            state: std::mem::replace(&mut self.current, next.clone()),
            action,
            reward,
            next_state: next,
        });
        self.episodes += 1;
        Ok(f64::from(reward))
    }

    fn gains(&self, action: &[f32], what: &'static str) -> Result<Gains> {
        action_to_gains(self.case, &self.ranges, action).ok_or(Error::NonFinite {
            episode: self.episodes,
            what,
        })
    }
}

impl Tuner for DdpgTuner {
    fn propose(&mut self) -> Result<Proposal> {
        let exploration = self.agent.noise_std();
        let action = self.agent.explore(&self.current);
        let gains = self.gains(&action, "the agent's action")?;
        self.pending = Some(action);
        Ok(Proposal {
            gains,
            exploration: f64::from(exploration),
        })
    }

    fn observe(&mut self, episode: &Episode) -> Result<f64> {
        self.learn(episode.cost(), episode)
    }

    fn refused(&mut self, penalty: f32, episode: &Episode) -> Result<f64> {
        // The refused gains never ran; the episode in their place is the
        // next state, and the penalty the cost of the proposal.
        self.learn(penalty, episode)
    }

    fn deploy(&self) -> Result<Gains> {
        self.gains(&self.agent.deployed(&self.current), "the actor's output")
    }

    fn end_pretraining(&mut self, baseline: &Episode) {
        // The networks keep what the model taught; the critic's data
        // becomes the plant's alone, or the model's transitions would hold
        // it to the model's optimum for a whole buffer's worth of episodes.
        self.agent.forget_transitions();
        self.current = state(baseline, self.state_scaling, self.u_scale);
    }
}

/// Maps an action in `[−1, 1]^d` (f64, or the networks' f32) onto the
/// case's gains within `ranges`; `None` for a non-finite action.
///
/// ```
/// use tuners::action_to_gains;
/// let r = sim::PAPER_RANGES;
/// let g = action_to_gains(sim::Case::Two, &r, &[1.0, -1.0, 0.0]).unwrap();
/// assert_eq!((g.kp(), g.ti(), g.td()), (10.0, 0.0, 5.0));
/// assert!(action_to_gains(sim::Case::Two, &r, &[f64::NAN, 0.0, 0.0]).is_none());
/// ```
pub fn action_to_gains<A: Copy + Into<f64>>(
    case: Case,
    ranges: &ParamRanges,
    action: &[A],
) -> Option<Gains> {
    if !action.iter().all(|&a| a.into().is_finite()) {
        return None;
    }
    let value = |i: usize| action.get(i).map_or(0.0, |&a| a.into());
    let scale = |i: usize, r: ParamRange| {
        let a = value(i).clamp(-1.0, 1.0) as f32;
        (r.min + (a + 1.0) / 2.0 * (r.max - r.min)).clamp(r.min, r.max)
    };
    let (kp, ti, td) = (
        scale(0, ranges.kp),
        scale(1, ranges.ti),
        scale(2, ranges.td),
    );
    case.gains(kp, ti, td).ok()
}

/// The RL state of an episode, scaled when asked: `y` and `r` by `|r|`,
/// `u` by `u_scale` (the paper's loop: `u_max`).
fn state(episode: &Episode, scaled: bool, u_scale: f32) -> Vec<f32> {
    let raw = episode.rl_state();
    let n = sim::STATE_SAMPLES;
    let r = episode.setpoint.abs().max(f32::EPSILON);
    let u = u_scale.max(f32::EPSILON);
    raw.iter()
        .enumerate()
        .map(|(i, &v)| {
            if !scaled {
                v
            } else if i < n || i >= 2 * n {
                v / r
            } else {
                v / u
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_map_onto_the_ranges() {
        let ranges = sim::PAPER_RANGES;
        let low = action_to_gains(Case::Two, &ranges, &[-1.0, -1.0, -1.0]).unwrap();
        let high = action_to_gains(Case::Two, &ranges, &[1.0, 1.0, 1.0]).unwrap();
        assert_eq!((low.kp(), low.ti(), low.td()), (0.0, 0.0, 0.0));
        assert_eq!((high.kp(), high.ti(), high.td()), (10.0, 15.0, 10.0));
        let coupled = action_to_gains(Case::One, &ranges, &[0.0, 0.2]).unwrap();
        assert_eq!(coupled.td(), 2.0 * coupled.ti() / 3.0);
    }
}
