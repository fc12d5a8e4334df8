//! [`AgentConfig`]: the agent's body, its VLN-CE primitive actions and its drive limits.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// The agent: an upright cylinder standing on the floor (z = 0), driven by a differential drive or
/// by VLN-CE primitive actions. SI units throughout (DESIGN §2).
///
/// Only obstacles overlapping the vertical band `[max_climb_m, height_m]` block the agent: lower
/// things (rugs, thresholds) are stepped over, things entirely above `height_m` (lintels) are
/// passed under.
///
/// Plain data: [`AgentConfig::validate`] checks it and never rewrites it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentConfig {
    /// Cylinder radius, metres.
    pub radius_m: f32,
    /// Cylinder height above the floor, metres.
    pub height_m: f32,
    /// Obstacles whose top is at or below this height are stepped over, metres.
    pub max_climb_m: f32,
    /// Distance of one `MoveForward` primitive action, metres.
    pub forward_step_m: f32,
    /// Rotation of one `TurnLeft` / `TurnRight` primitive action, radians.
    pub turn_angle_rad: f32,
    /// Whether a blocked motion slides along the obstacle (VLN-CE R2R) or stops at contact (RxR).
    pub allow_sliding: bool,
    /// Distance between the two drive wheels, metres.
    pub wheel_base_m: f32,
    /// Largest forward/backward speed a velocity command may ask for, m/s.
    pub max_linear_speed_m_s: f32,
    /// Largest yaw rate a velocity command may ask for, rad/s.
    pub max_angular_speed_rad_s: f32,
    /// The drive's linear acceleration limit (the speed ramps towards the command), m/s².
    pub max_linear_accel_m_s2: f32,
    /// The drive's angular acceleration limit, rad/s².
    pub max_angular_accel_rad_s2: f32,
    /// Physics tick of velocity control, seconds; longer commands are split into equal ticks.
    pub physics_dt_s: f32,
    /// Gap kept between the agent and an obstacle after a clipped motion, metres.
    pub skin_m: f32,
    /// Longest kinematic sub-step of a `MoveForward` action, metres (sliding follows walls per
    /// sub-step; tunnelling is prevented by the continuous shape cast regardless).
    pub max_substep_m: f32,
    /// Collide-and-slide iterations per sub-step (each is one shape cast).
    pub slide_iterations: u32,
}

/// Names accepted by [`AgentConfig::preset`].
pub const AGENT_PRESETS: [&str; 2] = ["r2r_ce", "rxr_ce"];

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig::r2r_ce()
    }
}

impl AgentConfig {
    /// The VLN-CE R2R agent (DESIGN §3): radius 0.1 m, height 1.5 m, FORWARD 0.25 m, turns of 15°,
    /// sliding on. The wheel base is the body diameter.
    pub fn r2r_ce() -> Self {
        AgentConfig {
            radius_m: 0.1,
            height_m: 1.5,
            max_climb_m: 0.2,
            forward_step_m: 0.25,
            turn_angle_rad: 15f32.to_radians(),
            allow_sliding: true,
            wheel_base_m: 0.2,
            max_linear_speed_m_s: 1.0,
            max_angular_speed_rad_s: 2.0,
            max_linear_accel_m_s2: 2.0,
            max_angular_accel_rad_s2: 6.0,
            physics_dt_s: 1.0 / 60.0,
            skin_m: 0.002,
            max_substep_m: 0.05,
            slide_iterations: 4,
        }
    }

    /// The VLN-CE RxR agent (DESIGN §3): radius 0.18 m, height 0.88 m, FORWARD 0.25 m, turns of
    /// 30°, no sliding.
    pub fn rxr_ce() -> Self {
        AgentConfig {
            radius_m: 0.18,
            height_m: 0.88,
            turn_angle_rad: 30f32.to_radians(),
            allow_sliding: false,
            wheel_base_m: 0.36,
            ..AgentConfig::r2r_ce()
        }
    }

    /// A preset by name (one of [`AGENT_PRESETS`]).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "r2r_ce" => Ok(AgentConfig::r2r_ce()),
            "rxr_ce" => Ok(AgentConfig::rxr_ce()),
            _ => Err(SimError::config(
                "agent.preset",
                format!("`{name}` is not a preset; valid names: {}", AGENT_PRESETS.join(", ")),
            )),
        }
    }

    /// Check every field; the error names the first offending one (`agent.radius_m`).
    pub fn validate(&self) -> Result<()> {
        fn positive(field: &str, v: f32) -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::config(
                    format!("agent.{field}"),
                    format!("must be finite and > 0, got {v}"),
                ))
            }
        }
        positive("radius_m", self.radius_m)?;
        positive("height_m", self.height_m)?;
        if !(self.max_climb_m.is_finite() && self.max_climb_m >= 0.0 && self.max_climb_m < self.height_m) {
            return Err(SimError::config(
                "agent.max_climb_m",
                format!(
                    "must be finite, >= 0 and < height_m ({}), got {}",
                    self.height_m, self.max_climb_m
                ),
            ));
        }
        positive("forward_step_m", self.forward_step_m)?;
        positive("turn_angle_rad", self.turn_angle_rad)?;
        if self.turn_angle_rad > std::f32::consts::PI {
            return Err(SimError::config(
                "agent.turn_angle_rad",
                format!("must be <= π, got {}", self.turn_angle_rad),
            ));
        }
        positive("wheel_base_m", self.wheel_base_m)?;
        positive("max_linear_speed_m_s", self.max_linear_speed_m_s)?;
        positive("max_angular_speed_rad_s", self.max_angular_speed_rad_s)?;
        positive("max_linear_accel_m_s2", self.max_linear_accel_m_s2)?;
        positive("max_angular_accel_rad_s2", self.max_angular_accel_rad_s2)?;
        positive("physics_dt_s", self.physics_dt_s)?;
        if self.physics_dt_s > 1.0 {
            return Err(SimError::config(
                "agent.physics_dt_s",
                format!("must be <= 1 s, got {}", self.physics_dt_s),
            ));
        }
        positive("skin_m", self.skin_m)?;
        if self.skin_m > 0.1 * self.radius_m {
            return Err(SimError::config(
                "agent.skin_m",
                format!(
                    "must be <= radius_m / 10 ({}), got {}",
                    0.1 * self.radius_m,
                    self.skin_m
                ),
            ));
        }
        positive("max_substep_m", self.max_substep_m)?;
        if !(1..=32).contains(&self.slide_iterations) {
            return Err(SimError::config(
                "agent.slide_iterations",
                format!("must be in 1..=32, got {}", self.slide_iterations),
            ));
        }
        Ok(())
    }

    /// The navigation-grid settings for this agent: its radius, height and max climb, default cells.
    pub fn nav_grid_config(&self) -> crate::nav::NavGridConfig {
        crate::nav::NavGridConfig {
            max_climb_m: self.max_climb_m,
            ..crate::nav::NavGridConfig::for_agent(self.radius_m, self.height_m)
        }
    }

    /// Bottom of the blocking band (the agent's collision cylinder), metres above the floor.
    ///
    /// Shrunk by 1 mm at each end so an object whose top is exactly `max_climb_m` (or whose bottom
    /// is exactly `height_m`) counts as stepped over (passed under), not as touching.
    pub fn collision_band_m(&self) -> (f32, f32) {
        (self.max_climb_m + BAND_EPS_M, self.height_m - BAND_EPS_M)
    }
}

/// See [`AgentConfig::collision_band_m`].
const BAND_EPS_M: f32 = 1e-3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_match_design() {
        let r2r = AgentConfig::preset("r2r_ce").unwrap();
        r2r.validate().unwrap();
        assert_eq!(r2r, AgentConfig::default());
        assert_eq!((r2r.radius_m, r2r.height_m, r2r.forward_step_m), (0.1, 1.5, 0.25));
        assert!((r2r.turn_angle_rad - std::f32::consts::PI / 12.0).abs() < 1e-6 && r2r.allow_sliding);
        let rxr = AgentConfig::preset("rxr_ce").unwrap();
        rxr.validate().unwrap();
        assert_eq!((rxr.radius_m, rxr.height_m, rxr.forward_step_m), (0.18, 0.88, 0.25));
        assert!((rxr.turn_angle_rad - std::f32::consts::PI / 6.0).abs() < 1e-6 && !rxr.allow_sliding);
    }

    #[test]
    fn unknown_preset_lists_valid_names() {
        let e = AgentConfig::preset("habitat").unwrap_err().to_string();
        assert!(
            e.contains("habitat") && e.contains("r2r_ce") && e.contains("rxr_ce"),
            "{e}"
        );
    }

    #[test]
    fn invalid_fields_are_named_and_input_is_untouched() {
        type Edit = fn(&mut AgentConfig);
        let cases: [(&str, Edit); 16] = [
            ("radius_m", |c| c.radius_m = 0.0),
            ("height_m", |c| c.height_m = f32::NAN),
            ("max_climb_m", |c| c.max_climb_m = 2.0),
            ("max_climb_m", |c| c.max_climb_m = -0.1),
            ("forward_step_m", |c| c.forward_step_m = -0.25),
            ("turn_angle_rad", |c| c.turn_angle_rad = 4.0),
            ("wheel_base_m", |c| c.wheel_base_m = 0.0),
            ("max_linear_speed_m_s", |c| c.max_linear_speed_m_s = f32::INFINITY),
            ("max_angular_speed_rad_s", |c| c.max_angular_speed_rad_s = -1.0),
            ("max_linear_accel_m_s2", |c| c.max_linear_accel_m_s2 = 0.0),
            ("max_angular_accel_rad_s2", |c| c.max_angular_accel_rad_s2 = f32::NAN),
            ("physics_dt_s", |c| c.physics_dt_s = 0.0),
            ("physics_dt_s", |c| c.physics_dt_s = 2.0),
            ("skin_m", |c| c.skin_m = 0.05),
            ("max_substep_m", |c| c.max_substep_m = 0.0),
            ("slide_iterations", |c| c.slide_iterations = 0),
        ];
        for (field, edit) in cases {
            let mut c = AgentConfig::r2r_ce();
            edit(&mut c);
            let before = c.clone();
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains(&format!("agent.{field}")), "{field}: {e}");
            assert_eq!(format!("{before:?}"), format!("{c:?}"), "validate must not rewrite");
        }
    }

    #[test]
    fn serde_round_trip_and_partial_files() {
        let c = AgentConfig::rxr_ce();
        let back: AgentConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
        let partial: AgentConfig = serde_json::from_str(r#"{"radius_m": 0.3}"#).unwrap();
        assert_eq!(partial.radius_m, 0.3);
        assert_eq!(partial.height_m, AgentConfig::default().height_m);
        assert!(serde_json::from_str::<AgentConfig>(r#"{"radius": 0.3}"#).is_err());
    }
}
