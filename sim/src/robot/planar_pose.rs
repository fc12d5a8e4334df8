//! [`PlanarPose`]: where the agent stands on the floor.

use serde::{Deserialize, Serialize};

use crate::math::{Pose, Rot3, Vec2, Vec3};

/// The agent's pose on the floor plane (z = 0): position in world metres and heading (yaw about
/// world +Z, counter-clockwise from world +X, radians; DESIGN §2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanarPose {
    /// World x, metres.
    pub x_m: f32,
    /// World y, metres.
    pub y_m: f32,
    /// Heading, radians, wrapped to `(-π, π]` by the agent.
    pub yaw_rad: f32,
}

impl PlanarPose {
    /// A pose from its parts.
    pub const fn new(x_m: f32, y_m: f32, yaw_rad: f32) -> Self {
        PlanarPose { x_m, y_m, yaw_rad }
    }

    /// The position as a vector, metres.
    pub fn xy(&self) -> Vec2 {
        Vec2::new(self.x_m, self.y_m)
    }

    /// The unit forward direction (base +X) in the world.
    pub fn forward(&self) -> Vec2 {
        let (s, c) = self.yaw_rad.sin_cos();
        Vec2::new(c, s)
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x_m.is_finite() && self.y_m.is_finite() && self.yaw_rad.is_finite()
    }

    /// `world_from_base`: the base frame (x forward, y left, z up) at floor height.
    pub fn world_from_base(&self) -> Pose {
        Pose::from_parts(Vec3::new(self.x_m, self.y_m, 0.0), Rot3::from_rotation_z(self.yaw_rad))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_from_base_maps_forward_and_left() {
        let p = PlanarPose::new(1.0, 2.0, std::f32::consts::FRAC_PI_2);
        let w = p.world_from_base();
        // base +X (forward) is world +Y at heading 90°, base +Y (left) is world -X
        let f = w.transform_point(Vec3::new(1.0, 0.0, 0.0));
        let l = w.transform_point(Vec3::new(0.0, 1.0, 0.0));
        assert!((f - Vec3::new(1.0, 3.0, 0.0)).length() < 1e-6, "{f:?}");
        assert!((l - Vec3::new(0.0, 2.0, 0.0)).length() < 1e-6, "{l:?}");
        assert!((p.forward() - Vec2::new(0.0, 1.0)).length() < 1e-6);
    }
}
