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

impl EnvError {
    /// The message without the "invalid input: " prefix of [`EnvError::Invalid`] (the others as
    /// displayed), for quoting one error inside another's message without repeating the prefix.
    pub fn reason(&self) -> String {
        match self {
            EnvError::Invalid(m) => m.clone(),
            other => other.to_string(),
        }
    }
}

/// `Result` with [`EnvError`].
pub type Result<T> = std::result::Result<T, EnvError>;
