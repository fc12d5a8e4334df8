//! [`VlmClient`]: what a policy needs from a vision-language model.

use super::vlm_error::VlmError;
use crate::protocol::ChatMessage;

/// A chat model that answers one prompt with one text. Implemented by [`super::HttpVlmClient`]; tests and
/// offline policies can provide their own.
pub trait VlmClient: Send + Sync {
    /// The reply text to `messages`, unparsed: a reply that violates the protocol is still `Ok` (the caller
    /// parses it with [`crate::protocol::parse_decision`] and counts invalid decisions).
    fn complete(&self, messages: &[ChatMessage]) -> Result<String, VlmError>;
}
