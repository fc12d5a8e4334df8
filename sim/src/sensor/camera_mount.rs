//! [`CameraMount`]: where a camera sits on the agent, and the one function turning that into
//! `base_from_camera`.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::math::{Mat3, Pose, Rot3, Vec3};

/// Mount of one camera on the agent base (frames: DESIGN §2, [`crate::frames`]).
///
/// Each camera is pitched down by `pitch_down_rad` about **its own** left axis, then yawed by
/// `yaw_rad` about the base's up axis, as Habitat orients a sensor (`rotateX(pitch)` then
/// `rotateY(yaw)` in its Y-up frame), which is how the paper's panels were rendered. Every camera's
/// horizon therefore stays level at any pitch. Panels whose fields of view abut when level
/// (groundingvln: yaw ±60°, HFOV 60°) share their edge rays exactly at pitch 0; pitched, adjacent
/// edge rays stay mirror images about the seam's vertical plane (same elevation): at 15° the
/// panels leave a ≈4° gap on the top row and overlap by ≈1.7° (≈9 px) on the centre row and
/// ≈8.6° on the bottom row.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraMount {
    /// Yaw about the base's up axis, radians, counter-clockwise seen from above (+ = left).
    pub yaw_rad: f32,
    /// Downward pitch about the camera's own left axis, radians, in `(-π/2, π/2)`.
    pub pitch_down_rad: f32,
    /// Height of the optical centre above the base origin (the floor), metres.
    pub height_m: f32,
    /// Offset of the optical centre along the base's forward axis, metres.
    pub forward_m: f32,
}

impl CameraMount {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("yaw_rad", self.yaw_rad),
            ("height_m", self.height_m),
            ("forward_m", self.forward_m),
        ] {
            if !v.is_finite() {
                return Err(SimError::config(
                    format!("mount.{name}"),
                    format!("must be finite, found {v}"),
                ));
            }
        }
        let p = self.pitch_down_rad;
        if !(p.is_finite() && p.abs() < std::f32::consts::FRAC_PI_2) {
            return Err(SimError::config(
                "mount.pitch_down_rad",
                format!("must be in (-pi/2, pi/2), found {p}"),
            ));
        }
        Ok(())
    }

    /// The pose of the camera's **optical** frame (x right, y down, z forward) in the agent base
    /// frame (x forward, y left, z up): `p_base = base_from_camera * p_optical`.
    ///
    /// `base_from_camera = T(forward_m, 0, height_m) · R_z(yaw_rad) · R_y(pitch_down_rad) · B`, where
    /// `B` is [`crate::frames::BODY_FROM_OPTICAL`] (optical -> camera body x forward, y left, z up),
    /// `R_y` (about +Y, so +pitch tilts +X towards -Z) pitches the camera about its own left axis
    /// and `R_z` then yaws it about the base's up axis. Call [`CameraMount::validate`] first;
    /// non-finite fields give a non-finite pose.
    pub fn base_from_camera(&self) -> Pose {
        let b = crate::frames::BODY_FROM_OPTICAL;
        // BODY_FROM_OPTICAL is given as rows; glam wants columns.
        let body_from_optical = Mat3::from_cols(
            Vec3::new(b[0][0], b[1][0], b[2][0]),
            Vec3::new(b[0][1], b[1][1], b[2][1]),
            Vec3::new(b[0][2], b[1][2], b[2][2]),
        );
        let rotation = Rot3::from_rotation_z(self.yaw_rad)
            * Rot3::from_rotation_y(self.pitch_down_rad)
            * Rot3::from_mat3(&body_from_optical);
        Pose::from_parts(Vec3::new(self.forward_m, 0.0, self.height_m), rotation.normalize())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-6
    }

    #[test]
    fn level_front_camera_axes() {
        let m = CameraMount {
            yaw_rad: 0.0,
            pitch_down_rad: 0.0,
            height_m: 1.25,
            forward_m: 0.1,
        };
        let p = m.base_from_camera();
        // optical z (forward) = base +x, optical x (right) = base -y, optical y (down) = base -z
        assert!(close(p.rotation * Vec3::Z, Vec3::X));
        assert!(close(p.rotation * Vec3::X, -Vec3::Y));
        assert!(close(p.rotation * Vec3::Y, -Vec3::Z));
        assert!(close(p.translation, Vec3::new(0.1, 0.0, 1.25)));
    }

    #[test]
    fn yaw_turns_left_and_pitch_looks_down() {
        let (s, c) = (15f32.to_radians().sin(), 15f32.to_radians().cos());
        let m = CameraMount {
            yaw_rad: std::f32::consts::FRAC_PI_2,
            pitch_down_rad: 0.0,
            height_m: 1.0,
            forward_m: 0.0,
        };
        assert!(close(m.base_from_camera().rotation * Vec3::Z, Vec3::Y)); // looks left
        let m = CameraMount {
            yaw_rad: 0.0,
            pitch_down_rad: 15f32.to_radians(),
            ..m
        };
        let fwd = m.base_from_camera().rotation * Vec3::Z;
        assert!(close(fwd, Vec3::new(c, 0.0, -s)), "{fwd:?}"); // 15 deg below the horizon
                                                               // The front camera's horizon stays level: its x axis is horizontal.
        assert!((m.base_from_camera().rotation * Vec3::X).z.abs() < 1e-6);
    }

    #[test]
    fn yawed_cameras_keep_a_level_horizon_and_look_down_by_the_pitch() {
        for (yaw_deg, pitch_deg) in [(60f32, 15f32), (-60.0, 15.0), (60.0, -10.0), (135.0, 35.0)] {
            let (yaw, pitch) = (yaw_deg.to_radians(), pitch_deg.to_radians());
            let m = CameraMount {
                yaw_rad: yaw,
                pitch_down_rad: pitch,
                height_m: 1.25,
                forward_m: 0.0,
            };
            let r = m.base_from_camera().rotation;
            // the optical axis: azimuth = yaw, elevation = -pitch (Habitat: pitch, then yaw)
            let want = Vec3::new(pitch.cos() * yaw.cos(), pitch.cos() * yaw.sin(), -pitch.sin());
            assert!(close(r * Vec3::Z, want), "{yaw_deg} {pitch_deg}: {:?}", r * Vec3::Z);
            // image x (right) is horizontal: no roll
            assert!((r * Vec3::X).z.abs() < 1e-6, "{yaw_deg} {pitch_deg}");
            assert!(close(r * Vec3::X, Vec3::new(yaw.sin(), -yaw.cos(), 0.0)));
        }
    }

    #[test]
    fn validate_names_fields() {
        let ok = CameraMount {
            yaw_rad: 0.0,
            pitch_down_rad: 0.2,
            height_m: 1.25,
            forward_m: 0.0,
        };
        assert!(ok.validate().is_ok());
        let e = CameraMount {
            pitch_down_rad: 2.0,
            ..ok
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("pitch_down_rad"), "{e}");
        let e = CameraMount {
            height_m: f32::NAN,
            ..ok
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("height_m"), "{e}");
    }
}
