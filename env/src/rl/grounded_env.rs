//! [`GroundedEnv`]: the action is the model's text; the env parses it under the strict protocol,
//! scores it with GEAR at the live state, and executes it.

use std::sync::Arc;

use crate::error::{EnvError, Result};
use crate::executor::ExecutorCommand;
use crate::gear::{Anchor, RewardBreakdown};
use crate::policy::{PixelOracle, RouteGrid};
use crate::protocol::{parse_decision, Action, Decision, MotionSummary, MAX_CONTEXT_IMAGES, MAX_HISTORY_TURNS};
use crate::rl::live_anchor::{instance_categories, GearScore, InvalidReason};
use crate::rl::{
    BatchEnv, EnvStatus, GroundedEnvConfig, HouseCache, LiveAnchor, ObsSlot, ObsSpec, PixelGoalEnv, StepResult,
};

/// Grounded navigation: each step takes one raw model output (`<think>…</think>` + JSON, the
/// protocol of [`crate::protocol::parse_decision`]).
///
/// * A valid output is scored by GEAR at the current state — the anchor is the live stitched
///   observation and true pose, its gold decision the pixel oracle's
///   ([`Anchor::from_live`], the anchor's goal map, [`crate::gear::score_decision`]) — and then
///   executed by the low-level executor ([`PixelGoalEnv`]). The reward is the GEAR total R_t.
/// * A malformed output gets R_invalid = −1, moves nothing and consumes one idle primitive step
///   (so an episode of garbage still ends at the step budget); the reason is kept
///   ([`GroundedEnv::last_score`]). It never raises.
///
/// The anchor of a state is built once, on the first valid output there, and reused (so the
/// oracle, which tracks progress, is queried once per state).
pub struct GroundedEnv {
    cfg: GroundedEnvConfig,
    inner: PixelGoalEnv,
    oracle: Option<PixelOracle>,
    categories: Option<(u64, Arc<Vec<Option<String>>>)>,
    here: Option<LiveAnchor>,
    history: Vec<String>,
    /// The stitched RGB of the last (up to 3) states where a valid output was executed: the
    /// context images of the next prompt, paired with `history`.
    context: std::collections::VecDeque<Arc<Vec<u8>>>,
    previous_reasoning: Option<String>,
    last_score: Option<GearScore>,
}

impl GroundedEnv {
    /// An environment with id `env_id` and its own house cache.
    pub fn new(cfg: GroundedEnvConfig, env_id: u64) -> Result<Self> {
        let cache = Arc::new(HouseCache::new(cfg.nav.house_cache_size));
        Self::with_shared(cfg, env_id, cache)
    }

    /// Like [`GroundedEnv::new`], taking houses from `cache` (shared only by envs of one config).
    pub fn with_shared(cfg: GroundedEnvConfig, env_id: u64, cache: Arc<HouseCache>) -> Result<Self> {
        cfg.validate()?;
        let inner = PixelGoalEnv::with_shared(cfg.pixel_goal(), env_id, cache)?;
        Ok(GroundedEnv {
            cfg,
            inner,
            oracle: None,
            categories: None,
            here: None,
            history: Vec::new(),
            context: std::collections::VecDeque::new(),
            previous_reasoning: None,
            last_score: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &GroundedEnvConfig {
        &self.cfg
    }

    /// The pixel-goal env underneath (episode, metrics, executed motion).
    pub fn inner(&self) -> &PixelGoalEnv {
        &self.inner
    }

    /// The score of the last step's output (`None` after a reset).
    pub fn last_score(&self) -> Option<&GearScore> {
        self.last_score.as_ref()
    }

    /// Start the next episode; see [`PixelGoalEnv::reset`].
    pub fn reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()> {
        self.here = None;
        self.history.clear();
        self.context.clear();
        self.previous_reasoning = None;
        self.last_score = None;
        self.oracle = None;
        self.inner.reset(seed, out)?;
        let ep = self.inner.episode().expect("reset");
        self.oracle = Some(PixelOracle::new(ep, self.cfg.oracle.clone())?);
        let house = self.inner.house().expect("reset");
        if self.categories.as_ref().is_none_or(|(i, _)| *i != house.index) {
            self.categories = Some((house.index, instance_categories(&house.ctx.scene)));
        }
        Ok(())
    }

    /// The GEAR anchor of the current state (built on first use): live observation, true pose,
    /// the episode's reference path and the pixel oracle's gold decision there.
    pub fn anchor_here(&mut self) -> Result<&LiveAnchor> {
        if self.here.is_none() {
            let a = self.build_anchor()?;
            self.here = Some(a);
        }
        Ok(self.here.as_ref().expect("built"))
    }

    fn build_anchor(&mut self) -> Result<LiveAnchor> {
        let inner = &self.inner;
        let (Some(oracle), Some(house), Some(pose), Some(ep)) =
            (self.oracle.as_mut(), inner.house(), inner.true_pose(), inner.episode())
        else {
            return Err(EnvError::Invalid("no episode: call reset first".into()));
        };
        let rig = &inner.resolved().rig;
        let obs = inner.observation();
        let last = inner.last_motion();
        let nav = match &house.ctx.layered {
            Some(l) => RouteGrid::Layered(l),
            None => RouteGrid::Planar(&house.ctx.grid),
        };
        let feet_z_m = inner.true_z_m().unwrap_or(0.0);
        // the state a retry starts from (retries happen with front-panel targets only)
        let before = self.cfg.oracle.front_panel_moves.then(|| oracle.clone());
        let gold = oracle.gold_on(pose, feet_z_m, obs, rig, &house.ctx.scene, nav, last)?;
        let recent = last.map(|m| MotionSummary {
            distance_m: f64::from(m.distance_m),
            heading_change_rad: f64::from(m.heading_change_rad),
            collisions: m.collisions,
        });
        let categories = self
            .categories
            .as_ref()
            .map(|(_, c)| c.clone())
            .unwrap_or_else(|| instance_categories(&house.ctx.scene));
        // Multi-storey houses: the staircase support surface (one storey: the planar default).
        let support = if house.ctx.world.physics.storeys.is_some() {
            crate::gear::SupportParams::stairs_for_rig(rig)?
        } else {
            crate::gear::SupportParams::default()
        };
        let live = |gold: Decision| -> Result<LiveAnchor> {
            let anchor = Anchor::from_live(
                pose,
                obs.clone(),
                rig.clone(),
                &ep.reference_path_m,
                &gold,
                self.previous_reasoning.clone(),
                recent,
            )?
            .with_feet_z(feet_z_m);
            LiveAnchor::with_support(
                anchor_id(&ep.episode_id, inner.decisions()),
                anchor,
                Some(gold),
                categories.clone(),
                Some(ep.instruction.text.clone()),
                ep.instruction.subtasks.iter().map(|s| s.text.clone()).collect(),
                self.history.clone(),
                &self.cfg.gear,
                &support,
            )
        };
        let mut here = live(gold)?;
        // The oracle aims at route points, GEAR scores cells: a front-panel gold MOVE on the
        // panel's edge, or in a cell that also holds a wall's foot or floor the view does not
        // connect to the agent, would score R_goal = −1 (and the last an h_t). Such a gold is
        // decided again from the oracle's state before, with targets only in cells this map
        // retains (valid, Q ≥ retain_q_min), else only in valid ones. A retry stands only when its
        // target's cell, on the map rebuilt around it, is retained (resp. valid); otherwise, or if
        // it turns, stops or errs, the first answer stays. (With whole-view targets, the user's
        // choice, side-panel MOVEs are what was asked for and are not retried.)
        let unretained_move = match here.gold.as_ref().map(|g| &g.action) {
            Some(Action::Move { target }) => here.map_note.is_none() && !here.map.retains(target.point, &self.cfg.gear),
            _ => false,
        };
        if let Some(before) = before.filter(|_| unretained_move) {
            for q_min in [self.cfg.gear.retain_q_min, 0.0] {
                let mut again = before.clone();
                let scene = &house.ctx.scene;
                let Ok(d) = again.gold_on_within((&here.map, q_min), pose, feet_z_m, obs, rig, scene, nav, last) else {
                    break;
                };
                let point = match &d.action {
                    Action::Move { target } => target.point,
                    _ => continue,
                };
                let Ok(next) = live(d) else { break };
                if next.map_note.is_none() && next.map.allows(point, q_min) {
                    *oracle = again;
                    here = next;
                    break;
                }
            }
        }
        here.with_context_images(self.context.iter().cloned().collect())
    }

    /// Parse, score and execute one output (type docs); write the new observation. The reward is
    /// the GEAR total. Errors only on call-order mistakes (before reset, after the episode ended).
    pub fn step(&mut self, text: &str, out: ObsSlot<'_>) -> Result<StepResult> {
        if self.inner.is_done() || self.inner.episode().is_none() {
            // Let the inner env name the call-order error.
            return self.inner.step_idle(out);
        }
        match parse_decision(text) {
            Err(e) => {
                let mut r = self.inner.step_idle(out)?;
                let breakdown = invalid_breakdown();
                r.reward = breakdown.total as f32;
                self.last_score = Some(GearScore {
                    breakdown,
                    invalid_reason: Some(InvalidReason {
                        code: e.code().into(),
                        message: e.to_string(),
                    }),
                    anchor_retained: None,
                });
                Ok(r)
            }
            Ok(d) => {
                let (cfg, tol) = (self.cfg.gear.clone(), self.cfg.motion_tolerances);
                let here = self.anchor_here()?;
                let breakdown = here.score_decision(&d, &cfg, &tol);
                let retained = here.retained(&cfg);
                let cmd = ExecutorCommand::from_action(&d.action)?;
                let mut r = self.inner.step(cmd, out)?;
                r.reward = breakdown.total as f32;
                self.last_score = Some(GearScore {
                    breakdown,
                    invalid_reason: None,
                    anchor_retained: Some(retained),
                });
                // this state's image joins the context only after its own prompt was built; the
                // anchor of the state just left is dropped, so its frame is moved, not copied
                let here = self.here.take().expect("built above");
                self.history.push(text.to_string());
                self.context.push_back(Arc::new(here.anchor.obs.rgb));
                if self.history.len() > MAX_HISTORY_TURNS {
                    self.history.remove(0);
                }
                if self.context.len() > MAX_CONTEXT_IMAGES {
                    self.context.pop_front();
                }
                self.previous_reasoning = Some(d.think);
                Ok(r)
            }
        }
    }
}

/// A GEAR-set-safe id (`[A-Za-z0-9_.-]`) of decision `decision` of episode `episode_id`.
fn anchor_id(episode_id: &str, decision: u32) -> String {
    let ep: String = episode_id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_.-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("ep{ep}.d{decision}")
}

/// R_invalid's breakdown, as [`crate::gear::score_output`] returns it for a malformed output
/// (computed once: it does not depend on the anchor).
fn invalid_breakdown() -> RewardBreakdown {
    static INVALID: std::sync::OnceLock<RewardBreakdown> = std::sync::OnceLock::new();
    INVALID
        .get_or_init(|| {
            let cfg = crate::gear::GearConfig::default();
            let map = crate::gear::GoalMap::build(&cfg, |_, _| crate::gear::PointScore::INVALID);
            let anchor = crate::gear::RewardAnchor {
                gold_action: crate::protocol::Action::Stop,
                gold_subtask: String::new(),
                teacher_labels: Vec::new(),
                previous_reasoning: None,
                recent_motion: None,
                front_x: [0, 0],
            };
            crate::gear::score_output("", &anchor, &map, &|_, _| false, &Default::default(), &cfg)
        })
        .clone()
}

impl BatchEnv for GroundedEnv {
    type Action = String;
    fn batch_obs_spec(&self) -> ObsSpec {
        self.inner.batch_obs_spec()
    }
    fn batch_reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()> {
        self.reset(seed, out)
    }
    fn batch_step(&mut self, action: &String, out: ObsSlot<'_>) -> Result<StepResult> {
        self.step(action, out)
    }
    fn check_action(_i: usize, _action: &String) -> Result<()> {
        // Any text is an action: a malformed one is an invalid decision, not an error.
        Ok(())
    }
    fn status(&self) -> EnvStatus {
        self.inner.status()
    }
}
