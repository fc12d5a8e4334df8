//! [`BenchConfig`]: what the planner bench runs on (houses, pairs, sensing, the driving loop).

use serde::{Deserialize, Serialize};

use gvln_scenes::HouseSpec;
use gvln_sim::robot::AgentConfig;
use gvln_sim::sensor::{CameraRig, DepthNoise};

use crate::error::{EnvError, Result};
use crate::executor::ExecutorConfig;
use crate::task::Split;

/// Settings of a planner bench run. Lengths in metres. Defaults in the field docs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BenchConfig {
    /// Houses (50).
    pub houses: usize,
    /// Start/goal pairs per house (10).
    pub pairs: usize,
    /// Seed of the pair sampling, start headings, depth noise and odometry (0).
    pub seed: u64,
    /// The split whose house range is used (val_unseen).
    pub split: Split,
    /// Houses.
    pub house: HouseSpec,
    /// The agent (r2r_ce).
    pub agent: AgentConfig,
    /// Camera rig preset whose depth builds the map (groundingvln).
    pub rig: String,
    /// Depth noise of every rendered frame (none).
    pub depth_noise: DepthNoise,
    /// The executor's mapping and pose settings: `cell_m`, `pixel_stride`, `floor_band_m`,
    /// `max_range_m`, `pose` (gt / noisy_odometry), `odometry_noise`, `inflation_margin_m` (the map
    /// is inflated by the agent radius plus it), `unknown_cost`, `lookahead_m`, `arrival_radius_m`.
    pub executor: ExecutorConfig,
    /// A run succeeds when it arrives (estimated pose within `arrival_radius_m`) with the TRUE
    /// position within this of the goal (0.5).
    pub success_radius_m: f32,
    /// Primitive-step budget of one run (500).
    pub max_steps: usize,
    /// A run ends as stuck after this many colliding steps (20).
    pub max_collisions: u32,
    /// Shortest geodesic of a pair (1.5).
    pub min_geodesic_m: f32,
    /// Longest geodesic of a pair (25).
    pub max_geodesic_m: f32,
}

impl Default for BenchConfig {
    fn default() -> Self {
        BenchConfig {
            houses: 50,
            pairs: 10,
            seed: 0,
            split: Split::ValUnseen,
            house: HouseSpec::default(),
            agent: AgentConfig::r2r_ce(),
            rig: "groundingvln".into(),
            depth_noise: DepthNoise::None,
            executor: ExecutorConfig::default(),
            success_radius_m: 0.5,
            max_steps: 500,
            max_collisions: 20,
            min_geodesic_m: 1.5,
            max_geodesic_m: 25.0,
        }
    }
}

/// Most start/goal pairs per house a bench may ask for (sampling each costs distance fields).
pub const MAX_PAIRS: usize = 100_000;

impl BenchConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| {
            Err(EnvError::Config {
                field: format!("bench.{field}"),
                reason,
            })
        };
        if self.houses == 0 {
            return bad("houses", "must be > 0".into());
        }
        if self.pairs == 0 {
            return bad("pairs", "must be > 0".into());
        }
        let split_houses = crate::task::EpisodeGenConfig::default().houses_in(self.split);
        if self.houses as u64 > split_houses {
            return bad(
                "houses",
                format!("{} exceeds split {}'s {split_houses} houses", self.houses, self.split),
            );
        }
        if self.pairs > MAX_PAIRS {
            return bad("pairs", format!("{} exceeds {MAX_PAIRS} per house", self.pairs));
        }
        if self.max_steps == 0 {
            return bad("max_steps", "must be > 0".into());
        }
        if self.max_collisions == 0 {
            return bad("max_collisions", "must be > 0".into());
        }
        if !(self.success_radius_m.is_finite() && self.success_radius_m > 0.0) {
            return bad(
                "success_radius_m",
                format!("must be finite and > 0, found {}", self.success_radius_m),
            );
        }
        if !(self.min_geodesic_m.is_finite() && self.min_geodesic_m > 0.0 && self.max_geodesic_m > self.min_geodesic_m)
        {
            return bad(
                "min_geodesic_m/max_geodesic_m",
                format!(
                    "need 0 < min < max, found {} and {}",
                    self.min_geodesic_m, self.max_geodesic_m
                ),
            );
        }
        self.house.validate()?;
        self.agent.validate()?;
        self.depth_noise.validate()?;
        self.executor.validate()?;
        CameraRig::preset(&self.rig)?;
        Ok(())
    }

    /// The radius the agent's map is inflated by: the agent radius plus the executor's margin.
    pub fn inflation_m(&self) -> f32 {
        self.agent.radius_m + self.executor.inflation_margin_m
    }
}
