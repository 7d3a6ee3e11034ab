//! Safe Bayesian optimisation on the tuner seam: a Gaussian process of the
//! episode's log cost over the normalised gains, proposals only where its
//! upper confidence bound stays below the supervisor's switching level
//! (SafeOpt's rule on the cost itself), and a plant model identified from
//! the baseline episode as the process's prior mean (docs/TUNERS.md).

use crate::error::{Error, Result};
use crate::gp::{GaussianProcess, Hyperparameters, Prior, Priors};
use crate::{Proposal, Tuner, action_to_gains};
use loop_file::LoopDefinition;
use pid_core::{Gains, ParamRanges};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use sim::identify::{Record, Structure, identify_among};
use sim::stability::{ClosedLoop, Robustness};
use sim::{Case, Episode, PlantModel, Simulator, refine_optimum_from};

/// Where the safe-bo tuner's plant model comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PriorModel {
    /// Fitted to the baseline episode's own `u` and `y` (what a device
    /// loop has).
    Identified,
    /// The loop file's `[plant]` (the paper's plant without one): in the
    /// simulator this is the plant itself.
    Given,
    /// None: the process learns the cost alone.
    None,
}

/// The safe Bayesian-optimisation tuner's settings (`[safe_bo]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafeBoSettings {
    /// Confidence multiplier of the safety test: a proposal's predicted log
    /// cost plus `beta` standard deviations must stay below the safe level.
    pub beta: f64,
    /// Exploration weight: among safe points, the least predicted log cost
    /// minus `explore` standard deviations is proposed.
    pub explore: f64,
    /// The safe level as a fraction of the supervisor's switching level
    /// `λ·R_bmk`.
    pub safe_fraction: f64,
    /// The plant model of the prior mean (and whose optimum is the first
    /// proposal).
    pub model: PriorModel,
    /// Quasi-random candidate points over the normalised gains.
    pub candidates: usize,
}

impl Default for SafeBoSettings {
    fn default() -> Self {
        Self {
            beta: 2.0,
            explore: 1.0,
            safe_fraction: 1.0,
            model: PriorModel::Identified,
            candidates: 1024,
        }
    }
}

/// The model's predicted cost is capped this many times the safe level
/// above it: beyond, the model says only "unsafe", and an unstable loop's
/// enormous cost would dominate the process's fit.
const PRIOR_CAP: f64 = 4.0;

/// The gain factor a start proposal must leave on the identified model
/// before its loop is unstable: the model may be wrong in gain by this much.
const START_GAIN_MARGIN: f64 = 1.5;

/// How much the start proposal's robustness constraint is tightened:
/// bounds on `Ms` divided by it, on the margins multiplied by it.
const START_TIGHTENING: f64 = 1.1;

/// Points around the incumbent searched each episode, at each scale.
const LOCAL_CANDIDATES: usize = 96;

/// Steps (unit-cube units) of the local search around the incumbent.
const LOCAL_SCALES: [f64; 3] = [0.01, 0.04, 0.15];

/// Nelder–Mead iterations of each hyperparameter fit.
const FIT_ITERATIONS: u64 = 80;

/// The prior on the hyperparameters, in unit-cube and log-cost units.
pub const PRIORS: Priors = Priors {
    lengthscale: Prior {
        median: 0.3,
        log_std: 1.0,
        min: 0.02,
        max: 5.0,
    },
    signal: Prior {
        median: 0.5,
        log_std: 1.0,
        min: 0.01,
        max: 5.0,
    },
    noise: Prior {
        median: 0.01,
        log_std: 1.5,
        min: 1e-4,
        max: 1.0,
    },
    mean_std: 0.5,
};

/// The plant model identified from the baseline episode, simulated in the
/// loop's own setup: the process's prior mean.
#[derive(Clone, Debug)]
struct ModelPrior {
    sim: Simulator,
    closed_loop: ClosedLoop,
}

impl ModelPrior {
    /// The best fit (by AIC) to the baseline episode's `u` and `y`;
    /// `None` when nothing fits or the model's loop cannot be built.
    fn identify(definition: &LoopDefinition, baseline: &Episode) -> Option<Self> {
        let fit = identify_among(&Record::from(baseline), &Structure::PRIOR)
            .ok()?
            .into_iter()
            .next()?;
        Self::of(definition, fit.model().ok()?)
    }

    /// The loop of `definition` around `model` ([`LoopDefinition::with_plant`]).
    fn of(definition: &LoopDefinition, model: PlantModel) -> Option<Self> {
        let sim = definition.with_plant(model).simulator().ok()?;
        let closed_loop = sim.closed_loop();
        Some(Self { sim, closed_loop })
    }

    /// The model's supervised episode cost of `gains`.
    fn cost(&mut self, gains: Gains) -> f64 {
        f64::from(self.sim.outcome(gains).mse())
    }

    /// `ln(cost / scale)` of `gains` on the model, at most `cap` (and `cap`
    /// for a cost that is not a positive number).
    fn log_cost(&mut self, gains: Gains, scale: f64, cap: f64) -> f64 {
        let cost = self.cost(gains);
        if cost.is_finite() && cost > 0.0 {
            (cost / scale).ln().min(cap)
        } else {
            cap
        }
    }
}

/// The safe Bayesian-optimisation tuner.
#[derive(Debug)]
pub struct SafeBoTuner {
    case: Case,
    ranges: ParamRanges,
    settings: SafeBoSettings,
    prior: Option<ModelPrior>,
    /// Costs are learnt as `ln(cost / scale)`, `scale` the baseline's.
    scale: f64,
    /// `ln` of the supervisor's switching level `λ·R_bmk` over `scale`:
    /// proposals keep their upper confidence bound below it.
    safe_level: f64,
    /// Observed points, their log costs and the prior mean there.
    inputs: Vec<Vec<f64>>,
    targets: Vec<f64>,
    priors_at_inputs: Vec<f64>,
    /// Which observations ran (not a refused proposal's penalty).
    ran: Vec<bool>,
    /// The process of the residual `log cost − prior mean`; `None` before
    /// the first observation.
    gp: Option<GaussianProcess>,
    /// The observation the tuner deploys: of those that ran, the one of
    /// least posterior mean (found at each refit).
    incumbent: Option<usize>,
    /// Quasi-random points over the cube, and the prior mean at each.
    global: Vec<Vec<f64>>,
    global_priors: Vec<f64>,
    /// The first proposal: the model's optimum, when it is safe to run.
    start: Option<Vec<f64>>,
    pending: Option<Vec<f64>>,
    rng: Pcg64Mcg,
    episodes: usize,
}

impl SafeBoTuner {
    /// A tuner with the `[safe_bo]` `settings`, seeded by `seed`, that
    /// starts from `baseline`, the baseline's episode, on the loop of
    /// `definition` (its case, ranges, grid and constraint).
    ///
    /// # Errors
    /// The loop cannot be simulated, or the baseline's episode cost is not
    /// a positive finite number.
    pub fn new(
        settings: &SafeBoSettings,
        seed: u64,
        definition: &LoopDefinition,
        baseline: &Episode,
    ) -> Result<Self> {
        let case = definition.case;
        let cost = f64::from(baseline.cost());
        if !(cost.is_finite() && cost > 0.0) {
            return Err(Error::BaselineCost(cost));
        }
        let benchmark_mse = definition.benchmark_mse();
        // The safe level is on the supervisor's scale, the running reward;
        // an effort part ([`sim::Effort`]) scales it as it scales the
        // baseline's cost.
        let running = f64::from(baseline.record.running_reward);
        let effort_scale = if running > 0.0 { cost / running } else { 1.0 };
        let safe_cost = settings.safe_fraction
            * f64::from(definition.setup.lambda)
            * f64::from(benchmark_mse)
            * effort_scale;
        let prior = match settings.model {
            PriorModel::Identified => ModelPrior::identify(definition, baseline),
            PriorModel::Given => ModelPrior::of(definition, definition.setup.model.clone()),
            PriorModel::None => None,
        };
        let dims = case.dims();
        // τI = 0 is no integral action, not the limit of a short integral
        // time: the cost jumps there, and the reference map leaves it out
        // (SEMANTICS §7); the tuner's τI starts one grid step up instead.
        let mut ranges = definition.ranges;
        if ranges.ti.min == 0.0 {
            ranges.ti.min = definition.grid.steps[1].min(ranges.ti.max);
        }
        let mut tuner = Self {
            case,
            ranges,
            settings: *settings,
            prior,
            scale: cost,
            safe_level: (safe_cost / cost).ln(),
            inputs: Vec::new(),
            targets: Vec::new(),
            priors_at_inputs: Vec::new(),
            ran: Vec::new(),
            gp: None,
            incumbent: None,
            global: Vec::new(),
            global_priors: Vec::new(),
            start: None,
            pending: None,
            rng: Pcg64Mcg::seed_from_u64(seed),
            episodes: 0,
        };
        (tuner.global, tuner.global_priors) = (1..=settings.candidates)
            .map(|i| {
                let x = halton(i, dims);
                let m = tuner.prior_mean(&x);
                (x, m)
            })
            .unzip();
        if let Some(mut model) = tuner.prior.take() {
            tuner.start = tuner.model_start(&mut model, definition);
            tuner.prior = Some(model);
        }
        // The baseline's episode is an observation where the case can
        // express its gains; Case 1 cannot express a baseline whose
        // `τD ≠ 2τI/3`, and its cost at the nearest point would mislead.
        let b = definition.setup.baseline;
        let x = tuner.unit(b);
        let expressible = tuner.gains(&x).is_some_and(|g| {
            let close = |a: f32, b: f32| (a - b).abs() <= 1e-4 * b.abs().max(1.0);
            close(g.kp(), b.kp()) && close(g.ti(), b.ti()) && close(g.td(), b.td())
        });
        if expressible {
            tuner.push(x, 0.0, true)?;
            tuner.refit()?;
        }
        Ok(tuner)
    }

    /// The identified model's optimum under the loop's robustness
    /// constraint tightened by [`START_TIGHTENING`] (the model is not the
    /// plant: an optimum on the constraint's edge of the model can lie
    /// outside it on the plant), its `Kp` lowered until the model's loop
    /// keeps [`START_GAIN_MARGIN`]; `None` when none is found or it is not
    /// below the safe level on the model.
    fn model_start(&self, model: &mut ModelPrior, definition: &LoopDefinition) -> Option<Vec<f64>> {
        let constraint = tightened(definition.robustness);
        let mut ranked: Vec<usize> = (0..self.global.len()).collect();
        ranked.sort_by(|&a, &b| self.global_priors[a].total_cmp(&self.global_priors[b]));
        // Nelder–Mead projects onto the constraint from its start: the
        // starts must be admissible.
        let starts: Vec<Gains> = ranked
            .iter()
            .filter_map(|&i| self.gains(&self.global[i]))
            .filter(|&g| constraint.admits(&model.closed_loop, g))
            .take(3)
            .collect();
        let optimum = refine_optimum_from(
            &model.sim,
            self.case,
            &definition.grid,
            &constraint,
            &starts,
        )?;
        let g = optimum.gains;
        (0..20)
            .filter_map(|k| {
                self.case
                    .gains(g.kp() * 0.9f32.powi(k), g.ti(), g.td())
                    .ok()
            })
            .find(|&gains| {
                constraint.admits(&model.closed_loop, gains)
                    && !model.closed_loop.is_unstable(gains)
                    && model
                        .closed_loop
                        .margins(gains)
                        .gain_margin
                        .is_none_or(|m| m >= START_GAIN_MARGIN)
            })
            .filter(|&gains| (model.cost(gains) / self.scale).ln() < self.safe_level)
            .map(|gains| self.unit(gains))
    }

    /// The prior mean at `x`: the model's capped log cost, or 0 (the
    /// process's constant mean does the rest) without a model.
    fn prior_mean(&mut self, x: &[f64]) -> f64 {
        let cap = self.safe_level + PRIOR_CAP.ln();
        match (self.gains(x), self.prior.as_mut()) {
            (Some(gains), Some(model)) => model.log_cost(gains, self.scale, cap),
            _ => 0.0,
        }
    }

    /// The gains of a point of the unit cube.
    fn gains(&self, x: &[f64]) -> Option<Gains> {
        let action: Vec<f64> = x.iter().map(|v| 2.0 * v - 1.0).collect();
        action_to_gains(self.case, &self.ranges, &action)
    }

    /// The point of the unit cube of `gains` (clamped to the ranges).
    fn unit(&self, gains: Gains) -> Vec<f64> {
        let r = self.ranges;
        [(gains.kp(), r.kp), (gains.ti(), r.ti), (gains.td(), r.td)]
            .iter()
            .take(self.case.dims())
            .map(|&(v, range)| {
                let width = range.max - range.min;
                if width > 0.0 {
                    f64::from(((v - range.min) / width).clamp(0.0, 1.0))
                } else {
                    0.5
                }
            })
            .collect()
    }

    /// Adds an observation; [`SafeBoTuner::refit`] then learns from it.
    fn push(&mut self, x: Vec<f64>, target: f64, ran: bool) -> Result<()> {
        if !target.is_finite() {
            return Err(Error::NonFinite {
                episode: self.episodes,
                what: "the episode's log cost",
            });
        }
        let m = self.prior_mean(&x);
        self.inputs.push(x);
        self.targets.push(target);
        self.priors_at_inputs.push(m);
        self.ran.push(ran);
        Ok(())
    }

    /// Refits the process to every observation and finds the incumbent.
    fn refit(&mut self) -> Result<()> {
        let residuals: Vec<f64> = self
            .targets
            .iter()
            .zip(&self.priors_at_inputs)
            .map(|(t, m)| t - m)
            .collect();
        let start = self.gp.as_ref().map_or_else(
            || Hyperparameters::medians(&PRIORS, self.case.dims()),
            |gp| gp.hyperparameters().clone(),
        );
        let gp = GaussianProcess::optimise(
            self.inputs.clone(),
            &residuals,
            &PRIORS,
            start,
            FIT_ITERATIONS,
        )
        .ok_or(Error::GaussianProcess)?;
        self.gp = Some(gp);
        self.incumbent = self.best_observed();
        Ok(())
    }

    /// The proposal in flight, which the episode being learnt ran.
    fn take_pending(&mut self) -> Result<Vec<f64>> {
        self.pending
            .take()
            .ok_or(Error::Unproposed { tuner: "safe-bo" })
    }

    /// `ln(cost / scale)`: what the process learns.
    fn log_cost(&self, cost: f32) -> f64 {
        (f64::from(cost) / self.scale).ln()
    }

    /// Points around `centre` at each local scale, inside the cube.
    fn local_points(&mut self, centre: &[f64]) -> Vec<Vec<f64>> {
        let mut points = Vec::with_capacity(LOCAL_CANDIDATES * LOCAL_SCALES.len());
        for scale in LOCAL_SCALES {
            for _ in 0..LOCAL_CANDIDATES {
                points.push(
                    centre
                        .iter()
                        .map(|&c| {
                            let step: f64 = self.rng.sample(StandardNormal);
                            (c + scale * step).clamp(0.0, 1.0)
                        })
                        .collect(),
                );
            }
        }
        points
    }

    /// The process's mean and standard deviation at each of `points`.
    fn predict(&self, points: &[Vec<f64>]) -> Vec<(f64, f64)> {
        match &self.gp {
            Some(gp) => gp.predict_many(points),
            None => vec![(0.0, PRIORS.signal.median); points.len()],
        }
    }

    /// The process's standard deviation at `x`.
    fn uncertainty(&self, x: &[f64]) -> f64 {
        self.gp
            .as_ref()
            .map_or(PRIORS.signal.median, |gp| gp.predict(x).1)
    }

    /// The observed point that ran with the least posterior mean.
    fn best_observed(&self) -> Option<usize> {
        let predictions = self.predict(&self.inputs);
        (0..self.inputs.len())
            .filter(|&i| self.ran[i])
            .min_by(|&a, &b| {
                let mean = |i: usize| self.priors_at_inputs[i] + predictions[i].0;
                mean(a).total_cmp(&mean(b))
            })
    }

    /// The safe point of least lower confidence bound among the global and
    /// local candidates; when none is safe, the point of least upper bound
    /// (the one most likely to be).
    fn acquire(&mut self) -> (Vec<f64>, f64) {
        let incumbent = self
            .incumbent
            .and_then(|i| self.inputs.get(i).cloned())
            .unwrap_or_else(|| vec![0.5; self.case.dims()]);
        let local = self.local_points(&incumbent);
        let local_priors: Vec<f64> = local.iter().map(|x| self.prior_mean(x)).collect();
        let points = self
            .global
            .iter()
            .zip(&self.global_priors)
            .chain(local.iter().zip(&local_priors));
        let predictions = self
            .predict(&self.global)
            .into_iter()
            .chain(self.predict(&local));
        let s = self.settings;
        // Each candidate with its upper and lower confidence bounds.
        let scored: Vec<(&Vec<f64>, f64, f64, f64)> = points
            .zip(predictions)
            .map(|((x, m), (mean, sd))| {
                let mu = m + mean;
                (x, mu + s.beta * sd, mu - s.explore * sd, sd)
            })
            .collect();
        let safe = scored
            .iter()
            .filter(|c| c.1 <= self.safe_level)
            .min_by(|a, b| a.2.total_cmp(&b.2));
        let least_risk = || scored.iter().min_by(|a, b| a.1.total_cmp(&b.1));
        match safe.or_else(least_risk) {
            Some(&(x, _, _, sd)) => (x.clone(), sd),
            None => {
                let sd = self.uncertainty(&incumbent);
                (incumbent, sd)
            }
        }
    }
}

impl Tuner for SafeBoTuner {
    fn propose(&mut self) -> Result<Proposal> {
        let (x, exploration) = match self.start.take() {
            Some(x) => {
                let sd = self.uncertainty(&x);
                (x, sd)
            }
            None => self.acquire(),
        };
        let gains = self.gains(&x).ok_or(Error::NonFinite {
            episode: self.episodes,
            what: "the proposal",
        })?;
        self.pending = Some(x);
        Ok(Proposal { gains, exploration })
    }

    fn observe(&mut self, episode: &Episode) -> Result<f64> {
        let x = self.take_pending()?;
        let target = self.log_cost(episode.cost());
        // A failed episode (switched, or past the threshold at its end) is
        // learnt from but never recommended.
        self.push(x, target, !episode.record.failed)?;
        self.refit()?;
        self.episodes += 1;
        Ok(-target)
    }

    fn refused(&mut self, penalty: f32, episode: &Episode) -> Result<f64> {
        let x = self.take_pending()?;
        // The episode that ran in the proposal's place is an observation
        // too; the proposal itself is learnt at its penalty.
        let ran = self.log_cost(episode.cost());
        self.push(self.unit(episode.explored), ran, !episode.record.failed)?;
        let target = self.log_cost(penalty);
        self.push(x, target, false)?;
        self.refit()?;
        self.episodes += 1;
        Ok(-target)
    }

    fn anchor(&self) -> Option<Gains> {
        self.deploy().ok()
    }

    fn deploy(&self) -> Result<Gains> {
        self.incumbent
            .and_then(|i| self.inputs.get(i))
            .and_then(|x| self.gains(x))
            .ok_or(Error::NonFinite {
                episode: self.episodes,
                what: "the recommendation",
            })
    }
}

/// `robustness` tightened by [`START_TIGHTENING`].
fn tightened(robustness: Robustness) -> Robustness {
    Robustness {
        max_spectral_radius: robustness.max_spectral_radius,
        max_ms: robustness
            .max_ms
            .map(|m| 1.0 + (m - 1.0) / START_TIGHTENING),
        min_phase_margin_deg: robustness
            .min_phase_margin_deg
            .map(|p| p * START_TIGHTENING),
        min_gain_margin_db: robustness.min_gain_margin_db.map(|g| g * START_TIGHTENING),
    }
}

/// Point `index` of the Halton sequence in `dims` ≤ 3 dimensions.
fn halton(index: usize, dims: usize) -> Vec<f64> {
    [2usize, 3, 5]
        .iter()
        .take(dims)
        .map(|&base| {
            let (mut f, mut r, mut i) = (1.0, 0.0, index);
            while i > 0 {
                f /= base as f64;
                r += f * (i % base) as f64;
                i /= base;
            }
            r
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use loop_file::{LoopFile, Reference};

    /// A safe-bo tuner after `episodes` episodes on the paper loop with
    /// measurement noise `noise_std` and the prior `model`, and the loop.
    fn tuned(
        noise_std: Option<f32>,
        model: PriorModel,
        episodes: usize,
    ) -> (SafeBoTuner, LoopDefinition) {
        // The paper's loop, noise seeded as `tune --seed 1` seeds it.
        let mut file = LoopFile {
            noise_seed: 1,
            ..LoopFile::default()
        };
        file.control.noise_std = noise_std;
        let definition = file.resolve(Case::Two).unwrap();
        let mut sim = definition.simulator().unwrap();
        let baseline = sim.episode(definition.setup.baseline);
        let settings = SafeBoSettings {
            model,
            ..SafeBoSettings::default()
        };
        let mut tuner = SafeBoTuner::new(&settings, 5, &definition, &baseline).unwrap();
        for _ in 0..episodes {
            let proposal = tuner.propose().unwrap();
            let episode = sim.episode(proposal.gains);
            assert!(
                episode.record.switched_at.is_none(),
                "a safe proposal switched"
            );
            tuner.observe(&episode).unwrap();
        }
        (tuner, definition)
    }

    #[test]
    fn the_first_proposal_is_the_models_optimum() {
        for model in [PriorModel::Identified, PriorModel::Given] {
            let (mut tuner, definition) = tuned(None, model, 0);
            let first = tuner.propose().unwrap().gains;
            let reference = Reference::new(&definition).unwrap();
            let mut sim = definition.evaluation().simulator().unwrap();
            let cost = sim.unsupervised_outcome(first).mse();
            // The paper's plant is second order with dead time: the model
            // the baseline episode identifies is all but exact.
            assert!(cost <= 1.01 * reference.optimum.mse, "{model:?}: {cost}");
        }
    }

    #[test]
    fn the_noise_level_is_learnt_from_the_episodes() {
        let (noisy, definition) = tuned(Some(0.15), PriorModel::Identified, 30);
        let (clean, _) = tuned(None, PriorModel::Identified, 30);
        let noise = |t: &SafeBoTuner| t.gp.as_ref().unwrap().hyperparameters().noise;
        assert!(
            noise(&noisy) > 3.0 * noise(&clean),
            "noisy {} clean {}",
            noise(&noisy),
            noise(&clean)
        );
        let reference = Reference::new(&definition).unwrap();
        let mut sim = definition.evaluation().simulator().unwrap();
        let cost = sim.unsupervised_outcome(noisy.deploy().unwrap()).mse();
        assert!(cost <= 1.03 * reference.optimum.mse, "{cost}");
    }

    #[test]
    fn halton_points_fill_the_cube() {
        let points: Vec<Vec<f64>> = (1..=64).map(|i| halton(i, 3)).collect();
        assert!(points.iter().flatten().all(|v| (0.0..1.0).contains(v)));
        // Every octant holds some.
        for octant in 0..8 {
            let inside = |p: &Vec<f64>| (0..3).all(|d| (p[d] >= 0.5) == ((octant >> d) & 1 == 1));
            assert!(points.iter().any(inside), "octant {octant}");
        }
    }
}
