//! Frames, units and axis constants, defined once (DESIGN §2).
//!
//! * **World**: right-handed, **Z up**, metres, seconds, radians.
//! * **Agent base**: x forward, y left, z up (ROS REP-103). The agent's `heading` is its yaw about
//!   world +Z, counter-clockwise from world +X. `world_from_base` maps base coordinates to world.
//! * **Camera optical frame**: x right, y down, z forward (OpenCV). Depth is the z-distance in
//!   metres along the optical axis (not the ray length); `0.0` means "no valid depth".
//! * **Images**: row-major `[H, W, C]`, origin at the top-left pixel; pixel `(u, v)` has its centre
//!   at `(u + 0.5, v + 0.5)` in continuous image coordinates.
//! * **Habitat / VLN-CE files**: Y up, -Z forward, quaternions `(x, y, z, w)`. Conversion happens at
//!   the file boundary only ([`habitat_from_world`], [`world_from_habitat`]).

/// World up (+Z).
pub const UP: [f32; 3] = [0.0, 0.0, 1.0];
/// Gravity direction (-Z).
pub const GRAVITY_DIR: [f32; 3] = [0.0, 0.0, -1.0];
/// Agent base forward axis in the base frame (+X).
pub const BASE_FORWARD: [f32; 3] = [1.0, 0.0, 0.0];
/// Agent base left axis in the base frame (+Y).
pub const BASE_LEFT: [f32; 3] = [0.0, 1.0, 0.0];

/// The rotation taking camera optical coordinates (x right, y down, z forward) to a "camera body"
/// frame with x forward, y left, z up, as rows: `body = M * optical`.
pub const BODY_FROM_OPTICAL: [[f32; 3]; 3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]];

/// World point (Z up) to Habitat's frame (Y up, -Z forward): `(x, y, z) -> (x, z, -y)`.
///
/// World +X maps to Habitat +X, world +Y (left of an agent facing +X) to Habitat -Z, world +Z to
/// Habitat +Y. This is a proper rotation (determinant +1), so headings keep their sense.
pub fn habitat_from_world(p: [f64; 3]) -> [f64; 3] {
    [p[0], p[2], -p[1]]
}

/// Habitat point (Y up) to world (Z up): the inverse of [`habitat_from_world`].
pub fn world_from_habitat(p: [f64; 3]) -> [f64; 3] {
    [p[0], -p[2], p[1]]
}

/// Agent heading (yaw about world +Z, radians) to a Habitat rotation quaternion `(x, y, z, w)`.
///
/// Habitat agents face -Z at identity; in our world the identity heading faces +X, which maps to
/// Habitat +X. A heading θ about world +Z is a rotation about Habitat +Y by θ, composed with the
/// rotation taking Habitat -Z to +X (a -90° turn about +Y).
pub fn habitat_quat_from_heading(heading_rad: f64) -> [f64; 4] {
    let a = heading_rad - std::f64::consts::FRAC_PI_2;
    let (s, c) = (0.5 * a).sin_cos();
    [0.0, s, 0.0, c]
}

/// Habitat rotation quaternion `(x, y, z, w)` to our heading: the yaw that maps the agent's
/// forward (-Z in Habitat) into the world XY plane. Errors on a non-unit or non-finite quaternion, and on
/// one that is not a rotation about the up axis (a tilted agent).
pub fn heading_from_habitat_quat(q: [f64; 4]) -> Result<f64, String> {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !n.is_finite() || (n - 1.0).abs() > 1e-3 {
        return Err(format!("rotation {q:?} is not a unit quaternion (norm {n})"));
    }
    let [x, y, z, w] = q.map(|v| v / n);
    // a start rotation turns about Habitat's up axis (+Y) only: x = z = 0. Anything else tilts the
    // agent, which a planar heading cannot represent.
    if x.abs() > 1e-3 || z.abs() > 1e-3 {
        return Err(format!(
            "rotation {q:?} is not about the up axis (x, z = {x:.4}, {z:.4}; expected 0, 0): the agent would be tilted"
        ));
    }
    // rotate Habitat forward f = (0, 0, -1) by q: f' = q f q*
    let fx = -(2.0 * (x * z + w * y));
    let fz = -(1.0 - 2.0 * (x * x + y * y));
    let world = world_from_habitat([fx, 0.0, fz]);
    Ok(world[1].atan2(world[0]))
}

/// Wrap an angle to `(-π, π]`.
pub fn wrap_angle(a: f32) -> f32 {
    let mut r = a.rem_euclid(std::f32::consts::TAU);
    if r > std::f32::consts::PI {
        r -= std::f32::consts::TAU;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn habitat_round_trip_points() {
        let p = [1.5, -2.25, 0.75];
        let h = habitat_from_world(p);
        assert_eq!(h, [1.5, 0.75, 2.25]);
        assert_eq!(world_from_habitat(h), p);
    }

    #[test]
    fn habitat_heading_round_trip_and_known_values() {
        // Heading 0 (facing world +X) must face Habitat +X: rotate -Z to +X = -90 deg about +Y.
        let q = habitat_quat_from_heading(0.0);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q[1] + s).abs() < 1e-12 && (q[3] - s).abs() < 1e-12, "{q:?}");
        // Habitat identity faces -Z = world +Y = heading +90 deg.
        let h = heading_from_habitat_quat([0.0, 0.0, 0.0, 1.0]).unwrap();
        assert!((h - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        for k in -12..=12 {
            let a = k as f64 * 0.25;
            let back = heading_from_habitat_quat(habitat_quat_from_heading(a)).unwrap();
            let d = (back - a).rem_euclid(std::f64::consts::TAU);
            assert!(d < 1e-9 || (std::f64::consts::TAU - d) < 1e-9, "{a} -> {back}");
        }
        assert!(heading_from_habitat_quat([0.0, 0.0, 0.0, 2.0]).is_err());
        // 30 degrees of roll about Habitat's forward axis (z): a tilt, not a heading
        let (s, c) = (15f64.to_radians().sin(), 15f64.to_radians().cos());
        let e = heading_from_habitat_quat([0.0, 0.0, s, c]).unwrap_err();
        assert!(e.contains("not about the up axis"), "{e}");
    }

    #[test]
    fn wrap_angle_range() {
        for k in -40..40 {
            let a = k as f32 * 0.7;
            let w = wrap_angle(a);
            assert!(w > -std::f32::consts::PI - 1e-6 && w <= std::f32::consts::PI + 1e-6);
            assert!(((w - a) / std::f32::consts::TAU).round() * std::f32::consts::TAU - (w - a) < 1e-4);
        }
    }
}
