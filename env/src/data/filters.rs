//! [`SampleFilter`]: the quality filters every sample passes before export, and the row checks the offline
//! audit repeats (paper appendix "Export and quality control"). Each failure is a [`FilterReason`] with a
//! message; the build counts them.
//!
//! Checks, in order:
//! 1. `teacher_status`: the teacher did not fail ([`TeacherStatus::ok`]);
//! 2. `empty_think`: the think block has non-whitespace content;
//! 3. `invalid_markup`: the response parses with [`parse_decision`] (tags, coordinates in [0, 1000]², one
//!    matching `<target>`), and its think holds the four stages in order ([`think_stages`]);
//! 4. `motion_sentence`: the first sentence follows the P_motion grammar and is consistent with the recorded
//!    motion ([`claim_from_think`], [`motion_consistent`]);
//! 5. `action_disagreement`: Future Planning states the labelled action ([`action_agrees`]);
//! 6. `no_visible_move_target`: a MOVE target lies in the front panel on a pixel with valid depth;
//! 7. `leakage`: no prompt message carries a grounding tag or the response, the prose names no generation
//!    artefact (reference points, waypoints, annotations, overlays, ground truth, oracle), and the memory
//!    image marks only entities established at earlier anchors;
//! 8. `malformed_turns`: at most 3 history turns and 3 context images, roles alternate (system, user, then
//!    assistant/user pairs, the response last), one `<image>` per image and none elsewhere, and every history
//!    turn parses.

use serde::{Deserialize, Serialize};

use gvln_sim::sensor::{NormalizedPoint, Observation, StitchedLayout};

use super::sample::{Sample, SftMessage, IMAGE_TOKEN};
use super::verbalizer::{action_agrees, think_stages};
use crate::protocol::{
    claim_from_think, motion_consistent, parse_decision, system_prompt, Action, Decision, MotionSummary,
    MotionTolerances, Role, MAX_CONTEXT_IMAGES, MAX_HISTORY_TURNS,
};

/// Why a sample was filtered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterReason {
    /// The teacher failed or its reply was unusable.
    TeacherStatus,
    /// The think block is empty.
    EmptyThink,
    /// The response does not parse or lacks the four ordered stages.
    InvalidMarkup,
    /// The motion sentence is missing, ungrammatical or contradicts the recorded motion.
    MotionSentence,
    /// The reasoning's planned action is not the label.
    ActionDisagreement,
    /// A MOVE target is not on a visible front-view pixel.
    NoVisibleMoveTarget,
    /// Label or artefact leakage.
    Leakage,
    /// The chat or image chain is malformed.
    MalformedTurns,
}

impl FilterReason {
    /// Every reason, in check order.
    pub const ALL: [FilterReason; 8] = [
        FilterReason::TeacherStatus,
        FilterReason::EmptyThink,
        FilterReason::InvalidMarkup,
        FilterReason::MotionSentence,
        FilterReason::ActionDisagreement,
        FilterReason::NoVisibleMoveTarget,
        FilterReason::Leakage,
        FilterReason::MalformedTurns,
    ];

    /// The snake_case name (as serialized).
    pub fn as_str(self) -> &'static str {
        match self {
            FilterReason::TeacherStatus => "teacher_status",
            FilterReason::EmptyThink => "empty_think",
            FilterReason::InvalidMarkup => "invalid_markup",
            FilterReason::MotionSentence => "motion_sentence",
            FilterReason::ActionDisagreement => "action_disagreement",
            FilterReason::NoVisibleMoveTarget => "no_visible_move_target",
            FilterReason::Leakage => "leakage",
            FilterReason::MalformedTurns => "malformed_turns",
        }
    }
}

/// A failed check: the reason and what exactly failed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FilterFailure {
    /// The check.
    pub reason: FilterReason,
    /// What failed.
    pub message: String,
}

fn fail<T>(reason: FilterReason, message: impl Into<String>) -> Result<T, FilterFailure> {
    Err(FilterFailure {
        reason,
        message: message.into(),
    })
}

/// Phrases that betray the generation process rather than the observation (ASCII case-insensitive).
pub const LEAK_PHRASES: [&str; 9] = [
    "reference point",
    "reference path",
    "waypoint",
    "ground truth",
    "ground-truth",
    "oracle",
    "annotation",
    "annotated",
    "overlay",
];

/// The filters, with the motion tolerances of P_motion.
#[derive(Debug, Clone, Copy, Default)]
pub struct SampleFilter {
    /// Tolerances of the motion-sentence check.
    pub motion: MotionTolerances,
}

impl SampleFilter {
    /// Checks a response text alone (checks 2-5 of the module docs); `motion` is the recorded motion when
    /// known (the audit reads it from `samples.jsonl`). Returns the parsed decision.
    pub fn check_response(&self, text: &str, motion: Option<&MotionSummary>) -> Result<Decision, FilterFailure> {
        let d = match parse_decision(text) {
            Ok(d) => d,
            Err(crate::protocol::ProtocolError::EmptyThink) => return fail(FilterReason::EmptyThink, "empty think"),
            Err(e) => return fail(FilterReason::InvalidMarkup, e.to_string()),
        };
        if let Err(e) = think_stages(&d.think) {
            return fail(FilterReason::InvalidMarkup, e);
        }
        match claim_from_think(&d.think) {
            Err(e) => return fail(FilterReason::MotionSentence, e.to_string()),
            Ok(claim) => {
                if let Some(m) = motion {
                    if !motion_consistent(&claim, m, &self.motion) {
                        return fail(
                            FilterReason::MotionSentence,
                            format!("the claim {claim:?} contradicts the recorded motion {m:?}"),
                        );
                    }
                }
            }
        }
        if let Err(e) = action_agrees(&d.think, &d.action) {
            return fail(FilterReason::ActionDisagreement, e);
        }
        if let Some(bad) = leak_phrase(&d.think) {
            return fail(FilterReason::Leakage, format!("the reasoning mentions {bad:?}"));
        }
        Ok(d)
    }

    /// Checks a conversation (check 8 and the prompt part of 7): `messages` ends with the response,
    /// `images` is the number of image paths of the row.
    pub fn check_turns(&self, messages: &[SftMessage], images: usize) -> Result<(), FilterFailure> {
        let bad = |m: String| fail(FilterReason::MalformedTurns, m);
        if messages.len() < 3 {
            return bad(format!(
                "{} messages, at least system, user and assistant are needed",
                messages.len()
            ));
        }
        if messages[0].role != Role::System || messages[1].role != Role::User {
            return bad("the conversation must start with system, user".to_owned());
        }
        if messages[0].content != system_prompt() {
            return bad("the system message is not the protocol's system prompt".to_owned());
        }
        let rest = &messages[2..];
        if rest.len() % 2 != 1 {
            return bad("after system and user, assistant/user pairs must end with one assistant".to_owned());
        }
        for (i, m) in rest.iter().enumerate() {
            let want = if i % 2 == 0 { Role::Assistant } else { Role::User };
            if m.role != want {
                return bad(format!("message {} is {:?}, {want:?} expected", i + 2, m.role));
            }
        }
        let history = rest.len() / 2;
        if history > MAX_HISTORY_TURNS {
            return bad(format!("{history} history turns, at most {MAX_HISTORY_TURNS}"));
        }
        let placeholders: usize = messages.iter().map(|m| m.content.matches(IMAGE_TOKEN).count()).sum();
        if placeholders != images {
            return bad(format!("{placeholders} <image> placeholders for {images} images"));
        }
        if images == 0 || images > MAX_CONTEXT_IMAGES + 1 {
            return bad(format!(
                "{images} images: the current one and at most {MAX_CONTEXT_IMAGES} context images are allowed"
            ));
        }
        if let Some(m) = messages
            .iter()
            .find(|m| m.role != Role::User && m.content.contains(IMAGE_TOKEN))
        {
            return bad(format!("a {:?} message holds an <image> placeholder", m.role));
        }
        let last_user = messages.len() - 2;
        if !messages[last_user].content.contains(IMAGE_TOKEN) {
            return bad("the last user message does not carry the current image".to_owned());
        }
        for (i, m) in messages[..messages.len() - 1].iter().enumerate() {
            if m.role == Role::Assistant {
                if let Err(e) = parse_decision(&m.content) {
                    return bad(format!("history turn at message {i} does not parse: {e}"));
                }
            }
            if m.role == Role::User {
                for tag in ["<obj>", "<prev_obj>", "<target>", "</think>"] {
                    if m.content.contains(tag) {
                        return fail(FilterReason::Leakage, format!("user message {i} contains {tag}"));
                    }
                }
            }
        }
        let response = &messages[messages.len() - 1].content;
        if messages[..messages.len() - 1]
            .iter()
            .any(|m| m.content.contains(response.as_str()))
        {
            return fail(FilterReason::Leakage, "the response already appears in the prompt");
        }
        Ok(())
    }

    /// Every check of the module docs on a built sample. `frame` is the anchor's observation with its layout
    /// (for the visible-target check); `memory_from_past` says whether every memory-image mark comes from an
    /// entity established at an earlier anchor (the exporter knows).
    pub fn check(
        &self,
        sample: &Sample,
        frame: Option<(&Observation, &StitchedLayout)>,
        memory_from_past: bool,
    ) -> Result<(), FilterFailure> {
        if let super::TeacherStatus::Failed { reason, .. } = &sample.teacher {
            return fail(FilterReason::TeacherStatus, reason.clone());
        }
        if sample.decision.think.trim().is_empty() {
            return fail(FilterReason::EmptyThink, "empty think");
        }
        let d = self.check_response(&sample.response, Some(&sample.motion))?;
        if d != sample.decision {
            return fail(
                FilterReason::InvalidMarkup,
                "the response text does not re-parse to its decision",
            );
        }
        if let (Action::Move { target }, Some((obs, layout))) = (&d.action, frame) {
            visible_front_target(target.point, obs, layout).or_else(|m| fail(FilterReason::NoVisibleMoveTarget, m))?;
        }
        if !memory_from_past {
            return fail(
                FilterReason::Leakage,
                "the memory image marks an entity not established before this anchor",
            );
        }
        if !sample.within_limits() {
            return fail(
                FilterReason::MalformedTurns,
                format!(
                    "{} history turns, {} context images",
                    sample.history.len(),
                    sample.context_images.len()
                ),
            );
        }
        self.check_turns(&sample.messages(), sample.images().len())
    }
}

/// The first [`LEAK_PHRASES`] entry in `text` (grounding-tag contents included: labels must not leak either).
pub fn leak_phrase(text: &str) -> Option<&'static str> {
    let lower = text.to_ascii_lowercase();
    LEAK_PHRASES.into_iter().find(|p| lower.contains(p))
}

/// `Ok` when normalized `point` falls in the front panel (index 1 of left | front | right) on a pixel with
/// valid depth.
pub fn visible_front_target(point: [u16; 2], obs: &Observation, layout: &StitchedLayout) -> Result<(), String> {
    let np = NormalizedPoint::new(i64::from(point[0]), i64::from(point[1])).map_err(|e| e.to_string())?;
    let px = layout.pixel_from_normalized(np);
    if px.panel != crate::gear::FRONT_PANEL {
        return Err(format!(
            "target {point:?} lies in panel {}, not the front view",
            px.panel
        ));
    }
    let (x, y) = layout.stitched_from_panel_pixel(px).map_err(|e| e.to_string())?;
    let i = y as usize * obs.width_px as usize + x as usize;
    match obs.depth_m.get(i) {
        Some(&d) if d > 0.0 && d.is_finite() => Ok(()),
        Some(_) => Err(format!("target {point:?} has no valid depth")),
        None => Err(format!(
            "target {point:?} is outside the {}x{} frame",
            obs.width_px, obs.height_px
        )),
    }
}
