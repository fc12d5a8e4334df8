//! The VLN task on generated houses: splits, episode generation and route analysis.
mod episode_generator;
pub mod route_analysis;
mod split;

pub use episode_generator::{house_seed_of_scene_id, mix, scene_id, EpisodeGenConfig, EpisodeGenerator, HouseContext};
pub use split::{Split, TEST_HOUSE_BASE, VAL_UNSEEN_HOUSE_BASE};
