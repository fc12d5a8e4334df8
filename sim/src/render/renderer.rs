//! [`Renderer`]: the software RGB-D-semantic rasterizer.
//!
//! Pipeline per frame (single-threaded; parallelism is across environments):
//! 1. cull whole objects by their world bounding box against the view frustum, and (scenes with
//!    wall boxes) those wholly behind walls in plan view (`plan_occluders.rs`); groups go front
//!    to back, skipped when the coarse occlusion tiles already hide their box;
//! 2. per triangle: back-face cull with the world plane, transform to the optical frame, reject
//!    triangles outside one frustum plane, clip against `z = near` (never dropped), project;
//! 3. rasterize into a **visibility buffer** (1/z and triangle id per pixel only). 1/z comes from the
//!    triangle's exact plane equation, which is affine in pixel coordinates, so depth is
//!    perspective-correct by construction. Edge functions use a canonical orientation per edge so
//!    that triangles sharing an edge tile it without gaps or double hits;
//! 4. resolve: one pass over the pixels writes depth (z, metres), instance id and the shaded colour
//!    of the visible fragment only (world position = camera + z * ray; flat light per triangle,
//!    procedural pattern in world coordinates). Textured mesh triangles sample their image per
//!    pixel at the UV of that world point: UVs are affine on the triangle's plane, so evaluating
//!    the affine map at the exact ray-plane intersection is the perspective-correct barycentric
//!    interpolation (nearest texel, repeat wrap).

use gvln_scenes::{InstanceId, MeshTexture, Pattern, Scene, TriMesh};

use crate::error::{Result, SimError};
use crate::math::{Mat3, Pose, Vec3};
use crate::render::camera_spec::CameraSpec;
use crate::render::plan_occluders::PlanOccluders;
use crate::render::raster::{self, RunShade, TriSetup, TEX_OFFSET};
use crate::render::render_scratch::{RenderScratch, NO_TRIANGLE};
use crate::render::rgbd_target::RgbdTarget;
use crate::render::shading::{self, BACKGROUND_RGB};

/// Geometry of one triangle in the world frame.
#[derive(Clone, Copy, Debug)]
struct TriGeom {
    v: [Vec3; 3],
    /// Unit outward normal.
    n: Vec3,
    /// Plane offset: `n · p = d` on the triangle.
    d: f32,
}

/// Appearance of one triangle, ready for the resolve pass.
#[derive(Clone, Copy, Debug)]
struct TriShade {
    /// Lit colour: sRGB (0..255) of base colour (linear) times the flat light factor, divided by
    /// the texel value of pattern factor 1.
    k: [f32; 3],
    /// World directions of the pattern's surface coordinates, scaled to texels per metre.
    tex_u: Vec3,
    tex_v: Vec3,
    /// Byte offset of the pattern texture in [`shading::textures`], `None` for plain colour.
    tex: Option<u32>,
    /// Index into [`Renderer::uv_maps`] for a textured mesh triangle (then `k` is the lit sRGB
    /// colour divided by 255, and `tex` is `None`).
    uv: Option<u32>,
    instance: InstanceId,
}

impl TriShade {
    /// The pattern coordinates of a row: texel `c + z (a + x b)` at the world point
    /// `eye + z (row_dir + x step)` of pixel `x` with depth `z`.
    #[inline(always)]
    fn run_shade(&self, eye: Vec3, row_dir: Vec3, step: Vec3) -> RunShade {
        RunShade {
            k: self.k,
            cu: self.tex_u.dot(eye) + TEX_OFFSET,
            au: self.tex_u.dot(row_dir),
            bu: self.tex_u.dot(step),
            cv: self.tex_v.dot(eye) + TEX_OFFSET,
            av: self.tex_v.dot(row_dir),
            bv: self.tex_v.dot(step),
            tex: self.tex,
        }
    }

    /// Every field's bits: equal keys shade every pixel alike.
    fn key(&self) -> [u32; 12] {
        let b = |v: f32| v.to_bits();
        [
            b(self.k[0]),
            b(self.k[1]),
            b(self.k[2]),
            b(self.tex_u.x),
            b(self.tex_u.y),
            b(self.tex_u.z),
            b(self.tex_v.x),
            b(self.tex_v.y),
            b(self.tex_v.z),
            self.tex.unwrap_or(u32::MAX),
            self.uv.unwrap_or(u32::MAX),
            u32::from(self.instance),
        ]
    }
}

/// The affine map from world points on a textured triangle's plane to texel coordinates.
#[derive(Clone, Copy, Debug)]
struct UvMap {
    /// A vertex of the triangle, and its texel coordinates (UV times the image size).
    origin: Vec3,
    st0: [f32; 2],
    /// World gradients (texels per metre, in the plane) of the two texel coordinates.
    gs: Vec3,
    gt: Vec3,
    /// Index into [`Renderer::mesh_textures`].
    image: u32,
}

impl UvMap {
    /// The map of triangle `v` with texel coordinates `st`, or `None` if it is not finite
    /// (a degenerate triangle). Solved in f64: `g = a e1 + b e2` with `g·e1 = ds1`, `g·e2 = ds2`.
    fn new(v: [Vec3; 3], st: [[f32; 2]; 3], image: u32) -> Option<UvMap> {
        let d = |a: Vec3| [a.x as f64, a.y as f64, a.z as f64];
        let (e1, e2) = (d(v[1] - v[0]), d(v[2] - v[0]));
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let (a11, a12, a22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        let det = a11 * a22 - a12 * a12;
        let grad = |k: usize| {
            let (d1, d2) = ((st[1][k] - st[0][k]) as f64, (st[2][k] - st[0][k]) as f64);
            let a = (a22 * d1 - a12 * d2) / det;
            let b = (a11 * d2 - a12 * d1) / det;
            Vec3::new(
                (a * e1[0] + b * e2[0]) as f32,
                (a * e1[1] + b * e2[1]) as f32,
                (a * e1[2] + b * e2[2]) as f32,
            )
        };
        let (gs, gt) = (grad(0), grad(1));
        (gs.is_finite() && gt.is_finite() && st[0].iter().all(|c| c.is_finite())).then_some(UvMap {
            origin: v[0],
            st0: st[0],
            gs,
            gt,
            image,
        })
    }
}

/// A group of triangles culled together by its bounding box.
#[derive(Clone, Debug)]
struct ObjectBounds {
    center: Vec3,
    half: Vec3,
    tris: std::ops::Range<u32>,
}

/// Smallest pixel bounding box (pixels) whose triangle gets its own occlusion test.
const OCCLUSION_TEST_MIN_PX: usize = 64;

/// Largest pixel bounding box (pixels) drawn by testing each pixel instead of row spans.
const TINY_TRIANGLE_PX: usize = 4;

/// Smallest camera (pixels) for which groups are culled behind walls in plan view: interleaved
/// timings on generated houses, one camera per eye, had 107x86 and 160x128 4-9% slower with it and
/// 320x256 6% faster (with the shared binning of a three-camera rig, more).
const PLAN_CULLING_MIN_PX: u32 = 32_768;

/// Triangles per frustum-culling group (a box has 12).
const CULL_GROUP_TRIANGLES: u32 = 12;

/// Immutable scene geometry prepared for rasterization; `Send + Sync`, share it between threads.
///
/// ```
/// use gvln_scenes::{Material, Object, Part, Pattern, Rect, Scene, Shape};
/// use gvln_sim::math::{Mat3, Pose, Rot3, Vec3};
/// use gvln_sim::render::{CameraSpec, RenderScratch, Renderer, RgbdTarget};
///
/// // a wall whose face x = 2 m faces a camera at the origin looking along world +x
/// let mut scene = Scene::empty("demo", Rect::new([-5.0, -5.0], [5.0, 5.0]), 2.6);
/// scene.objects.push(Object {
///     id: 7, category: "wall".into(), room: None, position_m: [2.1, 0.0, 0.0], yaw_rad: 0.0,
///     collides: true,
///     parts: vec![Part {
///         shape: Shape::Box { half_extents_m: [0.1, 5.0, 5.0] }, center_m: [2.1, 0.0, 0.0],
///         yaw_rad: 0.0, material: Material::new([200, 180, 160], Pattern::Paint),
///     }],
/// });
/// let renderer = Renderer::new(&scene);
/// let cam = CameraSpec::from_hfov(32, 24, 1.2, 0.05, 20.0)?;
/// // optical x (right) = world -y, optical y (down) = world -z, optical z (forward) = world +x
/// let rot = Rot3::from_mat3(&Mat3::from_cols(-Vec3::Y, -Vec3::Z, Vec3::X));
/// let world_from_camera = Pose::from_parts(Vec3::ZERO, rot);
/// let (mut rgb, mut depth, mut id) = (vec![0u8; 32 * 24 * 3], vec![0f32; 32 * 24], vec![0u16; 32 * 24]);
/// let mut target = RgbdTarget::new(&mut rgb, &mut depth, &mut id, 32, 24)?;
/// renderer.render(&cam, &world_from_camera, &mut target, &mut RenderScratch::default())?;
/// assert!(depth.iter().all(|d| (d - 2.0).abs() < 1e-4)); // z-distance, not ray length
/// assert!(id.iter().all(|&i| i == 7));
/// # Ok::<(), gvln_sim::SimError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Renderer {
    geom: Vec<TriGeom>,
    shade: Vec<TriShade>,
    /// Per triangle: the first triangle with bit-identical shading (coplanar faces of one
    /// material), so the resolve shades a row's run across them at once.
    shade_key: Vec<u32>,
    objects: Vec<ObjectBounds>,
    /// Texel maps of textured mesh triangles, and their images.
    uv_maps: Vec<UvMap>,
    mesh_textures: Vec<MeshTexture>,
    textures: &'static [u8],
    simd: bool,
    /// Fill with the AVX-512 kernel (only with `simd`, where the CPU has AVX-512F).
    avx512: bool,
    occlusion: bool,
    /// Solid wall leaves for the plan-view culling (empty for a bare mesh).
    plan: PlanOccluders,
    /// Smallest camera (pixels) culled in plan view ([`PLAN_CULLING_MIN_PX`]; tests lower it).
    plan_min_px: u32,
}

/// Camera-space triangle vertex after projection: pixel coordinates (camera band).
#[derive(Clone, Copy, Debug)]
struct Screen {
    x: f32,
    y: f32,
}

impl Renderer {
    /// Triangulate a scene ([`TriMesh::from_scene`]) and prepare it.
    pub fn new(scene: &Scene) -> Renderer {
        let mut r = Renderer::from_mesh(TriMesh::from_scene(scene));
        r.plan = PlanOccluders::from_scene(scene);
        r
    }

    /// Prepare an already triangulated mesh (world frame, outward CCW winding). Degenerate
    /// triangles are dropped.
    pub fn from_mesh(mesh: TriMesh) -> Renderer {
        let mut geom = Vec::with_capacity(mesh.len());
        let mut shade = Vec::with_capacity(mesh.len());
        let mut objects = Vec::new();
        let mut uv_maps = Vec::new();
        let tex_bytes = (shading::TEX_SIZE * shading::TEX_SIZE) as u32;
        let lin: Vec<[f32; 3]> = mesh
            .materials
            .iter()
            .map(|m| m.rgb.map(shading::srgb_to_linear))
            .collect();
        let mut push_group = |range: std::ops::Range<u32>, geom: &mut Vec<TriGeom>, shade: &mut Vec<TriShade>| {
            let start = geom.len() as u32;
            let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            for t in range {
                let t = t as usize;
                let v = mesh.triangles[t].map(|i| Vec3::from(mesh.positions_m[i as usize]));
                let c = (v[1] - v[0]).cross(v[2] - v[0]);
                let len = c.length();
                if len.is_nan() || len <= 1e-12 {
                    continue;
                }
                let n = c / len;
                // plane offset from the centroid: the best f32 estimate for all three vertices
                let d = n.dot((v[0] + v[1] + v[2]) / 3.0);
                geom.push(TriGeom { v, n, d });
                for p in v {
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
                let m = mesh.triangle_material[t] as usize;
                // vertex colours (mesh parts) are averaged in linear light: flat per triangle
                let base = if mesh.colors_rgb.len() == mesh.positions_m.len() && !mesh.colors_rgb.is_empty() {
                    let mut c = [0.0f32; 3];
                    for &i in &mesh.triangles[t] {
                        for (k, ck) in c.iter_mut().enumerate() {
                            *ck += shading::srgb_to_linear(mesh.colors_rgb[i as usize][k]) / 3.0;
                        }
                    }
                    c
                } else {
                    lin[m]
                };
                let light = shading::light_factor(n.to_array());
                let (tex_u, tex_v) = if n.z.abs() > 0.7 {
                    (Vec3::X, Vec3::Y)
                } else {
                    (Vec3::new(-n.y, n.x, 0.0).normalize(), Vec3::Z)
                };
                let pattern = mesh.materials[m].pattern;
                // a textured mesh triangle: its image replaces the procedural pattern
                let uv = mesh.triangle_texture.get(t).copied().flatten().and_then(|image| {
                    let img = mesh.textures.get(image as usize)?;
                    let (sw, sh) = (img.width_px as f32, img.height_px as f32);
                    let st = mesh.triangles[t].map(|i| {
                        let uv = mesh.uvs.get(i as usize).copied().unwrap_or([0.0; 2]);
                        [uv[0] * sw, uv[1] * sh]
                    });
                    let map = UvMap::new(v, st, image)?;
                    uv_maps.push(map);
                    Some((uv_maps.len() - 1) as u32)
                });
                let (scale, tex) = match uv {
                    Some(_) => (255.0, None),
                    None => (
                        shading::TEX_ONE,
                        (pattern != Pattern::Plain).then(|| shading::pattern_index(pattern) as u32 * tex_bytes),
                    ),
                };
                shade.push(TriShade {
                    k: base.map(|c| shading::linear_to_srgb(c * light) / scale),
                    tex_u: tex_u * shading::TEX_PER_M,
                    tex_v: tex_v * shading::TEX_PER_M,
                    tex,
                    uv,
                    instance: mesh.triangle_instance[t],
                });
            }
            let end = geom.len() as u32;
            if end > start {
                objects.push(ObjectBounds {
                    center: 0.5 * (lo + hi),
                    half: 0.5 * (hi - lo),
                    tris: start..end,
                });
            }
        };
        let mut covered = 0u32;
        let ranges = mesh.object_triangles.clone();
        // Cull groups of at most one box's worth of consecutive triangles (a part, or a run of a
        // cylinder's facets): a house-sized wall object would otherwise pass the frustum test
        // whole. Triangles outside any object range (hand-built meshes) form groups too.
        let mut chunked = |r: std::ops::Range<u32>, geom: &mut Vec<TriGeom>, shade: &mut Vec<TriShade>| {
            let mut s = r.start;
            while s < r.end {
                let e = (s + CULL_GROUP_TRIANGLES).min(r.end);
                push_group(s..e, geom, shade);
                s = e;
            }
        };
        for r in ranges {
            covered = covered.max(r.end);
            chunked(r, &mut geom, &mut shade);
        }
        if (covered as usize) < mesh.len() {
            chunked(covered..mesh.len() as u32, &mut geom, &mut shade);
        }
        let mut first = std::collections::HashMap::new();
        let shade_key = shade
            .iter()
            .enumerate()
            .map(|(t, s)| *first.entry(s.key()).or_insert(t as u32))
            .collect();
        Renderer {
            geom,
            shade,
            shade_key,
            objects,
            uv_maps,
            mesh_textures: mesh.textures,
            textures: shading::textures(),
            simd: raster::avx2_available(),
            avx512: raster::avx512_available(),
            occlusion: true,
            plan: PlanOccluders::default(),
            plan_min_px: PLAN_CULLING_MIN_PX,
        }
    }

    /// Use (`true`, the default) or skip occlusion culling: groups drawn front to back, a group
    /// skipped when its box lies wholly behind the scene's walls in plan view (see
    /// `plan_occluders.rs`; scenes with wall boxes only), and a
    /// triangle skipped when its largest possible 1/z is below every stored 1/z of the 16x16-pixel
    /// tiles its bounding box meets. Depth ties go to the lower triangle index either way, so both
    /// settings give bit-identical images; the switch exists for tests and benchmarks.
    pub fn with_occlusion_culling(mut self, enabled: bool) -> Renderer {
        self.occlusion = enabled;
        self
    }

    /// Cull in plan view from this camera size on (tests: small cameras exercise it too).
    #[cfg(test)]
    pub(crate) fn with_plan_min_px(mut self, px: u32) -> Renderer {
        self.plan_min_px = px;
        self
    }

    /// Whether occlusion culling is in use.
    pub fn occlusion_culling(&self) -> bool {
        self.occlusion
    }

    /// Fill with the AVX-512 kernel where the CPU has AVX-512F (`true`, the default, which needs
    /// [`Renderer::with_simd`] on) or with the AVX2 one: both give the same bits; the switch exists
    /// for tests and for the render bench's kernel comparison.
    pub fn with_avx512(mut self, enabled: bool) -> Renderer {
        self.avx512 = enabled && self.simd && raster::avx512_available();
        self
    }

    /// Whether the AVX-512 fill kernel is in use.
    pub fn avx512(&self) -> bool {
        self.avx512
    }

    /// Use (`true`, the default where the CPU has AVX2) or avoid the SIMD kernels. Both give
    /// bit-identical images; the switch exists for tests and benchmarks of the scalar fallback.
    pub fn with_simd(mut self, enabled: bool) -> Renderer {
        self.simd = enabled && raster::avx2_available();
        self.avx512 = self.simd && raster::avx512_available();
        self
    }

    /// Whether the SIMD kernels are in use.
    pub fn simd(&self) -> bool {
        self.simd
    }

    /// Number of (non-degenerate) triangles.
    pub fn triangle_count(&self) -> usize {
        self.geom.len()
    }

    /// Render one camera into `target` (its column band starting at the target's x offset).
    ///
    /// `world_from_camera` maps the camera OPTICAL frame (x right, y down, z forward) to the world
    /// (Z up). Every pixel of the band gets sRGB colour, depth (z-distance in metres; `0.0` where
    /// nothing is hit closer than `far_m`) and, if the target has the buffer, instance id (`0` =
    /// background; [`RgbdTarget::without_instance`] has none); a [`RgbdTarget::depth_only`] target
    /// gets depth (and ids if it has the buffer) with the same bits and no shading work. Errors if
    /// the camera spec is invalid, the pose is not finite, or the camera does not fit the target.
    pub fn render(
        &self,
        camera: &CameraSpec,
        world_from_camera: &Pose,
        target: &mut RgbdTarget,
        scratch: &mut RenderScratch,
    ) -> Result<()> {
        camera.validate()?;
        if !world_from_camera.is_finite() {
            return Err(SimError::config("world_from_camera", "must be finite"));
        }
        target.check_fits(camera.width_px, camera.height_px)?;
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        scratch.reset(w, h, 1.0 / camera.far_m);
        let rot = Mat3::from_quat(world_from_camera.rotation.normalize());
        let frame = Frame::new(camera, rot, world_from_camera.translation);
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            // SAFETY: `simd` is only set when the CPU has AVX2.
            unsafe { self.draw_avx2(&frame, target, scratch) };
            return Ok(());
        }
        self.draw(&frame, target, scratch);
        Ok(())
    }

    /// [`Renderer::draw`] compiled for AVX2 (the scalar parts too: rounding instructions inline).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn draw_avx2(&self, frame: &Frame, target: &mut RgbdTarget, scratch: &mut RenderScratch) {
        self.draw(frame, target, scratch)
    }

    #[inline(always)]
    fn draw(&self, frame: &Frame, target: &mut RgbdTarget, scratch: &mut RenderScratch) {
        if !self.occlusion {
            for obj in &self.objects {
                if frame.box_outside(obj.center, obj.half) {
                    continue;
                }
                for t in obj.tris.clone() {
                    self.raster_triangle(frame, t, scratch);
                }
            }
            self.resolve(frame, target, scratch);
            return;
        }
        // front to back by the nearest camera z of each group's box, so near walls fill the
        // occlusion tiles before the rooms behind them are reached
        let mut order = std::mem::take(&mut scratch.order);
        order.clear();
        for (i, obj) in self.objects.iter().enumerate() {
            if let Some(z) = frame.box_near_z(obj.center, obj.half) {
                order.push((z, i as u32));
            }
        }
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        // on small images the fill it saves costs less than the test (measured)
        let plan = !self.plan.is_empty() && frame.w * frame.h >= self.plan_min_px;
        if plan {
            scratch
                .plan
                .prepare(&self.plan, frame.eye, frame.min_leaf_m, frame.max_leaf_m);
        }
        for &(z, i) in &order {
            let obj = &self.objects[i as usize];
            if plan && scratch.plan.hides(&self.plan, obj.center, obj.half) {
                continue;
            }
            if z > 1.01 * frame.near && self.group_hidden(frame, obj, scratch) {
                continue;
            }
            for t in obj.tris.clone() {
                self.raster_triangle(frame, t, scratch);
            }
        }
        scratch.order = order;
        self.resolve(frame, target, scratch);
    }

    /// Whether no triangle of a group entirely in front of the near plane can write a pixel: the
    /// largest 1/z any of its front faces can get on the group's conservatively projected box is
    /// below every stored 1/z there. Saves the triangles' setup; exact like the per-triangle test.
    #[inline(always)]
    fn group_hidden(&self, f: &Frame, obj: &ObjectBounds, scratch: &mut RenderScratch) -> bool {
        let c = f.to_camera(obj.center);
        let r = Vec3::new(
            f.rot.x_axis.abs().dot(obj.half),
            f.rot.y_axis.abs().dot(obj.half),
            f.rot.z_axis.abs().dot(obj.half),
        );
        let (z0, z1) = (c.z - r.z, c.z + r.z);
        // pixel range of the box's projection, widened by 2 px for the rounding of the
        // triangles' own projections
        let span = |lo: f32, hi: f32, focal: f32, centre: f32, size: u32| {
            let a = if lo >= 0.0 { lo / z1 } else { lo / z0 };
            let b = if hi >= 0.0 { hi / z0 } else { hi / z1 };
            let p0 = (centre + focal * a - 2.0 - 0.5).ceil().max(0.0);
            let p1 = (centre + focal * b + 2.0 - 0.5).floor().min(size as f32 - 1.0);
            (p0 <= p1).then_some((p0, p1))
        };
        let Some((x0, x1)) = span(c.x - r.x, c.x + r.x, f.fx, f.cx, f.w) else {
            return false;
        };
        let Some((y0, y1)) = span(c.y - r.y, c.y + r.y, f.fy, f.cy, f.h) else {
            return false;
        };
        let (xa, xb, ya, yb) = (x0 + 0.5, x1 + 0.5, y0 + 0.5, y1 + 0.5);
        let (bx, by) = ((x0 as usize, x1 as usize), (y0 as usize, y1 as usize));
        // the farthest stored depth first (a possibly stale lower bound): where nothing is drawn
        // yet (1/far) no group can be hidden, and one front face reaching it ends the test,
        // before most planes are set up
        let floor = (1.0 / f.far).to_bits();
        let min = scratch.tiles.box_min(bx, by, floor);
        if min <= floor {
            return false;
        }
        let mut bound = 0.0f32;
        for t in obj.tris.clone() {
            let g = &self.geom[t as usize];
            // the same plane arithmetic as raster_triangle
            let d_c = g.d - g.n.dot(f.eye);
            if d_c >= 0.0 {
                continue;
            }
            let n_c = f.rot_t * g.n;
            let inv_d = 1.0 / d_c;
            let pa = n_c.x * inv_d / f.fx;
            let pb = n_c.y * inv_d / f.fy;
            let pc = (n_c.z - n_c.x * f.cx / f.fx - n_c.y * f.cy / f.fy) * inv_d;
            let at = |x: f32, y: f32| pa * x + (pb * y + pc);
            let peak = at(xa, ya).max(at(xb, ya)).max(at(xa, yb)).max(at(xb, yb));
            let b = peak + 1e-5 * (pa.abs() * xb + pb.abs() * yb + pc.abs());
            // stored 1/z are positive: integer order of the bits is float order
            if b.is_nan() || (b > 0.0 && b.to_bits() >= min) {
                return false;
            }
            bound = bound.max(b);
        }
        let hidden = bound > 0.0 && bound.to_bits() < min;
        if hidden {
            scratch.tiles.note_skipped();
        }
        hidden
    }

    #[inline(always)]
    fn raster_triangle(&self, f: &Frame, t: u32, scratch: &mut RenderScratch) {
        let g = &self.geom[t as usize];
        // camera-space plane: n_c · p = d_c; the camera (origin) is on the front side iff d_c < 0
        let d_c = g.d - g.n.dot(f.eye);
        if d_c >= 0.0 {
            return;
        }
        let p = g.v.map(|v| f.to_camera(v));
        if f.triangle_outside(&p) {
            return;
        }
        let n_c = f.rot_t * g.n;
        let inv_d = 1.0 / d_c;
        // 1/z = (n_c · ray) / d_c with ray = ((x - cx)/fx, (y - cy)/fy, 1), affine in pixel (x, y)
        let pa = n_c.x * inv_d / f.fx;
        let pb = n_c.y * inv_d / f.fy;
        let pc = (n_c.z - n_c.x * f.cx / f.fx - n_c.y * f.cy / f.fy) * inv_d;
        let plane = [pa, pb, pc];
        let inside = p.map(|q| q.z >= f.near);
        match inside.iter().filter(|&&b| b).count() {
            3 => {
                let s = p.map(|q| f.project(q));
                self.raster_screen(f, [s[0], s[1], s[2]], plane, t, scratch);
            }
            0 => {}
            _ => {
                // Sutherland-Hodgman against z = near; intersections computed from the inside
                // vertex so triangles sharing a clipped edge get bit-identical points.
                let mut poly = [Screen { x: 0.0, y: 0.0 }; 4];
                let mut k = 0;
                for i in 0..3 {
                    let j = (i + 1) % 3;
                    if inside[i] {
                        poly[k] = f.project(p[i]);
                        k += 1;
                    }
                    if inside[i] != inside[j] {
                        let (a, b) = if inside[i] { (p[i], p[j]) } else { (p[j], p[i]) };
                        let s = (f.near - a.z) / (b.z - a.z);
                        let mut q = a + (b - a) * s;
                        q.z = f.near;
                        poly[k] = f.project(q);
                        k += 1;
                    }
                }
                for i in 1..k - 1 {
                    self.raster_screen(f, [poly[0], poly[i], poly[i + 1]], plane, t, scratch);
                }
            }
        }
    }

    #[inline(always)]
    fn resolve(&self, f: &Frame, target: &mut RgbdTarget, scratch: &RenderScratch) {
        if !target.has_rgb() {
            self.resolve_depth(f, target, scratch);
            return;
        }
        let w = f.w as usize;
        let x0 = target.x_offset_px as usize;
        let tex = self.textures;
        let step = f.rot * Vec3::new(1.0 / f.fx, 0.0, 0.0);
        for y in 0..f.h as usize {
            // world direction of the ray (z = 1) through pixel (x, y): row_dir + x * step
            let yn = (y as f32 + 0.5 - f.cy) / f.fy;
            let row_dir = f.rot * Vec3::new((0.5 - f.cx) / f.fx, yn, 1.0);
            let ids = &scratch.tri[y * w..];
            let inv_z = &scratch.inv_z[y * w..];
            let row = target.row(y, x0, w);
            let (rgb, depth, mut inst) = (row.rgb.expect("checked above"), row.depth_m, row.instance);
            let mut x = 0;
            while x < w {
                let t = ids[x];
                let mut e = self.row_run_end(ids, x, w);
                if t == NO_TRIANGLE {
                    for c in rgb[3 * x..3 * e].chunks_exact_mut(3) {
                        c.copy_from_slice(&BACKGROUND_RGB);
                    }
                    depth[x..e].fill(0.0);
                    if let Some(inst) = inst.as_deref_mut() {
                        inst[x..e].fill(0);
                    }
                    x = e;
                    continue;
                }
                // runs of triangles shaded alike (a face's two triangles) are one run
                let key = self.shade_key[t as usize];
                while e < w && ids[e] != NO_TRIANGLE && self.shade_key[ids[e] as usize] == key {
                    e = self.row_run_end(ids, e, w);
                }
                let s = &self.shade[t as usize];
                if let Some(ui) = s.uv {
                    if let Some(inst) = inst.as_deref_mut() {
                        inst[x..e].fill(s.instance);
                    }
                    let m = &self.uv_maps[ui as usize];
                    self.resolve_textured(f, m, s.k, (row_dir, step), (x, e), inv_z, rgb, depth);
                    x = e;
                    continue;
                }
                let run = s.run_shade(f.eye, row_dir, step);
                #[cfg(target_arch = "x86_64")]
                if self.simd {
                    // SAFETY: AVX2 was detected; inv_z has PAD elements past every row.
                    unsafe {
                        raster::avx2::resolve_run(
                            &run,
                            x,
                            e,
                            w,
                            inv_z,
                            tex,
                            rgb,
                            depth,
                            inst.as_deref_mut(),
                            s.instance,
                        )
                    };
                    x = e;
                    continue;
                }
                if let Some(inst) = inst.as_deref_mut() {
                    inst[x..e].fill(s.instance);
                }
                while x < e {
                    let (c, z) = raster::shade_scalar(&run, x, inv_z[x], tex);
                    depth[x] = z;
                    rgb[3 * x..3 * x + 3].copy_from_slice(&c.to_le_bytes()[..3]);
                    x += 1;
                }
            }
        }
    }

    /// End of the run of equal ids starting at `x` of a row (at most `w`), with the AVX2 scan when
    /// available.
    #[inline(always)]
    fn row_run_end(&self, ids: &[u32], x: usize, w: usize) -> usize {
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            // SAFETY: AVX2 was detected; ids has PAD elements past every row.
            return unsafe { raster::avx2::run_end(ids, x, w) };
        }
        run_end(ids, x, w)
    }

    /// Colour and depth of the pixels `run.0..run.1` of a row showing one textured triangle:
    /// texel coordinates `c + z (a + x b)` at the world point `eye + z (row_dir + x step)`,
    /// nearest texel with repeat wrap, colour `k * texel` (sRGB, like the patterns' gamma-space
    /// product).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn resolve_textured(
        &self,
        f: &Frame,
        m: &UvMap,
        k: [f32; 3],
        (row_dir, step): (Vec3, Vec3),
        run: (usize, usize),
        inv_z: &[f32],
        rgb: &mut [u8],
        depth: &mut [f32],
    ) {
        let img = &self.mesh_textures[m.image as usize];
        let (w, h) = (img.width_px as i64, img.height_px as i64);
        let rel = f.eye - m.origin;
        let (cs, as_, bs) = (m.st0[0] + m.gs.dot(rel), m.gs.dot(row_dir), m.gs.dot(step));
        let (ct, at, bt) = (m.st0[1] + m.gt.dot(rel), m.gt.dot(row_dir), m.gt.dot(step));
        for x in run.0..run.1 {
            // the same division as the untextured kernels, so depth is bit-identical
            let z = 1.0 / inv_z[x];
            let xf = x as f32;
            let s = cs + z * (as_ + xf * bs);
            let t = ct + z * (at + xf * bt);
            let (i, j) = if s.is_finite() && t.is_finite() {
                ((s.floor() as i64).rem_euclid(w), (t.floor() as i64).rem_euclid(h))
            } else {
                (0, 0)
            };
            let o = 4 * (j * w + i) as usize;
            let px = &img.rgba[o..o + 3];
            for c in 0..3 {
                rgb[3 * x + c] = (k[c] * px[c] as f32 + 0.5).min(255.0) as u8;
            }
            depth[x] = z;
        }
    }

    /// The resolve pass of a target without RGB: depth (`1/(1/z)`, the same division as the full
    /// pass) and, if wanted, instance ids; no shading.
    #[inline(always)]
    fn resolve_depth(&self, f: &Frame, target: &mut RgbdTarget, scratch: &RenderScratch) {
        let w = f.w as usize;
        let x0 = target.x_offset_px as usize;
        for y in 0..f.h as usize {
            let ids = &scratch.tri[y * w..];
            let inv_z = &scratch.inv_z[y * w..];
            let row = target.row(y, x0, w);
            let depth = row.depth_m;
            #[cfg(target_arch = "x86_64")]
            if self.simd {
                // SAFETY: AVX2 was detected; ids and inv_z have PAD elements past every row.
                unsafe { raster::avx2::resolve_depth_row(ids, inv_z, depth) };
            } else {
                raster::resolve_depth_row(ids, inv_z, depth);
            }
            #[cfg(not(target_arch = "x86_64"))]
            raster::resolve_depth_row(ids, inv_z, depth);
            if let Some(inst) = row.instance {
                for (i, &t) in inst.iter_mut().zip(&ids[..w]) {
                    *i = if t == NO_TRIANGLE {
                        0
                    } else {
                        self.shade[t as usize].instance
                    };
                }
            }
        }
    }

    #[inline(always)]
    fn raster_screen(&self, f: &Frame, s: [Screen; 3], plane: [f32; 3], t: u32, scratch: &mut RenderScratch) {
        let Some(setup) = TriSetup::new(s.map(|p| [p.x, p.y]), plane, t, f.w, f.h) else {
            return;
        };
        let box_px = (setup.x1 - setup.x0 + 1.0) as usize * (setup.y1 + 1 - setup.y0);
        // the per-triangle occlusion test costs more than drawing a few pixels
        if self.occlusion && box_px >= OCCLUSION_TEST_MIN_PX {
            // the largest 1/z the kernels can compute at a pixel centre of the box: the affine
            // plane's maximum over the box corners, plus far more than the rounding of either
            // evaluation (a few ulps of the terms' magnitudes)
            let (x0, x1, y0, y1) = (setup.x0, setup.x1, setup.y0 as f32, setup.y1 as f32);
            let (xa, xb, ya, yb) = (x0 + 0.5, x1 + 0.5, y0 + 0.5, y1 + 0.5);
            let [pa, pb, pc] = plane;
            let at = |x: f32, y: f32| pa * x + (pb * y + pc);
            let peak = at(xa, ya).max(at(xb, ya)).max(at(xa, yb)).max(at(xb, yb));
            let slack = 1e-5 * (pa.abs() * xb + pb.abs() * yb + pc.abs());
            let (bx, by) = ((x0 as usize, x1 as usize), (setup.y0, setup.y1));
            if scratch.tiles.hides_box(&scratch.inv_z, bx, by, peak + slack) {
                return;
            }
        }
        if box_px <= TINY_TRIANGLE_PX {
            // a few pixels: the per-pixel definition directly, cheaper than span setup
            let tiles = self.occlusion.then_some(&mut scratch.tiles);
            raster::raster_tiny(&setup, &mut scratch.inv_z, &mut scratch.tri, tiles);
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            // SAFETY: AVX2 was detected; the buffers extend PAD elements past the last row.
            let tiles = self.occlusion.then_some(&mut scratch.tiles);
            if self.avx512 {
                // SAFETY: AVX-512F was detected; the buffers extend PAD (16) elements past the last row.
                unsafe { raster::avx512::raster(&setup, &mut scratch.inv_z, &mut scratch.tri, tiles) };
            } else {
                unsafe { raster::avx2::raster(&setup, &mut scratch.inv_z, &mut scratch.tri, tiles) };
            }
            return;
        }
        let tiles = self.occlusion.then_some(&mut scratch.tiles);
        raster::raster_scalar(&setup, &mut scratch.inv_z, &mut scratch.tri, tiles);
    }
}

/// End of the run of equal ids starting at `x` (at most `w`).
#[inline(always)]
fn run_end(ids: &[u32], x: usize, w: usize) -> usize {
    let t = ids[x];
    let mut e = x + 1;
    while e < w && ids[e] == t {
        e += 1;
    }
    e
}

/// Per-frame camera constants.
struct Frame {
    /// world_from_camera rotation and its transpose.
    rot: Mat3,
    rot_t: Mat3,
    /// Camera centre in the world.
    eye: Vec3,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    near: f32,
    far: f32,
    w: u32,
    h: u32,
    /// Frustum planes in the optical frame, `n · p + o >= 0` inside.
    planes: [(Vec3, f32); 6],
    /// Component-wise |world-frame plane normal|, for box radii.
    planes_world_abs: [Vec3; 6],
    /// Plan distance below which a wall may be cut by the near plane somewhere in the view: a point
    /// at 3-D distance d in the frustum has camera z ≥ d · cos(half-diagonal angle).
    min_leaf_m: f32,
    /// Plan distance beyond which every point of a wall in the view is beyond the far plane.
    max_leaf_m: f32,
}

impl Frame {
    fn new(c: &CameraSpec, rot: Mat3, eye: Vec3) -> Frame {
        let (w, h) = (c.width_px as f32, c.height_px as f32);
        let planes = [
            (Vec3::new(0.0, 0.0, 1.0), -c.near_m),
            (Vec3::new(0.0, 0.0, -1.0), c.far_m),
            // x/z >= -cx/fx  <=>  fx x + cx z >= 0, and so on for the other image edges
            (Vec3::new(c.fx_px, 0.0, c.cx_px), 0.0),
            (Vec3::new(-c.fx_px, 0.0, w - c.cx_px), 0.0),
            (Vec3::new(0.0, c.fy_px, c.cy_px), 0.0),
            (Vec3::new(0.0, -c.fy_px, h - c.cy_px), 0.0),
        ];
        let tx = c.cx_px.max(w - c.cx_px) / c.fx_px;
        let ty = c.cy_px.max(h - c.cy_px) / c.fy_px;
        let cos_diag = 1.0 / (1.0 + tx * tx + ty * ty).sqrt();
        Frame {
            // rounded up (to 1 cm, 1 m) so the cameras of a rig, whose principal points may differ,
            // share one binning of the shadows; larger is safe for both
            min_leaf_m: ((1.01 * c.near_m / cos_diag + 1e-4) * 100.0).ceil() / 100.0,
            max_leaf_m: (1.01 * c.far_m / cos_diag + 1e-4).ceil(),
            rot,
            rot_t: rot.transpose(),
            eye,
            fx: c.fx_px,
            fy: c.fy_px,
            cx: c.cx_px,
            cy: c.cy_px,
            near: c.near_m,
            far: c.far_m,
            w: c.width_px,
            h: c.height_px,
            planes_world_abs: planes.map(|(n, _)| (rot * n).abs()),
            planes,
        }
    }

    #[inline(always)]
    fn to_camera(&self, p: Vec3) -> Vec3 {
        self.rot_t * (p - self.eye)
    }

    #[inline(always)]
    fn project(&self, q: Vec3) -> Screen {
        Screen {
            x: self.cx + self.fx * q.x / q.z,
            y: self.cy + self.fy * q.y / q.z,
        }
    }

    /// Whether a world AABB lies entirely outside one frustum plane.
    fn box_outside(&self, center: Vec3, half: Vec3) -> bool {
        let c = self.to_camera(center);
        self.planes
            .iter()
            .zip(&self.planes_world_abs)
            .any(|((n, o), nw)| n.dot(c) + o + nw.dot(half) < 0.0)
    }

    /// Nearest camera z of a world AABB, or `None` if it lies entirely outside one frustum plane.
    fn box_near_z(&self, center: Vec3, half: Vec3) -> Option<f32> {
        let c = self.to_camera(center);
        let outside = self
            .planes
            .iter()
            .zip(&self.planes_world_abs)
            .any(|((n, o), nw)| n.dot(c) + o + nw.dot(half) < 0.0);
        // planes[0] is z >= near: its world radius gives the box's z extent
        (!outside).then(|| c.z - self.planes_world_abs[0].dot(half))
    }

    /// Whether all three optical-frame vertices lie outside one frustum plane.
    #[inline(always)]
    fn triangle_outside(&self, p: &[Vec3; 3]) -> bool {
        // only near and far: triangles beside the image are rejected by their clamped pixel
        // bounding box after projection, more cheaply than by four more plane tests
        self.planes[..2]
            .iter()
            .any(|(n, o)| p.iter().all(|q| n.dot(*q) + o < 0.0))
    }
}

#[cfg(test)]
mod run_tests {
    use super::*;
    use crate::render::tests::optical_pose;

    /// The resolve shades a row's run across triangles shaded alike at once; every pixel must still
    /// get exactly the colour and depth of its own triangle, computed pixel by pixel here.
    #[test]
    fn merged_runs_shade_each_pixel_as_its_own_triangle() {
        let gen = gvln_scenes::HouseGenerator::new(gvln_scenes::HouseSpec::default()).unwrap();
        let cam = CameraSpec::from_hfov(97, 61, 70f32.to_radians(), 0.05, 10.0).unwrap();
        let (w, h) = (97usize, 61usize);
        let (mut merged, mut checked) = (0u64, 0u64);
        for seed in 0..3u64 {
            let scene = gen.generate(seed).unwrap();
            for simd in [true, false] {
                let r = Renderer::new(&scene).with_simd(simd);
                for (k, room) in scene.rooms.iter().enumerate() {
                    let c = room.rects[0].center_m();
                    let pose = optical_pose(Vec3::new(c[0], c[1], 1.25), 1.1 * k as f32, 0.3);
                    let (mut rgb, mut depth, mut inst) = (vec![0u8; 3 * w * h], vec![0f32; w * h], vec![0u16; w * h]);
                    let mut t = RgbdTarget::new(&mut rgb, &mut depth, &mut inst, w as u32, h as u32).unwrap();
                    let mut scratch = RenderScratch::default();
                    r.render(&cam, &pose, &mut t, &mut scratch).unwrap();
                    let f = Frame::new(&cam, Mat3::from_quat(pose.rotation.normalize()), pose.translation);
                    let step = f.rot * Vec3::new(1.0 / f.fx, 0.0, 0.0);
                    for y in 0..h {
                        let yn = (y as f32 + 0.5 - f.cy) / f.fy;
                        let row_dir = f.rot * Vec3::new((0.5 - f.cx) / f.fx, yn, 1.0);
                        for x in 0..w {
                            let tri = scratch.tri[y * w + x];
                            if tri == NO_TRIANGLE {
                                continue;
                            }
                            if x > 0 {
                                let prev = scratch.tri[y * w + x - 1];
                                if prev != tri
                                    && prev != NO_TRIANGLE
                                    && r.shade_key[prev as usize] == r.shade_key[tri as usize]
                                {
                                    merged += 1;
                                }
                            }
                            let s = &r.shade[tri as usize];
                            if s.uv.is_some() {
                                continue;
                            }
                            let run = s.run_shade(f.eye, row_dir, step);
                            let (col, z) = raster::shade_scalar(&run, x, scratch.inv_z[y * w + x], r.textures);
                            let o = y * w + x;
                            assert_eq!(
                                &rgb[3 * o..3 * o + 3],
                                &col.to_le_bytes()[..3],
                                "seed {seed} ({x},{y}) simd {simd}"
                            );
                            assert_eq!(depth[o].to_bits(), z.to_bits());
                            assert_eq!(inst[o], s.instance);
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(
            checked > 50_000 && merged > 1_000,
            "{checked} pixels checked, {merged} merged run joins"
        );
    }
}
