//! Deep deterministic policy gradient (Silver et al. 2014, Lillicrap et al.
//! 2015) as the paper's §2.2.2 and SEMANTICS §6 use it: one transition per
//! episode, actor and critic with layer normalisation, target networks with
//! Polyak averaging, a replay buffer, Adam, and decaying Gaussian
//! exploration added after the actor's `tanh`.

pub mod adam;
pub mod network;
pub mod replay;

pub use replay::Transition;

use adam::Adam;
use nalgebra::DMatrix;
use network::Network;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use replay::ReplayBuffer;
use serde::{Deserialize, Serialize};

/// Every hyperparameter of the agent (the TOML `[agent]` table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hyperparameters {
    /// Adam learning rate of the actor.
    pub actor_lr: f64,
    /// Adam learning rate of the critic.
    pub critic_lr: f64,
    /// Replay buffer capacity.
    pub buffer: usize,
    /// Minibatch size.
    pub batch: usize,
    /// Discount factor `γ` (0: the contextual bandit the task is).
    pub gamma: f64,
    /// Polyak coefficient `ρ` of `w' ← ρ w' + (1−ρ) w`.
    pub polyak: f64,
    /// Hidden layer sizes of actor and critic.
    pub hidden: Vec<usize>,
    /// Initial exploration variance `σ²` in the actor's `[−1, 1]` space.
    pub noise_variance: f64,
    /// Decay `d` of `σ²_k = σ²·(1 − d)^k`.
    pub noise_decay: f64,
    /// Gradient updates of both networks per episode.
    pub updates_per_episode: usize,
    /// Scale the actor's gradient towards a bound by the distance to it
    /// (inverting gradients, Hausknecht & Stone 2016).
    pub inverting_gradients: bool,
    /// Which actor names the gains to deploy.
    #[serde(default)]
    pub deploy: Deployment,
    /// Episodes on a plant model identified from the baseline episode
    /// before the first episode on the plant (0: none; docs/TRAINING.md).
    #[serde(default)]
    pub pretrain_episodes: usize,
}

/// The policy whose action is deployed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Deployment {
    /// The actor itself (the paper).
    #[default]
    Actor,
    /// The target actor, the actor's weights Polyak-averaged with
    /// coefficient `polyak`: it follows the actor's trend without its
    /// update-to-update jitter.
    Target,
}

/// A DDPG agent on `state_dim` inputs and `action_dim` actions in `[−1, 1]`.
#[derive(Clone, Debug)]
pub struct Agent {
    hyper: Hyperparameters,
    actor: Network,
    critic: Network,
    actor_target: Network,
    critic_target: Network,
    actor_adam: Adam,
    critic_adam: Adam,
    buffer: ReplayBuffer,
    rng: Pcg64Mcg,
    state_dim: usize,
    action_dim: usize,
    episodes: i32,
}

impl Agent {
    /// Networks initialised from `seed`; targets start equal to them.
    pub fn new(state_dim: usize, action_dim: usize, hyper: Hyperparameters, seed: u64) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let actor = Network::mlp(state_dim, &hyper.hidden, action_dim, true, 3e-3, &mut rng);
        let critic = Network::mlp(
            state_dim + action_dim,
            &hyper.hidden,
            1,
            false,
            3e-3,
            &mut rng,
        );
        Self {
            actor_adam: Adam::new(actor.params.len(), hyper.actor_lr),
            critic_adam: Adam::new(critic.params.len(), hyper.critic_lr),
            actor_target: actor.clone(),
            critic_target: critic.clone(),
            buffer: ReplayBuffer::new(hyper.buffer),
            actor,
            critic,
            rng,
            state_dim,
            action_dim,
            episodes: 0,
            hyper,
        }
    }

    /// The deterministic action `μ(s)` in `[−1, 1]`.
    pub fn act(&self, state: &[f64]) -> Vec<f64> {
        self.action_of(&self.actor, state)
    }

    /// The deterministic action of the deployed policy
    /// ([`Hyperparameters::deploy`]).
    pub fn deployed(&self, state: &[f64]) -> Vec<f64> {
        let actor = match self.hyper.deploy {
            Deployment::Actor => &self.actor,
            Deployment::Target => &self.actor_target,
        };
        self.action_of(actor, state)
    }

    fn action_of(&self, actor: &Network, state: &[f64]) -> Vec<f64> {
        let x = DMatrix::from_column_slice(self.state_dim, 1, state);
        actor.forward(&x).iter().copied().collect()
    }

    /// Empties the replay buffer; networks, optimiser state and the noise
    /// schedule stay.
    pub fn forget_transitions(&mut self) {
        self.buffer = ReplayBuffer::new(self.hyper.buffer);
    }

    /// Standard deviation of the exploration noise now.
    pub fn noise_std(&self) -> f64 {
        (self.hyper.noise_variance * (1.0 - self.hyper.noise_decay).powi(self.episodes)).sqrt()
    }

    /// `μ(s)` plus Gaussian noise, clipped to `[−1, 1]`.
    pub fn explore(&mut self, state: &[f64]) -> Vec<f64> {
        let std = self.noise_std();
        let mut action = self.act(state);
        for a in &mut action {
            let noise: f64 = StandardNormal.sample(&mut self.rng);
            *a = (*a + std * noise).clamp(-1.0, 1.0);
        }
        action
    }

    /// Stores the episode's transition, runs the updates, decays the noise.
    pub fn learn(&mut self, transition: Transition) {
        self.buffer.push(transition);
        for _ in 0..self.hyper.updates_per_episode {
            self.update();
        }
        self.episodes = self.episodes.saturating_add(1);
    }

    fn update(&mut self) {
        if self.buffer.is_empty() {
            return;
        }
        let batch = self.buffer.sample(self.hyper.batch, &mut self.rng);
        let n = batch.len();
        let (s, a) = (self.state_dim, self.action_dim);
        let states = DMatrix::from_fn(s, n, |i, j| batch[j].state[i]);
        let critic_input = |actions: &DMatrix<f64>| {
            DMatrix::from_fn(s + a, n, |i, j| {
                if i < s {
                    states[(i, j)]
                } else {
                    actions[(i - s, j)]
                }
            })
        };
        let actions = DMatrix::from_fn(a, n, |i, j| batch[j].action[i]);
        let mut targets: Vec<f64> = batch.iter().map(|t| t.reward).collect();
        if self.hyper.gamma != 0.0 {
            let next = DMatrix::from_fn(s, n, |i, j| batch[j].next_state[i]);
            let next_actions = self.actor_target.forward(&next);
            let next_input = DMatrix::from_fn(s + a, n, |i, j| {
                if i < s {
                    next[(i, j)]
                } else {
                    next_actions[(i - s, j)]
                }
            });
            let q_next = self.critic_target.forward(&next_input);
            for (y, q) in targets.iter_mut().zip(q_next.iter()) {
                *y += self.hyper.gamma * q;
            }
        }

        // Critic: mean squared TD error.
        let cache = self.critic.forward_cached(&critic_input(&actions));
        let d_q = DMatrix::from_fn(1, n, |_, j| {
            2.0 * (cache.output[(0, j)] - targets[j]) / n as f64
        });
        let mut grads = vec![0.0; self.critic.params.len()];
        self.critic.backward(&cache, &d_q, Some(&mut grads));
        self.critic_adam.step(&mut self.critic.params, &grads);

        // Actor: ascend Q(s, μ(s)), i.e. descend −mean Q.
        let actor_cache = self.actor.forward_cached(&states);
        let q_cache = self
            .critic
            .forward_cached(&critic_input(&actor_cache.output));
        let d_input = self.critic.backward(
            &q_cache,
            &DMatrix::from_element(1, n, -1.0 / n as f64),
            None,
        );
        let mut d_action = d_input.rows(s, a).into_owned();
        if self.hyper.inverting_gradients {
            for (g, &p) in d_action.iter_mut().zip(actor_cache.output.iter()) {
                // −g is the ascent direction; shrink it by the room left.
                *g *= if -*g > 0.0 {
                    (1.0 - p) / 2.0
                } else {
                    (p + 1.0) / 2.0
                };
            }
        }
        let mut grads = vec![0.0; self.actor.params.len()];
        self.actor
            .backward(&actor_cache, &d_action, Some(&mut grads));
        self.actor_adam.step(&mut self.actor.params, &grads);

        let rho = self.hyper.polyak;
        for (target, source) in [
            (&mut self.actor_target, &self.actor),
            (&mut self.critic_target, &self.critic),
        ] {
            for (t, w) in target.params.iter_mut().zip(&source.params) {
                *t = rho * *t + (1.0 - rho) * w;
            }
        }
    }
}
