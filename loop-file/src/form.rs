//! The controller's form chosen for a gain set (`[controller]
//! setpoint_weight = "tuned"`, `derivative_filter = "tuned"`): once a tuner
//! has found the gains, the filter and then the setpoint weight that cost
//! least with them on the loop's model, the filter within the loop's
//! robustness constraint.

use crate::{LoopDefinition, Result};
use pid_core::{ControllerSettings, Gains};

/// What [`LoopDefinition::tune_form`] chose.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FormChoice {
    /// The form chosen.
    pub settings: ControllerSettings,
    /// The form the gains were tuned with (a tuned part's plain value).
    pub tuned_with: ControllerSettings,
    /// The gains' cost (supervisor off, no noise) with the chosen form.
    pub cost: f64,
    /// ... with the form they were tuned with (`null` in JSON where the
    /// gains fail the constraint under it).
    pub cost_tuned_with: f64,
}

impl FormChoice {
    /// What was chosen and why, one line.
    pub fn describe(&self, tuned: crate::TunedForm) -> String {
        let mut parts = Vec::new();
        if tuned.derivative_filter {
            parts.push(if self.settings.derivative_filter > 0.0 {
                format!(
                    "derivative filter τf = {:.4} s",
                    self.settings.derivative_filter
                )
            } else {
                "no derivative filter".to_string()
            });
        }
        if tuned.setpoint_weight {
            parts.push(format!(
                "setpoint weight b = {:.4}",
                self.settings.setpoint_weight
            ));
        }
        format!(
            "controller: {} chosen for the final gains on the model: cost {:.6} against {:.6} with the form they were tuned with (b = {}, τf = {} s){}",
            parts.join(" and "),
            self.cost,
            self.cost_tuned_with,
            self.tuned_with.setpoint_weight,
            self.tuned_with.derivative_filter,
            if tuned.derivative_filter {
                ", the filter within the loop's robustness bounds"
            } else {
                ""
            }
        )
    }
}

/// Filters tried, as `τD/N`: the usual `N` from 1 to 32, down to 1/4 for a
/// cost that weighs the noise heavily (and none).
const FILTER_DIVISORS: [f32; 13] = [
    0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0,
];
/// Setpoint weights tried before the golden-section refinement.
const WEIGHT_STEPS: u16 = 10;
/// Golden-section steps of each refinement: the bracket shrinks to
/// `0.618¹⁶ ≈ 5·10⁻⁴` of its width.
const REFINE_STEPS: usize = 16;

impl LoopDefinition {
    /// The form `[controller]`'s tuned parts take for `gains`: the
    /// derivative filter first (it changes the loop: among none and `τD/N`
    /// for `N` of `FILTER_DIVISORS`, ¼ to 32, refined by golden section in
    /// `log τf` between the best one's neighbours, the one of least cost
    /// whose loop meets the robustness constraint), then the setpoint
    /// weight (it changes only the setpoint response: the least cost over
    /// `b = 0, 0.1 … 1`, refined by golden section). Each cost is the
    /// gains' episode on the model, supervisor off, no noise, the
    /// objective's load and effort parts included. `None` when nothing is
    /// tuned, or when no form tried lets the gains meet the constraint.
    ///
    /// # Errors
    /// [`crate::Error::Setup`].
    pub fn tune_form(&self, gains: Gains) -> Result<Option<FormChoice>> {
        let tuned = self.tuned_form;
        if !tuned.any() {
            return Ok(None);
        }
        let start = self.setup.controller;
        let evaluation = self.evaluation();
        // The cost of `settings`, `None` where its loop fails the
        // constraint.
        let cost = |settings: ControllerSettings| -> Result<Option<f64>> {
            let mut setup = evaluation.setup.clone();
            setup.controller = settings;
            let mut sim = sim::Simulator::new(setup)?;
            let closed_loop = sim.closed_loop();
            // The supervisor's fallback must stay stable under the form.
            if !self.robustness.admits(&closed_loop, gains)
                || closed_loop.worst_spectral_radius(self.setup.baseline) >= 1.0
            {
                return Ok(None);
            }
            let c = f64::from(sim.unsupervised_outcome(gains).mse());
            Ok(c.is_finite().then_some(c))
        };
        let cost_tuned_with = cost(start)?.unwrap_or(f64::INFINITY);
        let mut best = (start, cost_tuned_with);
        if tuned.derivative_filter && gains.td() > 0.0 {
            let with_filter = |tf: f32| ControllerSettings {
                derivative_filter: tf,
                ..best.0
            };
            // In ascending τf: none, then τD/32 … 4τD, so that the best
            // one's neighbours bracket the refinement.
            let mut tried = vec![(0.0f32, cost(with_filter(0.0))?)];
            for n in FILTER_DIVISORS.iter().rev() {
                let tf = gains.td() / n;
                tried.push((tf, cost(with_filter(tf))?));
            }
            let admissible = tried
                .iter()
                .enumerate()
                .filter_map(|(k, &(_, c))| c.map(|c| (k, c)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((k, lowest)) = admissible {
                let chosen = tried[k].0;
                let (lo, hi) = (
                    tried[k.saturating_sub(1)].0,
                    tried[(k + 1).min(tried.len() - 1)].0,
                );
                let mut best_tf = (chosen, lowest);
                if lo > 0.0 && hi > lo {
                    let score = |x: f64| -> Result<f64> {
                        let tf = x.exp() as f32;
                        let c = cost(with_filter(tf))?.unwrap_or(f64::INFINITY);
                        if c < best_tf.1 {
                            best_tf = (tf, c);
                        }
                        Ok(c)
                    };
                    golden(f64::from(lo).ln(), f64::from(hi).ln(), score)?;
                }
                if best_tf.1 < best.1 || best.1.is_infinite() {
                    best = (with_filter(best_tf.0), best_tf.1);
                }
            }
        }
        if tuned.setpoint_weight {
            let with_weight = |b: f32| ControllerSettings {
                setpoint_weight: b,
                ..best.0
            };
            let mut best_b = (best.0.setpoint_weight, best.1);
            for k in 0..=WEIGHT_STEPS {
                let b = f32::from(k) / f32::from(WEIGHT_STEPS);
                if let Some(c) = cost(with_weight(b))?
                    && c < best_b.1
                {
                    best_b = (b, c);
                }
            }
            let step = 1.0 / f64::from(WEIGHT_STEPS);
            let centre = f64::from(best_b.0);
            let score = |x: f64| -> Result<f64> {
                let b = x as f32;
                let c = cost(with_weight(b))?.unwrap_or(f64::INFINITY);
                if c < best_b.1 {
                    best_b = (b, c);
                }
                Ok(c)
            };
            golden((centre - step).max(0.0), (centre + step).min(1.0), score)?;
            best = (with_weight(best_b.0), best_b.1);
        }
        // Gains outside the constraint under every form tried (a refused
        // export) get no form: there is no admissible cost to compare.
        if !best.1.is_finite() {
            return Ok(None);
        }
        Ok(Some(FormChoice {
            settings: best.0,
            tuned_with: start,
            cost: best.1,
            cost_tuned_with,
        }))
    }
}

/// Golden-section search of `f` on `[a, b]` for [`REFINE_STEPS`] steps
/// (the caller keeps the best point it saw).
fn golden(mut a: f64, mut b: f64, mut f: impl FnMut(f64) -> Result<f64>) -> Result<()> {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    for _ in 0..REFINE_STEPS {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = f(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = f(d)?;
        }
    }
    Ok(())
}
