//! Why a VLM call failed.

use thiserror::Error;

/// A failed chat-completions call. Retryable failures (transport, timeout, 5xx/429) report how many
/// attempts were made before giving up.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum VlmError {
    /// The client configuration is unusable; `field` names the setting.
    #[error("invalid VLM client config: `{field}` {reason}")]
    Config {
        /// The offending field.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// Could not connect or the connection broke, on every attempt.
    #[error("VLM server unreachable after {attempts} attempt(s): {message}")]
    Transport {
        /// Attempts made.
        attempts: u32,
        /// The last transport error.
        message: String,
    },
    /// No complete response within the timeout, on every attempt.
    #[error("VLM request timed out after {attempts} attempt(s) of {timeout_ms} ms each")]
    Timeout {
        /// Attempts made.
        attempts: u32,
        /// The per-attempt timeout, milliseconds.
        timeout_ms: u128,
    },
    /// The server answered with an error status (4xx at once; 5xx and 429 after the retries).
    #[error("VLM server returned HTTP {code} after {attempts} attempt(s): {body}")]
    Status {
        /// Attempts made.
        attempts: u32,
        /// HTTP status code.
        code: u16,
        /// The start of the response body.
        body: String,
    },
    /// A 2xx response that is not a chat completion with a text message.
    #[error("VLM response is not a chat completion: {reason} (body starts {body:?})")]
    BadResponse {
        /// What is missing or malformed.
        reason: String,
        /// The start of the response body.
        body: String,
    },
}
