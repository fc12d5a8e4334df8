//! [`NavEnv`]: the VLN-CE task as a reinforcement-learning environment (primitive actions,
//! stitched RGB-D + instruction tokens, shaped reward), writing observations into caller buffers.

use std::cell::RefCell;
use std::sync::{Arc, Mutex};

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use gvln_sim::nav::GoalField;
use gvln_sim::render::{RenderScratch, RgbdTarget};
use gvln_sim::robot::{Agent, PlanarPose, PrimitiveAction};

use crate::episode::{Episode, GroundTruth, Vocabulary};
use crate::error::{EnvError, Result};
use crate::metrics::{episode_metrics, EpisodeMetrics, EpisodeTrace};
use crate::rl::{CachedHouse, HouseCache, NavEnvConfig, ObsSlot, ObsSpec, ResolvedNavConfig, RlEnv, StepResult};
use crate::task::{mix, EpisodeGenerator, Split};

/// What the observation holds besides depth.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ObsKind {
    /// RGB + depth + instruction tokens.
    Vln,
    /// Depth + goal vector.
    PointGoal,
}

/// The episode in progress.
struct Running {
    house: Arc<CachedHouse>,
    episode_index_in_house: usize,
    field: Arc<GoalField>,
    /// The planar grid's component of the goal (off-grid points snap to it); `None` for a
    /// layered field, which snaps within its layers.
    goal_component: Option<u32>,
    goal_xy: [f32; 2],
    positions: Vec<[f32; 3]>,
    steps: usize,
    collisions: u32,
    prev_geodesic_m: f32,
    done: bool,
    metrics: Option<EpisodeMetrics>,
    noise_rng: Pcg64Mcg,
}

/// The VLN-CE task as an RL environment (gymnasium semantics: `terminated` = STOP, `truncated` =
/// step limit), rewards as in [`crate::rl::RewardConfig`].
///
/// Episodes are drawn deterministically: the `k`-th episode after a reset with seed `s` comes from
/// `Pcg64Mcg(mix(s, env_id, k))` choosing a house of the split (among `houses`) and one of its
/// `episodes_per_house` generated episodes (which themselves depend only on the config `seed`).
/// Observations are written into caller slices: no allocation per step once the house is built.
///
/// ```no_run
/// use gvln_env::rl::{NavEnv, NavEnvConfig, ObsSlot, RlEnv};
/// let mut env = NavEnv::new(NavEnvConfig { houses: Some(4), ..Default::default() }, 0)?;
/// let spec = env.obs_spec();
/// let (mut rgb, mut depth) = (vec![0u8; spec.rgb_len()], vec![0f32; spec.depth_len()]);
/// let mut tokens = vec![0i64; spec.tokens];
/// fn slot<'a>(rgb: &'a mut [u8], depth_m: &'a mut [f32], tokens: &'a mut [i64]) -> ObsSlot<'a> {
///     ObsSlot { rgb, depth_m, tokens, goal: &mut [] }
/// }
/// env.reset(Some(7), slot(&mut rgb, &mut depth, &mut tokens))?;
/// let r = env.step(1, slot(&mut rgb, &mut depth, &mut tokens))?; // FORWARD
/// assert!(!r.terminated);
/// # Ok::<(), gvln_env::EnvError>(())
/// ```
pub struct NavEnv {
    cfg: NavEnvConfig,
    resolved: ResolvedNavConfig,
    kind: ObsKind,
    env_id: u64,
    gen: EpisodeGenerator,
    vocab: Option<Arc<Vocabulary>>,
    cache: Arc<HouseCache>,
    agent: Agent,
    seed: u64,
    next_episode: u64,
    running: Option<Running>,
    tokens: Vec<i64>,
}

thread_local! {
    /// One render scratch per worker thread, shared by every env and panel the thread renders
    /// (each render clears what it reads, so sharing cannot leak state between them).
    static RENDER_SCRATCH: RefCell<RenderScratch> = RefCell::new(RenderScratch::default());
}

/// Vocabularies built so far, keyed by what determines them (building one generates episodes).
static VOCABULARIES: Mutex<Vec<(String, Arc<Vocabulary>)>> = Mutex::new(Vec::new());

/// The vocabulary of `cfg`: every word of the instructions of the first `vocab_houses` training
/// houses, built once per process.
pub fn vocabulary_for(cfg: &NavEnvConfig) -> Result<Arc<Vocabulary>> {
    let r = cfg.resolve()?;
    // two-storey houses add the stair phrases
    let key = format!(
        "{:?}|{}|{}|{}|{}",
        r.style, cfg.vocab_houses, cfg.episodes_per_house, cfg.storeys, cfg.cross_floor_fraction
    );
    let mut cache = VOCABULARIES.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, v)) = cache.iter().find(|(k, _)| *k == key) {
        return Ok(v.clone());
    }
    let gen = EpisodeGenerator::new(r.gen.clone())?;
    let count = cfg.vocab_houses * cfg.episodes_per_house;
    let set = gen.generate(Split::Train, count, r.style, 0)?;
    let vocab = Arc::new(set.vocabulary()?);
    cache.push((key, vocab.clone()));
    Ok(vocab)
}

impl NavEnv {
    /// A VLN environment with id `env_id` (mixed into episode draws). Builds (once per process)
    /// the vocabulary.
    pub fn new(cfg: NavEnvConfig, env_id: u64) -> Result<Self> {
        let resolved = cfg.resolve()?;
        let vocab = vocabulary_for(&cfg)?;
        let cache = Arc::new(HouseCache::new(cfg.house_cache_size));
        Self::build(cfg, resolved, ObsKind::Vln, env_id, Some(vocab), cache)
    }

    /// Like [`NavEnv::new`] with an existing vocabulary (shared by the envs of a batch).
    pub fn with_vocabulary(cfg: NavEnvConfig, env_id: u64, vocab: Arc<Vocabulary>) -> Result<Self> {
        let cache = Arc::new(HouseCache::new(cfg.house_cache_size));
        Self::with_shared(cfg, env_id, vocab, cache)
    }

    /// Like [`NavEnv::with_vocabulary`], taking houses from `cache`, which must only ever be
    /// shared by envs of the same config (the envs of one [`crate::rl::VecEnv`]).
    pub(crate) fn with_shared(
        cfg: NavEnvConfig,
        env_id: u64,
        vocab: Arc<Vocabulary>,
        cache: Arc<HouseCache>,
    ) -> Result<Self> {
        let resolved = cfg.resolve()?;
        Self::build(cfg, resolved, ObsKind::Vln, env_id, Some(vocab), cache)
    }

    pub(crate) fn build(
        cfg: NavEnvConfig,
        resolved: ResolvedNavConfig,
        kind: ObsKind,
        env_id: u64,
        vocab: Option<Arc<Vocabulary>>,
        cache: Arc<HouseCache>,
    ) -> Result<Self> {
        let agent = Agent::new(resolved.agent.clone())?;
        let gen = EpisodeGenerator::new(resolved.gen.clone())?;
        let tokens = vec![
            0;
            if kind == ObsKind::Vln {
                resolved.max_instruction_tokens
            } else {
                0
            }
        ];
        Ok(NavEnv {
            cache,
            agent,
            seed: cfg.seed,
            cfg,
            resolved,
            kind,
            env_id,
            gen,
            vocab,
            next_episode: 0,
            running: None,
            tokens,
        })
    }

    /// The configuration as given.
    pub fn config(&self) -> &NavEnvConfig {
        &self.cfg
    }

    /// The derived configuration (presets).
    pub fn resolved(&self) -> &ResolvedNavConfig {
        &self.resolved
    }

    /// This env's id.
    pub fn env_id(&self) -> u64 {
        self.env_id
    }

    /// The vocabulary of the instruction tokens (`None` for PointNav).
    pub fn vocabulary(&self) -> Option<&Vocabulary> {
        self.vocab.as_deref()
    }

    /// The current episode (`None` before the first reset).
    pub fn episode(&self) -> Option<&Episode> {
        let r = self.running.as_ref()?;
        Some(&r.house.episodes[r.episode_index_in_house].0)
    }

    /// The ground truth (dense locations, oracle actions) of the current episode.
    pub fn ground_truth(&self) -> Option<&GroundTruth> {
        let r = self.running.as_ref()?;
        Some(&r.house.episodes[r.episode_index_in_house].1)
    }

    /// The cache this env takes its houses from (shared by the envs of a [`crate::rl::VecEnv`]).
    pub fn house_cache(&self) -> &Arc<HouseCache> {
        &self.cache
    }

    /// Episodes started since the last seeded reset (the `k` of the draw, plus one).
    pub fn episodes_started(&self) -> u64 {
        self.next_episode
    }

    /// Geodesic distance from the agent to the goal, metres (NaN before the first reset).
    pub fn geodesic_distance_m(&self) -> f32 {
        self.running.as_ref().map_or(f32::NAN, |r| r.prev_geodesic_m)
    }

    /// Collisions so far in this episode.
    pub fn collisions(&self) -> u32 {
        self.running.as_ref().map_or(0, |r| r.collisions)
    }

    /// Steps taken in this episode (STOP included).
    pub fn steps(&self) -> usize {
        self.running.as_ref().map_or(0, |r| r.steps)
    }

    /// Whether the episode has ended (step again only after a reset).
    pub fn is_done(&self) -> bool {
        self.running.as_ref().is_some_and(|r| r.done)
    }

    /// The VLN-CE metrics of the finished episode (`None` while it runs).
    pub fn metrics(&self) -> Option<&EpisodeMetrics> {
        self.running.as_ref()?.metrics.as_ref()
    }

    /// Agent position in the world frame, metres (`None` before the first reset).
    pub fn agent_position_m(&self) -> Option<[f32; 3]> {
        self.running.as_ref().and_then(|r| r.positions.last().copied())
    }

    fn spec(&self) -> ObsSpec {
        let layout = self.resolved.rig.layout();
        let max_depth_m = self
            .resolved
            .rig
            .cameras()
            .iter()
            .map(|c| c.spec().far_m)
            .fold(0.0f32, f32::max);
        ObsSpec {
            image_hw: [layout.height_px() as usize, layout.width_px() as usize],
            rgb: self.kind == ObsKind::Vln,
            tokens: self.tokens.len(),
            goal: if self.kind == ObsKind::PointGoal { 2 } else { 0 },
            max_depth_m,
        }
    }

    fn check_slot(&self, out: &ObsSlot<'_>) -> Result<()> {
        let s = self.spec();
        for (name, got, want) in [
            ("rgb", out.rgb.len(), s.rgb_len()),
            ("depth_m", out.depth_m.len(), s.depth_len()),
            ("tokens", out.tokens.len(), s.tokens),
            ("goal", out.goal.len(), s.goal),
        ] {
            if got != want {
                return Err(EnvError::Invalid(format!(
                    "observation buffer `{name}` has {got} elements, expected {want}"
                )));
            }
        }
        Ok(())
    }

    fn start_episode(&mut self) -> Result<()> {
        let k = self.next_episode;
        self.next_episode += 1;
        let (house, k_in_house) = draw_episode(
            &self.cache,
            &self.resolved,
            &self.gen,
            self.cfg.seed,
            [self.seed, self.env_id, k],
        )?;
        let (ep, _) = &house.episodes[k_in_house];
        let goal_xy = [ep.goal_position_m[0], ep.goal_position_m[1]];
        let start = ep.start_position_m;
        let fail = |what: String| EnvError::Invalid(format!("episode {}: {what}", ep.episode_id));
        let field = house.goal_field(k_in_house)?;
        let goal_component = match *field {
            GoalField::Planar(_) => Some(
                house
                    .ctx
                    .grid
                    .component_of(goal_xy)
                    .ok_or_else(|| fail("goal is not on the navigable grid".into()))?,
            ),
            GoalField::Layered(_) => None,
        };
        // As `World::set_agent_pose`, on this env's own agent: the house's world is shared.
        let pose = PlanarPose::new(start[0], start[1], ep.start_heading_rad);
        let mut probe = self.agent.clone();
        probe.set_pose_unchecked(pose).map_err(|e| fail(e.to_string()))?;
        match &house.ctx.world.physics.storeys {
            None => house
                .ctx
                .world
                .physics
                .check_agent_free(pose.xy())
                .map_err(|e| fail(e.to_string()))?,
            Some(st) => {
                // The feet go to the support at the start's height (episodes may start on
                // either floor), not to wherever the last episode ended.
                probe.z_m = st
                    .support_z(pose.xy(), start[2])
                    .ok_or_else(|| fail(format!("no floor under the start at height {}", start[2])))?;
                if let Some(id) = st.agent_overlapping(pose.xy(), probe.z_m) {
                    return Err(fail(format!("start overlaps obstacle instance {id}")));
                }
            }
        }
        self.agent = probe;
        if let Some(v) = &self.vocab {
            let ids = v
                .encode_padded(&ep.instruction.text, self.tokens.len())
                .map_err(|e| EnvError::Config {
                    field: "max_instruction_tokens".into(),
                    reason: format!("episode {}: {e}", ep.episode_id),
                })?;
            for (t, id) in self.tokens.iter_mut().zip(ids) {
                *t = i64::from(id);
            }
        }
        let mut positions = Vec::with_capacity(self.cfg.max_episode_steps + 1);
        positions.push(start);
        let noise_rng = Pcg64Mcg::seed_from_u64(mix(&[self.seed, self.env_id, k, 0x006e_6f69_7365]));
        let prev_geodesic_m = geodesic_parts(&field, goal_component, &house.ctx.grid, start);
        self.running = Some(Running {
            house,
            episode_index_in_house: k_in_house,
            field,
            goal_component,
            goal_xy,
            positions,
            steps: 0,
            collisions: 0,
            prev_geodesic_m,
            done: false,
            metrics: None,
            noise_rng,
        });
        Ok(())
    }

    fn write_obs(&mut self, out: ObsSlot<'_>) -> Result<()> {
        let r = self.running.as_mut().expect("episode running");
        let house = &r.house;
        let pose = self.agent.pose();
        // The camera rides on the feet height (0 on one storey: the planar pose's bits).
        let mut world_from_base = pose.world_from_base();
        world_from_base.translation.z = self.agent.z_m;
        let rig = &self.resolved.rig;
        let (w, h) = (rig.layout().width_px(), rig.layout().height_px());
        // Render straight into the caller's slot with this thread's scratch: a batch of N envs on
        // T threads keeps T render buffers hot instead of N, plus no intermediate frame to copy
        // (at 8 envs of 960x256 the per-env copies overflowed the L3 cache).
        let mut target = if out.rgb.is_empty() {
            // depth-only observers (PointNav): no shading; depth bits equal a full render's
            RgbdTarget::depth_only(&mut *out.depth_m, None, w, h)?
        } else {
            // the instance ids are not part of the observation
            RgbdTarget::without_instance(&mut *out.rgb, &mut *out.depth_m, w, h)?
        };
        if rayon::current_thread_index().is_some() && rayon::current_num_threads() > 1 {
            // On a pool (a vector env's, or any caller's), panels are tasks of their own: a
            // batch's last env step no longer leaves the other workers idle for a whole env step
            // (same bits).
            rig.panel_targets(&mut target)?
                .into_par_iter()
                .enumerate()
                .try_for_each(|(i, mut panel)| {
                    RENDER_SCRATCH.with_borrow_mut(|scratch| {
                        rig.render_panel(i, &house.renderer, &world_from_base, &mut panel, scratch)
                    })
                })?;
        } else {
            RENDER_SCRATCH
                .with_borrow_mut(|scratch| rig.render_into(&house.renderer, &world_from_base, &mut target, scratch))?;
        }
        self.resolved
            .depth_noise
            .apply_to_depth(rig, out.depth_m, &mut r.noise_rng)?;
        out.tokens.copy_from_slice(&self.tokens);
        if out.goal.len() == 2 {
            let (dx, dy) = (r.goal_xy[0] - pose.x_m, r.goal_xy[1] - pose.y_m);
            out.goal[0] = dx.hypot(dy);
            out.goal[1] = wrap_angle(dy.atan2(dx) - pose.yaw_rad);
        }
        Ok(())
    }

    /// Start the next episode (`seed = Some(s)`: restart the draw sequence from `s`) and write its
    /// first observation into `out`.
    pub fn reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()> {
        self.check_slot(&out)?;
        if let Some(s) = seed {
            self.seed = s;
            self.next_episode = 0;
        }
        self.start_episode()?;
        self.write_obs(out)
    }

    /// Apply primitive action `action` (0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT), write the new
    /// observation into `out` and return the reward and end flags. Errors on an action outside
    /// 0..=3, before the first reset, and after the episode ended.
    pub fn step(&mut self, action: u8, out: ObsSlot<'_>) -> Result<StepResult> {
        self.check_slot(&out)?;
        let action = PrimitiveAction::from_index(action)?;
        let max_steps = self.cfg.max_episode_steps;
        let rw = self.cfg.reward;
        let success_m = self.resolved.metrics.success_distance_m;
        let Some(r) = self.running.as_mut() else {
            return Err(EnvError::Invalid("step before reset: call reset first".into()));
        };
        if r.done {
            return Err(EnvError::Invalid(
                "step after the episode ended: call reset first".into(),
            ));
        }
        let house = Arc::clone(&r.house);
        r.steps += 1;
        let terminated = action == PrimitiveAction::Stop;
        let mut collided = false;
        if terminated {
            let last = *r.positions.last().expect("non-empty");
            r.positions.push(last);
        } else {
            let outcome = self.agent.apply(&house.ctx.world.physics, action);
            collided = outcome.collided;
            r.collisions += collided as u32;
            let p = self.agent.pose();
            // z: the feet height on storeys (it picks the layer of the goal field), the
            // episode's planar z otherwise
            let z = match house.ctx.world.physics.storeys {
                Some(_) => self.agent.z_m,
                None => r.positions[0][2],
            };
            r.positions.push([p.x_m, p.y_m, z]);
        }
        let here = *r.positions.last().expect("non-empty");
        let d = geodesic(r, &house.ctx.grid, here);
        let mut reward = rw.progress_weight * (r.prev_geodesic_m - d) + rw.slack_per_step;
        if terminated && d < success_m {
            reward += rw.success_bonus;
        }
        r.prev_geodesic_m = d;
        let truncated = !terminated && r.steps >= max_steps;
        if terminated || truncated {
            r.done = true;
            let (ep, gt) = &house.episodes[r.episode_index_in_house];
            let reference = if gt.locations_m.is_empty() {
                &ep.reference_path_m
            } else {
                &gt.locations_m
            };
            let grid = &house.ctx.grid;
            let rr: &Running = r;
            let geo = |p: [f32; 3]| geodesic(rr, grid, p);
            let trace = EpisodeTrace {
                positions_m: &r.positions,
                stop_called: terminated,
                collisions: r.collisions,
                decisions: r.steps as u32,
                reference_locations_m: reference,
            };
            let m = episode_metrics(&trace, &geo, &self.resolved.metrics)?;
            r.metrics = Some(m);
        }
        self.write_obs(out)?;
        Ok(StepResult {
            reward,
            terminated,
            truncated,
            collided,
        })
    }
}

/// The `k`-th episode draw of env `env_id` after a reset with seed `seed` (`key = [seed, env_id, k]`):
/// `Pcg64Mcg(mix(key))` picks a house among `resolved.houses` (skipping, deterministically, up to 7
/// houses on which no episode can be built) and one of its episodes. Returns the house and the
/// episode's index in it. Shared by every env drawing VLN episodes, so they draw the same ones.
pub(crate) fn draw_episode(
    cache: &HouseCache,
    resolved: &ResolvedNavConfig,
    gen: &EpisodeGenerator,
    config_seed: u64,
    key: [u64; 3],
) -> Result<(Arc<CachedHouse>, usize)> {
    let mut rng = Pcg64Mcg::seed_from_u64(mix(&key));
    let houses = resolved.houses;
    let first = rng.random_range(0..houses);
    // A house on which no episode can be drawn is skipped, deterministically.
    let mut last_err = None;
    let mut found = None;
    for t in 0..houses.min(8) {
        let index = (first + t) % houses;
        match cache.get_or_build(index, resolved, gen, config_seed) {
            Ok(house) => {
                found = Some(house);
                break;
            }
            Err(e) => last_err = Some(e),
        }
    }
    let house = match (found, last_err) {
        (Some(s), _) => s,
        (None, Some(e)) => return Err(e),
        (None, None) => return Err(EnvError::Invalid("no house to draw an episode from".into())),
    };
    let k_in_house = rng.random_range(0..house.episodes.len());
    Ok((house, k_in_house))
}

/// Geodesic distance to the goal; off-grid points (sliding) are snapped to the goal's component
/// first, as the evaluator does, so the value is finite.
fn geodesic(r: &Running, grid: &gvln_sim::nav::NavGrid, p: [f32; 3]) -> f32 {
    geodesic_parts(&r.field, r.goal_component, grid, p)
}

pub(crate) fn geodesic_parts(
    field: &GoalField,
    goal_component: Option<u32>,
    grid: &gvln_sim::nav::NavGrid,
    p: [f32; 3],
) -> f32 {
    field.distance_snapped_m(p, grid, goal_component).unwrap_or(f32::NAN)
}

/// `a` wrapped into `(-π, π]`.
fn wrap_angle(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let w = a.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

impl RlEnv for NavEnv {
    fn obs_spec(&self) -> ObsSpec {
        self.spec()
    }
    fn reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()> {
        NavEnv::reset(self, seed, out)
    }
    fn step(&mut self, action: u8, out: ObsSlot<'_>) -> Result<StepResult> {
        NavEnv::step(self, action, out)
    }
    fn nav(&self) -> &NavEnv {
        self
    }
}
