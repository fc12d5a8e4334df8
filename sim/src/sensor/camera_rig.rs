//! [`CameraRig`]: the agent's cameras, their stitched view, rendering into one [`Observation`],
//! and the geometry linking normalized coordinates, pixels, rays and world points.
//!
//! # Presets (DESIGN §3)
//! * `groundingvln`: three 320x256 panels, HFOV 60° (`fx = fy = 160/tan 30° ≈ 277.13 px`), yaw
//!   +60° (left) / 0° (front) / -60° (right), so the 960x256 stitched view `left | front | right`
//!   spans 180° with shared seam rays when level; 1.25 m high, each camera pitched 15° down about
//!   its own axis as Habitat does ([`CameraMount`] gives the convention and the seams it leaves);
//!   [`CameraRig::groundingvln`] takes another pitch.
//! * `vlm_ce`: one 640x480 camera, HFOV 79°, 1.25 m, level (StreamVLN / InternNav).
//! * `r2r_ce`: one 256x256 RGB-D camera, HFOV 90°, 1.25 m, level. VLN-CE renders RGB at 224x224
//!   and depth at 256x256; we render a single RGB-D resolution (the depth one) and leave resizing
//!   RGB to the consumer.
//!
//! All presets clip at `near = 0.05 m`, `far = 10 m` (VLN-CE's depth range ends at 10 m).

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::math::{Pose, Vec3};
use crate::render::{camera_ray, CameraSpec, RenderScratch, Renderer, RgbdTarget};
use crate::sensor::camera_mount::CameraMount;
use crate::sensor::camera_ray::CameraRay;
use crate::sensor::mounted_camera::MountedCamera;
use crate::sensor::normalized_point::NormalizedPoint;
use crate::sensor::observation::Observation;
use crate::sensor::stitched_layout::{ImagePoint, PanelPixel, StitchedLayout};

/// Names accepted by [`CameraRig::preset`].
pub const CAMERA_RIG_PRESETS: [&str; 3] = ["groundingvln", "vlm_ce", "r2r_ce"];

/// Default downward pitch of the `groundingvln` rig: 15° (as InternNav's R2R config tilts its
/// camera; the front panel then sees the floor from ≈1.5 m ahead).
pub const GROUNDINGVLN_PITCH_DOWN_RAD: f32 = 15.0 * std::f32::consts::PI / 180.0;

/// Mount height of every preset camera, metres (Habitat's sensor position `[0, 1.25, 0]`).
pub const PRESET_CAMERA_HEIGHT_M: f32 = 1.25;

const PRESET_NEAR_M: f32 = 0.05;
const PRESET_FAR_M: f32 = 10.0;

/// Where a world (or base) point appears in the stitched view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Continuous position in the panel that sees the point.
    pub image: ImagePoint,
    /// The stitched pixel containing that position (by the [`StitchedLayout`] rule, so on an exact
    /// seam it may name the panel to the right of `image.panel`).
    pub pixel: PanelPixel,
    /// z-depth of the point in that camera's optical frame, metres (what the renderer reports).
    pub depth_m: f32,
    /// Normalized coordinates of the position.
    pub normalized: NormalizedPoint,
}

/// The agent's cameras, in stitched-panel order (left to right), and their layout.
///
/// Fields are read-only (build with [`CameraRig::new`] or a preset), so the layout always matches
/// the cameras. Serialized as `{"cameras": [MountedCamera, ...]}`; deserializing validates.
///
/// ```
/// use gvln_sim::math::Pose;
/// use gvln_sim::sensor::{CameraRig, NormalizedPoint};
///
/// let rig = CameraRig::preset("groundingvln")?;
/// let goal = NormalizedPoint::new(500, 800)?; // a VLM's `[500, 800]`: front panel, low
/// let px = rig.layout().pixel_from_normalized(goal); // the pixel to read depth from
/// assert_eq!((px.panel, px.u_px, px.v_px), (1, 160, 204));
/// let world_from_base = Pose::IDENTITY;
/// let ray = rig.world_ray_from_normalized(&world_from_base, goal)?;
/// let p = ray.point_at_depth(2.0); // the surface point if the depth there is 2 m
/// let back = rig.project_world_point(&world_from_base, p)?.expect("visible");
/// assert_eq!(back.normalized, goal);
/// # Ok::<(), gvln_sim::SimError>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CameraRigConfig", into = "CameraRigConfig")]
pub struct CameraRig {
    cameras: Vec<MountedCamera>,
    layout: StitchedLayout,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraRigConfig {
    cameras: Vec<MountedCamera>,
}

impl TryFrom<CameraRigConfig> for CameraRig {
    type Error = SimError;
    fn try_from(c: CameraRigConfig) -> Result<Self> {
        CameraRig::new(c.cameras)
    }
}

impl From<CameraRig> for CameraRigConfig {
    fn from(r: CameraRig) -> Self {
        CameraRigConfig { cameras: r.cameras }
    }
}

fn preset_camera(
    uuid: &str,
    w: u32,
    h: u32,
    hfov_deg: f32,
    yaw_deg: f32,
    pitch_down_rad: f32,
) -> Result<MountedCamera> {
    MountedCamera::new(
        uuid,
        CameraMount {
            yaw_rad: yaw_deg.to_radians(),
            pitch_down_rad,
            height_m: PRESET_CAMERA_HEIGHT_M,
            forward_m: 0.0,
        },
        CameraSpec::from_hfov(w, h, hfov_deg.to_radians(), PRESET_NEAR_M, PRESET_FAR_M)?,
    )
}

impl CameraRig {
    /// A rig from cameras in panel order (left to right). Errors if there are none, their heights
    /// differ (panels share the stitched image's rows), or two share a uuid.
    pub fn new(cameras: Vec<MountedCamera>) -> Result<Self> {
        let Some(first) = cameras.first() else {
            return Err(SimError::config("cameras", "a rig needs at least one camera"));
        };
        let h = first.spec().height_px;
        for (i, c) in cameras.iter().enumerate() {
            if c.spec().height_px != h {
                return Err(SimError::config(
                    format!("cameras[{i}].height_px"),
                    format!(
                        "is {} but panels share one height ({h} px, cameras[0])",
                        c.spec().height_px
                    ),
                ));
            }
            if cameras[..i].iter().any(|o| o.uuid() == c.uuid()) {
                return Err(SimError::config(
                    format!("cameras[{i}].uuid"),
                    format!("`{}` is used twice", c.uuid()),
                ));
            }
        }
        let widths: Vec<u32> = cameras.iter().map(|c| c.spec().width_px).collect();
        let layout = StitchedLayout::new(&widths, h)?;
        Ok(CameraRig { cameras, layout })
    }

    /// A named preset (see the module docs); the error lists the valid names.
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "groundingvln" => Self::groundingvln(GROUNDINGVLN_PITCH_DOWN_RAD),
            "vlm_ce" => Self::new(vec![preset_camera("front", 640, 480, 79.0, 0.0, 0.0)?]),
            "r2r_ce" => Self::new(vec![preset_camera("front", 256, 256, 90.0, 0.0, 0.0)?]),
            _ => Err(SimError::config(
                "camera_rig",
                format!("unknown preset `{name}`; valid: {}", CAMERA_RIG_PRESETS.join(", ")),
            )),
        }
    }

    /// The `groundingvln` rig (cameras `left`, `front`, `right`), each camera pitched down by
    /// `pitch_down_rad` (default [`GROUNDINGVLN_PITCH_DOWN_RAD`]; must be in `(-π/2, π/2)`).
    pub fn groundingvln(pitch_down_rad: f32) -> Result<Self> {
        Self::new(vec![
            preset_camera("left", 320, 256, 60.0, 60.0, pitch_down_rad)?,
            preset_camera("front", 320, 256, 60.0, 0.0, pitch_down_rad)?,
            preset_camera("right", 320, 256, 60.0, -60.0, pitch_down_rad)?,
        ])
    }

    /// Re-check every camera and the layout (always true for a rig built by this module; useful
    /// after deserializing into a larger config).
    pub fn validate(&self) -> Result<()> {
        for (i, c) in self.cameras.iter().enumerate() {
            c.mount()
                .validate()
                .and_then(|_| c.spec().validate())
                .map_err(|e| SimError::config(format!("cameras[{i}]"), e.to_string()))?;
        }
        let again = CameraRig::new(self.cameras.clone())?;
        if again.layout != self.layout {
            return Err(SimError::config("layout", "does not match the cameras"));
        }
        Ok(())
    }

    /// The cameras in panel order (left to right).
    pub fn cameras(&self) -> &[MountedCamera] {
        &self.cameras
    }

    /// How the panels tile the stitched image.
    pub fn layout(&self) -> &StitchedLayout {
        &self.layout
    }

    /// The camera of `panel`, or an error naming the valid range.
    pub fn camera(&self, panel: usize) -> Result<&MountedCamera> {
        self.cameras.get(panel).ok_or_else(|| {
            SimError::OutOfRange(format!(
                "panel {panel} does not exist (the rig has {})",
                self.cameras.len()
            ))
        })
    }

    /// Render every panel into its column band of `obs` (no copies, no allocation after the
    /// scratch has warmed up). `world_from_base` is the agent base pose (x forward, y left, z up).
    /// Errors if `obs` was not made for this rig ([`Observation::for_rig`]) or rendering fails.
    pub fn render(
        &self,
        renderer: &Renderer,
        world_from_base: &Pose,
        obs: &mut Observation,
        scratch: &mut RenderScratch,
    ) -> Result<()> {
        let (w, h) = (self.layout.width_px(), self.layout.height_px());
        if (obs.width_px, obs.height_px) != (w, h) {
            return Err(SimError::config(
                "observation",
                format!(
                    "is {}x{} but the rig's stitched view is {w}x{h}",
                    obs.width_px, obs.height_px
                ),
            ));
        }
        let mut target = RgbdTarget::new(&mut obs.rgb, &mut obs.depth_m, &mut obs.instance, w, h)?;
        self.render_into(renderer, world_from_base, &mut target, scratch)
    }

    /// [`CameraRig::render`] without colour: writes `obs.depth_m` and, if `with_instance`,
    /// `obs.instance` (bit for bit what `render` writes), leaves the other buffers untouched and
    /// skips shading entirely (for depth-only users such as PointNav). Same errors as `render`.
    pub fn render_depth(
        &self,
        renderer: &Renderer,
        world_from_base: &Pose,
        obs: &mut Observation,
        scratch: &mut RenderScratch,
        with_instance: bool,
    ) -> Result<()> {
        let (w, h) = (self.layout.width_px(), self.layout.height_px());
        if (obs.width_px, obs.height_px) != (w, h) {
            return Err(SimError::config(
                "observation",
                format!(
                    "is {}x{} but the rig's stitched view is {w}x{h}",
                    obs.width_px, obs.height_px
                ),
            ));
        }
        let instance = with_instance.then_some(&mut obs.instance[..]);
        let mut target = RgbdTarget::depth_only(&mut obs.depth_m, instance, w, h)?;
        self.render_into(renderer, world_from_base, &mut target, scratch)
    }

    /// Render every panel into its band of `target`, a caller-owned buffer set sized for the
    /// stitched view (e.g. a vector env's output arrays, so no intermediate [`Observation`] is
    /// filled and copied). [`CameraRig::render`] and [`CameraRig::render_depth`] call it.
    /// Errors on a non-finite pose or a target of the wrong size.
    pub fn render_into(
        &self,
        renderer: &Renderer,
        world_from_base: &Pose,
        target: &mut RgbdTarget,
        scratch: &mut RenderScratch,
    ) -> Result<()> {
        (0..self.cameras.len()).try_for_each(|i| self.render_panel(i, renderer, world_from_base, target, scratch))
    }

    /// `target` (sized for the stitched view) split into one target per panel, in panel order (the
    /// layout's panels are contiguous from column 0, left to right), each owning its panel's
    /// columns: render them with [`CameraRig::render_panel`], on different threads if wanted; the
    /// bits equal [`CameraRig::render_into`]'s. Errors on a target of the wrong size.
    pub fn panel_targets<'t>(&self, target: &'t mut RgbdTarget) -> Result<Vec<RgbdTarget<'t>>> {
        self.check_target(target)?;
        let mut panels = Vec::with_capacity(self.cameras.len());
        let mut rest = target.reborrow();
        for i in 1..self.cameras.len() {
            let (panel, tail) = rest.split_at_column(self.layout.panel_x_offset_px(i))?;
            panels.push(panel);
            rest = tail;
        }
        panels.push(rest);
        Ok(panels)
    }

    /// Render panel `i` into its columns of the stitched view in `target` (a target of
    /// [`CameraRig::panel_targets`], or any target of the stitched size). Errors on a bad panel
    /// index, a non-finite pose, or a target that does not own those columns.
    pub fn render_panel(
        &self,
        i: usize,
        renderer: &Renderer,
        world_from_base: &Pose,
        target: &mut RgbdTarget,
        scratch: &mut RenderScratch,
    ) -> Result<()> {
        if !world_from_base.is_finite() {
            return Err(SimError::config("world_from_base", "must be finite"));
        }
        let cam = self.camera(i)?;
        self.check_target(target)?;
        target.set_x_offset(self.layout.panel_x_offset_px(i));
        renderer.render(
            cam.spec(),
            &(*world_from_base * *cam.base_from_camera()),
            target,
            scratch,
        )
    }

    fn check_target(&self, target: &RgbdTarget) -> Result<()> {
        let (w, h) = (self.layout.width_px(), self.layout.height_px());
        if (target.image_width_px(), target.image_height_px()) != (w, h) {
            return Err(SimError::config(
                "render target",
                format!(
                    "is {}x{} but the rig's stitched view is {w}x{h}",
                    target.image_width_px(),
                    target.image_height_px()
                ),
            ));
        }
        Ok(())
    }

    /// The ray through the continuous panel position `p`, in the agent base frame:
    /// `origin + d · direction` is the point at z-depth `d` of that camera. Errors on a bad panel
    /// or a position outside `[0, width] × [0, height]` (or non-finite).
    pub fn ray_in_base(&self, p: ImagePoint) -> Result<CameraRay> {
        let cam = self.camera(p.panel)?;
        let s = cam.spec();
        let (w, h) = (s.width_px as f32, s.height_px as f32);
        if !(p.u_px.is_finite() && p.v_px.is_finite() && (0.0..=w).contains(&p.u_px) && (0.0..=h).contains(&p.v_px)) {
            return Err(SimError::OutOfRange(format!(
                "image point ({}, {}) is outside panel {} ([0, {w}] x [0, {h}])",
                p.u_px, p.v_px, p.panel
            )));
        }
        let pose = cam.base_from_camera();
        Ok(CameraRay {
            origin_m: pose.translation,
            direction: pose.rotation * camera_ray(s, p.u_px, p.v_px),
        })
    }

    /// [`Self::ray_in_base`] moved into the world by `world_from_base`.
    pub fn ray_in_world(&self, world_from_base: &Pose, p: ImagePoint) -> Result<CameraRay> {
        if !world_from_base.is_finite() {
            return Err(SimError::config("world_from_base", "must be finite"));
        }
        let r = self.ray_in_base(p)?;
        Ok(CameraRay {
            origin_m: world_from_base.transform_point(r.origin_m),
            direction: world_from_base.rotation * r.direction,
        })
    }

    /// Normalized point -> world ray through its exact continuous position
    /// ([`StitchedLayout::image_point_from_normalized`]); the pixel to read depth from is
    /// [`StitchedLayout::pixel_from_normalized`], which contains that position.
    pub fn world_ray_from_normalized(&self, world_from_base: &Pose, p: NormalizedPoint) -> Result<CameraRay> {
        self.ray_in_world(world_from_base, self.layout.image_point_from_normalized(p))
    }

    /// The world point seen at panel pixel `px` of a rendered `obs`: its depth `d` along the ray
    /// through the pixel centre (`origin + d · direction`), or `None` where the depth is `0`
    /// (nothing valid). This is the executor's "pixel -> depth -> ray -> world point".
    pub fn point_from_pixel_depth(
        &self,
        world_from_base: &Pose,
        obs: &Observation,
        px: PanelPixel,
    ) -> Result<Option<Vec3>> {
        let (col, row) = self.layout.stitched_from_panel_pixel(px)?;
        if (obs.width_px, obs.height_px) != (self.layout.width_px(), self.layout.height_px()) {
            return Err(SimError::config("observation", "was not made for this rig"));
        }
        let d = obs.depth_m[obs.index(col, row)];
        if !(d.is_finite() && d > 0.0) {
            return Ok(None);
        }
        Ok(Some(self.ray_in_world(world_from_base, px.centre())?.point_at_depth(d)))
    }

    /// [`Self::point_from_pixel_depth`] at the pixel containing a normalized point
    /// ([`StitchedLayout::pixel_from_normalized`]); the point lies on the ray through that pixel's
    /// centre, i.e. the surface the renderer sampled (within half a pixel of the normalized
    /// position's own ray).
    pub fn point_from_normalized(
        &self,
        world_from_base: &Pose,
        obs: &Observation,
        p: NormalizedPoint,
    ) -> Result<Option<Vec3>> {
        self.point_from_pixel_depth(world_from_base, obs, self.layout.pixel_from_normalized(p))
    }

    /// Where a world point appears, if any camera sees it: inside the image (`u ∈ [0, W]`,
    /// `v ∈ [0, H]`) and between the clip planes (`near ≤ z ≤ far`). Occlusion is not checked
    /// (compare `depth_m` with the rendered depth for that). If several panels see it, the one
    /// where it lies farthest from the image border wins (ties: the later panel). Errors on a
    /// non-finite pose or point.
    pub fn project_world_point(&self, world_from_base: &Pose, point_world_m: Vec3) -> Result<Option<Projection>> {
        if !world_from_base.is_finite() {
            return Err(SimError::config("world_from_base", "must be finite"));
        }
        self.project_base_point(world_from_base.inverse_transform_point(point_world_m))
    }

    /// [`Self::project_world_point`] for a point already in the agent base frame.
    pub fn project_base_point(&self, point_base_m: Vec3) -> Result<Option<Projection>> {
        if !point_base_m.is_finite() {
            return Err(SimError::OutOfRange(format!("point {point_base_m:?} is not finite")));
        }
        let mut best: Option<(f32, ImagePoint, f32)> = None;
        for (i, cam) in self.cameras.iter().enumerate() {
            let s = cam.spec();
            let q = cam.base_from_camera().inverse_transform_point(point_base_m);
            if !(q.z >= s.near_m && q.z <= s.far_m) {
                continue;
            }
            let u = s.fx_px * q.x / q.z + s.cx_px;
            let v = s.fy_px * q.y / q.z + s.cy_px;
            let (w, h) = (s.width_px as f32, s.height_px as f32);
            if !((0.0..=w).contains(&u) && (0.0..=h).contains(&v)) {
                continue;
            }
            let margin = u.min(w - u).min(v).min(h - v);
            if best.is_none_or(|(m, _, _)| margin >= m) {
                best = Some((
                    margin,
                    ImagePoint {
                        panel: i,
                        u_px: u,
                        v_px: v,
                    },
                    q.z,
                ));
            }
        }
        let Some((_, image, depth_m)) = best else {
            return Ok(None);
        };
        let x = self.layout.panel_x_offset_px(image.panel) as f32 + image.u_px;
        let col = (x.floor() as u32).min(self.layout.width_px() - 1);
        let row = (image.v_px.floor() as u32).min(self.layout.height_px() - 1);
        Ok(Some(Projection {
            image,
            pixel: self.layout.panel_pixel_from_stitched(col, row)?,
            depth_m,
            normalized: self.layout.normalized_from_image_point(image)?,
        }))
    }
}

#[cfg(test)]
#[path = "camera_rig_tests.rs"]
mod tests;
