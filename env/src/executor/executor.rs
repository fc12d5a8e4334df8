//! [`Executor`]: the low-level module of GroundingVLN §3.3 "Low-Level Planning and Execution".
//!
//! * `TURN left/right` = in-place 90° as primitive turns (`round(90° / turn_angle)` steps: 6 at
//!   15°, 3 at 30°), `around` = 180°; `STOP` ends the episode.
//! * `MOVE(point)`: normalized point -> (panel, u, v) -> depth, robust to holes and noise (the
//!   valid pixel nearest to it in a `depth_window_px` square whose back-projected height is within
//!   `floor_band_m` of the floor; failing that the nearest valid pixel of any height, whose
//!   xy is then snapped to the nearest passable cell; failing that the pixel ray's intersection
//!   with the floor plane) -> camera ray -> world point through the ESTIMATED pose -> the
//!   [`LocalMap`] -> A* -> a pure-pursuit follower emitting primitive actions until arrival
//!   (estimated distance ≤ `arrival_radius_m`), blocked (no path, or repeated collisions), or the
//!   step budget. Every frame rendered during execution is integrated into the map; the plan is
//!   recomputed when new depth puts an obstacle on its next `replan_check_m`.
//! * Pose: ground truth, or dead reckoning through [`NoisyOdometry`] (the true motion moves the
//!   agent; the estimate feeds back-projection, the map and the follower).
//! * Multi-storey worlds: the cameras ride on the feet height (the sim's, as RTAB-Map's 3-D pose
//!   would give it; the odometry model stays planar), the map is in elevation mode
//!   ([`LocalMap::enable_elevation`]: support heights, obstacles above them, A* over steps within
//!   the climb), a MOVE's pixel is the nearest valid pixel of the window whose cell is not an
//!   obstacle, its goal keeps the point's height, and arrival also needs the feet within the climb
//!   of that height. One storey: all of this is off and everything is bit for bit planar.

use std::sync::Mutex;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use gvln_sim::frames::wrap_angle;
use gvln_sim::math::Vec3;
use gvln_sim::robot::{AgentConfig, PlanarPose, PrimitiveAction};
use gvln_sim::sensor::{CameraRig, NoisyOdometry, NormalizedPoint, Observation, OdometryNoise, PlanarDelta};

use crate::error::{EnvError, Result};
use crate::executor::{IntegrationParams, LocalMap, RayBatch, SimEnv};
use crate::protocol::{Action, TurnDirection};

/// Where the executor's pose comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// The simulator's true pose (the default, DESIGN §3).
    #[default]
    Gt,
    /// Dead reckoning through [`OdometryNoise`] (≈1% drift of distance, heading noise), standing
    /// in for RTAB-Map.
    NoisyOdometry,
}

impl PoseSource {
    /// Names accepted by [`PoseSource::parse`].
    pub const NAMES: [&'static str; 2] = ["gt", "noisy_odometry"];

    /// Parse `gt` or `noisy_odometry`; the error lists the valid names.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "gt" => Ok(PoseSource::Gt),
            "noisy_odometry" => Ok(PoseSource::NoisyOdometry),
            _ => Err(EnvError::Config {
                field: "pose".into(),
                reason: format!("unknown pose source {name:?}; expected one of gt, noisy_odometry"),
            }),
        }
    }
}

/// Executor settings (metres, radians, pixels). Defaults in the field docs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExecutorConfig {
    /// Local map cell, metres (0.05).
    pub cell_m: f32,
    /// Back-project every n-th pixel in both directions (3).
    pub pixel_stride: u32,
    /// Side of the square searched for a valid ground pixel around a MOVE's pixel, pixels (7).
    pub depth_window_px: u32,
    /// A point within this of z = 0 is floor support, metres (0.06).
    pub floor_band_m: f32,
    /// Depth beyond this is not integrated into the map, metres (5.0).
    pub max_range_m: f32,
    /// MOVE ends as arrived within this of the goal, metres (0.25).
    pub arrival_radius_m: f32,
    /// Primitive-step budget of one MOVE (80).
    pub max_move_steps: usize,
    /// Obstacles are inflated by the agent radius plus this, metres (0.05).
    pub inflation_margin_m: f32,
    /// Cost factor of crossing an unknown cell relative to a free one (2.0).
    pub unknown_cost: f32,
    /// A blocked goal is moved to the nearest passable cell within this, metres (0.6).
    pub goal_snap_m: f32,
    /// The follower steers at the path point this far ahead, metres (0.3).
    pub lookahead_m: f32,
    /// After each step, re-plan if an obstacle now lies on the next this much of the path (1.5).
    pub replan_check_m: f32,
    /// MOVE ends as blocked after this many collisions (6).
    pub max_collisions: u32,
    /// Pose source.
    pub pose: PoseSource,
    /// The odometry model used when `pose` is `noisy_odometry`.
    pub odometry_noise: OdometryNoise,
}

impl Default for ExecutorConfig {
    fn default() -> Self {
        ExecutorConfig {
            cell_m: 0.05,
            pixel_stride: 3,
            depth_window_px: 7,
            floor_band_m: 0.06,
            max_range_m: 5.0,
            arrival_radius_m: 0.25,
            max_move_steps: 80,
            inflation_margin_m: 0.05,
            unknown_cost: 2.0,
            goal_snap_m: 0.6,
            lookahead_m: 0.3,
            replan_check_m: 1.5,
            max_collisions: 6,
            pose: PoseSource::Gt,
            odometry_noise: OdometryNoise::default(),
        }
    }
}

impl ExecutorConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let pos = |name: &str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(EnvError::Config {
                    field: format!("executor.{name}"),
                    reason: format!("must be finite and > 0, found {v}"),
                })
            }
        };
        pos("cell_m", self.cell_m)?;
        pos("floor_band_m", self.floor_band_m)?;
        pos("max_range_m", self.max_range_m)?;
        pos("arrival_radius_m", self.arrival_radius_m)?;
        pos("lookahead_m", self.lookahead_m)?;
        pos("replan_check_m", self.replan_check_m)?;
        if !(self.unknown_cost.is_finite() && self.unknown_cost >= 1.0) {
            return Err(EnvError::Config {
                field: "executor.unknown_cost".into(),
                reason: format!("must be >= 1, found {}", self.unknown_cost),
            });
        }
        for (name, v) in [
            ("inflation_margin_m", self.inflation_margin_m),
            ("goal_snap_m", self.goal_snap_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EnvError::Config {
                    field: format!("executor.{name}"),
                    reason: format!("must be finite and >= 0, found {v}"),
                });
            }
        }
        for (name, v) in [
            ("pixel_stride", self.pixel_stride as usize),
            ("depth_window_px", self.depth_window_px as usize),
            ("max_move_steps", self.max_move_steps),
            ("max_collisions", self.max_collisions as usize),
        ] {
            if v == 0 {
                return Err(EnvError::Config {
                    field: format!("executor.{name}"),
                    reason: "must be > 0".into(),
                });
            }
        }
        self.odometry_noise.validate()?;
        Ok(())
    }
}

/// What the executor is asked to do (the action part of a decision).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExecutorCommand {
    /// Go to the floor point seen at this normalized point of the current stitched view.
    Move {
        /// Pixel goal, normalized `[0, 1000]²` over the stitched view.
        point: NormalizedPoint,
    },
    /// Rotate 90° counter-clockwise in place.
    TurnLeft,
    /// Rotate 90° clockwise in place.
    TurnRight,
    /// Rotate 180° in place (counter-clockwise).
    TurnAround,
    /// End the episode.
    Stop,
}

impl ExecutorCommand {
    /// The command of a protocol action (MOVE's target point, TURN's direction; a TURN's optional
    /// target is not used: the turn is a fixed in-place rotation). Errors only on a point outside
    /// `[0, 1000]²`, which the parser already rejects.
    pub fn from_action(action: &Action) -> Result<Self> {
        Ok(match action {
            Action::Stop => ExecutorCommand::Stop,
            Action::Turn {
                direction: TurnDirection::Left,
                ..
            } => ExecutorCommand::TurnLeft,
            Action::Turn {
                direction: TurnDirection::Right,
                ..
            } => ExecutorCommand::TurnRight,
            Action::Turn {
                direction: TurnDirection::Around,
                ..
            } => ExecutorCommand::TurnAround,
            Action::Move { target } => ExecutorCommand::Move {
                point: NormalizedPoint::new(target.point[0] as i64, target.point[1] as i64)?,
            },
        })
    }
}

/// Why a command's execution ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// MOVE: within `arrival_radius_m` of the goal (estimated pose). TURN: rotation done.
    Arrived,
    /// MOVE: no path on the local map, or too many collisions.
    Blocked,
    /// The MOVE's or the episode's step budget ran out.
    Budget,
    /// MOVE: no valid depth near the pixel and its ray never meets the floor; nothing moved.
    NoDepth,
    /// STOP was executed.
    Stopped,
}

/// The executed motion of one decision, as the robot measured it (estimated pose), for the next
/// prompt's history recall and the P_motion check.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExecutedMotion {
    /// Path length driven, metres (estimated).
    pub distance_m: f32,
    /// Signed heading change, radians, counter-clockwise positive (sum of the per-step changes,
    /// so a 180° turn is ±π, never wrapped).
    pub heading_change_rad: f32,
    /// Primitive steps that collided.
    pub collisions: u32,
    /// Primitive steps taken.
    pub steps: u32,
    /// Why it ended.
    pub reason: StopReason,
    /// MOVE: the world goal the pixel was back-projected to (estimated frame, metres).
    pub goal_m: Option<[f32; 3]>,
}

/// The low-level executor of one episode (reset it per episode).
pub struct Executor {
    cfg: ExecutorConfig,
    agent: AgentConfig,
    rig: CameraRig,
    /// The sampled pixels' rays in the base frame.
    rays: RayBatch,
    map: LocalMap,
    odometry: Option<NoisyOdometry>,
    estimate: PlanarPose,
    /// Feet height of the estimate, metres: the true one (the sim measures it directly, as
    /// RTAB-Map's 3-D pose would; the odometry model is planar), 0 on one storey.
    estimate_z_m: f32,
    last_true: PlanarPose,
    integrated_frame: Option<u64>,
    /// Nearest distance at which a sampled ray meets the feet plane, metres (the cameras' blind
    /// disc; the elevation planner's slope credit, [`LocalMap::plan`]).
    blind_radius_m: f32,
}

fn compose(p: PlanarPose, d: PlanarDelta) -> PlanarPose {
    let (s, c) = p.yaw_rad.sin_cos();
    PlanarPose::new(
        p.x_m + c * d.forward_m - s * d.left_m,
        p.y_m + s * d.forward_m + c * d.left_m,
        wrap_angle(p.yaw_rad + d.yaw_rad),
    )
}

fn relative(a: PlanarPose, b: PlanarPose) -> PlanarDelta {
    let (s, c) = a.yaw_rad.sin_cos();
    let (dx, dy) = (b.x_m - a.x_m, b.y_m - a.y_m);
    PlanarDelta {
        forward_m: c * dx + s * dy,
        left_m: -s * dx + c * dy,
        yaw_rad: wrap_angle(b.yaw_rad - a.yaw_rad),
    }
}

impl Executor {
    /// An executor for `agent` seeing through `rig`, its odometry drawn from `seed` (validated).
    pub fn new(
        cfg: ExecutorConfig,
        agent: &AgentConfig,
        rig: &CameraRig,
        start: PlanarPose,
        seed: u64,
    ) -> Result<Self> {
        cfg.validate()?;
        agent.validate()?;
        let (rays, blind_radius_m) = strided_rays(rig, cfg.pixel_stride)?;
        let odometry = match cfg.pose {
            PoseSource::Gt => None,
            PoseSource::NoisyOdometry => Some(cfg.odometry_noise.start(&mut Pcg64Mcg::seed_from_u64(seed))?),
        };
        Ok(Executor {
            map: LocalMap::new(cfg.cell_m, [start.x_m, start.y_m], 12.0),
            cfg,
            agent: agent.clone(),
            rig: rig.clone(),
            rays,
            odometry,
            estimate: start,
            estimate_z_m: 0.0,
            last_true: start,
            integrated_frame: None,
            blind_radius_m,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ExecutorConfig {
        &self.cfg
    }

    /// The pose estimate (ground truth with [`PoseSource::Gt`]).
    pub fn estimated_pose(&self) -> PlanarPose {
        self.estimate
    }

    /// The feet height of the pose estimate, metres (0 on one storey).
    pub fn estimated_z_m(&self) -> f32 {
        self.estimate_z_m
    }

    /// `world_from_base` of the estimate at its feet height (what the cameras are posed from).
    fn estimate_world_from_base(&self) -> gvln_sim::math::Pose {
        let mut p = self.estimate.world_from_base();
        p.translation.z = self.estimate_z_m;
        p
    }

    /// The accumulated local map.
    pub fn map(&self) -> &LocalMap {
        &self.map
    }

    /// Integrate a depth frame taken at the current estimated pose into the map (every
    /// `pixel_stride`-th pixel; depth 0 or beyond `max_range_m` skipped).
    pub fn integrate(&mut self, obs: &Observation) {
        // Batched (`RayBatch`): the same arithmetic ray by ray, so the same map bit for bit; the
        // integration runs after every primitive step.
        let e = self.estimate;
        let (sin, cos) = e.yaw_rad.sin_cos();
        let p = IntegrationParams {
            x_m: e.x_m,
            y_m: e.y_m,
            sin,
            cos,
            max_range_m: self.cfg.max_range_m,
            floor_band_m: self.cfg.floor_band_m,
            lo_m: self.agent.max_climb_m,
            hi_m: self.agent.height_m,
        };
        if self.map.has_elevation() {
            self.rays
                .integrate_elevated(&mut self.map, &obs.depth_m, &p, self.estimate_z_m);
        } else {
            self.rays.integrate(&mut self.map, &obs.depth_m, &p);
        }
    }

    /// Integrate the env's current frame unless it already was.
    pub fn observe(&mut self, env: &SimEnv) {
        if self.integrated_frame != Some(env.frame) {
            self.integrated_frame = Some(env.frame);
            let obs: &Observation = env.obs;
            self.integrate(obs);
        }
    }

    /// Bring the estimate up to the env's current pose and integrate its current frame (the
    /// evaluator calls this before each decision; [`Executor::execute`] does it too).
    pub fn sync(&mut self, env: &SimEnv) -> Result<()> {
        self.track(env)?;
        self.observe(env);
        Ok(())
    }

    /// Update the estimate from the true motion since the last call (through the odometry model).
    fn track(&mut self, env: &SimEnv) -> Result<()> {
        let now = env.true_pose();
        self.estimate_z_m = env.true_z_m();
        if env.is_multi_storey() && !self.map.has_elevation() {
            // Before the first integration (track runs before observe): the map is still empty.
            // The map's climb allows the floor band's depth-noise margin on top of the agent's:
            // a riser cell's span is the rise plus the noise of both treads.
            self.map.enable_elevation(
                self.agent.max_climb_m + self.cfg.floor_band_m,
                self.agent.height_m,
                self.blind_radius_m,
            )?;
        }
        match &self.odometry {
            None => self.estimate = now,
            Some(odo) => {
                let d = odo.step(relative(self.last_true, now))?;
                self.estimate = compose(self.estimate, d);
            }
        }
        self.last_true = now;
        Ok(())
    }

    /// The world goal of a MOVE's pixel (estimated frame), or `None` (see the module docs).
    pub fn goal_from_pixel(&self, obs: &Observation, point: NormalizedPoint) -> Result<Option<Vec3>> {
        Ok(self.goal_and_level(obs, point)?.map(|(g, _)| g))
    }

    /// [`Executor::goal_from_pixel`] and whether the goal's height is a support height the feet
    /// must reach (elevation mode, a ground pixel); else the goal is at the feet height.
    fn goal_and_level(&self, obs: &Observation, point: NormalizedPoint) -> Result<Option<(Vec3, bool)>> {
        let l = self.rig.layout();
        let px = l.pixel_from_normalized(point);
        let (col, row) = l.stitched_from_panel_pixel(px)?;
        let half = (self.cfg.depth_window_px / 2) as i64;
        let pose = self.estimate_world_from_base();
        let feet_z = self.estimate_z_m;
        let mut best_ground: Option<(i64, Vec3)> = None;
        let mut best_any: Option<(i64, Vec3)> = None;
        let elevation = self.map.has_elevation();
        for dv in -half..=half {
            for du in -half..=half {
                let (c, r) = (col as i64 + du, row as i64 + dv);
                if c < 0 || r < 0 || c >= l.width_px() as i64 || r >= l.height_px() as i64 {
                    continue;
                }
                let q = l.panel_pixel_from_stitched(c as u32, r as u32)?;
                let Some(p) = self.rig.point_from_pixel_depth(&pose, obs, q)? else {
                    continue;
                };
                let d2 = du * du + dv * dv;
                // "Ground": near the feet height on one storey; with elevation any point whose
                // cell is not an obstacle (a tread or landing ahead is ground too).
                let ground = if elevation {
                    self.map.state_at([p.x, p.y]) != super::CellState::Obstacle
                } else {
                    (p.z - feet_z).abs() <= self.cfg.floor_band_m
                };
                if ground {
                    if best_ground.is_none_or(|(b, _)| d2 < b) {
                        best_ground = Some((d2, p));
                    }
                } else if best_any.is_none_or(|(b, _)| d2 < b) {
                    best_any = Some((d2, p));
                }
            }
        }
        if let Some((_, p)) = best_ground {
            // The goal keeps the point's height with elevation; on one storey it is the floor.
            return Ok(Some((
                Vec3::new(p.x, p.y, if elevation { p.z } else { feet_z }),
                elevation,
            )));
        }
        if let Some((_, p)) = best_any {
            return Ok(Some((Vec3::new(p.x, p.y, feet_z), false)));
        }
        // No depth at all: the pixel ray's intersection with the floor plane under the feet, if it
        // looks down.
        let ray = self.rig.world_ray_from_normalized(&pose, point)?;
        let dir = ray.direction;
        if dir.z < -1e-6 {
            let t = -(ray.origin_m.z - feet_z) / dir.z;
            let p = ray.origin_m + t * dir;
            if (p - ray.origin_m).length() <= 10.0 {
                return Ok(Some((Vec3::new(p.x, p.y, feet_z), false)));
            }
        }
        Ok(None)
    }

    /// Execute one command on `env`, integrating every new frame. Errors only on broken inputs
    /// (a MOVE that cannot be executed ends as `Blocked` / `NoDepth`, never as an error).
    pub fn execute(&mut self, cmd: ExecutorCommand, env: &mut SimEnv) -> Result<ExecutedMotion> {
        self.track(env)?;
        self.observe(env);
        let mut m = ExecutedMotion {
            distance_m: 0.0,
            heading_change_rad: 0.0,
            collisions: 0,
            steps: 0,
            reason: StopReason::Arrived,
            goal_m: None,
        };
        match cmd {
            ExecutorCommand::Stop => {
                if env.steps_left() > 0 {
                    env.step(PrimitiveAction::Stop)?;
                    m.steps = 1;
                }
                m.reason = StopReason::Stopped;
            }
            ExecutorCommand::TurnLeft | ExecutorCommand::TurnRight | ExecutorCommand::TurnAround => {
                let angle = if cmd == ExecutorCommand::TurnAround {
                    std::f32::consts::PI
                } else {
                    std::f32::consts::FRAC_PI_2
                };
                let n = (angle / self.agent.turn_angle_rad).round().max(1.0) as usize;
                let a = if cmd == ExecutorCommand::TurnRight {
                    PrimitiveAction::TurnRight
                } else {
                    PrimitiveAction::TurnLeft
                };
                for _ in 0..n {
                    if env.steps_left() == 0 {
                        m.reason = StopReason::Budget;
                        break;
                    }
                    self.primitive(a, env, &mut m)?;
                }
            }
            ExecutorCommand::Move { point } => {
                // The goal pixel's depth window needs the full frame (a no-op unless strided depth is on).
                env.ensure_full_depth()?;
                let obs: &Observation = env.obs;
                match self.goal_and_level(obs, point)? {
                    None => m.reason = StopReason::NoDepth,
                    Some((goal, level)) => {
                        m.goal_m = Some([goal.x, goal.y, goal.z]);
                        m.reason = self.drive_to(goal, level, env, &mut m)?;
                    }
                }
            }
        }
        Ok(m)
    }

    /// One primitive step: move, track, integrate, account.
    fn primitive(&mut self, a: PrimitiveAction, env: &mut SimEnv, m: &mut ExecutedMotion) -> Result<bool> {
        let before = self.estimate;
        let out = env.step(a)?;
        self.track(env)?;
        self.observe(env);
        let d = relative(before, self.estimate);
        m.distance_m += d.forward_m.hypot(d.left_m);
        m.heading_change_rad += d.yaw_rad;
        m.steps += 1;
        m.collisions += out.collided as u32;
        Ok(out.collided)
    }

    /// A* on the map inflated by the radius plus the margin; failing that (a passage narrower
    /// than the margin allows: furniture gaps the agent fits through), by the bare radius less
    /// half a cell (the cell quantization), relying on contact sliding for the last centimetres.
    fn plan(&self, goal: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        let here = [self.estimate.x_m, self.estimate.y_m];
        let free_radius_m = self.agent.radius_m + self.cfg.inflation_margin_m + self.cfg.cell_m;
        let tight = (self.agent.radius_m - 0.5 * self.cfg.cell_m).max(0.5 * self.cfg.cell_m);
        [self.agent.radius_m + self.cfg.inflation_margin_m, tight]
            .into_iter()
            .find_map(|r| {
                let blocked = self.map.inflated(r);
                self.map.plan(
                    &blocked,
                    here,
                    goal,
                    self.cfg.unknown_cost,
                    free_radius_m,
                    self.cfg.goal_snap_m,
                    self.estimate_z_m,
                )
            })
    }

    /// Whether an obstacle (inflated by the radius) now lies on the next `replan_check_m` of
    /// `path` beyond the start cell.
    fn path_obstructed(&self, path: &[[f32; 2]]) -> bool {
        let r = self.agent.radius_m + self.cfg.inflation_margin_m;
        let n = (r / self.cfg.cell_m).ceil() as i64;
        let here = [self.estimate.x_m, self.estimate.y_m];
        let mut along = 0.0;
        for w in path.windows(2) {
            along += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            if along > self.cfg.replan_check_m {
                break;
            }
            let p = w[1];
            if (p[0] - here[0]).hypot(p[1] - here[1]) <= self.agent.radius_m + self.cfg.cell_m {
                continue;
            }
            for dj in -n..=n {
                for di in -n..=n {
                    let q = [p[0] + di as f32 * self.cfg.cell_m, p[1] + dj as f32 * self.cfg.cell_m];
                    if ((di * di + dj * dj) as f32).sqrt() * self.cfg.cell_m > r {
                        continue;
                    }
                    if self.map.state_at(q) == super::CellState::Obstacle {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Drive to `goal_m`; with `level` the feet must also end within the climb of its height
    /// (standing over or under a tread or landing on another level is not arriving).
    fn drive_to(&mut self, goal_m: Vec3, level: bool, env: &mut SimEnv, m: &mut ExecutedMotion) -> Result<StopReason> {
        let goal = [goal_m.x, goal_m.y];
        let level_ok = |ex: &Self| !level || (ex.estimate_z_m - goal_m.z).abs() <= ex.agent.max_climb_m;
        let tol = 0.5 * self.agent.turn_angle_rad + 1e-4;
        let mut path: Option<Vec<[f32; 2]>> = None;
        let mut steps = 0usize;
        self.map.reserve([self.estimate.x_m, self.estimate.y_m]);
        if !self.map.reserve(goal) {
            return Ok(StopReason::Blocked);
        }
        loop {
            let here = [self.estimate.x_m, self.estimate.y_m];
            if (goal[0] - here[0]).hypot(goal[1] - here[1]) <= self.cfg.arrival_radius_m && level_ok(self) {
                return Ok(StopReason::Arrived);
            }
            if env.steps_left() == 0 || steps >= self.cfg.max_move_steps {
                return Ok(StopReason::Budget);
            }
            if m.collisions >= self.cfg.max_collisions {
                return Ok(StopReason::Blocked);
            }
            let need = match &path {
                None => true,
                Some(p) => self.path_obstructed(p),
            };
            if need {
                path = self.plan(goal);
            }
            let Some(p) = path.as_mut() else {
                return Ok(StopReason::Blocked);
            };
            // Drop path points already reached, then steer at the lookahead point.
            while p.len() > 1 && (p[1][0] - here[0]).hypot(p[1][1] - here[1]) < self.cfg.lookahead_m.min(0.15) {
                p.remove(0);
            }
            p[0] = here;
            let target = lookahead(p, self.cfg.lookahead_m);
            let desired = (target[1] - here[1]).atan2(target[0] - here[0]);
            let err = wrap_angle(desired - self.estimate.yaw_rad);
            let a = if err > tol {
                PrimitiveAction::TurnLeft
            } else if err < -tol {
                PrimitiveAction::TurnRight
            } else {
                PrimitiveAction::MoveForward
            };
            let collided = self.primitive(a, env, m)?;
            steps += 1;
            if a == PrimitiveAction::MoveForward {
                // Advance along the path by what was driven, so the lookahead moves on.
                if collided {
                    // The map missed something: mark it ahead and re-plan.
                    let e = self.estimate;
                    let f = self.agent.radius_m + 0.5 * self.cfg.cell_m;
                    let (s, c) = e.yaw_rad.sin_cos();
                    for k in -1..=1 {
                        let lat = k as f32 * self.cfg.cell_m;
                        self.map.add_obstacle(Vec3::new(
                            e.x_m + c * f - s * lat,
                            e.y_m + s * f + c * lat,
                            0.5 * (self.agent.max_climb_m + self.agent.height_m),
                        ));
                    }
                    path = None;
                }
            }
        }
    }
}

/// The point `ahead_m` along the polyline from its first point (or its last point).
fn lookahead(path: &[[f32; 2]], ahead_m: f32) -> [f32; 2] {
    let mut left = ahead_m;
    for w in path.windows(2) {
        let seg = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if seg >= left && seg > 0.0 {
            let t = left / seg;
            return [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
        }
        left -= seg;
    }
    *path.last().expect("a path has at least one point")
}
/// The rays of every `stride`-th stitched row and column of `rig` (base frame) and the blind radius
/// they give (the nearest floor point any of them sees; 0 for a rig that never looks down).
///
/// A data build or an evaluation makes an executor per episode, all with the same rig, and the
/// rays took about 1.5 ms to compute per executor (27,520 pixels of the default rig at stride 3),
/// so the last few (rig, stride) pairs are kept process-wide and cloned: the same values, computed
/// once.
fn strided_rays(rig: &CameraRig, stride: u32) -> Result<(RayBatch, f32)> {
    type Entry = (CameraRig, u32, RayBatch, f32);
    static CACHE: Mutex<Vec<Entry>> = Mutex::new(Vec::new());
    // a panic elsewhere while the lock was held leaves entries that are still whole
    let lock = || CACHE.lock().unwrap_or_else(|e| e.into_inner());
    let same = |e: &&Entry| e.1 == stride && e.0 == *rig;
    if let Some((_, _, rays, blind)) = lock().iter().find(same) {
        return Ok((rays.clone(), *blind));
    }
    let l = rig.layout();
    let mut rays = Vec::new();
    for row in (0..l.height_px()).step_by(stride as usize) {
        for col in (0..l.width_px()).step_by(stride as usize) {
            let px = l.panel_pixel_from_stitched(col, row)?;
            let r = rig.ray_in_base(px.centre())?;
            rays.push((
                row as usize * l.width_px() as usize + col as usize,
                r.origin_m,
                r.direction,
            ));
        }
    }
    let blind_radius_m = rays
        .iter()
        .filter(|(_, o, d)| d.z < -1e-6 && o.z > 0.0)
        .map(|(_, o, d)| {
            let t = -o.z / d.z;
            (o.x + t * d.x).hypot(o.y + t * d.y)
        })
        .fold(f32::INFINITY, f32::min);
    // A rig that never looks down sees no floor: no slope credit at all.
    let blind_radius_m = if blind_radius_m.is_finite() {
        blind_radius_m
    } else {
        0.0
    };
    let rays = RayBatch::new(rays);
    let mut cache = lock();
    // another thread may have computed the same batch meanwhile: keep one entry per key
    if !cache.iter().any(|e| same(&e)) {
        if cache.len() >= 4 {
            cache.remove(0);
        }
        cache.push((rig.clone(), stride, rays.clone(), blind_radius_m));
    }
    Ok((rays, blind_radius_m))
}

#[cfg(test)]
mod strided_rays_tests {
    use super::*;
    use gvln_sim::sensor::CAMERA_RIG_PRESETS;

    /// Rays of 3 rigs x 4 strides, asked for twice in opposite orders (the cache holds 4, so both
    /// hits and evictions happen): every batch has exactly the pixels of every `stride`-th stitched
    /// row and column, each ray is that pixel's `ray_in_base`, and the blind radius is the same
    /// both times.
    #[test]
    fn cached_rays_belong_to_their_rig_and_stride() {
        let mut keys = Vec::new();
        for name in CAMERA_RIG_PRESETS {
            for stride in [1u32, 2, 3, 5] {
                keys.push((name, stride));
            }
        }
        let mut first = std::collections::BTreeMap::new();
        for pass in 0..2 {
            let order: Vec<_> = if pass == 0 {
                keys.clone()
            } else {
                keys.iter().rev().copied().collect()
            };
            for (name, stride) in order {
                let rig = CameraRig::preset(name).unwrap();
                let (rays, blind) = strided_rays(&rig, stride).unwrap();
                let l = rig.layout();
                let (w, h) = (l.width_px(), l.height_px());
                assert_eq!(
                    rays.len() as u32,
                    w.div_ceil(stride) * h.div_ceil(stride),
                    "{name} {stride}"
                );
                let mut k = 0;
                for row in (0..h).step_by(stride as usize) {
                    for col in (0..w).step_by(stride as usize) {
                        let (i, o, d) = rays.ray(k);
                        assert_eq!(i, (row * w + col) as usize);
                        if k % 97 == 0 {
                            let want = rig
                                .ray_in_base(l.panel_pixel_from_stitched(col, row).unwrap().centre())
                                .unwrap();
                            assert_eq!(
                                (o, d),
                                (want.origin_m, want.direction),
                                "{name} {stride} ({col}, {row})"
                            );
                        }
                        k += 1;
                    }
                }
                let b = *first.entry((name, stride)).or_insert(blind.to_bits());
                assert_eq!(b, blind.to_bits(), "{name} {stride}");
            }
        }
    }
}
