//! Why an episode could not be run.

use std::path::PathBuf;

/// An episode runner's failure: a lost or refused link, a damaged
/// checkpoint, a loop that cannot run there.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The device link failed: no answer, another protocol or loop, a
    /// refused request.
    #[error("device link: {0}")]
    Link(String),
    /// The link itself is gone — a closed socket, an unplugged port, an
    /// emulator that exited — and did not come back within the run's
    /// reconnection attempts.
    #[error("device link lost: {0}")]
    LinkLost(String),
    /// The run's checkpoint cannot be resumed from.
    #[error("checkpoint {}: {message}", path.display())]
    Checkpoint {
        /// The journal.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A setting the runner cannot honour (a `--loop` spec, a loop a
    /// device cannot run, an episode too long to journal); the message
    /// names it.
    #[error("{0}")]
    Invalid(String),
    /// The loop cannot be simulated.
    #[error(transparent)]
    Loop(#[from] loop_file::Error),
    /// The simulated loop cannot be built.
    #[error("{0}")]
    Setup(#[from] sim::SetupError),
    /// Gains that the core refuses.
    #[error("gains: {0}")]
    Gains(#[from] pid_core::ConfigError),
    /// A gain table that cannot be built, or a file that is not one.
    #[error("gain table: {0}")]
    Table(#[from] pid_core::TableError),
}

impl Error {
    /// Whether the device link failed (refused, silent or lost): the
    /// episodes so far are journaled and the run can be resumed.
    pub fn is_link(&self) -> bool {
        matches!(self, Self::Link(_) | Self::LinkLost(_))
    }

    /// An [`Error::Invalid`] from any message.
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::Invalid(message.into())
    }

    /// An [`Error::Io`] about `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

/// The crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
