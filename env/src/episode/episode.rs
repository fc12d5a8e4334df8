//! [`Episode`]: one VLN task instance, in the world frame (Z up).

use serde::{Deserialize, Serialize};

use super::instruction::Instruction;
use crate::error::{EnvError, Result};

/// One navigation episode. All positions are in the **world frame** (Z up, metres, DESIGN §2);
/// the Habitat frame only exists inside the episode files (see the [module docs](super)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Unique id within its set (VLN-CE casts ids to strings).
    pub episode_id: String,
    /// Id of the route this instruction describes (several instructions share one route); empty
    /// when the file has none.
    pub trajectory_id: String,
    /// Scene identifier: a VLN-CE scene path (`mp3d/{scene}/{scene}.glb`) or one of our houses.
    pub scene_id: String,
    /// Seed of the procedural house, when the scene is one of ours.
    pub house_seed: Option<u64>,
    /// Storeys of that house (`HouseSpec::storeys`), when the file records it: the same seed with
    /// another storey count is another house.
    pub house_storeys: Option<u32>,
    /// Split name (`train`, `val_seen`, `val_unseen`, ...).
    pub split: String,
    /// Start position of the agent base, world frame, metres.
    pub start_position_m: [f32; 3],
    /// Start heading: yaw about world +Z, counter-clockwise from +X, radians.
    pub start_heading_rad: f32,
    /// Goal point, world frame, metres.
    pub goal_position_m: [f32; 3],
    /// Goal radius from the file (VLN-CE uses 3.0 m); success itself is decided by the metrics'
    /// `success_distance_m`.
    pub goal_radius_m: f32,
    /// Sparse reference waypoints from start to goal, world frame, metres.
    pub reference_path_m: Vec<[f32; 3]>,
    /// Geodesic start-to-goal distance in metres (R2R `info.geodesic_distance`); `None` when the
    /// file does not give it (RxR).
    pub geodesic_distance_m: Option<f32>,
    /// The instruction.
    pub instruction: Instruction,
}

fn finite3(p: &[f32; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

impl Episode {
    /// Checks the episode: non-empty ids, finite numbers, a non-empty reference path, and subtasks
    /// that are exact substrings at their character ranges, ordered and non-overlapping, whose
    /// inclusive waypoint intervals partition the reference path (the first starts at waypoint 0,
    /// the last ends at the final waypoint, each starts at the previous end or the one after it)
    /// and whose checklists hold 2-3 non-empty items. The error names the episode and the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| {
            Err(EnvError::Invalid(format!(
                "episode `{}`: `{field}` {reason}",
                self.episode_id
            )))
        };
        if self.episode_id.is_empty() {
            return Err(EnvError::Invalid("episode with an empty `episode_id`".into()));
        }
        if self.scene_id.is_empty() {
            return bad("scene_id", "is empty".into());
        }
        if !finite3(&self.start_position_m) {
            return bad(
                "start_position_m",
                format!("= {:?} is not finite", self.start_position_m),
            );
        }
        if !self.start_heading_rad.is_finite() {
            return bad(
                "start_heading_rad",
                format!("= {} is not finite", self.start_heading_rad),
            );
        }
        if !finite3(&self.goal_position_m) {
            return bad("goal_position_m", format!("= {:?} is not finite", self.goal_position_m));
        }
        if !(self.goal_radius_m.is_finite() && self.goal_radius_m >= 0.0) {
            return bad(
                "goal_radius_m",
                format!("= {} is not a finite non-negative number", self.goal_radius_m),
            );
        }
        if let Some(g) = self.geodesic_distance_m {
            if !(g.is_finite() && g >= 0.0) {
                return bad(
                    "geodesic_distance_m",
                    format!("= {g} is not a finite non-negative number"),
                );
            }
        }
        if self.reference_path_m.is_empty() {
            return bad("reference_path_m", "is empty".into());
        }
        for (i, p) in self.reference_path_m.iter().enumerate() {
            if !finite3(p) {
                return bad(&format!("reference_path_m[{i}]"), format!("= {p:?} is not finite"));
            }
        }
        self.validate_subtasks()
    }

    fn validate_subtasks(&self) -> Result<()> {
        let subtasks = &self.instruction.subtasks;
        if subtasks.is_empty() {
            return Ok(());
        }
        let bad = |field: String, reason: String| {
            Err(EnvError::Invalid(format!(
                "episode `{}`: `{field}` {reason}",
                self.episode_id
            )))
        };
        let text = &self.instruction.text;
        // byte offset of every char index, plus the end
        let offsets: Vec<usize> = text
            .char_indices()
            .map(|(b, _)| b)
            .chain(std::iter::once(text.len()))
            .collect();
        let n_chars = offsets.len() - 1;
        let n_wp = self.reference_path_m.len();
        for (k, s) in subtasks.iter().enumerate() {
            let f = |name: &str| format!("instruction.subtasks[{k}].{name}");
            if s.char_start >= s.char_end || s.char_end > n_chars {
                return bad(
                    f("char_start..char_end"),
                    format!(
                        "= {}..{} is empty or outside the {n_chars}-character instruction",
                        s.char_start, s.char_end
                    ),
                );
            }
            let slice = &text[offsets[s.char_start]..offsets[s.char_end]];
            if slice != s.text {
                return bad(
                    f("text"),
                    format!(
                        "= {:?} differs from the instruction at those characters: {slice:?}",
                        s.text
                    ),
                );
            }
            if !(2..=3).contains(&s.checklist.len()) {
                return bad(
                    f("checklist"),
                    format!("has {} items, expected 2 or 3", s.checklist.len()),
                );
            }
            if let Some(j) = s.checklist.iter().position(|c| c.trim().is_empty()) {
                return bad(f(&format!("checklist[{j}]")), "is empty".into());
            }
            if s.waypoint_start > s.waypoint_end || s.waypoint_end >= n_wp {
                return bad(
                    f("waypoint_start..=waypoint_end"),
                    format!(
                        "= {}..={} is reversed or outside the {n_wp}-waypoint reference path",
                        s.waypoint_start, s.waypoint_end
                    ),
                );
            }
            if k == 0 {
                if s.waypoint_start != 0 {
                    return bad(
                        f("waypoint_start"),
                        format!("= {}, the first subtask must start at 0", s.waypoint_start),
                    );
                }
            } else {
                let p = &subtasks[k - 1];
                if s.char_start < p.char_end {
                    return bad(
                        f("char_start"),
                        format!(
                            "= {} overlaps or precedes the previous subtask (ends at {})",
                            s.char_start, p.char_end
                        ),
                    );
                }
                if s.waypoint_start != p.waypoint_end && s.waypoint_start != p.waypoint_end + 1 {
                    return bad(
                        f("waypoint_start"),
                        format!(
                            "= {} is not contiguous with the previous subtask's waypoint_end {}",
                            s.waypoint_start, p.waypoint_end
                        ),
                    );
                }
            }
        }
        let last = subtasks.last().expect("non-empty");
        if last.waypoint_end != n_wp - 1 {
            return bad(
                format!("instruction.subtasks[{}].waypoint_end", subtasks.len() - 1),
                format!(
                    "= {}, the last subtask must end at the final waypoint {}",
                    last.waypoint_end,
                    n_wp - 1
                ),
            );
        }
        Ok(())
    }
}
