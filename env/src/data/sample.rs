//! [`Sample`]: one exported SFT example (one anchor), with its chat layout for the trainers' formats.
//!
//! The chat follows [`crate::protocol::build_messages`] exactly, with `<image>` placeholders where that
//! builder puts image parts:
//! 1. `system`: [`system_prompt`];
//! 2. `user`: instruction, numbered subtasks, then the context images (oldest first), each `Context image
//!    k: <image>`;
//! 3. per previous reasoning turn (oldest first): `assistant` with that turn's full output, and between two
//!    of them a `user` "Next decision step.";
//! 4. `user`: the current visual-memory image and the request (appended to 2 when there is no history);
//! 5. `assistant`: the supervised response.
//!
//! Image paths are relative to the export directory.

use serde::{Deserialize, Serialize};

use super::anchor_record::AnchorKind;
use super::teacher::TeacherStatus;
use crate::protocol::{system_prompt, Decision, MotionSummary, Role, MAX_CONTEXT_IMAGES, MAX_HISTORY_TURNS};

/// The image placeholder of LLaMA-Factory and ms-swift.
pub const IMAGE_TOKEN: &str = "<image>";

/// One chat message with `<image>` placeholders (LLaMA-Factory sharegpt with role/content tags, ms-swift).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SftMessage {
    /// Who speaks.
    pub role: Role,
    /// The text, with one [`IMAGE_TOKEN`] per image.
    pub content: String,
}

/// One exported example.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Unique id, `{episode}_{anchor:03}` (`[A-Za-z0-9_.-]`).
    pub id: String,
    /// The episode's id.
    pub episode_id: String,
    /// Index of the anchor among the episode's retained anchors.
    pub anchor_index: usize,
    /// Why the anchor was placed.
    pub anchor_kind: AnchorKind,
    /// The instruction.
    pub instruction: String,
    /// The ordered subtasks shown in the prompt.
    pub subtasks: Vec<String>,
    /// Up to 3 previous retained responses of the episode, oldest first.
    pub history: Vec<String>,
    /// Up to 3 between-anchor context images, oldest first (paths relative to the export directory).
    pub context_images: Vec<String>,
    /// The prompt's current image: the visual-memory rendering (historical key objects marked).
    pub memory_image: String,
    /// The raw stitched panorama of the anchor.
    pub raw_image: String,
    /// The visual-memory rendering without the historical key-object marks.
    pub clean_image: String,
    /// Number of historical key objects marked on the memory image.
    pub memory_marks: usize,
    /// The supervised response text ([`Decision::to_text`] of `decision`).
    pub response: String,
    /// The response, parsed.
    pub decision: Decision,
    /// How the prose came about.
    pub teacher: TeacherStatus,
    /// The executed motion the History Recall sentence states.
    pub motion: MotionSummary,
}

impl Sample {
    /// The images in placeholder order: context images, then the memory image.
    pub fn images(&self) -> Vec<String> {
        let mut v = self.context_images.clone();
        v.push(self.memory_image.clone());
        v
    }

    /// The prompt messages (layout steps 1-4 of the module docs), without the response.
    pub fn prompt_messages(&self) -> Vec<SftMessage> {
        let mut intro = format!("Instruction: {}\n", self.instruction.trim());
        if !self.subtasks.is_empty() {
            intro.push_str("Subtasks:\n");
            for (i, s) in self.subtasks.iter().enumerate() {
                intro.push_str(&format!("{}. {}\n", i + 1, s.trim()));
            }
        }
        if !self.context_images.is_empty() {
            intro.push_str("Context images from earlier decision steps, oldest first:\n");
            for i in 0..self.context_images.len() {
                intro.push_str(&format!("Context image {}: {IMAGE_TOKEN}\n", i + 1));
            }
        }
        let current = format!(
            "Current observation (stitched left | front | right): {IMAGE_TOKEN}\nGive your decision: one <think> \
             block, then one JSON object."
        );
        let mut msgs = vec![SftMessage {
            role: Role::System,
            content: system_prompt(),
        }];
        if self.history.is_empty() {
            msgs.push(SftMessage {
                role: Role::User,
                content: intro + &current,
            });
            return msgs;
        }
        msgs.push(SftMessage {
            role: Role::User,
            content: intro,
        });
        for (i, turn) in self.history.iter().enumerate() {
            if i > 0 {
                msgs.push(SftMessage {
                    role: Role::User,
                    content: "Next decision step.".to_owned(),
                });
            }
            msgs.push(SftMessage {
                role: Role::Assistant,
                content: turn.clone(),
            });
        }
        msgs.push(SftMessage {
            role: Role::User,
            content: current,
        });
        msgs
    }

    /// The full conversation: the prompt and the response as the last `assistant` message.
    pub fn messages(&self) -> Vec<SftMessage> {
        let mut m = self.prompt_messages();
        m.push(SftMessage {
            role: Role::Assistant,
            content: self.response.clone(),
        });
        m
    }

    /// The prompt in TRL's conversational multimodal form: every message's content is a list of parts,
    /// `{"type": "text", "text": ...}` and `{"type": "image"}` in placeholder order (the images come from the
    /// row's `images` column).
    pub fn trl_prompt(&self) -> serde_json::Value {
        let msgs: Vec<serde_json::Value> = self
            .prompt_messages()
            .iter()
            .map(|m| {
                let mut parts = Vec::new();
                for (i, piece) in m.content.split(IMAGE_TOKEN).enumerate() {
                    if i > 0 {
                        parts.push(serde_json::json!({"type": "image"}));
                    }
                    if !piece.is_empty() {
                        parts.push(serde_json::json!({"type": "text", "text": piece}));
                    }
                }
                serde_json::json!({"role": m.role, "content": parts})
            })
            .collect();
        serde_json::Value::Array(msgs)
    }

    /// Structural limits: at most [`MAX_HISTORY_TURNS`] turns and [`MAX_CONTEXT_IMAGES`] context images.
    pub fn within_limits(&self) -> bool {
        self.history.len() <= MAX_HISTORY_TURNS && self.context_images.len() <= MAX_CONTEXT_IMAGES
    }
}
