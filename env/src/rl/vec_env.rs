//! [`VecEnv`]: `N` environments stepped in parallel on an owned rayon pool, writing into
//! preallocated structure-of-arrays batch buffers, with gymnasium's NEXT_STEP autoreset.

use std::sync::Arc;

use rayon::prelude::*;

use crate::error::{EnvError, Result};
use crate::rl::{
    BatchEnv, GroundedEnv, GroundedEnvConfig, HouseCache, NavEnv, NavEnvConfig, ObsSlot, ObsSpec, PixelGoalEnv,
    PixelGoalEnvConfig, PointNavEnv, PointNavEnvConfig,
};

/// Per-env scalars of one batch step, gathered in parallel and scattered into the SoA arrays.
#[derive(Clone, Copy, Debug, Default)]
struct SlotOut {
    reward: f32,
    terminated: bool,
    truncated: bool,
    was_reset: bool,
}

/// A batch of environments. Buffers are allocated once and rewritten by every `step`/`reset`:
/// `rgb[N, H, W, 3]` u8, `depth_m[N, H, W]` f32, `tokens[N, T]` i64, `goal[N, G]` f32,
/// `rewards[N]`, `terminated[N]`, `truncated[N]`, `env_ids[N]`, plus per-env info arrays.
///
/// Autoreset is gymnasium's NEXT_STEP: the step after an env's episode ended resets that env,
/// writes its reset observation, reports reward 0 and both flags false, and ignores its action
/// (`was_reset()[i]` is then true). Results do not depend on `num_threads`: every env is stepped
/// by exactly one task and owns all its state and randomness; the only thing the envs share is a
/// [`HouseCache`] of read-only built houses, which decides how often a house is built, never what
/// an env observes.
pub struct VecEnv<E: BatchEnv> {
    envs: Vec<E>,
    pool: rayon::ThreadPool,
    spec: ObsSpec,
    rgb: Vec<u8>,
    depth_m: Vec<f32>,
    tokens: Vec<i64>,
    goal: Vec<f32>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    needs_reset: Vec<bool>,
    was_reset: Vec<bool>,
    env_ids: Vec<i64>,
    geodesic_m: Vec<f32>,
    collisions: Vec<u32>,
    success: Vec<bool>,
    spl: Vec<f32>,
    slot_out: Vec<SlotOut>,
    started: bool,
}

/// Buffer length of a part of `len` elements per env: zero-sized parts keep one padding element
/// per env so rayon chunking (which needs a chunk size > 0) works for every part alike.
fn padded(len: usize) -> usize {
    len.max(1)
}

/// One house cache for a whole batch: `house_cache_size` houses per env, so a batch holds as
/// many houses as its envs did with private caches, but a house built by one env serves all.
fn shared_cache(house_cache_size: usize, num_envs: usize) -> Arc<HouseCache> {
    Arc::new(HouseCache::new(house_cache_size.saturating_mul(num_envs.max(1))))
}

impl VecEnv<NavEnv> {
    /// `num_envs` VLN environments with ids `env_id_offset..env_id_offset + num_envs`, sharing one
    /// vocabulary, on a pool of `num_threads` threads (0 = all cores).
    pub fn nav(cfg: &NavEnvConfig, num_envs: usize, num_threads: usize, env_id_offset: u64) -> Result<Self> {
        let vocab = crate::rl::nav_env::vocabulary_for(cfg)?;
        let cache = shared_cache(cfg.house_cache_size, num_envs);
        let envs = (0..num_envs as u64)
            .map(|i| NavEnv::with_shared(cfg.clone(), env_id_offset + i, vocab.clone(), cache.clone()))
            .collect::<Result<Vec<_>>>()?;
        VecEnv::new(envs, num_threads)
    }
}

impl VecEnv<PointNavEnv> {
    /// `num_envs` point-goal environments with ids `env_id_offset..`, on `num_threads` threads.
    pub fn point_nav(cfg: &PointNavEnvConfig, num_envs: usize, num_threads: usize, env_id_offset: u64) -> Result<Self> {
        let cache = shared_cache(cfg.nav.house_cache_size, num_envs);
        let envs = (0..num_envs as u64)
            .map(|i| PointNavEnv::with_shared(cfg.clone(), env_id_offset + i, cache.clone()))
            .collect::<Result<Vec<_>>>()?;
        VecEnv::new(envs, num_threads)
    }
}

impl VecEnv<PixelGoalEnv> {
    /// `num_envs` high-level pixel-goal environments with ids `env_id_offset..`.
    pub fn pixel_goal(
        cfg: &PixelGoalEnvConfig,
        num_envs: usize,
        num_threads: usize,
        env_id_offset: u64,
    ) -> Result<Self> {
        let cache = shared_cache(cfg.nav.house_cache_size, num_envs);
        let envs = (0..num_envs as u64)
            .map(|i| PixelGoalEnv::with_shared(cfg.clone(), env_id_offset + i, cache.clone()))
            .collect::<Result<Vec<_>>>()?;
        VecEnv::new(envs, num_threads)
    }
}

impl VecEnv<GroundedEnv> {
    /// `num_envs` text-action grounded environments with ids `env_id_offset..`.
    pub fn grounded(cfg: &GroundedEnvConfig, num_envs: usize, num_threads: usize, env_id_offset: u64) -> Result<Self> {
        let cache = shared_cache(cfg.nav.house_cache_size, num_envs);
        let envs = (0..num_envs as u64)
            .map(|i| GroundedEnv::with_shared(cfg.clone(), env_id_offset + i, cache.clone()))
            .collect::<Result<Vec<_>>>()?;
        VecEnv::new(envs, num_threads)
    }
}

impl<E: BatchEnv> VecEnv<E> {
    /// A batch over `envs` (at least one, all with the same observation spec) on a pool of
    /// `num_threads` threads (0 = all cores).
    pub fn new(envs: Vec<E>, num_threads: usize) -> Result<Self> {
        let Some(first) = envs.first() else {
            return Err(EnvError::Config {
                field: "num_envs".into(),
                reason: "must be >= 1".into(),
            });
        };
        let spec = first.batch_obs_spec();
        if let Some(i) = envs.iter().position(|e| e.batch_obs_spec() != spec) {
            return Err(EnvError::Config {
                field: "envs".into(),
                reason: format!("env {i} has a different observation spec than env 0"),
            });
        }
        let pool = crate::thread_pool(num_threads)?;
        let n = envs.len();
        let env_ids = envs.iter().map(|e| e.status().env_id as i64).collect();
        Ok(VecEnv {
            pool,
            rgb: vec![0; n * padded(spec.rgb_len())],
            depth_m: vec![0.0; n * padded(spec.depth_len())],
            tokens: vec![0; n * padded(spec.tokens)],
            goal: vec![0.0; n * padded(spec.goal)],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            needs_reset: vec![false; n],
            was_reset: vec![false; n],
            env_ids,
            geodesic_m: vec![f32::NAN; n],
            collisions: vec![0; n],
            success: vec![false; n],
            spl: vec![f32::NAN; n],
            slot_out: vec![SlotOut::default(); n],
            started: false,
            spec,
            envs,
        })
    }

    /// Number of environments `N`.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// The observation spec of one env.
    pub fn obs_spec(&self) -> ObsSpec {
        self.spec
    }

    /// The environments.
    pub fn envs(&self) -> &[E] {
        &self.envs
    }

    /// The environments, mutably (e.g. to build a [`GroundedEnv`]'s anchor); stepping them
    /// directly bypasses the batch buffers.
    pub fn envs_mut(&mut self) -> &mut [E] {
        &mut self.envs
    }

    /// Replace the thread pool by a new one of `num_threads` threads (0 = all cores) without
    /// touching the old one, which is leaked: for a process forked while the batch existed, whose
    /// copy of the old pool has no worker threads (and whose locks may be held by threads that did
    /// not survive the fork). Call it only in such a child.
    pub fn rebuild_pool_after_fork(&mut self, num_threads: usize) -> Result<()> {
        let pool = crate::thread_pool(num_threads)?;
        std::mem::forget(std::mem::replace(&mut self.pool, pool));
        Ok(())
    }

    /// Run `f` on this batch's thread pool.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }

    /// Reset the envs where `mask` is true (`None`: all); `seeds[i]` reseeds env `i` (`None`:
    /// continue each env's episode sequence). Errors on a mask or seed list of the wrong length.
    pub fn reset(&mut self, mask: Option<&[bool]>, seeds: Option<&[u64]>) -> Result<()> {
        let n = self.envs.len();
        if let Some(m) = mask {
            if m.len() != n {
                return Err(EnvError::Invalid(format!(
                    "reset_mask has {} elements, expected num_envs = {n}",
                    m.len()
                )));
            }
        }
        if let Some(s) = seeds {
            if s.len() != n {
                return Err(EnvError::Invalid(format!(
                    "seed list has {} elements, expected num_envs = {n}",
                    s.len()
                )));
            }
        }
        if !self.started && mask.is_some_and(|m| m.iter().any(|&b| !b)) {
            return Err(EnvError::Invalid(
                "the first reset must reset every env (reset_mask all true)".into(),
            ));
        }
        let spec = self.spec;
        let envs = &mut self.envs;
        let slots = &mut self.slot_out;
        let (rgb, depth, tokens, goal) = (&mut self.rgb, &mut self.depth_m, &mut self.tokens, &mut self.goal);
        let one = |i: usize,
                   env: &mut E,
                   rgb: &mut [u8],
                   depth: &mut [f32],
                   tokens: &mut [i64],
                   goal: &mut [f32],
                   out: &mut SlotOut|
         -> Result<()> {
            *out = SlotOut::default();
            if mask.is_some_and(|m| !m[i]) {
                return Ok(());
            }
            let slot = ObsSlot {
                rgb: &mut rgb[..spec.rgb_len()],
                depth_m: &mut depth[..spec.depth_len()],
                tokens: &mut tokens[..spec.tokens],
                goal: &mut goal[..spec.goal],
            };
            env.batch_reset(seeds.map(|s| s[i]), slot)?;
            out.was_reset = true;
            Ok(())
        };
        if n == 1 && self.pool.current_num_threads() == 1 {
            // One env, one thread: no thread hop (the result is the same on any thread). With
            // more threads the env's own work (a rig's panels) spreads over the pool.
            one(0, &mut envs[0], rgb, depth, tokens, goal, &mut slots[0])?;
        } else {
            self.pool.install(|| {
                envs.par_iter_mut()
                    .zip(rgb.par_chunks_mut(padded(spec.rgb_len())))
                    .zip(depth.par_chunks_mut(padded(spec.depth_len())))
                    .zip(tokens.par_chunks_mut(padded(spec.tokens)))
                    .zip(goal.par_chunks_mut(padded(spec.goal)))
                    .zip(slots.par_iter_mut())
                    .enumerate()
                    .try_for_each(|(i, (((((env, rgb), depth), tokens), goal), out))| {
                        one(i, env, rgb, depth, tokens, goal, out)
                    })
            })?;
        }
        self.started = true;
        self.scatter(true);
        Ok(())
    }

    /// Step every env with `actions[i]` (primitive envs: 0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT;
    /// ignored for an env being autoreset). Every action is checked ([`BatchEnv::check_action`])
    /// before any env moves.
    pub fn step(&mut self, actions: &[E::Action]) -> Result<()> {
        let n = self.envs.len();
        if actions.len() != n {
            return Err(EnvError::Invalid(format!(
                "actions has {} elements, expected num_envs = {n}",
                actions.len()
            )));
        }
        for (i, a) in actions.iter().enumerate() {
            E::check_action(i, a)?;
        }
        if !self.started {
            return Err(EnvError::Invalid("step before reset: call reset first".into()));
        }
        let spec = self.spec;
        let envs = &mut self.envs;
        let slots = &mut self.slot_out;
        let needs_reset = &self.needs_reset;
        let (rgb, depth, tokens, goal) = (&mut self.rgb, &mut self.depth_m, &mut self.tokens, &mut self.goal);
        let one = |i: usize,
                   env: &mut E,
                   rgb: &mut [u8],
                   depth: &mut [f32],
                   tokens: &mut [i64],
                   goal: &mut [f32],
                   out: &mut SlotOut|
         -> Result<()> {
            let slot = ObsSlot {
                rgb: &mut rgb[..spec.rgb_len()],
                depth_m: &mut depth[..spec.depth_len()],
                tokens: &mut tokens[..spec.tokens],
                goal: &mut goal[..spec.goal],
            };
            *out = SlotOut::default();
            if needs_reset[i] {
                env.batch_reset(None, slot)?;
                out.was_reset = true;
            } else {
                let r = env.batch_step(&actions[i], slot)?;
                out.reward = r.reward;
                out.terminated = r.terminated;
                out.truncated = r.truncated;
            }
            Ok(())
        };
        if n == 1 && self.pool.current_num_threads() == 1 {
            // One env, one thread: no thread hop (the result is the same on any thread). With
            // more threads the env's own work (a rig's panels) spreads over the pool.
            one(0, &mut envs[0], rgb, depth, tokens, goal, &mut slots[0])?;
        } else {
            self.pool.install(|| {
                envs.par_iter_mut()
                    .zip(rgb.par_chunks_mut(padded(spec.rgb_len())))
                    .zip(depth.par_chunks_mut(padded(spec.depth_len())))
                    .zip(tokens.par_chunks_mut(padded(spec.tokens)))
                    .zip(goal.par_chunks_mut(padded(spec.goal)))
                    .zip(slots.par_iter_mut())
                    .enumerate()
                    .try_for_each(|(i, (((((env, rgb), depth), tokens), goal), out))| {
                        one(i, env, rgb, depth, tokens, goal, out)
                    })
            })?;
        }
        self.scatter(false);
        Ok(())
    }

    fn scatter(&mut self, is_reset: bool) {
        for (i, o) in self.slot_out.iter().enumerate() {
            if is_reset && !o.was_reset {
                continue; // masked out: keep its previous state
            }
            let st = self.envs[i].status();
            self.rewards[i] = o.reward;
            self.terminated[i] = o.terminated;
            self.truncated[i] = o.truncated;
            self.needs_reset[i] = o.terminated || o.truncated;
            self.was_reset[i] = o.was_reset;
            self.geodesic_m[i] = st.geodesic_m;
            self.collisions[i] = st.collisions;
            self.success[i] = st.success;
            self.spl[i] = st.spl;
        }
        if is_reset {
            for (i, o) in self.slot_out.iter().enumerate() {
                if !o.was_reset {
                    self.was_reset[i] = false;
                }
            }
        }
    }

    /// `[N, H, W, 3]` RGB (empty `[N, 0]`-like padding when the spec has no RGB: use
    /// [`VecEnv::obs_spec`]).
    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }
    /// `[N, H, W]` depth, metres.
    pub fn depth_m(&self) -> &[f32] {
        &self.depth_m
    }
    /// `[N, T]` instruction token ids.
    pub fn tokens(&self) -> &[i64] {
        &self.tokens
    }
    /// `[N, G]` goal vectors.
    pub fn goal(&self) -> &[f32] {
        &self.goal
    }
    /// `[N]` rewards of the last step.
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }
    /// `[N]` STOP flags of the last step.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }
    /// `[N]` step-limit flags of the last step.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }
    /// `[N]` whether the env was reset by the last call (autoreset or `reset`).
    pub fn was_reset(&self) -> &[bool] {
        &self.was_reset
    }
    /// `[N]` env ids.
    pub fn env_ids(&self) -> &[i64] {
        &self.env_ids
    }
    /// `[N]` geodesic distance to the goal, metres.
    pub fn geodesic_m(&self) -> &[f32] {
        &self.geodesic_m
    }
    /// `[N]` collisions in the current episode.
    pub fn collisions(&self) -> &[u32] {
        &self.collisions
    }
    /// `[N]` success of the episode that just ended (false while running).
    pub fn success(&self) -> &[bool] {
        &self.success
    }
    /// `[N]` SPL of the episode that just ended (NaN while running).
    pub fn spl(&self) -> &[f32] {
        &self.spl
    }
    /// Whether any env's episode ended in the last call (a STOP or the step limit).
    pub fn any_done(&self) -> bool {
        self.terminated.iter().zip(&self.truncated).any(|(a, b)| *a || *b)
    }

    /// Whether any env was reset by the last call.
    pub fn any_reset(&self) -> bool {
        self.was_reset.iter().any(|&r| r)
    }

    /// `[N]` whether the next step autoresets the env.
    pub fn needs_reset(&self) -> &[bool] {
        &self.needs_reset
    }
}
