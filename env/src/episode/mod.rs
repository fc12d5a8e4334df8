//! Episodes, instructions and their VLN-CE file format.
//!
//! In memory everything is in the **world frame** (Z up, metres, radians; DESIGN §2). Files use
//! Habitat's frame (Y up, -Z forward, `(x, y, z, w)` quaternions), converted only here with
//! [`gvln_sim::frames`].

#[allow(clippy::module_inception)]
mod episode;
mod ground_truth;
mod instruction;
mod subtask;
mod vocabulary;

pub use episode::Episode;
pub use ground_truth::{action, GroundTruth};
pub use instruction::{Instruction, InstructionStyle};
pub use subtask::Subtask;
pub use vocabulary::{Vocabulary, PAD_TOKEN, UNK_TOKEN};
