//! Instructions from route facts: R2R- and RxR-style text with ground-truth subtasks.
mod instruction_writer;
mod route_facts;

pub use instruction_writer::{InstructionWriter, WrittenInstruction, WrittenSubtask};
pub use route_facts::{Landmark, Leg, RouteFacts, Side, StairDirection, StairPlace, Turn};
