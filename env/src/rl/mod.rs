//! Reinforcement-learning environments over the VLN task: [`NavEnv`] (stitched RGB-D +
//! instruction), [`PointNavEnv`] (goal vector + depth), [`PixelGoalEnv`] (high-level MOVE / TURN /
//! STOP run by the executor), [`GroundedEnv`] (raw model text, GEAR reward) and the batched
//! [`VecEnv`] over any [`BatchEnv`], all writing into caller or preallocated buffers,
//! deterministic from `(seed, env_id, episode_index)`; [`AnchorSet`] scores groups of outputs at
//! GEAR anchors.
//! The Python package `gvln` (crate `gvln-py`) wraps these for gymnasium and Stable-Baselines3.
mod anchor_set;
mod grounded_env;
mod house_cache;
mod live_anchor;
mod nav_env;
mod nav_env_config;
mod pixel_goal_env;
mod point_nav_env;
mod rl_env;
mod vec_env;

#[cfg(test)]
mod decision_env_tests;
#[cfg(test)]
mod tests;

pub use anchor_set::{group_advantages, AnchorSet, GroupScores};
pub use grounded_env::GroundedEnv;
pub use house_cache::{CachedHouse, HouseCache};
pub use live_anchor::{instance_categories, GearScore, InvalidReason, LiveAnchor};
pub use nav_env::{vocabulary_for, NavEnv};
pub use nav_env_config::{
    GroundedEnvConfig, NavEnvConfig, PixelGoalEnvConfig, PointNavEnvConfig, ResolvedNavConfig, RewardConfig,
};
pub use pixel_goal_env::{command_from_parts, DecisionOutcome, PixelGoalEnv};
pub use point_nav_env::PointNavEnv;
pub use rl_env::{BatchEnv, EnvStatus, ObsSlot, ObsSpec, RlEnv, StepResult};
pub use vec_env::VecEnv;
