//! The grounded output protocol (DESIGN §5, paper §3.3): decisions and their strict parser, label
//! normalisation ν, the motion sentence, the prompt builder and grounding diagnostics.
mod chat_message;
mod decision;
mod grounding_metrics;
mod motion;
mod nu;
mod prompt;
mod prompt_error;
mod protocol_error;
mod rgb_image;
mod strict_json;

pub use chat_message::{ChatMessage, ContentPart, ImageUrl, Role};
pub use decision::{parse_decision, Action, Decision, Grounding, GroundingKind, Target, TurnDirection, COORD_MAX};
pub use grounding_metrics::{
    grounding_metrics, instance_at, pixel_goal_metrics, GroundingMetrics, PixelGoalMetrics, HIT_RADIUS_NORM,
};
pub use motion::{
    claim_from_think, first_sentence, motion_consistent, motion_penalty_applies, motion_sentence,
    parse_motion_sentence, MotionClaim, MotionError, MotionSummary, MotionTolerances, TurnClaim,
};
pub use nu::nu;
pub use prompt::{
    build_messages, system_prompt, PromptInput, EXAMPLE_MOVE, EXAMPLE_STOP, EXAMPLE_TURN, MAX_CONTEXT_IMAGES,
    MAX_HISTORY_TURNS,
};
pub use prompt_error::PromptError;
pub use protocol_error::ProtocolError;
pub use rgb_image::RgbImage;

#[cfg(test)]
mod decision_tests;
