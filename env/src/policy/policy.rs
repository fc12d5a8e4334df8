//! The policy traits the evaluator drives: [`Policy`] (one VLN-CE primitive action per call) with
//! the built-in primitive-level policies, and [`DecisionPolicy`] (one high-level grounded decision
//! per call — protocol text or a structured [`Decision`] — executed by the
//! [`crate::executor::Executor`]).

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use gvln_scenes::Scene;
use gvln_sim::nav::{GoalField, NavGrid};
use gvln_sim::robot::{AgentConfig, PlanarPose, PrimitiveAction};
use gvln_sim::sensor::{CameraRig, Observation};

use crate::episode::Episode;
use crate::error::{EnvError, Result};
use crate::executor::ExecutedMotion;
use crate::policy::ShortestPathFollower;
use crate::protocol::Decision;

/// Privileged information the evaluator exposes to oracle policies. A policy under evaluation
/// must not read it (nothing stops it: the built-in oracles need it, and honesty is the user's).
pub struct Oracle<'a> {
    /// The house.
    pub scene: &'a Scene,
    /// The navigable grid.
    pub grid: &'a NavGrid,
    /// Geodesic distance field of the episode's goal (layered on a multi-storey scene).
    pub goal_field: &'a GoalField,
    /// The agent's true feet height, metres (0 on one storey): where it stands in a layered field.
    pub agent_z_m: f32,
}

/// What a policy sees at one step.
pub struct StepInput<'a> {
    /// The episode (instruction, subtasks; a fair policy reads only `instruction`).
    pub episode: &'a Episode,
    /// Primitive steps taken so far.
    pub step: usize,
    /// The agent's pose as given to the policy (ground truth by default).
    pub pose: PlanarPose,
    /// The stitched RGB-D observation, when the policy asked for one.
    pub observation: Option<&'a Observation>,
    /// The rig the observation was rendered with.
    pub rig: &'a CameraRig,
    /// Privileged information for oracle policies.
    pub oracle: Oracle<'a>,
}

/// A navigation policy acting in VLN-CE primitive actions. One instance runs one episode at a
/// time; the evaluator makes one per episode through a [`PolicyFactory`].
pub trait Policy: Send {
    /// Whether the policy needs rendered observations (rendering is skipped otherwise).
    fn needs_observation(&self) -> bool {
        true
    }
    /// The next primitive action. An error ends the episode as a failure and is reported.
    fn act(&mut self, input: &StepInput) -> Result<PrimitiveAction>;
    /// High-level decisions taken so far in this episode (primitive policies: one per action).
    fn decisions(&self) -> u32;
}

/// Makes the policy for one episode; `seed` is derived from the evaluation seed and the episode.
pub trait PolicyFactory: Sync {
    /// The policy's name for tables and summaries.
    fn name(&self) -> String;
    /// A fresh policy for `episode`.
    fn make(&self, episode: &Episode, agent: &AgentConfig, seed: u64) -> Result<Box<dyn Policy>>;
}

/// What a high-level policy sees at one decision (the paper's VLM inputs, plus privileged
/// information for oracles).
pub struct DecisionInput<'a> {
    /// The episode: `instruction.text` and `instruction.subtasks` are the fair inputs (the
    /// waypoint intervals of the subtasks are privileged).
    pub episode: &'a Episode,
    /// Decisions made so far in this episode (this one's index).
    pub decision_index: u32,
    /// Primitive steps taken so far.
    pub step: usize,
    /// The executor's pose estimate (ground truth unless `--pose noisy_odometry`).
    pub pose: PlanarPose,
    /// The current stitched RGB-D observation (depth noise applied; the instance buffer is for
    /// oracles and diagnostics only).
    pub observation: &'a Observation,
    /// The rig it was rendered with.
    pub rig: &'a CameraRig,
    /// The `<think>` texts of the previous valid decisions, oldest first (at most 3, as the
    /// paper's prompt carries).
    pub history: &'a [String],
    /// What the executor did for the previous decision (`None` at the first).
    pub last_motion: Option<&'a ExecutedMotion>,
    /// Privileged: the true pose.
    pub true_pose: PlanarPose,
    /// Privileged information for oracle policies.
    pub oracle: Oracle<'a>,
}

/// One reply of a [`DecisionPolicy`].
#[derive(Clone, Debug, PartialEq)]
pub enum DecisionReply {
    /// Model text, parsed by [`crate::protocol::parse_decision`]; unparseable text is an invalid
    /// decision (counted, not an error).
    Text(String),
    /// An already structured decision.
    Structured(Decision),
}

/// A high-level navigation policy: one grounded MOVE / TURN / STOP decision per call, executed
/// by the low-level executor. One instance runs one episode.
pub trait DecisionPolicy: Send {
    /// The next decision. An error ends the episode as a failure and is reported (a malformed
    /// reply must be returned as [`DecisionReply::Text`], not as an error).
    fn decide(&mut self, input: &DecisionInput) -> Result<DecisionReply>;
}

/// Makes the decision policy for one episode; `seed` is derived from the evaluation seed and the
/// episode.
pub trait DecisionPolicyFactory: Sync {
    /// The policy's name for tables and summaries.
    fn name(&self) -> String;
    /// A fresh policy for `episode`.
    fn make(&self, episode: &Episode, agent: &AgentConfig, seed: u64) -> Result<Box<dyn DecisionPolicy>>;
}

/// The built-in primitive-level policies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuiltinPolicy {
    /// The privileged geodesic follower (Habitat's ShortestPathFollower): SR ≈ 100% proves
    /// episodes, metrics and physics agree.
    ShortestPath,
    /// VLN-CE's random baseline: actions drawn from the R2R training distribution
    /// (68% FORWARD, 15% LEFT, 15% RIGHT, 2% STOP).
    Random,
    /// VLN-CE's hand-crafted baseline: 37 FORWARD steps (the mean R2R path) then STOP.
    Forward,
}

impl BuiltinPolicy {
    /// Every built-in, by name.
    pub const ALL: [(&'static str, BuiltinPolicy); 3] = [
        ("shortest-path", BuiltinPolicy::ShortestPath),
        ("random", BuiltinPolicy::Random),
        ("forward", BuiltinPolicy::Forward),
    ];

    /// Parse a policy name; the error lists the valid names.
    pub fn parse(name: &str) -> Result<BuiltinPolicy> {
        BuiltinPolicy::ALL
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, p)| *p)
            .ok_or_else(|| EnvError::Config {
                field: "policy".into(),
                reason: format!("unknown policy {name:?}; expected one of shortest-path, random, forward"),
            })
    }
}

impl PolicyFactory for BuiltinPolicy {
    fn name(&self) -> String {
        BuiltinPolicy::ALL
            .iter()
            .find(|(_, p)| p == self)
            .map(|(n, _)| n.to_string())
            .unwrap_or_default()
    }

    fn make(&self, _episode: &Episode, agent: &AgentConfig, seed: u64) -> Result<Box<dyn Policy>> {
        Ok(match self {
            BuiltinPolicy::ShortestPath => Box::new(ShortestPathPolicy {
                follower: ShortestPathFollower::new(agent.turn_angle_rad, agent.forward_step_m),
                decisions: 0,
            }),
            BuiltinPolicy::Random => Box::new(RandomPolicy {
                rng: Pcg64Mcg::seed_from_u64(seed),
                decisions: 0,
            }),
            BuiltinPolicy::Forward => Box::new(ForwardPolicy { steps: 37, taken: 0 }),
        })
    }
}

struct ShortestPathPolicy {
    follower: ShortestPathFollower,
    decisions: u32,
}

impl Policy for ShortestPathPolicy {
    fn needs_observation(&self) -> bool {
        false
    }
    fn act(&mut self, input: &StepInput) -> Result<PrimitiveAction> {
        self.decisions += 1;
        Ok(self.follower.next_action_towards(
            input.oracle.grid,
            input.oracle.goal_field,
            input.pose,
            input.oracle.agent_z_m,
        ))
    }
    fn decisions(&self) -> u32 {
        self.decisions
    }
}

struct RandomPolicy {
    rng: Pcg64Mcg,
    decisions: u32,
}

impl Policy for RandomPolicy {
    fn needs_observation(&self) -> bool {
        false
    }
    fn act(&mut self, _input: &StepInput) -> Result<PrimitiveAction> {
        self.decisions += 1;
        let u: f32 = self.rng.random();
        Ok(if u < 0.68 {
            PrimitiveAction::MoveForward
        } else if u < 0.83 {
            PrimitiveAction::TurnLeft
        } else if u < 0.98 {
            PrimitiveAction::TurnRight
        } else {
            PrimitiveAction::Stop
        })
    }
    fn decisions(&self) -> u32 {
        self.decisions
    }
}

struct ForwardPolicy {
    steps: u32,
    taken: u32,
}

impl Policy for ForwardPolicy {
    fn needs_observation(&self) -> bool {
        false
    }
    fn act(&mut self, _input: &StepInput) -> Result<PrimitiveAction> {
        self.taken += 1;
        Ok(if self.taken > self.steps {
            PrimitiveAction::Stop
        } else {
            PrimitiveAction::MoveForward
        })
    }
    fn decisions(&self) -> u32 {
        self.taken
    }
}
