//! The tuners of `pidtune`: learners that propose the next gains from the
//! episodes so far, behind one trait, [`Tuner`] — the seam between a
//! training session and a learner. [`DdpgTuner`] is the paper's agent on its
//! own networks ([`ddpg`]); [`SafeBoTuner`] is safe Bayesian optimisation on
//! a Gaussian process ([`gp`]). Each is configured by its own settings type
//! ([`DdpgSettings`], [`SafeBoSettings`]) and reads the loop from a
//! [`loop_file::LoopDefinition`]; neither knows where its episodes run.

#![deny(missing_docs)]

pub mod ddpg;
mod error;
pub mod gp;
mod safe_bo;

pub use ddpg::{DdpgSettings, DdpgTuner, RewardScale, action_to_gains};
pub use error::{Error, Result};
pub use safe_bo::{PRIORS as SAFE_BO_PRIORS, PriorModel, SafeBoSettings, SafeBoTuner};

use pid_core::Gains;
use sim::Episode;

/// The gains of the next episode, and how far they stray from the tuner's
/// own recommendation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proposal {
    /// The gains to run.
    pub gains: Gains,
    /// Size of the exploration (DDPG: the noise's standard deviation in the
    /// actor's `[−1, 1]` space).
    pub exploration: f64,
}

/// A learner that proposes gains, one episode at a time.
pub trait Tuner {
    /// The gains of the next episode.
    ///
    /// # Errors
    /// The learner has diverged (a non-finite proposal).
    fn propose(&mut self) -> Result<Proposal>;

    /// Learns from the episode that ran the last proposal; returns the
    /// score it learnt from (DDPG: its reward).
    ///
    /// # Errors
    /// A non-finite score.
    fn observe(&mut self, episode: &Episode) -> Result<f64>;

    /// Learns that the last proposal was refused before it ran (outside the
    /// loop's robustness constraint): `episode` ran admissible gains in its
    /// place, and the proposal is scored as an episode of cost `penalty`.
    /// Returns the score it learnt from.
    ///
    /// # Errors
    /// A non-finite score.
    fn refused(&mut self, penalty: f32, episode: &Episode) -> Result<f64>;

    /// The gains it would deploy if stopped now.
    ///
    /// # Errors
    /// The learner has diverged.
    fn deploy(&self) -> Result<Gains>;

    /// Gains that ran well and that a refused proposal may be projected
    /// towards the constraint from instead of the baseline (the session
    /// uses them only when the constraint admits them); `None` (the
    /// default): the baseline. DDPG's recommendation moves too much early
    /// on to serve; safe-bo's best observed gains do.
    fn anchor(&self) -> Option<Gains> {
        None
    }

    /// Its episodes so far ran on a model of the plant
    /// (`pidtune`'s pretraining on a model); the plant's next, its first, follows
    /// `baseline`, the plant's baseline episode. The default keeps every
    /// observation as it is.
    fn end_pretraining(&mut self, baseline: &Episode) {
        let _ = baseline;
    }
}
