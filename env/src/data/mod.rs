//! The grounded chain-of-thought data engine (paper §3.4, appendix "GroundingCOTVLN-188K
//! Data-Engine Details"; DESIGN §7).
//!
//! The geometric core: [`RouteResampler`], the replay with the agent's executor, the
//! [`AnchorSelector`], the geometry-owned labels ([`LabelAssembler`]) and the temporal identity of
//! grounded entities ([`EntityTracker`]), driven by [`DataEngine`] into [`ReplayedEpisode`]s of
//! [`AnchorRecord`]s. The interface summary is at the top of `anchor_record.rs`.
mod anchor_record;
mod data_engine;
mod data_engine_config;
mod replayed_episode;
mod route_resampler;
mod sample;
mod teacher;
mod verbalizer;

pub use anchor_record::{AnchorFacts, AnchorKind, AnchorRecord, GroundedEntity};
pub use data_engine::DataEngine;
pub use data_engine_config::DataEngineConfig;
pub use replayed_episode::{DropReason, ReplayCommand, ReplayedEpisode};
pub use route_resampler::{ResampledRoute, RouteResampler};
pub use sample::{Sample, SftMessage, IMAGE_TOKEN};
pub use teacher::{
    apply_teacher, enforce_labels, HttpTeacher, Teacher, TeacherRequest, TeacherStatus, TEACHER_SYSTEM_PROMPT,
};
pub use verbalizer::{
    action_agrees, planned_actions, think_stages, Mention, PlannedAction, VerbalFacts, Verbalizer, STAGE_LABELS,
};
