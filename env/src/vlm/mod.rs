//! Vision-language model clients: the [`VlmClient`] trait and an OpenAI-compatible HTTP client.
mod http_vlm_client;
mod vlm_client;
mod vlm_error;

pub use http_vlm_client::{HttpVlmClient, VlmReply, MAX_RETRIES, TIMEOUT_RANGE};
pub use vlm_client::VlmClient;
pub use vlm_error::VlmError;

#[cfg(test)]
mod tests;
