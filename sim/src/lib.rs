//! `gvln-sim`: one world of a house — rapier3d collision, the differential-drive agent, the
//! navigation grid and geodesics, the software RGB-D-semantic rasterizer, the camera rig and the
//! depth / pose noise models. Frames and units are defined once in [`frames`].
#![warn(missing_docs)]

pub mod error;
pub mod frames;
pub mod math;
pub mod nav;
pub mod physics;
pub mod render;
pub mod robot;
pub mod sensor;
pub mod viz;
pub mod world;

pub use error::{Result, SimError};
