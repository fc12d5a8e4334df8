//! Why a prompt could not be built.

use thiserror::Error;

/// A prompt-building failure; nothing is truncated or clamped silently.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum PromptError {
    /// More previous reasoning turns than the protocol allows.
    #[error("{given} previous reasoning turns given, at most {max} allowed")]
    TooManyHistoryTurns {
        /// How many were passed.
        given: usize,
        /// The limit.
        max: usize,
    },
    /// More context images than the protocol allows.
    #[error("{given} context images given, at most {max} allowed")]
    TooManyContextImages {
        /// How many were passed.
        given: usize,
        /// The limit.
        max: usize,
    },
    /// The instruction is empty.
    #[error("empty instruction")]
    EmptyInstruction,
    /// A subtask or a history turn is empty; `what` names it (`subtasks[2]`, `history[0]`).
    #[error("{what} is empty")]
    EmptyText {
        /// Which text.
        what: String,
    },
    /// An image buffer does not match its size.
    #[error("image {what}: {reason}")]
    BadImage {
        /// Which image (`current`, `context[1]`).
        what: String,
        /// What is wrong.
        reason: String,
    },
}
