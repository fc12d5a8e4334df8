//! [`PixelOracle`]: the paper's gold decisions computed online (§3.3 "Progress-Aligned Pixel-Goal
//! Decision", appendix "Geometry-owned action and pixel-goal labels"), emitted as full protocol
//! text so the evaluator runs parse -> execute -> measure.
//!
//! At each decision:
//! 1. The reference path is densified to ≤ `spacing_m` along the navigation grid's geodesic
//!    between consecutive waypoints (so every route point is navigable); each subtask's segment
//!    ends at the dense index of its `waypoint_end`.
//! 2. Progress = the farthest route point within `reach_m` of the agent with a clear straight
//!    line on the grid (searched a bounded window ahead, never backwards); the current subtask
//!    advances when progress reaches its segment's end.
//! 3. Candidates are the route points after progress up to the segment end. Walking forward, a
//!    point counts as visible when its ground contact (z = 0) projects into the stitched view and
//!    the rendered depth at its pixel agrees with its camera depth within
//!    `depth_tolerance_m + depth_tolerance_quadratic · d²` (not occluded; the quadratic term
//!    absorbs stereo noise, which grows with d²) and it is navigable. Points nearer than
//!    `blind_radius_m` before the first visible one are exempt (a pitched camera cannot see the
//!    floor at its feet); the first other invisible point ends the walk. The farthest visible
//!    point, if at least `min_target_m` away, is the MOVE target.
//! 4. Otherwise: a segment whose end lies under the camera (within `blind_radius_m`, clear line)
//!    counts as reached and the next subtask is tried; STOP if on the final subtask within
//!    `stop_radius_m` of the goal (or within `blind_radius_m` geodesically: the goal is too close
//!    to be seen); else a MOVE to the farthest visible point of the grid geodesic towards the
//!    route point `far_probe_m` ahead (the route bends out of sight); else TURN left / right /
//!    around by the bearing of the route point `turn_probe_m` ahead (|bearing| ≥ 135° = around),
//!    never undoing the previous turn (which would oscillate).
//!
//! Groundings come from the instance buffer: up to `max_objects` visible non-structure objects
//! within `object_range_m` of the route ahead, largest mask first (≥ `min_mask_px` pixels), each at
//! the mask pixel nearest its centroid; `<prev_obj>` when the object was grounded at an earlier
//! decision, else `<obj>`.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use gvln_scenes::{category, Scene};
use gvln_sim::frames::wrap_angle;
use std::sync::Arc;

use gvln_sim::math::{Pose, Vec3};
use gvln_sim::nav::{DistanceField, LayeredDistanceField, LayeredNavGrid, NavGrid};
use gvln_sim::robot::{AgentConfig, PlanarPose};
use gvln_sim::sensor::{CameraRig, NormalizedPoint, Observation};

use crate::episode::Episode;
use crate::error::{EnvError, Result};
use crate::executor::ExecutedMotion;
use crate::gear::GoalMap;
use crate::gear::FRONT_PANEL;
use crate::policy::{DecisionInput, DecisionPolicy, DecisionPolicyFactory, DecisionReply, RouteGrid};
use crate::protocol::{motion_sentence, Action, Decision, MotionSummary, Target, TurnDirection};
use crate::route::polyline::subdivide;
use crate::task::route_analysis::room_at_height;

/// Pixel-oracle settings (metres, radians, pixels). Defaults in the field docs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PixelOracleConfig {
    /// Route densification spacing, metres (0.25).
    pub spacing_m: f32,
    /// Constant part of the depth-agreement tolerance, metres (0.15).
    pub depth_tolerance_m: f32,
    /// Quadratic part, metres per metre² of depth (0.02).
    pub depth_tolerance_quadratic: f32,
    /// Route points this close count as reached, metres (1.0).
    pub reach_m: f32,
    /// Floor nearer than this may be unseen (under the camera), metres (2.0).
    pub blind_radius_m: f32,
    /// A MOVE target nearer than this is not worth a decision, metres (0.5).
    pub min_target_m: f32,
    /// STOP within this of the goal on the final subtask, metres (0.75).
    pub stop_radius_m: f32,
    /// The TURN direction is the bearing of the route point this far ahead, metres (1.5).
    pub turn_probe_m: f32,
    /// When the route ahead is hidden, aim along the geodesic at the route point this far on,
    /// metres (4.0).
    pub far_probe_m: f32,
    /// When nothing else works, STOP on the final subtask within this geodesic distance of the
    /// goal, metres (2.5; success needs < 3).
    pub give_up_radius_m: f32,
    /// Objects grounded per decision (3).
    pub max_objects: usize,
    /// Smallest mask grounded, pixels (64, the paper's SAM 3 minimum).
    pub min_mask_px: u32,
    /// Objects farther than this from the route ahead are not grounded, metres (3.0).
    pub object_range_m: f32,
    /// MOVE targets only in the front panel, on the pixel's own floor point (false). GEAR takes a gold
    /// MOVE's F_t to be the front panel and scores a side-panel or off-floor MOVE as a hallucination
    /// (h_t), as the paper's data engine never labels one; the grounded env's gold therefore turns
    /// towards a route seen only from the side. Off for the `pixel-oracle` evaluation policy, which
    /// may act on the whole stitched view.
    pub front_panel_moves: bool,
}

impl Default for PixelOracleConfig {
    fn default() -> Self {
        PixelOracleConfig {
            spacing_m: 0.25,
            depth_tolerance_m: 0.15,
            depth_tolerance_quadratic: 0.02,
            reach_m: 1.0,
            blind_radius_m: 2.0,
            min_target_m: 0.5,
            stop_radius_m: 0.75,
            turn_probe_m: 1.5,
            far_probe_m: 4.0,
            give_up_radius_m: 2.5,
            max_objects: 3,
            min_mask_px: 64,
            object_range_m: 3.0,
            front_panel_moves: false,
        }
    }
}

/// The densified route and the subtask segments on it.
#[derive(Clone, Debug)]
struct Route {
    points: Vec<[f32; 3]>,
    /// Dense index of each subtask's last point (inclusive); one entry when there are no subtasks.
    segment_end: Vec<usize>,
}

/// One visible grounded object.
#[derive(Clone, Debug)]
struct SeenObject {
    id: u16,
    label: String,
    point: [u16; 2],
}

/// The pixel-goal oracle of one episode.
#[derive(Clone)]
pub struct PixelOracle {
    cfg: PixelOracleConfig,
    episode: Episode,
    route: Option<Route>,
    subtask: usize,
    progress: usize,
    grounded: BTreeSet<u16>,
    last_turn: Option<TurnDirection>,
    /// Decisions made so far: picks the phrasing, so that consecutive reasonings differ (GEAR's
    /// ρ_cross overrides a reasoning sharing ≥ 85% of its 4-grams with the previous one to −1).
    decisions: usize,
    /// While set, MOVE targets only in cells this map marks valid with at least this Q (see
    /// [`Self::gold_on_within`]).
    target_cells: Option<(GoalMap, f64)>,
    /// Quarter turns this oracle answered since the agent last moved or it answered a MOVE or STOP
    /// (a TURN around counts two).
    turns_in_place: u32,
}

impl PixelOracle {
    /// The oracle for `episode` (its reference path and subtasks).
    pub fn new(episode: &Episode, cfg: PixelOracleConfig) -> Result<Self> {
        for (name, v) in [
            ("spacing_m", cfg.spacing_m),
            ("reach_m", cfg.reach_m),
            ("stop_radius_m", cfg.stop_radius_m),
            ("turn_probe_m", cfg.turn_probe_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(EnvError::Config {
                    field: format!("pixel_oracle.{name}"),
                    reason: format!("must be finite and > 0, found {v}"),
                });
            }
        }
        if episode.reference_path_m.is_empty() {
            return Err(EnvError::Invalid(format!(
                "episode {}: empty reference path",
                episode.episode_id
            )));
        }
        Ok(PixelOracle {
            cfg,
            episode: episode.clone(),
            route: None,
            subtask: 0,
            progress: 0,
            grounded: BTreeSet::new(),
            last_turn: None,
            target_cells: None,
            turns_in_place: 0,
            decisions: 0,
        })
    }

    /// Index of the current subtask (0-based).
    pub fn subtask_index(&self) -> usize {
        self.subtask
    }

    fn build_route(&self, nav: RouteGrid) -> Route {
        let planar = matches!(nav, RouteGrid::Planar(_));
        let wps: Vec<[f32; 3]> = self
            .episode
            .reference_path_m
            .iter()
            .map(|p| [p[0], p[1], if planar { 0.0 } else { p[2] }])
            .collect();
        let mut points = vec![wps[0]];
        let mut wp_dense = vec![0usize];
        for w in wps.windows(2) {
            let leg = nav
                .shortest_path(w[0], w[1])
                .filter(|p| p.len() >= 2)
                .and_then(|p| nav.densify(&p, self.cfg.spacing_m))
                .unwrap_or_else(|| subdivide(&[w[0], w[1]], self.cfg.spacing_m));
            // the leg's first point is the previous waypoint (or its snap): already there
            points.extend_from_slice(&leg[1..]);
            // the waypoint itself ends the leg exactly
            *points.last_mut().expect("non-empty") = w[1];
            wp_dense.push(points.len() - 1);
        }
        let subtasks = &self.episode.instruction.subtasks;
        let segment_end = if subtasks.is_empty() {
            vec![points.len() - 1]
        } else {
            subtasks
                .iter()
                .map(|s| wp_dense[s.waypoint_end.min(wp_dense.len() - 1)])
                .collect()
        };
        Route { points, segment_end }
    }

    fn subtask_text(&self) -> String {
        let subtasks = &self.episode.instruction.subtasks;
        match subtasks.get(self.subtask) {
            Some(s) => s.text.clone(),
            None if self.episode.instruction.text.trim().is_empty() => "reach the goal".into(),
            None => self.episode.instruction.text.clone(),
        }
    }

    /// Whether the floor point `p` (world, z = its support height) is seen unoccluded from the
    /// cameras posed at `world_from_base` in `obs`; its normalized point if so.
    fn visible(
        &self,
        rig: &CameraRig,
        world_from_base: &Pose,
        obs: &Observation,
        p: [f32; 3],
    ) -> Result<Option<NormalizedPoint>> {
        point_visible(
            rig,
            world_from_base,
            obs,
            Vec3::new(p[0], p[1], p[2]),
            self.cfg.depth_tolerance_m,
            self.cfg.depth_tolerance_quadratic,
        )
    }

    /// The farthest continuously visible navigable point of `points` (walking from the start);
    /// its index and normalized point.
    fn farthest_visible(
        &self,
        rig: &CameraRig,
        world_from_base: &Pose,
        obs: &Observation,
        nav: RouteGrid,
        here: [f32; 3],
        points: &[[f32; 3]],
    ) -> Result<Option<(usize, NormalizedPoint)>> {
        let mut best = None;
        for (i, &p) in points.iter().enumerate() {
            let d = dist3(p, here);
            let mut seen = if nav.is_navigable(p) {
                self.visible(rig, world_from_base, obs, p)?
            } else {
                None
            };
            if let Some(n) = seen.filter(|_| self.cfg.front_panel_moves || matches!(nav, RouteGrid::Layered(_))) {
                // On stairs a depth that agrees is not enough: the pixel of a point near a
                // flight's open side may show the floor beside and below it, which is where the
                // executor would go. The pixel's own point must be the route point's surface (in
                // the front-panel mode too: GEAR checks the support under the pixel, and the
                // depth tolerance grows with d², enough to accept a wall's foot).
                let px = rig.layout().pixel_from_normalized(n);
                if self.cfg.front_panel_moves && px.panel != FRONT_PANEL {
                    seen = None;
                }
                let q = rig.point_from_pixel_depth(world_from_base, obs, px)?;
                if seen.is_some() && q.is_none_or(|q| (q.z - p[2]).abs() > 0.08 || (q.x - p[0]).hypot(q.y - p[1]) > 0.3)
                {
                    seen = None;
                }
            }
            match seen {
                Some(n) => {
                    // a point outside the allowed cells keeps the walk going but is no target
                    if d >= self.cfg.min_target_m && self.accepts(n) {
                        best = Some((i, n));
                    }
                }
                None if best.is_none() && d < self.cfg.blind_radius_m => {}
                None => break,
            }
        }
        Ok(best)
    }

    /// Whether `n` may be a MOVE target: inside an allowed cell of `target_cells`, if set.
    fn accepts(&self, n: NormalizedPoint) -> bool {
        self.target_cells
            .as_ref()
            .is_none_or(|(m, q_min)| m.allows([n.x(), n.y()], *q_min))
    }

    fn update_progress(&mut self, nav: RouteGrid, here: [f32; 3]) {
        let route = self.route.as_ref().expect("built");
        let last = route.points.len() - 1;
        let window_end = (self.progress + (12.0 / self.cfg.spacing_m) as usize).min(last);
        for i in self.progress..=window_end {
            let p = route.points[i];
            if dist3(p, here) <= self.cfg.reach_m && nav.segment_clear(here, p) {
                self.progress = i;
            }
        }
        while self.subtask + 1 < route.segment_end.len() && self.progress >= route.segment_end[self.subtask] {
            self.subtask += 1;
        }
    }

    /// The gold decision at the true `pose` for the rendered `obs` (whose depth may be noisy), on a
    /// single-storey house (feet at z = 0, the planar `grid`). See [`Self::gold_on`].
    #[allow(clippy::too_many_arguments)]
    pub fn gold(
        &mut self,
        pose: PlanarPose,
        obs: &Observation,
        rig: &CameraRig,
        scene: &Scene,
        grid: &NavGrid,
        last_motion: Option<&ExecutedMotion>,
    ) -> Result<Decision> {
        self.gold_on(pose, 0.0, obs, rig, scene, RouteGrid::Planar(grid), last_motion)
    }

    /// [`Self::gold_on`] with MOVE targets only in the cells `cells` marks valid with Q ≥ `q_min`
    /// (GEAR's goal map of the same state, built around another target: the caller checks the
    /// answer on the map rebuilt around its own). A route point outside them does not end the walk
    /// along the route; it is just not a target. The grounded env asks this when the plain gold's
    /// cell is not one GEAR retains, from the oracle's state before that call.
    #[allow(clippy::too_many_arguments)]
    pub fn gold_on_within(
        &mut self,
        (cells, q_min): (&GoalMap, f64),
        pose: PlanarPose,
        feet_z_m: f32,
        obs: &Observation,
        rig: &CameraRig,
        scene: &Scene,
        nav: RouteGrid,
        last_motion: Option<&ExecutedMotion>,
    ) -> Result<Decision> {
        self.target_cells = Some((cells.clone(), q_min));
        let gold = self.gold_on(pose, feet_z_m, obs, rig, scene, nav, last_motion);
        self.target_cells = None;
        gold
    }

    /// The gold decision at the true `pose` with the feet at `feet_z_m` (the cameras ride on
    /// it), the route followed on `nav`: the layered grid of a multi-storey house, where the
    /// route climbs and descends stairs and every route point is projected at its own support
    /// height. The first call fixes the grid the route is densified on.
    #[allow(clippy::too_many_arguments)]
    pub fn gold_on(
        &mut self,
        pose: PlanarPose,
        feet_z_m: f32,
        obs: &Observation,
        rig: &CameraRig,
        scene: &Scene,
        nav: RouteGrid,
        last_motion: Option<&ExecutedMotion>,
    ) -> Result<Decision> {
        if self.route.is_none() {
            self.route = Some(self.build_route(nav));
        }
        let here = [pose.x_m, pose.y_m, feet_z_m];
        // the agent moved (whatever the policy chose): a new place, a new sweep
        if last_motion.is_some_and(|m| m.distance_m > 0.05) {
            self.turns_in_place = 0;
        }
        let mut world_from_base = pose.world_from_base();
        world_from_base.translation.z = feet_z_m;
        self.update_progress(nav, here);
        let route = self.route.clone().expect("built");
        let last = route.points.len() - 1;
        let final_subtask = self.subtask + 1 >= route.segment_end.len();
        let seg_end = route.segment_end[self.subtask].max(self.progress);
        let goal = route.points[last];
        let goal_d = dist3(goal, here);
        let ahead: Vec<[f32; 3]> = route.points[self.progress..=seg_end.min(last)].to_vec();
        let objects = self.ground_objects(obs, rig, scene, &route.points[self.progress..])?;
        let recall = recall_sentence(last_motion);
        let perception = perception_sentence(&objects, &self.grounded);
        let subtask = self.subtask_text();
        let n_sub = route.segment_end.len();
        let v = self.decisions;
        let (k, left_m) = (self.subtask + 1, route_remaining(&route.points[self.progress..]));
        let progress_txt = pick(
            v,
            [
                format!("Progress Estimation: I am on subtask {k} of {n_sub}, \"{subtask}\"; {left_m:.1} m of the route remain."),
                format!("Progress Estimation: subtask {k} of {n_sub} (\"{subtask}\") is under way, with about {left_m:.1} m of the route left."),
                format!("Progress Estimation: working on \"{subtask}\", subtask {k} of {n_sub}; roughly {left_m:.1} m separate me from the goal."),
            ],
        );
        let mut action = None;
        let mut plan_txt = String::new();
        if final_subtask
            && (goal_d <= self.cfg.stop_radius_m || (self.progress == last && goal_d <= self.cfg.blind_radius_m))
        {
            action = Some(Action::Stop);
            plan_txt = pick(
                v,
                [
                    "Future Planning: every instruction condition is satisfied and the goal is here, so I stop.",
                    "Future Planning: all parts of the instruction are done and I stand at the goal, so I stop.",
                    "Future Planning: this is where the instruction ends and each condition holds, so I stop.",
                ],
            )
            .into();
        }
        if action.is_none() && !final_subtask {
            // The segment ends under the camera (unseeable): it counts as reached.
            let end = route.points[seg_end.min(last)];
            if dist3(end, here) < self.cfg.blind_radius_m && nav.segment_clear(here, end) {
                self.progress = self.progress.max(seg_end.min(last));
                self.subtask += 1;
                return self.gold_on(pose, feet_z_m, obs, rig, scene, nav, last_motion);
            }
        }
        // The executor could not act on the previous MOVE (no path from here): look elsewhere.
        let stuck = last_motion.is_some_and(|m| m.steps == 0 && m.goal_m.is_some());
        if action.is_none() && !stuck {
            let from = 1.min(ahead.len() - 1);
            if let Some((i, n)) = self.farthest_visible(rig, &world_from_base, obs, nav, here, &ahead[from..])? {
                let label = floor_label_at(scene, ahead[from + i]);
                let target = Target {
                    label: label.clone(),
                    point: [n.x(), n.y()],
                };
                let t = format!("<target>{label}|[{},{}]</target>", n.x(), n.y());
                plan_txt = pick(
                    v,
                    [
                        format!("Future Planning: the route of this subtask stays in view up to {t}, so I move there."),
                        format!("Future Planning: I can see the way ahead as far as {t}; I head there next."),
                        format!("Future Planning: the path stays visible until {t}, which is where I go now."),
                    ],
                );
                action = Some(Action::Move { target });
            }
        }
        if action.is_none() {
            // the route point to look for
            let probe = route.points[self.progress..]
                .iter()
                .find(|&&p| dist3(p, here) >= self.cfg.turn_probe_m)
                .copied()
                .unwrap_or(goal);
            let bearing = wrap_angle((probe[1] - here[1]).atan2(probe[0] - here[0]) - pose.yaw_rad);
            let goal_geo = nav.geodesic_m(here, goal).unwrap_or(goal_d);
            if final_subtask && goal_geo <= self.cfg.blind_radius_m {
                action = Some(Action::Stop);
                plan_txt = pick(
                    v,
                    [
                        "Future Planning: the goal is right in front of me and every condition is satisfied, so I stop.",
                        "Future Planning: the goal lies just ahead, within reach, and nothing of the instruction is left, so I stop.",
                        "Future Planning: I am next to the goal with every condition met, so I stop.",
                    ],
                )
                .into();
            } else if !stuck {
                // Hidden ahead (a corner, a door jamb, or the segment ends under the camera): the
                // farthest visible point of the grid geodesic towards the route `far_probe_m` on.
                let far = route.points[self.progress..]
                    .iter()
                    .find(|&&p| dist3(p, here) >= self.cfg.far_probe_m)
                    .copied()
                    .unwrap_or(goal);
                if let Some(dense) = nav
                    .shortest_path(here, far)
                    .and_then(|path| nav.densify(&path, self.cfg.spacing_m))
                {
                    let from = 1.min(dense.len() - 1);
                    if let Some((i, n)) =
                        self.farthest_visible(rig, &world_from_base, obs, nav, here, &dense[from..])?
                    {
                        let label = floor_label_at(scene, dense[from + i]);
                        let t = format!("<target>{label}|[{},{}]</target>", n.x(), n.y());
                        plan_txt = pick(
                            v,
                            [
                                format!("Future Planning: the route bends out of sight ahead; I move on towards it to {t}."),
                                format!("Future Planning: the way ahead curves out of view, so I advance along it to {t}."),
                                format!("Future Planning: beyond a bend the route is hidden; going to {t} brings me nearer to it."),
                            ],
                        );
                        action = Some(Action::Move {
                            target: Target {
                                label,
                                point: [n.x(), n.y()],
                            },
                        });
                    }
                }
            }
            if action.is_none() {
                // Still nothing (the view is blocked by a jamb beside the camera, say): the visible
                // floor point that brings the agent geodesically closest to the route ahead.
                let far = route.points[self.progress..]
                    .iter()
                    .find(|&&p| dist3(p, here) >= self.cfg.far_probe_m)
                    .copied()
                    .unwrap_or(goal);
                let accept = |n: NormalizedPoint| self.accepts(n);
                let only = FloorPick {
                    panel: self.cfg.front_panel_moves.then_some(FRONT_PANEL),
                    accept: &accept,
                    // A full sweep in place found nothing (at a corner whose far side is hidden,
                    // its near side under the cameras): step to the visible floor nearest the
                    // route ahead, even if no nearer than here, to look again from there.
                    gain_m: if self.cfg.front_panel_moves && self.turns_in_place >= 4 {
                        f32::NEG_INFINITY
                    } else {
                        0.3
                    },
                };
                let found = match (stuck, nav) {
                    (true, _) => None,
                    (false, RouteGrid::Planar(grid)) => {
                        best_visible_floor(rig, &pose, obs, grid, ([far[0], far[1]], self.cfg.min_target_m), only)?
                            .map(|(n, p)| (n, [p[0], p[1], 0.0]))
                    }
                    (false, RouteGrid::Layered(grid)) => best_visible_floor_layered(
                        rig,
                        &world_from_base,
                        obs,
                        grid,
                        (here, far),
                        self.cfg.min_target_m,
                        only,
                    )?,
                };
                if let Some((n, p)) = found {
                    let label = floor_label_at(scene, p);
                    let t = format!("<target>{label}|[{},{}]</target>", n.x(), n.y());
                    plan_txt = pick(
                        v,
                        [
                            format!("Future Planning: the route is hidden from here; I move to open floor towards it at {t}."),
                            format!("Future Planning: I cannot see the route from this spot, so I walk to the open floor at {t}, closer to it."),
                            format!("Future Planning: with the route out of sight, the clear floor at {t} is the best step towards it."),
                        ],
                    );
                    action = Some(Action::Move {
                        target: Target {
                            label,
                            point: [n.x(), n.y()],
                        },
                    });
                }
            }
            if action.is_none() && final_subtask && goal_geo <= self.cfg.give_up_radius_m {
                action = Some(Action::Stop);
                plan_txt = pick(
                    v,
                    [
                        "Future Planning: the goal is close but out of sight from everywhere I can look, so I stop here.",
                        "Future Planning: I am within a few steps of the goal, though no view shows it, so I stop here.",
                        "Future Planning: the goal must be just nearby, hidden from every direction I can see, so I stop here.",
                    ],
                )
                .into();
            }
            if action.is_none() {
                let mut direction = if bearing.abs() >= 0.75 * std::f32::consts::PI {
                    TurnDirection::Around
                } else if bearing >= 0.0 {
                    TurnDirection::Left
                } else {
                    TurnDirection::Right
                };
                // Never undo the previous turn (that oscillates): keep sweeping the same way.
                match (self.last_turn, direction) {
                    (Some(TurnDirection::Left), TurnDirection::Right) => direction = TurnDirection::Left,
                    (Some(TurnDirection::Right), TurnDirection::Left) => direction = TurnDirection::Right,
                    // With targets only in the front panel, a sweep must face all four quarters:
                    // left, left, around revisits the first heading and never faces the fourth.
                    (Some(d @ (TurnDirection::Left | TurnDirection::Right)), TurnDirection::Around)
                        if self.cfg.front_panel_moves =>
                    {
                        direction = d
                    }
                    _ => {}
                }
                let (side, turn) = (
                    match direction {
                        TurnDirection::Around => "behind me",
                        TurnDirection::Left => "to my left",
                        TurnDirection::Right => "to my right",
                    },
                    direction.as_str(),
                );
                plan_txt = pick(
                    v,
                    [
                        format!("Future Planning: the route continues {side} and is not in view, so I turn {turn}."),
                        format!("Future Planning: nothing of the route shows ahead; it lies {side}, so turning {turn} should bring it into view."),
                        format!("Future Planning: I cannot see where to go from this heading; the way on is {side}, hence I turn {turn}."),
                    ],
                );
                action = Some(Action::Turn {
                    direction,
                    target: None,
                });
            }
        }
        let action = action.expect("one branch decided");
        self.last_turn = match &action {
            Action::Turn { direction, .. } => Some(*direction),
            _ => None,
        };
        self.turns_in_place = match &action {
            Action::Turn { direction, .. } => {
                self.turns_in_place + if *direction == TurnDirection::Around { 2 } else { 1 }
            }
            _ => 0,
        };
        self.decisions += 1;
        let think = format!("History Recall: {recall} Current Perception: {perception} {progress_txt} {plan_txt}");
        for o in &objects {
            self.grounded.insert(o.id);
        }
        Decision::new(subtask, action, think)
            .map_err(|e| EnvError::Invalid(format!("pixel-oracle built an invalid decision: {e}")))
    }

    /// Visible non-structure objects near the route ahead, largest first.
    fn ground_objects(
        &self,
        obs: &Observation,
        rig: &CameraRig,
        scene: &Scene,
        ahead: &[[f32; 3]],
    ) -> Result<Vec<SeenObject>> {
        let multi = scene.is_multi_storey();
        let lut = scene.instance_lookup();
        let (w, h) = (obs.width_px as usize, obs.height_px as usize);
        // per instance: pixel count and coordinate sums (every 2nd pixel, so counts are x4)
        let mut stats: Vec<(u32, u64, u64)> = vec![(0, 0, 0); lut.len()];
        for y in (0..h).step_by(2) {
            for x in (0..w).step_by(2) {
                let id = obs.instance[y * w + x] as usize;
                if id == 0 || id >= lut.len() || lut[id] == 0 {
                    continue;
                }
                let s = &mut stats[id];
                s.0 += 1;
                s.1 += x as u64;
                s.2 += y as u64;
            }
        }
        let mut cands: Vec<(u32, u16)> = Vec::new();
        for (id, s) in stats.iter().enumerate() {
            if s.0 * 4 < self.cfg.min_mask_px {
                continue;
            }
            let o = &scene.objects[lut[id] as usize - 1];
            if category::STRUCTURE.contains(&o.category.as_str())
                || o.category.trim().is_empty()
                || o.category.contains('|')
            {
                continue;
            }
            let near = ahead.iter().step_by(2).any(|p| {
                (p[0] - o.position_m[0]).hypot(p[1] - o.position_m[1]) <= self.cfg.object_range_m
                        // on storeys: the landmark stands on the route point's floor, not one below or above
                        && (!multi || (-0.5..2.5).contains(&(o.position_m[2] - p[2])))
            });
            if near {
                cands.push((s.0, id as u16));
            }
        }
        cands.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        cands.truncate(self.cfg.max_objects);
        let mut out = Vec::new();
        for (_, id) in cands {
            let s = stats[id as usize];
            let (cx, cy) = (s.1 as f64 / s.0 as f64, s.2 as f64 / s.0 as f64);
            let mut best: Option<(f64, usize, usize)> = None;
            for y in 0..h {
                for x in 0..w {
                    if obs.instance[y * w + x] == id {
                        let d = (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2);
                        if best.is_none_or(|b| d < b.0) {
                            best = Some((d, x, y));
                        }
                    }
                }
            }
            let Some((_, x, y)) = best else { continue };
            let px = rig.layout().panel_pixel_from_stitched(x as u32, y as u32)?;
            let n = rig.layout().normalized_from_pixel(px)?;
            let o = &scene.objects[lut[id as usize] as usize - 1];
            out.push(SeenObject {
                id,
                label: o.category.clone(),
                point: [n.x(), n.y()],
            });
        }
        Ok(out)
    }
}

/// Whether the ground point `p` (world xy, z = 0) is seen unoccluded from `pose` in `obs`: it
/// projects into the stitched view and the rendered depth at its pixel agrees with its camera depth
/// `d` within `tol_m + tol_quadratic · d²`. Its normalized point if so (shared with the data engine).
pub(crate) fn ground_point_visible(
    rig: &CameraRig,
    pose: &PlanarPose,
    obs: &Observation,
    p: [f32; 2],
    tol_m: f32,
    tol_quadratic: f32,
) -> Result<Option<NormalizedPoint>> {
    point_visible(
        rig,
        &pose.world_from_base(),
        obs,
        Vec3::new(p[0], p[1], 0.0),
        tol_m,
        tol_quadratic,
    )
}

/// [`ground_point_visible`] for any world point `p`, the cameras posed at `world_from_base`.
fn point_visible(
    rig: &CameraRig,
    world_from_base: &Pose,
    obs: &Observation,
    p: Vec3,
    tol_m: f32,
    tol_quadratic: f32,
) -> Result<Option<NormalizedPoint>> {
    let Some(proj) = rig.project_world_point(world_from_base, p)? else {
        return Ok(None);
    };
    let (col, row) = rig.layout().stitched_from_panel_pixel(proj.pixel)?;
    let d = obs.depth_m[obs.index(col, row)];
    let tol = tol_m + tol_quadratic * proj.depth_m * proj.depth_m;
    Ok((d > 0.0 && (d - proj.depth_m).abs() <= tol).then_some(proj.normalized))
}

/// [`best_visible_floor`] on a layered grid: the visible standable floor, tread or landing pixel
/// (every 4th; its point within 6 cm of a node's height) geodesically closest to `toward`, at
/// least `min_m` from `here` (feet height in z) and closer to `toward` than the agent by 0.3 m;
/// with the point at its support height. Only pixels of stitched panel `panel`, if given.
fn best_visible_floor_layered(
    rig: &CameraRig,
    world_from_base: &Pose,
    obs: &Observation,
    grid: &Arc<LayeredNavGrid>,
    (here, toward): ([f32; 3], [f32; 3]),
    min_m: f32,
    only: FloorPick<'_>,
) -> Result<Option<(NormalizedPoint, [f32; 3])>> {
    let Ok(field) = LayeredDistanceField::from_goal(Arc::clone(grid), [toward[0], toward[1]], toward[2]) else {
        return Ok(None);
    };
    let Some(d_here) = field.distance_m([here[0], here[1]], here[2]).or_else(|| {
        grid.snap([here[0], here[1]].into(), here[2], 6)
            .and_then(|n| field.node_distance_m(n))
    }) else {
        return Ok(None);
    };
    nearest_visible_surface(
        rig,
        world_from_base,
        obs,
        ([here[0], here[1]], d_here),
        (min_m, only),
        |p| {
            let n = grid
                .node_at([p.x, p.y].into(), p.z)
                .filter(|&n| (grid.node_z_m[n] - p.z).abs() <= 0.06)?;
            Some((field.node_distance_m(n)?, [p.x, p.y, grid.node_z_m[n]]))
        },
    )
}

/// Which pixels a floor scan may pick, and how much geodesically nearer the target than the agent
/// their point must be.
#[derive(Clone, Copy)]
struct FloorPick<'a> {
    /// Only pixels of this stitched panel, if given.
    panel: Option<usize>,
    /// Only pixels whose normalized point this accepts.
    accept: &'a dyn Fn(NormalizedPoint) -> bool,
    /// The required gain, metres (0.3; −∞ takes the nearest to the target whatever the agent's).
    gain_m: f32,
}

impl FloorPick<'_> {
    /// Any pixel that brings the agent 0.3 m nearer.
    const ANY: FloorPick<'static> = FloorPick {
        panel: None,
        accept: &|_| true,
        gain_m: 0.3,
    };
}

/// The visible, navigable floor pixel (every 4th, true pose) whose point is geodesically closest
/// to `toward`, at least `min_m` away and closer to `toward` than the agent by `only.gain_m`; only
/// pixels `only` allows.
fn best_visible_floor(
    rig: &CameraRig,
    pose: &PlanarPose,
    obs: &Observation,
    grid: &NavGrid,
    (toward, min_m): ([f32; 2], f32),
    only: FloorPick<'_>,
) -> Result<Option<(NormalizedPoint, [f32; 2])>> {
    let Ok(field) = DistanceField::from_goal(grid, toward) else {
        return Ok(None);
    };
    planar_visible_floor(&field, rig, pose, obs, grid, (min_m, only))
}

/// [`best_visible_floor`] with the distance field towards the target already built (callers that ask
/// for the same target repeatedly keep its field).
pub(crate) fn best_visible_floor_in(
    field: &DistanceField,
    rig: &CameraRig,
    pose: &PlanarPose,
    obs: &Observation,
    grid: &NavGrid,
    min_m: f32,
) -> Result<Option<(NormalizedPoint, [f32; 2])>> {
    planar_visible_floor(field, rig, pose, obs, grid, (min_m, FloorPick::ANY))
}

fn planar_visible_floor(
    field: &DistanceField,
    rig: &CameraRig,
    pose: &PlanarPose,
    obs: &Observation,
    grid: &NavGrid,
    (min_m, only): (f32, FloorPick<'_>),
) -> Result<Option<(NormalizedPoint, [f32; 2])>> {
    let here = [pose.x_m, pose.y_m];
    let Some(d_here) = field
        .distance_m(here)
        .or_else(|| grid.snap(here, None).and_then(|s| field.distance_m(s)))
    else {
        return Ok(None);
    };
    nearest_visible_surface(rig, &pose.world_from_base(), obs, (here, d_here), (min_m, only), |p| {
        let xy = [p.x, p.y];
        if p.z.abs() > 0.06 || !grid.is_navigable(xy) {
            return None;
        }
        Some((field.distance_m(xy)?, xy))
    })
}

/// The scan [`best_visible_floor_in`] and [`best_visible_floor_layered`] share: over every 4th
/// stitched pixel's world point at least `min_m` (horizontally) from `here`, `surface` gives the
/// point's distance to the target and the standable point itself (`None`: not floor there, or
/// not reached); the smallest distance below `d_here - pick.gain_m` wins, among the pixels `pick`
/// allows.
fn nearest_visible_surface<P>(
    rig: &CameraRig,
    world_from_base: &Pose,
    obs: &Observation,
    (here, d_here): ([f32; 2], f32),
    (min_m, pick): (f32, FloorPick<'_>),
    surface: impl Fn(Vec3) -> Option<(f32, P)>,
) -> Result<Option<(NormalizedPoint, P)>> {
    let l = rig.layout();
    let mut best: Option<(f32, NormalizedPoint, P)> = None;
    for row in (0..l.height_px()).step_by(4) {
        for col in (0..l.width_px()).step_by(4) {
            let px = l.panel_pixel_from_stitched(col, row)?;
            if pick.panel.is_some_and(|k| px.panel != k) {
                continue;
            }
            let Some(p) = rig.point_from_pixel_depth(world_from_base, obs, px)? else {
                continue;
            };
            if (p.x - here[0]).hypot(p.y - here[1]) < min_m {
                continue;
            }
            let Some((d, q)) = surface(p) else { continue };
            if d < d_here - pick.gain_m && best.as_ref().is_none_or(|b| d < b.0) {
                let n = l.normalized_from_pixel(px)?;
                if (pick.accept)(n) {
                    best = Some((d, n, q));
                }
            }
        }
    }
    Ok(best.map(|(_, n, q)| (n, q)))
}

/// Euclidean distance of two world points (z = 0 throughout on one storey: the planar distance).
fn dist3(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn route_remaining(points: &[[f32; 3]]) -> f32 {
    points.windows(2).map(|w| dist3(w[0], w[1])).sum()
}

/// Phrasing `v` (cycled) of interchangeable sentences.
fn pick<T, const N: usize>(v: usize, variants: [T; N]) -> T {
    variants.into_iter().nth(v % N).expect("v % N < N")
}

/// The motion sentence of the P_motion grammar ([`motion_sentence`]), so GEAR's motion check reads
/// back what was executed (a turn of ±180° is "turned around", whose sign the wrap decides).
fn recall_sentence(m: Option<&ExecutedMotion>) -> String {
    match m {
        // the grammar's own sentence for no motion: GEAR checks the first decision against zero motion
        None => "I have not moved yet.".into(),
        Some(m) => {
            motion_sentence(&MotionSummary::from(m)).unwrap_or_else(|e| format!("I cannot tell how I moved ({e})."))
        }
    }
}

fn perception_sentence(objects: &[SeenObject], grounded: &BTreeSet<u16>) -> String {
    if objects.is_empty() {
        return "I see no instruction-relevant landmark near the route.".into();
    }
    let parts: Vec<String> = objects
        .iter()
        .map(|o| {
            let tag = if grounded.contains(&o.id) { "prev_obj" } else { "obj" };
            format!("<{tag}>{}|[{},{}]</{tag}>", o.label, o.point[0], o.point[1])
        })
        .collect();
    format!("I see {}.", parts.join(", "))
}

/// [`floor_label`] of a point at its support height `p[2]` (the room on that storey; a point on a
/// flight is "stairs").
fn floor_label_at(scene: &Scene, p: [f32; 3]) -> String {
    if !scene.is_multi_storey() {
        return floor_label(scene, [p[0], p[1]]);
    }
    let on_flight = scene.storeys.iter().all(|s| (s.floor_z_m - p[2]).abs() > 0.05);
    match room_at_height(scene, [p[0], p[1]], p[2]) {
        _ if on_flight => "stairs".into(),
        Some(room) => format!("{} floor", room.kind.noun()),
        None => "floor".into(),
    }
}

/// The target label: the floor of the room the target point lies in.
pub(crate) fn floor_label(scene: &Scene, p: [f32; 2]) -> String {
    match scene.room_at(p) {
        Some(room) => format!("{} floor", room.kind.noun()),
        None => "floor".into(),
    }
}

/// The `pixel-oracle` policy: [`PixelOracle::gold`] as protocol text.
pub struct PixelOraclePolicy {
    oracle: PixelOracle,
}

impl DecisionPolicy for PixelOraclePolicy {
    fn decide(&mut self, input: &DecisionInput) -> Result<DecisionReply> {
        let d = self.oracle.gold_on(
            input.true_pose,
            input.oracle.agent_z_m,
            input.observation,
            input.rig,
            input.oracle.scene,
            RouteGrid::for_field(input.oracle.grid, input.oracle.goal_field),
            input.last_motion,
        )?;
        Ok(DecisionReply::Text(d.to_text()))
    }
}

/// Factory of [`PixelOraclePolicy`] (`gvln eval --policy pixel-oracle`).
#[derive(Clone, Debug, Default)]
pub struct PixelOracleFactory {
    /// Oracle settings.
    pub config: PixelOracleConfig,
}

impl DecisionPolicyFactory for PixelOracleFactory {
    fn name(&self) -> String {
        "pixel-oracle".into()
    }

    fn make(&self, episode: &Episode, _agent: &AgentConfig, _seed: u64) -> Result<Box<dyn DecisionPolicy>> {
        Ok(Box::new(PixelOraclePolicy {
            oracle: PixelOracle::new(episode, self.config.clone())?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::InstructionStyle;
    use crate::protocol::{parse_decision, GroundingKind};
    use crate::task::{EpisodeGenConfig, EpisodeGenerator, HouseContext, Split};
    use gvln_sim::render::{RenderScratch, Renderer};

    /// Every `<obj>` / `<prev_obj>` point lies on a pixel of an instance whose category is its
    /// label (the renderer's instance buffer is the independent truth), the `<target>` of a MOVE
    /// is a floor pixel whose depth agrees with the route point, and the text parses.
    #[test]
    fn groundings_land_in_their_masks_and_targets_on_the_floor() {
        let gen = EpisodeGenerator::new(EpisodeGenConfig {
            episodes_per_house: 2,
            ..Default::default()
        })
        .unwrap();
        let set = gen.generate(Split::ValUnseen, 4, InstructionStyle::R2r, 7).unwrap();
        let agent = AgentConfig::r2r_ce();
        let rig = CameraRig::preset("groundingvln").unwrap();
        let (mut objects, mut moves) = (0, 0);
        for ep in &set.episodes {
            let ctx = HouseContext::build(&Default::default(), &agent, ep.house_seed.unwrap()).unwrap();
            let renderer = Renderer::new(&ctx.scene);
            let mut obs = Observation::for_rig(&rig);
            let mut oracle = PixelOracle::new(ep, PixelOracleConfig::default()).unwrap();
            // the start pose and three headings around it
            for k in 0..4 {
                let s = ep.start_position_m;
                let pose = PlanarPose::new(
                    s[0],
                    s[1],
                    ep.start_heading_rad + k as f32 * std::f32::consts::FRAC_PI_2,
                );
                rig.render(
                    &renderer,
                    &pose.world_from_base(),
                    &mut obs,
                    &mut RenderScratch::default(),
                )
                .unwrap();
                let d = oracle.gold(pose, &obs, &rig, &ctx.scene, &ctx.grid, None).unwrap();
                let parsed = parse_decision(&d.to_text()).unwrap();
                assert_eq!(parsed, d);
                for g in &d.groundings {
                    let n = NormalizedPoint::new(g.point[0] as i64, g.point[1] as i64).unwrap();
                    let px = rig.layout().pixel_from_normalized(n);
                    let (c, r) = rig.layout().stitched_from_panel_pixel(px).unwrap();
                    let i = obs.index(c, r);
                    match g.kind {
                        GroundingKind::Target => {
                            let p = rig
                                .point_from_pixel_depth(&pose.world_from_base(), &obs, px)
                                .unwrap()
                                .unwrap();
                            assert!(p.z.abs() < 0.05, "target off the floor: {p:?}");
                            assert!(ctx.grid.is_navigable([p.x, p.y]) || ctx.grid.snap([p.x, p.y], None).is_some());
                            moves += 1;
                        }
                        _ => {
                            let id = obs.instance[i];
                            let o = ctx.scene.object(id).unwrap_or_else(|| panic!("{g:?} is on background"));
                            assert_eq!(o.category, g.label, "{g:?}");
                            objects += 1;
                        }
                    }
                }
            }
        }
        assert!(
            objects >= 4 && moves >= 2,
            "objects {objects}, moves {moves}: the test must exercise both"
        );
    }
}
