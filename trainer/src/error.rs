//! The library's error: every failure below the CLI is one of these, and
//! the CLI prints it as one line.

use std::path::PathBuf;

/// Why a command could not do its work.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A loop or training setting is missing, malformed or out of range,
    /// or two settings disagree; the message names the key or flag.
    #[error("{0}")]
    Invalid(String),
    /// The loop file's keys.
    #[error(transparent)]
    Loop(#[from] loop_file::Error),
    /// A config file could not be read or parsed.
    #[error("config {path}: {message}")]
    Config {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the key.
        message: String,
    },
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
    /// A gain table that cannot be built, or a file that is not one.
    #[error("gain table: {0}")]
    Table(#[from] pid_core::TableError),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A CSV file could not be written.
    #[error("{}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The writer's reason.
        source: csv::Error,
    },
    /// JSON could not be encoded.
    #[error("cannot encode JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// A figure could not be drawn.
    #[error("{0}")]
    Figure(#[from] crate::plot::FigureError),
    /// An episode could not be run: the device link, the checkpoint.
    #[error(transparent)]
    Runner(#[from] runners::Error),
    /// The tuner cannot go on.
    #[error(transparent)]
    Tuner(#[from] tuners::Error),
    /// A run stopped with episodes in its journal: `pidtune tune --resume`
    /// continues it.
    #[error("{source}")]
    Resumable {
        /// Why it stopped.
        source: Box<Error>,
        /// The run directory.
        dir: PathBuf,
    },
}

/// `pidtune`'s exit code for a device link that failed (refused, silent or
/// lost): the run is kept and can be resumed. Every other error exits with 2.
pub const EXIT_LINK: u8 = 3;

impl Error {
    /// Whether the device link failed: the run's episodes so far are
    /// journaled.
    pub fn is_link(&self) -> bool {
        match self {
            Self::Runner(e) => e.is_link(),
            Self::Resumable { source, .. } => source.is_link(),
            _ => false,
        }
    }

    /// The process's exit code for this error: [`EXIT_LINK`] for the
    /// device link, 2 for everything else.
    pub fn exit_code(&self) -> u8 {
        match self {
            e if e.is_link() => EXIT_LINK,
            _ => 2,
        }
    }

    /// What the user can do next, as a line after the error; `None` when
    /// the error says it.
    pub fn hint(&self) -> Option<String> {
        match self {
            Self::Resumable { dir, .. } => Some(format!(
                "the run's episodes are kept in {}: continue it with 'pidtune tune --resume {}'",
                dir.display(),
                dir.display()
            )),
            _ => None,
        }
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

/// The library's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
