//! [`PointNavEnv`]: the same world and reward as [`NavEnv`], observing a goal vector and a small
//! depth image instead of RGB and the instruction.

use std::sync::Arc;

use crate::error::Result;
use crate::rl::nav_env::ObsKind;
use crate::rl::{HouseCache, NavEnv, ObsSlot, ObsSpec, PointNavEnvConfig, RlEnv, StepResult};

/// Point-goal navigation: the observation is the goal vector `[distance_m, heading_rad]` (euclidean
/// distance from the agent base to the goal, and its bearing relative to the agent's heading,
/// counter-clockwise positive, in `(-π, π]`) plus the depth image of one forward camera
/// ([`PointNavEnvConfig`], default 128x128). Episodes, actions and rewards are [`NavEnv`]'s.
pub struct PointNavEnv {
    cfg: PointNavEnvConfig,
    inner: NavEnv,
}

impl PointNavEnv {
    /// A point-goal environment with id `env_id`.
    pub fn new(cfg: PointNavEnvConfig, env_id: u64) -> Result<Self> {
        let cache = Arc::new(HouseCache::new(cfg.nav.house_cache_size));
        Self::with_shared(cfg, env_id, cache)
    }

    /// Like [`PointNavEnv::new`], taking houses from `cache` (shared only by envs of one config).
    pub(crate) fn with_shared(cfg: PointNavEnvConfig, env_id: u64, cache: Arc<HouseCache>) -> Result<Self> {
        let resolved = cfg.resolve()?;
        let inner = NavEnv::build(cfg.nav.clone(), resolved, ObsKind::PointGoal, env_id, None, cache)?;
        Ok(PointNavEnv { cfg, inner })
    }

    /// The configuration as given.
    pub fn config(&self) -> &PointNavEnvConfig {
        &self.cfg
    }

    /// Start the next episode; see [`NavEnv::reset`].
    pub fn reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()> {
        self.inner.reset(seed, out)
    }

    /// One primitive action; see [`NavEnv::step`].
    pub fn step(&mut self, action: u8, out: ObsSlot<'_>) -> Result<StepResult> {
        self.inner.step(action, out)
    }
}

impl RlEnv for PointNavEnv {
    fn obs_spec(&self) -> ObsSpec {
        self.inner.obs_spec()
    }
    fn reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()> {
        self.inner.reset(seed, out)
    }
    fn step(&mut self, action: u8, out: ObsSlot<'_>) -> Result<StepResult> {
        self.inner.step(action, out)
    }
    fn nav(&self) -> &NavEnv {
        &self.inner
    }
}
