//! [`PixelGoalEnv`]: the VLN task with high-level actions (MOVE to a pixel goal, TURN, STOP)
//! executed by the low-level [`Executor`], observing stitched RGB-D and instruction tokens like
//! [`crate::rl::NavEnv`], rewarded VLN-CE-style over the executed motion.

use std::sync::Arc;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use gvln_sim::nav::GoalField;
use gvln_sim::render::RenderScratch;
use gvln_sim::robot::PlanarPose;
use gvln_sim::sensor::{NormalizedPoint, Observation};
use gvln_sim::world::World;

use crate::episode::{Episode, GroundTruth, Vocabulary};
use crate::error::{EnvError, Result};
use crate::executor::{ExecutedMotion, Executor, ExecutorCommand, SimEnv};
use crate::metrics::{episode_metrics, EpisodeMetrics, EpisodeTrace};
use crate::rl::nav_env::{draw_episode, geodesic_parts, vocabulary_for};
use crate::rl::{
    BatchEnv, CachedHouse, EnvStatus, HouseCache, ObsSlot, ObsSpec, PixelGoalEnvConfig, ResolvedNavConfig, StepResult,
};
use crate::task::{mix, EpisodeGenerator};

/// What the last decision did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecisionOutcome {
    /// The executor's account of the motion (`None` for an invalid decision, which never reached
    /// the executor).
    pub motion: Option<ExecutedMotion>,
    /// Primitive steps the decision consumed (idle steps included).
    pub primitive_steps: u32,
    /// The decision moved nothing and consumed one idle step (an invalid decision, or a MOVE with
    /// no depth / no path), so that an episode always ends within its budget.
    pub idle: bool,
}

/// The episode in progress. The SimEnv's state lives here between decisions (a [`SimEnv`] borrows
/// the world and buffers, so one is rebuilt around them for each decision).
struct Running {
    house: Arc<CachedHouse>,
    k_in_house: usize,
    field: Arc<GoalField>,
    /// The planar grid's component of the goal (off-grid points snap to it); `None` for a
    /// layered field, which snaps within its layers.
    goal_component: Option<u32>,
    executor: Executor,
    positions: Vec<[f32; 3]>,
    z_m: f32,
    steps: usize,
    collisions: u32,
    stop_called: bool,
    frame: u64,
    noise_rng: Pcg64Mcg,
    prev_geodesic_m: f32,
    decisions: u32,
    done: bool,
    metrics: Option<EpisodeMetrics>,
    last_motion: Option<ExecutedMotion>,
}

/// High-level navigation as an RL environment: each step is one decision (MOVE to a normalized
/// pixel goal of the stitched view, TURN 90° left/right or 180°, STOP) that the [`Executor`] turns
/// into primitive actions on the simulated robot, exactly as the evaluator's `run_decisions` does
/// (a decision that moves nothing consumes one idle step).
///
/// Reward over the executed motion, with `d` the geodesic distance to the goal before and after
/// the decision and `n` the primitive steps it consumed:
///
/// ```text
/// r = progress_weight · (d_before − d_after) + n · slack_per_step + [STOP and d_after < success_m] · success_bonus
/// ```
///
/// so the rewards of an episode sum to the same telescoped total as [`crate::rl::NavEnv`]'s over
/// the same primitive steps. `terminated` = STOP executed; `truncated` = the primitive step
/// budget `max_episode_steps` ran out. Episodes are drawn exactly as `NavEnv` draws them (same
/// seed, env id and episode index, same episode). Under depth noise the first frame the executor
/// uses in a decision is a fresh render at the pose the policy saw.
pub struct PixelGoalEnv {
    cfg: PixelGoalEnvConfig,
    resolved: ResolvedNavConfig,
    env_id: u64,
    gen: EpisodeGenerator,
    vocab: Arc<Vocabulary>,
    cache: Arc<HouseCache>,
    /// This env's collision world and agent, for the house `.0` (the cached house's world is
    /// shared read-only, the executor needs a `&mut World`).
    world: Option<(u64, World)>,
    seed: u64,
    next_episode: u64,
    running: Option<Running>,
    obs: Observation,
    scratch: RenderScratch,
    tokens: Vec<i64>,
    last: Option<DecisionOutcome>,
}

/// The executor command of the gymnasium `Dict` action parts: `kind` 0 MOVE, 1 TURN, 2 STOP;
/// `direction` 0 left, 1 right (TURN only); `point` the normalized `[x, y]` in `[0, 1000]²` (MOVE
/// only). Parts a kind does not use are ignored; a used part out of range is an error naming it.
pub fn command_from_parts(kind: i64, direction: i64, point: [i64; 2]) -> Result<ExecutorCommand> {
    match kind {
        0 => {
            let p = NormalizedPoint::new(point[0], point[1]).map_err(|_| {
                EnvError::Invalid(format!("MOVE point [{}, {}] is outside [0, 1000]²", point[0], point[1]))
            })?;
            Ok(ExecutorCommand::Move { point: p })
        }
        1 => match direction {
            0 => Ok(ExecutorCommand::TurnLeft),
            1 => Ok(ExecutorCommand::TurnRight),
            d => Err(EnvError::Invalid(format!(
                "TURN direction {d} is not 0 (left) or 1 (right)"
            ))),
        },
        2 => Ok(ExecutorCommand::Stop),
        k => Err(EnvError::Invalid(format!(
            "action kind {k} is not 0 (MOVE), 1 (TURN) or 2 (STOP)"
        ))),
    }
}

impl PixelGoalEnv {
    /// An environment with id `env_id` and its own house cache.
    pub fn new(cfg: PixelGoalEnvConfig, env_id: u64) -> Result<Self> {
        let cache = Arc::new(HouseCache::new(cfg.nav.house_cache_size));
        Self::with_shared(cfg, env_id, cache)
    }

    /// Like [`PixelGoalEnv::new`], taking houses from `cache` (shared only by envs of one config).
    pub fn with_shared(cfg: PixelGoalEnvConfig, env_id: u64, cache: Arc<HouseCache>) -> Result<Self> {
        let resolved = cfg.resolve()?;
        let vocab = vocabulary_for(&cfg.nav)?;
        let gen = EpisodeGenerator::new(resolved.gen.clone())?;
        let obs = Observation::for_rig(&resolved.rig);
        let tokens = vec![0; resolved.max_instruction_tokens];
        Ok(PixelGoalEnv {
            seed: cfg.nav.seed,
            cfg,
            resolved,
            env_id,
            gen,
            vocab,
            cache,
            world: None,
            next_episode: 0,
            running: None,
            obs,
            scratch: RenderScratch::default(),
            tokens,
            last: None,
        })
    }

    /// The configuration as given.
    pub fn config(&self) -> &PixelGoalEnvConfig {
        &self.cfg
    }

    /// The derived configuration (presets; `rig` is the stitched rig).
    pub fn resolved(&self) -> &ResolvedNavConfig {
        &self.resolved
    }

    /// This env's id.
    pub fn env_id(&self) -> u64 {
        self.env_id
    }

    /// The vocabulary of the instruction tokens.
    pub fn vocabulary(&self) -> &Vocabulary {
        &self.vocab
    }

    /// The house of the current episode (`None` before the first reset).
    pub fn house(&self) -> Option<&Arc<CachedHouse>> {
        self.running.as_ref().map(|r| &r.house)
    }

    /// The current episode (`None` before the first reset).
    pub fn episode(&self) -> Option<&Episode> {
        let r = self.running.as_ref()?;
        Some(&r.house.episodes[r.k_in_house].0)
    }

    /// The ground truth of the current episode.
    pub fn ground_truth(&self) -> Option<&GroundTruth> {
        let r = self.running.as_ref()?;
        Some(&r.house.episodes[r.k_in_house].1)
    }

    /// The goal's geodesic distance field of the current episode.
    pub fn goal_field(&self) -> Option<&GoalField> {
        self.running.as_ref().map(|r| &*r.field)
    }

    /// The current stitched observation (what the last reset/step wrote out).
    pub fn observation(&self) -> &Observation {
        &self.obs
    }

    /// The true agent pose (`None` before the first reset).
    pub fn true_pose(&self) -> Option<PlanarPose> {
        self.running.as_ref()?;
        self.world.as_ref().map(|(_, w)| w.agent_pose())
    }

    /// The agent's true feet height, metres (0 on one storey), while an episode runs.
    pub fn true_z_m(&self) -> Option<f32> {
        self.running.as_ref()?;
        self.world.as_ref().map(|(_, w)| w.agent_z_m())
    }

    /// Episodes started since the last seeded reset.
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

    /// Primitive steps taken in this episode.
    pub fn steps(&self) -> usize {
        self.running.as_ref().map_or(0, |r| r.steps)
    }

    /// Decisions taken in this episode.
    pub fn decisions(&self) -> u32 {
        self.running.as_ref().map_or(0, |r| r.decisions)
    }

    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.running.as_ref().is_some_and(|r| r.done)
    }

    /// The VLN-CE metrics of the finished episode (`None` while it runs).
    pub fn metrics(&self) -> Option<&EpisodeMetrics> {
        self.running.as_ref()?.metrics.as_ref()
    }

    /// What the last decision did (`None` after a reset).
    pub fn last_outcome(&self) -> Option<&DecisionOutcome> {
        self.last.as_ref()
    }

    /// The executed motion of the last decision that reached the executor in this episode.
    pub fn last_motion(&self) -> Option<&ExecutedMotion> {
        self.running.as_ref()?.last_motion.as_ref()
    }

    /// Agent positions of this episode so far (world, metres).
    pub fn positions_m(&self) -> &[[f32; 3]] {
        self.running.as_ref().map_or(&[], |r| &r.positions)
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
            rgb: true,
            tokens: self.tokens.len(),
            goal: 0,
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

    fn write_obs(&self, out: ObsSlot<'_>) {
        out.rgb.copy_from_slice(&self.obs.rgb);
        out.depth_m.copy_from_slice(&self.obs.depth_m);
        out.tokens.copy_from_slice(&self.tokens);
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
        self.write_obs(out);
        Ok(())
    }

    fn start_episode(&mut self) -> Result<()> {
        let k = self.next_episode;
        self.next_episode += 1;
        self.running = None;
        self.last = None;
        let (house, k_in_house) = draw_episode(
            &self.cache,
            &self.resolved,
            &self.gen,
            self.cfg.nav.seed,
            [self.seed, self.env_id, k],
        )?;
        let (ep, _) = &house.episodes[k_in_house];
        let fail = |what: String| EnvError::Invalid(format!("episode {}: {what}", ep.episode_id));
        let goal_xy = [ep.goal_position_m[0], ep.goal_position_m[1]];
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
        let ids = self
            .vocab
            .encode_padded(&ep.instruction.text, self.tokens.len())
            .map_err(|e| EnvError::Config {
                field: "max_instruction_tokens".into(),
                reason: format!("episode {}: {e}", ep.episode_id),
            })?;
        for (t, id) in self.tokens.iter_mut().zip(ids) {
            *t = i64::from(id);
        }
        if self.world.as_ref().is_none_or(|(i, _)| *i != house.index) {
            // The same pure function of the scene as the cached house's world.
            let w = World::new(&house.ctx.scene, self.resolved.agent.clone())?;
            self.world = Some((house.index, w));
        }
        let (_, world) = self.world.as_mut().expect("built above");
        let start = ep.start_position_m;
        // On several storeys the feet go to the start's height (either floor), not to the
        // storey the last episode ended on.
        match world.physics.storeys {
            Some(_) => world.set_agent_pose_at_height(start[0], start[1], start[2], ep.start_heading_rad),
            None => world.set_agent_pose(start[0], start[1], ep.start_heading_rad),
        }
        .map_err(|e| fail(format!("start pose: {e}")))?;
        let start_pose = world.agent_pose();
        let executor = Executor::new(
            self.cfg.executor.clone(),
            &self.resolved.agent,
            &self.resolved.rig,
            start_pose,
            mix(&[self.seed, self.env_id, k, 0x6f64_6f6d]),
        )?;
        let noise_rng = Pcg64Mcg::seed_from_u64(mix(&[self.seed, self.env_id, k, 0x006e_6f69_7365]));
        let max_steps = self.cfg.nav.max_episode_steps;
        let sim = SimEnv::new(
            world,
            &house.renderer,
            &self.resolved.rig,
            &mut self.obs,
            &mut self.scratch,
            self.resolved.depth_noise,
            noise_rng,
            max_steps,
            start[2],
        )?;
        let mut executor = executor;
        executor.sync(&sim)?;
        let (positions, frame, noise_rng) = (sim.positions_m.clone(), sim.frame, sim.noise_rng.clone());
        drop(sim);
        let prev_geodesic_m = geodesic_parts(&field, goal_component, &house.ctx.grid, start);
        self.running = Some(Running {
            house,
            k_in_house,
            field,
            goal_component,
            executor,
            positions,
            z_m: start[2],
            steps: 0,
            collisions: 0,
            stop_called: false,
            frame,
            noise_rng,
            prev_geodesic_m,
            decisions: 0,
            done: false,
            metrics: None,
            last_motion: None,
        });
        Ok(())
    }

    /// Execute one decision's command, write the new observation and return the reward (module
    /// docs) and end flags. Errors before the first reset and after the episode ended.
    pub fn step(&mut self, cmd: ExecutorCommand, out: ObsSlot<'_>) -> Result<StepResult> {
        self.decide(Some(cmd), out)
    }

    /// An invalid decision: nothing moves, one idle primitive step of the budget is consumed (the
    /// evaluator's rule), the shaped reward is that of standing still (`slack_per_step`).
    pub fn step_idle(&mut self, out: ObsSlot<'_>) -> Result<StepResult> {
        self.decide(None, out)
    }

    fn decide(&mut self, cmd: Option<ExecutorCommand>, out: ObsSlot<'_>) -> Result<StepResult> {
        self.check_slot(&out)?;
        let max_steps = self.cfg.nav.max_episode_steps;
        let rw = self.cfg.nav.reward;
        let success_m = self.resolved.metrics.success_distance_m;
        let PixelGoalEnv {
            running,
            world,
            obs,
            scratch,
            resolved,
            last,
            ..
        } = self;
        let Some(r) = running.as_mut() else {
            return Err(EnvError::Invalid("step before reset: call reset first".into()));
        };
        if r.done {
            return Err(EnvError::Invalid(
                "step after the episode ended: call reset first".into(),
            ));
        }
        let (_, world) = world.as_mut().expect("a running episode has its world");
        let house = Arc::clone(&r.house);
        let mut sim = SimEnv::new(
            world,
            &house.renderer,
            &resolved.rig,
            obs,
            scratch,
            resolved.depth_noise,
            r.noise_rng.clone(),
            max_steps,
            r.z_m,
        )?;
        sim.positions_m = std::mem::take(&mut r.positions);
        sim.steps = r.steps;
        sim.collisions = r.collisions;
        sim.stop_called = r.stop_called;
        // The frame the executor integrated at the end of the last decision: the re-render at the
        // same pose is not integrated twice.
        sim.frame = r.frame;
        let steps_before = sim.steps;
        let result = (|| -> Result<(Option<ExecutedMotion>, bool)> {
            match cmd {
                None => {
                    sim.idle()?;
                    Ok((None, true))
                }
                Some(cmd) => {
                    r.executor.sync(&sim)?;
                    let motion = r.executor.execute(cmd, &mut sim)?;
                    let idle = cmd != ExecutorCommand::Stop && motion.steps == 0 && sim.steps_left() > 0;
                    if idle {
                        sim.idle()?;
                    }
                    Ok((Some(motion), idle))
                }
            }
        })();
        r.positions = std::mem::take(&mut sim.positions_m);
        r.steps = sim.steps;
        r.collisions = sim.collisions;
        r.stop_called = sim.stop_called;
        r.frame = sim.frame;
        r.noise_rng = sim.noise_rng.clone();
        drop(sim);
        let (motion, idle) = result?;
        r.decisions += 1;
        if motion.is_some() {
            r.last_motion = motion;
        }
        let grid = &house.ctx.grid;
        let here = *r.positions.last().expect("non-empty");
        let d = geodesic_parts(&r.field, r.goal_component, grid, here);
        let taken = r.steps - steps_before;
        let terminated = r.stop_called;
        let mut reward = rw.progress_weight * (r.prev_geodesic_m - d) + rw.slack_per_step * taken as f32;
        if terminated && d < success_m {
            reward += rw.success_bonus;
        }
        r.prev_geodesic_m = d;
        let truncated = !terminated && r.steps >= max_steps;
        if terminated || truncated {
            r.done = true;
            let (ep, gt) = &house.episodes[r.k_in_house];
            let reference = if gt.locations_m.is_empty() {
                &ep.reference_path_m
            } else {
                &gt.locations_m
            };
            let (field, comp) = (&r.field, r.goal_component);
            let geo = |p: [f32; 3]| geodesic_parts(field, comp, grid, p);
            let trace = EpisodeTrace {
                positions_m: &r.positions,
                stop_called: terminated,
                collisions: r.collisions,
                decisions: r.decisions,
                reference_locations_m: reference,
            };
            r.metrics = Some(episode_metrics(&trace, &geo, &resolved.metrics)?);
        }
        *last = Some(DecisionOutcome {
            motion,
            primitive_steps: taken as u32,
            idle,
        });
        let collided = motion.is_some_and(|m| m.collisions > 0);
        self.write_obs(out);
        Ok(StepResult {
            reward,
            terminated,
            truncated,
            collided,
        })
    }
}

impl BatchEnv for PixelGoalEnv {
    type Action = ExecutorCommand;
    fn batch_obs_spec(&self) -> ObsSpec {
        self.spec()
    }
    fn batch_reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()> {
        self.reset(seed, out)
    }
    fn batch_step(&mut self, action: &ExecutorCommand, out: ObsSlot<'_>) -> Result<StepResult> {
        self.step(*action, out)
    }
    fn check_action(_i: usize, _action: &ExecutorCommand) -> Result<()> {
        // An `ExecutorCommand` is valid by construction (its point is range-checked).
        Ok(())
    }
    fn status(&self) -> EnvStatus {
        let m = self.metrics();
        EnvStatus {
            env_id: self.env_id,
            geodesic_m: self.geodesic_distance_m(),
            collisions: self.collisions(),
            success: m.is_some_and(|m| m.success),
            spl: m.map_or(f32::NAN, |m| m.spl as f32),
        }
    }
}
