//! Sensors mounted on the agent: the camera rig and its stitched view with normalized
//! coordinates, observations, depth and odometry noise models, and image/array writers.

mod depth_noise;
mod odometry_noise;

pub use depth_noise::{DepthNoise, DEPTH_NOISE_PRESETS};
pub use odometry_noise::{NoisyOdometry, OdometryNoise, PlanarDelta};
