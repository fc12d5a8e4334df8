//! The navigation grid and geodesics: which cells an upright cylindrical agent can occupy
//! ([`NavGrid`], built from scene geometry alone), geodesic distance fields to a goal by fast
//! marching ([`DistanceField`]) and line-of-sight-smoothed shortest paths. World XY, metres.

mod distance_field;
mod nav_grid;
mod nav_grid_config;
#[cfg(test)]
mod tests;

pub use distance_field::DistanceField;
pub use nav_grid::{path_length_m, NavGrid, NO_COMPONENT};
pub use nav_grid_config::NavGridConfig;
