//! Rasterizer tests against independent truths: analytic planes, parry3d ray casts and point
//! projections on the peer box house.

use gvln_scenes::{Material, Object, Part, Pattern, Rect, Scene, Shape};
use parry3d::query::Ray;
use parry3d::shape::{Cuboid, Cylinder, Shape as ParryShape};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::*;
use crate::math::{Mat3, Pose, Rot3, Vec3};

/// world_from_camera for an optical frame at `eye` facing heading `yaw` (about +Z from +X),
/// pitched `pitch_down` below the horizon. Built from the axes, independent of the renderer.
pub(crate) fn optical_pose(eye: Vec3, yaw: f32, pitch_down: f32) -> Pose {
    let (sy, cy) = yaw.sin_cos();
    let (sp, cp) = pitch_down.sin_cos();
    let fwd = Vec3::new(cy, sy, 0.0);
    let left = Vec3::new(-sy, cy, 0.0);
    let up = Vec3::Z;
    let z = fwd * cp - up * sp;
    let x = -left;
    let y = -(up * cp + fwd * sp);
    Pose::from_parts(eye, Rot3::from_mat3(&Mat3::from_cols(x, y, z)))
}

pub(crate) struct Image {
    pub rgb: Vec<u8>,
    pub depth: Vec<f32>,
    pub id: Vec<u16>,
}

pub(crate) fn render_image(r: &Renderer, cam: &CameraSpec, pose: &Pose) -> Image {
    render_image_with(r, cam, pose, &mut RenderScratch::default())
}

/// [`render_image`] with the caller's scratch (whose culling counters it then holds).
fn render_image_with(r: &Renderer, cam: &CameraSpec, pose: &Pose, scratch: &mut RenderScratch) -> Image {
    let n = cam.pixel_count();
    let mut img = Image {
        rgb: vec![7; 3 * n],
        depth: vec![-1.0; n],
        id: vec![999; n],
    };
    let mut t = RgbdTarget::new(&mut img.rgb, &mut img.depth, &mut img.id, cam.width_px, cam.height_px).unwrap();
    r.render(cam, pose, &mut t, scratch).unwrap();
    img
}

/// Ids, colours and depth bits all equal.
fn assert_same_image(got: &Image, want: &Image, what: &str) {
    assert_eq!(got.id, want.id, "{what}");
    assert_eq!(got.rgb, want.rgb, "{what}");
    assert!(
        got.depth
            .iter()
            .zip(&want.depth)
            .all(|(a, b)| a.to_bits() == b.to_bits()),
        "{what}"
    );
}

fn boxed(id: u16, center: [f32; 3], half: [f32; 3], yaw: f32) -> Object {
    Object {
        id,
        category: "box".into(),
        room: None,
        position_m: center,
        yaw_rad: yaw,
        collides: true,
        parts: vec![Part {
            shape: Shape::Box { half_extents_m: half },
            center_m: center,
            yaw_rad: yaw,
            material: Material::new([180, 120, 90], Pattern::Tiles),
        }],
    }
}

fn scene_of(objects: Vec<Object>) -> Scene {
    let mut s = Scene::empty("t", Rect::new([-50.0, -50.0], [50.0, 50.0]), 2.6);
    s.objects = objects;
    s
}

fn world_ray(cam: &CameraSpec, pose: &Pose, u: f32, v: f32) -> Vec3 {
    pose.rotation * camera_ray(cam, u, v)
}

fn close(got: f32, want: f32) -> bool {
    (got - want).abs() <= 1e-3 + 1e-3 * want
}

#[test]
fn wall_depth_matches_the_analytic_plane() {
    // a big box whose face x = 3 faces a camera at the origin, seen at several yaws and pitches
    let r = Renderer::new(&scene_of(vec![boxed(5, [3.5, 0.0, 0.0], [0.5, 40.0, 40.0], 0.0)]));
    let cam = CameraSpec::from_hfov(96, 72, 80f32.to_radians(), 0.05, 20.0).unwrap();
    for (yaw, pitch) in [(0.0f32, 0.0f32), (0.5, 0.1), (-0.9, -0.3), (0.2, 0.6)] {
        let eye = Vec3::new(0.0, 0.4, 1.1);
        let pose = optical_pose(eye, yaw, pitch);
        let img = render_image(&r, &cam, &pose);
        for v in 0..cam.height_px {
            for u in 0..cam.width_px {
                let i = (v * cam.width_px + u) as usize;
                let d = world_ray(&cam, &pose, u as f32 + 0.5, v as f32 + 0.5);
                // the ray's optical z is 1, so its parameter at the plane is the depth
                let t = (3.0 - eye.x) / d.x;
                if d.x > 0.0 && t < 20.0 {
                    assert!(close(img.depth[i], t), "yaw {yaw} ({u},{v}): {} vs {t}", img.depth[i]);
                    assert_eq!(img.id[i], 5);
                } else {
                    assert_eq!((img.depth[i], img.id[i]), (0.0, 0), "({u},{v})");
                }
            }
        }
    }
}

#[test]
fn floor_depth_per_row_matches_the_ground_plane() {
    // camera 1.25 m above z = 0, pitched down theta: the ray through row v has world z-component
    // -(sin theta + yn cos theta) per unit optical z, so depth = h / (sin theta + yn cos theta)
    let r = Renderer::new(&scene_of(vec![boxed(2, [0.0, 0.0, -0.05], [45.0, 45.0, 0.05], 0.0)]));
    let (h, far) = (1.25f32, 20.0f32);
    for (w, hp, hfov, theta, yaw) in [(64u32, 48u32, 90f32, 15f32, 0.3f32), (80, 64, 60.0, 35.0, -2.0)] {
        let cam = CameraSpec::from_hfov(w, hp, hfov.to_radians(), 0.05, far).unwrap();
        let theta = theta.to_radians();
        let img = render_image(&r, &cam, &optical_pose(Vec3::new(1.0, -2.0, h), yaw, theta));
        let mut rows_checked = 0;
        for v in 0..hp {
            let yn = (v as f32 + 0.5 - cam.cy_px) / cam.fy_px;
            let denom = theta.sin() + yn * theta.cos();
            let want = if denom > 0.0 { h / denom } else { f32::INFINITY };
            if (want - far).abs() < 0.05 * far {
                continue; // rows straddling the far plane
            }
            rows_checked += 1;
            for u in 0..w {
                let i = (v * w + u) as usize;
                if want < far {
                    assert!(close(img.depth[i], want), "row {v}: {} vs {want}", img.depth[i]);
                    assert_eq!(img.id[i], 2);
                } else {
                    assert_eq!((img.depth[i], img.id[i]), (0.0, 0), "row {v}");
                }
            }
        }
        assert!(rows_checked > hp / 2);
    }
}

#[test]
fn walls_crossing_the_near_plane_are_clipped_not_dropped() {
    // A side wall (face y = -0.3) runs from behind the camera to far ahead, so its two big
    // triangles cross z = near. With near = 1 m, rays meeting the face closer than 1 m must see
    // through to the back wall (face x = 8); all others see the side wall. No holes anywhere.
    let side = boxed(3, [1.5, -0.35, 1.3], [6.5, 0.05, 1.3], 0.0);
    let back = boxed(4, [8.5, 0.0, 0.0], [0.5, 30.0, 30.0], 0.0);
    let r = Renderer::new(&scene_of(vec![side, back]));
    let eye = Vec3::new(0.0, 0.0, 1.25);
    for near in [0.05f32, 1.0] {
        let cam = CameraSpec::from_hfov(96, 64, 90f32.to_radians(), near, 20.0).unwrap();
        let pose = optical_pose(eye, 0.0, 0.0);
        let img = render_image(&r, &cam, &pose);
        let (mut agree, mut total, mut seen_side) = (0, 0, 0);
        for v in 0..cam.height_px {
            for u in 0..cam.width_px {
                let i = (v * cam.width_px + u) as usize;
                let d = world_ray(&cam, &pose, u as f32 + 0.5, v as f32 + 0.5);
                let mut want = (8.0 / d.x, 4u16);
                if d.y < 0.0 {
                    let t = -0.3 / d.y;
                    let p = eye + d * t;
                    if t >= near && p.x > -5.0 && p.x < 8.0 && p.z > 0.0 && p.z < 2.6 {
                        want = (t, 3);
                    }
                }
                assert_ne!(img.id[i], 0, "hole at ({u},{v}) near {near}");
                total += 1;
                if img.id[i] == want.1 && close(img.depth[i], want.0) {
                    agree += 1;
                }
                seen_side += (img.id[i] == 3) as usize;
            }
        }
        assert!(seen_side > total / 10, "side wall missing (near {near})");
        assert!(agree as f32 >= 0.995 * total as f32, "near {near}: {agree}/{total}");
    }
}

/// One parry shape per scene part, with its world pose and owner id.
fn parry_parts(scene: &Scene) -> Vec<(Box<dyn ParryShape>, Pose, u16)> {
    let mut out: Vec<(Box<dyn ParryShape>, Pose, u16)> = Vec::new();
    for o in &scene.objects {
        for p in &o.parts {
            let c = Vec3::from(p.center_m);
            let yaw = Rot3::from_rotation_z(p.yaw_rad);
            match p.shape {
                Shape::Box { half_extents_m } => out.push((
                    Box::new(Cuboid::new(Vec3::from(half_extents_m))),
                    Pose::from_parts(c, yaw),
                    o.id,
                )),
                Shape::Cylinder {
                    radius_m,
                    half_height_m,
                } => {
                    // parry cylinders stand on their local Y axis: turn Y onto world Z
                    let rot = yaw * Rot3::from_rotation_x(std::f32::consts::FRAC_PI_2);
                    out.push((
                        Box::new(Cylinder::new(half_height_m, radius_m)),
                        Pose::from_parts(c, rot),
                        o.id,
                    ))
                }
                Shape::Mesh { mesh, .. } => {
                    let m = &scene.meshes[mesh as usize];
                    let verts: Vec<Vec3> = m.positions_m.iter().map(|&p| Vec3::from(p)).collect();
                    let tm = parry3d::shape::TriMesh::new(verts, m.triangles.clone()).expect("a valid mesh");
                    out.push((Box::new(tm), Pose::IDENTITY, o.id));
                }
            }
        }
    }
    out
}

fn box_house() -> (Scene, gvln_scenes::BoxHouse) {
    let bh = crate::physics::test_support::peer_box_house();
    (bh.to_scene(), bh)
}

/// Random pixel centres of rendered frames against parry ray casts: (agreeing, total).
fn ray_cast_agreement(scene: &Scene, poses: &[Pose], cam: &CameraSpec, samples: usize, seed: u64) -> (usize, usize) {
    let r = Renderer::new(scene);
    let parts = parry_parts(scene);
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let (mut agree, mut total) = (0, 0);
    for pose in poses {
        let img = render_image(&r, cam, pose);
        for _ in 0..samples {
            let (u, v) = (rng.random_range(0..cam.width_px), rng.random_range(0..cam.height_px));
            let dir = world_ray(cam, pose, u as f32 + 0.5, v as f32 + 0.5);
            let ray = Ray::new(pose.translation, dir);
            let mut best = (f32::INFINITY, 0u16);
            for (shape, p, id) in &parts {
                if let Some(hit) = shape.cast_ray_and_get_normal(p, &ray, cam.far_m, true) {
                    // toi is in units of dir, whose optical z is 1: it is the depth
                    if hit.time_of_impact >= cam.near_m && hit.time_of_impact < best.0 {
                        best = (hit.time_of_impact, *id);
                    }
                }
            }
            let i = (v * cam.width_px + u) as usize;
            let want_depth = if best.1 == 0 { 0.0 } else { best.0 };
            total += 1;
            if img.id[i] == best.1 && (img.depth[i] - want_depth).abs() <= 0.01 {
                agree += 1;
            }
        }
    }
    (agree, total)
}

fn box_house_poses(bh: &gvln_scenes::BoxHouse, pitch_down: f32) -> Vec<Pose> {
    bh.camera_poses
        .iter()
        .map(|p| optical_pose(Vec3::new(p.x, p.y, p.z), p.yaw_rad(), pitch_down))
        .collect()
}

#[test]
fn box_house_ids_and_depth_match_parry_ray_casts() {
    let (scene, bh) = box_house();
    let cam = CameraSpec::from_hfov(160, 120, bh.camera.hfov_deg.to_radians(), bh.camera.near, bh.camera.far).unwrap();
    let mut poses = box_house_poses(&bh, 0.0);
    poses.extend(box_house_poses(&bh, 0.35).into_iter().step_by(5));
    let (agree, total) = ray_cast_agreement(&scene, &poses, &cam, 300, 11);
    eprintln!("box house: {agree}/{total} samples agree");
    assert!(agree as f64 >= 0.995 * total as f64, "{agree}/{total}");
}

#[test]
fn cylinders_match_parry_within_the_polygon_sagitta() {
    let mut objs = vec![boxed(1, [0.0, 0.0, -0.05], [20.0, 20.0, 0.05], 0.0)];
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    for k in 0..12u16 {
        let (x, y) = (rng.random_range(1.0..6.0f32), rng.random_range(-3.0..3.0f32));
        let (rad, hh) = (rng.random_range(0.05..0.6f32), rng.random_range(0.2..1.0f32));
        let mut o = boxed(10 + k, [x, y, hh], [0.1; 3], 0.0);
        o.parts[0].shape = Shape::Cylinder {
            radius_m: rad,
            half_height_m: hh,
        };
        o.parts[0].yaw_rad = rng.random_range(-3.0..3.0);
        objs.push(o);
    }
    let scene = scene_of(objs);
    let cam = CameraSpec::from_hfov(160, 120, 90f32.to_radians(), 0.05, 20.0).unwrap();
    let poses: Vec<Pose> = (0..6)
        .map(|k| optical_pose(Vec3::new(-1.0, 0.2 * k as f32, 1.25), -0.4 + 0.16 * k as f32, 0.3))
        .collect();
    let (agree, total) = ray_cast_agreement(&scene, &poses, &cam, 400, 5);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}

#[test]
fn back_projected_depth_lands_on_the_labelled_object() {
    let (scene, bh) = box_house();
    let parts = parry_parts(&scene);
    let r = Renderer::new(&scene);
    let cam = CameraSpec::from_hfov(64, 48, bh.camera.hfov_deg.to_radians(), bh.camera.near, bh.camera.far).unwrap();
    for pose in box_house_poses(&bh, 0.2).iter().step_by(7) {
        let img = render_image(&r, &cam, pose);
        for v in 0..cam.height_px {
            for u in 0..cam.width_px {
                let i = (v * cam.width_px + u) as usize;
                if img.depth[i] == 0.0 {
                    assert_eq!(img.id[i], 0);
                    continue;
                }
                let p = pose.translation + world_ray(&cam, pose, u as f32 + 0.5, v as f32 + 0.5) * img.depth[i];
                let dist = parts
                    .iter()
                    .filter(|(_, _, id)| *id == img.id[i])
                    .map(|(s, q, _)| (s.project_point(q, p, false).point - p).length())
                    .fold(f32::INFINITY, f32::min);
                assert!(dist <= 0.01, "({u},{v}) id {}: {dist} m off its surface", img.id[i]);
            }
        }
    }
}

#[test]
fn stitched_bands_equal_single_renders_and_leave_other_columns_alone() {
    let (scene, bh) = box_house();
    let r = Renderer::new(&scene);
    let cam = CameraSpec::from_hfov(40, 32, 60f32.to_radians(), 0.05, 20.0).unwrap();
    let p = bh.camera_poses[3];
    let eye = Vec3::new(p.x, p.y, p.z);
    let (iw, ih) = (3 * 40 + 5, 32);
    let n = iw * ih;
    let (mut rgb, mut depth, mut id) = (vec![1u8; 3 * n], vec![-2.0f32; n], vec![77u16; n]);
    let mut scratch = RenderScratch::default();
    let mut t = RgbdTarget::new(&mut rgb, &mut depth, &mut id, iw as u32, ih as u32).unwrap();
    let yaws = [1.047f32, 0.0, -1.047];
    for (k, yaw) in yaws.iter().enumerate() {
        t.set_x_offset(5 + 40 * k as u32);
        r.render(&cam, &optical_pose(eye, p.yaw_rad() + yaw, 0.26), &mut t, &mut scratch)
            .unwrap();
    }
    t.set_x_offset(3 * 40);
    assert!(r
        .render(&cam, &optical_pose(eye, 0.0, 0.0), &mut t, &mut scratch)
        .is_err());
    for (k, yaw) in yaws.iter().enumerate() {
        let single = render_image(&r, &cam, &optical_pose(eye, p.yaw_rad() + yaw, 0.26));
        for v in 0..32 {
            for u in 0..40 {
                let (o, s) = (v * iw + 5 + 40 * k + u, v * 40 + u);
                assert_eq!(depth[o].to_bits(), single.depth[s].to_bits());
                assert_eq!(id[o], single.id[s]);
                assert_eq!(rgb[3 * o..3 * o + 3], single.rgb[3 * s..3 * s + 3]);
            }
        }
    }
    for v in 0..32 {
        for u in 0..5 {
            assert_eq!(
                (depth[v * iw + u], id[v * iw + u], rgb[3 * (v * iw + u)]),
                (-2.0, 77, 1)
            );
        }
    }
}

#[test]
fn rendering_is_deterministic_and_scratch_is_reused() {
    let (scene, bh) = box_house();
    let r = Renderer::new(&scene);
    let cam = CameraSpec::from_hfov(64, 48, 1.5, 0.05, 20.0).unwrap();
    let poses = box_house_poses(&bh, 0.1);
    let a = render_image(&r, &cam, &poses[9]);
    let n = cam.pixel_count();
    let (mut rgb, mut depth, mut id) = (vec![0u8; 3 * n], vec![0f32; n], vec![0u16; n]);
    let mut scratch = RenderScratch::default();
    let mut t = RgbdTarget::new(&mut rgb, &mut depth, &mut id, 64, 48).unwrap();
    r.render(&cam, &poses[0], &mut t, &mut scratch).unwrap();
    let ptr = (scratch.inv_z.as_ptr(), scratch.tri.as_ptr());
    for p in &poses[1..10] {
        r.render(&cam, p, &mut t, &mut scratch).unwrap();
    }
    assert_eq!(ptr, (scratch.inv_z.as_ptr(), scratch.tri.as_ptr()));
    assert_eq!(a.rgb, rgb);
    assert_eq!(a.id, id);
    assert!(a.depth.iter().zip(&depth).all(|(x, y)| x.to_bits() == y.to_bits()));
    // something is visible and shaded
    assert!(a.id.iter().filter(|&&i| i != 0).count() > n / 2);
}

#[test]
fn bad_inputs_are_errors() {
    let (scene, _) = box_house();
    let r = Renderer::new(&scene);
    let cam = CameraSpec::from_hfov(8, 6, 1.0, 0.05, 20.0).unwrap();
    let (mut rgb, mut depth, mut id) = (vec![0u8; 3 * 48], vec![0f32; 48], vec![0u16; 48]);
    let mut s = RenderScratch::default();
    let mut t = RgbdTarget::new(&mut rgb, &mut depth, &mut id, 8, 6).unwrap();
    let bad = Pose::from_parts(Vec3::new(f32::NAN, 0.0, 0.0), Rot3::IDENTITY);
    assert!(r.render(&cam, &bad, &mut t, &mut s).is_err());
    let tall = CameraSpec { height_px: 7, ..cam };
    assert!(r.render(&tall, &Pose::IDENTITY, &mut t, &mut s).is_err());
    let broken = CameraSpec { near_m: -1.0, ..cam };
    let e = r
        .render(&broken, &Pose::IDENTITY, &mut t, &mut s)
        .unwrap_err()
        .to_string();
    assert!(e.contains("near_m"), "{e}");
}

#[test]
fn renderer_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Renderer>();
    check::<RenderScratch>();
}

#[test]
fn simd_and_scalar_kernels_give_identical_images() {
    let (scene, bh) = box_house();
    let fast = Renderer::new(&scene);
    // the AVX2 fill kernel too where the default is the AVX-512 one
    let avx2 = Renderer::new(&scene).with_avx512(false);
    let slow = Renderer::new(&scene).with_simd(false);
    assert!(!slow.simd() && !avx2.avx512());
    if !fast.simd() {
        eprintln!("no AVX2 on this CPU: only the scalar kernels run");
    }
    // odd sizes exercise partial 8-pixel chunks at row ends
    for (w, h) in [(61u32, 37u32), (128, 96)] {
        let cam = CameraSpec::from_hfov(w, h, 1.6, 0.05, 20.0).unwrap();
        for pose in box_house_poses(&bh, 0.25).iter().step_by(4) {
            let b = render_image(&slow, &cam, pose);
            for r in [&fast, &avx2] {
                let a = render_image(r, &cam, pose);
                assert_eq!(a.id, b.id);
                assert_eq!(a.rgb, b.rgb);
                assert!(a.depth.iter().zip(&b.depth).all(|(x, y)| x.to_bits() == y.to_bits()));
            }
        }
    }
}

/// Eye poses in a generated house: the centre of each room's first rectangle, 1.25 m high.
fn room_poses(scene: &Scene, pitch_down: f32) -> Vec<Pose> {
    scene
        .rooms
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let c = r.rects[0].center_m();
            optical_pose(Vec3::new(c[0], c[1], 1.25), 0.9 * k as f32, pitch_down)
        })
        .collect()
}

#[test]
fn generated_houses_match_parry_ray_casts() {
    let gen = gvln_scenes::HouseGenerator::new(gvln_scenes::HouseSpec::default()).unwrap();
    let cam = CameraSpec::from_hfov(96, 72, 90f32.to_radians(), 0.05, 20.0).unwrap();
    let (mut agree, mut total) = (0, 0);
    for seed in 0..20u64 {
        let scene = gen.generate(seed).unwrap();
        let poses: Vec<Pose> = room_poses(&scene, 0.26).into_iter().take(3).collect();
        let (a, t) = ray_cast_agreement(&scene, &poses, &cam, 120, seed);
        agree += a;
        total += t;
    }
    eprintln!("generated houses: {agree}/{total} samples agree");
    assert!(total > 20 * 120, "too few samples: {total}");
    assert!(agree as f64 >= 0.995 * total as f64, "{agree}/{total}");
}

#[test]
fn occlusion_culling_changes_no_pixel_on_generated_houses() {
    let gen = gvln_scenes::HouseGenerator::new(gvln_scenes::HouseSpec::default()).unwrap();
    // odd sizes: partial tiles and 8-pixel chunks at the right and bottom edges (65: tile reads
    // past the last row end)
    let cams = [
        CameraSpec::from_hfov(77, 53, 90f32.to_radians(), 0.05, 20.0).unwrap(),
        CameraSpec::from_hfov(65, 41, 60f32.to_radians(), 0.05, 20.0).unwrap(),
    ];
    let mut scratch = RenderScratch::default();
    let (mut culled, mut plan_culled, mut frames) = (0u64, 0u64, 0u64);
    for seed in 0..6u64 {
        let scene = gen.generate(seed).unwrap();
        // small cameras: plan-view culling lowered to them
        let culling = Renderer::new(&scene).with_plan_min_px(0);
        assert!(culling.occlusion_culling());
        let plain = Renderer::new(&scene).with_occlusion_culling(false);
        let plain_scalar = Renderer::new(&scene).with_occlusion_culling(false).with_simd(false);
        let culling_scalar = Renderer::new(&scene).with_simd(false).with_plan_min_px(0);
        for (k, base) in room_poses(&scene, 0.2).iter().enumerate().take(4) {
            for turn in 0..3 {
                let yaw = Rot3::from_rotation_z(2.1 * turn as f32);
                let pose = Pose::from_parts(base.translation, yaw * base.rotation);
                let cam = &cams[(k + turn) % 2];
                let want = render_image(&plain, cam, &pose);
                for r in [&culling, &culling_scalar, &plain_scalar] {
                    let got = render_image_with(r, cam, &pose, &mut scratch);
                    if r.occlusion_culling() && r.simd() == culling.simd() {
                        culled += scratch.tiles.skipped;
                        plan_culled += std::mem::take(&mut scratch.plan.skipped);
                        frames += 1;
                    }
                    assert_same_image(&got, &want, &format!("seed {seed} pose {k} turn {turn}"));
                }
            }
        }
    }
    // the comparison must not be vacuous: hidden rooms behind near walls are actually skipped,
    // whole groups behind walls in plan view and single triangles by the tiles
    eprintln!("hidden: {plan_culled} groups in plan view, {culled} screen triangles, over {frames} frames");
    assert!(
        plan_culled > 10 * frames,
        "{plan_culled} groups behind walls in {frames} frames"
    );
    assert!(culled > frames, "{culled} occluded triangles in {frames} frames");
}

/// The plan-view wall culling changes no pixel where it is most delicate: eyes a few centimetres
/// from walls (inside the near-plane guard and just outside it), in door openings, near the floor
/// and the ceiling, looking up and down at any heading, on one- and two-storey houses, with a
/// narrow and a very wide lens and a far plane inside the house, and at the default size threshold;
/// and it is not vacuous there.
#[test]
fn plan_culling_changes_no_pixel_next_to_walls_and_in_doorways() {
    let one = gvln_scenes::HouseGenerator::new(gvln_scenes::HouseSpec::default()).unwrap();
    let two = gvln_scenes::HouseGenerator::new(gvln_scenes::HouseSpec {
        storeys: 2,
        ..Default::default()
    })
    .unwrap();
    let cams = [
        CameraSpec::from_hfov(48, 36, 79f32.to_radians(), 0.05, 20.0).unwrap(),
        CameraSpec::from_hfov(40, 24, 150f32.to_radians(), 0.05, 20.0).unwrap(),
        // a far plane inside the house: walls beyond it are left out of the shadows
        CameraSpec::from_hfov(44, 30, 100f32.to_radians(), 0.05, 3.0).unwrap(),
        // the smallest camera culled at the default threshold
        CameraSpec::from_hfov(256, 128, 90f32.to_radians(), 0.05, 10.0).unwrap(),
    ];
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    let mut scratch = RenderScratch::default();
    let (mut skipped, mut frames, mut skipped_default, mut frames_default) = (0u64, 0u64, 0u64, 0u64);
    for (gen, seeds) in [(&one, 0..4u64), (&two, 0..2)] {
        for seed in seeds {
            let scene = gen.generate(seed).unwrap();
            let (culling, small) = (Renderer::new(&scene), Renderer::new(&scene).with_plan_min_px(0));
            let plain = Renderer::new(&scene).with_occlusion_culling(false);
            let storey_z: Vec<f32> = scene.storeys.iter().map(|s| s.floor_z_m).collect();
            let mut eyes = Vec::new();
            for d in &scene.doors {
                eyes.push([d.center_m[0], d.center_m[1]]);
            }
            for room in &scene.rooms {
                let r = room.rects[0];
                for _ in 0..3 {
                    // a point on the rectangle's edge (a wall's centre line), pulled in by 3-30 cm
                    let inset = rng.random_range(0.03..0.3f32);
                    let x = rng.random_range(r.min_m[0]..r.max_m[0]);
                    let y = rng.random_range(r.min_m[1]..r.max_m[1]);
                    let p = match rng.random_range(0..4) {
                        0 => [r.min_m[0] + inset, y],
                        1 => [r.max_m[0] - inset, y],
                        2 => [x, r.min_m[1] + inset],
                        _ => [x, r.max_m[1] - inset],
                    };
                    eyes.push(p);
                }
            }
            for (k, p) in eyes.iter().enumerate() {
                let floor = storey_z.get(k % storey_z.len().max(1)).copied().unwrap_or(0.0);
                let z = floor + rng.random_range(0.05..2.55f32);
                let pose = optical_pose(
                    Vec3::new(p[0], p[1], z),
                    rng.random_range(-3.2..3.2f32),
                    rng.random_range(-0.7..0.7f32),
                );
                let cam = &cams[k % 4];
                let culling = if k % 4 == 3 { &culling } else { &small };
                let want = render_image(&plain, cam, &pose);
                let got = render_image_with(culling, cam, &pose, &mut scratch);
                let s = std::mem::take(&mut scratch.plan.skipped);
                (skipped, frames) = (skipped + s, frames + 1);
                if k % 4 == 3 {
                    (skipped_default, frames_default) = (skipped_default + s, frames_default + 1);
                }
                assert_same_image(&got, &want, &format!("seed {seed} eye {k} {pose:?}"));
            }
        }
    }
    eprintln!("plan view: {skipped} groups skipped over {frames} frames ({skipped_default} over {frames_default} at the default threshold)");
    assert!(skipped > 5 * frames, "{skipped} groups skipped in {frames} frames");
    assert!(
        skipped_default > 5 * frames_default,
        "{skipped_default} in {frames_default} frames"
    );
}

#[test]
fn depth_only_targets_get_the_full_renders_depth_and_ids_bit_for_bit() {
    let gen = gvln_scenes::HouseGenerator::new(gvln_scenes::HouseSpec::default()).unwrap();
    let (bh_scene, bh) = box_house();
    let scenes = [bh_scene, gen.generate(5).unwrap()];
    // odd width: partial 8-pixel chunks at the end of the band; the band starts at column 3
    let cam = CameraSpec::from_hfov(45, 29, 1.3, 0.05, 20.0).unwrap();
    let (iw, ih) = (51usize, 29usize);
    for (k, scene) in scenes.iter().enumerate() {
        let poses = if k == 0 {
            box_house_poses(&bh, 0.2)
        } else {
            room_poses(scene, 0.26)
        };
        for simd in [true, false] {
            let r = Renderer::new(scene).with_simd(simd);
            for pose in poses.iter().take(6) {
                let want = render_image(&r, &cam, pose);
                for with_instance in [false, true] {
                    let (mut depth, mut id) = (vec![-3.0f32; iw * ih], vec![77u16; iw * ih]);
                    let inst = with_instance.then_some(&mut id[..]);
                    let mut t = RgbdTarget::depth_only(&mut depth, inst, iw as u32, ih as u32)
                        .unwrap()
                        .with_x_offset(3);
                    r.render(&cam, pose, &mut t, &mut RenderScratch::default()).unwrap();
                    for y in 0..ih {
                        for x in 0..iw {
                            let o = y * iw + x;
                            if !(3..48).contains(&x) {
                                assert_eq!((depth[o], id[o]), (-3.0, 77), "outside the band ({x},{y})");
                                continue;
                            }
                            let s = y * 45 + x - 3;
                            assert_eq!(depth[o].to_bits(), want.depth[s].to_bits(), "({x},{y})");
                            assert_eq!(id[o], if with_instance { want.id[s] } else { 77 });
                        }
                    }
                }
            }
        }
    }
}

/// Our own `scene.glb` of generated houses, imported back as triangle meshes: depth and ids
/// agree with the primitive scene's render pixel for pixel (within a hair of depth) and with
/// parry ray casts against the imported triangles.
#[test]
fn imported_glb_houses_render_like_the_primitive_scenes() {
    let gen = gvln_scenes::HouseGenerator::new(gvln_scenes::HouseSpec::default()).unwrap();
    let cam = CameraSpec::from_hfov(96, 72, 90f32.to_radians(), 0.05, 20.0).unwrap();
    let (mut same, mut pixels, mut agree, mut total) = (0usize, 0usize, 0, 0);
    for seed in [1u64, 4, 9] {
        let scene = gen.generate(seed).unwrap();
        let glb = gvln_scenes::to_glb(&scene);
        let imported = gvln_scenes::import::import_gltf_slice(&glb, &Default::default()).unwrap();
        assert!(!imported.meshes.is_empty());
        assert_eq!(imported.objects.len(), scene.objects.len());
        let (a, b) = (Renderer::new(&scene), Renderer::new(&imported));
        let poses: Vec<Pose> = room_poses(&scene, 0.26).into_iter().take(4).collect();
        for pose in &poses {
            let (x, y) = (render_image(&a, &cam, pose), render_image(&b, &cam, pose));
            for i in 0..x.id.len() {
                pixels += 1;
                if x.id[i] == y.id[i] && (x.depth[i] - y.depth[i]).abs() <= 1e-3 * (1.0 + x.depth[i]) {
                    same += 1;
                }
            }
            // the same colours too: vertex-free meshes keep their material and pattern
            let close_rgb = x.rgb.iter().zip(&y.rgb).filter(|(p, q)| p.abs_diff(**q) <= 2).count();
            assert!(
                close_rgb as f64 >= 0.99 * x.rgb.len() as f64,
                "{close_rgb}/{}",
                x.rgb.len()
            );
        }
        let (ag, t) = ray_cast_agreement(&imported, &poses, &cam, 150, seed);
        agree += ag;
        total += t;
    }
    eprintln!("imported houses: {same}/{pixels} pixels as the primitives, {agree}/{total} parry samples");
    // shared edges of different triangulations may flip a pixel's tie; nothing more
    assert!(same as f64 >= 0.998 * pixels as f64, "{same}/{pixels}");
    assert!(agree as f64 >= 0.995 * total as f64, "{agree}/{total}");
}

/// A hand-made mesh: a vertex-coloured quad facing the camera shows the average colour of each
/// triangle's vertices, lit like a primitive face of that colour; a single-sided quad seen from
/// behind is culled, a double-sided one is not.
#[test]
fn mesh_parts_take_vertex_colours_and_cull_back_faces_unless_double_sided() {
    use gvln_scenes::SceneMesh;
    // the plane x = 2 facing -x (towards a camera at the origin looking along +x)
    let quad = |double_sided: bool| SceneMesh {
        positions_m: vec![[2.0, 3.0, -3.0], [2.0, -3.0, -3.0], [2.0, -3.0, 3.0], [2.0, 3.0, 3.0]],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        colors_rgb: vec![[200, 40, 40]; 4],
        double_sided,
        ..Default::default()
    };
    let cam = CameraSpec::from_hfov(32, 24, 1.0, 0.05, 20.0).unwrap();
    let facing = Pose::from_parts(
        Vec3::ZERO,
        Rot3::from_mat3(&Mat3::from_cols(-Vec3::Y, -Vec3::Z, Vec3::X)),
    );
    let behind = optical_pose(Vec3::new(4.0, 0.0, 0.0), std::f32::consts::PI, 0.0);
    let mut reference = scene_of(vec![boxed(5, [2.1, 0.0, 0.0], [0.1, 3.0, 3.0], 0.0)]);
    reference.objects[0].parts[0].material = Material::new([200, 40, 40], Pattern::Plain);
    let want = render_image(&Renderer::new(&reference), &cam, &facing);
    for double_sided in [false, true] {
        let mut s = scene_of(vec![]);
        let m = quad(double_sided);
        let part = m.part(0, Material::new([1, 2, 3], Pattern::Plain)).unwrap();
        s.meshes.push(m);
        s.objects.push(Object {
            id: 5,
            category: "panel".into(),
            room: None,
            position_m: [2.0, 0.0, -3.0],
            yaw_rad: 0.0,
            collides: true,
            parts: vec![part],
        });
        s.validate().unwrap();
        let r = Renderer::new(&s);
        let img = render_image(&r, &cam, &facing);
        assert!(img.id.iter().all(|&i| i == 5));
        assert!(img.depth.iter().all(|d| (d - 2.0).abs() < 1e-4));
        // the same lit colour (a linear average of equal colours may differ by an ulp)
        assert!(
            img.rgb.iter().zip(&want.rgb).all(|(a, b)| a.abs_diff(*b) <= 1),
            "double_sided = {double_sided}: {:?} vs {:?}",
            &img.rgb[..6],
            &want.rgb[..6]
        );
        let back = render_image(&r, &cam, &behind);
        let seen = back.id.iter().filter(|&&i| i == 5).count();
        if double_sided {
            assert_eq!(seen, back.id.len());
        } else {
            assert_eq!(seen, 0);
        }
    }
}

/// An 8x8 texture whose texel (i, j) has red 16 + 28 i, green 16 + 28 j: every texel distinct.
fn palette_texture() -> gvln_scenes::MeshTexture {
    let rgba: Vec<u8> = (0..64u32)
        .flat_map(|k| [(16 + 28 * (k % 8)) as u8, (16 + 28 * (k / 8)) as u8, 200, 255])
        .collect();
    gvln_scenes::MeshTexture::new(8, 8, rgba).unwrap()
}

/// The parallelogram `p0`, `p0 + e1`, `p0 + e1 + e2`, `p0 + e2` (front face on the side of
/// `e1 x e2`) with UVs `(0, 0)`, `(uv_max[0], 0)`, `uv_max`, `(0, uv_max[1])`, as a white
/// textured mesh scene (instance 9).
fn textured_quad(p0: [f64; 3], e1: [f64; 3], e2: [f64; 3], uv_max: [f32; 2]) -> Scene {
    use gvln_scenes::SceneMesh;
    let at = |a: f64, b: f64| std::array::from_fn(|k| (p0[k] + a * e1[k] + b * e2[k]) as f32);
    let m = SceneMesh {
        positions_m: vec![at(0.0, 0.0), at(1.0, 0.0), at(1.0, 1.0), at(0.0, 1.0)],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        uvs: vec![[0.0, 0.0], [uv_max[0], 0.0], uv_max, [0.0, uv_max[1]]],
        texture: Some(palette_texture()),
        ..Default::default()
    };
    let mut s = scene_of(vec![]);
    let part = m.part(0, Material::new([255, 255, 255], Pattern::Tiles)).unwrap();
    s.meshes.push(m);
    s.objects.push(Object {
        id: 9,
        category: "poster".into(),
        room: None,
        position_m: part.center_m,
        yaw_rad: 0.0,
        collides: true,
        parts: vec![part],
    });
    s.validate().unwrap();
    s
}

/// Per pixel of a textured quad, the texel an exact ray-plane intersection selects (analytic, in
/// f64) against the rendered colour, and against what screen-space (affine) interpolation of the
/// UVs over the projected triangles would select. Returns (pixels checked, pixels where the
/// affine texel differs).
fn check_texels(p0: [f64; 3], e1: [f64; 3], e2: [f64; 3], uv_max: [f32; 2], pose: &Pose) -> (usize, usize) {
    let scene = textured_quad(p0, e1, e2, uv_max);
    let cam = CameraSpec::from_hfov(64, 48, 1.2, 0.05, 40.0).unwrap();
    let img = render_image(&Renderer::new(&scene), &cam, pose);
    let tex = palette_texture();
    let d = |v: Vec3| [v.x as f64, v.y as f64, v.z as f64];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let n = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    // the renderer's flat light for a white surface, as sRGB / 255
    let nl = (dot(n, n)).sqrt();
    let light = shading::light_factor([(n[0] / nl) as f32, (n[1] / nl) as f32, (n[2] / nl) as f32]);
    let k = shading::linear_to_srgb(light) / 255.0;
    let eye = d(pose.translation);
    // (s, r) in the parallelogram's edge coordinates (e1, e2 orthogonal here)
    let coords = |p: [f64; 3]| {
        let q = sub(p, p0);
        (dot(q, e1) / dot(e1, e1), dot(q, e2) / dot(e2, e2))
    };
    let texel_of = |s: f64, r: f64| {
        let (u, v) = (s * uv_max[0] as f64 * 8.0, r * uv_max[1] as f64 * 8.0);
        let near_edge = |t: f64| (t - t.round()).abs() < 2e-3;
        (!near_edge(u) && !near_edge(v))
            .then(|| (u.floor().rem_euclid(8.0) as usize, v.floor().rem_euclid(8.0) as usize))
    };
    // screen positions of the corners, for the affine comparison
    let corner: [[f64; 3]; 4] = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
        .map(|(a, b)| std::array::from_fn(|k| p0[k] + a * e1[k] + b * e2[k]));
    let cam_of = |p: [f64; 3]| {
        let q = pose.rotation.inverse() * (Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) - pose.translation);
        (
            cam.cx_px as f64 + cam.fx_px as f64 * q.x as f64 / q.z as f64,
            cam.cy_px as f64 + cam.fy_px as f64 * q.y as f64 / q.z as f64,
        )
    };
    let scr = corner.map(cam_of);
    let uvc = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let affine = |x: f64, y: f64| {
        for tri in [[0, 1, 2], [0, 2, 3]] {
            let [a, b, c] = tri.map(|i| scr[i]);
            let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
            let l1 = ((x - a.0) * (c.1 - a.1) - (y - a.1) * (c.0 - a.0)) / area;
            let l2 = ((b.0 - a.0) * (y - a.1) - (b.1 - a.1) * (x - a.0)) / area;
            if l1 >= 0.0 && l2 >= 0.0 && l1 + l2 <= 1.0 {
                let w = [1.0 - l1 - l2, l1, l2];
                let s = (0..3).map(|j| w[j] * uvc[tri[j]][0]).sum::<f64>();
                let r = (0..3).map(|j| w[j] * uvc[tri[j]][1]).sum::<f64>();
                return Some((s, r));
            }
        }
        None
    };
    let (mut checked, mut affine_wrong) = (0, 0);
    for y in 0..cam.height_px as usize {
        for x in 0..cam.width_px as usize {
            let i = y * cam.width_px as usize + x;
            let ray = d(world_ray(&cam, pose, x as f32 + 0.5, y as f32 + 0.5));
            let t = dot(n, sub(p0, eye)) / dot(n, ray);
            let p: [f64; 3] = std::array::from_fn(|k| eye[k] + t * ray[k]);
            let (s, r) = coords(p);
            let margin = 1e-3;
            let inside = t > 0.0 && (margin..1.0 - margin).contains(&s) && (margin..1.0 - margin).contains(&r);
            let outside = t <= 0.0 || s < -margin || s > 1.0 + margin || r < -margin || r > 1.0 + margin;
            if outside {
                assert_eq!(img.id[i], 0, "pixel ({x}, {y}) misses the quad");
                continue;
            }
            if !inside {
                continue;
            }
            assert_eq!(img.id[i], 9, "pixel ({x}, {y}) hits the quad");
            let Some((ti, tj)) = texel_of(s, r) else { continue };
            let o = 4 * (tj * 8 + ti);
            let want: [u8; 3] = std::array::from_fn(|c| (k * tex.rgba[o + c] as f32 + 0.5).min(255.0) as u8);
            assert_eq!(
                &img.rgb[3 * i..3 * i + 3],
                &want,
                "pixel ({x}, {y}): texel ({ti}, {tj})"
            );
            checked += 1;
            if let Some((sa, ra)) = affine(x as f64 + 0.5, y as f64 + 0.5) {
                if texel_of(sa, ra) != Some((ti, tj)) {
                    affine_wrong += 1;
                }
            }
        }
    }
    (checked, affine_wrong)
}

/// Per-pixel texture sampling is perspective-correct: the colour of every pixel of a textured
/// quad is the texel under the exact ray-plane intersection, for a quad facing the camera and a
/// floor quad seen at a grazing angle (where screen-space interpolation picks a different texel
/// on most pixels).
#[test]
fn textured_quads_show_the_texel_under_each_pixel() {
    let facing = Pose::from_parts(
        Vec3::ZERO,
        Rot3::from_mat3(&Mat3::from_cols(-Vec3::Y, -Vec3::Z, Vec3::X)),
    );
    // the wall x = 2 facing -x, UVs repeating 3 x 2 times
    let (checked, affine_wrong) =
        check_texels([2.0, 1.5, -1.0], [0.0, -3.0, 0.0], [0.0, 0.0, 2.0], [3.0, 2.0], &facing);
    assert!(checked > 1200, "{checked}");
    // parallel to the image plane, screen-space interpolation is exact: the comparison is sound
    assert_eq!(affine_wrong, 0);
    // a 4 m x 12 m floor 1 m below the camera, looking 0.3 rad down
    let down = optical_pose(Vec3::ZERO, 0.0, 0.3);
    let (checked, affine_wrong) = check_texels([0.3, 2.0, -1.0], [0.0, -4.0, 0.0], [12.0, 0.0, 0.0], [2.0, 6.0], &down);
    assert!(checked > 1000, "{checked}");
    assert!(
        affine_wrong * 2 > checked,
        "affine interpolation would be wrong on only {affine_wrong} of {checked}"
    );
}

/// Textured meshes keep the renderer's other guarantees: the SIMD and scalar paths, and
/// occlusion culling on or off, give the same image; depth is the plane's.
#[test]
fn textured_meshes_render_alike_on_every_path() {
    let scene = textured_quad([2.0, 1.5, -1.0], [0.0, -3.0, 0.0], [0.0, 0.0, 2.0], [3.0, 2.0]);
    let cam = CameraSpec::from_hfov(64, 48, 1.2, 0.05, 40.0).unwrap();
    let pose = optical_pose(Vec3::new(0.2, 0.1, 0.0), 0.1, 0.05);
    let r = Renderer::new(&scene);
    let a = render_image(&r, &cam, &pose);
    let b = render_image(&r.clone().with_simd(false).with_occlusion_culling(false), &cam, &pose);
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(a.id, b.id);
    assert!(a.depth.iter().zip(&b.depth).all(|(x, y)| x.to_bits() == y.to_bits()));
}

/// The plan-view culling on the peers' box house (walls of the peer format, full height, no door
/// lintels) changes no pixel either, from every camera pose of the file, level and pitched.
#[test]
fn plan_culling_changes_no_pixel_in_the_box_house() {
    let (scene, bh) = box_house();
    let cam = CameraSpec::from_hfov(96, 64, bh.camera.hfov_deg.to_radians(), bh.camera.near, bh.camera.far).unwrap();
    let culling = Renderer::new(&scene).with_plan_min_px(0);
    let plain = Renderer::new(&scene).with_occlusion_culling(false);
    let mut poses = box_house_poses(&bh, 0.0);
    poses.extend(box_house_poses(&bh, 0.35));
    let (mut scratch, mut skipped) = (RenderScratch::default(), 0u64);
    for (k, pose) in poses.iter().enumerate() {
        let want = render_image(&plain, &cam, pose);
        let got = render_image_with(&culling, &cam, pose, &mut scratch);
        skipped += std::mem::take(&mut scratch.plan.skipped);
        assert_same_image(&got, &want, &format!("pose {k}"));
    }
    eprintln!("box house: {skipped} groups skipped over {} frames", poses.len());
    assert!(skipped > 0, "nothing culled in the box house");
}
