//! [`AnchorRecord`]: one labelled decision point of a replayed episode, with its [`AnchorKind`],
//! grounded entities ([`GroundedEntity`]) and the deterministic facts ([`AnchorFacts`]) a
//! verbalizer turns into the four reasoning stages.
//!
//! # The data-engine interface (for the export side: verbalizer, exporters, filters, CLI)
//! Everything is re-exported from [`crate::data`]:
//! * [`crate::data::DataEngine`] (`data_engine.rs`):
//!   - `DataEngine::new(cfg: DataEngineConfig) -> Result<DataEngine>` (validates the config);
//!   - `DataEngine::replay(&self, house: &mut HouseContext, renderer: &Renderer, episode: &Episode,
//!     gt: &GroundTruth, seed: u64) -> Result<ReplayedEpisode>`: one episode (the house must be the
//!     episode's; its world is moved);
//!   - `DataEngine::replay_episode(&self, episode, gt, seed) -> Result<ReplayedEpisode>`: builds the
//!     house itself (slow per call: prefer the batch functions);
//!   - `DataEngine::map_split(&self, split: Split, episodes: usize, seed: u64, f: F) -> Result<Vec<R>>`
//!     with `F: Fn(Result<ReplayedEpisode>) -> R + Sync, R: Send`: generates the split's episodes and
//!     replays them in parallel on the current rayon pool (houses built once per house), calling `f`
//!     on each replay as it finishes (so replays, which hold frames, are dropped early); the output is
//!     in episode order and bit-identical for any thread count;
//!   - `DataEngine::map_episodes(&self, set: &EpisodeSet, seed, f) -> Result<Vec<R>>`: the same for an
//!     existing episode set (ground truth looked up by episode id).
//! * [`crate::data::DataEngineConfig`] (`data_engine_config.rs`): every number of the paper's
//!   Table "Key implementation settings", plus the executor, agent and rig used.
//! * [`crate::data::ReplayedEpisode`] and [`crate::data::DropReason`] (`replayed_episode.rs`).
//! * [`crate::data::RouteResampler`] (`route_resampler.rs`), [`crate::data::AnchorSelector`]
//!   (`anchor_selector.rs`), [`crate::data::LabelAssembler`] (`labels.rs`),
//!   [`crate::data::EntityTracker`] (`entity_tracker.rs`): the stages, public for tests and tools.
//! * [`AnchorRecord::gear_anchor`]: the GEAR anchor of a record.
//!
//! Frames: world Z up, metres, radians (DESIGN §2); points are normalized `[0, 1000]²` over the
//! stitched left | front | right view.
//!
//! Notes for consumers:
//! * `ReplayedEpisode::frames` holds every retained anchor's full observation (RGB, depth, instance
//!   ids; no depth noise) and the between-anchor context frames, which carry **RGB only**
//!   (`depth_m` and `instance` are empty vectors, to save about 1.5 MB each).
//!   `ReplayedEpisode::frame_steps[i]` is the replay step of `frames[i]`.
//! * Entities with `track_id == UNTRACKED` (`u32::MAX`) are broad regions, never `<prev_obj>`; the
//!   instance-buffer segmenter never produces them, so they appear only with custom observations.
//! * The per-episode seed is `mix(seed, FNV-1a(episode_id))`: results do not depend on the thread
//!   count or the episode order (`map_episodes` returns in the set's order).
//! * The replay never teleports; it needs a three-panel rig (`groundingvln`) because MOVE targets must
//!   lie in the front panel (`DataEngineConfig::move_target_front_only`).

use serde::{Deserialize, Serialize};

use gvln_sim::robot::PlanarPose;

use super::ReplayedEpisode;
use crate::error::{EnvError, Result};
use crate::gear::Anchor;
use crate::protocol::{nu, Action, Grounding, GroundingKind, MotionSummary};

/// Why an anchor was placed (paper appendix "Replay and anchor construction").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AnchorKind {
    /// At the closest approach to a (resampled) reference waypoint.
    Arrival,
    /// Just before an executed in-place rotation of at least the turn-anchor threshold (60°).
    PreTurn,
    /// Just after that rotation.
    PostTurn,
    /// After about `anchor_stride_m` (3 m) of travel since the previous anchor.
    MidDistance,
    /// Filling a retained gap longer than `gap_insert_m` (4 m): 45° accumulated rotation or 15 steps.
    GapFill,
    /// The final pose, where STOP is labelled.
    Final,
}

impl AnchorKind {
    /// `arrival`, `pre_turn`, `post_turn`, `mid_distance`, `gap_fill`, `final`.
    pub fn as_str(self) -> &'static str {
        match self {
            AnchorKind::Arrival => "arrival",
            AnchorKind::PreTurn => "pre_turn",
            AnchorKind::PostTurn => "post_turn",
            AnchorKind::MidDistance => "mid_distance",
            AnchorKind::GapFill => "gap_fill",
            AnchorKind::Final => "final",
        }
    }
}

/// One instruction-relevant entity visible at an anchor (or, in
/// [`AnchorRecord::historical_entities`], tracked but not visible now).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundedEntity {
    /// The entity's label (the scene object's category, e.g. `sofa`).
    pub label: String,
    /// Representative point, normalized `[0, 1000]²` over the stitched view: a pixel of the mask near
    /// its centroid with valid depth. For a historical entity: the point where it was last seen (in
    /// that earlier frame), since it is not visible now.
    pub point: [u16; 2],
    /// Track identity, stable across the anchors of one episode (0, 1, ... in order of creation).
    pub track_id: u32,
    /// World position of the track (the back-projected representative point), metres.
    pub world_m: [f32; 3],
    /// True when the track was grounded at an earlier anchor and is seen again: written
    /// `<prev_obj>`; false for newly established evidence, written `<obj>`.
    pub reappeared: bool,
    /// The renderer's instance id of the mask (the segmenter's output; 0 never occurs).
    pub instance_id: u16,
}

impl GroundedEntity {
    /// The protocol grounding: `<prev_obj>` when [`GroundedEntity::reappeared`], else `<obj>`.
    pub fn grounding(&self) -> Grounding {
        Grounding {
            kind: if self.reappeared {
                GroundingKind::PrevObj
            } else {
                GroundingKind::Obj
            },
            label: self.label.clone(),
            point: self.point,
        }
    }
}

/// The deterministic facts of one anchor, all measured from the executed replay and the episode's
/// ground truth (never from a teacher). Distances in metres, angles in radians (counter-clockwise =
/// left positive).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnchorFacts {
    /// Room kind noun (e.g. `kitchen`) at the previous anchor's pose; `None` at the first anchor or
    /// outside every room.
    pub room_before: Option<String>,
    /// Room kind noun at this anchor's pose; `None` outside every room.
    pub room_now: Option<String>,
    /// Executed path length from the episode start to this anchor.
    pub distance_travelled_m: f32,
    /// Executed path length since the previous anchor (0 at the first).
    pub distance_since_previous_m: f32,
    /// Summed signed heading change since the previous anchor (not wrapped; 0 at the first).
    pub heading_change_since_previous_rad: f32,
    /// Collisions since the previous anchor.
    pub collisions_since_previous: u32,
    /// Straight-line distance from this pose to the goal.
    pub distance_to_goal_m: f32,
    /// Executed path length still to drive from this anchor to the end of the replay.
    pub remaining_path_m: f32,
    /// Number of subtasks of the episode (at least 1: the whole instruction when it has none).
    pub subtask_count: usize,
    /// Texts of the subtasks already completed (before the current one).
    pub completed_subtasks: Vec<String>,
    /// Texts of the subtasks after the current one.
    pub remaining_subtasks: Vec<String>,
    /// Checklist of the current subtask (2-3 landmarks or turns; empty without subtasks).
    pub checklist: Vec<String>,
    /// How many leading checklist items are done: all once the subtask is finished
    /// (`subtask_progress` = 1); before that, every item up to the last turn item whose executed
    /// turn (matched in order to the measured turn runs of the subtask, by sense) has ended.
    #[serde(default)]
    pub checklist_done: usize,
    /// The next instruction landmark: the first checklist item after the done ones that does not
    /// name a turn (`left`, `right`, `turn`, `around`), else the first such item of the next
    /// subtask; `None` when neither has one.
    pub next_landmark: Option<String>,
    /// Fraction of the current subtask's executed stretch done at this anchor, in `[0, 1]`.
    pub subtask_progress: f32,
    /// For a [`AnchorKind::PostTurn`] anchor: the signed rotation just executed; else `None`.
    pub turn_executed_rad: Option<f32>,
    /// For a [`AnchorKind::PreTurn`] anchor: the signed rotation about to be executed; else `None`.
    pub upcoming_turn_rad: Option<f32>,
    /// The index of the resampled route point reached here: set on arrival anchors, on the final
    /// anchor (the goal), and on an anchor a near-static or same-step arrival merged into.
    pub arrived_waypoint: Option<usize>,
    /// Whether the current subtask is the last one.
    pub is_final_subtask: bool,
    /// Whether the pose is inside the terminal tolerance of the goal (STOP allowed if final).
    pub at_goal: bool,
    /// For MOVE: the distance from the agent to the labelled target point; else `None`.
    pub target_distance_m: Option<f32>,
    /// For MOVE / TURN-with-target: the world point of the labelled target (on the floor).
    pub target_world_m: Option<[f32; 3]>,
}

/// One labelled anchor of a replayed episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnchorRecord {
    /// The episode's id.
    pub episode_id: String,
    /// Index of this record among the episode's retained anchors (0, 1, ...).
    pub index: usize,
    /// Why the anchor was placed.
    pub kind: AnchorKind,
    /// The low-level step of the replay: the pose after `step` primitive actions
    /// (`ReplayedEpisode::poses[step]`).
    pub step: usize,
    /// The true agent pose at the anchor (world, metres, yaw radians).
    pub pose: PlanarPose,
    /// Index into `ReplayedEpisode::frames` of the stitched observation at `step`.
    pub frame: usize,
    /// Indices into `ReplayedEpisode::frames` of up to `context_frames` frames strictly between the
    /// previous anchor and this one, oldest first (the between-anchor context images).
    pub context_frames: Vec<usize>,
    /// Index of the current subtask (0-based; 0 when the episode has no subtasks).
    pub subtask_index: usize,
    /// Text of the current subtask (the whole instruction when the episode has no subtasks).
    pub subtask: String,
    /// The labelled action: MOVE with its pixel goal, TURN (direction, optional target) or STOP. A
    /// target's label is the floor it lies on (e.g. `kitchen floor`).
    pub action: Action,
    /// Motion executed since the previous anchor (`None` at the first anchor), the history-recall
    /// sentence's input ([`crate::protocol::motion_sentence`]).
    pub motion_since_previous: Option<MotionSummary>,
    /// Instruction-relevant entities visible now, in stitched-x order: objects whose category the
    /// instruction mentions, or within `landmark_range_m` of the executed path ahead (route
    /// landmarks); at most `max_entities`, largest masks first.
    pub entities: Vec<GroundedEntity>,
    /// Entities tracked from earlier anchors but not visible now (retained up to 5 anchors): for the
    /// visual-memory image. `point` is where each was last seen, `reappeared` is false.
    pub historical_entities: Vec<GroundedEntity>,
    /// The deterministic facts for the verbalizer.
    pub facts: AnchorFacts,
}

impl AnchorRecord {
    /// All groundings of this anchor in the protocol's form: the visible entities (`<obj>` /
    /// `<prev_obj>`) followed by the target (`<target>`) when the action has one.
    pub fn groundings(&self) -> Vec<Grounding> {
        let mut out: Vec<Grounding> = self.entities.iter().map(GroundedEntity::grounding).collect();
        if let Some(t) = self.action.target() {
            out.push(Grounding {
                kind: GroundingKind::Target,
                label: t.label.clone(),
                point: t.point,
            });
        }
        out
    }

    /// The GEAR anchor of this record: its frame from `replay`, the rig, the pose, the episode's
    /// reference path as the route, the labelled action and subtask, the visible entities' labels
    /// (deduplicated after ν) as teacher grounding labels, `previous_reasoning` (the previous
    /// anchor's `<think>` text, if any) and the motion since the previous anchor. Errors when the
    /// record's frame is not in `replay` or the reference path has fewer than two points.
    pub fn gear_anchor(&self, replay: &ReplayedEpisode, previous_reasoning: Option<String>) -> Result<Anchor> {
        let obs = replay.frame(self.frame).ok_or_else(|| {
            EnvError::Invalid(format!(
                "episode {}: anchor {} refers to frame {} of {}",
                self.episode_id,
                self.index,
                self.frame,
                replay.frames.len()
            ))
        })?;
        let route = &replay.episode.reference_path_m;
        if route.len() < 2 {
            return Err(EnvError::Invalid(format!(
                "episode {}: the reference path has {} points, GEAR needs at least 2",
                self.episode_id,
                route.len()
            )));
        }
        let mut teacher_labels: Vec<String> = Vec::new();
        for e in &self.entities {
            if !teacher_labels.iter().any(|l| nu(l) == nu(&e.label)) {
                teacher_labels.push(e.label.clone());
            }
        }
        Ok(Anchor {
            obs: obs.clone(),
            rig: replay.rig.clone(),
            world_from_base: self.pose.world_from_base(),
            route_xy_m: route.iter().map(|p| [f64::from(p[0]), f64::from(p[1])]).collect(),
            gold_action: self.action.clone(),
            gold_subtask: self.subtask.clone(),
            teacher_labels,
            previous_reasoning,
            recent_motion: self.motion_since_previous,
        })
    }
}
