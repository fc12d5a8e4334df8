//! The agent: its config and presets, the differential drive, collide-and-slide motion and the
//! VLN-CE primitive actions.

mod agent;
mod agent_config;
mod diff_drive;
mod planar_pose;
mod primitive_action;

pub use agent::{Agent, Slide, StepOutcome};
pub use agent_config::{AgentConfig, AGENT_PRESETS};
pub use diff_drive::DiffDrive;
pub use planar_pose::PlanarPose;
pub use primitive_action::PrimitiveAction;
