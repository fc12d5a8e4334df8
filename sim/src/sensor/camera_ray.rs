//! [`CameraRay`]: the ray through an image point, scaled so that depth indexes it directly.

use crate::math::Vec3;

/// A ray from a camera's optical centre. `direction` is the optical-frame ray `((u-cx)/fx,
/// (v-cy)/fy, 1)` rotated into the ray's frame (base or world), so it is **not** unit length: the
/// surface point seen with z-depth `d` metres (the renderer's depth) is `origin_m + d · direction`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraRay {
    /// Optical centre, metres, in the ray's frame.
    pub origin_m: Vec3,
    /// Direction with unit optical-axis (z) component, in the ray's frame.
    pub direction: Vec3,
}

impl CameraRay {
    /// The point at z-depth `depth_m` metres along the optical axis.
    pub fn point_at_depth(&self, depth_m: f32) -> Vec3 {
        self.origin_m + depth_m * self.direction
    }

    /// The direction scaled to unit length.
    pub fn unit_direction(&self) -> Vec3 {
        self.direction.normalize()
    }
}
