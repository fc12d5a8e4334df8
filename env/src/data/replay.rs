//! [`Replay`]: a reference route executed with the agent's own executor (paper appendix "Replay and
//! anchor construction": "executes the reference route with the same low-level planner used by the
//! navigation system ... rather than teleporting between reference poses").
//!
//! The driver only chooses executor commands, exactly as a policy would: at each decision, the
//! farthest continuously visible point of the densified route (grid geodesic between consecutive
//! resampled points, ≤ `target_spacing_m`) ahead of the progress pointer, up to the resampled
//! point after next, becomes a MOVE pixel goal (visibility as the pixel oracle tests it: ground
//! contact projected into the stitched view, rendered depth agreeing); failing that, the farthest
//! visible point of the geodesic towards the route 4 m on; failing that a TURN towards the route
//! 1.5 m on (never undoing the previous turn). The executor turns the pixel into motion through its
//! own depth, local map, A* and follower, and every primitive step is logged by the
//! [`SimEnv`] (true pose, action, collision). Progress is the farthest dense route point within
//! 1 m of the agent with a clear line on the grid. The replay ends at the goal (within the
//! executor's arrival radius plus a cell), when the goal is under the camera (within
//! `blind_radius_m`, not visible: a pitched camera cannot point at it), after
//! `max_stalled_commands` commands without progress, or when one step of the budget is left. A goal
//! under the camera is first approached once through it (a visible floor point beyond it on a
//! straight line), else by backing off once (turn around, walk 1-2.5 m, turn back) to see it again.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use gvln_sim::frames::wrap_angle;
use gvln_sim::nav::{DistanceField, NavGrid};
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::{PlanarPose, PrimitiveAction};
use gvln_sim::sensor::{CameraRig, DepthNoise, Observation};

use super::{DataEngineConfig, ReplayCommand, ResampledRoute};
use crate::episode::Episode;
use crate::error::{EnvError, Result};
use crate::executor::{Executor, ExecutorCommand, SimEnv, StridedDepth};
use crate::policy::{best_visible_floor_in, ground_point_visible};
use crate::protocol::TurnDirection;
use crate::route::polyline;
use crate::task::{mix, HouseContext};

/// The raw replay cache of one episode (before anchors and labels).
#[derive(Clone, Debug)]
pub struct Replay {
    /// True pose at every step; `poses[0]` is the start.
    pub poses: Vec<PlanarPose>,
    /// The primitive action of every step.
    pub actions: Vec<PrimitiveAction>,
    /// Whether each step collided.
    pub collided: Vec<bool>,
    /// The executor commands in order.
    pub commands: Vec<ReplayCommand>,
    /// The densified route (world xy, metres, ≤ `target_spacing_m` apart along the grid geodesic).
    pub dense_route: Vec<[f32; 2]>,
    /// Dense index of every resampled route point.
    pub dense_waypoint: Vec<usize>,
    /// Whether the replay reached the goal region (see the module docs).
    pub completed: bool,
}

/// The executed point closest to each route point, searched forwards: `(step, distance_m)`.
pub(crate) fn closest_approaches(poses: &[PlanarPose], route: &[[f32; 2]]) -> Vec<(usize, f32)> {
    let mut out = Vec::with_capacity(route.len());
    let mut from = 0usize;
    for p in route {
        let mut best = (from, f32::INFINITY);
        for (i, q) in poses.iter().enumerate().skip(from) {
            let d = (q.x_m - p[0]).hypot(q.y_m - p[1]);
            if d < best.1 {
                best = (i, d);
            }
        }
        from = best.0;
        out.push(best);
    }
    out
}

/// Remaining route length below which the goal joins the MOVE candidates, metres.
const FINAL_APPROACH_M: f32 = 5.0;
/// Route bearing beyond which the driver turns before moving (the side panels' outer half), radians.
const TURN_FIRST_RAD: f32 = 1.4;

/// `xy` itself when navigable, else the nearest navigable cell centre: the agent slides along
/// obstacles, so its centre can sit on a cell the grid's inflation marks blocked, and grid queries
/// (clear lines, geodesics) from there would all fail.
fn on_grid(grid: &NavGrid, xy: [f32; 2]) -> [f32; 2] {
    if grid.is_navigable(xy) {
        xy
    } else {
        grid.snap(xy, None).unwrap_or(xy)
    }
}

/// A visible floor pixel (every 4th) whose point lies 0.5-3 m beyond `goal` on a clear straight line
/// from the agent passing within 0.15 m of it: the line closest to the goal wins, then the shorter.
fn pass_through_pixel(
    rig: &CameraRig,
    pose: &PlanarPose,
    obs: &Observation,
    grid: &NavGrid,
    goal: [f32; 2],
) -> Result<Option<gvln_sim::sensor::NormalizedPoint>> {
    let here = [pose.x_m, pose.y_m];
    let goal_d = polyline::dist(here, goal);
    let l = rig.layout();
    let wfb = pose.world_from_base();
    let mut best: Option<(f32, f32, gvln_sim::sensor::NormalizedPoint)> = None;
    for row in (0..l.height_px()).step_by(4) {
        for col in (0..l.width_px()).step_by(4) {
            let px = l.panel_pixel_from_stitched(col, row)?;
            let Some(p) = rig.point_from_pixel_depth(&wfb, obs, px)? else {
                continue;
            };
            let xy = [p.x, p.y];
            let d = polyline::dist(here, xy);
            if p.z.abs() > 0.06 || d < goal_d + 0.5 || d > goal_d + 3.0 {
                continue;
            }
            let off = polyline::point_segment_dist(goal, here, xy);
            if off > 0.15 || !grid.is_navigable(xy) || !grid.segment_clear(on_grid(grid, here), xy) {
                continue;
            }
            if best.is_none_or(|b| (off, d) < (b.0, b.1)) {
                best = Some((off, d, l.normalized_from_pixel(px)?));
            }
        }
    }
    Ok(best.map(|b| b.2))
}

/// A visible navigable front-panel floor pixel (every 4th) 1-2.5 m ahead on a clear line, the one
/// nearest 1.5 m: where the back-off walks to.
fn backoff_pixel(
    rig: &CameraRig,
    pose: &PlanarPose,
    obs: &Observation,
    grid: &NavGrid,
) -> Result<Option<gvln_sim::sensor::NormalizedPoint>> {
    let here = [pose.x_m, pose.y_m];
    let l = rig.layout();
    let wfb = pose.world_from_base();
    let (x0, w) = (l.panel_x_offset_px(1), l.panel_width_px(1));
    let mut best: Option<(f32, gvln_sim::sensor::NormalizedPoint)> = None;
    for row in (0..l.height_px()).step_by(4) {
        for col in (x0..x0 + w).step_by(4) {
            let px = l.panel_pixel_from_stitched(col, row)?;
            let Some(p) = rig.point_from_pixel_depth(&wfb, obs, px)? else {
                continue;
            };
            let xy = [p.x, p.y];
            let d = polyline::dist(here, xy);
            if p.z.abs() > 0.06
                || !(1.0..=2.5).contains(&d)
                || !grid.is_navigable(xy)
                || !grid.segment_clear(on_grid(grid, here), xy)
            {
                continue;
            }
            let score = (d - 1.5).abs();
            if best.is_none_or(|b| score < b.0) {
                best = Some((score, l.normalized_from_pixel(px)?));
            }
        }
    }
    Ok(best.map(|b| b.1))
}

/// The grid distance field towards `toward` (None if it cannot be built), from `fields` or built and kept.
fn field_towards<'f>(
    fields: &'f mut Vec<([u32; 2], Option<DistanceField>)>,
    grid: &NavGrid,
    toward: [f32; 2],
) -> Option<&'f DistanceField> {
    let key = [toward[0].to_bits(), toward[1].to_bits()];
    let at = match fields.iter().position(|(k, _)| *k == key) {
        Some(i) => i,
        None => {
            // A few fields suffice (the stalled target repeats); bound the memory (one f32 per cell each).
            if fields.len() >= 8 {
                fields.remove(0);
            }
            fields.push((key, DistanceField::from_goal(grid, toward).ok()));
            fields.len() - 1
        }
    };
    fields[at].1.as_ref()
}

/// The pixel oracle's `best_visible_floor` (the same scan, the same result) with the distance field towards
/// `toward` taken from `fields`: the driver falls back to it while stalled at one progress point, so it
/// asks for the field of the same route point again and again, and building one is a Dijkstra over the
/// whole house grid.
fn best_visible_floor_cached(
    fields: &mut Vec<([u32; 2], Option<DistanceField>)>,
    rig: &CameraRig,
    pose: &PlanarPose,
    obs: &Observation,
    grid: &NavGrid,
    toward: [f32; 2],
    min_m: f32,
) -> Result<Option<gvln_sim::sensor::NormalizedPoint>> {
    let Some(field) = field_towards(fields, grid, toward) else {
        return Ok(None);
    };
    Ok(best_visible_floor_in(field, rig, pose, obs, grid, min_m)?.map(|(n, _)| n))
}

struct Driver<'c> {
    cfg: &'c DataEngineConfig,
    /// Distance fields already built this replay, by target point (see `best_visible_floor_cached`).
    fields: Vec<([u32; 2], Option<DistanceField>)>,
    dense: Vec<[f32; 2]>,
    dense_wp: Vec<usize>,
    progress: usize,
    last_turn: Option<TurnDirection>,
    tried_pass_through: bool,
    backoff: Backoff,
    /// The progress point at which the driver last walked to open floor for a new view.
    repositioned_at: Option<usize>,
}

/// The once-per-replay back-off manoeuvre for a goal hidden under the camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Backoff {
    None,
    TurnedAway,
    WalkedAway,
    Done,
}

impl Driver<'_> {
    fn update_progress(&mut self, grid: &NavGrid, here: [f32; 2]) {
        let last = self.dense.len() - 1;
        let window_end = (self.progress + (12.0 / self.cfg.target_spacing_m) as usize).min(last);
        for i in self.progress..=window_end {
            let p = self.dense[i];
            if (p[0] - here[0]).hypot(p[1] - here[1]) <= self.cfg.arrival_tolerance_m
                && grid.segment_clear(on_grid(grid, here), p)
            {
                self.progress = i;
            }
        }
    }

    /// The farthest continuously visible navigable point of `points` (blind-radius exemption before
    /// the first visible one), at least `min_target_m` away.
    fn farthest_visible(
        &self,
        rig: &CameraRig,
        pose: &PlanarPose,
        obs: &Observation,
        grid: &NavGrid,
        points: &[[f32; 2]],
    ) -> Result<Option<gvln_sim::sensor::NormalizedPoint>> {
        let here = [pose.x_m, pose.y_m];
        let mut best = None;
        for &p in points {
            let d = (p[0] - here[0]).hypot(p[1] - here[1]);
            let seen = if grid.is_navigable(p) {
                ground_point_visible(
                    rig,
                    pose,
                    obs,
                    p,
                    self.cfg.depth_tolerance_m,
                    self.cfg.depth_tolerance_quadratic,
                )?
            } else {
                None
            };
            match seen {
                Some(n) if d >= self.cfg.min_target_m => best = Some(n),
                Some(_) => {}
                None if best.is_none() && d < self.cfg.blind_radius_m => {}
                None => break,
            }
        }
        Ok(best)
    }

    /// The next command at `pose`, or `None` when the replay is over.
    fn decide(
        &mut self,
        rig: &CameraRig,
        pose: PlanarPose,
        obs: &Observation,
        grid: &NavGrid,
        arrive_m: f32,
    ) -> Result<Option<ExecutorCommand>> {
        let here = [pose.x_m, pose.y_m];
        self.update_progress(grid, here);
        let last = self.dense.len() - 1;
        let goal = self.dense[last];
        let goal_d = (goal[0] - here[0]).hypot(goal[1] - here[1]);
        if goal_d <= arrive_m {
            return Ok(None);
        }
        // Candidates: the route after progress, up to the resampled point after next.
        let next_wp = self
            .dense_wp
            .iter()
            .position(|&d| d > self.progress)
            .unwrap_or(self.dense_wp.len() - 1);
        let mut end = self.dense_wp[(next_wp + 1).min(self.dense_wp.len() - 1)].max(self.progress);
        // Near the end the goal itself joins the window, so the last MOVE can aim at it while it is
        // still far enough to be seen.
        if polyline::length_m(&self.dense[self.progress..]) <= FINAL_APPROACH_M {
            end = last;
        }
        match self.backoff {
            Backoff::TurnedAway => {
                if let Some(n) = backoff_pixel(rig, &pose, obs, grid)? {
                    self.backoff = Backoff::WalkedAway;
                    return Ok(Some(ExecutorCommand::Move { point: n }));
                }
                self.backoff = Backoff::Done;
                return Ok(Some(ExecutorCommand::TurnAround));
            }
            Backoff::WalkedAway => {
                self.backoff = Backoff::Done;
                return Ok(Some(ExecutorCommand::TurnAround));
            }
            Backoff::None | Backoff::Done => {}
        }
        let from = (self.progress + 1).min(last);
        if let Some(n) = self.farthest_visible(rig, &pose, obs, grid, &self.dense[from..=end])? {
            self.last_turn = None;
            return Ok(Some(ExecutorCommand::Move { point: n }));
        }
        let final_leg = self.progress >= self.dense_wp[self.dense_wp.len().saturating_sub(2)];
        if final_leg && goal_d <= self.cfg.blind_radius_m && grid.segment_clear(on_grid(grid, here), goal) {
            // The goal is under the camera and cannot be pointed at: once, aim at visible floor
            // beyond it on a straight line through it (the stopping radius ends the motion there).
            if !self.tried_pass_through {
                self.tried_pass_through = true;
                if let Some(n) = pass_through_pixel(rig, &pose, obs, grid, goal)? {
                    return Ok(Some(ExecutorCommand::Move { point: n }));
                }
            }
            // Failing that, once: back off (turn around, walk away, turn back) to see the goal again.
            if self.backoff == Backoff::None {
                self.backoff = Backoff::TurnedAway;
                return Ok(Some(ExecutorCommand::TurnAround));
            }
            return Ok(None);
        }
        let ahead = |min_m: f32| {
            self.dense[self.progress..]
                .iter()
                .find(|p| (p[0] - here[0]).hypot(p[1] - here[1]) >= min_m)
                .copied()
                .unwrap_or(goal)
        };
        let probe = ahead(1.5);
        let bearing = wrap_angle((probe[1] - here[1]).atan2(probe[0] - here[0]) - pose.yaw_rad);
        let far = ahead(4.0);
        // The route continues outside the view: turn towards it rather than detour over open floor
        // (once: right after a turn the detours below are tried, so turns cannot oscillate).
        if bearing.abs() > TURN_FIRST_RAD && self.last_turn.is_none() {
            return Ok(Some(self.turn(bearing)));
        }
        // `grid.shortest_path(here, far)` is exactly the field towards `far` walked from here: share the
        // field with the fallback below and with later decisions aiming at the same point.
        let path = field_towards(&mut self.fields, grid, far).and_then(|f| f.path_from(grid, on_grid(grid, here)));
        if let Some(path) = path {
            let dense = polyline::subdivide(&path, self.cfg.target_spacing_m);
            if let Some(n) = self.farthest_visible(rig, &pose, obs, grid, &dense[1.min(dense.len() - 1)..])? {
                self.last_turn = None;
                return Ok(Some(ExecutorCommand::Move { point: n }));
            }
        }
        if let Some(n) = best_visible_floor_cached(&mut self.fields, rig, &pose, obs, grid, far, self.cfg.min_target_m)?
        {
            self.last_turn = None;
            return Ok(Some(ExecutorCommand::Move { point: n }));
        }
        // Already turned since the last MOVE and still nothing to walk to (the route bends round a corner
        // nearer than the visible floor): once per progress point, walk to open floor ahead for a new view
        // instead of spinning in place until the replay gives up.
        if self.last_turn.is_some() && self.repositioned_at != Some(self.progress) {
            if let Some(n) = backoff_pixel(rig, &pose, obs, grid)? {
                self.repositioned_at = Some(self.progress);
                self.last_turn = None;
                return Ok(Some(ExecutorCommand::Move { point: n }));
            }
        }
        Ok(Some(self.turn(bearing)))
    }

    /// A TURN towards `bearing` (relative, radians), never undoing the previous turn.
    fn turn(&mut self, bearing: f32) -> ExecutorCommand {
        let mut dir = if bearing.abs() >= 0.75 * std::f32::consts::PI {
            TurnDirection::Around
        } else if bearing >= 0.0 {
            TurnDirection::Left
        } else {
            TurnDirection::Right
        };
        match (self.last_turn, dir) {
            (Some(TurnDirection::Left), TurnDirection::Right) => dir = TurnDirection::Left,
            (Some(TurnDirection::Right), TurnDirection::Left) => dir = TurnDirection::Right,
            _ => {}
        }
        self.last_turn = Some(dir);
        match dir {
            TurnDirection::Left => ExecutorCommand::TurnLeft,
            TurnDirection::Right => ExecutorCommand::TurnRight,
            TurnDirection::Around => ExecutorCommand::TurnAround,
        }
    }
}

impl Replay {
    /// Execute `route` (the episode's resampled reference route) from the episode's start pose in
    /// `house` with the configured executor, rendering through `renderer` and `rig` without depth
    /// noise. `seed` seeds the executor's odometry stream (unused with the ground-truth pose).
    /// Errors when the start pose is not free or a component fails; a route that cannot be followed
    /// to its end is NOT an error (`completed` is false).
    pub fn run(
        cfg: &DataEngineConfig,
        house: &mut HouseContext,
        renderer: &Renderer,
        rig: &CameraRig,
        episode: &Episode,
        route: &ResampledRoute,
        seed: u64,
    ) -> Result<Replay> {
        if route.points.is_empty() {
            return Err(EnvError::Invalid(format!(
                "episode {}: empty route",
                episode.episode_id
            )));
        }
        let s = episode.start_position_m;
        house
            .world
            .set_agent_pose(s[0], s[1], episode.start_heading_rad)
            .map_err(|e| EnvError::Invalid(format!("episode {}: start pose: {e}", episode.episode_id)))?;
        // Dense route: grid geodesic between consecutive route points (every point navigable).
        let wps: Vec<[f32; 2]> = route.points.iter().map(|p| [p[0], p[1]]).collect();
        let mut dense = vec![wps[0]];
        let mut dense_wp = vec![0usize];
        for w in wps.windows(2) {
            let leg = house
                .grid
                .shortest_path(w[0], w[1])
                .filter(|p| p.len() >= 2)
                .unwrap_or_else(|| vec![w[0], w[1]]);
            let d = polyline::subdivide(&leg, cfg.target_spacing_m);
            dense.extend_from_slice(&d[1..]);
            *dense.last_mut().expect("non-empty") = w[1];
            dense_wp.push(dense.len() - 1);
        }
        let HouseContext { world, grid, .. } = house;
        let grid: &NavGrid = grid;
        let start_pose = world.agent_pose();
        let mut obs = Observation::for_rig(rig);
        let mut scratch = RenderScratch::default();
        let mut env = SimEnv::new(
            world,
            renderer,
            rig,
            &mut obs,
            &mut scratch,
            DepthNoise::None,
            Pcg64Mcg::seed_from_u64(mix(&[seed, 0x006e_6f69_7365])),
            cfg.max_steps,
            s[2],
        )?;
        // The driver and the executor read depth only; anchor frames are rendered in full later. Between
        // decisions only the executor's integration reads the frame: depth is rendered at its sampled
        // pixels only, and in full before each decision.
        env.depth_only = true;
        if cfg.strided_depth {
            // Only the integration reads these frames, and it skips depths beyond its range.
            env.enable_strided_depth(
                StridedDepth::new(rig, cfg.executor.pixel_stride)?.within_range(cfg.executor.max_range_m)?,
            )?;
        }
        let mut exec = Executor::new(
            cfg.executor.clone(),
            &cfg.agent,
            rig,
            start_pose,
            mix(&[seed, 0x6f64_6f6d]),
        )?;
        let mut driver = Driver {
            cfg,
            fields: Vec::new(),
            dense,
            dense_wp,
            progress: 0,
            last_turn: None,
            tried_pass_through: false,
            backoff: Backoff::None,
            repositioned_at: None,
        };
        let arrive_m = cfg.executor.arrival_radius_m + cfg.executor.cell_m;
        let mut commands = Vec::new();
        let mut stalled = 0usize;
        let mut completed = false;
        loop {
            if env.steps_left() <= 1 {
                break;
            }
            exec.sync(&env)?;
            env.ensure_full_depth()?;
            let pose = env.true_pose();
            let cmd = {
                let obs: &Observation = env.obs;
                driver.decide(rig, pose, obs, grid, arrive_m)?
            };
            let Some(cmd) = cmd else {
                completed = true;
                break;
            };
            let step_start = env.step_log.len();
            let motion = exec.execute(cmd, &mut env)?;
            commands.push(ReplayCommand {
                command: cmd,
                step_start,
                step_end: env.step_log.len(),
                motion,
            });
            let p = env.true_pose();
            let prev = driver.progress;
            driver.update_progress(grid, [p.x_m, p.y_m]);
            if driver.progress > prev {
                stalled = 0;
            } else {
                stalled += 1;
                if stalled >= cfg.max_stalled_commands {
                    break;
                }
            }
        }
        let mut poses = vec![start_pose];
        let mut actions = Vec::with_capacity(env.step_log.len());
        let mut collided = Vec::with_capacity(env.step_log.len());
        for &(a, p, c) in &env.step_log {
            actions.push(a);
            poses.push(p);
            collided.push(c);
        }
        Ok(Replay {
            poses,
            actions,
            collided,
            commands,
            dense_route: driver.dense,
            dense_waypoint: driver.dense_wp,
            completed,
        })
    }
}
