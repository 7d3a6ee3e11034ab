//! The episodic tuning loop of the paper's Algorithm 1: propose gains, run
//! one supervised step test, learn from its reward, repeat.

use crate::config::{RewardScale, TrainConfig};
use crate::ddpg::{Agent, Transition};
use pid_core::{Gains, ParamRanges};
use serde::Serialize;
use sim::stability::{ClosedLoop, Scratch, heuristic_unstable};
use sim::{Case, Episode, Simulator};
use std::time::Instant;

/// One row of `episodes.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeRow {
    /// Episode number from 0.
    pub episode: usize,
    /// Explored `Kp`.
    pub explored_kp: f32,
    /// Explored `τI`.
    pub explored_ti: f32,
    /// Explored `τD`.
    pub explored_td: f32,
    /// Implemented `Kp` (the baseline's once switched).
    pub implemented_kp: f32,
    /// Implemented `τI`.
    pub implemented_ti: f32,
    /// Implemented `τD`.
    pub implemented_td: f32,
    /// Reward the agent learnt from.
    pub reward: f64,
    /// The episode's MSE.
    pub mse: f32,
    /// Whether the supervisor switched.
    pub switched: bool,
    /// Sample of the switch.
    pub switch_sample: Option<u32>,
    /// Standard deviation of the exploration noise.
    pub noise_std: f64,
}

/// The outcome of a run.
#[derive(Clone, Debug)]
pub struct Training {
    /// Every episode.
    pub rows: Vec<EpisodeRow>,
    /// The deterministic actor's gains at the end.
    pub final_gains: Gains,
    /// Their noise-free episode (supervised as in training).
    pub final_episode: Episode,
    /// MSE of the final gains without supervisor (comparable with the optimum).
    pub final_mse: f32,
    /// The episode of highest reward: its explored gains and MSE.
    pub best: (Gains, f32),
    /// The episode of lowest reward, simulated again.
    pub worst_episode: Episode,
    /// The last training episode, simulated again without noise.
    pub last_episode: Episode,
    /// MSE of the baseline's episode.
    pub baseline_mse: f32,
    /// `R_bmk` in force (given, or measured for `r_bmk_auto`).
    pub benchmark_mse: f32,
    /// Episodes whose implemented gains are unstable by the paper's rule.
    pub implemented_unstable_heuristic: usize,
    /// ... and by the spectral radius.
    pub implemented_unstable_exact: usize,
    /// Wall time of the training loop.
    pub wall_s: f64,
}

/// Maps an action in `[−1, 1]^d` onto the case's gains within `ranges`.
pub fn action_to_gains(case: Case, ranges: &ParamRanges, action: &[f64]) -> Gains {
    let scale = |i: usize, r: pid_core::ParamRange| {
        let a = action.get(i).copied().unwrap_or(0.0).clamp(-1.0, 1.0) as f32;
        (r.min + (a + 1.0) / 2.0 * (r.max - r.min)).clamp(r.min, r.max)
    };
    let (kp, ti, td) = (
        scale(0, ranges.kp),
        scale(1, ranges.ti),
        scale(2, ranges.td),
    );
    case.gains(kp, ti, td)
        .unwrap_or_else(|_| unreachable!("ranges are validated: finite and ≥ 0"))
}

/// The RL state of an episode, scaled when asked.
fn state(episode: &Episode, scaled: bool, u_max: f32) -> Vec<f64> {
    let raw = episode.rl_state();
    let n = sim::STATE_SAMPLES;
    let r = episode.setpoint.abs().max(f32::EPSILON);
    let u = u_max.abs().max(f32::EPSILON);
    raw.iter()
        .enumerate()
        .map(|(i, &v)| {
            let v = if !scaled {
                v
            } else if i < n || i >= 2 * n {
                v / r
            } else {
                v / u
            };
            f64::from(v)
        })
        .collect()
}

/// A training in progress: the agent, the simulated loop, and the account
/// of the episodes so far. [`train`] runs one to the end; the adaptivity
/// experiment keeps stepping one while the plant changes.
#[derive(Debug)]
pub struct Tuner {
    config: TrainConfig,
    case: Case,
    ranges: ParamRanges,
    u_max: f32,
    sim: Simulator,
    agent: Agent,
    closed_loop: ClosedLoop,
    scratch: Scratch,
    current: Vec<f64>,
    baseline_mse: f32,
    rows: Vec<EpisodeRow>,
    unstable_heuristic: usize,
    unstable_exact: usize,
    started: Instant,
}

impl Tuner {
    /// The loop and a fresh agent; runs the baseline episode whose
    /// trajectories are the first state.
    pub fn new(config: &TrainConfig) -> Result<Self, String> {
        let case = config.case()?;
        let setup = config.loop_setup()?;
        let u_max = setup.limits.max();
        let mut sim = Simulator::new(setup).map_err(|e| e.to_string())?;
        let baseline = sim.setup().baseline;
        let baseline_episode = sim.episode(baseline);
        let baseline_mse = sim.unsupervised_outcome(baseline).mse();
        Ok(Self {
            agent: Agent::new(
                sim::STATE_LEN,
                case.dims(),
                config.agent.clone(),
                config.seed,
            ),
            closed_loop: ClosedLoop::new(sim.discrete_model()),
            scratch: Scratch::default(),
            current: state(&baseline_episode, config.state_scaling, u_max),
            ranges: config.param_ranges(),
            config: config.clone(),
            case,
            u_max,
            sim,
            baseline_mse,
            rows: Vec::with_capacity(config.episodes),
            unstable_heuristic: 0,
            unstable_exact: 0,
            started: Instant::now(),
        })
    }

    fn reward(&self, mse: f32) -> f64 {
        let baseline = f64::from(self.baseline_mse.max(f32::EPSILON));
        match self.config.reward {
            RewardScale::Mse => -f64::from(mse),
            RewardScale::MseOverBaseline => -f64::from(mse) / baseline,
            RewardScale::LogMseOverBaseline => {
                -(f64::from(mse.max(f32::MIN_POSITIVE)) / baseline).ln()
            }
        }
    }

    /// One training episode: explore, run the supervised step test, learn.
    pub fn episode(&mut self) -> &EpisodeRow {
        let noise_std = self.agent.noise_std();
        let action = self.agent.explore(&self.current);
        let gains = action_to_gains(self.case, &self.ranges, &action);
        let episode = self.sim.episode(gains);
        let record = episode.record;
        let next = state(&episode, self.config.state_scaling, self.u_max);
        let reward = self.reward(record.running_reward);
        self.agent.learn(Transition {
            state: std::mem::replace(&mut self.current, next.clone()),
            action,
            reward,
            next_state: next,
        });
        let implemented = episode.implemented;
        // An episode the supervisor did not switch is its gains' own episode.
        let (mse, max_y) = if record.switched_at.is_none() {
            (episode.metrics.mse, episode.metrics.max_y)
        } else {
            let own = self.sim.unsupervised_outcome(implemented);
            (own.mse(), own.max_y)
        };
        self.unstable_heuristic += usize::from(heuristic_unstable(mse, max_y, episode.setpoint));
        self.unstable_exact += usize::from(
            self.closed_loop
                .is_unstable_with(implemented, &mut self.scratch),
        );
        self.rows.push(EpisodeRow {
            episode: self.rows.len(),
            explored_kp: gains.kp(),
            explored_ti: gains.ti(),
            explored_td: gains.td(),
            implemented_kp: implemented.kp(),
            implemented_ti: implemented.ti(),
            implemented_td: implemented.td(),
            reward,
            mse: record.running_reward,
            switched: record.switched_at.is_some(),
            switch_sample: record.switched_at,
            noise_std,
        });
        let last = self.rows.len() - 1;
        &self.rows[last]
    }

    /// Changes the plant gain `K` (SPEC §8.5 changes `K` only).
    pub fn set_plant_gain(&mut self, gain: f64) -> Result<(), String> {
        self.sim
            .set_gain_factor(gain / self.config.plant.gain)
            .map_err(|e| e.to_string())?;
        self.closed_loop = ClosedLoop::new(self.sim.discrete_model());
        Ok(())
    }

    /// The deterministic actor's gains for the current state.
    pub fn policy_gains(&self) -> Gains {
        action_to_gains(self.case, &self.ranges, &self.agent.act(&self.current))
    }

    /// The loop, for evaluation episodes.
    pub fn simulator(&mut self) -> &mut Simulator {
        &mut self.sim
    }

    /// Ends the training: the final gains, best and worst episodes.
    pub fn finish(mut self) -> Result<Training, String> {
        let wall_s = self.started.elapsed().as_secs_f64();
        let final_gains = self.policy_gains();
        let final_episode = self.sim.episode(final_gains);
        let final_mse = self.sim.unsupervised_outcome(final_gains).mse();
        let by_reward = |a: &&EpisodeRow, b: &&EpisodeRow| a.reward.total_cmp(&b.reward);
        let explored = |r: &EpisodeRow| {
            Gains::new(r.explored_kp, r.explored_ti, r.explored_td).map_err(|e| e.to_string())
        };
        let best = self.rows.iter().max_by(by_reward).ok_or("no episode ran")?;
        let worst = self.rows.iter().min_by(by_reward).ok_or("no episode ran")?;
        let last = self.rows.last().ok_or("no episode ran")?;
        let best = (explored(best)?, best.mse);
        let (worst, last) = (explored(worst)?, explored(last)?);
        let worst_episode = self.sim.episode(worst);
        let last_episode = self.sim.episode(last);
        Ok(Training {
            benchmark_mse: self.sim.benchmark_mse(),
            rows: self.rows,
            final_gains,
            final_episode,
            final_mse,
            best,
            worst_episode,
            last_episode,
            baseline_mse: self.baseline_mse,
            implemented_unstable_heuristic: self.unstable_heuristic,
            implemented_unstable_exact: self.unstable_exact,
            wall_s,
        })
    }
}

/// Runs the training of `config`; `on_episode` sees every row as it is made.
pub fn train(
    config: &TrainConfig,
    mut on_episode: impl FnMut(&EpisodeRow),
) -> Result<Training, String> {
    let mut tuner = Tuner::new(config)?;
    for _ in 0..config.episodes {
        on_episode(tuner.episode());
    }
    tuner.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short(preset: &str, episodes: usize, seed: u64) -> TrainConfig {
        let mut c = TrainConfig::preset(preset, Case::Two).unwrap();
        c.episodes = episodes;
        c.seed = seed;
        c
    }

    #[test]
    fn a_short_run_improves_on_the_baseline() {
        let t = train(&short("default", 400, 5), |_| {}).unwrap();
        assert!(
            t.final_mse < 0.7 * t.baseline_mse,
            "final {} vs baseline {}",
            t.final_mse,
            t.baseline_mse
        );
        assert_eq!(t.rows.len(), 400);
    }

    #[test]
    fn the_same_seed_gives_the_same_run() {
        let a = train(&short("default", 60, 9), |_| {}).unwrap();
        let b = train(&short("default", 60, 9), |_| {}).unwrap();
        let c = train(&short("default", 60, 10), |_| {}).unwrap();
        assert_eq!(a.rows, b.rows);
        assert_ne!(a.rows, c.rows);
    }

    #[test]
    fn the_supervisor_switches_unstable_explorations() {
        let t = train(&short("paper", 50, 2), |_| {}).unwrap();
        for row in &t.rows {
            if row.switched {
                assert_eq!(
                    [row.implemented_kp, row.implemented_ti, row.implemented_td],
                    sim::PAPER_BASELINE
                );
            } else {
                assert_eq!(
                    [row.implemented_kp, row.implemented_ti, row.implemented_td],
                    [row.explored_kp, row.explored_ti, row.explored_td]
                );
            }
        }
        let mut free = short("paper", 50, 2);
        free.supervised = false;
        assert!(
            train(&free, |_| {})
                .unwrap()
                .rows
                .iter()
                .all(|r| !r.switched)
        );
    }

    #[test]
    fn actions_map_onto_the_ranges() {
        let ranges = pid_core::ParamRanges::PAPER;
        let low = action_to_gains(Case::Two, &ranges, &[-1.0, -1.0, -1.0]);
        let high = action_to_gains(Case::Two, &ranges, &[1.0, 1.0, 1.0]);
        assert_eq!((low.kp(), low.ti(), low.td()), (0.0, 0.0, 0.0));
        assert_eq!((high.kp(), high.ti(), high.td()), (10.0, 15.0, 10.0));
        let coupled = action_to_gains(Case::One, &ranges, &[0.0, 0.2]);
        assert_eq!(coupled.td(), 2.0 * coupled.ti() / 3.0);
    }
}
