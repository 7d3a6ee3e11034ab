//! The episodic tuning loop of the paper's Algorithm 1, generic over where
//! episodes run ([`EpisodeRunner`]) and who proposes the gains ([`Tuner`]):
//! propose, run one supervised step test, learn, account, repeat.

use crate::error::{Error, Result};
use loop_file::LoopDefinition;
use pid_core::Gains;
use runners::{EpisodeRunner, SimulatedRunner};
use serde::Serialize;
use sim::stability::{ClosedLoop, Robustness, Scratch, heuristic_unstable};
use sim::{Episode, Simulator};
use std::time::Instant;
use tuners::Tuner;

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
    /// `Kp` that ran from sample 0: the proposal, or its projection when
    /// it was refused (or the baseline's, when the device could not run
    /// them): what the plant saw for `ran_samples` samples.
    pub ran_kp: f32,
    /// `τI` that ran from sample 0.
    pub ran_ti: f32,
    /// `τD` that ran from sample 0.
    pub ran_td: f32,
    /// Samples the `ran_*` gains ran for: the episode's length, or the
    /// sample of the switch (from which the baseline ran).
    pub ran_samples: u32,
    /// Implemented `Kp` (in force at the end: the baseline's once switched).
    pub implemented_kp: f32,
    /// Implemented `τI`.
    pub implemented_ti: f32,
    /// Implemented `τD`.
    pub implemented_td: f32,
    /// The score the tuner learnt from (DDPG: its reward).
    pub reward: f64,
    /// The episode's cost: its MSE, plus the effort part with `[objective] effort`.
    pub mse: f32,
    /// Whether the supervisor switched.
    pub switched: bool,
    /// Sample of the switch.
    pub switch_sample: Option<u32>,
    /// The tuner's exploration ([`tuners::Proposal::exploration`]).
    pub noise_std: f64,
    /// The explored gains were refused before they ran (outside the loop's
    /// robustness constraint): the episode ran their projection onto it,
    /// the implemented gains.
    pub refused: bool,
    /// `Kp` the tuner would deploy if stopped after this episode (DDPG: the
    /// deterministic actor's output), projected onto the constraint.
    pub deploy_kp: f32,
    /// Its `τI`.
    pub deploy_ti: f32,
    /// Its `τD`.
    pub deploy_td: f32,
    /// The deployable gains' noise-free, unsupervised cost on the model:
    /// never shown to the tuner; what `episodes_to_2pct` is judged by.
    pub deploy_mse: f32,
    /// Switched, or past the switch threshold at its end with no check
    /// left to see it (the last sample's blind spot): never the best.
    pub failed: bool,
}

/// The outcome of a run.
#[derive(Clone, Debug)]
pub struct Training {
    /// Every episode.
    pub rows: Vec<EpisodeRow>,
    /// The gains the tuner deploys at the end.
    pub final_gains: Gains,
    /// Their noise-free episode (supervised as in training).
    pub final_episode: Episode,
    /// MSE of the final gains without supervisor (comparable with the optimum).
    pub final_mse: f32,
    /// Spectral radius of the final gains' sampled closed loop.
    pub final_spectral_radius: f64,
    /// The episode of highest reward: the gains it ran and its MSE.
    pub best: (Gains, f32),
    /// The episode of lowest reward, simulated again.
    pub worst_episode: Episode,
    /// The last training episode, simulated again without noise.
    pub last_episode: Episode,
    /// MSE of the baseline's episode.
    pub baseline_mse: f32,
    /// MSE of the baseline's episode as the runner ran it (on the plant:
    /// the simulator's or the device's), when the run began with one.
    pub measured_baseline_mse: Option<f32>,
    /// `R_bmk` in force.
    pub benchmark_mse: f32,
    /// The supervisor's rule, as the gain table stores it.
    pub rule: pid_core::RuleSettings,
    /// The identified model the shield checked proposals on, in words;
    /// `None`: the loop's own (set by the caller that identified it).
    pub shield_model: Option<String>,
    /// Episodes whose implemented gains are unstable by the paper's rule.
    pub implemented_unstable_heuristic: usize,
    /// ... and by the spectral radius.
    pub implemented_unstable_exact: usize,
    /// Proposals refused before they ran (robustness constraint).
    pub refused: usize,
    /// Whether the final gains meet the robustness constraint.
    pub final_robust: bool,
    /// Wall time of the training loop.
    pub wall_s: f64,
    /// Time in the tuner's calls (propose, learn, recommend) per episode:
    /// the host's share of an episode, beside the plant's.
    pub tuner_s: Vec<f64>,
    /// The tuner's training on a model before the first episode, if asked.
    pub pretraining: Option<Pretraining>,
}

/// Episodes a tuner ran on a model of the plant before the plant's first:
/// host time, no plant time.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "kebab-case")]
pub enum Pretraining {
    /// It ran.
    Ran {
        /// The model.
        model: String,
        /// Its fit's error on the episode it was identified from
        /// ([`sim::identify::Fit::nrmse`]).
        nrmse: f64,
        /// The part of that error that is not white noise
        /// ([`crate::app::pretrain::systematic_nrmse`]).
        systematic_nrmse: f64,
        /// Episodes on the model.
        episodes: usize,
        /// Wall time.
        wall_s: f64,
    },
    /// It was asked for and left out.
    Skipped {
        /// Why.
        reason: String,
    },
}

/// A training in progress: where episodes run, the tuner, and the account
/// of the episodes so far, judged on the loop's model.
#[derive(Debug)]
pub struct Session<R, T> {
    runner: R,
    tuner: T,
    /// The loop's model, noise-free: the unsupervised episodes of the
    /// accounting, the deployable gains' costs, the evaluation episodes at
    /// the end.
    model: Simulator,
    /// The loop's exact sampled closed loop: the truth the accounting and
    /// the final verdicts are judged by.
    closed_loop: ClosedLoop,
    /// The one the constraint (the shield) checks proposals on: the same,
    /// or one on a model identified from data ([`Session::shield_on`]).
    shield_loop: ClosedLoop,
    /// The shield's model as a loop, noise-free and supervised as the loop
    /// is: with the shield on, a proposal whose episode on it the
    /// supervisor would switch, or whose cost would end past
    /// [`PREDICTED_COST_MARGIN`] of the threshold, is refused as well
    /// ([`Session::predicted_failure`]).
    predictor: Simulator,
    /// Whether proposals are checked on `predictor`: the shield is on and
    /// a plant, not the model itself, runs the episodes.
    predicts: bool,
    scratch: Scratch,
    robustness: Robustness,
    /// Where a refused proposal's episode is projected to: the constraint
    /// with the shield's bound tightened to the baseline's spectral radius
    /// ([`projection_target`]); the constraint itself on an identified
    /// model ([`Session::shield_on`]) and in a warm start on a model
    /// ([`pretrain`]), where no plant runs the episode.
    projection: Robustness,
    /// Where refused proposals are projected from unless the tuner names
    /// an admissible anchor ([`Tuner::anchor`]): the baseline in the
    /// case's parameterisation (Case 1's `τD = 2τI/3`), its `Kp` lowered
    /// until admissible, so that projections stay gains the tuner could
    /// propose; the baseline itself when no such point is admissible.
    anchor: Gains,
    /// The tuner's anchor ([`Tuner::anchor`]) once the constraint admits
    /// it, asked once per episode after it learnt.
    tuner_anchor: Option<Gains>,
    baseline_mse: f32,
    rows: Vec<EpisodeRow>,
    unstable_heuristic: usize,
    unstable_exact: usize,
    /// The last switched episode's implemented gains (the baseline, on a
    /// simulated loop) and their own unsupervised MSE and peak: most
    /// switched episodes implement the same gains, whose episode need not
    /// run again.
    switched_outcome: Option<(Gains, f32, f32)>,
    refused: usize,
    /// Time in the tuner's calls, per episode (s).
    tuner_s: Vec<f64>,
    started: Instant,
}

impl<R: EpisodeRunner, T: Tuner> Session<R, T> {
    /// A session of `definition`'s loop.
    ///
    /// # Errors
    /// [`Error::Setup`].
    pub fn new(definition: &LoopDefinition, runner: R, tuner: T) -> Result<Self> {
        let model = definition.noise_free().simulator()?;
        let closed_loop = model.closed_loop();
        let anchor = session_anchor(definition, &closed_loop);
        Ok(Self {
            anchor,
            tuner_anchor: None,
            shield_loop: closed_loop.clone(),
            predictor: model.clone(),
            predicts: definition.robustness.max_spectral_radius.is_some(),
            closed_loop,
            model,
            runner,
            tuner,
            scratch: Scratch::default(),
            robustness: definition.robustness,
            projection: projection_target(definition),
            baseline_mse: definition.baseline_mse,
            rows: Vec::new(),
            unstable_heuristic: 0,
            unstable_exact: 0,
            switched_outcome: None,
            refused: 0,
            tuner_s: Vec::new(),
            started: Instant::now(),
        })
    }

    /// The same session with the constraint checked on `model`'s closed
    /// loop instead of the loop's own (the shield on an identified model);
    /// the accounting stays on the loop's own.
    pub fn shield_on(mut self, definition: &LoopDefinition, model: Simulator) -> Self {
        self.shield_loop = model.closed_loop();
        self.predictor = model;
        // The baseline's spectral radius is known on the loop's model, not
        // on the identified one, whose bound is already the wider one that
        // covers the fit's error: projections stay on its edge (measured:
        // tightening them cost 2 of 10 noisy Case 2 runs their 2 %).
        self.projection = definition.robustness;
        self.anchor = session_anchor(definition, &self.shield_loop);
        self
    }

    /// One episode: propose, run, learn, account.
    ///
    /// A proposal outside the robustness constraint is refused: its gains
    /// never run. The episode runs the admissible gain set nearest it on the
    /// segment from the anchor ([`Session::project`]) instead, and the tuner
    /// learns that episode's cost times how far the proposal was outside
    /// ([`Robustness::excess`]): continuous at the constraint's edge and
    /// rising beyond it, so that the tuner is led back rather than walled
    /// off. With the shield on, so is a proposal the model predicts the
    /// supervisor would switch ([`Session::predicted_failure`]).
    ///
    /// # Errors
    /// The runner or the tuner failed; nothing of this episode is recorded.
    pub fn episode(&mut self) -> Result<&EpisodeRow> {
        let thinking = Instant::now();
        let proposal = self.tuner.propose()?;
        let mut tuner_s = thinking.elapsed().as_secs_f64();
        let excess = self.robustness.excess(&self.shield_loop, proposal.gains);
        let predicted = self.predicted_failure(proposal.gains);
        let refused = excess > 1.0 || predicted.is_some();
        let excess = excess.max(predicted.unwrap_or(1.0));
        let runs = if refused {
            let projection = self.projection;
            self.project(&projection, proposal.gains)
        } else {
            proposal.gains
        };
        let episode = self.runner.run_episode(runs)?;
        let record = episode.record;
        let thinking = Instant::now();
        let reward = if refused {
            self.tuner
                .refused(episode.cost() * excess as f32, &episode)?
        } else {
            self.tuner.observe(&episode)?
        };
        let recommended = self.tuner.deploy()?;
        tuner_s += thinking.elapsed().as_secs_f64();
        self.tuner_s.push(tuner_s);
        self.tuner_anchor = self
            .tuner
            .anchor()
            .filter(|&a| self.robustness.admits(&self.shield_loop, a));
        self.account(&episode);
        self.refused += usize::from(refused);
        let robustness = self.robustness;
        let deploy = self.project(&robustness, recommended);
        let deploy_mse = self.model.unsupervised_outcome(deploy).mse();
        let (gains, implemented, ran) = (proposal.gains, episode.implemented, episode.explored);
        self.rows.push(EpisodeRow {
            episode: self.rows.len(),
            explored_kp: gains.kp(),
            explored_ti: gains.ti(),
            explored_td: gains.td(),
            ran_kp: ran.kp(),
            ran_ti: ran.ti(),
            ran_td: ran.td(),
            ran_samples: record
                .switched_at
                .map_or(record.samples, |n| n.min(record.samples)),
            implemented_kp: implemented.kp(),
            implemented_ti: implemented.ti(),
            implemented_td: implemented.td(),
            reward,
            mse: episode.cost(),
            switched: record.switched_at.is_some(),
            switch_sample: record.switched_at,
            noise_std: proposal.exploration,
            refused,
            deploy_kp: deploy.kp(),
            deploy_ti: deploy.ti(),
            deploy_td: deploy.td(),
            deploy_mse,
            failed: record.failed,
        });
        self.rows
            .last()
            .ok_or_else(|| Error::invalid("no episode recorded"))
    }

    /// The gain set nearest `gains` that `constraint` admits, and whose
    /// episode the shield's model does not predict to fail, on the segment
    /// from the tuner's anchor when admissible, else the session's
    /// ([`Robustness::project_where`]).
    fn project(&mut self, constraint: &Robustness, gains: Gains) -> Gains {
        let anchor = self.tuner_anchor.unwrap_or(self.anchor);
        let (predictor, predicts) = (&mut self.predictor, self.predicts);
        constraint.project_where(&self.shield_loop, anchor, gains, |g| {
            !predicts || predicted_failure(predictor, g).is_none()
        })
    }

    /// With the shield on: `Some` when the supervisor would switch `gains`'
    /// episode on the shield's model, or its cost would end past
    /// [`PREDICTED_COST_MARGIN`] of the threshold. A plant episode would
    /// only confirm what the model says, at the cost of the worst episodes
    /// a supervised run has: a late switch, after which the baseline needs
    /// the rest of the episode. The value is the factor on the cost the
    /// tuner learns ([`Session::episode`]).
    fn predicted_failure(&mut self, gains: Gains) -> Option<f64> {
        if self.predicts {
            predicted_failure(&mut self.predictor, gains)
        } else {
            None
        }
    }

    /// Counts the episode's implemented gains if they are unstable, by the
    /// paper's rule and by the spectral radius.
    fn account(&mut self, episode: &Episode) {
        let implemented = episode.implemented;
        // An episode the supervisor did not switch is its gains' own episode.
        let (mse, peak) = if episode.record.switched_at.is_none() {
            (episode.metrics.mse, episode.metrics.peak(episode.setpoint))
        } else {
            self.own_outcome_of_switched(implemented)
        };
        self.unstable_heuristic += usize::from(heuristic_unstable(
            mse,
            peak,
            episode.setpoint,
            self.model.benchmark_mse(),
        ));
        self.unstable_exact += usize::from(
            self.closed_loop
                .is_unstable_with(implemented, &mut self.scratch),
        );
    }

    /// The own unsupervised MSE and peak of a switched episode's
    /// implemented gains, simulated once while they stay the same.
    fn own_outcome_of_switched(&mut self, implemented: Gains) -> (f32, f32) {
        match self.switched_outcome {
            Some((gains, mse, peak)) if gains == implemented => (mse, peak),
            _ => {
                let own = self.model.unsupervised_outcome(implemented);
                self.switched_outcome = Some((implemented, own.mse(), own.peak));
                (own.mse(), own.peak)
            }
        }
    }

    /// The gains the tuner would deploy now.
    ///
    /// # Errors
    /// The tuner has diverged.
    pub fn deploy(&self) -> Result<Gains> {
        Ok(self.tuner.deploy()?)
    }

    /// The loop's model, for evaluation episodes.
    pub fn model(&mut self) -> &mut Simulator {
        &mut self.model
    }

    /// Ends the training: the final gains, best and worst episodes.
    ///
    /// # Errors
    /// No episode ran, or the tuner has diverged.
    pub fn finish(mut self) -> Result<Training> {
        let wall_s = self.started.elapsed().as_secs_f64();
        // Never adopted outside the constraint: the deployed gains are the
        // tuner's, projected onto it.
        let robustness = self.robustness;
        let final_gains = self.project(&robustness, self.tuner.deploy()?);
        let final_episode = self.model.episode(final_gains);
        let final_mse = self.model.unsupervised_outcome(final_gains).mse();
        let by_reward = |a: &&EpisodeRow, b: &&EpisodeRow| a.reward.total_cmp(&b.reward);
        // The gains an episode ran from its start: a refused proposal's
        // projection (its implemented gains are the baseline's once
        // switched).
        let ran = |r: &EpisodeRow| Gains::new(r.ran_kp, r.ran_ti, r.ran_td);
        let none = || Error::invalid("no episode ran");
        // A failed episode's gains are never reported as the best, unless
        // every episode failed.
        let best = self
            .rows
            .iter()
            .filter(|r| !r.failed)
            .max_by(by_reward)
            .or_else(|| self.rows.iter().max_by(by_reward))
            .ok_or_else(none)?;
        let worst = self.rows.iter().min_by(by_reward).ok_or_else(none)?;
        let last = self.rows.last().ok_or_else(none)?;
        let best = (ran(best)?, best.mse);
        let (worst, last) = (ran(worst)?, ran(last)?);
        let worst_episode = self.model.episode(worst);
        let last_episode = self.model.episode(last);
        Ok(Training {
            benchmark_mse: self.model.benchmark_mse(),
            rule: self.model.rule().settings(),
            shield_model: None,
            final_spectral_radius: self.closed_loop.spectral_radius(final_gains),
            rows: self.rows,
            final_gains,
            final_episode,
            final_mse,
            best,
            worst_episode,
            last_episode,
            baseline_mse: self.baseline_mse,
            measured_baseline_mse: None,
            implemented_unstable_heuristic: self.unstable_heuristic,
            implemented_unstable_exact: self.unstable_exact,
            refused: self.refused,
            final_robust: self.robustness.admits(&self.closed_loop, final_gains),
            wall_s,
            tuner_s: self.tuner_s,
            pretraining: None,
        })
    }
}

impl<T: Tuner> Session<SimulatedRunner, T> {
    /// Scales the simulated plant's gain by `factor` (the paper's
    /// adaptivity experiment changes `K` only), in the runner, in the
    /// model the session judges by and in the shield's.
    ///
    /// # Errors
    /// A non-finite factor.
    pub fn set_gain_factor(&mut self, factor: f64) -> Result<()> {
        self.runner.simulator_mut().set_gain_factor(factor)?;
        self.model.set_gain_factor(factor)?;
        self.closed_loop = self.model.closed_loop();
        self.shield_loop = self.closed_loop.clone();
        self.predictor = self.model.clone();
        self.switched_outcome = None;
        // Admitted on the old plant is not admitted on this one.
        self.tuner_anchor = self
            .tuner_anchor
            .filter(|&a| self.robustness.admits(&self.shield_loop, a));
        Ok(())
    }
}

/// The part of the threshold an episode on the shield's model may reach:
/// the plant differs from its model, and noise adds to the cost. Admitted
/// episodes end up on this edge (a refused proposal's projection), and with
/// the threshold itself as the edge, noisy episodes on an identified model
/// ended past it unswitched (docs/BENCHMARKS.md, "Shield and supervisor
/// rules").
const PREDICTED_COST_MARGIN: f32 = 0.9;

/// `Some(factor)` when `gains`' episode on `model` switches, ends past the
/// threshold, or ends past [`PREDICTED_COST_MARGIN`] of it: the episode's
/// own unsupervised cost over that bound, within `[1, 2]` (the
/// constraint's bounds cap their ratios at 2 too), so that the tuner learns
/// how far over it was without a wall.
fn predicted_failure(model: &mut Simulator, gains: Gains) -> Option<f64> {
    let bound = PREDICTED_COST_MARGIN * model.threshold();
    let record = model.outcome(gains).record;
    if record.switched_at.is_none() && !record.failed && record.running_reward <= bound {
        return None;
    }
    // On the supervisor's scale, as the bound: the running reward alone.
    let own = model.unsupervised_outcome(gains).record.running_reward;
    Some(f64::from(own / bound).clamp(1.0, 2.0))
}

/// The constraint a refused proposal's episode is projected onto: the
/// loop's, with the shield's bound `ρ_max` tightened to the baseline's own
/// spectral radius, so that a projected episode is never less damped than
/// the baseline the user trusts. A projection onto the shield's edge itself
/// ran loops whose slowest mode barely decays (`ρ` 0.9995 in the paper's
/// Case 2), which the supervisor then switched late: the worst supervised
/// episodes of `model-free` under the shield were all such projections
/// (docs/BENCHMARKS.md, "Shield and supervisor rules"). Not with a bound on
/// `Ms` or the margins: their edge is well damped already and is where the
/// constrained optimum lies, and pulling projections off it cost the suite's
/// `Ms ≤ 2` runs up to 9 % of their cost (measured, docs/results/SUITE.md).
fn projection_target(definition: &LoopDefinition) -> Robustness {
    let robustness = definition.robustness;
    let baseline = definition.baseline_spectral_radius;
    let margins = robustness.max_ms.is_some()
        || robustness.min_phase_margin_deg.is_some()
        || robustness.min_gain_margin_db.is_some();
    match robustness.max_spectral_radius {
        Some(bound) if baseline < bound && !margins => Robustness {
            max_spectral_radius: Some(baseline),
            ..robustness
        },
        _ => robustness,
    }
}

/// The baseline in the case's parameterisation, its `Kp` lowered until
/// `closed_loop` admits it; the baseline itself when nothing is admitted.
fn session_anchor(definition: &LoopDefinition, closed_loop: &ClosedLoop) -> Gains {
    let b = definition.setup.baseline;
    (0..12)
        .filter_map(|k| {
            let kp = b.kp() * 0.7f32.powi(k);
            definition.case.gains(kp, b.ti(), b.td()).ok()
        })
        .find(|&g| definition.robustness.admits(closed_loop, g))
        .unwrap_or(b)
}

/// Trains `tuner` for `episodes` episodes of a session of `model_loop`,
/// nothing recorded, and hands it back: the warm start of a tuner on a
/// model of the plant. Returns the wall time too.
///
/// # Errors
/// As [`Session::episode`].
pub fn pretrain<T: Tuner>(
    tuner: T,
    model_loop: &LoopDefinition,
    episodes: usize,
) -> Result<(T, f64)> {
    let mut session = Session::new(model_loop, SimulatedRunner::new(model_loop)?, tuner)?;
    // No plant runs these episodes: projections stay on the constraint's
    // edge, where the tuner learns where the edge is, and an episode the
    // model would switch costs nothing, so it runs and teaches the tuner.
    session.projection = model_loop.robustness;
    session.predicts = false;
    for _ in 0..episodes {
        session.episode()?;
    }
    Ok((session.tuner, session.started.elapsed().as_secs_f64()))
}

/// Runs `episodes` episodes of a session; `on_episode` sees every row as
/// it is made.
///
/// # Errors
/// As [`Session::episode`] and [`Session::finish`].
pub fn train<R: EpisodeRunner, T: Tuner>(
    mut session: Session<R, T>,
    episodes: usize,
    mut on_episode: impl FnMut(&EpisodeRow),
) -> Result<Training> {
    for _ in 0..episodes {
        on_episode(session.episode()?);
    }
    session.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TrainConfig;
    use tuners::Proposal;

    /// Proposes the same gains every episode.
    struct Fixed(Gains);

    impl Tuner for Fixed {
        fn propose(&mut self) -> tuners::Result<Proposal> {
            Ok(Proposal {
                gains: self.0,
                exploration: 0.0,
            })
        }
        fn observe(&mut self, episode: &Episode) -> tuners::Result<f64> {
            Ok(f64::from(episode.record.running_reward))
        }
        fn refused(&mut self, penalty: f32, _: &Episode) -> tuners::Result<f64> {
            Ok(f64::from(penalty))
        }
        fn deploy(&self) -> tuners::Result<Gains> {
            Ok(self.0)
        }
    }

    /// The paper's loop, Case 2, with the shield on or off.
    fn paper_loop(shield: bool) -> LoopDefinition {
        let text = format!("[tuning]\nshield = {shield}\n");
        let config = TrainConfig::from_text(
            &text,
            std::path::Path::new("t.toml"),
            "model-free",
            sim::Case::Two,
        )
        .unwrap();
        config.loop_definition().unwrap()
    }

    fn one_episode(definition: &LoopDefinition, gains: Gains) -> EpisodeRow {
        let runner = SimulatedRunner::new(definition).unwrap();
        let mut session = Session::new(definition, runner, Fixed(gains)).unwrap();
        session.episode().unwrap().clone()
    }

    #[test]
    fn the_shield_refuses_what_its_model_predicts_the_supervisor_would_switch() {
        // No control at all: a stable loop (the plant's own poles), whose
        // constant error takes the running cost past R_bmk at sample 54.
        let idle = Gains::new(0.0, 10.0, 1.0).unwrap();
        let open = one_episode(&paper_loop(false), idle);
        assert!(!open.refused && open.switched);
        let shielded = one_episode(&paper_loop(true), idle);
        assert!(shielded.refused && !shielded.switched, "{shielded:?}");
        assert!(shielded.implemented_kp > 0.0);
        assert!(shielded.mse <= PREDICTED_COST_MARGIN * 15.0);
        // Scored as at least the episode that ran in its place.
        assert!(shielded.reward >= f64::from(shielded.mse));
        // What the supervisor leaves alone, the shield does too.
        let good = Gains::new(3.0, 15.0, 5.5).unwrap();
        let row = one_episode(&paper_loop(true), good);
        assert!(!row.refused && !row.switched);
    }
}
