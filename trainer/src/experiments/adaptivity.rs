//! SEMANTICS §8: after Case 2's training the plant gain ramps 0.3 → 0.5 over
//! `ramp` episodes, then holds; the learning agent, the gain-scheduled PID
//! and the fixed baseline run on the same plant each episode.

use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::session::Session;
use loop_file::LoopDefinition;
use pid_core::Gains;
use runners::{EpisodeRunner, SimulatedRunner};
use serde::Serialize;
use sim::{Case, Simulator, Sopdt, gain_schedule, paper_limits};
use tuners::DdpgTuner;

/// Per episode after training.
#[derive(Clone, Debug, Serialize)]
pub struct AdaptRow {
    /// Episode number, counting the training episodes.
    pub episode: usize,
    /// Plant gain `K` of the episode.
    pub plant_gain: f64,
    /// MSE of the learning agent's (explored, supervised) episode.
    pub agent_mse: f32,
    /// MSE of the gain-scheduled PID (true `K` given to it).
    pub scheduled_mse: f32,
    /// MSE of the fixed baseline.
    pub baseline_mse: f32,
}

/// A deterministic-policy response at one episode.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Episode.
    pub episode: usize,
    /// Plant gain then.
    pub plant_gain: f64,
    /// The policy's gains then.
    pub gains: Gains,
    /// Its response.
    pub y: Vec<f32>,
}

/// The outcome of one seed.
#[derive(Clone, Debug)]
pub struct Adaptation {
    /// Every episode after training.
    pub rows: Vec<AdaptRow>,
    /// Policy responses before, during and after the change.
    pub snapshots: Vec<Snapshot>,
    /// Final responses at `K = 0.5`: agent's deterministic gains, scheduled, baseline.
    pub final_responses: [(Gains, f32, Vec<f32>, Vec<f32>); 3],
}

/// Trains `config` (Case 2) on `definition`, then runs `ramp + hold` more
/// episodes.
///
/// # Errors
/// A plant that is not second order, or a failed episode.
pub fn run(
    config: &TrainConfig,
    definition: &LoopDefinition,
    ramp: usize,
    hold: usize,
) -> Result<Adaptation> {
    let model = &definition.setup.model;
    let (k0, k1) = (model.static_gain(), 0.5);
    let plant = Sopdt::from_model(model)
        .ok_or_else(|| Error::invalid("adaptivity needs an SOPDT plant"))?;
    let mut runner = SimulatedRunner::new(definition)?;
    let baseline_episode = runner.run_episode(definition.setup.baseline)?;
    let tuner = DdpgTuner::new(
        &config.ddpg_settings(),
        config.seed,
        definition,
        &baseline_episode,
    );
    let mut session = Session::new(definition, runner, tuner)?;
    for _ in 0..config.episodes {
        session.episode()?;
    }
    let schedule = gain_schedule(&plant, paper_limits(Case::Two))?;
    let baseline = definition.setup.baseline;
    let mut comparator = definition.evaluation().simulator()?;
    let total = ramp + hold;
    let marks = [0, ramp / 2, ramp, total.saturating_sub(1)];
    let mut rows = Vec::with_capacity(total);
    let mut snapshots = Vec::new();
    let mut plant_gain = k0;
    for i in 0..total {
        let k = k0 + (k1 - k0) * (i as f64 / ramp.max(1) as f64).min(1.0);
        // Discretise again only while the gain moves, not through the hold.
        if k != plant_gain {
            session.set_gain_factor(k / k0)?;
            comparator.set_gain_factor(k / k0)?;
            plant_gain = k;
        }
        if marks.contains(&i) {
            let gains = session.deploy()?;
            let y = comparator.episode(gains).y;
            snapshots.push(Snapshot {
                episode: config.episodes + i,
                plant_gain: k,
                gains,
                y,
            });
        }
        let agent_mse = session.episode()?.mse;
        let scheduled = schedule.gains_at(k as f32)?;
        rows.push(AdaptRow {
            episode: config.episodes + i,
            plant_gain: k,
            agent_mse,
            scheduled_mse: comparator.unsupervised_outcome(scheduled).mse(),
            baseline_mse: comparator.unsupervised_outcome(baseline).mse(),
        });
    }
    let agent_gains = session.deploy()?;
    let scheduled = schedule.gains_at(k1 as f32)?;
    let response = |sim: &mut Simulator, g: Gains| {
        let e = sim.episode(g);
        (g, e.metrics.mse, e.y, e.u)
    };
    let final_responses = [
        response(&mut comparator, agent_gains),
        response(&mut comparator, scheduled),
        response(&mut comparator, baseline),
    ];
    Ok(Adaptation {
        rows,
        snapshots,
        final_responses,
    })
}
