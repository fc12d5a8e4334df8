//! The typed reasons a model output is not a valid decision.

use thiserror::Error;

/// Why a model output violates the grounded output protocol (DESIGN §5). The parser reports the FIRST
/// violation in reading order (think block and its tags, then the JSON object, then the trailing text, then
/// the consistency of the target). `pos` fields are byte offsets into the full output text.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ProtocolError {
    /// The output is empty or only whitespace.
    #[error("empty output")]
    Empty,
    /// No `<think>` block at all.
    #[error("missing <think> block")]
    MissingThink,
    /// Non-whitespace text before the `<think>` block.
    #[error("text before <think> at byte {pos}")]
    LeadingText {
        /// Byte offset of the first offending character.
        pos: usize,
    },
    /// `<think>` is never closed by `</think>`.
    #[error("<think> opened at byte {pos} is never closed")]
    UnclosedThink {
        /// Byte offset of the `<think>` tag.
        pos: usize,
    },
    /// A second `<think>` (nested or after the first block).
    #[error("second <think> at byte {pos}: exactly one think block is allowed")]
    MultipleThink {
        /// Byte offset of the second `<think>` tag.
        pos: usize,
    },
    /// The think block holds only whitespace.
    #[error("empty <think> block")]
    EmptyThink,
    /// A grounding tag opened inside another grounding tag.
    #[error("<{inner}> at byte {pos} is nested inside <{outer}>")]
    NestedTag {
        /// The tag already open.
        outer: &'static str,
        /// The tag opened inside it.
        inner: &'static str,
        /// Byte offset of the inner tag.
        pos: usize,
    },
    /// A grounding tag is not closed before `</think>` (or is closed by a different tag).
    #[error("<{tag}> opened at byte {pos} is not closed")]
    UnclosedTag {
        /// The unclosed tag.
        tag: &'static str,
        /// Byte offset of its opening.
        pos: usize,
    },
    /// A closing tag with no matching opening tag.
    #[error("</{tag}> at byte {pos} closes nothing")]
    UnexpectedClosingTag {
        /// The closing tag's name.
        tag: &'static str,
        /// Byte offset of the closing tag.
        pos: usize,
    },
    /// A grounding tag's content lacks the `|` between label and point.
    #[error("<{tag}> at byte {pos} has no `|` between label and point")]
    MissingSeparator {
        /// The tag.
        tag: &'static str,
        /// Byte offset of the opening tag.
        pos: usize,
    },
    /// A label (of a tag or of the JSON target) is empty after ν.
    #[error("empty label in {place}")]
    EmptyLabel {
        /// Where: `<obj> at byte N`, or `JSON target`.
        place: String,
    },
    /// A point is not of the form `[X,Y]` with non-negative integers.
    #[error("bad point in {place}: {reason}")]
    BadPoint {
        /// Where: `<obj> at byte N`, or `JSON target`.
        place: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A coordinate outside [0, 1000].
    #[error("coordinate {value} in {place} is outside [0, 1000]")]
    CoordinateOutOfRange {
        /// Where: `<obj> at byte N`, or `JSON target`.
        place: String,
        /// The offending value as written.
        value: String,
    },
    /// Nothing but whitespace after `</think>`.
    #[error("no JSON object after </think>")]
    MissingJson,
    /// Text after `</think>` that does not start a JSON object.
    #[error("expected a JSON object at byte {pos}")]
    NotJsonObject {
        /// Byte offset of the first non-whitespace character after `</think>`.
        pos: usize,
    },
    /// The JSON object does not parse (truncated, bad syntax, duplicate key).
    #[error("invalid JSON at byte {pos}: {message}")]
    InvalidJson {
        /// Byte offset of the start of the JSON object.
        pos: usize,
        /// serde_json's message (with line/column inside the object).
        message: String,
    },
    /// A second JSON object after the first.
    #[error("second JSON object at byte {pos}: exactly one is allowed")]
    MultipleJson {
        /// Byte offset of the second object.
        pos: usize,
    },
    /// Non-whitespace text after the JSON object.
    #[error("trailing text at byte {pos}")]
    TrailingText {
        /// Byte offset of the first trailing character.
        pos: usize,
    },
    /// A required JSON key is absent.
    #[error("JSON is missing key `{key}`")]
    MissingKey {
        /// The key (`subtask`, `action`, `target`, `direction`, `target.label`, `target.point`).
        key: &'static str,
    },
    /// A JSON key not allowed for this action (or at all).
    #[error("JSON key `{key}` is not allowed for {action}")]
    UnknownKey {
        /// The key as written.
        key: String,
        /// The action (`MOVE`, `TURN`, `STOP`, or `target`).
        action: &'static str,
    },
    /// A JSON value has the wrong type.
    #[error("JSON `{key}` must be {expected}")]
    WrongType {
        /// The key.
        key: &'static str,
        /// What it must be.
        expected: &'static str,
    },
    /// `subtask` is empty or whitespace.
    #[error("empty subtask")]
    EmptySubtask,
    /// `action` is not `MOVE`, `TURN` or `STOP`.
    #[error("unknown action {found:?} (expected MOVE, TURN or STOP)")]
    UnknownAction {
        /// The value as written.
        found: String,
    },
    /// `direction` is not `left`, `right` or `around`.
    #[error("unknown direction {found:?} (expected left, right or around)")]
    UnknownDirection {
        /// The value as written.
        found: String,
    },
    /// A `STOP` decision carries a target.
    #[error("STOP must not have a target")]
    StopWithTarget,
    /// A target-bearing decision has no `<target>` tag, or any decision has more than the one allowed.
    #[error("{found} <target> tags in <think>, expected {expected}")]
    TargetTagCount {
        /// How many `<target>` tags the think block holds.
        found: usize,
        /// 1 for a target-bearing decision, 0 otherwise.
        expected: usize,
    },
    /// The `<target>` tag's label differs from the JSON target's after ν.
    #[error("<target> label {tag:?} differs from JSON target label {json:?} (after ν)")]
    TargetLabelMismatch {
        /// ν of the tag's label.
        tag: String,
        /// ν of the JSON label.
        json: String,
    },
    /// The `<target>` tag's point differs from the JSON target's.
    #[error("<target> point {tag:?} differs from JSON target point {json:?}")]
    TargetPointMismatch {
        /// The tag's point.
        tag: [u16; 2],
        /// The JSON point.
        json: [u16; 2],
    },
}

impl ProtocolError {
    /// The byte offset the error points at, when it has one.
    pub fn pos(&self) -> Option<usize> {
        match self {
            Self::LeadingText { pos }
            | Self::UnclosedThink { pos }
            | Self::MultipleThink { pos }
            | Self::NestedTag { pos, .. }
            | Self::UnclosedTag { pos, .. }
            | Self::UnexpectedClosingTag { pos, .. }
            | Self::MissingSeparator { pos, .. }
            | Self::NotJsonObject { pos }
            | Self::InvalidJson { pos, .. }
            | Self::MultipleJson { pos }
            | Self::TrailingText { pos } => Some(*pos),
            _ => None,
        }
    }

    /// A stable snake_case name of the variant, for counting invalid decisions by reason.
    pub fn code(&self) -> &'static str {
        match self {
            Self::Empty => "empty",
            Self::MissingThink => "missing_think",
            Self::LeadingText { .. } => "leading_text",
            Self::UnclosedThink { .. } => "unclosed_think",
            Self::MultipleThink { .. } => "multiple_think",
            Self::EmptyThink => "empty_think",
            Self::NestedTag { .. } => "nested_tag",
            Self::UnclosedTag { .. } => "unclosed_tag",
            Self::UnexpectedClosingTag { .. } => "unexpected_closing_tag",
            Self::MissingSeparator { .. } => "missing_separator",
            Self::EmptyLabel { .. } => "empty_label",
            Self::BadPoint { .. } => "bad_point",
            Self::CoordinateOutOfRange { .. } => "coordinate_out_of_range",
            Self::MissingJson => "missing_json",
            Self::NotJsonObject { .. } => "not_json_object",
            Self::InvalidJson { .. } => "invalid_json",
            Self::MultipleJson { .. } => "multiple_json",
            Self::TrailingText { .. } => "trailing_text",
            Self::MissingKey { .. } => "missing_key",
            Self::UnknownKey { .. } => "unknown_key",
            Self::WrongType { .. } => "wrong_type",
            Self::EmptySubtask => "empty_subtask",
            Self::UnknownAction { .. } => "unknown_action",
            Self::UnknownDirection { .. } => "unknown_direction",
            Self::StopWithTarget => "stop_with_target",
            Self::TargetTagCount { .. } => "target_tag_count",
            Self::TargetLabelMismatch { .. } => "target_label_mismatch",
            Self::TargetPointMismatch { .. } => "target_point_mismatch",
        }
    }
}
