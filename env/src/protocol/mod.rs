//! The grounded output protocol (DESIGN §5, paper §3.3): decisions and their strict parser, label
//! normalisation ν, the motion sentence, the prompt builder and grounding diagnostics.
mod decision;
mod motion;
mod nu;
mod protocol_error;
mod strict_json;

pub use decision::{parse_decision, Action, Decision, Grounding, GroundingKind, Target, TurnDirection, COORD_MAX};
pub use motion::{
    claim_from_think, first_sentence, motion_consistent, motion_sentence, parse_motion_sentence, MotionClaim,
    MotionError, MotionSummary, MotionTolerances, TurnClaim,
};
pub use nu::nu;
pub use protocol_error::ProtocolError;

#[cfg(test)]
mod decision_tests;
