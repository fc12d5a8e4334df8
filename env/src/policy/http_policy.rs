//! [`HttpPolicyFactory`]: any OpenAI-compatible chat-completions server (vLLM, SGLang serving a
//! Qwen-VL model) as a grounded decision policy.
//!
//! Each decision sends the protocol's system prompt, the instruction with its subtasks, up to three
//! previous reasoning turns, up to three earlier stitched images and the current stitched image
//! (base64 PNG). The reply text goes back to the evaluator unparsed: malformed replies are counted
//! there as invalid decisions, never crashes. Transport failures that survive the client's retries
//! end the episode with an error naming the endpoint.

use std::collections::VecDeque;
use std::sync::Arc;

use gvln_sim::robot::AgentConfig;

use crate::episode::Episode;
use crate::error::{EnvError, Result};
use crate::policy::{DecisionInput, DecisionPolicy, DecisionPolicyFactory, DecisionReply};
use crate::protocol::{build_messages, PromptInput, RgbImage, MAX_CONTEXT_IMAGES};
use crate::vlm::VlmClient;

/// Makes one [`DecisionPolicy`] per episode around a shared VLM client.
pub struct HttpPolicyFactory {
    /// The client (shared by every episode and thread).
    pub client: Arc<dyn VlmClient>,
    /// Policy name for tables (`http:MODEL`).
    pub name: String,
}

impl HttpPolicyFactory {
    /// A factory for `client`, named `name` in summaries.
    pub fn new(client: Arc<dyn VlmClient>, name: impl Into<String>) -> Self {
        HttpPolicyFactory {
            client,
            name: name.into(),
        }
    }
}

impl DecisionPolicyFactory for HttpPolicyFactory {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn make(&self, episode: &Episode, _agent: &AgentConfig, _seed: u64) -> Result<Box<dyn DecisionPolicy>> {
        let mut subtasks: Vec<String> = episode.instruction.subtasks.iter().map(|s| s.text.clone()).collect();
        if subtasks.is_empty() {
            // Real VLN-CE episodes carry no decomposition: the whole instruction is the one subtask.
            subtasks.push(episode.instruction.text.clone());
        }
        Ok(Box::new(HttpPolicy {
            client: self.client.clone(),
            instruction: episode.instruction.text.clone(),
            subtasks,
            context: VecDeque::with_capacity(MAX_CONTEXT_IMAGES),
        }))
    }
}

struct HttpPolicy {
    client: Arc<dyn VlmClient>,
    instruction: String,
    subtasks: Vec<String>,
    /// Stitched RGB of the previous decisions, oldest first (width, height, pixels).
    context: VecDeque<(u32, u32, Vec<u8>)>,
}

impl DecisionPolicy for HttpPolicy {
    fn decide(&mut self, input: &DecisionInput) -> Result<DecisionReply> {
        let obs = input.observation;
        let bad = |e: crate::protocol::PromptError| EnvError::Invalid(format!("building the VLM prompt: {e}"));
        let current = RgbImage::new(obs.width_px, obs.height_px, &obs.rgb).map_err(bad)?;
        let context: Vec<RgbImage> = self
            .context
            .iter()
            .map(|(w, h, px)| RgbImage::new(*w, *h, px))
            .collect::<std::result::Result<_, _>>()
            .map_err(bad)?;
        let history = &input.history[input.history.len().saturating_sub(crate::protocol::MAX_HISTORY_TURNS)..];
        let messages = build_messages(&PromptInput {
            instruction: &self.instruction,
            subtasks: &self.subtasks,
            history,
            context_images: &context,
            current,
        })
        .map_err(bad)?;
        let text = self
            .client
            .complete(&messages)
            .map_err(|e| EnvError::Invalid(format!("VLM request failed: {e}")))?;
        // The current image joins the context only after its own prompt was built.
        if self.context.len() == MAX_CONTEXT_IMAGES {
            self.context.pop_front();
        }
        self.context.push_back((obs.width_px, obs.height_px, obs.rgb.clone()));
        Ok(DecisionReply::Text(text))
    }
}
