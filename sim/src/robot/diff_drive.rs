//! [`DiffDrive`]: a differential-drive base with velocity and acceleration limits and exact arc
//! integration.

use crate::error::{Result, SimError};
use crate::frames::wrap_angle;
use crate::robot::{AgentConfig, PlanarPose};

/// A differential-drive base in the floor plane.
///
/// Commands are a twist `(v, ω)` (forward speed m/s, yaw rate rad/s, counter-clockwise positive)
/// or wheel rim speeds `(left, right)` m/s. A command beyond the speed limits is an error, never
/// clamped; the accelerations ARE limited, because that is the drive's dynamics: each tick the
/// speeds move towards the command by at most `accel · dt`, then stay constant over the tick,
/// and the pose follows the exact circular arc of that constant twist.
///
/// This type knows nothing of obstacles: [`crate::robot::Agent`] clips its motion.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffDrive {
    /// Distance between the wheels, metres.
    pub wheel_base_m: f32,
    /// Speed limit, m/s.
    pub max_linear_speed_m_s: f32,
    /// Yaw rate limit, rad/s.
    pub max_angular_speed_rad_s: f32,
    /// Linear acceleration limit, m/s².
    pub max_linear_accel_m_s2: f32,
    /// Angular acceleration limit, rad/s².
    pub max_angular_accel_rad_s2: f32,
    /// Current pose (world frame).
    pub pose: PlanarPose,
    /// Current forward speed, m/s.
    pub v_m_s: f32,
    /// Current yaw rate, rad/s.
    pub omega_rad_s: f32,
}

impl DiffDrive {
    /// A base at rest at `pose` with the limits of `config` (validate the config first).
    pub fn new(config: &AgentConfig, pose: PlanarPose) -> Self {
        DiffDrive {
            wheel_base_m: config.wheel_base_m,
            max_linear_speed_m_s: config.max_linear_speed_m_s,
            max_angular_speed_rad_s: config.max_angular_speed_rad_s,
            max_linear_accel_m_s2: config.max_linear_accel_m_s2,
            max_angular_accel_rad_s2: config.max_angular_accel_rad_s2,
            pose,
            v_m_s: 0.0,
            omega_rad_s: 0.0,
        }
    }

    /// Twist `(v m/s, ω rad/s)` from wheel rim speeds (m/s): `v = (l + r) / 2`, `ω = (r - l) / b`.
    pub fn twist_from_wheels(&self, left_m_s: f32, right_m_s: f32) -> (f32, f32) {
        (0.5 * (left_m_s + right_m_s), (right_m_s - left_m_s) / self.wheel_base_m)
    }

    /// Wheel rim speeds `(left, right)` m/s for a twist: the inverse of [`Self::twist_from_wheels`].
    pub fn wheels_from_twist(&self, v_m_s: f32, omega_rad_s: f32) -> (f32, f32) {
        let half = 0.5 * omega_rad_s * self.wheel_base_m;
        (v_m_s - half, v_m_s + half)
    }

    /// Check a twist command and a tick length against the limits; the error names the argument.
    pub fn check_command(&self, v_m_s: f32, omega_rad_s: f32, dt_s: f32) -> Result<()> {
        if !v_m_s.is_finite() || v_m_s.abs() > self.max_linear_speed_m_s {
            return Err(SimError::OutOfRange(format!(
                "command `v_m_s` = {v_m_s} exceeds max_linear_speed_m_s = {}",
                self.max_linear_speed_m_s
            )));
        }
        if !omega_rad_s.is_finite() || omega_rad_s.abs() > self.max_angular_speed_rad_s {
            return Err(SimError::OutOfRange(format!(
                "command `omega_rad_s` = {omega_rad_s} exceeds max_angular_speed_rad_s = {}",
                self.max_angular_speed_rad_s
            )));
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(SimError::OutOfRange(format!(
                "`dt_s` must be finite and > 0, got {dt_s}"
            )));
        }
        Ok(())
    }

    /// Exact displacement `(dx, dy, dyaw)` (world frame) of a constant twist over `dt_s` from
    /// heading `yaw_rad`: the arc `x += v/ω (sin(θ+ωdt) - sin θ)`, `y -= v/ω (cos(θ+ωdt) - cos θ)`,
    /// written as its chord `v dt sinc(ωdt/2)` at heading `θ + ωdt/2` (the same quantity by a trig
    /// identity) so it stays exact and stable as `ω → 0`, where it becomes the straight line.
    pub fn arc_delta(yaw_rad: f32, v_m_s: f32, omega_rad_s: f32, dt_s: f32) -> (f32, f32, f32) {
        let dyaw = omega_rad_s * dt_s;
        let half = 0.5 * dyaw;
        let sinc = if half.abs() < 1e-4 {
            1.0 - half * half / 6.0
        } else {
            half.sin() / half
        };
        let chord = v_m_s * dt_s * sinc;
        let (s, c) = (yaw_rad + half).sin_cos();
        (chord * c, chord * s, dyaw)
    }

    /// Advance one tick of `dt_s` towards the command: ramp the speeds (acceleration limits), then
    /// move along the exact arc. Returns the new (obstacle-free) pose, also stored in `self.pose`.
    pub fn step(&mut self, v_m_s: f32, omega_rad_s: f32, dt_s: f32) -> Result<PlanarPose> {
        self.check_command(v_m_s, omega_rad_s, dt_s)?;
        let dv = self.max_linear_accel_m_s2 * dt_s;
        let dw = self.max_angular_accel_rad_s2 * dt_s;
        self.v_m_s += (v_m_s - self.v_m_s).clamp(-dv, dv);
        self.omega_rad_s += (omega_rad_s - self.omega_rad_s).clamp(-dw, dw);
        let (dx, dy, dyaw) = Self::arc_delta(self.pose.yaw_rad, self.v_m_s, self.omega_rad_s, dt_s);
        self.pose = PlanarPose::new(
            self.pose.x_m + dx,
            self.pose.y_m + dy,
            wrap_angle(self.pose.yaw_rad + dyaw),
        );
        Ok(self.pose)
    }

    /// [`Self::step`] with wheel rim speeds (m/s) instead of a twist.
    pub fn step_wheels(&mut self, left_m_s: f32, right_m_s: f32, dt_s: f32) -> Result<PlanarPose> {
        let (v, w) = self.twist_from_wheels(left_m_s, right_m_s);
        self.step(v, w, dt_s)
    }

    /// Stop dead (primitive actions are kinematic: the base is at rest between them).
    pub fn halt(&mut self) {
        self.v_m_s = 0.0;
        self.omega_rad_s = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fast_drive() -> DiffDrive {
        let c = AgentConfig {
            max_linear_accel_m_s2: 1e6,
            max_angular_accel_rad_s2: 1e6,
            ..AgentConfig::r2r_ce()
        };
        DiffDrive::new(&c, PlanarPose::new(1.0, -2.0, 0.3))
    }

    /// Closed-form arc in f64, written independently of `arc_delta`.
    fn closed_form(x: f64, y: f64, th: f64, v: f64, w: f64, t: f64) -> (f64, f64, f64) {
        if w == 0.0 {
            return (x + v * t * th.cos(), y + v * t * th.sin(), th);
        }
        let th1 = th + w * t;
        (
            x + v / w * (th1.sin() - th.sin()),
            y - v / w * (th1.cos() - th.cos()),
            th1,
        )
    }

    #[test]
    fn arc_matches_closed_form_and_fine_euler() {
        for &(v, w) in &[
            (0.5f32, 1.0f32),
            (0.8, -1.7),
            (0.3, 1e-7),
            (0.6, 0.0),
            (-0.4, 0.9),
            (0.0, 2.0),
        ] {
            let mut d = fast_drive();
            let dt = 1.0 / 60.0;
            for _ in 0..120 {
                d.step(v, w, dt).unwrap();
            }
            let t = 120.0 * dt as f64;
            let (cx, cy, cth) = closed_form(1.0, -2.0, 0.3, v as f64, w as f64, t);
            assert!(
                (d.pose.x_m as f64 - cx).abs() < 2e-5,
                "v {v} w {w}: x {} vs {cx}",
                d.pose.x_m
            );
            assert!(
                (d.pose.y_m as f64 - cy).abs() < 2e-5,
                "v {v} w {w}: y {} vs {cy}",
                d.pose.y_m
            );
            let dth = (d.pose.yaw_rad as f64 - cth).rem_euclid(std::f64::consts::TAU);
            assert!(
                dth < 1e-5 || std::f64::consts::TAU - dth < 1e-5,
                "yaw {} vs {cth}",
                d.pose.yaw_rad
            );
            // a fine explicit Euler integration converges to the same point
            let (mut x, mut y, mut th) = (1.0f64, -2.0f64, 0.3f64);
            let n = 200_000;
            let h = t / n as f64;
            for _ in 0..n {
                x += v as f64 * th.cos() * h;
                y += v as f64 * th.sin() * h;
                th += w as f64 * h;
            }
            assert!(
                (x - cx).abs() < 1e-4 && (y - cy).abs() < 1e-4,
                "euler ({x},{y}) vs ({cx},{cy})"
            );
            assert!((d.pose.x_m as f64 - x).abs() < 1e-4 && (d.pose.y_m as f64 - y).abs() < 1e-4);
        }
    }

    #[test]
    fn one_long_tick_is_the_exact_arc() {
        // a quarter circle in one tick: radius v/ω = 1, from heading 0 at the origin to (1, 1)
        let (dx, dy, dyaw) = DiffDrive::arc_delta(0.0, 1.0, 1.0, std::f32::consts::FRAC_PI_2);
        assert!((dx - 1.0).abs() < 1e-6 && (dy - 1.0).abs() < 1e-6, "{dx} {dy}");
        assert!((dyaw - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    }

    #[test]
    fn acceleration_is_limited_and_speed_commands_are_checked() {
        let c = AgentConfig::r2r_ce();
        let mut d = DiffDrive::new(&c, PlanarPose::default());
        let dt = 0.1;
        d.step(1.0, 0.0, dt).unwrap();
        assert!((d.v_m_s - c.max_linear_accel_m_s2 * dt).abs() < 1e-6);
        for _ in 0..20 {
            d.step(1.0, 0.0, dt).unwrap();
        }
        assert_eq!(d.v_m_s, 1.0);
        let e = d.step(1.5, 0.0, dt).unwrap_err().to_string();
        assert!(e.contains("v_m_s"), "{e}");
        let e = d.step(0.0, -9.0, dt).unwrap_err().to_string();
        assert!(e.contains("omega_rad_s"), "{e}");
        let e = d.step(0.0, 0.0, f32::NAN).unwrap_err().to_string();
        assert!(e.contains("dt_s"), "{e}");
    }

    #[test]
    fn wheels_round_trip() {
        let d = fast_drive();
        let (l, r) = d.wheels_from_twist(0.4, 1.5);
        let (v, w) = d.twist_from_wheels(l, r);
        assert!((v - 0.4).abs() < 1e-6 && (w - 1.5).abs() < 1e-5);
        // right wheel faster -> turning left (counter-clockwise)
        assert!(r > l);
    }
}
