//! The low-level executor (GroundingVLN §3.3 "Low-Level Planning and Execution"): a decision's
//! TURN / STOP / MOVE(pixel goal) turned into VLN-CE primitive actions on a [`SimEnv`].
//!
//! * [`Executor`] with [`ExecutorConfig`] and [`PoseSource`]; [`ExecutorCommand`] in,
//!   [`ExecutedMotion`] (distance, signed heading change, collisions, steps, [`StopReason`]) out.
//! * [`LocalMap`]: the occupancy grid accumulated from every observed depth frame, and its A*.
//! * [`SimEnv`]: the simulated robot (true pose, physics, rendering with depth noise, step log).
//! * [`StridedDepth`]: depth at the executor's sampled pixels only (the data engine's replay).
#[allow(clippy::module_inception)]
mod executor;
mod local_map;
mod ray_batch;
mod sim_env;
#[cfg(test)]
pub(crate) mod storey_tests;
mod strided_depth;
#[cfg(test)]
mod tests;

pub use executor::{ExecutedMotion, Executor, ExecutorCommand, ExecutorConfig, PoseSource, StopReason};
pub(crate) use local_map::{floor_i64, MIN_TREAD_M};
pub use local_map::{grid_astar, CellState, LocalMap};
pub(crate) use ray_batch::{IntegrationParams, RayBatch};
pub use sim_env::SimEnv;
pub use strided_depth::StridedDepth;
