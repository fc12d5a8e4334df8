//! [`NavGridConfig`]: resolution and agent shape of a navigation grid.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// How a [`super::NavGrid`] is built: cell size and the agent's upright cylinder.
///
/// All lengths in metres. The agent occupies the vertical extent `[max_climb_m, agent_height_m]`
/// above the floor; parts entirely below `max_climb_m` (thresholds, rugs) or entirely above
/// `agent_height_m` (lintels, hanging lamps) do not block it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavGridConfig {
    /// Side of a square grid cell, metres (default 0.05).
    pub cell_m: f32,
    /// Radius of the agent's cylinder, metres (default 0.1, the `r2r_ce` agent).
    pub agent_radius_m: f32,
    /// Height of the agent's cylinder, metres (default 1.5, the `r2r_ce` agent).
    pub agent_height_m: f32,
    /// Highest step the agent drives over, metres (default 0.2). Also the tolerance on a floor
    /// slab's top face around z = 0.
    pub max_climb_m: f32,
}

impl Default for NavGridConfig {
    fn default() -> Self {
        NavGridConfig {
            cell_m: 0.05,
            agent_radius_m: 0.1,
            agent_height_m: 1.5,
            max_climb_m: 0.2,
        }
    }
}

impl NavGridConfig {
    /// The default grid for an agent of the given radius and height (metres).
    pub fn for_agent(agent_radius_m: f32, agent_height_m: f32) -> Self {
        NavGridConfig {
            agent_radius_m,
            agent_height_m,
            ..Default::default()
        }
    }

    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<()> {
        if !(self.cell_m.is_finite() && self.cell_m > 0.0) {
            return Err(SimError::config(
                "cell_m",
                format!("must be finite and > 0, found {}", self.cell_m),
            ));
        }
        if !(self.agent_radius_m.is_finite() && self.agent_radius_m >= 0.0) {
            return Err(SimError::config(
                "agent_radius_m",
                format!("must be finite and >= 0, found {}", self.agent_radius_m),
            ));
        }
        if !(self.max_climb_m.is_finite() && self.max_climb_m >= 0.0) {
            return Err(SimError::config(
                "max_climb_m",
                format!("must be finite and >= 0, found {}", self.max_climb_m),
            ));
        }
        if !(self.agent_height_m.is_finite() && self.agent_height_m > self.max_climb_m) {
            return Err(SimError::config(
                "agent_height_m",
                format!(
                    "must be finite and > max_climb_m ({}), found {}",
                    self.max_climb_m, self.agent_height_m
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_bad_fields_are_named() {
        NavGridConfig::default().validate().unwrap();
        let cases: [(NavGridConfig, &str); 4] = [
            (
                NavGridConfig {
                    cell_m: 0.0,
                    ..Default::default()
                },
                "cell_m",
            ),
            (
                NavGridConfig {
                    agent_radius_m: f32::NAN,
                    ..Default::default()
                },
                "agent_radius_m",
            ),
            (
                NavGridConfig {
                    max_climb_m: -0.1,
                    ..Default::default()
                },
                "max_climb_m",
            ),
            (
                NavGridConfig {
                    agent_height_m: 0.1,
                    ..Default::default()
                },
                "agent_height_m",
            ),
        ];
        for (cfg, field) in cases {
            let err = cfg.validate().unwrap_err().to_string();
            assert!(err.contains(&format!("`{field}`")), "{err}");
        }
    }

    #[test]
    fn serde_fills_defaults_and_rejects_unknown_fields() {
        let cfg: NavGridConfig = serde_json::from_str(r#"{"agent_radius_m": 0.18}"#).unwrap();
        assert_eq!(
            cfg,
            NavGridConfig {
                agent_radius_m: 0.18,
                ..Default::default()
            }
        );
        assert!(serde_json::from_str::<NavGridConfig>(r#"{"radius": 0.18}"#).is_err());
    }
}
