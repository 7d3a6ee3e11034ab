//! Why a tuner cannot go on.

/// A tuner's failure: the run stops, and names the episode where it can.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The learner produced a non-finite number.
    #[error("episode {episode}: {what} is not finite; the run stops here")]
    NonFinite {
        /// The episode that produced it.
        episode: usize,
        /// What it was.
        what: &'static str,
    },
    /// The tuner was told the result of an episode it had not proposed:
    /// the caller broke the propose–observe order.
    #[error("{tuner} learnt from an episode it did not propose")]
    Unproposed {
        /// `DDPG` or `safe-bo`.
        tuner: &'static str,
    },
    /// The baseline's episode cost, the scale of every other, is not a
    /// positive finite number.
    #[error(
        "the baseline's episode cost {0} is not a positive number: nothing to scale the costs by"
    )]
    BaselineCost(f64),
    /// The Gaussian process could not be fitted to the episodes.
    #[error("the Gaussian process could not be fitted")]
    GaussianProcess,
    /// The loop cannot be simulated.
    #[error(transparent)]
    Loop(#[from] loop_file::Error),
}

/// The crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
