//! [`CameraSpec`]: pinhole intrinsics and clip planes of one camera.
//!
//! Convention (DESIGN §2): the camera looks along +z of its optical frame (x right, y down). A
//! continuous image coordinate `(u, v)` (pixels, origin at the top-left corner of the image) maps to
//! the optical-frame ray `((u - cx)/fx, (v - cy)/fy, 1)`. Pixel `(i, j)` has its centre at
//! `(i + 0.5, j + 0.5)`, so the ray through its centre is `((i + 0.5 - cx)/fx, (j + 0.5 - cy)/fy, 1)`.
//! With `cx = W/2` the optical axis passes through the shared corner of the four middle pixels.

use crate::error::{Result, SimError};
use crate::math::Vec3;

/// Pinhole intrinsics (pixels) and clip distances (metres) of one camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSpec {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Horizontal focal length, pixels.
    pub fx_px: f32,
    /// Vertical focal length, pixels.
    pub fy_px: f32,
    /// Principal point x, pixels from the left image edge (continuous coordinates).
    pub cx_px: f32,
    /// Principal point y, pixels from the top image edge (continuous coordinates).
    pub cy_px: f32,
    /// Near clip distance along the optical axis, metres (> 0).
    pub near_m: f32,
    /// Far clip distance along the optical axis, metres (> near). Surfaces beyond it are not seen.
    pub far_m: f32,
}

/// Largest image side accepted, pixels (keeps pixel indices and edge functions well inside f32).
pub const MAX_IMAGE_SIDE_PX: u32 = 8192;

impl CameraSpec {
    /// A centred pinhole camera from its horizontal field of view.
    ///
    /// `fx = fy = (W/2) / tan(hfov/2)`, `cx = W/2`, `cy = H/2` (square pixels). `hfov_rad` must be in
    /// `(0, π)`; `near_m`, `far_m` are z-distances in metres with `0 < near < far`.
    pub fn from_hfov(width_px: u32, height_px: u32, hfov_rad: f32, near_m: f32, far_m: f32) -> Result<Self> {
        if !(hfov_rad.is_finite() && hfov_rad > 0.0 && hfov_rad < std::f32::consts::PI) {
            return Err(SimError::config(
                "hfov_rad",
                format!("must be in (0, pi), found {hfov_rad}"),
            ));
        }
        let f = 0.5 * width_px as f32 / (0.5 * hfov_rad).tan();
        let spec = CameraSpec {
            width_px,
            height_px,
            fx_px: f,
            fy_px: f,
            cx_px: 0.5 * width_px as f32,
            cy_px: 0.5 * height_px as f32,
            near_m,
            far_m,
        };
        spec.validate()?;
        Ok(spec)
    }

    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("width_px", self.width_px), ("height_px", self.height_px)] {
            if v == 0 || v > MAX_IMAGE_SIDE_PX {
                return Err(SimError::config(
                    name,
                    format!("must be in [1, {MAX_IMAGE_SIDE_PX}], found {v}"),
                ));
            }
        }
        for (name, v) in [("fx_px", self.fx_px), ("fy_px", self.fy_px)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::config(name, format!("must be finite and > 0, found {v}")));
            }
        }
        for (name, v) in [("cx_px", self.cx_px), ("cy_px", self.cy_px)] {
            if !v.is_finite() {
                return Err(SimError::config(name, format!("must be finite, found {v}")));
            }
        }
        if !(self.near_m.is_finite() && self.near_m > 0.0) {
            return Err(SimError::config(
                "near_m",
                format!("must be finite and > 0, found {}", self.near_m),
            ));
        }
        if !(self.far_m.is_finite() && self.far_m > self.near_m) {
            return Err(SimError::config(
                "far_m",
                format!("must be finite and > near_m ({}), found {}", self.near_m, self.far_m),
            ));
        }
        Ok(())
    }

    /// Horizontal field of view, radians (edge to edge of the image).
    pub fn hfov_rad(&self) -> f32 {
        (self.cx_px / self.fx_px).atan() + ((self.width_px as f32 - self.cx_px) / self.fx_px).atan()
    }

    /// Vertical field of view, radians (edge to edge of the image).
    pub fn vfov_rad(&self) -> f32 {
        (self.cy_px / self.fy_px).atan() + ((self.height_px as f32 - self.cy_px) / self.fy_px).atan()
    }

    /// Number of pixels, `W * H`.
    pub fn pixel_count(&self) -> usize {
        self.width_px as usize * self.height_px as usize
    }
}

/// The optical-frame ray (z = 1) through the continuous image point `(u_px, v_px)`.
///
/// Pixel `(i, j)`'s centre is `(i + 0.5, j + 0.5)`; a point at depth `z` metres on this ray is
/// `z * camera_ray(..)` in the optical frame.
pub fn camera_ray(camera: &CameraSpec, u_px: f32, v_px: f32) -> Vec3 {
    Vec3::new(
        (u_px - camera.cx_px) / camera.fx_px,
        (v_px - camera.cy_px) / camera.fy_px,
        1.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_hfov_matches_the_documented_formula() {
        let c = CameraSpec::from_hfov(320, 256, 60f32.to_radians(), 0.05, 20.0).unwrap();
        // DESIGN §3: groundingvln panels have fx = fy ~= 277.13 px.
        assert!((c.fx_px - 277.128).abs() < 0.01, "{}", c.fx_px);
        assert_eq!(c.fx_px, c.fy_px);
        assert_eq!((c.cx_px, c.cy_px), (160.0, 128.0));
        assert!((c.hfov_rad() - 60f32.to_radians()).abs() < 1e-6);
        // vfov = 2 atan(tan(30 deg) * 256/320)
        let vfov = 2.0 * (30f32.to_radians().tan() * 0.8).atan();
        assert!((c.vfov_rad() - vfov).abs() < 1e-6);
    }

    #[test]
    fn ray_through_image_edge_has_half_fov_angle() {
        let c = CameraSpec::from_hfov(128, 128, 90f32.to_radians(), 0.05, 20.0).unwrap();
        let r = camera_ray(&c, 128.0, 64.0);
        assert!((r.x - 1.0).abs() < 1e-6 && r.y.abs() < 1e-6 && r.z == 1.0);
        let r = camera_ray(&c, 0.0, 0.0);
        assert!((r.x + 1.0).abs() < 1e-6 && (r.y + 1.0).abs() < 1e-6);
    }

    #[test]
    fn bad_fields_are_named() {
        let ok = CameraSpec::from_hfov(64, 48, 1.0, 0.1, 10.0).unwrap();
        let cases: [(&str, CameraSpec); 6] = [
            ("width_px", CameraSpec { width_px: 0, ..ok }),
            (
                "height_px",
                CameraSpec {
                    height_px: 100_000,
                    ..ok
                },
            ),
            ("fx_px", CameraSpec { fx_px: -1.0, ..ok }),
            ("cy_px", CameraSpec { cy_px: f32::NAN, ..ok }),
            ("near_m", CameraSpec { near_m: 0.0, ..ok }),
            ("far_m", CameraSpec { far_m: 0.05, ..ok }),
        ];
        for (field, c) in cases {
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
        let e = CameraSpec::from_hfov(64, 48, 4.0, 0.1, 10.0).unwrap_err().to_string();
        assert!(e.contains("hfov_rad"), "{e}");
    }
}
