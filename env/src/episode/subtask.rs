//! [`Subtask`]: one ordered piece of an instruction, aligned with a stretch of the reference path.

use serde::{Deserialize, Serialize};

/// One subtask of an instruction (GroundingVLN §3.2 / appendix "Subtask, progress, and observation
/// annotation").
///
/// `char_start..char_end` index **Unicode scalar values** of the instruction text (Python `str`
/// indices), end exclusive; `text` must equal that slice exactly. `waypoint_start..=waypoint_end`
/// are **inclusive** indices into the episode's `reference_path_m`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Subtask {
    /// The subtask text, an exact substring of the instruction.
    pub text: String,
    /// First character (inclusive), in Unicode scalar values.
    pub char_start: usize,
    /// One past the last character, in Unicode scalar values.
    pub char_end: usize,
    /// 2-3 landmarks or turns whose completion finishes the subtask.
    pub checklist: Vec<String>,
    /// First reference-path waypoint of the subtask (inclusive).
    pub waypoint_start: usize,
    /// Last reference-path waypoint of the subtask (inclusive).
    pub waypoint_end: usize,
}
