//! The one error type of `gvln-sim`.

use thiserror::Error;

/// Everything that can go wrong in the simulator.
#[derive(Debug, Error)]
pub enum SimError {
    /// A configuration value is out of range; `field` names it.
    #[error("invalid config: `{field}` {reason}")]
    Config {
        /// Dotted name of the offending field (`agent.radius_m`).
        field: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A caller-provided buffer has the wrong size.
    #[error("buffer `{name}` has {got} elements, expected {expected}")]
    BufferSize {
        /// Which buffer.
        name: &'static str,
        /// Its length.
        got: usize,
        /// The length required.
        expected: usize,
    },
    /// A coordinate lies outside its valid range (a pixel outside the image, a point off the map).
    #[error("out of range: {0}")]
    OutOfRange(String),
    /// No path exists between two points on the navigation grid.
    #[error("unreachable: {0}")]
    Unreachable(String),
    /// An error from the scene layer.
    #[error(transparent)]
    Scene(#[from] gvln_scenes::SceneError),
    /// Writing an image or file failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
}

/// `Result` with [`SimError`].
pub type Result<T> = std::result::Result<T, SimError>;

impl SimError {
    /// Shorthand for [`SimError::Config`].
    pub fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        SimError::Config {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
