//! Deep deterministic policy gradient (Silver et al. 2014, Lillicrap et al.
//! 2015) as the paper's §2.2.2 and SEMANTICS §6 use it: one transition per
//! episode, actor and critic with layer normalisation, target networks with
//! Polyak averaging, a replay buffer, Adam, and decaying Gaussian
//! exploration added after the actor's `tanh`.

pub mod adam;
pub mod kernels;
pub mod network;
pub mod replay;
mod tuner;

pub use replay::Transition;
pub use tuner::{DdpgSettings, DdpgTuner, RewardScale, action_to_gains};

use adam::Adam;
use network::{Cache, Network};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use replay::ReplayBuffer;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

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

impl Hyperparameters {
    /// The paper's agent (its Table 2; the `paper` preset).
    pub fn paper() -> Self {
        Self {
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
            deploy: Deployment::Actor,
            pretrain_episodes: 0,
        }
    }

    /// The project's agent learning from scratch (the `model-free` preset;
    /// why each key differs from the paper's: docs/TRAINING.md).
    pub fn model_free() -> Self {
        Self {
            actor_lr: 1e-3,
            critic_lr: 3e-3,
            gamma: 0.0,
            polyak: 0.995,
            noise_decay: 0.002,
            updates_per_episode: 1,
            inverting_gradients: true,
            ..Self::paper()
        }
    }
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
    episodes: i32,
    work: Workspace,
    /// The buffers of a one-sample pass of the actor (or its target, of
    /// the same shape).
    single: RefCell<Cache>,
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
            work: Workspace::new(&actor, &critic, hyper.batch),
            single: RefCell::new(actor.cache(1)),
            actor_adam: Adam::new(actor.params.len(), narrow(hyper.actor_lr)),
            critic_adam: Adam::new(critic.params.len(), narrow(hyper.critic_lr)),
            actor_target: actor.clone(),
            critic_target: critic.clone(),
            buffer: ReplayBuffer::new(hyper.buffer),
            actor,
            critic,
            rng,
            state_dim,
            episodes: 0,
            hyper,
        }
    }

    /// The deterministic action `μ(s)` in `[−1, 1]`.
    pub fn act(&self, state: &[f32]) -> Vec<f32> {
        self.action_of(&self.actor, state)
    }

    /// The deterministic action of the deployed policy
    /// ([`Hyperparameters::deploy`]).
    pub fn deployed(&self, state: &[f32]) -> Vec<f32> {
        let actor = match self.hyper.deploy {
            Deployment::Actor => &self.actor,
            Deployment::Target => &self.actor_target,
        };
        self.action_of(actor, state)
    }

    fn action_of(&self, actor: &Network, state: &[f32]) -> Vec<f32> {
        // One sample's buffers, kept between calls: a one-sample pass is
        // short, and allocating its buffers every time dominated it.
        let mut cache = self.single.borrow_mut();
        cache.input_mut().copy_from_slice(state);
        actor.forward_cached(&mut cache);
        cache.output().to_vec()
    }

    /// Empties the replay buffer; networks, optimiser state and the noise
    /// schedule stay.
    pub fn forget_transitions(&mut self) {
        self.buffer = ReplayBuffer::new(self.hyper.buffer);
    }

    /// Standard deviation of the exploration noise now.
    pub fn noise_std(&self) -> f32 {
        narrow(
            (self.hyper.noise_variance * (1.0 - self.hyper.noise_decay).powi(self.episodes)).sqrt(),
        )
    }

    /// `μ(s)` plus Gaussian noise, clipped to `[−1, 1]`.
    pub fn explore(&mut self, state: &[f32]) -> Vec<f32> {
        let std = self.noise_std();
        let mut action = self.act(state);
        for a in &mut action {
            let noise: f32 = StandardNormal.sample(&mut self.rng);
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
        let s = self.state_dim;
        let work = &mut self.work;
        work.targets.clear();
        work.targets.extend(batch.iter().map(|t| t.reward));
        let gamma = narrow(self.hyper.gamma);
        if gamma != 0.0 {
            let actor = &mut work.actor;
            fill_rows(actor.input_mut(), n, 0, &batch, |t| &t.next_state);
            self.actor_target.forward_cached(actor);
            let critic = &mut work.critic;
            fill_rows(critic.input_mut(), n, 0, &batch, |t| &t.next_state);
            critic.input_mut()[s * n..].copy_from_slice(actor.output());
            self.critic_target.forward_cached(critic);
            for (y, q) in work.targets.iter_mut().zip(critic.output()) {
                *y += gamma * q;
            }
        }

        // Critic: mean squared TD error.
        let critic = &mut work.critic;
        fill_rows(critic.input_mut(), n, 0, &batch, |t| &t.state);
        fill_rows(critic.input_mut(), n, s, &batch, |t| &t.action);
        self.critic.forward_cached(critic);
        work.d_output.clear();
        work.d_output.extend(
            critic
                .output()
                .iter()
                .zip(&work.targets)
                .map(|(q, y)| 2.0 * (q - y) / n as f32),
        );
        work.critic_grads.fill(0.0);
        self.critic
            .backward(critic, &work.d_output, Some(&mut work.critic_grads));
        self.critic_adam
            .step(&mut self.critic.params, &work.critic_grads);

        // Actor: ascend Q(s, μ(s)), i.e. descend −mean Q.
        let actor = &mut work.actor;
        fill_rows(actor.input_mut(), n, 0, &batch, |t| &t.state);
        self.actor.forward_cached(actor);
        fill_rows(critic.input_mut(), n, 0, &batch, |t| &t.state);
        critic.input_mut()[s * n..].copy_from_slice(actor.output());
        self.critic.forward_cached(critic);
        work.d_output.clear();
        work.d_output.resize(n, -1.0 / n as f32);
        let d_input = self.critic.backward(critic, &work.d_output, None);
        work.d_action.clear();
        work.d_action.extend_from_slice(&d_input[s * n..]);
        if self.hyper.inverting_gradients {
            for (g, &p) in work.d_action.iter_mut().zip(actor.output()) {
                // −g is the ascent direction; shrink it by the room left.
                *g *= if -*g > 0.0 {
                    (1.0 - p) / 2.0
                } else {
                    (p + 1.0) / 2.0
                };
            }
        }
        work.actor_grads.fill(0.0);
        self.actor
            .backward(actor, &work.d_action, Some(&mut work.actor_grads));
        self.actor_adam
            .step(&mut self.actor.params, &work.actor_grads);

        let rho = narrow(self.hyper.polyak);
        for (target, source) in [
            (&mut self.actor_target, &self.actor),
            (&mut self.critic_target, &self.critic),
        ] {
            kernels::zip_apply(&mut target.params, &source.params, |t, w| {
                rho * t + (1.0 - rho) * w
            });
        }
    }
}

/// A hyperparameter (f64 in configurations) in the networks' precision.
#[allow(clippy::cast_possible_truncation)] // rounding is the point
fn narrow(value: f64) -> f32 {
    value as f32
}

/// Writes `field` of each transition into rows `first..` of a batch matrix
/// (one feature per row, samples contiguous).
fn fill_rows(
    matrix: &mut [f32],
    n: usize,
    first: usize,
    batch: &[&Transition],
    field: impl Fn(&Transition) -> &[f32],
) {
    let rows = matrix.chunks_exact_mut(n).skip(first);
    for (i, row) in rows
        .take(batch.first().map_or(0, |t| field(t).len()))
        .enumerate()
    {
        for (slot, t) in row.iter_mut().zip(batch) {
            *slot = field(t)[i];
        }
    }
}

/// The buffers of one update, allocated once.
#[derive(Clone, Debug)]
struct Workspace {
    actor: Cache,
    critic: Cache,
    actor_grads: Vec<f32>,
    critic_grads: Vec<f32>,
    targets: Vec<f32>,
    d_output: Vec<f32>,
    d_action: Vec<f32>,
}

impl Workspace {
    fn new(actor: &Network, critic: &Network, batch: usize) -> Self {
        Self {
            actor: actor.cache(batch),
            critic: critic.cache(batch),
            actor_grads: vec![0.0; actor.params.len()],
            critic_grads: vec![0.0; critic.params.len()],
            targets: Vec::with_capacity(batch),
            d_output: Vec::with_capacity(batch),
            d_action: Vec::new(),
        }
    }
}
