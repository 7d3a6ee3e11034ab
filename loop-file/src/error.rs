//! Why a loop file cannot be resolved.

/// A loop file's key is missing, malformed, out of range or at odds with
/// another, or what the plant derives cannot be had.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A key is missing, malformed or out of range, or two keys disagree;
    /// the message names the key.
    #[error("{0}")]
    Invalid(String),
    /// The plant model.
    #[error("plant: {0}")]
    Model(#[from] sim::ModelError),
    /// No safe baseline for the plant.
    #[error("baseline: {0}")]
    Design(#[from] sim::DesignError),
    /// The simulated loop cannot be built.
    #[error("{0}")]
    Setup(#[from] sim::SetupError),
    /// Gains that the core refuses.
    #[error("gains: {0}")]
    Gains(#[from] pid_core::ConfigError),
}

impl Error {
    /// An [`Error::Invalid`] from any message.
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::Invalid(message.into())
    }
}

/// The crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
