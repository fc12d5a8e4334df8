//! [`NavEnvConfig`] and [`RewardConfig`]: plain-data configuration of the RL environments, and
//! [`ResolvedNavConfig`], the derived values (presets looked up), kept apart so the user's config is
//! never rewritten.

use serde::{Deserialize, Serialize};

use gvln_sim::render::CameraSpec;
use gvln_sim::robot::AgentConfig;
use gvln_sim::sensor::{CameraMount, CameraRig, DepthNoise, MountedCamera, PRESET_CAMERA_HEIGHT_M};

use crate::episode::InstructionStyle;
use crate::error::{EnvError, Result};
use crate::metrics::MetricsConfig;
use crate::task::{EpisodeGenConfig, Split};
use gvln_scenes::HouseSpec;

/// VLN-CE-style reward shaping (habitat's `NavRLEnv`, which VLN-CE's RL baselines use):
///
/// ```text
/// r_t = progress_weight · (d_{t-1} - d_t) + slack_per_step + [STOP and d_t < success_distance_m] · success_bonus
/// ```
///
/// where `d_t` is the geodesic distance (metres) from the agent to the goal after step `t`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Weight of the geodesic progress term, per metre (default 1.0).
    pub progress_weight: f32,
    /// Bonus for calling STOP within the success distance (default 2.5).
    pub success_bonus: f32,
    /// Added every step (default -0.01).
    pub slack_per_step: f32,
}

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            progress_weight: 1.0,
            success_bonus: 2.5,
            slack_per_step: -0.01,
        }
    }
}

/// Most instruction tokens an observation may hold ([`NavEnvConfig::max_instruction_tokens`];
/// RxR-CE's longest instructions are about 400 words).
pub const MAX_INSTRUCTION_TOKENS: usize = 8192;

/// Configuration of [`crate::rl::NavEnv`] and [`crate::rl::PointNavEnv`]. Plain data: check it with
/// [`NavEnvConfig::validate`]; derived values live in [`ResolvedNavConfig`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavEnvConfig {
    /// Task preset: `r2r_ce` (15° turns, 0.1 m agent, sliding, R2R-style instructions) or `rxr_ce`
    /// (30° turns, 0.18 m agent, no sliding, RxR-style instructions).
    pub task: String,
    /// Camera rig preset of `NavEnv` (`groundingvln`, `vlm_ce`, `r2r_ce`). `PointNavEnv` ignores
    /// it and uses its own depth camera ([`PointNavEnvConfig`]).
    pub rig: String,
    /// Depth noise preset: `none` or `d435`.
    pub depth_noise: String,
    /// Split the episodes come from: `train`, `val_seen`, `val_unseen`, `test`.
    pub split: String,
    /// Step limit; reaching it truncates the episode (VLN-CE: 500).
    pub max_episode_steps: usize,
    /// Reward shaping weights.
    pub reward: RewardConfig,
    /// Length of the padded instruction-token observation; `None` = 200 for `r2r_ce` (VLN-CE's
    /// R2R files), 400 for `rxr_ce`. An instruction with more tokens is an error, never cut.
    pub max_instruction_tokens: Option<usize>,
    /// Base seed: episodes are drawn from `(seed, env_id, episode_index)`; `reset(Some(s))`
    /// replaces it.
    pub seed: u64,
    /// Use only the first `houses` houses of the split (`None` = the whole split). Small values
    /// make the house cache hit (building a house and its episodes costs tens of ms).
    pub houses: Option<u64>,
    /// Houses kept built per environment (least recently used evicted), at least 1; the envs of a
    /// [`crate::rl::VecEnv`] share one cache of `house_cache_size * num_envs` houses.
    pub house_cache_size: usize,
    /// Episodes generated per house.
    pub episodes_per_house: usize,
    /// Training houses whose instructions form the vocabulary (words outside it encode as `<unk>`).
    pub vocab_houses: usize,
    /// Success distance on the geodesic distance to the goal, metres (VLN-CE: 3.0).
    pub success_distance_m: f32,
    /// Storeys of the generated houses, 1 or 2 (docs/storeys.md). On 2, geodesics and rewards use
    /// the layered grid and an episode may start upstairs.
    pub storeys: u32,
    /// Share of episodes starting and ending on different floors in two-storey houses, in [0, 1].
    pub cross_floor_fraction: f64,
}

impl Default for NavEnvConfig {
    fn default() -> Self {
        NavEnvConfig {
            task: "r2r_ce".into(),
            rig: "groundingvln".into(),
            depth_noise: "none".into(),
            split: "train".into(),
            max_episode_steps: 500,
            reward: RewardConfig::default(),
            max_instruction_tokens: None,
            seed: 0,
            houses: None,
            house_cache_size: 4,
            episodes_per_house: 5,
            vocab_houses: 8,
            success_distance_m: 3.0,
            storeys: 1,
            cross_floor_fraction: 0.5,
        }
    }
}

/// Configuration of [`crate::rl::PointNavEnv`]: the shared task settings plus its depth camera
/// (one forward camera at the preset height, level).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PointNavEnvConfig {
    /// Task settings (`rig` and `max_instruction_tokens` are not used).
    pub nav: NavEnvConfig,
    /// Depth image width, pixels (default 128).
    pub depth_width_px: u32,
    /// Depth image height, pixels (default 128).
    pub depth_height_px: u32,
    /// Horizontal field of view of the depth camera, radians (default π/2).
    pub depth_hfov_rad: f32,
    /// Far clip of the depth camera, metres (default 10).
    pub depth_far_m: f32,
}

impl Default for PointNavEnvConfig {
    fn default() -> Self {
        PointNavEnvConfig {
            nav: NavEnvConfig::default(),
            depth_width_px: 128,
            depth_height_px: 128,
            depth_hfov_rad: std::f32::consts::FRAC_PI_2,
            depth_far_m: 10.0,
        }
    }
}

/// Values derived from a [`NavEnvConfig`] (presets resolved).
#[derive(Clone, Debug)]
pub struct ResolvedNavConfig {
    /// Agent preset of `task`.
    pub agent: AgentConfig,
    /// Instruction style of `task`.
    pub style: InstructionStyle,
    /// The camera rig.
    pub rig: CameraRig,
    /// The depth noise model.
    pub depth_noise: DepthNoise,
    /// The split.
    pub split: Split,
    /// Instruction-token observation length.
    pub max_instruction_tokens: usize,
    /// Episode generation settings.
    pub gen: EpisodeGenConfig,
    /// Houses drawn from.
    pub houses: u64,
    /// Metric settings.
    pub metrics: MetricsConfig,
}

fn config_err(field: &str, reason: String) -> EnvError {
    EnvError::Config {
        field: field.into(),
        reason,
    }
}

impl NavEnvConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        self.resolve().map(|_| ())
    }

    /// Check the config and derive the presets.
    pub fn resolve(&self) -> Result<ResolvedNavConfig> {
        let (agent, style, default_tokens) = match self.task.as_str() {
            "r2r_ce" => (AgentConfig::r2r_ce(), InstructionStyle::R2r, 200),
            "rxr_ce" => (AgentConfig::rxr_ce(), InstructionStyle::Rxr, 400),
            t => {
                return Err(config_err(
                    "task",
                    format!("unknown task preset {t:?}; expected r2r_ce or rxr_ce"),
                ))
            }
        };
        let rig = CameraRig::preset(&self.rig).map_err(|e| config_err("rig", e.to_string()))?;
        let depth_noise =
            DepthNoise::preset(&self.depth_noise).map_err(|e| config_err("depth_noise", e.to_string()))?;
        let split = Split::parse(&self.split)?;
        if self.max_episode_steps == 0 {
            return Err(config_err("max_episode_steps", "must be > 0".into()));
        }
        let r = &self.reward;
        for (name, v) in [
            ("reward.progress_weight", r.progress_weight),
            ("reward.success_bonus", r.success_bonus),
            ("reward.slack_per_step", r.slack_per_step),
        ] {
            if !v.is_finite() {
                return Err(config_err(name, format!("must be finite, found {v}")));
            }
        }
        let max_instruction_tokens = self.max_instruction_tokens.unwrap_or(default_tokens);
        // every env keeps a buffer of this many ids per observation: bounded so that a typo fails
        // here rather than aborting the process on the allocation
        if !(1..=MAX_INSTRUCTION_TOKENS).contains(&max_instruction_tokens) {
            return Err(config_err(
                "max_instruction_tokens",
                format!("must be in 1..={MAX_INSTRUCTION_TOKENS}, found {max_instruction_tokens}"),
            ));
        }
        if self.house_cache_size == 0 {
            return Err(config_err("house_cache_size", "must be >= 1".into()));
        }
        if self.vocab_houses == 0 {
            return Err(config_err("vocab_houses", "must be >= 1".into()));
        }
        if !(1..=2).contains(&self.storeys) {
            return Err(config_err("storeys", format!("must be 1 or 2, found {}", self.storeys)));
        }
        let gen = EpisodeGenConfig {
            agent: agent.clone(),
            episodes_per_house: self.episodes_per_house,
            goal_radius_m: self.success_distance_m,
            house: HouseSpec {
                storeys: self.storeys,
                ..HouseSpec::default()
            },
            cross_floor_fraction: self.cross_floor_fraction,
            ..Default::default()
        };
        gen.validate().map_err(|e| match e {
            EnvError::Config { field, reason } if field == "goal_radius_m" => config_err("success_distance_m", reason),
            e => e,
        })?;
        // the vocabulary is built from these houses' episodes up front
        if self.vocab_houses as u64 > gen.train_houses {
            return Err(config_err(
                "vocab_houses",
                format!(
                    "must be in 1..={} (the training houses), found {}",
                    gen.train_houses, self.vocab_houses
                ),
            ));
        }
        let in_split = match split {
            Split::Train | Split::ValSeen => gen.train_houses,
            Split::ValUnseen => gen.val_unseen_houses,
            Split::Test => gen.test_houses,
        };
        let houses = match self.houses {
            None => in_split,
            Some(h) if h >= 1 && h <= in_split => h,
            Some(h) => {
                return Err(config_err(
                    "houses",
                    format!("must be in 1..={in_split} for split {split}, found {h}"),
                ))
            }
        };
        let metrics = MetricsConfig {
            success_distance_m: self.success_distance_m,
            ..Default::default()
        };
        metrics.validate()?;
        Ok(ResolvedNavConfig {
            agent,
            style,
            rig,
            depth_noise,
            split,
            max_instruction_tokens,
            gen,
            houses,
            metrics,
        })
    }
}

impl PointNavEnvConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        self.resolve().map(|_| ())
    }

    /// Check the config and derive the presets; the rig is the single depth camera.
    pub fn resolve(&self) -> Result<ResolvedNavConfig> {
        let mut r = self.nav.resolve()?;
        let spec = CameraSpec::from_hfov(
            self.depth_width_px,
            self.depth_height_px,
            self.depth_hfov_rad,
            0.05,
            self.depth_far_m,
        )
        .map_err(|e| {
            config_err(
                "depth_width_px/depth_height_px/depth_hfov_rad/depth_far_m",
                e.to_string(),
            )
        })?;
        let mount = CameraMount {
            yaw_rad: 0.0,
            pitch_down_rad: 0.0,
            height_m: PRESET_CAMERA_HEIGHT_M,
            forward_m: 0.0,
        };
        r.rig = CameraRig::new(vec![MountedCamera::new("depth", mount, spec)?])?;
        r.max_instruction_tokens = 0;
        Ok(r)
    }
}

/// Configuration of [`crate::rl::PixelGoalEnv`] and [`crate::rl::GroundedEnv`]: the task settings
/// (`rig` is the stitched rig the high-level policy sees, `max_episode_steps` the PRIMITIVE step
/// budget, as in the evaluator) plus the low-level executor.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PixelGoalEnvConfig {
    /// Task settings.
    pub nav: NavEnvConfig,
    /// The executor turning a decision into primitive actions.
    pub executor: crate::executor::ExecutorConfig,
}

impl PixelGoalEnvConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        self.resolve().map(|_| ())
    }

    /// Check the config and derive the presets.
    pub fn resolve(&self) -> Result<ResolvedNavConfig> {
        self.executor.validate()?;
        self.nav.resolve()
    }
}

/// Configuration of [`crate::rl::GroundedEnv`] (and of live GEAR anchors): the task, the
/// executor, the GEAR constants, the motion-check tolerances and the pixel oracle that supplies the
/// gold decision at every state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroundedEnvConfig {
    /// Task settings.
    pub nav: NavEnvConfig,
    /// The executor turning a decision into primitive actions.
    pub executor: crate::executor::ExecutorConfig,
    /// GEAR constants (paper defaults).
    pub gear: crate::gear::GearConfig,
    /// Tolerances of the P_motion check.
    pub motion_tolerances: crate::protocol::MotionTolerances,
    /// The pixel oracle (the gold decision of each anchor); by default with
    /// [`front_panel_moves`](crate::policy::PixelOracleConfig::front_panel_moves), so that GEAR never
    /// scores the gold itself as a hallucination. A deserialized `oracle` object that does not set
    /// `front_panel_moves` keeps it on too (the oracle's own default, for the evaluation, is off).
    #[serde(deserialize_with = "grounded_oracle")]
    pub oracle: crate::policy::PixelOracleConfig,
}

/// The `oracle` of a grounded config: `front_panel_moves` defaults to on.
fn grounded_oracle<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<crate::policy::PixelOracleConfig, D::Error> {
    let mut v = serde_json::Value::deserialize(d)?;
    if let Some(m) = v.as_object_mut() {
        m.entry("front_panel_moves").or_insert(true.into());
    }
    serde_json::from_value(v).map_err(serde::de::Error::custom)
}

impl Default for GroundedEnvConfig {
    fn default() -> Self {
        GroundedEnvConfig {
            nav: NavEnvConfig::default(),
            executor: crate::executor::ExecutorConfig::default(),
            gear: crate::gear::GearConfig::default(),
            motion_tolerances: crate::protocol::MotionTolerances::default(),
            oracle: crate::policy::PixelOracleConfig {
                front_panel_moves: true,
                ..Default::default()
            },
        }
    }
}

impl GroundedEnvConfig {
    /// The pixel-goal part.
    pub fn pixel_goal(&self) -> PixelGoalEnvConfig {
        PixelGoalEnvConfig {
            nav: self.nav.clone(),
            executor: self.executor.clone(),
        }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        self.gear.validate().map_err(|e| match e {
            EnvError::Invalid(reason) => config_err("gear", reason),
            e => e,
        })?;
        self.pixel_goal().validate()
    }
}
