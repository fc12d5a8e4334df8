//! Episodes, instructions and their VLN-CE file format.
//!
//! In memory everything is in the **world frame** (Z up, metres, radians; DESIGN §2). Files use
//! Habitat's frame (Y up, -Z forward, `(x, y, z, w)` quaternions); the conversion happens only in
//! this module, with [`gvln_sim::frames::world_from_habitat`] / [`gvln_sim::frames::habitat_from_world`]
//! for points (`world (x, y, z) = habitat (x, -z, y)`) and
//! [`gvln_sim::frames::heading_from_habitat_quat`] / [`gvln_sim::frames::habitat_quat_from_heading`]
//! for the start rotation.
//!
//! # File format (`{split}.json.gz`, gzipped JSON, as VLN-CE's `VLN-CE-v1` loader reads it)
//! ```text
//! {"episodes": [{
//!     "episode_id": "17",                       // string (ints accepted on read)
//!     "trajectory_id": "4",                     // string (ints accepted; omitted when empty)
//!     "scene_id": "mp3d/X/X.glb" | "gvln/house_42",
//!     "start_position": [x, y, z],              // Habitat frame, metres
//!     "start_rotation": [qx, qy, qz, qw],       // yaw-only unit quaternion
//!     "info": {"geodesic_distance": 9.87,       // R2R; omitted when unknown (RxR has "role")
//!              "gvln": {...}},                   // our extension, below
//!     "goals": [{"position": [x, y, z], "radius": 3.0}],
//!     "reference_path": [[x, y, z], ...],
//!     "instruction": {"instruction_text": "...", "instruction_tokens": [ids...],
//!                     "instruction_id": "...", "language": "en-US"}   // last two RxR only
//!  }, ...],
//!  "instruction_vocab": {"word_list": ["<pad>", "<unk>", ...]}}
//! ```
//! Ground truth `{split}_gt.json.gz`: `{"<episode_id>": {"locations": [[x, y, z], ...], "actions":
//! [0|1|2|3, ...]}, ...}` (Habitat frame; actions 0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT).
//!
//! # Our extension: `info.gvln`
//! ```text
//! "gvln": {"format": 1, "house_seed": 42 | null, "storeys": 1 (optional; the house's storey count),
//!          "split": "val_unseen", "style": "r2r" | "rxr",
//!          "subtasks": [{"text", "char_start", "char_end", "checklist": [..], "waypoint_start",
//!                        "waypoint_end"}, ...]}
//! ```
//! It sits inside `info` because VLN-CE builds episodes with `VLNExtendedEpisode(**episode)` and
//! `InstructionData(**instruction)`, which reject unknown keys, while `info` is a free dict; so our
//! files stay loadable by VLN-CE. Unknown keys inside `gvln` are rejected on read (typos); unknown
//! keys elsewhere (RxR's `timed_instruction`, `annotator_id`, ...) are ignored. The start heading is
//! not stored separately: it is recovered from `start_rotation` (in `(-π, π]`).
//!
//! Reading real VLN-CE files: records without `info.gvln` get `house_seed = None`, no subtasks, the
//! split from the file name and the style from RxR's fields. Every error names the file, the
//! episode index and the field (JSON path), also for truncated gzip streams.

#[allow(clippy::module_inception)]
mod episode;
mod episode_set;
mod ground_truth;
mod habitat_file;
mod instruction;
mod subtask;
mod vocabulary;

pub use episode::Episode;
pub use episode_set::EpisodeSet;
pub use ground_truth::{action, GroundTruth};
pub use instruction::{Instruction, InstructionStyle};
pub use subtask::Subtask;
pub use vocabulary::{Vocabulary, PAD_TOKEN, UNK_TOKEN};

#[cfg(test)]
mod tests;
