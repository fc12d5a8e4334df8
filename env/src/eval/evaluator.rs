//! [`Evaluator`]: closed-loop evaluation of a policy over an episode set, in parallel and
//! deterministic per episode whatever the thread count.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use gvln_scenes::HouseSpec;
use gvln_sim::nav::{DistanceField, GoalField};
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::{AgentConfig, PrimitiveAction};
use gvln_sim::sensor::{CameraRig, DepthNoise, Observation};
use gvln_sim::viz::{TopDownMap, TopDownMapConfig};

use crate::episode::{Episode, EpisodeSet};
use crate::error::{EnvError, Result};
use crate::eval::{DiagnosticsSummary, EpisodeRecord, EpisodeVideo, GroundingDiagnostics};
use crate::executor::{ExecutedMotion, Executor, ExecutorCommand, ExecutorConfig, SimEnv};
use crate::metrics::{episode_metrics, summarize, EpisodeMetrics, EpisodeTrace, MetricsConfig, Summary};
use crate::policy::{
    DecisionInput, DecisionPolicyFactory, DecisionReply, Oracle, PixelOracle, PixelOracleConfig, PolicyFactory,
    RouteGrid, StepInput,
};
use crate::protocol::parse_decision;
use crate::task::{house_seed_of_scene_id, mix, HouseContext};

/// How an evaluation runs. Defaults: the `r2r_ce` task (500 steps, 3.0 m success) with the
/// `groundingvln` camera rig and clean depth.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// The agent (must match the one the episodes were generated for).
    pub agent: AgentConfig,
    /// The house generator spec (episodes store only house seeds).
    pub house: HouseSpec,
    /// Camera rig preset name (`groundingvln`, `vlm_ce`, `r2r_ce`).
    pub rig: String,
    /// Pitch of the `groundingvln` rig, radians down.
    pub rig_pitch_down_rad: Option<f32>,
    /// Depth noise applied to every observation the policy sees.
    pub depth_noise: DepthNoise,
    /// Primitive-step budget per episode (VLN-CE: 500).
    pub max_steps: usize,
    /// Metric definitions.
    pub metrics: MetricsConfig,
    /// Seed for policy and noise randomness (mixed with each episode id).
    pub seed: u64,
    /// Render observations even for policies that do not read them (to measure the full loop).
    pub always_render: bool,
    /// The low-level executor of decision policies (its `pose` is the pose source: `gt` or
    /// `noisy_odometry`).
    pub executor: ExecutorConfig,
    /// Score every decision of a decision policy against a shadow pixel oracle (grounding
    /// precision / recall, action accuracy, pixel-goal Hit@10%); costs one oracle query per decision.
    pub grounding_diagnostics: bool,
    /// Write one animated GIF per episode of a decision policy here (`gvln eval --video DIR`).
    pub video_dir: Option<std::path::PathBuf>,
    /// Where episodes whose `scene_id` is not a generated house find their mesh
    /// (`{scene_dir}/{scene_id}`, else `{scene_dir}/{file name of scene_id}`; `.glb`, `.gltf`,
    /// `.obj`, Y up like Habitat scans). The mesh is shifted so that the first episode's start
    /// is at z = 0 (the agent walks on that plane; one storey).
    pub scene_dir: Option<std::path::PathBuf>,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            agent: AgentConfig::r2r_ce(),
            house: HouseSpec::default(),
            rig: "groundingvln".into(),
            rig_pitch_down_rad: None,
            depth_noise: DepthNoise::None,
            max_steps: 500,
            metrics: MetricsConfig::default(),
            seed: 0,
            always_render: false,
            executor: ExecutorConfig::default(),
            grounding_diagnostics: true,
            video_dir: None,
            scene_dir: None,
        }
    }
}

impl EvalConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        self.agent.validate()?;
        self.house.validate()?;
        self.rig()?;
        self.depth_noise.validate()?;
        self.metrics.validate()?;
        self.executor.validate()?;
        if self.max_steps == 0 {
            return Err(EnvError::Config {
                field: "max_steps".into(),
                reason: "must be > 0".into(),
            });
        }
        Ok(())
    }

    /// The camera rig.
    pub fn rig(&self) -> Result<CameraRig> {
        Ok(match (self.rig.as_str(), self.rig_pitch_down_rad) {
            ("groundingvln", Some(p)) => CameraRig::groundingvln(p)?,
            (name, Some(_)) => {
                return Err(EnvError::Config {
                    field: "rig_pitch_down_rad".into(),
                    reason: format!("only the groundingvln rig takes a pitch, the rig is `{name}`"),
                })
            }
            (name, None) => CameraRig::preset(name)?,
        })
    }
}

/// The result of an evaluation.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvalReport {
    /// Policy name.
    pub policy: String,
    /// One record per episode, in episode-set order.
    pub records: Vec<EpisodeRecord>,
    /// Means over the episodes.
    pub summary: Summary,
    /// Wall-clock time, seconds.
    pub seconds: f64,
    /// Primitive steps simulated in total.
    pub total_steps: u64,
    /// Mean invalid (unparseable) decisions per episode (0 for primitive policies).
    pub invalid_decisions: f64,
    /// Grounding diagnostics over every decision (decision policies only).
    pub grounding: Option<DiagnosticsSummary>,
}

impl EvalReport {
    /// The report of `records` (in episode-set order; the means are summed in this order, so
    /// shards merged back into set order give the bits of one run): summary, step total, mean
    /// invalid decisions and the merged grounding diagnostics. Errors on no records.
    pub fn from_records(policy: String, records: Vec<EpisodeRecord>, seconds: f64) -> Result<EvalReport> {
        let metrics: Vec<EpisodeMetrics> = records.iter().map(|r| r.metrics).collect();
        let summary = summarize(&metrics)?;
        let total_steps = records.iter().map(|r| r.metrics.steps as u64).sum();
        let invalid_decisions = records.iter().map(|r| r.invalid_decisions as f64).sum::<f64>() / records.len() as f64;
        let grounding =
            records
                .iter()
                .filter_map(|r| r.grounding.as_ref())
                .fold(None, |acc: Option<GroundingDiagnostics>, g| {
                    let mut a = acc.unwrap_or_default();
                    a.merge(g);
                    Some(a)
                });
        Ok(EvalReport {
            policy,
            records,
            summary,
            seconds,
            total_steps,
            invalid_decisions,
            grounding: grounding.map(|g| g.summary()),
        })
    }

    /// The summary JSON (`policy`, `episodes`, `NE`, `OS`, `SR`, `SPL`, `nDTW`, `SDTW`, `TL`,
    /// `collisions`, `steps`, `decisions`, `seconds`).
    /// Decision policies add `invalid_decisions` and a `grounding` object (the diagnostics).
    pub fn summary_json(&self) -> Result<serde_json::Value> {
        let mut v = self.summary.to_json(&self.policy, self.seconds)?;
        if let (Some(g), Some(obj)) = (&self.grounding, v.as_object_mut()) {
            obj.insert("invalid_decisions".into(), self.invalid_decisions.into());
            obj.insert(
                "grounding".into(),
                serde_json::to_value(g).map_err(|e| EnvError::Invalid(e.to_string()))?,
            );
        }
        Ok(v)
    }
}

type EpisodeFn<'a> = dyn Fn(
        &mut HouseContext,
        &Renderer,
        &mut Observation,
        &mut RenderScratch,
        &Episode,
        Option<&[[f32; 3]]>,
    ) -> Result<EpisodeRecord>
    + Sync
    + 'a;

/// Runs policies over episode sets.
#[derive(Clone, Debug)]
pub struct Evaluator {
    cfg: EvalConfig,
    rig: CameraRig,
}

impl Evaluator {
    /// An evaluator with a validated config.
    pub fn new(cfg: EvalConfig) -> Result<Self> {
        cfg.validate()?;
        let rig = cfg.rig()?;
        Ok(Evaluator { cfg, rig })
    }

    /// The configuration.
    pub fn config(&self) -> &EvalConfig {
        &self.cfg
    }

    /// Evaluate `factory`'s primitive-level policy on every episode of `set` (on the current
    /// rayon pool). `progress` is called with the number of finished episodes after each one.
    pub fn run(
        &self,
        set: &EpisodeSet,
        factory: &dyn PolicyFactory,
        progress: Option<&(dyn Fn(usize) + Sync)>,
    ) -> Result<EvalReport> {
        self.run_with(set, factory.name(), progress, &|ctx, renderer, obs, scratch, ep, gt| {
            self.run_episode(ctx, renderer, obs, scratch, ep, gt, factory)
        })
    }

    /// Evaluate a high-level [`crate::policy::DecisionPolicy`]: per decision, the policy's reply is
    /// parsed ([`parse_decision`]; structured replies are used as they are), executed by the
    /// [`Executor`] (TURN / STOP / MOVE to the pixel goal) and measured. A reply that does not parse
    /// is an INVALID decision: it is counted (`invalid_decisions`), the agent does nothing, and one
    /// primitive step of the budget is consumed (so a policy that never answers validly still
    /// ends, at `max_steps`, as a failure — the paper counts malformed replies as invalid
    /// decisions, not crashes). A valid decision that moves nothing (a MOVE with no depth and no
    /// floor under its pixel) also consumes one idle step, for the same reason.
    pub fn run_decisions(
        &self,
        set: &EpisodeSet,
        factory: &dyn DecisionPolicyFactory,
        progress: Option<&(dyn Fn(usize) + Sync)>,
    ) -> Result<EvalReport> {
        self.run_with(set, factory.name(), progress, &|ctx, renderer, obs, scratch, ep, gt| {
            self.run_decision_episode(ctx, renderer, obs, scratch, ep, gt, factory)
        })
    }

    fn run_with(
        &self,
        set: &EpisodeSet,
        name: String,
        progress: Option<&(dyn Fn(usize) + Sync)>,
        episode_fn: &EpisodeFn,
    ) -> Result<EvalReport> {
        let t0 = std::time::Instant::now();
        // Episodes of one house run in sequence on one house context; houses run in parallel.
        let mut by_house: BTreeMap<SceneKey, Vec<usize>> = BTreeMap::new();
        for (i, ep) in set.episodes.iter().enumerate() {
            let key = match (&self.cfg.scene_dir, episode_house_seed(ep)) {
                (_, Ok(seed)) => SceneKey::House(seed),
                // an episode with a house_seed is on a generated house: a mismatching scene_id is an error
                // even with a scene dir, not a mesh to load instead
                (Some(_), Err(_)) if ep.house_seed.is_none() => SceneKey::File(ep.scene_id.clone()),
                (_, Err(e)) => return Err(e),
            };
            by_house.entry(key).or_default().push(i);
        }
        let done = AtomicUsize::new(0);
        let groups: Vec<(SceneKey, Vec<usize>)> = by_house.into_iter().collect();
        let results: Vec<Vec<(usize, Result<EpisodeRecord>)>> = groups
            .par_iter()
            .map(|(key, idx)| {
                let ctx = match key {
                    SceneKey::House(seed) => HouseContext::build(&self.cfg.house, &self.cfg.agent, *seed),
                    SceneKey::File(id) => self.mesh_context(id, set.episodes[idx[0]].start_position_m[2]),
                };
                let seed = match key {
                    SceneKey::House(s) => s.to_string(),
                    SceneKey::File(id) => id.clone(),
                };
                let mut ctx = match ctx {
                    Ok(c) => c,
                    Err(e) => {
                        let msg = format!("scene {seed}: {}", e.reason());
                        return idx.iter().map(|&i| (i, Err(EnvError::Invalid(msg.clone())))).collect();
                    }
                };
                let renderer = Renderer::new(&ctx.scene);
                let mut obs = Observation::for_rig(&self.rig);
                let mut scratch = RenderScratch::default();
                idx.iter()
                    .map(|&i| {
                        let ep = &set.episodes[i];
                        let gt = set.ground_truth_of(&ep.episode_id).map(|g| g.locations_m.as_slice());
                        let r = episode_fn(&mut ctx, &renderer, &mut obs, &mut scratch, ep, gt);
                        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                        if let Some(p) = progress {
                            p(n);
                        }
                        (i, r)
                    })
                    .collect()
            })
            .collect();
        let mut records: Vec<Option<EpisodeRecord>> = vec![None; set.episodes.len()];
        for (i, r) in results.into_iter().flatten() {
            records[i] = Some(r?);
        }
        let records: Vec<EpisodeRecord> = records.into_iter().map(|r| r.expect("every episode ran")).collect();
        EvalReport::from_records(name, records, t0.elapsed().as_secs_f64())
    }

    /// The context of a mesh scene `scene_id` of [`EvalConfig::scene_dir`], shifted by `-floor_z_m`.
    fn mesh_context(&self, scene_id: &str, floor_z_m: f32) -> Result<HouseContext> {
        let dir = self.cfg.scene_dir.as_ref().expect("only called with a scene dir");
        // a scene id names a file inside the scene dir, never one elsewhere
        let rel = std::path::Path::new(scene_id);
        if rel.is_absolute() || rel.components().any(|c| !matches!(c, std::path::Component::Normal(_))) {
            return Err(EnvError::Invalid(format!(
                "scene `{scene_id}` must be a relative path inside the scene dir {} (no `..`, `.` or root)",
                dir.display()
            )));
        }
        let direct = dir.join(scene_id);
        let path = if direct.is_file() {
            direct
        } else {
            let name = std::path::Path::new(scene_id).file_name().unwrap_or_default();
            dir.join(name)
        };
        if !path.is_file() {
            return Err(EnvError::Invalid(format!(
                "no file {} or {}",
                dir.join(scene_id).display(),
                path.display()
            )));
        }
        let options = gvln_scenes::ImportOptions {
            offset_m: [0.0, 0.0, -floor_z_m],
            ..Default::default()
        };
        let scene = gvln_scenes::import_scene_file(&path, &options)?;
        HouseContext::from_scene(scene, &self.cfg.agent, hash_str(scene_id))
    }

    /// What every episode starts with: the goal (checked to be on the grid), its distance field
    /// (layered on a multi-storey scene, where z is the feet height), the agent at the start
    /// pose, and the seeds derived from the evaluation seed and episode id.
    fn begin_episode(&self, ctx: &mut HouseContext, ep: &Episode) -> Result<EpisodeStart> {
        let fail = |what: String| EnvError::Invalid(format!("episode {}: {what}", ep.episode_id));
        let goal = [ep.goal_position_m[0], ep.goal_position_m[1]];
        let (sz, gz) = (ep.start_position_m[2], ep.goal_position_m[2]);
        if let (Some(n), Ok(_)) = (ep.house_storeys, episode_house_seed(ep)) {
            if n != self.cfg.house.storeys {
                return Err(fail(format!(
                    "the file's house {} has {n} storey(s), this evaluator builds {} (the same seed with another storey count is another house: gvln eval --storeys {n})",
                    ctx.seed, self.cfg.house.storeys
                )));
            }
        }
        if ctx.layered.is_none() && episode_house_seed(ep).is_ok() && (sz != 0.0 || gz != 0.0) {
            // a two-storey episode on a house built with one storey: another house entirely
            return Err(fail(format!(
                "start/goal heights {sz} / {gz} m, but house {} was built with one storey (set the evaluator's house.storeys to the generator's: gvln eval --storeys 2)",
                ctx.seed
            )));
        }
        let sxy = [ep.start_position_m[0], ep.start_position_m[1]];
        let b = &ctx.scene.bounds_m;
        if !b.contains(sxy) {
            return Err(fail(format!(
                "start {sxy:?} lies outside the scene's bounds {:?}..{:?}",
                b.min_m, b.max_m
            )));
        }
        if ctx.layered.is_none() && episode_house_seed(ep).is_ok() && !ctx.grid.is_navigable(sxy) {
            return Err(fail(format!(
                "start {sxy:?} is not on the navigable grid of house {} (was the file made for another house spec?)",
                ctx.seed
            )));
        }
        let field = match ctx.layered {
            Some(_) => ctx
                .goal_field(ep.goal_position_m)
                .map_err(|e| fail(format!("goal {:?}: {e}", ep.goal_position_m)))?,
            None => {
                if ctx.grid.component_of(goal).is_none() {
                    return Err(fail(format!("goal {goal:?} is not on the navigable grid")));
                }
                GoalField::Planar(DistanceField::from_goal(&ctx.grid, goal)?)
            }
        };
        let start = ep.start_position_m;
        ctx.place_agent(start, ep.start_heading_rad)
            .map_err(|e| fail(format!("start pose: {e}")))?;
        let ep_seed = mix(&[self.cfg.seed, hash_str(&ep.episode_id)]);
        let noise_rng = Pcg64Mcg::seed_from_u64(mix(&[ep_seed, 0x006e_6f69_7365]));
        Ok(EpisodeStart {
            goal,
            field,
            ep_seed,
            noise_rng,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn run_decision_episode(
        &self,
        ctx: &mut HouseContext,
        renderer: &Renderer,
        obs: &mut Observation,
        scratch: &mut RenderScratch,
        ep: &Episode,
        gt_locations: Option<&[[f32; 3]]>,
        factory: &dyn DecisionPolicyFactory,
    ) -> Result<EpisodeRecord> {
        let EpisodeStart {
            goal,
            field,
            ep_seed,
            noise_rng,
        } = self.begin_episode(ctx, ep)?;
        let start = ep.start_position_m;
        let mut policy = factory.make(ep, &self.cfg.agent, ep_seed)?;
        let start_pose = ctx.world.agent_pose();
        let HouseContext { scene, grid, world, .. } = ctx;
        let mut env = SimEnv::new(
            world,
            renderer,
            &self.rig,
            obs,
            scratch,
            self.cfg.depth_noise,
            noise_rng,
            self.cfg.max_steps,
            start[2],
        )?;
        let mut exec = Executor::new(
            self.cfg.executor.clone(),
            &self.cfg.agent,
            &self.rig,
            start_pose,
            mix(&[ep_seed, 0x6f64_6f6d]),
        )?;
        let mut history: Vec<String> = Vec::new();
        let mut last_motion: Option<ExecutedMotion> = None;
        let (mut decisions, mut invalid) = (0u32, 0u32);
        let mut first_invalid: Option<String> = None;
        // A shadow pixel oracle supplies the gold decision at every state for the diagnostics.
        let mut shadow = match self.cfg.grounding_diagnostics {
            true => Some(PixelOracle::new(ep, PixelOracleConfig::default())?),
            false => None,
        };
        let mut diagnostics = GroundingDiagnostics::default();
        let mut video = match &self.cfg.video_dir {
            Some(_) => {
                let cfg = TopDownMapConfig {
                    m_per_px: 0.04,
                    label_text_scale: 0,
                    room_text_scale: 1,
                    ..Default::default()
                };
                let map = TopDownMap::new(scene, Some(grid), &cfg)?;
                Some(EpisodeVideo::new(map, goal, self.cfg.metrics.success_distance_m))
            }
            None => None,
        };
        while env.steps_left() > 0 {
            exec.sync(&env)?;
            let input = DecisionInput {
                episode: ep,
                decision_index: decisions,
                step: env.steps,
                pose: exec.estimated_pose(),
                observation: env.obs,
                rig: &self.rig,
                history: &history,
                last_motion: last_motion.as_ref(),
                true_pose: env.true_pose(),
                oracle: Oracle {
                    scene,
                    grid,
                    goal_field: &field,
                    agent_z_m: env.world.agent_z_m(),
                },
            };
            let reply = policy.decide(&input)?;
            decisions += 1;
            let decision = match reply {
                DecisionReply::Text(t) => match parse_decision(&t) {
                    Ok(d) => Some(d),
                    Err(e) => {
                        first_invalid.get_or_insert_with(|| format!("decision {decisions}: {e}"));
                        None
                    }
                },
                DecisionReply::Structured(d) => Some(d),
            };
            if let Some(v) = video.as_mut() {
                let path: Vec<[f32; 2]> = env.positions_m.iter().map(|p| [p[0], p[1]]).collect();
                let caption = format!(
                    "episode {} decision {}: {}",
                    ep.episode_id,
                    decisions,
                    decision.as_ref().map(|d| d.action.name()).unwrap_or("INVALID")
                );
                v.add_frame(
                    env.obs,
                    self.rig.layout(),
                    decision.as_ref(),
                    &path,
                    env.true_pose(),
                    &caption,
                )?;
            }
            let Some(decision) = decision else {
                invalid += 1;
                env.idle()?;
                continue;
            };
            if let Some(shadow) = shadow.as_mut() {
                let gold = shadow.gold_on(
                    env.true_pose(),
                    env.world.agent_z_m(),
                    env.obs,
                    &self.rig,
                    scene,
                    RouteGrid::for_field(grid, &field),
                    last_motion.as_ref(),
                )?;
                diagnostics.score(
                    &decision,
                    &gold,
                    self.rig.layout(),
                    &env.obs.instance,
                    scene,
                    &ep.instruction.text,
                )?;
            }
            let Ok(cmd) = ExecutorCommand::from_action(&decision.action) else {
                invalid += 1;
                env.idle()?;
                continue;
            };
            let motion = exec.execute(cmd, &mut env)?;
            if cmd == ExecutorCommand::Stop {
                break;
            }
            if motion.steps == 0 && env.steps_left() > 0 {
                env.idle()?;
            }
            history.push(decision.think.clone());
            if history.len() > 3 {
                history.remove(0);
            }
            last_motion = Some(motion);
        }
        if let (Some(v), Some(dir)) = (&video, &self.cfg.video_dir) {
            if !v.is_empty() {
                std::fs::create_dir_all(dir).map_err(|e| EnvError::Io {
                    path: dir.display().to_string(),
                    message: e.to_string(),
                })?;
                v.write_gif(&dir.join(format!("episode_{}.gif", ep.episode_id)), 80)?;
            }
        }
        let (positions, stop_called, collisions) =
            (std::mem::take(&mut env.positions_m), env.stop_called, env.collisions);
        drop(env);
        let mut record = self.finish_record(
            ctx,
            ep,
            &field,
            gt_locations,
            positions,
            stop_called,
            collisions,
            decisions,
            invalid,
        )?;
        record.grounding = shadow.is_some().then_some(diagnostics);
        record.first_invalid_reason = first_invalid;
        Ok(record)
    }

    #[allow(clippy::too_many_arguments)]
    fn finish_record(
        &self,
        ctx: &HouseContext,
        ep: &Episode,
        field: &GoalField,
        gt_locations: Option<&[[f32; 3]]>,
        positions: Vec<[f32; 3]>,
        stop_called: bool,
        collisions: u32,
        decisions: u32,
        invalid_decisions: u32,
    ) -> Result<EpisodeRecord> {
        let fail = |what: String| EnvError::Invalid(format!("episode {}: {what}", ep.episode_id));
        let goal = [ep.goal_position_m[0], ep.goal_position_m[1]];
        // The planar grid's component of the goal, where off-grid positions are snapped to (a
        // layered field snaps within its own layers and needs none).
        let goal_comp = match field {
            GoalField::Planar(_) => Some(
                ctx.grid
                    .component_of(goal)
                    .ok_or_else(|| fail(format!("goal {goal:?} is not on the navigable grid")))?,
            ),
            GoalField::Layered(_) => None,
        };
        let reference: Vec<[f32; 3]> = match gt_locations {
            Some(l) if !l.is_empty() => l.to_vec(),
            _ => ep.reference_path_m.clone(),
        };
        // Off-grid positions (sliding, noise) are snapped to the goal's component first, so every
        // metric is finite. On a multi-storey scene z is the feet height and picks the layer: a
        // point right below an upstairs goal is the walk round by the stairs away from it.
        let grid = &ctx.grid;
        let geodesic = |p: [f32; 3]| -> f32 { field.distance_snapped_m(p, grid, goal_comp).unwrap_or(f32::NAN) };
        let trace = EpisodeTrace {
            positions_m: &positions,
            stop_called,
            collisions,
            decisions,
            reference_locations_m: &reference,
        };
        let metrics = episode_metrics(&trace, &geodesic, &self.cfg.metrics).map_err(|e| fail(e.to_string()))?;
        Ok(EpisodeRecord {
            episode_id: ep.episode_id.clone(),
            scene_id: ep.scene_id.clone(),
            house_seed: ctx.seed,
            metrics,
            invalid_decisions,
            first_invalid_reason: None,
            grounding: None,
            positions_m: positions,
            reference_locations_m: reference,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn run_episode(
        &self,
        ctx: &mut HouseContext,
        renderer: &Renderer,
        obs: &mut Observation,
        scratch: &mut RenderScratch,
        ep: &Episode,
        gt_locations: Option<&[[f32; 3]]>,
        factory: &dyn PolicyFactory,
    ) -> Result<EpisodeRecord> {
        let EpisodeStart {
            field,
            ep_seed,
            mut noise_rng,
            ..
        } = self.begin_episode(ctx, ep)?;
        let start = ep.start_position_m;
        let mut policy = factory.make(ep, &self.cfg.agent, ep_seed)?;
        let render = policy.needs_observation() || self.cfg.always_render;
        let mut positions = vec![start];
        let mut collisions = 0u32;
        let mut stop_called = false;
        let mut steps = 0usize;
        while steps < self.cfg.max_steps {
            let pose = ctx.world.agent_pose();
            if render {
                // At the feet height (0 on one storey: the planar pose's bits).
                self.rig
                    .render(renderer, &ctx.world.agent_world_from_base(), obs, scratch)?;
                self.cfg
                    .depth_noise
                    .apply_to_observation(&self.rig, obs, &mut noise_rng)?;
            }
            let input = StepInput {
                episode: ep,
                step: steps,
                pose,
                observation: render.then_some(&*obs),
                rig: &self.rig,
                oracle: Oracle {
                    scene: &ctx.scene,
                    grid: &ctx.grid,
                    goal_field: &field,
                    agent_z_m: ctx.world.agent_z_m(),
                },
            };
            let action = policy.act(&input)?;
            steps += 1;
            if action == PrimitiveAction::Stop {
                stop_called = true;
                positions.push(*positions.last().expect("non-empty"));
                break;
            }
            let out = ctx.world.step_primitive(action);
            collisions += out.collided as u32;
            let p = ctx.world.agent_pose();
            // z: the feet height in a multi-storey world, the episode's (planar) z otherwise
            let z = match ctx.layered {
                Some(_) => ctx.world.agent_z_m(),
                None => start[2],
            };
            positions.push([p.x_m, p.y_m, z]);
        }
        let decisions = policy.decisions();
        self.finish_record(
            ctx,
            ep,
            &field,
            gt_locations,
            positions,
            stop_called,
            collisions,
            decisions,
            0,
        )
    }
}

/// The common start of an episode run (see `Evaluator::begin_episode`).
struct EpisodeStart {
    goal: [f32; 2],
    field: GoalField,
    ep_seed: u64,
    noise_rng: Pcg64Mcg,
}

/// How episodes are grouped by scene: a generated house, or a mesh file of the scene dir.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum SceneKey {
    House(u64),
    File(String),
}

/// The generated-house seed of an episode, from `house_seed` or its `scene_id`.
pub fn episode_house_seed(ep: &Episode) -> Result<u64> {
    // both given and different, or a house_seed beside a scene_id that names no generated house (a mesh,
    // a typo): which scene is meant cannot be told
    if let Some(s) = ep.house_seed {
        match house_seed_of_scene_id(&ep.scene_id) {
            Some(from_id) if from_id != s => {
                return Err(EnvError::Invalid(format!(
                    "episode {}: scene `{}` names house {from_id} but house_seed is {s}",
                    ep.episode_id, ep.scene_id
                )));
            }
            None => {
                return Err(EnvError::Invalid(format!(
                    "episode {}: house_seed is {s} but scene `{}` is not `gvln/house_{s}` (a generated house's \
                     scene_id names its seed)",
                    ep.episode_id, ep.scene_id
                )));
            }
            Some(_) => {}
        }
    }
    ep.house_seed
        .or_else(|| house_seed_of_scene_id(&ep.scene_id))
        .ok_or_else(|| {
            EnvError::Invalid(format!(
                "episode {}: scene `{}` is not a generated gvln house (mesh scenes need a scene dir: --scene-dir)",
                ep.episode_id, ep.scene_id
            ))
        })
}

fn hash_str(s: &str) -> u64 {
    // FNV-1a: stable across runs and platforms, unlike std's RandomState.
    s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::InstructionStyle;
    use crate::policy::BuiltinPolicy;
    use crate::task::{EpisodeGenConfig, EpisodeGenerator, Split};

    fn episodes(n: usize) -> EpisodeSet {
        let gen = EpisodeGenerator::new(EpisodeGenConfig {
            episodes_per_house: 4,
            ..Default::default()
        })
        .unwrap();
        gen.generate(Split::ValUnseen, n, InstructionStyle::R2r, 0).unwrap()
    }

    #[test]
    fn shortest_path_oracle_succeeds_and_metrics_agree() {
        let set = episodes(16);
        let ev = Evaluator::new(EvalConfig::default()).unwrap();
        let report = ev.run(&set, &BuiltinPolicy::ShortestPath, None).unwrap();
        println!("{}", report.summary.table("shortest-path"));
        assert!(report.summary.sr >= 0.95, "SR {}", report.summary.sr);
        assert!(report.summary.spl >= 0.85, "SPL {}", report.summary.spl);
        for r in &report.records {
            // the oracle's path length is close to the geodesic (turning in place adds nothing)
            if r.metrics.success {
                assert!(
                    r.metrics.tl_m <= r.metrics.d0_m * 1.25 + 0.5,
                    "{} vs {}",
                    r.metrics.tl_m,
                    r.metrics.d0_m
                );
            }
            assert!(r.metrics.ndtw > 0.5 && r.metrics.ndtw <= 1.0);
            assert_eq!(r.positions_m.len(), r.metrics.steps as usize + 1);
        }
    }

    /// Episodes that cannot belong to the house the evaluator builds are errors naming the episode,
    /// not runs in another house: a start outside the scene, a start off the navigable grid, and a
    /// file made for another storey count.
    #[test]
    fn episodes_of_another_house_are_errors() {
        let set = episodes(1);
        let ev = Evaluator::new(EvalConfig::default()).unwrap();
        let run = |edit: &dyn Fn(&mut Episode)| {
            let mut s = set.clone();
            edit(&mut s.episodes[0]);
            ev.run(&s, &BuiltinPolicy::ShortestPath, None)
                .map(|_| ())
                .unwrap_err()
                .to_string()
        };
        let id = set.episodes[0].episode_id.clone();
        let e = run(&|ep| ep.start_position_m = [1e30, 0.0, 0.0]);
        assert!(e.contains(&id) && e.contains("outside the scene's bounds"), "{e}");
        let e = run(&|ep| ep.start_position_m = [0.01, 0.01, 0.0]);
        assert!(e.contains("not on the navigable grid"), "{e}");
        let e = run(&|ep| ep.scene_id = "gvln/house_0000001".into());
        assert!(e.contains("names house 1 but house_seed is"), "{e}");
        // a scene id that names no generated house beside a house_seed: not silently the seed's house,
        // and not a mesh to load from a scene dir either
        for bad in ["gvln/house_xyz", "gvln/house_-5", "mp3d/abc/abc.glb"] {
            let e = run(&|ep| ep.scene_id = bad.into());
            assert!(
                e.contains(&format!("but scene `{bad}` is not `gvln/house_")),
                "{bad}: {e}"
            );
            let with_dir = Evaluator::new(EvalConfig {
                scene_dir: Some(std::env::temp_dir()),
                ..EvalConfig::default()
            })
            .unwrap();
            let mut s = set.clone();
            s.episodes[0].scene_id = bad.into();
            let e = with_dir
                .run(&s, &BuiltinPolicy::ShortestPath, None)
                .unwrap_err()
                .to_string();
            assert!(e.contains("is not `gvln/house_"), "{bad} with a scene dir: {e}");
        }
        // a mesh scene id may not leave the scene dir
        let with_dir = Evaluator::new(EvalConfig {
            scene_dir: Some(std::env::temp_dir()),
            ..EvalConfig::default()
        })
        .unwrap();
        for bad in ["../../mesh/ok.glb", "/etc/passwd", "./a.glb"] {
            let mut s = set.clone();
            s.episodes[0].scene_id = bad.into();
            s.episodes[0].house_seed = None;
            let e = with_dir
                .run(&s, &BuiltinPolicy::ShortestPath, None)
                .unwrap_err()
                .to_string();
            assert!(e.contains("must be a relative path inside the scene dir"), "{bad}: {e}");
        }
        let e = run(&|ep| ep.house_storeys = Some(2));
        assert!(e.contains("2 storey(s)") && e.contains("--storeys 2"), "{e}");
        assert_eq!(set.episodes[0].house_storeys, Some(1));
        ev.run(&set, &BuiltinPolicy::ShortestPath, None).unwrap();
    }

    /// More episodes than the split's houses can hold is an error before anything is allocated.
    #[test]
    fn impossible_episode_counts_are_errors() {
        let gen = EpisodeGenerator::new(EpisodeGenConfig::default()).unwrap();
        for count in [usize::MAX, 200 * 5 + 1] {
            let e = gen
                .generate(Split::ValUnseen, count, InstructionStyle::R2r, 0)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("has 200 houses of at most 5 episodes each (1000)"),
                "{count}: {e}"
            );
        }
    }

    #[test]
    fn results_do_not_depend_on_thread_count() {
        let set = episodes(8);
        let ev = Evaluator::new(EvalConfig {
            seed: 3,
            ..Default::default()
        })
        .unwrap();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| ev.run(&set, &BuiltinPolicy::Random, None).unwrap())
        };
        let (a, b) = (run(1), run(2));
        assert_eq!(a.records, b.records);
    }

    /// The whole decision pipeline (oracle text -> parse -> executor -> metrics) succeeds on most
    /// episodes with clean and with D435 depth (issue 5's regression test; the full 200-episode
    /// figures are a release run).
    #[test]
    fn pixel_oracle_succeeds_with_clean_and_d435_depth() {
        let set = episodes(6);
        let oracle = crate::policy::PixelOracleFactory::default();
        for noise in [DepthNoise::None, DepthNoise::d435()] {
            let ev = Evaluator::new(EvalConfig {
                depth_noise: noise,
                ..Default::default()
            })
            .unwrap();
            let report = ev.run_decisions(&set, &oracle, None).unwrap();
            println!("{}", report.summary.table(&format!("pixel-oracle {noise:?}")));
            assert!(report.summary.sr >= 0.8, "{noise:?}: SR {}", report.summary.sr);
            assert_eq!(report.invalid_decisions, 0.0, "oracle text always parses");
            assert!(report.summary.decisions >= 2.0 && report.summary.decisions < report.summary.steps);
        }
    }

    /// A policy whose replies never parse: every decision is invalid, each consumes one idle
    /// step, the episode ends at the step budget as a failure, and nothing panics.
    #[test]
    fn unparseable_replies_are_invalid_decisions() {
        struct Garbage;
        impl crate::policy::DecisionPolicy for Garbage {
            fn decide(&mut self, _: &DecisionInput) -> Result<DecisionReply> {
                Ok(DecisionReply::Text("MOVE to the sofa please".into()))
            }
        }
        struct Factory;
        impl DecisionPolicyFactory for Factory {
            fn name(&self) -> String {
                "garbage".into()
            }
            fn make(&self, _: &Episode, _: &AgentConfig, _: u64) -> Result<Box<dyn crate::policy::DecisionPolicy>> {
                Ok(Box::new(Garbage))
            }
        }
        let set = episodes(2);
        let ev = Evaluator::new(EvalConfig {
            max_steps: 20,
            ..Default::default()
        })
        .unwrap();
        let report = ev.run_decisions(&set, &Factory, None).unwrap();
        for r in &report.records {
            assert_eq!(
                (r.metrics.steps, r.metrics.decisions, r.invalid_decisions),
                (20, 20, 20)
            );
            assert!(!r.metrics.success && !r.metrics.stop_called && r.metrics.tl_m == 0.0);
            // the parser's own verdict on the first reply is kept
            let want = format!("decision 1: {}", parse_decision("MOVE to the sofa please").unwrap_err());
            assert_eq!(r.first_invalid_reason.as_deref(), Some(want.as_str()));
        }
        assert_eq!(report.invalid_decisions, 20.0);
    }

    /// Depth and odometry noise are seeded per episode: same bits on 1 and 2 threads, and the noisy
    /// pose really changes trajectories.
    #[test]
    fn noisy_decision_runs_are_deterministic() {
        let set = episodes(4);
        let oracle = crate::policy::PixelOracleFactory::default();
        let cfg = |pose| EvalConfig {
            depth_noise: DepthNoise::d435(),
            executor: ExecutorConfig {
                pose,
                ..Default::default()
            },
            seed: 11,
            ..Default::default()
        };
        let ev = Evaluator::new(cfg(crate::executor::PoseSource::NoisyOdometry)).unwrap();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| ev.run_decisions(&set, &oracle, None).unwrap())
        };
        let (a, b) = (run(1), run(2));
        assert_eq!(a.records, b.records);
        let gt = Evaluator::new(cfg(crate::executor::PoseSource::Gt))
            .unwrap()
            .run_decisions(&set, &oracle, None)
            .unwrap();
        assert_ne!(a.records, gt.records, "odometry noise must change something");
    }

    #[test]
    fn baselines_are_worse_than_the_oracle() {
        let set = episodes(8);
        let ev = Evaluator::new(EvalConfig::default()).unwrap();
        let oracle = ev.run(&set, &BuiltinPolicy::ShortestPath, None).unwrap().summary;
        for p in [BuiltinPolicy::Random, BuiltinPolicy::Forward] {
            let s = ev.run(&set, &p, None).unwrap().summary;
            assert!(s.sr < oracle.sr && s.ne_m > oracle.ne_m, "{:?}: {s:?}", p);
        }
    }
}
