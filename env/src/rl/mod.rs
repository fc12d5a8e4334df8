//! Reinforcement-learning environments over the VLN task: [`NavEnv`] (stitched RGB-D +
//! instruction), [`PointNavEnv`] (goal vector + depth) and the batched [`VecEnv`], all writing
//! into caller or preallocated buffers, deterministic from `(seed, env_id, episode_index)`.
//! The Python package `gvln` (crate `gvln-py`) wraps these for gymnasium and Stable-Baselines3.
mod house_cache;
mod nav_env;
mod nav_env_config;
mod point_nav_env;
mod rl_env;
mod vec_env;

#[cfg(test)]
mod tests;

pub use house_cache::{CachedHouse, HouseCache};
pub use nav_env::{vocabulary_for, NavEnv};
pub use nav_env_config::{NavEnvConfig, PointNavEnvConfig, ResolvedNavConfig, RewardConfig};
pub use point_nav_env::PointNavEnv;
pub use rl_env::{ObsSlot, ObsSpec, RlEnv, StepResult};
pub use vec_env::VecEnv;
