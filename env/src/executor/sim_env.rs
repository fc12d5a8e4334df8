//! [`SimEnv`]: the simulated robot the executor drives — true pose, physics, rendering (with
//! depth noise) after every primitive step, and the step log the metrics read.

use rand_pcg::Pcg64Mcg;

use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::{PlanarPose, PrimitiveAction, StepOutcome};
use gvln_sim::sensor::{CameraRig, DepthNoise, Observation};
use gvln_sim::world::World;

use crate::error::{EnvError, Result};
use crate::executor::StridedDepth;

/// One episode's simulated robot. Every primitive step moves the TRUE agent, appends its position
/// to `positions_m`, and renders a fresh observation (depth noise applied), so the executor and
/// the policy always see the frame of the current pose.
pub struct SimEnv<'a> {
    /// The collision world and agent.
    pub world: &'a mut World,
    /// The house renderer.
    pub renderer: &'a Renderer,
    /// The camera rig.
    pub rig: &'a CameraRig,
    /// The current stitched observation (after the last step).
    pub obs: &'a mut Observation,
    /// Render scratch.
    pub scratch: &'a mut RenderScratch,
    /// Depth noise applied to every rendered frame (the policy's view and the executor's depth).
    pub depth_noise: DepthNoise,
    /// Seeded noise stream.
    pub noise_rng: Pcg64Mcg,
    /// Agent position after reset and after each primitive step (world, metres; z = the feet
    /// height in a multi-storey world, the start's otherwise).
    pub positions_m: Vec<[f32; 3]>,
    /// Primitive steps that collided.
    pub collisions: u32,
    /// Primitive steps taken (STOP included once called).
    pub steps: usize,
    /// Step budget of the episode.
    pub max_steps: usize,
    /// Whether STOP was called.
    pub stop_called: bool,
    /// Incremented at every render, so consumers can tell a new frame from one already used.
    pub frame: u64,
    /// Every primitive step executed: the action, the true pose after it, whether it collided (the
    /// data engine's replay cache; idle steps are not primitive actions and are not logged).
    pub step_log: Vec<(PrimitiveAction, PlanarPose, bool)>,
    /// Render depth only (no shading, RGB and instance ids left stale) after each step: for
    /// consumers that read nothing but depth, like the data engine's replay (false by default).
    pub depth_only: bool,
    /// With `depth_only`: render depth only at the executor's sampled pixels after each step
    /// ([`SimEnv::enable_strided_depth`]); the full frame is rendered on demand by
    /// [`SimEnv::ensure_full_depth`] (None by default: every step renders the full frame).
    strided: Option<StridedDepth>,
    /// Whether `obs.depth_m` holds the full frame of the current pose (false after a strided render).
    full_depth: bool,
    z_m: f32,
}

impl<'a> SimEnv<'a> {
    /// Wrap a world whose agent is already at the start pose and render the first frame.
    /// `z_m` is the height recorded in `positions_m` (the episode start's z) on one storey; a
    /// multi-storey world records the agent's feet height instead.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        world: &'a mut World,
        renderer: &'a Renderer,
        rig: &'a CameraRig,
        obs: &'a mut Observation,
        scratch: &'a mut RenderScratch,
        depth_noise: DepthNoise,
        noise_rng: Pcg64Mcg,
        max_steps: usize,
        z_m: f32,
    ) -> Result<Self> {
        let p = world.agent_pose();
        let z0 = if world.physics.storeys.is_some() {
            world.agent_z_m()
        } else {
            z_m
        };
        let mut env = SimEnv {
            world,
            renderer,
            rig,
            obs,
            scratch,
            depth_noise,
            noise_rng,
            positions_m: vec![[p.x_m, p.y_m, z0]],
            collisions: 0,
            steps: 0,
            max_steps,
            stop_called: false,
            frame: 0,
            step_log: Vec::new(),
            depth_only: false,
            strided: None,
            full_depth: false,
            z_m,
        };
        env.render()?;
        Ok(env)
    }

    /// After each step, render depth only at every `strided.stride()`-th stitched row and column (the
    /// pixels [`crate::executor::Executor::integrate`] reads when its `pixel_stride` is the same), and
    /// the full frame only when [`SimEnv::ensure_full_depth`] asks for it: for a driver that reads the
    /// frame only at decisions (the data engine's replay). Needs `depth_only` and no depth noise (a
    /// re-render would draw new noise for the same frame); errors otherwise.
    pub fn enable_strided_depth(&mut self, strided: StridedDepth) -> Result<()> {
        if !self.depth_only || self.depth_noise != DepthNoise::None {
            return Err(EnvError::Invalid(
                "strided depth needs depth_only rendering without depth noise".into(),
            ));
        }
        self.strided = Some(strided);
        Ok(())
    }

    /// Make `obs.depth_m` the full frame of the current pose: re-render it if the last render was
    /// strided (same frame number: the executor's integration of the strided render stands).
    pub fn ensure_full_depth(&mut self) -> Result<()> {
        if !self.full_depth {
            let world_from_base = self.world.agent_world_from_base();
            self.rig
                .render_depth(self.renderer, &world_from_base, self.obs, self.scratch, false)?;
            self.full_depth = true;
        }
        Ok(())
    }

    /// Re-render the observation at the current true pose.
    pub fn render(&mut self) -> Result<()> {
        // The camera rides on the agent's feet height (0 on one storey: the planar pose's bits).
        let world_from_base = self.world.agent_world_from_base();
        if let (true, Some(sd)) = (self.depth_only, self.strided.as_mut()) {
            sd.render(self.renderer, self.rig, &world_from_base, self.obs, self.scratch)?;
            self.full_depth = false;
            self.frame += 1;
            return Ok(());
        }
        self.full_depth = true;
        if self.depth_only {
            self.rig
                .render_depth(self.renderer, &world_from_base, self.obs, self.scratch, false)?;
        } else {
            self.rig
                .render(self.renderer, &world_from_base, self.obs, self.scratch)?;
        }
        self.depth_noise
            .apply_to_observation(self.rig, self.obs, &mut self.noise_rng)?;
        self.frame += 1;
        Ok(())
    }

    /// The true agent pose.
    pub fn true_pose(&self) -> PlanarPose {
        self.world.agent_pose()
    }

    /// Whether the world is multi-storey (the agent's feet height varies).
    pub fn is_multi_storey(&self) -> bool {
        self.world.physics.storeys.is_some()
    }

    /// The true feet height of the agent, metres (0 on one storey).
    pub fn true_z_m(&self) -> f32 {
        self.world.agent_z_m()
    }

    /// The z recorded in `positions_m`: the agent's feet height in a multi-storey world, the
    /// episode start's z otherwise (a mesh scene's floor offset; the planar agent lives on z = 0).
    fn position_z_m(&self) -> f32 {
        if self.is_multi_storey() {
            self.world.agent_z_m()
        } else {
            self.z_m
        }
    }

    /// Primitive steps left in the episode's budget (0 once STOP was called).
    pub fn steps_left(&self) -> usize {
        if self.stop_called {
            0
        } else {
            self.max_steps.saturating_sub(self.steps)
        }
    }

    /// Execute one primitive action and render the new frame. `Stop` ends the episode (the
    /// position repeats). Errors if the budget is spent.
    pub fn step(&mut self, action: PrimitiveAction) -> Result<StepOutcome> {
        if self.steps_left() == 0 {
            return Err(crate::EnvError::Invalid(
                "primitive step after the episode ended".into(),
            ));
        }
        self.steps += 1;
        if action == PrimitiveAction::Stop {
            self.stop_called = true;
            let last = *self.positions_m.last().expect("non-empty");
            self.positions_m.push(last);
            self.step_log.push((action, self.world.agent_pose(), false));
            return Ok(StepOutcome::default());
        }
        let out = self.world.step_primitive(action);
        self.collisions += out.collided as u32;
        let p = self.world.agent_pose();
        let z = self.position_z_m();
        self.positions_m.push([p.x_m, p.y_m, z]);
        self.step_log.push((action, p, out.collided));
        self.render()?;
        Ok(out)
    }

    /// Consume one step without moving (an invalid decision): the position repeats, no render.
    pub fn idle(&mut self) -> Result<()> {
        if self.steps_left() == 0 {
            return Err(crate::EnvError::Invalid("idle step after the episode ended".into()));
        }
        self.steps += 1;
        let last = *self.positions_m.last().expect("non-empty");
        self.positions_m.push(last);
        Ok(())
    }
}
