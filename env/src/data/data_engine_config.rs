//! [`DataEngineConfig`]: every setting of the data engine. Defaults are the paper's Table "Key
//! implementation settings of the GroundingCOTVLN-188K data engine" where it gives a number (noted
//! "paper"); the rest are ours and say why.

use serde::{Deserialize, Serialize};

use gvln_sim::robot::AgentConfig;

use crate::episode::InstructionStyle;
use crate::error::{EnvError, Result};
use crate::executor::ExecutorConfig;
use crate::task::EpisodeGenConfig;

/// Data-engine settings (metres, radians, pixels, anchors, steps).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DataEngineConfig {
    /// Route target budget: a route with more points than this is resampled (paper: 10).
    pub route_budget_points: usize,
    /// Minimum spacing: a route with an adjacent pair closer than this is resampled, m (paper: 1).
    pub route_min_spacing_m: f32,
    /// Route turns sharper than this are kept when resampling, rad (paper: 45°).
    pub turn_preservation_rad: f32,
    /// Without resampling, segments longer than this are interpolated, m (paper: 4).
    pub interpolate_segment_m: f32,
    /// ... at at most this spacing, m (paper: 3).
    pub interpolate_spacing_m: f32,
    /// Executed in-place rotations of at least this get a pre-/post-turn anchor pair, rad (paper: 60°).
    pub turn_anchor_rad: f32,
    /// Mid-distance anchor after about this much travel, m (paper: anchor stride 3).
    pub anchor_stride_m: f32,
    /// Retained gaps longer than this (executed path) are filled, m (paper: gap-insertion threshold 4).
    pub gap_insert_m: f32,
    /// Gap-fill candidates at this much accumulated rotation, rad (paper: 45°).
    pub gap_fill_rotation_rad: f32,
    /// ... or every this many low-level steps (paper: 15).
    pub gap_fill_steps: usize,
    /// A candidate is near-static w.r.t. the following arrival / turn anchor when it moved less than
    /// this, m (ours: two forward steps).
    pub near_static_m: f32,
    /// ... and rotated less than this, rad (ours: two 15° turns).
    pub near_static_rad: f32,
    /// The replay's closest approach to a waypoint must be within this for an arrival anchor, m
    /// (ours: the pixel oracle's reach).
    pub arrival_tolerance_m: f32,
    /// Executed-trajectory target spacing for MOVE targets, m (paper: 0.25).
    pub target_spacing_m: f32,
    /// The final stopping radius is sampled from U[0, this], m (paper: [0, 1]).
    pub max_stop_radius_m: f32,
    /// Terminal tolerance floor: STOP needs the final pose within max(radius, this) of the goal, m
    /// (paper: 0.35).
    pub stop_tolerance_floor_m: f32,
    /// Constant part of the depth-agreement tolerance, m (ours: as the pixel oracle).
    pub depth_tolerance_m: f32,
    /// Quadratic part of the depth-agreement tolerance, m per m² of depth (ours: as the pixel oracle).
    pub depth_tolerance_quadratic: f32,
    /// MOVE targets must lie in the front panel (the paper's "front-view membership"); false allows
    /// every panel.
    pub move_target_front_only: bool,
    /// A MOVE target nearer than this is not a genuine target, m (ours: as the pixel oracle).
    pub min_target_m: f32,
    /// Floor nearer than this may be unseen under the pitched camera, m (ours: as the pixel oracle).
    pub blind_radius_m: f32,
    /// Entity world points farther than this from the agent are discarded, m (paper: 5).
    pub world_point_range_m: f32,
    /// Temporal identity is accepted within this of the previous estimate, m (paper: 2).
    pub identity_distance_m: f32,
    /// Same-label tracks with mask IoU above this are merged (paper: 0.5).
    pub duplicate_mask_iou: f32,
    /// A missed track keeps its last position for this many anchors (paper: 5).
    pub state_retention_anchors: usize,
    /// Smallest mask grounded, pixels (paper: SAM 3 minimum mask area 64).
    pub min_mask_px: u32,
    /// Most entities grounded per anchor (ours: three, as the pixel oracle).
    pub max_entities: usize,
    /// Objects within this of the executed path ahead count as route landmarks, m (ours).
    pub landmark_range_m: f32,
    /// Labels never tracked (broad regions; paper: floor, room, hallway).
    pub broad_labels: Vec<String>,
    /// Between-anchor context frames kept per anchor (paper: 3 context frames).
    pub context_frames: usize,
    /// The replay renders depth only at the executor's sampled pixels between decisions and the full
    /// frame at each decision (`crate::executor::StridedDepth`; ours: the executor reads nothing else,
    /// ~5x less rasterization per step). False renders every step in full.
    pub strided_depth: bool,
    /// Consecutive executor commands without progress along the route before the replay gives up.
    pub max_stalled_commands: usize,
    /// The agent (must equal the one the episodes were generated for).
    pub agent: AgentConfig,
    /// The executor the agent uses (ground-truth pose by default).
    pub executor: ExecutorConfig,
    /// Camera rig preset name (`groundingvln`).
    pub rig: String,
    /// Primitive-step budget of one replay (the task's 500).
    pub max_steps: usize,
    /// Episode generation for [`super::DataEngine::map_split`].
    pub episodes: EpisodeGenConfig,
    /// Instruction style of the episodes [`super::DataEngine::map_split`] generates.
    pub instruction_style: InstructionStyle,
}

impl Default for DataEngineConfig {
    fn default() -> Self {
        DataEngineConfig {
            route_budget_points: 10,
            route_min_spacing_m: 1.0,
            turn_preservation_rad: 45f32.to_radians(),
            interpolate_segment_m: 4.0,
            interpolate_spacing_m: 3.0,
            turn_anchor_rad: 60f32.to_radians(),
            anchor_stride_m: 3.0,
            gap_insert_m: 4.0,
            gap_fill_rotation_rad: 45f32.to_radians(),
            gap_fill_steps: 15,
            near_static_m: 0.5,
            near_static_rad: 30f32.to_radians(),
            arrival_tolerance_m: 1.0,
            target_spacing_m: 0.25,
            max_stop_radius_m: 1.0,
            stop_tolerance_floor_m: 0.35,
            depth_tolerance_m: 0.15,
            depth_tolerance_quadratic: 0.02,
            move_target_front_only: true,
            min_target_m: 0.5,
            blind_radius_m: 2.0,
            world_point_range_m: 5.0,
            identity_distance_m: 2.0,
            duplicate_mask_iou: 0.5,
            state_retention_anchors: 5,
            min_mask_px: 64,
            max_entities: 3,
            landmark_range_m: 3.0,
            broad_labels: ["floor", "room", "hallway", "wall", "ceiling", "door", "doorway"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            context_frames: 3,
            strided_depth: true,
            max_stalled_commands: 8,
            agent: AgentConfig::r2r_ce(),
            executor: ExecutorConfig::default(),
            rig: "groundingvln".into(),
            max_steps: 500,
            episodes: EpisodeGenConfig::default(),
            instruction_style: InstructionStyle::R2r,
        }
    }
}

impl DataEngineConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| {
            Err(EnvError::Config {
                field: format!("data.{field}"),
                reason,
            })
        };
        for (name, v) in [
            ("route_min_spacing_m", self.route_min_spacing_m),
            ("turn_preservation_rad", self.turn_preservation_rad),
            ("interpolate_segment_m", self.interpolate_segment_m),
            ("interpolate_spacing_m", self.interpolate_spacing_m),
            ("turn_anchor_rad", self.turn_anchor_rad),
            ("anchor_stride_m", self.anchor_stride_m),
            ("gap_insert_m", self.gap_insert_m),
            ("gap_fill_rotation_rad", self.gap_fill_rotation_rad),
            ("arrival_tolerance_m", self.arrival_tolerance_m),
            ("target_spacing_m", self.target_spacing_m),
            ("stop_tolerance_floor_m", self.stop_tolerance_floor_m),
            ("depth_tolerance_m", self.depth_tolerance_m),
            ("world_point_range_m", self.world_point_range_m),
            ("identity_distance_m", self.identity_distance_m),
            ("landmark_range_m", self.landmark_range_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be finite and > 0, found {v}"));
            }
        }
        for (name, v) in [
            ("near_static_m", self.near_static_m),
            ("near_static_rad", self.near_static_rad),
            ("max_stop_radius_m", self.max_stop_radius_m),
            ("depth_tolerance_quadratic", self.depth_tolerance_quadratic),
            ("min_target_m", self.min_target_m),
            ("blind_radius_m", self.blind_radius_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, format!("must be finite and >= 0, found {v}"));
            }
        }
        if self.interpolate_spacing_m > self.interpolate_segment_m {
            return bad(
                "interpolate_spacing_m",
                format!(
                    "= {} exceeds interpolate_segment_m = {}",
                    self.interpolate_spacing_m, self.interpolate_segment_m
                ),
            );
        }
        if !(self.duplicate_mask_iou > 0.0 && self.duplicate_mask_iou < 1.0) {
            return bad(
                "duplicate_mask_iou",
                format!("must be in (0, 1), found {}", self.duplicate_mask_iou),
            );
        }
        for (name, v) in [
            ("route_budget_points", self.route_budget_points),
            ("gap_fill_steps", self.gap_fill_steps),
            ("max_stalled_commands", self.max_stalled_commands),
            ("max_steps", self.max_steps),
        ] {
            if v == 0 {
                return bad(name, "must be > 0".into());
            }
        }
        if self.route_budget_points < 2 {
            return bad("route_budget_points", "must be >= 2 (the endpoints)".into());
        }
        self.agent.validate()?;
        self.executor.validate()?;
        self.episodes.validate()?;
        Ok(())
    }
}
