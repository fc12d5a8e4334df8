//! [`Instruction`]: the text an agent follows, its vocabulary tokens, style and subtasks.

use serde::{Deserialize, Serialize};

use super::subtask::Subtask;

/// Which dataset's writing style an instruction follows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InstructionStyle {
    /// Room-to-Room: short (about 20-40 words), few landmarks (serde `"r2r"`).
    #[default]
    R2r,
    /// Room-across-Room: long, landmark-rich, spatial relations (serde `"rxr"`).
    Rxr,
}

/// A navigation instruction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Instruction {
    /// The instruction text as given to the agent.
    pub text: String,
    /// Token ids of `text` in the set's [`super::Vocabulary`] (VLN-CE `instruction_tokens`); empty
    /// when the file has none (RxR). Unpadded in our files; real R2R files pad with 0 to 200.
    pub tokens: Vec<u32>,
    /// Writing style.
    pub style: InstructionStyle,
    /// Ordered, non-overlapping decomposition into exact substrings of `text` (empty when unknown,
    /// e.g. for real VLN-CE data).
    pub subtasks: Vec<Subtask>,
    /// RxR `instruction_id` (needed by the RxR submission format); `None` for R2R.
    pub instruction_id: Option<String>,
    /// RxR `language` (`en-US`, `en-IN`, `hi-IN`, `te-IN`); `None` for R2R.
    pub language: Option<String>,
}

impl Instruction {
    /// An instruction with no tokens, subtasks or RxR metadata.
    pub fn new(text: impl Into<String>, style: InstructionStyle) -> Self {
        Self {
            text: text.into(),
            tokens: Vec::new(),
            style,
            subtasks: Vec::new(),
            instruction_id: None,
            language: None,
        }
    }
}
