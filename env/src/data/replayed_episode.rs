//! [`ReplayedEpisode`]: the cache of one episode's replay (executed trajectory, per-step poses and
//! actions, waypoint arrivals, the frames the anchors need) and its labelled anchors; [`DropReason`].

use serde::{Deserialize, Serialize};

use gvln_sim::robot::{PlanarPose, PrimitiveAction};
use gvln_sim::sensor::{CameraRig, Observation};

use super::AnchorRecord;
use crate::episode::Episode;
use crate::executor::{ExecutedMotion, ExecutorCommand};

/// Why a candidate anchor (or the whole episode) was not kept.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DropReason {
    /// MOVE anchor without a genuine visible target (no densified executed point before the next
    /// anchor, inside the segment, passes the ground-contact / depth / occlusion / front-view /
    /// traversability checks).
    NoVisibleMoveTarget,
    /// A near-static candidate immediately before an arrival or turn anchor.
    NearStatic,
    /// A TURN anchor whose view has no visible cue compatible with the rotation (the anchor is kept
    /// without a target; this reason is recorded for the statistics only).
    NoTurnCue,
    /// The final pose is outside the terminal tolerance: no STOP label (the episode's STOP did not
    /// survive).
    StopOutsideTolerance,
    /// A reference waypoint the replay never came within the arrival tolerance of (no arrival anchor).
    WaypointMissed,
    /// Two candidates on the same step: the later one merged into the earlier.
    DuplicateStep,
    /// The replay could not follow the route to its end (stuck or out of steps).
    ReplayIncomplete,
}

impl DropReason {
    /// Every reason, in declaration order (for statistics tables).
    pub const ALL: [DropReason; 7] = [
        DropReason::NoVisibleMoveTarget,
        DropReason::NearStatic,
        DropReason::NoTurnCue,
        DropReason::StopOutsideTolerance,
        DropReason::WaypointMissed,
        DropReason::DuplicateStep,
        DropReason::ReplayIncomplete,
    ];

    /// The snake_case name (as serialized).
    pub fn as_str(self) -> &'static str {
        match self {
            DropReason::NoVisibleMoveTarget => "no_visible_move_target",
            DropReason::NearStatic => "near_static",
            DropReason::NoTurnCue => "no_turn_cue",
            DropReason::StopOutsideTolerance => "stop_outside_tolerance",
            DropReason::WaypointMissed => "waypoint_missed",
            DropReason::DuplicateStep => "duplicate_step",
            DropReason::ReplayIncomplete => "replay_incomplete",
        }
    }
}

/// One executor command of the replay and what it did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayCommand {
    /// The command given to the executor.
    pub command: ExecutorCommand,
    /// Low-level step before the command (index into [`ReplayedEpisode::poses`]).
    pub step_start: usize,
    /// Low-level step after it.
    pub step_end: usize,
    /// The executor's report.
    pub motion: ExecutedMotion,
}

/// The replay cache of one episode and its labelled anchors. Per-step arrays share one index: step
/// `i` is the state after `i` primitive actions (`poses[0]` is the start); `actions[i]` leads from
/// `poses[i]` to `poses[i + 1]`.
#[derive(Clone, Debug)]
pub struct ReplayedEpisode {
    /// The episode (unchanged).
    pub episode: Episode,
    /// The resampled reference route that was replayed (world, metres; z from the episode).
    pub route_m: Vec<[f32; 3]>,
    /// For every `route_m` point: the step of the replay's closest approach to it, and that distance
    /// in metres (the waypoint indices of the executed trajectory).
    pub waypoint_steps: Vec<(usize, f32)>,
    /// The camera rig (intrinsics and mounts of every panel).
    pub rig: CameraRig,
    /// True agent pose at every step (world, metres, yaw radians).
    pub poses: Vec<PlanarPose>,
    /// The primitive action of every step (`poses.len() - 1` of them).
    pub actions: Vec<PrimitiveAction>,
    /// Whether each step collided.
    pub collided: Vec<bool>,
    /// The executor commands in order.
    pub commands: Vec<ReplayCommand>,
    /// Stitched frames kept (anchor frames and between-anchor context frames, step order). Frames are
    /// rendered without depth noise. Each is about 2.2 MB at 960x256, so only these are kept.
    pub frames: Vec<Observation>,
    /// The step of every entry of `frames`.
    pub frame_steps: Vec<usize>,
    /// Stitched frames the labelling rendered: every kept frame, plus the frames of MOVE candidates
    /// that geometry allowed but whose target was not visible (the executor's own depth renders during
    /// the replay are not counted).
    pub frames_rendered: usize,
    /// The retained, labelled anchors in step order.
    pub anchors: Vec<AnchorRecord>,
    /// Dropped candidates: `(step, reason)`, in step order (`usize::MAX` step for episode-level
    /// reasons that have no step).
    pub dropped: Vec<(usize, DropReason)>,
    /// Whether the final anchor carries a STOP label (final subtask, pose inside the terminal
    /// tolerance). An episode whose STOP did not survive must be dropped whole by the exporter.
    pub stop_survived: bool,
    /// Whether the replay reached the end of the route (else `ReplayIncomplete` is in `dropped`).
    pub completed: bool,
    /// The final stopping radius sampled for this episode from U[0, `max_stop_radius_m`], metres.
    pub stopping_radius_m: f32,
    /// The terminal tolerance: `max(stopping_radius_m, stop_tolerance_floor_m)`, metres.
    pub terminal_tolerance_m: f32,
    /// Distance from the final pose to the goal, metres.
    pub final_distance_m: f32,
}

impl ReplayedEpisode {
    /// The frame with index `i` (as in [`AnchorRecord::frame`]); `None` when out of range.
    pub fn frame(&self, i: usize) -> Option<&Observation> {
        self.frames.get(i)
    }

    /// The frame of `anchor`.
    pub fn anchor_frame(&self, anchor: &AnchorRecord) -> Option<&Observation> {
        self.frames.get(anchor.frame)
    }

    /// Number of low-level steps executed.
    pub fn steps(&self) -> usize {
        self.actions.len()
    }

    /// Render the stitched frame of any replay `step` (the frame stream is not stored: it is a pure
    /// function of the cached pose), with `renderer` built from the episode's house. Errors on a step
    /// past the end.
    pub fn render_step(&self, renderer: &gvln_sim::render::Renderer, step: usize) -> crate::Result<Observation> {
        let pose = self.poses.get(step).ok_or_else(|| {
            crate::EnvError::Invalid(format!(
                "episode {}: step {step} is past the replay's {} steps",
                self.episode.episode_id,
                self.steps()
            ))
        })?;
        let mut obs = Observation::for_rig(&self.rig);
        self.rig.render(
            renderer,
            &pose.world_from_base(),
            &mut obs,
            &mut gvln_sim::render::RenderScratch::default(),
        )?;
        Ok(obs)
    }

    /// The executed trajectory in world XY (metres), one point per step.
    pub fn trajectory_xy_m(&self) -> Vec<[f32; 2]> {
        self.poses.iter().map(|p| [p.x_m, p.y_m]).collect()
    }
}
