//! [`World`]: one house's collision world and its agent.

use gvln_scenes::Scene;

use crate::error::Result;
use crate::physics::PhysicsWorld;
use crate::robot::{Agent, AgentConfig, PlanarPose, PrimitiveAction, StepOutcome};

/// A scene's static collision world plus the agent moving in it. Fields are public (like rapier's
/// `PhysicsWorld`) so other layers can borrow the parts they need.
///
/// ```
/// use gvln_scenes::{Rect, Scene};
/// use gvln_sim::robot::{AgentConfig, PrimitiveAction};
/// use gvln_sim::world::World;
///
/// let scene = Scene::empty("empty", Rect::new([-5.0, -5.0], [5.0, 5.0]), 2.6);
/// let mut world = World::new(&scene, AgentConfig::r2r_ce()).unwrap();
/// world.set_agent_pose(0.0, 0.0, 0.0).unwrap();
/// let out = world.step_primitive(PrimitiveAction::MoveForward);
/// assert!(!out.collided && (world.agent_pose().x_m - 0.25).abs() < 1e-6);
/// ```
pub struct World {
    /// Static colliders and queries.
    pub physics: PhysicsWorld,
    /// The agent.
    pub agent: Agent,
    /// Simulated time of velocity control so far, seconds.
    pub time_s: f64,
    /// Steps taken so far (primitive actions and velocity commands alike).
    pub steps: u64,
}

impl World {
    /// Build the collision world of `scene` for an agent with `config` (validated). The agent
    /// starts at the origin heading +X, unchecked: place it with [`World::set_agent_pose`].
    pub fn new(scene: &Scene, config: AgentConfig) -> Result<World> {
        let physics = PhysicsWorld::from_scene(scene, &config)?;
        let agent = Agent::new(config)?;
        Ok(World {
            physics,
            agent,
            time_s: 0.0,
            steps: 0,
        })
    }

    /// Place the agent at rest at `(x_m, y_m)` (world, metres) with heading `yaw_rad`. Errors,
    /// leaving the pose unchanged, if a component is not finite or the agent would overlap an
    /// obstacle there.
    pub fn set_agent_pose(&mut self, x_m: f32, y_m: f32, yaw_rad: f32) -> Result<()> {
        let pose = PlanarPose::new(x_m, y_m, yaw_rad);
        let mut probe = self.agent.clone();
        probe.set_pose_unchecked(pose)?;
        self.physics.check_agent_free(pose.xy())?;
        self.agent = probe;
        Ok(())
    }

    /// The agent's pose.
    pub fn agent_pose(&self) -> PlanarPose {
        self.agent.pose()
    }

    /// Execute one VLN-CE primitive action (see [`Agent::apply`]).
    pub fn step_primitive(&mut self, action: PrimitiveAction) -> StepOutcome {
        self.steps += 1;
        self.agent.apply(&self.physics, action)
    }

    /// Drive with forward speed `v_m_s` and yaw rate `omega_rad_s` for `dt_s` seconds (see
    /// [`Agent::step_velocity`]).
    pub fn step_velocity(&mut self, v_m_s: f32, omega_rad_s: f32, dt_s: f32) -> Result<StepOutcome> {
        let out = self.agent.step_velocity(&self.physics, v_m_s, omega_rad_s, dt_s)?;
        self.steps += 1;
        self.time_s += dt_s as f64;
        Ok(out)
    }
}
