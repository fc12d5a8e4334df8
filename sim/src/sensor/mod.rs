//! Sensors mounted on the agent: the camera rig and its stitched view with normalized
//! coordinates, observations, depth and odometry noise models, and image/array writers.
//!
//! * [`CameraRig`] (presets `groundingvln`, `vlm_ce`, `r2r_ce`) of [`MountedCamera`]s placed by
//!   [`CameraMount::base_from_camera`]; [`CameraRig::render`] fills an [`Observation`].
//! * [`StitchedLayout`] holds the one documented mapping [`NormalizedPoint`] <-> panel pixel /
//!   [`ImagePoint`]; the rig adds rays ([`CameraRay`]) and projections ([`Projection`]).
//! * [`DepthNoise`] (`none`, `d435`) and [`OdometryNoise`].
//! * [`observation_images`] (depth colormap, instance colours, strips, PNG) and [`npy`] (`.npy`
//!   writer) for people and numpy users.

mod camera_mount;
mod camera_ray;
mod camera_rig;
mod depth_noise;
mod mounted_camera;
mod normalized_point;
pub mod npy;
mod observation;
pub mod observation_images;
mod odometry_noise;
mod stitched_layout;

pub use camera_mount::CameraMount;
pub use camera_ray::CameraRay;
pub use camera_rig::{CameraRig, Projection, CAMERA_RIG_PRESETS, GROUNDINGVLN_PITCH_DOWN_RAD, PRESET_CAMERA_HEIGHT_M};
pub use depth_noise::{DepthNoise, DEPTH_NOISE_PRESETS};
pub use mounted_camera::MountedCamera;
pub use normalized_point::{NormalizedPoint, NORMALIZED_MAX};
pub use observation::Observation;
pub use odometry_noise::{NoisyOdometry, OdometryNoise, PlanarDelta};
pub use stitched_layout::{ImagePoint, PanelPixel, StitchedLayout};
