//! [`RlEnv`]: what [`crate::rl::VecEnv`] needs of an environment, with [`ObsSpec`], [`ObsSlot`] and
//! [`StepResult`].

use crate::error::Result;
use crate::rl::NavEnv;

/// Shapes of one environment's observation. Absent parts have length 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObsSpec {
    /// `[H, W]` of the RGB (`[H, W, 3]` u8) and depth (`[H, W]` f32, metres) images; RGB is
    /// produced only when `rgb` is true.
    pub image_hw: [usize; 2],
    /// Whether the observation holds the RGB image.
    pub rgb: bool,
    /// Length of the padded instruction token ids (0: none).
    pub tokens: usize,
    /// Length of the goal vector (0: none; PointNav: 2 = distance m, heading rad).
    pub goal: usize,
    /// Largest depth value, metres (the far clip).
    pub max_depth_m: f32,
}

impl ObsSpec {
    /// Elements of the RGB part (`H·W·3` or 0).
    pub fn rgb_len(&self) -> usize {
        if self.rgb {
            self.image_hw[0] * self.image_hw[1] * 3
        } else {
            0
        }
    }

    /// Elements of the depth part (`H·W`).
    pub fn depth_len(&self) -> usize {
        self.image_hw[0] * self.image_hw[1]
    }
}

/// Caller-provided buffers one observation is written into; lengths must match the [`ObsSpec`]
/// (`rgb_len`, `depth_len`, `tokens`, `goal`).
pub struct ObsSlot<'a> {
    /// `[H, W, 3]` sRGB bytes.
    pub rgb: &'a mut [u8],
    /// `[H, W]` depth, metres (`0` = no valid depth).
    pub depth_m: &'a mut [f32],
    /// Instruction token ids padded with 0.
    pub tokens: &'a mut [i64],
    /// Goal vector.
    pub goal: &'a mut [f32],
}

/// The outcome of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    /// Shaped reward ([`crate::rl::RewardConfig`]).
    pub reward: f32,
    /// The agent called STOP (an MDP terminal).
    pub terminated: bool,
    /// The step limit was reached without STOP.
    pub truncated: bool,
    /// The step's motion was clipped by an obstacle.
    pub collided: bool,
}

/// An environment [`crate::rl::VecEnv`] can batch.
pub trait RlEnv: Send {
    /// The observation shapes.
    fn obs_spec(&self) -> ObsSpec;
    /// Start a new episode and write its first observation. `seed = Some(s)` restarts the episode
    /// sequence from seed `s`.
    fn reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()>;
    /// Apply primitive action `action` (0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT) and write the new
    /// observation.
    fn step(&mut self, action: u8, out: ObsSlot<'_>) -> Result<StepResult>;
    /// The underlying navigation env (episode, metrics, distances).
    fn nav(&self) -> &NavEnv;
}

/// What [`crate::rl::VecEnv`] reads of an env after every call, for its per-env info arrays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvStatus {
    /// The env's id.
    pub env_id: u64,
    /// Geodesic distance from the agent to the goal, metres (NaN before the first reset).
    pub geodesic_m: f32,
    /// Collisions so far in this episode.
    pub collisions: u32,
    /// Success of the episode that just ended (false while it runs).
    pub success: bool,
    /// SPL of the episode that just ended (NaN while it runs).
    pub spl: f32,
}

impl EnvStatus {
    /// The status of a navigation env.
    pub fn of_nav(nav: &NavEnv) -> Self {
        let m = nav.metrics();
        EnvStatus {
            env_id: nav.env_id(),
            geodesic_m: nav.geodesic_distance_m(),
            collisions: nav.collisions(),
            success: m.is_some_and(|m| m.success),
            spl: m.map_or(f32::NAN, |m| m.spl as f32),
        }
    }
}

/// Any environment [`crate::rl::VecEnv`] can batch, whatever its action type: every [`RlEnv`]
/// (primitive `u8` actions) is one, and so are the high-level [`crate::rl::PixelGoalEnv`] and the
/// text-action [`crate::rl::GroundedEnv`]. Method names differ from [`RlEnv`]'s so that both
/// traits can be in scope.
pub trait BatchEnv: Send {
    /// One env's action.
    type Action: Send + Sync;
    /// The observation shapes.
    fn batch_obs_spec(&self) -> ObsSpec;
    /// Start a new episode and write its first observation (`seed = Some(s)` restarts the draw
    /// sequence from `s`).
    fn batch_reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()>;
    /// Apply `action` and write the new observation.
    fn batch_step(&mut self, action: &Self::Action, out: ObsSlot<'_>) -> Result<StepResult>;
    /// Check action `i` of a batch before any env moves (the error names the index).
    fn check_action(i: usize, action: &Self::Action) -> Result<()>;
    /// The status read into the info arrays.
    fn status(&self) -> EnvStatus;
}

impl<T: RlEnv> BatchEnv for T {
    type Action = u8;
    fn batch_obs_spec(&self) -> ObsSpec {
        self.obs_spec()
    }
    fn batch_reset(&mut self, seed: Option<u64>, out: ObsSlot<'_>) -> Result<()> {
        self.reset(seed, out)
    }
    fn batch_step(&mut self, action: &u8, out: ObsSlot<'_>) -> Result<StepResult> {
        self.step(*action, out)
    }
    fn check_action(i: usize, a: &u8) -> Result<()> {
        if *a > 3 {
            return Err(crate::error::EnvError::Invalid(format!(
                "actions[{i}] = {a} is not a primitive action (0..=3)"
            )));
        }
        Ok(())
    }
    fn status(&self) -> EnvStatus {
        EnvStatus::of_nav(self.nav())
    }
}
