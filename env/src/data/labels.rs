//! [`LabelAssembler`]: the geometry-owned labels of the anchors (paper appendix "Subtask, progress,
//! and observation annotation" and "Geometry-owned action and pixel-goal labels").
//!
//! * Subtask alignment: subtask `k` ends at the replay's closest approach to its last reference
//!   waypoint; the boundary is then repaired from the measured signed rotations: an executed turn run
//!   of at least `turn_preservation_rad` that starts within `arrival_tolerance_m` of the boundary
//!   waypoint is given to the subtask whose text names its direction (`left` for counter-clockwise,
//!   `right` for clockwise): to the next subtask (the boundary moves to the turn's first step) when
//!   that one names it, else to the current one (the boundary moves to the turn's last step).
//! * MOVE target: the executed trajectory from the anchor to the next retained anchor, cut at the end
//!   of the current subtask, densified to ≤ `target_spacing_m`; walking forward, a point is visible
//!   when it is traversable (navigable on the grid), its ground contact (z = 0) projects into the
//!   front panel (`move_target_front_only`, else any panel), the rendered depth at that pixel agrees
//!   with the point's camera depth within `depth_tolerance_m + depth_tolerance_quadratic · d²` (not
//!   occluded) and the surface seen there is floor (back-projected height within the floor band).
//!   Points within `blind_radius_m` before the first visible one are exempt (the pitched camera cannot
//!   see the floor at its feet); the first other invisible point ends the walk. The farthest visible
//!   point at least `min_target_m` away is the target; none means the anchor is dropped.
//! * TURN: direction from the measured rotation (`around` from 135°); the target (optional) is kept
//!   only when the post-turn trajectory has a visible point in the side panel the turn goes to (view
//!   compatible with the rotation) and a grounded entity is visible in that panel (the visible cue).
//! * STOP: only on the final subtask with the pose within the terminal tolerance of the goal.

use gvln_scenes::Scene;
use gvln_sim::math::Vec3;
use gvln_sim::nav::NavGrid;
use gvln_sim::robot::PlanarPose;
use gvln_sim::sensor::{CameraRig, NormalizedPoint, Observation, Projection};

use super::anchor_selector::TurnRun;
use super::replay::closest_approaches;
use super::{DataEngineConfig, GroundedEntity};
use crate::episode::Episode;
use crate::error::Result;
use crate::gear::FRONT_PANEL;
use crate::policy::floor_label;
use crate::protocol::{nu, Action, Target, TurnDirection};
use crate::route::polyline::subdivide;

/// Height band around z = 0 that counts as floor for a target pixel, metres.
const FLOOR_BAND_M: f32 = 0.06;

/// A labelled pixel goal.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelTarget {
    /// The pixel, normalized `[0, 1000]²`.
    pub point: NormalizedPoint,
    /// The executed-trajectory point it shows (world, metres, z = 0).
    pub world_m: [f32; 3],
    /// Its distance from the agent, metres.
    pub distance_m: f32,
    /// The panel it lies in (0 left, 1 front, 2 right).
    pub panel: usize,
    /// Its label: the floor it lies on (`kitchen floor`).
    pub label: String,
}

/// The label assembler of one replayed episode.
pub struct LabelAssembler<'a> {
    cfg: &'a DataEngineConfig,
    scene: &'a Scene,
    grid: &'a NavGrid,
    rig: &'a CameraRig,
    poses: &'a [PlanarPose],
    boundaries: Vec<usize>,
    subtask_count: usize,
    goal: [f32; 2],
    /// STOP tolerance, metres.
    pub terminal_tolerance_m: f32,
}

/// Whether `text` names a turn in direction `left` (true) or `right` (false).
fn names_turn(text: &str, left: bool) -> bool {
    let t = nu(text);
    let w = if left { "left" } else { "right" };
    t.split(|c: char| !c.is_alphanumeric()).any(|x| x == w)
}

impl<'a> LabelAssembler<'a> {
    /// The assembler for an episode replayed as `poses` (per step) with turn runs `turns`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        cfg: &'a DataEngineConfig,
        episode: &Episode,
        scene: &'a Scene,
        grid: &'a NavGrid,
        rig: &'a CameraRig,
        poses: &'a [PlanarPose],
        turns: &[TurnRun],
        terminal_tolerance_m: f32,
    ) -> Self {
        let boundaries = Self::subtask_boundaries(cfg, episode, poses, turns);
        LabelAssembler {
            cfg,
            scene,
            grid,
            rig,
            poses,
            subtask_count: boundaries.len() + 1,
            boundaries,
            goal: [episode.goal_position_m[0], episode.goal_position_m[1]],
            terminal_tolerance_m,
        }
    }

    /// Subtask boundaries as steps: `b[k]` is the first step of subtask `k + 1` (see the module docs).
    /// Empty without subtasks (the whole instruction is one).
    pub fn subtask_boundaries(
        cfg: &DataEngineConfig,
        episode: &Episode,
        poses: &[PlanarPose],
        turns: &[TurnRun],
    ) -> Vec<usize> {
        let subtasks = &episode.instruction.subtasks;
        if subtasks.len() < 2 {
            return Vec::new();
        }
        let wps: Vec<[f32; 2]> = episode.reference_path_m.iter().map(|p| [p[0], p[1]]).collect();
        let approach = closest_approaches(poses, &wps);
        let mut out = Vec::with_capacity(subtasks.len() - 1);
        let mut floor = 0usize;
        for k in 0..subtasks.len() - 1 {
            let w = subtasks[k].waypoint_end.min(wps.len() - 1);
            let mut b = approach[w].0;
            let wp = wps[w];
            let near = |s: usize| {
                let p = poses[s.min(poses.len() - 1)];
                (p.x_m - wp[0]).hypot(p.y_m - wp[1]) <= cfg.arrival_tolerance_m
            };
            if let Some(run) = turns
                .iter()
                .filter(|r| r.rotation_rad.abs() >= cfg.turn_preservation_rad && near(r.start_step))
                .min_by_key(|r| r.start_step.abs_diff(b))
            {
                let left = run.rotation_rad > 0.0;
                let next = &subtasks[k + 1];
                let cur = &subtasks[k];
                let in_text = |s: &crate::episode::Subtask| {
                    names_turn(&s.text, left) || s.checklist.iter().any(|c| names_turn(c, left))
                };
                if in_text(next) {
                    b = run.start_step;
                } else if in_text(cur) {
                    b = run.end_step;
                }
            }
            b = b.max(floor);
            floor = b;
            out.push(b);
        }
        out
    }

    /// The subtask boundaries (first step of each subtask after the first).
    pub fn boundaries(&self) -> &[usize] {
        &self.boundaries
    }

    /// The last step of the replay.
    pub fn last_step(&self) -> usize {
        self.poses.len() - 1
    }

    /// Number of subtasks (at least 1).
    pub fn subtask_count(&self) -> usize {
        self.subtask_count
    }

    /// The subtask current at `step`.
    pub fn subtask_at(&self, step: usize) -> usize {
        self.boundaries.iter().filter(|&&b| b <= step).count()
    }

    /// The last step of the subtask current at `step` (the end of its semantic segment).
    pub fn segment_end(&self, step: usize) -> usize {
        let k = self.subtask_at(step);
        match self.boundaries.get(k) {
            Some(&b) => b,
            None => self.poses.len() - 1,
        }
    }

    /// Straight-line distance from the pose at `step` to the goal, metres.
    pub fn goal_distance_m(&self, step: usize) -> f32 {
        let p = self.poses[step];
        (p.x_m - self.goal[0]).hypot(p.y_m - self.goal[1])
    }

    /// Whether STOP may be labelled at `step`: final subtask and within the terminal tolerance.
    pub fn stop_allowed(&self, step: usize) -> bool {
        self.subtask_at(step) + 1 == self.subtask_count && self.goal_distance_m(step) <= self.terminal_tolerance_m
    }

    /// The projection of the floor point `p` (world xy, z = 0) from `pose` if it is traversable
    /// and lands in one of `panels`: the part of [`Self::ground_pixel`] that needs no frame.
    fn ground_projection(&self, pose: &PlanarPose, p: [f32; 2], panels: &[usize]) -> Result<Option<Projection>> {
        if !self.grid.is_navigable(p) {
            return Ok(None);
        }
        let wfb = pose.world_from_base();
        let Some(proj) = self.rig.project_world_point(&wfb, Vec3::new(p[0], p[1], 0.0))? else {
            return Ok(None);
        };
        Ok(panels.contains(&proj.pixel.panel).then_some(proj))
    }

    /// Whether the floor point `p` (world xy, z = 0) is a visible target from `pose` in `obs`: its
    /// projection (panel, normalized point, camera depth) if so.
    fn ground_pixel(
        &self,
        pose: &PlanarPose,
        obs: &Observation,
        p: [f32; 2],
        panels: &[usize],
    ) -> Result<Option<(NormalizedPoint, usize)>> {
        let Some(proj) = self.ground_projection(pose, p, panels)? else {
            return Ok(None);
        };
        let wfb = pose.world_from_base();
        let (col, row) = self.rig.layout().stitched_from_panel_pixel(proj.pixel)?;
        let d = obs.depth_m[obs.index(col, row)];
        let tol = self.cfg.depth_tolerance_m + self.cfg.depth_tolerance_quadratic * proj.depth_m * proj.depth_m;
        if !(d > 0.0 && (d - proj.depth_m).abs() <= tol) {
            return Ok(None);
        }
        // The surface rendered at that pixel must be the floor itself (ground contact).
        let Some(q) = self.rig.point_from_pixel_depth(&wfb, obs, proj.pixel)? else {
            return Ok(None);
        };
        if q.z.abs() > FLOOR_BAND_M {
            return Ok(None);
        }
        // Normalized via the pixel centre, so the label pixel is the one whose depth was checked.
        let n = self.rig.layout().normalized_from_pixel(proj.pixel)?;
        Ok(Some((n, proj.pixel.panel)))
    }

    /// The farthest continuously visible point of the executed trajectory `from..=to` (densified)
    /// seen from the pose at `from` in `obs`, restricted to `panels`.
    fn farthest_visible(
        &self,
        from: usize,
        to: usize,
        obs: &Observation,
        panels: &[usize],
    ) -> Result<Option<PixelTarget>> {
        let pose = self.poses[from];
        let here = [pose.x_m, pose.y_m];
        let mut best: Option<PixelTarget> = None;
        for p in self.dense_window(from, to) {
            let d = (p[0] - here[0]).hypot(p[1] - here[1]);
            match self.ground_pixel(&pose, obs, p, panels)? {
                Some((n, panel)) => {
                    if d >= self.cfg.min_target_m {
                        best = Some(PixelTarget {
                            point: n,
                            world_m: [p[0], p[1], 0.0],
                            distance_m: d,
                            panel,
                            label: String::new(),
                        });
                    }
                }
                None if best.is_none() && d < self.cfg.blind_radius_m => {}
                None => break,
            }
        }
        Ok(best.map(|mut t| {
            t.label = floor_label(self.scene, [t.world_m[0], t.world_m[1]]);
            t
        }))
    }

    fn move_panels(&self) -> Vec<usize> {
        if self.cfg.move_target_front_only {
            vec![FRONT_PANEL]
        } else {
            (0..self.rig.layout().panel_count()).collect()
        }
    }

    /// The MOVE target of the anchor at `step` whose next retained anchor is at `next_step`, seen in
    /// `obs` (the frame at `step`); `None` when no genuine target is visible.
    pub fn move_target(&self, step: usize, next_step: usize, obs: &Observation) -> Result<Option<PixelTarget>> {
        let to = self.move_window_end(step, next_step);
        if to <= step {
            return Ok(None);
        }
        self.farthest_visible(step, to, obs, &self.move_panels())
    }

    /// Whether [`Self::move_target`] can find a target at all: some point of the window at least
    /// `min_target_m` away is traversable and projects into an allowed panel. `false` means it
    /// returns `None` whatever the frame, so the caller need not render one.
    pub fn move_target_possible(&self, step: usize, next_step: usize) -> Result<bool> {
        let to = self.move_window_end(step, next_step);
        if to <= step {
            return Ok(false);
        }
        let pose = self.poses[step];
        let panels = self.move_panels();
        for p in self.dense_window(step, to) {
            let d = (p[0] - pose.x_m).hypot(p[1] - pose.y_m);
            if d >= self.cfg.min_target_m && self.ground_projection(&pose, p, &panels)?.is_some() {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Last step of the MOVE window of the anchor at `step` whose next retained anchor is at
    /// `next_step`: cut at the end of the current subtask.
    fn move_window_end(&self, step: usize, next_step: usize) -> usize {
        next_step.min(self.segment_end(step)).min(self.poses.len() - 1)
    }

    /// The executed trajectory `from..=to` densified to ≤ `target_spacing_m`.
    fn dense_window(&self, from: usize, to: usize) -> Vec<[f32; 2]> {
        let xy: Vec<[f32; 2]> = self.poses[from..=to.max(from)].iter().map(|p| [p.x_m, p.y_m]).collect();
        subdivide(&xy, self.cfg.target_spacing_m)
    }

    /// The TURN label of a pre-turn anchor at `step` whose executed rotation is `rotation_rad`: the
    /// direction, and a target when the post-turn trajectory `post_from..=post_to` has a visible point
    /// in the panel the turn goes to and one of `entities` (the anchor's visible groundings) lies in
    /// that panel. The bool says whether a target was kept.
    pub fn turn_label(
        &self,
        step: usize,
        rotation_rad: f32,
        post_from: usize,
        post_to: usize,
        obs: &Observation,
        entities: &[GroundedEntity],
    ) -> Result<(Action, bool)> {
        let direction = if rotation_rad.abs() >= 0.75 * std::f32::consts::PI {
            TurnDirection::Around
        } else if rotation_rad > 0.0 {
            TurnDirection::Left
        } else {
            TurnDirection::Right
        };
        let last_panel = self.rig.layout().panel_count().saturating_sub(1);
        let panel = match direction {
            TurnDirection::Left => Some(0),
            TurnDirection::Right => Some(last_panel),
            TurnDirection::Around => None,
        };
        let mut target = None;
        if let Some(panel) = panel.filter(|&p| p != FRONT_PANEL) {
            let cue = entities.iter().any(|e| {
                NormalizedPoint::new(e.point[0] as i64, e.point[1] as i64)
                    .map(|n| self.rig.layout().pixel_from_normalized(n).panel == panel)
                    .unwrap_or(false)
            });
            if cue {
                // Seen from the pre-turn pose: the post-turn stretch of the trajectory.
                let pose = self.poses[step];
                let here = [pose.x_m, pose.y_m];
                let mut best: Option<(NormalizedPoint, [f32; 2])> = None;
                for p in self.dense_window(post_from, post_to) {
                    let d = (p[0] - here[0]).hypot(p[1] - here[1]);
                    match self.ground_pixel(&pose, obs, p, &[panel])? {
                        Some((n, _)) if d >= self.cfg.min_target_m => best = Some((n, p)),
                        Some(_) => {}
                        None if best.is_none() => {}
                        None => break,
                    }
                }
                target = best.map(|(n, p)| Target {
                    label: floor_label(self.scene, p),
                    point: [n.x(), n.y()],
                });
            }
        }
        let kept = target.is_some();
        Ok((Action::Turn { direction, target }, kept))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::AnchorSelector;
    use crate::episode::{Instruction, InstructionStyle, Subtask};
    use gvln_sim::frames::wrap_angle;
    use gvln_sim::robot::PrimitiveAction::{self, MoveForward as F, TurnLeft as L};

    fn drive(actions: &[PrimitiveAction]) -> Vec<PlanarPose> {
        let mut p = PlanarPose::new(0.0, 0.0, 0.0);
        let mut out = vec![p];
        for a in actions {
            p = match a {
                F => PlanarPose::new(
                    p.x_m + 0.25 * p.yaw_rad.cos(),
                    p.y_m + 0.25 * p.yaw_rad.sin(),
                    p.yaw_rad,
                ),
                L => PlanarPose::new(p.x_m, p.y_m, wrap_angle(p.yaw_rad + 15f32.to_radians())),
                _ => p,
            };
            out.push(p);
        }
        out
    }

    /// Two subtasks around a corner waypoint at (1.75, 0): the agent passes it at step 7 and turns
    /// left 90° in place at (2, 0) from step 8 to 14.
    fn episode(sub0: &str, sub1: &str) -> Episode {
        let text = format!("{sub0} {sub1}");
        let n0 = sub0.chars().count();
        let mut instruction = Instruction::new(text.clone(), InstructionStyle::R2r);
        instruction.subtasks = vec![
            Subtask {
                text: sub0.into(),
                char_start: 0,
                char_end: n0,
                checklist: vec!["sofa".into(), "hall".into()],
                waypoint_start: 0,
                waypoint_end: 1,
            },
            Subtask {
                text: sub1.into(),
                char_start: n0 + 1,
                char_end: text.chars().count(),
                checklist: vec!["door".into(), "rug".into()],
                waypoint_start: 1,
                waypoint_end: 2,
            },
        ];
        Episode {
            episode_id: "t".into(),
            trajectory_id: "t".into(),
            scene_id: "gvln/house_0".into(),
            house_seed: None,
            house_storeys: None,
            split: "train".into(),
            start_position_m: [0.0, 0.0, 0.0],
            start_heading_rad: 0.0,
            goal_position_m: [2.0, 2.0, 0.0],
            goal_radius_m: 3.0,
            reference_path_m: vec![[0.0, 0.0, 0.0], [1.75, 0.0, 0.0], [2.0, 2.0, 0.0]],
            geodesic_distance_m: None,
            instruction,
        }
    }

    /// The boundary moves to the turn's first step when the next subtask names the executed direction,
    /// to its last step when the current one does, and stays at the closest approach (step 7) when
    /// neither names it or the named direction is the opposite of the measured rotation.
    #[test]
    fn turn_boundaries_are_repaired_from_measured_rotation() {
        let cfg = DataEngineConfig::default();
        let mut acts = vec![F; 8];
        acts.extend([L; 6]);
        acts.extend([F; 8]);
        let poses = drive(&acts);
        let turns = AnchorSelector::turn_runs(&poses, &acts);
        assert_eq!((turns[0].start_step, turns[0].end_step), (8, 14));
        let b = |s0: &str, s1: &str| {
            let ep = episode(s0, s1);
            ep.validate().unwrap();
            LabelAssembler::subtask_boundaries(&cfg, &ep, &poses, &turns)
        };
        assert_eq!(b("walk past the sofa", "turn left and go to the door"), vec![8]);
        assert_eq!(b("walk past the sofa and turn left", "go to the door"), vec![14]);
        assert_eq!(b("walk past the sofa", "go to the door"), vec![7]);
        assert_eq!(b("walk past the sofa", "turn right at the door"), vec![7]);
    }

    /// Subtask lookup, segment ends and STOP: only on the last subtask within the tolerance.
    #[test]
    fn subtask_segments_and_stop() {
        let cfg = DataEngineConfig::default();
        let mut acts = vec![F; 8];
        acts.extend([L; 6]);
        acts.extend([F; 8]);
        let poses = drive(&acts);
        let turns = AnchorSelector::turn_runs(&poses, &acts);
        let ep = episode("walk past the sofa", "turn left and go to the door");
        let scene = Scene::empty("t", gvln_scenes::Rect::new([-1.0, -1.0], [4.0, 4.0]), 2.6);
        let grid = NavGrid::build(&scene, &cfg.agent.nav_grid_config()).unwrap();
        let rig = CameraRig::preset("groundingvln").unwrap();
        let l = LabelAssembler::new(&cfg, &ep, &scene, &grid, &rig, &poses, &turns, 0.35);
        assert_eq!((l.subtask_count(), l.subtask_at(7), l.subtask_at(8)), (2, 0, 1));
        assert_eq!((l.segment_end(0), l.segment_end(8)), (8, 22));
        // The last pose is (2, 2): on the goal.
        assert!(l.stop_allowed(22));
        // 0.25 m short of the goal is inside 0.35 m; 0.5 m short is not; the first subtask never stops.
        assert!(l.stop_allowed(21) && !l.stop_allowed(20) && !l.stop_allowed(7));
    }
}
