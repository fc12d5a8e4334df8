//! The one error type of `gvln-env`.

use thiserror::Error;

/// Everything that can go wrong in the task layer.
#[derive(Debug, Error)]
pub enum EnvError {
    /// A configuration value is out of range; `field` names it.
    #[error("invalid config: `{field}` {reason}")]
    Config {
        /// Dotted name of the offending field.
        field: String,
        /// Why it is rejected.
        reason: String,
    },
    /// An input (episode file, trajectory, model output) is malformed; the message says where.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// An error from the simulator.
    #[error(transparent)]
    Sim(#[from] gvln_sim::SimError),
    /// An error from the scene layer.
    #[error(transparent)]
    Scene(#[from] gvln_scenes::SceneError),
    /// Reading or writing a file failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
}

/// `Result` with [`EnvError`].
pub type Result<T> = std::result::Result<T, EnvError>;
