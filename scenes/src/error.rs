//! The one error type of `gvln-scenes`.

use thiserror::Error;

/// Everything that can go wrong while generating, loading, validating or exporting a scene.
#[derive(Debug, Error)]
pub enum SceneError {
    /// A scene or peer file could not be parsed; `path` names the JSON field (`objects[3].parts[0]`).
    #[error("invalid scene file at `{path}`: {message}")]
    Parse {
        /// JSON path of the offending field (`.` when the document itself is malformed).
        path: String,
        /// What serde said.
        message: String,
    },
    /// A parsed scene breaks an invariant; `field` names where.
    #[error("invalid scene: `{field}` {reason}")]
    Invalid {
        /// Dotted path of the offending field, e.g. `objects[12].parts[0].shape.half_extents_m`.
        field: String,
        /// Why it is rejected.
        reason: String,
    },
    /// The file is a scene of a format version this build does not read.
    #[error("unsupported scene format version {found} (this build reads version {expected})")]
    Version {
        /// Version found in the file.
        found: u64,
        /// Version this build reads and writes.
        expected: u32,
    },
    /// A house specification is impossible to satisfy (bad ranges, too many rooms for the footprint).
    #[error("invalid house spec: `{field}` {reason}")]
    Spec {
        /// Field of [`crate::HouseSpec`].
        field: String,
        /// Why it is rejected.
        reason: String,
    },
    /// The generator could not build a valid house for this seed within its retry budget.
    #[error("house generation failed for seed {seed}: {reason}")]
    Generation {
        /// The seed that failed.
        seed: u64,
        /// The last reason a candidate was rejected.
        reason: String,
    },
    /// A mesh file (glTF/GLB, OBJ/MTL) could not be imported.
    #[error("cannot import {path}: {reason}")]
    Import {
        /// The file (or `<memory>` for bytes).
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Reading or writing a file failed.
    // The OS error is part of the message, not also a `source()`: error chains (anyhow's `{:#}`)
    // would print it twice.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        error: std::io::Error,
    },
}

/// `Result` with [`SceneError`].
pub type Result<T> = std::result::Result<T, SceneError>;

impl SceneError {
    /// Shorthand for [`SceneError::Invalid`].
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        SceneError::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
