//! One math vocabulary for the simulator: rapier's (glam-based) types, re-exported.
//!
//! `Pose` is a rigid transform `world_from_x` (rotation then translation). Names of poses say
//! which frame they map from and to (`world_from_base`, `base_from_camera`).

pub use rapier3d::math::{Mat3, Pose3 as Pose, Rot3, Vec2, Vec3};
