//! One GEAR anchor: a decision point with its stitched RGB-D, rig, pose, route and annotations, and the
//! construction of its execution-aware goal reward map.

use gvln_sim::math::{Pose, Vec3};
use gvln_sim::sensor::{CameraRig, NormalizedPoint, Observation};

use super::{
    kappa, score_point, GearConfig, GoalMap, PointGeometry, PointScore, RewardAnchor, RouteProjector, SupportParams,
    SupportSurface,
};
use crate::protocol::{instance_at, nu, Action, Decision, MotionSummary, COORD_MAX};
use crate::{EnvError, Result};
use gvln_sim::robot::PlanarPose;

/// The stitched panel index of the front camera (left | front | right).
pub const FRONT_PANEL: usize = 1;

/// A decision point (world frame, Z up, metres).
#[derive(Debug, Clone)]
pub struct Anchor {
    /// The stitched observation (RGB, depth z-distance in m with 0 = invalid, instance ids).
    pub obs: Observation,
    /// The rig that rendered `obs` (intrinsics and mounts).
    pub rig: CameraRig,
    /// The agent base pose.
    pub world_from_base: Pose,
    /// The reference route in world XY (m), from its start.
    pub route_xy_m: Vec<[f64; 2]>,
    /// The annotated action ā_t, with d̄_t and the annotated pixel goal p̄_t where it has them.
    pub gold_action: Action,
    /// The annotated subtask c̄_t.
    pub gold_subtask: String,
    /// The teacher grounding labels L*_t.
    pub teacher_labels: Vec<String>,
    /// The previous decision's reasoning.
    pub previous_reasoning: Option<String>,
    /// The recorded recent motion.
    pub recent_motion: Option<MotionSummary>,
}

/// The anchor-level quantities every point shares.
#[derive(Debug, Clone)]
pub struct AnchorFrame {
    /// P_t^a, the agent position (base origin).
    pub agent_m: Vec3,
    /// P_t^*, the annotated endpoint.
    pub target_m: Vec3,
    /// s_t^a.
    pub s_agent_m: f64,
    /// s_t^*.
    pub s_star_m: f64,
    /// κ_t.
    pub kappa: f64,
    /// The reconstructed support surface.
    pub support: SupportSurface,
    /// P_t of every stitched pixel (row-major `[H, W]`), `None` where depth is invalid.
    pub endpoints_m: Vec<Option<Vec3>>,
    /// The reference route, prepared for s(p) and d⊥(p).
    pub route: RouteProjector,
}

/// Per normalized x: (stitched column, panel); per normalized y: row.
pub(super) type PixelTables = (Vec<(usize, usize)>, Vec<usize>);

/// Where each integer normalized coordinate lands in the stitched image: per x its stitched column and panel,
/// per y its row. [`gvln_sim::sensor::StitchedLayout::pixel_from_normalized`] maps x and y separately
/// (`⌊x·W/1000⌋`, `⌊y·H/1000⌋`), so two 1001-entry tables replace a lookup per coordinate.
pub(super) fn pixel_luts(layout: &gvln_sim::sensor::StitchedLayout) -> Result<PixelTables> {
    let mut cols = Vec::with_capacity(usize::from(COORD_MAX) + 1);
    let mut rows = Vec::with_capacity(usize::from(COORD_MAX) + 1);
    for c in 0..=i64::from(COORD_MAX) {
        let px = layout.pixel_from_normalized(NormalizedPoint::new(c, 0)?);
        let (col, _) = layout.stitched_from_panel_pixel(px)?;
        cols.push((col as usize, px.panel));
        rows.push(layout.pixel_from_normalized(NormalizedPoint::new(0, c)?).v_px as usize);
    }
    Ok((cols, rows))
}

fn dist(a: Vec3, b: Vec3) -> f64 {
    f64::from((a - b).length())
}

impl Anchor {
    /// Checks a prompt's context images against this anchor (`who` names the anchor in the
    /// error): at most [`crate::protocol::MAX_CONTEXT_IMAGES`], each as many bytes as the
    /// anchor's stitched RGB. `lens` are the images' byte lengths, oldest first.
    pub fn check_context_images(&self, who: &str, lens: &[usize]) -> Result<()> {
        let max = crate::protocol::MAX_CONTEXT_IMAGES;
        if lens.len() > max {
            return Err(EnvError::Invalid(format!(
                "{who}: {} context images, at most {max} are allowed",
                lens.len()
            )));
        }
        let n = self.obs.rgb.len();
        if let Some(k) = lens.iter().position(|&l| l != n) {
            return Err(EnvError::Invalid(format!(
                "{who}: context image {k} has {} bytes, the stitched RGB has {n}",
                lens[k]
            )));
        }
        Ok(())
    }

    /// The anchor at a live closed-loop state: the true `pose`, the rendered `obs` of `rig`, the episode's
    /// `reference_path_m` (world, only x/y are used) and the gold decision there (e.g. from
    /// [`crate::policy::PixelOracle::gold`]), whose action, subtask and evidence labels (the teacher
    /// grounding labels, deduplicated after ν) are annotated. Errors on an observation not made for `rig`
    /// or a reference path with fewer than two points.
    pub fn from_live(
        pose: PlanarPose,
        obs: Observation,
        rig: CameraRig,
        reference_path_m: &[[f32; 3]],
        gold: &Decision,
        previous_reasoning: Option<String>,
        recent_motion: Option<MotionSummary>,
    ) -> Result<Anchor> {
        let layout = rig.layout();
        if (obs.width_px, obs.height_px) != (layout.width_px(), layout.height_px()) {
            return Err(EnvError::Invalid(format!(
                "gear anchor: observation is {}x{}, the rig's stitched view is {}x{}",
                obs.width_px,
                obs.height_px,
                layout.width_px(),
                layout.height_px()
            )));
        }
        if reference_path_m.len() < 2 {
            return Err(EnvError::Invalid(format!(
                "gear anchor: the reference path has {} points, at least 2 are needed",
                reference_path_m.len()
            )));
        }
        let mut teacher_labels: Vec<String> = Vec::new();
        for g in gold.evidence() {
            if !teacher_labels.iter().any(|l| nu(l) == nu(&g.label)) {
                teacher_labels.push(g.label.clone());
            }
        }
        Ok(Anchor {
            obs,
            rig,
            world_from_base: pose.world_from_base(),
            route_xy_m: reference_path_m
                .iter()
                .map(|p| [f64::from(p[0]), f64::from(p[1])])
                .collect(),
            gold_action: gold.action.clone(),
            gold_subtask: gold.subtask.clone(),
            teacher_labels,
            previous_reasoning,
            recent_motion,
        })
    }

    /// The anchor with the agent's feet at height `z_m` (world, metres): a multi-storey state's
    /// observation is rendered from the feet height, so its pixels unproject from there and the
    /// support surface is seeded there (Δh on a staircase is measured from the tread the agent
    /// stands on). [`Anchor::from_live`] takes a planar pose (feet at 0); 0 changes nothing.
    pub fn with_feet_z(mut self, z_m: f32) -> Anchor {
        self.world_from_base.translation.z = z_m;
        self
    }

    /// C_t's mask test: whether normalized `point` falls inside a visible instance whose category equals
    /// `label` after ν (`category_of`: instance id → category, `None` for background / unknown). Errors on
    /// a point outside [0, 1000]² or an instance buffer not of the rig's size.
    pub fn mask_contains(
        &self,
        label: &str,
        point: [u16; 2],
        category_of: &dyn Fn(u16) -> Option<String>,
    ) -> Result<bool> {
        let id = instance_at(self.rig.layout(), &self.obs.instance, point)?;
        Ok(id != 0 && category_of(id).is_some_and(|c| nu(&c) == nu(label)))
    }

    /// The agent position P_t^a (the base origin in the world).
    pub fn agent_m(&self) -> Vec3 {
        self.world_from_base.translation
    }

    /// The endpoint P_t(p) of normalized point `p` by depth unprojection (`None` where depth is invalid).
    pub fn endpoint(&self, p: [u16; 2]) -> Result<Option<Vec3>> {
        let np = NormalizedPoint::new(i64::from(p[0]), i64::from(p[1]))?;
        Ok(self.rig.point_from_normalized(&self.world_from_base, &self.obs, np)?)
    }

    /// The normalized x range `[x0, x1]` of the front panel (at mid-height).
    pub fn front_x(&self) -> [u16; 2] {
        front_x_of(self.rig.layout())
    }

    /// The reward-side view of this anchor.
    pub fn reward_anchor(&self) -> RewardAnchor {
        RewardAnchor {
            gold_action: self.gold_action.clone(),
            gold_subtask: self.gold_subtask.clone(),
            teacher_labels: self.teacher_labels.clone(),
            previous_reasoning: self.previous_reasoning.clone(),
            recent_motion: self.recent_motion,
            front_x: self.front_x(),
        }
    }

    /// The support surface and P*, s^a, s*, κ. Errors when the gold action has no target, the gold point
    /// has no valid depth, or the route has fewer than two points.
    pub fn frame(&self, cfg: &GearConfig, support: &SupportParams) -> Result<AnchorFrame> {
        let gold = self
            .gold_action
            .target()
            .ok_or_else(|| EnvError::Invalid("gear anchor: the gold action has no pixel goal".into()))?;
        let target_m = self.endpoint(gold.point)?.ok_or_else(|| {
            EnvError::Invalid(format!(
                "gear anchor: no valid depth at the gold pixel goal {:?}",
                gold.point
            ))
        })?;
        let agent_m = self.agent_m();
        let route = RouteProjector::new(&self.route_xy_m)
            .ok_or_else(|| EnvError::Invalid("gear anchor: the route needs at least 2 points".into()))?;
        let proj = |v: Vec3| route.project([f64::from(v.x), f64::from(v.y)]);
        let (s_agent_m, _) = proj(agent_m);
        let (s_star_m, _) = proj(target_m);
        let endpoints_m = self.unproject_all()?;
        let horizontal = self.horizontal_test(&endpoints_m, support.min_normal_z);
        let surface = SupportSurface::build_from_pixels(&endpoints_m, horizontal, agent_m, support);
        Ok(AnchorFrame {
            agent_m,
            target_m,
            s_agent_m,
            s_star_m,
            kappa: kappa(dist(target_m, agent_m), cfg),
            support: surface,
            endpoints_m,
            route,
        })
    }

    /// Whether stitched pixel `i`'s surface is horizontal: the unit normal of the cross product of its
    /// horizontal and vertical image-neighbour differences has |n_z| ≥ `min_normal_z`. Of the two
    /// neighbours along an axis (same panel) the nearer endpoint is used, so an occlusion edge does not
    /// bend the normal; a pixel without a neighbour on an axis is not horizontal.
    pub(super) fn horizontal_test<'e>(
        &self,
        endpoints_m: &'e [Option<Vec3>],
        min_normal_z: f32,
    ) -> impl FnMut(usize) -> bool + 'e {
        let layout = self.rig.layout();
        let (w, h) = (layout.width_px() as usize, layout.height_px() as usize);
        // Per stitched column: its position in its panel and the panel's width ((0, 0): no panel).
        let mut cols = vec![(0usize, 0usize); w];
        for panel in 0..layout.panel_count() {
            let (x0, pw) = (
                layout.panel_x_offset_px(panel) as usize,
                layout.panel_width_px(panel) as usize,
            );
            for (u, c) in cols[x0..x0 + pw].iter_mut().enumerate() {
                *c = (u, pw);
            }
        }
        let nearer = |e: Vec3, a: Option<Vec3>, b: Option<Vec3>| match (a, b) {
            (Some(a), Some(b)) => Some(if (a - e).length_squared() <= (b - e).length_squared() {
                a - e
            } else {
                e - b
            }),
            (Some(a), None) => Some(a - e),
            (None, Some(b)) => Some(e - b),
            (None, None) => None,
        };
        move |i: usize| {
            let Some(e) = endpoints_m[i] else { return false };
            let (row, col) = (i / w, i % w);
            let (u, pw) = cols[col];
            let right = (u + 1 < pw).then(|| endpoints_m[i + 1]).flatten();
            let left = (u > 0).then(|| endpoints_m[i - 1]).flatten();
            let down = (row + 1 < h).then(|| endpoints_m[i + w]).flatten();
            let up = (row > 0).then(|| endpoints_m[i - w]).flatten();
            match (nearer(e, right, left), nearer(e, down, up)) {
                (Some(dh), Some(dv)) => {
                    let n = dh.cross(dv);
                    let len = n.length();
                    len > 0.0 && n.z.abs() >= min_normal_z * len
                }
                _ => false,
            }
        }
    }

    /// P_t of every stitched pixel centre (row-major `[H, W]`). The pinhole ray is affine in the pixel
    /// position (`camera_ray` = ((u − cx)/fx, (v − cy)/fy, 1) rotated), so each panel's world ray is
    /// evaluated from three exact rays instead of once per pixel; the agreement with
    /// [`CameraRig::point_from_pixel_depth`] is tested.
    fn unproject_all(&self) -> Result<Vec<Option<Vec3>>> {
        let layout = self.rig.layout();
        let (w, h) = (layout.width_px() as usize, layout.height_px() as usize);
        if self.obs.depth_m.len() != w * h {
            return Err(EnvError::Invalid(format!(
                "gear anchor: depth has {} pixels, the rig's stitched view needs {}",
                self.obs.depth_m.len(),
                w * h
            )));
        }
        let mut out = vec![None; w * h];
        for panel in 0..layout.panel_count() {
            let ray = |u: f32, v: f32| {
                self.rig.ray_in_world(
                    &self.world_from_base,
                    gvln_sim::sensor::ImagePoint {
                        panel,
                        u_px: u,
                        v_px: v,
                    },
                )
            };
            let r00 = ray(0.5, 0.5)?;
            let du = ray(1.5, 0.5)?.direction - r00.direction;
            let dv = ray(0.5, 1.5)?.direction - r00.direction;
            let x0 = layout.panel_x_offset_px(panel) as usize;
            for row in 0..h {
                let d_row = r00.direction + dv * row as f32;
                for u in 0..layout.panel_width_px(panel) as usize {
                    let i = row * w + x0 + u;
                    let d = self.obs.depth_m[i];
                    if d.is_finite() && d > 0.0 {
                        out[i] = Some(r00.origin_m + (d_row + du * u as f32) * d);
                    }
                }
            }
        }
        Ok(out)
    }

    /// The per-point geometry of `p` (`None` where depth is invalid). F_t is the front panel for a gold
    /// MOVE and the whole stitched view otherwise (a target-bearing TURN).
    pub fn point_geometry(&self, frame: &AnchorFrame, p: [u16; 2]) -> Result<Option<PointGeometry>> {
        let Some(e) = self.endpoint(p)? else { return Ok(None) };
        let np = NormalizedPoint::new(i64::from(p[0]), i64::from(p[1]))?;
        let panel = self.rig.layout().pixel_from_normalized(np).panel;
        self.geometry_of(frame, e, panel).map(Some)
    }

    /// p ∈ F_t for a point in stitched panel `panel`: the front panel for a gold MOVE, any panel otherwise.
    fn in_score_region(&self, panel: usize) -> bool {
        match self.gold_action {
            Action::Move { .. } => panel == FRONT_PANEL,
            _ => true,
        }
    }

    /// The geometry of endpoint `e` seen in stitched panel `panel`.
    fn geometry_of(&self, frame: &AnchorFrame, e: Vec3, panel: usize) -> Result<PointGeometry> {
        let in_score_region = self.in_score_region(panel);
        let (s_m, d_perp_m) = frame.route.project([f64::from(e.x), f64::from(e.y)]);
        let support_z = frame.support.height_at(e);
        Ok(PointGeometry {
            v_nav: support_z.is_some(),
            in_score_region,
            d_a_m: dist(e, frame.agent_m),
            s_m,
            s_agent_m: frame.s_agent_m,
            s_star_m: frame.s_star_m,
            d_perp_m,
            d_e_m: dist(e, frame.target_m),
            dh_m: f64::from(e.z - support_z.unwrap_or(frame.agent_m.z)),
        })
    }

    /// Builds this anchor's goal reward map. Each stitched pixel is scored once (normalized points in the
    /// same pixel share its depth sample).
    pub fn goal_map(&self, cfg: &GearConfig, support: &SupportParams) -> Result<GoalMap> {
        cfg.validate()?;
        let frame = self.frame(cfg, support)?;
        let layout = self.rig.layout();
        let w = layout.width_px() as usize;
        // Per stitched pixel, 1 + the index of its score in `scores` (0: not scored yet). Four bytes a pixel
        // rather than a 16-byte `Option<PointScore>`: the fresh pages of a large per-build buffer cost
        // page faults (glibc returns freed heap tops to the OS), which dominated some builds.
        let mut cache: Vec<u32> = vec![0; w * layout.height_px() as usize];
        let mut scores: Vec<PointScore> = Vec::with_capacity(1 << 16);
        let (cols, rows) = pixel_luts(layout)?;
        let in_region = |panel: usize| self.in_score_region(panel);
        let mut err = None;
        let map = GoalMap::build(cfg, |x, y| {
            let (col, panel) = cols[usize::from(x)];
            let idx = rows[usize::from(y)] * w + col;
            if cache[idx] != 0 {
                return scores[cache[idx] as usize - 1];
            }
            let s = match frame.endpoints_m[idx] {
                None => PointScore::INVALID,
                // V_score needs V_nav and p ∈ F_t: without either, only V_nav is left to find (the side
                // panels of a gold MOVE, walls, furniture), so the route projection and distances are skipped.
                Some(e) if !(in_region(panel) && frame.support.height_at(e).is_some()) => PointScore {
                    v_nav: frame.support.height_at(e).is_some(),
                    ..PointScore::INVALID
                },
                Some(e) => match self.geometry_of(&frame, e, panel) {
                    Ok(g) => score_point(&g, frame.kappa, cfg),
                    Err(e) => {
                        err.get_or_insert(e);
                        PointScore::INVALID
                    }
                },
            };
            scores.push(s);
            cache[idx] = scores.len() as u32;
            s
        });
        match err {
            Some(e) => Err(e),
            None => Ok(map),
        }
    }
}

/// The inclusive range `[x0, x1]` of normalized x whose pixel lies in panel [`FRONT_PANEL`] of
/// `layout` (the whole range when it has no such panel).
pub fn front_x_of(layout: &gvln_sim::sensor::StitchedLayout) -> [u16; 2] {
    let in_front = |x: u16| {
        NormalizedPoint::new(i64::from(x), 500)
            .map(|p| layout.pixel_from_normalized(p).panel == FRONT_PANEL)
            .unwrap_or(false)
    };
    let x0 = (0..=COORD_MAX).find(|&x| in_front(x)).unwrap_or(0);
    let x1 = (0..=COORD_MAX).rev().find(|&x| in_front(x)).unwrap_or(COORD_MAX);
    [x0, x1]
}
