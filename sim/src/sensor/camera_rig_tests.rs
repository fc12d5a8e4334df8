//! Camera rig tests: presets by hand, round trips, seams, and rendering against analytic depth.

use gvln_scenes::{Material, Part, Pattern, Shape, TriMesh};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::*;
use crate::math::Rot3;

fn agent_pose(x: f32, y: f32, heading_rad: f32) -> Pose {
    Pose::from_parts(Vec3::new(x, y, 0.0), Rot3::from_rotation_z(heading_rad))
}

fn unit_close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a.normalize() - b.normalize()).length() < tol
}

#[test]
fn presets_match_the_design_numbers() {
    let g = CameraRig::preset("groundingvln").unwrap();
    assert_eq!((g.layout().width_px(), g.layout().height_px()), (960, 256));
    let uuids: Vec<&str> = g.cameras().iter().map(|c| c.uuid()).collect();
    assert_eq!(uuids, ["left", "front", "right"]);
    for (c, yaw_deg) in g.cameras().iter().zip([60.0f32, 0.0, -60.0]) {
        let s = c.spec();
        // fx = (W/2)/tan(HFOV/2) = 160/tan(30 deg) = 160·sqrt(3) = 277.128 px
        assert!((s.fx_px - 160.0 * 3f32.sqrt()).abs() < 1e-3 && s.fx_px == s.fy_px);
        assert!((c.mount().yaw_rad - yaw_deg.to_radians()).abs() < 1e-7);
        assert!((c.mount().pitch_down_rad - 15f32.to_radians()).abs() < 1e-7);
        assert_eq!(c.base_from_camera().translation, Vec3::new(0.0, 0.0, 1.25));
    }
    // The front camera looks 15 deg down; its bottom edge ray (v = 256) is 15 + atan(128/fx) deg
    // below the horizon and meets the floor 1.25 / tan(...) ≈ 1.50 m ahead (DESIGN §3).
    let bottom = g
        .ray_in_base(ImagePoint {
            panel: 1,
            u_px: 160.0,
            v_px: 256.0,
        })
        .unwrap();
    let t = -bottom.origin_m.z / bottom.direction.z;
    let hit = bottom.origin_m + t * bottom.direction;
    let want = 1.25 / (15f32.to_radians() + (128.0 / (160.0 * 3f32.sqrt())).atan()).tan();
    assert!(
        (hit.x - want).abs() < 1e-3 && (want - 1.50).abs() < 0.01,
        "{hit:?} {want}"
    );

    let v = CameraRig::preset("vlm_ce").unwrap();
    assert_eq!(
        (v.layout().width_px(), v.layout().height_px(), v.cameras().len()),
        (640, 480, 1)
    );
    assert!((v.cameras()[0].spec().hfov_rad() - 79f32.to_radians()).abs() < 1e-5);
    let r = CameraRig::preset("r2r_ce").unwrap();
    assert_eq!((r.layout().width_px(), r.layout().height_px()), (256, 256));
    assert!((r.cameras()[0].spec().fx_px - 128.0).abs() < 1e-3); // HFOV 90: fx = W/2
    let e = CameraRig::preset("habitat").unwrap_err().to_string();
    for name in CAMERA_RIG_PRESETS {
        assert!(e.contains(name), "{e}");
    }
    assert!(CameraRig::groundingvln(2.0)
        .unwrap_err()
        .to_string()
        .contains("pitch_down_rad"));
    for rig in [g, v, r] {
        rig.validate().unwrap();
    }
}

#[test]
fn serde_round_trip_and_validation() {
    let g = CameraRig::groundingvln(0.1).unwrap();
    let json = serde_json::to_string(&g).unwrap();
    let back: CameraRig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, g);
    // a bad pitch inside the JSON is rejected with the field named
    let bad = json.replacen("\"pitch_down_rad\":0.1", "\"pitch_down_rad\":3.0", 1);
    assert_ne!(bad, json);
    let e = serde_json::from_str::<CameraRig>(&bad).unwrap_err().to_string();
    assert!(e.contains("pitch_down_rad"), "{e}");
    // panels of different heights and duplicate uuids are rejected
    let cams = g.cameras().to_vec();
    let tall = MountedCamera::new(
        "tall",
        *cams[0].mount(),
        CameraSpec::from_hfov(320, 300, 1.0, 0.05, 10.0).unwrap(),
    )
    .unwrap();
    let e = CameraRig::new(vec![cams[0].clone(), tall]).unwrap_err().to_string();
    assert!(e.contains("cameras[1].height_px"), "{e}");
    let e = CameraRig::new(vec![cams[0].clone(), cams[0].clone()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("cameras[1].uuid"), "{e}");
    assert!(CameraRig::new(vec![]).is_err());
    assert!(MountedCamera::new(" ", *cams[0].mount(), *cams[0].spec()).is_err());
}

/// Level, the edge rays of adjacent panels coincide (no gap, no overlap) at every row. Pitched
/// (each camera about its own axis), they are mirror images about the seam's vertical plane: equal
/// elevation, azimuths symmetric about ±30°, the front panel's edge at the analytic
/// `atan(tan 30° / cos pitch)` on the centre row. The outer edges sit at ±90° level.
#[test]
fn adjacent_panels_edge_rays_level_and_pitched() {
    let az = |d: Vec3| d.y.atan2(d.x).to_degrees();
    let el = |d: Vec3| d.z.atan2(d.x.hypot(d.y)).to_degrees();
    for pitch_deg in [0.0f32, 15.0, -10.0, 35.0] {
        let g = CameraRig::groundingvln(pitch_deg.to_radians()).unwrap();
        for k in 0..=32 {
            let v = k as f32 * 8.0;
            let ray = |panel, u| {
                g.ray_in_base(ImagePoint {
                    panel,
                    u_px: u,
                    v_px: v,
                })
                .unwrap()
                .direction
            };
            for (a, b, seam) in [
                (ray(1, 0.0), ray(0, 320.0), 30.0f32),
                (ray(1, 320.0), ray(2, 0.0), -30.0),
            ] {
                if pitch_deg == 0.0 {
                    assert!(unit_close(a, b, 1e-6), "level, v {v}");
                }
                assert!(
                    (el(a) - el(b)).abs() < 1e-3,
                    "pitch {pitch_deg} v {v}: {} vs {}",
                    el(a),
                    el(b)
                );
                assert!((az(a) + az(b) - 2.0 * seam).abs() < 1e-3, "pitch {pitch_deg} v {v}");
            }
        }
        let centre = g
            .ray_in_base(ImagePoint {
                panel: 1,
                u_px: 0.0,
                v_px: 128.0,
            })
            .unwrap()
            .direction;
        let want = (30f32.to_radians().tan() / pitch_deg.to_radians().cos())
            .atan()
            .to_degrees();
        assert!(
            (az(centre) - want).abs() < 1e-3,
            "pitch {pitch_deg}: {} vs {want}",
            az(centre)
        );
        // every panel's horizon is level: a row's two ends have the same elevation
        for panel in 0..3 {
            let end = |u| {
                g.ray_in_base(ImagePoint {
                    panel,
                    u_px: u,
                    v_px: 64.0,
                })
                .unwrap()
                .direction
            };
            assert!(
                (el(end(0.0)) - el(end(320.0))).abs() < 1e-3,
                "pitch {pitch_deg} panel {panel}"
            );
        }
    }
    let g = CameraRig::groundingvln(0.0).unwrap();
    let edge = |panel, u| {
        g.ray_in_base(ImagePoint {
            panel,
            u_px: u,
            v_px: 128.0,
        })
        .unwrap()
        .direction
    };
    assert!(unit_close(edge(0, 0.0), Vec3::Y, 1e-6) && unit_close(edge(2, 320.0), -Vec3::Y, 1e-6));
}

#[test]
fn level_rig_covers_180_degrees_by_azimuth() {
    // Pitch 0: the stitched column X maps to azimuth linearly in tan within a panel and the seams
    // sit at ±30°, edges at ±90° (independent check: atan of the pinhole offset plus the yaw).
    let g = CameraRig::groundingvln(0.0).unwrap();
    for x in (0..=960).step_by(16) {
        let n = NormalizedPoint::new((x as i64 * 1000) / 960, 500).unwrap();
        let ip = g.layout().image_point_from_normalized(n);
        let d = g.ray_in_base(ip).unwrap().direction;
        let az = d.y.atan2(d.x).to_degrees();
        let yaw = [60.0f32, 0.0, -60.0][ip.panel];
        let want = yaw - ((ip.u_px - 160.0) / (160.0 * 3f32.sqrt())).atan().to_degrees();
        assert!((az - want).abs() < 1e-3, "{x}: {az} vs {want}");
        assert!((-90.0 - 1e-3..=90.0 + 1e-3).contains(&az));
    }
}

#[test]
fn world_point_projects_to_a_pixel_whose_ray_passes_through_it() {
    let mut rng = Pcg64Mcg::seed_from_u64(17);
    for rig in ["groundingvln", "vlm_ce", "r2r_ce"].map(|n| CameraRig::preset(n).unwrap()) {
        let mut seen = 0;
        for _ in 0..2000 {
            let pose = agent_pose(
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(-3.2..3.2),
            );
            let p_base = Vec3::new(
                rng.random_range(-6.0..6.0),
                rng.random_range(-6.0..6.0),
                rng.random_range(-1.0..3.0),
            );
            let p_world = pose.transform_point(p_base);
            let Some(proj) = rig.project_world_point(&pose, p_world).unwrap() else {
                // not visible: then no panel's frustum contains it (checked by brute force)
                for cam in rig.cameras() {
                    let q = cam.base_from_camera().inverse_transform_point(p_base);
                    let s = cam.spec();
                    let (u, v) = (s.fx_px * q.x / q.z + s.cx_px, s.fy_px * q.y / q.z + s.cy_px);
                    let inside = q.z >= s.near_m
                        && q.z <= s.far_m
                        && (0.0..=s.width_px as f32).contains(&u)
                        && (0.0..=s.height_px as f32).contains(&v);
                    assert!(!inside);
                }
                continue;
            };
            seen += 1;
            let ray = rig.ray_in_world(&pose, proj.image).unwrap();
            let back = ray.point_at_depth(proj.depth_m);
            assert!(
                (back - p_world).length() < 1e-4 * (1.0 + p_base.length()),
                "{back:?} vs {p_world:?}"
            );
            // the pixel contains the position; normalized is within half a step of it
            let l = rig.layout();
            let x = l.panel_x_offset_px(proj.image.panel) as f32 + proj.image.u_px;
            let (col, row) = l.stitched_from_panel_pixel(proj.pixel).unwrap();
            assert!(x >= col as f32 - 1e-3 && x <= col as f32 + 1.0 + 1e-3);
            assert!(proj.image.v_px >= row as f32 - 1e-3 && proj.image.v_px <= row as f32 + 1.0 + 1e-3);
            let xn = x as f64 * 1000.0 / l.width_px() as f64;
            assert!((proj.normalized.x() as f64 - xn).abs() <= 0.5 + 1e-6);
        }
        assert!(seen > 100, "only {seen} points visible");
    }
}

#[test]
fn normalized_ray_round_trips_through_projection() {
    let g = CameraRig::preset("groundingvln").unwrap();
    let pose = agent_pose(1.0, -2.0, 0.7);
    let (mut exact, mut shared) = (0, 0);
    // interior points (on the outer image edges float error may put the projection a hair outside)
    for x in (3..=997).step_by(7) {
        for y in (10..=990).step_by(53) {
            let n = NormalizedPoint::new(x, y).unwrap();
            let ray = g.world_ray_from_normalized(&pose, n).unwrap();
            let p = ray.point_at_depth(2.5);
            let proj = g
                .project_world_point(&pose, p)
                .unwrap()
                .expect("on the ray, inside the image");
            if proj.normalized != n {
                // pitched cameras overlap beside the seams below the top rows (CameraMount): there
                // the point is also seen by the neighbouring panel, which may win the projection.
                // Its pixel must then see the same point, and lie within the overlap band
                // (≤ 8.6° ≈ 46 px from a seam at 15°).
                let (from, to) = (g.layout().image_point_from_normalized(n), proj.image);
                assert_ne!(from.panel, to.panel, "{n:?} -> {:?}", proj.normalized);
                let back = g.world_ray_from_normalized(&pose, proj.normalized).unwrap();
                let off = (p - back.origin_m).cross(back.direction.normalize()).length();
                assert!(off < 0.02, "{n:?}: {off} m off the other panel's ray");
                let col = x as f32 * 0.96;
                let seam = (col - 320.0).abs().min((col - 640.0).abs());
                assert!(seam < 47.0, "{n:?} is {seam} px from a seam");
                shared += 1;
                continue;
            }
            exact += 1;
            assert!((proj.depth_m - 2.5).abs() < 1e-4);
            // the depth lookup pixel is the one the layout names (up to float error when the
            // position lies exactly on a pixel boundary, e.g. x = 25 -> X = 24.0)
            let l = g.layout();
            let (c0, r0) = l.stitched_from_panel_pixel(l.pixel_from_normalized(n)).unwrap();
            let (c1, r1) = l.stitched_from_panel_pixel(proj.pixel).unwrap();
            assert!(c0.abs_diff(c1) <= 1 && r0.abs_diff(r1) <= 1, "{n:?}");
        }
    }
    assert!(shared > 0 && shared * 10 < exact, "{exact} exact, {shared} in overlaps");
}

#[test]
fn panel_boundaries_map_to_the_right_panel() {
    // Level rig: a point at azimuth 30° + δ is in the left panel, 30° - δ in the front one,
    // -30° - δ in the right one.
    let g = CameraRig::groundingvln(0.0).unwrap();
    let at = |az_deg: f32| {
        let a = az_deg.to_radians();
        let p = Vec3::new(3.0 * a.cos(), 3.0 * a.sin(), 1.25);
        g.project_base_point(p).unwrap().unwrap()
    };
    assert_eq!(at(30.5).image.panel, 0);
    assert_eq!(at(29.5).image.panel, 1);
    assert_eq!(at(-29.5).image.panel, 1);
    assert_eq!(at(-30.5).image.panel, 2);
    // 29.5° from either optical axis: u = 160 ± fx·tan(29.5°) ≈ 160 ± 156.8 px
    let off = 160.0 * 3f32.sqrt() * 29.5f32.to_radians().tan();
    assert!((at(30.5).image.u_px - (160.0 + off)).abs() < 1e-2);
    assert!((at(29.5).image.u_px - (160.0 - off)).abs() < 1e-2);
    // so in the stitched image the two points sit symmetrically about the seam at X = 320
    let xs = |pr: Projection| g.layout().panel_x_offset_px(pr.image.panel) as f32 + pr.image.u_px;
    assert!((xs(at(30.5)) + xs(at(29.5)) - 640.0).abs() < 1e-2);
    // behind the agent and beyond far: not visible
    assert!(g.project_base_point(Vec3::new(-3.0, 0.0, 1.25)).unwrap().is_none());
    assert!(g.project_base_point(Vec3::new(30.0, 0.0, 1.25)).unwrap().is_none());
    assert!(g.project_base_point(Vec3::new(f32::NAN, 0.0, 1.25)).is_err());
}

#[test]
fn bad_image_points_and_poses_are_errors() {
    let g = CameraRig::preset("groundingvln").unwrap();
    for p in [
        ImagePoint {
            panel: 3,
            u_px: 0.0,
            v_px: 0.0,
        },
        ImagePoint {
            panel: 0,
            u_px: -0.5,
            v_px: 0.0,
        },
        ImagePoint {
            panel: 0,
            u_px: 0.0,
            v_px: 257.0,
        },
        ImagePoint {
            panel: 0,
            u_px: f32::NAN,
            v_px: 0.0,
        },
    ] {
        assert!(g.ray_in_base(p).is_err(), "{p:?}");
    }
    let bad = Pose::from_parts(Vec3::new(f32::NAN, 0.0, 0.0), Rot3::IDENTITY);
    let n = NormalizedPoint::new(500, 500).unwrap();
    assert!(g.world_ray_from_normalized(&bad, n).is_err());
    assert!(g.project_world_point(&bad, Vec3::ZERO).is_err());
}

/// A huge vertical wall at world x = 3 (the agent at the origin faces +X at heading 0): every
/// pixel whose ray goes forward sees it at z-depth 3 / dir.x (the ray's x component grows by
/// dir.x per metre of z-depth), unless that is beyond the far plane.
#[test]
fn render_writes_each_panel_into_its_band() {
    let mut mesh = TriMesh::default();
    let start = mesh.triangles.len() as u32;
    mesh.push_part(
        &Part {
            shape: Shape::Box {
                half_extents_m: [0.05, 60.0, 30.0],
            },
            center_m: [3.05, 0.0, 0.0],
            yaw_rad: 0.0,
            material: Material::new([200, 200, 200], Pattern::Plain),
        },
        7,
    );
    mesh.object_triangles.push(start..mesh.triangles.len() as u32);
    let renderer = Renderer::from_mesh(mesh);
    let rig = CameraRig::preset("groundingvln").unwrap();
    let mut obs = Observation::for_rig(&rig);
    obs.depth_m.fill(-1.0);
    let pose = agent_pose(0.0, 0.0, 0.0);
    rig.render(&renderer, &pose, &mut obs, &mut RenderScratch::default())
        .unwrap();
    let (mut hits, mut misses) = (0, 0);
    for y in (0..256).step_by(5) {
        for x in (0..960).step_by(5) {
            let px = rig.layout().panel_pixel_from_stitched(x, y).unwrap();
            let ray = rig.ray_in_world(&pose, px.centre()).unwrap();
            let i = obs.index(x, y);
            let want = if ray.direction.x > 0.0 {
                3.0 / ray.direction.x
            } else {
                f32::INFINITY
            };
            if (want - 10.0).abs() < 0.2 {
                continue; // at the far plane: either answer is fine
            }
            if want < 10.0 {
                assert!(
                    (obs.depth_m[i] - want).abs() < 1e-3 * want,
                    "({x}, {y}): {} vs {want}",
                    obs.depth_m[i]
                );
                assert_eq!(obs.instance[i], 7);
                hits += 1;
            } else {
                assert_eq!((obs.depth_m[i], obs.instance[i]), (0.0, 0), "({x}, {y})");
                misses += 1;
            }
        }
    }
    assert!(hits > 3000 && misses > 300, "{hits} {misses}");
    // pixel -> depth -> world point lands on the wall plane x = 3 (or None where nothing is seen)
    let pose_b = agent_pose(0.0, 0.0, 0.0);
    for x in (0..1000).step_by(37) {
        let n = NormalizedPoint::new(x, 640).unwrap();
        let px = rig.layout().pixel_from_normalized(n);
        let (col, row) = rig.layout().stitched_from_panel_pixel(px).unwrap();
        match rig.point_from_normalized(&pose_b, &obs, n).unwrap() {
            Some(p) => assert!((p.x - 3.0).abs() < 1e-3, "{x}: {p:?}"),
            None => assert_eq!(obs.depth_m[obs.index(col, row)], 0.0),
        }
    }
    // the wrong observation size is an error, not a panic
    let mut small = Observation::new(320, 256);
    assert!(rig
        .render(&renderer, &pose, &mut small, &mut RenderScratch::default())
        .is_err());
}

/// The renderer of generated house `seed`, the `groundingvln` rig, and an agent pose at the centre
/// of its first room facing `heading_rad`.
fn generated_house_view(seed: u64, heading_rad: f32) -> (Renderer, CameraRig, Pose) {
    let gen = gvln_scenes::HouseGenerator::new(gvln_scenes::HouseSpec::default()).unwrap();
    let scene = gen.generate(seed).unwrap();
    let c = scene.rooms[0].rects[0].center_m();
    (
        Renderer::new(&scene),
        CameraRig::preset("groundingvln").unwrap(),
        agent_pose(c[0], c[1], heading_rad),
    )
}

#[test]
fn render_depth_writes_the_full_renders_depth_and_ids_and_nothing_else() {
    let (renderer, rig, pose) = generated_house_view(2, 0.7);
    let mut scratch = RenderScratch::default();
    let mut full = Observation::for_rig(&rig);
    rig.render(&renderer, &pose, &mut full, &mut scratch).unwrap();
    for with_instance in [false, true] {
        let mut obs = Observation::for_rig(&rig);
        obs.rgb.fill(9);
        obs.instance.fill(999);
        rig.render_depth(&renderer, &pose, &mut obs, &mut scratch, with_instance)
            .unwrap();
        assert!(obs
            .depth_m
            .iter()
            .zip(&full.depth_m)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(obs.rgb.iter().all(|&v| v == 9), "rgb must be left alone");
        if with_instance {
            assert_eq!(obs.instance, full.instance);
        } else {
            assert!(obs.instance.iter().all(|&v| v == 999));
        }
    }
    assert!(full.depth_m.iter().filter(|&&d| d > 0.0).count() > full.depth_m.len() / 2);
    let mut wrong = Observation::new(10, 10);
    assert!(rig
        .render_depth(&renderer, &pose, &mut wrong, &mut scratch, false)
        .is_err());
}

#[test]
fn panels_rendered_on_their_own_threads_equal_the_sequential_render() {
    let (renderer, rig, pose) = generated_house_view(5, -1.1);
    let mut full = Observation::for_rig(&rig);
    rig.render(&renderer, &pose, &mut full, &mut RenderScratch::default())
        .unwrap();
    let (w, h) = (rig.layout().width_px(), rig.layout().height_px());
    let mut rgb = vec![9u8; full.rgb.len()];
    let mut depth = vec![-1f32; full.depth_m.len()];
    let mut target = RgbdTarget::without_instance(&mut rgb, &mut depth, w, h).unwrap();
    let panels = rig.panel_targets(&mut target).unwrap();
    let columns: Vec<_> = panels.iter().map(|p| p.columns()).collect();
    assert_eq!(columns, [0..320, 320..640, 640..960]);
    std::thread::scope(|s| {
        for (i, mut panel) in panels.into_iter().enumerate() {
            let (rig, renderer) = (&rig, &renderer);
            s.spawn(move || {
                rig.render_panel(i, renderer, &pose, &mut panel, &mut RenderScratch::default())
                    .unwrap()
            });
        }
    });
    assert_eq!(rgb, full.rgb);
    assert!(depth.iter().zip(&full.depth_m).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(full.depth_m.iter().filter(|&&d| d > 0.0).count() > full.depth_m.len() / 2);
}

#[test]
fn a_split_target_renders_only_inside_its_columns() {
    let rig = CameraRig::preset("groundingvln").unwrap();
    let renderer = Renderer::new(&gvln_scenes::Scene::empty(
        "empty",
        gvln_scenes::Rect::new([-1.0, -1.0], [1.0, 1.0]),
        2.5,
    ));
    let (w, h) = (rig.layout().width_px(), rig.layout().height_px());
    let n = (w * h) as usize;
    let (mut rgb, mut depth) = (vec![7u8; 3 * n], vec![-1f32; n]);
    let target = RgbdTarget::without_instance(&mut rgb, &mut depth, w, h).unwrap();
    assert!(!target.has_instance() && target.has_rgb() && target.columns() == (0..w));
    let (mut left, right) = target.split_at_column(400).unwrap();
    assert_eq!((left.columns(), right.columns()), (0..400, 400..w));
    assert_eq!(right.x_offset_px(), 400);
    let pose = agent_pose(0.0, 0.0, 0.0);
    let mut scratch = RenderScratch::default();
    // panel 1 (columns 320..640) crosses the split: an error naming the columns, not a write
    let e = rig
        .render_panel(1, &renderer, &pose, &mut left, &mut scratch)
        .unwrap_err();
    assert!(
        e.to_string().contains("[320, 640)") && e.to_string().contains("[0, 400)"),
        "{e}"
    );
    assert!(rig.render_panel(0, &renderer, &pose, &mut left, &mut scratch).is_ok());
    assert!(rig.render_panel(3, &renderer, &pose, &mut left, &mut scratch).is_err());
    // a split column outside the band is an error
    assert!(left.reborrow().split_at_column(401).is_err());
    let (a, b) = left.split_at_column(0).unwrap();
    assert_eq!((a.columns(), b.columns()), (0..0, 0..400));
    // the good render wrote panel 0's columns (background: depth 0), the failed one nothing
    for y in 0..h as usize {
        let row = y * w as usize;
        assert!(depth[row..row + 320].iter().all(|&d| d == 0.0), "row {y}");
        assert!(depth[row + 320..row + w as usize].iter().all(|&d| d == -1.0), "row {y}");
        assert!(
            rgb[3 * (row + 320)..3 * (row + w as usize)].iter().all(|&b| b == 7),
            "row {y}"
        );
    }
    // a rig's panel targets need a target of the stitched size
    let (mut r2, mut d2) = (vec![0u8; 3 * 320 * 256], vec![0f32; 320 * 256]);
    let mut small = RgbdTarget::without_instance(&mut r2, &mut d2, 320, 256).unwrap();
    assert!(rig.panel_targets(&mut small).is_err());
}
