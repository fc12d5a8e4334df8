//! The grounded chain-of-thought data engine (paper §3.4, appendix "GroundingCOTVLN-188K
//! Data-Engine Details"; DESIGN §7).
//!
//! The geometric core: [`RouteResampler`], the replay with the agent's executor, the
//! [`AnchorSelector`], the geometry-owned labels ([`LabelAssembler`]) and the temporal identity of
//! grounded entities ([`EntityTracker`]), driven by [`DataEngine`] into [`ReplayedEpisode`]s of
//! [`AnchorRecord`]s. The interface summary is at the top of `anchor_record.rs`.
mod anchor_record;
mod anchor_selector;
mod audit;
mod build_stats;
mod builder;
mod data_engine;
mod data_engine_config;
mod entity_tracker;
mod export;
#[cfg(test)]
mod export_tests;
mod filters;
mod gear_rl_set;
mod image_dedup;
mod labels;
mod observation_pool;
mod png_encoder;
mod replay;
mod replayed_episode;
mod route_resampler;
mod sample;
mod sharegpt_writer;
mod swift_writer;
mod teacher;
#[cfg(test)]
mod tests;
mod verbalizer;

pub use anchor_record::{AnchorFacts, AnchorKind, AnchorRecord, GroundedEntity};
pub use anchor_selector::{AnchorCandidate, AnchorSelector, TurnRun};
pub use audit::{audit_dir, AuditFailure, AuditReport};
pub use build_stats::{BuildStats, CountSummary};
pub use builder::{BuildConfig, DatasetBuilder, ExportFormats, SAMPLES_FILE, STATS_FILE};
pub use data_engine::DataEngine;
pub use data_engine_config::DataEngineConfig;
pub use entity_tracker::{
    mask_iou, segment_entities, EntityObservation, EntityTracker, TrackerOutput, TrackerParams, UNTRACKED,
};
pub use export::{
    encode_png, encode_png_with_png, render_memory, safe_id, verbal_facts, EpisodeDrop, EpisodeExport, EpisodeExporter,
    GearCandidate, ImageFile, MEMORY_MARK_RGB,
};
pub use filters::{leak_phrase, visible_front_target, FilterFailure, FilterReason, SampleFilter, LEAK_PHRASES};
pub use gear_rl_set::{
    action_class, candidate_order, decode_png_rgb, gear_slot, pick_class, GearQuota, GearRlSetWriter, GearRlSummary,
    GearRow, GEAR_DIR, GEAR_MIX, GEAR_PROMPTS_FILE, ROWS_PER_EPISODE,
};
pub use image_dedup::ImageDedup;
pub use labels::{LabelAssembler, PixelTarget};
pub use observation_pool::ObservationPool;
pub use png_encoder::PngEncoder;
pub use replay::Replay;
pub use replayed_episode::{DropReason, ReplayCommand, ReplayedEpisode};
pub use route_resampler::{ResampledRoute, RouteResampler};
pub use sample::{Sample, SftMessage, IMAGE_TOKEN};
pub use sharegpt_writer::{dataset_info, SharegptWriter, SHAREGPT_DATASET, SHAREGPT_FILE};
pub use swift_writer::{SwiftWriter, SWIFT_FILE};
pub use teacher::{
    apply_teacher, enforce_labels, HttpTeacher, Teacher, TeacherRequest, TeacherStatus, TEACHER_SYSTEM_PROMPT,
};
pub use verbalizer::{
    action_agrees, planned_actions, think_stages, Mention, PlannedAction, VerbalFacts, Verbalizer, STAGE_LABELS,
};
