//! [`StridedDepth`]: depth rendered only at the pixels the executor integrates.
//!
//! [`crate::executor::Executor::integrate`] reads the depth of every `pixel_stride`-th stitched row and
//! column and nothing else; between decisions (the steps inside one MOVE or TURN) nobody else reads the
//! frame. This renders, per panel, a camera `pixel_stride` times smaller whose pixel centres are exactly
//! those pixels' centres (`fx/S`, `fy/S`, the principal point shifted to the panel's first sampled column)
//! and scatters its depth into the stitched buffer at their positions; the other pixels keep stale
//! values until [`crate::executor::SimEnv::ensure_full_depth`] renders the whole frame. The depth of a
//! sampled pixel is that of the same ray in the full render up to float rounding of the rasterizer's
//! edge and depth interpolation (the pixel grid is scaled), not bit for bit; used by the data engine's
//! replay only (DESIGN: the closed-loop evaluation always renders full frames).

use gvln_sim::math::Pose;
use gvln_sim::render::{CameraSpec, RenderScratch, Renderer, RgbdTarget};
use gvln_sim::sensor::{CameraRig, Observation};

use crate::error::{EnvError, Result};

/// One panel's reduced camera.
#[derive(Clone, Debug)]
struct Panel {
    spec: CameraSpec,
    base_from_camera: Pose,
    /// Stitched column of the reduced camera's column 0.
    first_col_px: u32,
}

/// Depth at every `stride`-th stitched row and column of a rig (module docs).
#[derive(Clone, Debug)]
pub struct StridedDepth {
    stride: u32,
    panels: Vec<Panel>,
    rows: u32,
    buffer: Vec<f32>,
}

impl StridedDepth {
    /// The reduced cameras of `rig` for `stride` (> 0; 1 renders the full frame).
    pub fn new(rig: &CameraRig, stride: u32) -> Result<Self> {
        if stride == 0 {
            return Err(EnvError::Config {
                field: "pixel_stride".into(),
                reason: "must be > 0".into(),
            });
        }
        let l = rig.layout();
        let s = stride as f32;
        let rows = l.height_px().div_ceil(stride);
        let mut panels = Vec::new();
        for (k, cam) in rig.cameras().iter().enumerate() {
            let (x0, w) = (l.panel_x_offset_px(k), l.panel_width_px(k));
            // The panel's first stitched column that is a multiple of the stride, in panel columns.
            let first_col_px = x0.div_ceil(stride) * stride;
            let o = first_col_px - x0;
            if o >= w {
                continue;
            }
            let full = cam.spec();
            // Reduced pixel i has its centre at i + 0.5; it must see the full panel's column o + S i.
            let spec = CameraSpec {
                width_px: (w - o).div_ceil(stride),
                height_px: rows,
                fx_px: full.fx_px / s,
                fy_px: full.fy_px / s,
                cx_px: (full.cx_px - o as f32 - 0.5) / s + 0.5,
                cy_px: (full.cy_px - 0.5) / s + 0.5,
                near_m: full.near_m,
                far_m: full.far_m,
            };
            spec.validate()?;
            panels.push(Panel {
                spec,
                base_from_camera: *cam.base_from_camera(),
                first_col_px,
            });
        }
        let widest = panels.iter().map(|p| p.spec.width_px).max().unwrap_or(1);
        Ok(StridedDepth {
            stride,
            panels,
            rows,
            buffer: vec![0.0; (widest * rows) as usize],
        })
    }

    /// Renders only surfaces nearer than about `max_range_m` (camera z; the panels' far plane moves
    /// to `1.01 max_range_m` unless it is nearer already): for an integration that skips depths beyond
    /// `max_range_m` anyway, as [`crate::executor::Executor::integrate`] does beyond its
    /// `max_range_m`. Every sampled depth up to `max_range_m` keeps its bits (the depth test keeps the
    /// nearest surface, and nothing nearer than the far plane is culled); farther ones become 0 (no
    /// hit) or keep their value, so the integrated map is the same, and the geometry beyond the range
    /// is never drawn. Errors unless `max_range_m` is finite and beyond every panel's near plane.
    pub fn within_range(mut self, max_range_m: f32) -> Result<Self> {
        for p in &mut self.panels {
            let far_m = (1.01 * max_range_m).min(p.spec.far_m);
            if !(max_range_m.is_finite() && far_m > p.spec.near_m) {
                return Err(EnvError::Config {
                    field: "max_range_m".into(),
                    reason: format!(
                        "must be finite and beyond the cameras' near plane ({} m), found {max_range_m}",
                        p.spec.near_m
                    ),
                });
            }
            p.spec.far_m = far_m;
        }
        Ok(self)
    }

    /// The stride, pixels.
    pub fn stride(&self) -> u32 {
        self.stride
    }

    /// Render the sampled pixels' depth at `world_from_base` into `obs.depth_m` (module docs). Errors if
    /// `obs` is not the rig's stitched size or the pose is not finite.
    pub fn render(
        &mut self,
        renderer: &Renderer,
        rig: &CameraRig,
        world_from_base: &Pose,
        obs: &mut Observation,
        scratch: &mut RenderScratch,
    ) -> Result<()> {
        let l = rig.layout();
        let (w, h) = (l.width_px(), l.height_px());
        if (obs.width_px, obs.height_px) != (w, h) || obs.depth_m.len() != (w * h) as usize {
            return Err(EnvError::Invalid(format!(
                "observation is {}x{}, the rig's stitched view is {w}x{h}",
                obs.width_px, obs.height_px
            )));
        }
        let s = self.stride as usize;
        for p in &self.panels {
            let (pw, ph) = (p.spec.width_px, p.spec.height_px);
            let buf = &mut self.buffer[..(pw * ph) as usize];
            let mut target = RgbdTarget::depth_only(buf, None, pw, ph)?;
            let world_from_camera = *world_from_base * p.base_from_camera;
            renderer.render(&p.spec, &world_from_camera, &mut target, scratch)?;
            for j in 0..ph as usize {
                let row = j * s * w as usize;
                for i in 0..pw as usize {
                    obs.depth_m[row + p.first_col_px as usize + i * s] = buf[j * pw as usize + i];
                }
            }
        }
        debug_assert_eq!(self.rows, h.div_ceil(self.stride));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gvln_scenes::{HouseGenerator, HouseSpec};

    /// Every sampled pixel's depth equals the full render's at that pixel (up to rasterizer rounding:
    /// 1 mm, and no hit/miss disagreement away from silhouettes beyond a handful of pixels); the others
    /// are untouched.
    #[test]
    fn sampled_pixels_match_the_full_render() {
        let scene = HouseGenerator::new(HouseSpec::default()).unwrap().generate(3).unwrap();
        let renderer = Renderer::new(&scene);
        let rig = CameraRig::preset("groundingvln").unwrap();
        let (w, h) = (rig.layout().width_px() as usize, rig.layout().height_px() as usize);
        let mut scratch = RenderScratch::default();
        let start = scene.rooms[0].rects[0].center_m();
        for (k, yaw) in [0.0f32, 1.3, 2.9, -2.0].into_iter().enumerate() {
            let pose = gvln_sim::robot::PlanarPose::new(start[0], start[1], yaw).world_from_base();
            let mut full = Observation::for_rig(&rig);
            rig.render_depth(&renderer, &pose, &mut full, &mut scratch, false)
                .unwrap();
            for stride in [3u32, 2, 1] {
                let mut sparse = Observation::for_rig(&rig);
                sparse.depth_m.iter_mut().for_each(|d| *d = -7.0);
                let mut sd = StridedDepth::new(&rig, stride).unwrap();
                sd.render(&renderer, &rig, &pose, &mut sparse, &mut scratch).unwrap();
                let mut disagree = 0;
                let mut sampled = 0;
                for row in 0..h {
                    for col in 0..w {
                        let i = row * w + col;
                        let on = row % stride as usize == 0 && col % stride as usize == 0;
                        if !on {
                            assert_eq!(sparse.depth_m[i], -7.0, "pose {k} stride {stride} ({col},{row})");
                            continue;
                        }
                        sampled += 1;
                        let (a, b) = (sparse.depth_m[i], full.depth_m[i]);
                        if (a - b).abs() > 1e-3 {
                            disagree += 1;
                        }
                    }
                }
                assert_eq!(sampled, h.div_ceil(stride as usize) * w.div_ceil(stride as usize));
                assert!(
                    disagree * 1000 <= sampled,
                    "pose {k} stride {stride}: {disagree} of {sampled} sampled pixels differ"
                );
            }
        }
    }

    /// Cut at a range, every sampled depth up to the range has the uncut render's bits; beyond it a
    /// pixel is 0 or unchanged; some pixels are beyond it (the test can fail).
    #[test]
    fn a_range_cut_keeps_every_depth_within_the_range() {
        let scene = HouseGenerator::new(HouseSpec::default()).unwrap().generate(3).unwrap();
        let renderer = Renderer::new(&scene);
        let rig = CameraRig::preset("groundingvln").unwrap();
        let mut scratch = RenderScratch::default();
        let start = scene.rooms[0].rects[0].center_m();
        let range_m = 2.5;
        let (mut within, mut cut) = (0, 0);
        for yaw in [0.0f32, 1.3, 2.9, -2.0] {
            let pose = gvln_sim::robot::PlanarPose::new(start[0], start[1], yaw).world_from_base();
            let mut a = Observation::for_rig(&rig);
            let mut b = Observation::for_rig(&rig);
            StridedDepth::new(&rig, 3)
                .unwrap()
                .render(&renderer, &rig, &pose, &mut a, &mut scratch)
                .unwrap();
            StridedDepth::new(&rig, 3)
                .unwrap()
                .within_range(range_m)
                .unwrap()
                .render(&renderer, &rig, &pose, &mut b, &mut scratch)
                .unwrap();
            for (&full, &near) in a.depth_m.iter().zip(&b.depth_m) {
                if full > 0.0 && full <= range_m {
                    assert_eq!(full.to_bits(), near.to_bits(), "{full} became {near}");
                    within += 1;
                } else {
                    assert!(near == 0.0 || near == full, "{full} became {near}");
                    cut += usize::from(near == 0.0 && full > 0.0);
                }
            }
        }
        assert!(within > 1000 && cut > 1000, "{within} pixels within, {cut} cut");
        let sd = StridedDepth::new(&rig, 3).unwrap();
        assert!(sd.clone().within_range(f32::NAN).is_err());
        assert!(sd.within_range(0.001).is_err());
    }

    #[test]
    fn zero_stride_and_wrong_buffers_are_errors() {
        let rig = CameraRig::preset("groundingvln").unwrap();
        assert!(StridedDepth::new(&rig, 0).is_err());
        let scene = HouseGenerator::new(HouseSpec::default()).unwrap().generate(3).unwrap();
        let renderer = Renderer::new(&scene);
        let mut sd = StridedDepth::new(&rig, 3).unwrap();
        let mut obs = Observation::new(10, 10);
        let mut scratch = RenderScratch::default();
        assert!(sd
            .render(&renderer, &rig, &Pose::IDENTITY, &mut obs, &mut scratch)
            .is_err());
    }
}
