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
