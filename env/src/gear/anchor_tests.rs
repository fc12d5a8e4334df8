//! Anchor geometry against analytic scenes: a floor plane z = 0 and a wall x = 4 m, depth synthesised by
//! intersecting each pixel-centre ray with them.

use gvln_sim::math::{Pose, Rot3, Vec3};
use gvln_sim::sensor::{CameraRig, NormalizedPoint, Observation, GROUNDINGVLN_PITCH_DOWN_RAD};

use super::*;
use crate::protocol::{Action, Target};

const WALL_X_M: f32 = 4.0;

pub(super) fn synth_obs(rig: &CameraRig, pose: &Pose, wall: bool) -> Observation {
    let mut obs = Observation::for_rig(rig);
    let layout = rig.layout();
    for row in 0..layout.height_px() {
        for col in 0..layout.width_px() {
            let px = layout.panel_pixel_from_stitched(col, row).unwrap();
            let ray = rig.ray_in_world(pose, px.centre()).unwrap();
            let mut d = f32::INFINITY;
            if ray.direction.z < 0.0 {
                d = -ray.origin_m.z / ray.direction.z;
            }
            if wall && ray.direction.x > 0.0 {
                d = d.min((WALL_X_M - ray.origin_m.x) / ray.direction.x);
            }
            let i = obs.index(col, row);
            obs.depth_m[i] = if d.is_finite() && d < 10.0 { d } else { 0.0 };
        }
    }
    obs
}

fn anchor_with(gold: [u16; 2], wall: bool) -> Anchor {
    let rig = CameraRig::groundingvln(GROUNDINGVLN_PITCH_DOWN_RAD).unwrap();
    let pose = Pose::from_parts(Vec3::new(0.0, 0.0, 0.0), Rot3::IDENTITY);
    let obs = synth_obs(&rig, &pose, wall);
    Anchor {
        obs,
        rig,
        world_from_base: pose,
        route_xy_m: vec![[-1.0, 0.0], [10.0, 0.0]],
        gold_action: Action::Move {
            target: Target {
                label: "floor".into(),
                point: gold,
            },
        },
        gold_subtask: "walk ahead".into(),
        teacher_labels: vec![],
        previous_reasoning: None,
        recent_motion: None,
    }
}

#[test]
fn route_projection_hand_values() {
    let r = [[0.0, 0.0], [2.0, 0.0], [2.0, 3.0]];
    let (s, d) = project_on_route(&r, [1.0, 0.5]).unwrap();
    assert!((s - 1.0).abs() < 1e-12 && (d - 0.5).abs() < 1e-12);
    let (s, d) = project_on_route(&r, [3.0, 2.0]).unwrap();
    assert!((s - 4.0).abs() < 1e-12 && (d - 1.0).abs() < 1e-12);
    let (s, d) = project_on_route(&r, [-3.0, -4.0]).unwrap();
    assert!(s.abs() < 1e-12 && (d - 5.0).abs() < 1e-12);
    assert!(project_on_route(&r[..1], [0.0, 0.0]).is_none());
}

#[test]
fn support_surface_floor_stairs_and_obstacle() {
    let p = SupportParams::default();
    let mut pts = Vec::new();
    for i in 0..60 {
        for j in -10..10 {
            let (x, y) = (i as f32 * 0.05 + 0.02, j as f32 * 0.05 + 0.02);
            // Floor up to x = 1.5, then 0.15 m steps every 0.3 m (a stair), a box at y ∈ [-0.5, -0.3).
            let z = if x < 1.5 {
                0.0
            } else {
                0.15 * (((x - 1.5) / 0.3).floor() + 1.0)
            };
            pts.push(Vec3::new(x, y, z));
            if (-0.5..-0.3).contains(&y) && x < 1.0 {
                pts.push(Vec3::new(x, y, 0.6));
            }
        }
    }
    // An isolated platform 1 m up, not connected.
    pts.push(Vec3::new(0.52, 2.02, 1.0));
    let s = SupportSurface::build(pts, Vec3::ZERO, &p);
    assert_eq!(s.height_at(Vec3::new(0.52, 0.02, 0.0)), Some(0.0));
    assert!((s.height_at(Vec3::new(2.52, 0.02, 0.0)).unwrap() - 0.60).abs() < 1e-5);
    assert_eq!(s.height_at(Vec3::new(0.52, -0.42, 0.0)), None, "occupied by the box");
    assert_eq!(s.height_at(Vec3::new(0.52, 2.02, 1.0)), None, "not connected");
}

#[test]
fn anchor_geometry_and_map_on_a_floor_with_a_wall() {
    let cfg = GearConfig::default();
    let sp = SupportParams::default();
    let a = anchor_with([500, 800], true);
    let frame = a.frame(&cfg, &sp).unwrap();
    // P* lies on the floor ahead; d* its planar distance; κ = clip(d*/2).
    assert!(frame.target_m.z.abs() < 1e-4 && frame.target_m.x > 0.3);
    let d_star = f64::from(frame.target_m.length());
    assert!((frame.kappa - (d_star / 2.0).clamp(0.33, 1.0)).abs() < 1e-9);
    assert!((frame.s_agent_m - 1.0).abs() < 1e-9);
    assert!((frame.s_star_m - (1.0 + f64::from(frame.target_m.x))).abs() < 1e-5);
    let g = a.point_geometry(&frame, [500, 800]).unwrap().unwrap();
    assert!(
        g.v_nav && g.in_score_region && g.d_e_m == 0.0 && g.dh_m.abs() < 1e-4,
        "{g:?} {} {:?}",
        frame.support.len(),
        frame.target_m
    );
    assert!((g.d_perp_m - f64::from(frame.target_m.y.abs())).abs() < 1e-6);
    // A wall pixel (high in the front panel) has no support under it.
    let wall = a.endpoint([500, 150]).unwrap().unwrap();
    assert!((wall.x - WALL_X_M).abs() < 1e-3 && wall.z > 0.2);
    assert!(!a.point_geometry(&frame, [500, 150]).unwrap().unwrap().v_nav);
    let map = a.goal_map(&cfg, &sp).unwrap();
    let gold = map.cell_at([500, 800]);
    assert!(gold.valid && gold.nav && gold.q() >= 0.8, "{gold:?}");
    assert!(map.retains([500, 800], &cfg));
    let w = map.cell_at([500, 150]);
    assert!(!w.valid && !w.nav);
    // The left panel floor is walkable but outside F_t for a gold MOVE.
    let side = map.cell_at([100, 900]);
    assert!(!side.valid && side.nav, "{side:?}");
    let front_x = a.front_x();
    assert!(
        front_x[0] > 300 && front_x[0] < 340 && front_x[1] > 660 && front_x[1] < 670,
        "{front_x:?}"
    );
    // Gold pixel without depth is a clear error.
    let mut sky = anchor_with([500, 800], false);
    sky.gold_action = Action::Move {
        target: Target {
            label: "x".into(),
            point: [500, 0],
        },
    };
    assert!(sky.frame(&cfg, &sp).is_err());
    let _ = NormalizedPoint::new(0, 0).unwrap();
}

#[test]
fn from_live_and_instance_masks() {
    use crate::protocol::Decision;
    use gvln_sim::robot::PlanarPose;
    let rig = CameraRig::groundingvln(GROUNDINGVLN_PITCH_DOWN_RAD).unwrap();
    let pose = PlanarPose {
        x_m: 0.0,
        y_m: 0.0,
        yaw_rad: 0.0,
    };
    let mut obs = synth_obs(&rig, &pose.world_from_base(), true);
    // Instance 7 ("Blue Sofa") covers the stitched pixel under normalized (500, 500).
    let layout = rig.layout().clone();
    let (c, r) = layout
        .stitched_from_panel_pixel(layout.pixel_from_normalized(NormalizedPoint::new(500, 500).unwrap()))
        .unwrap();
    let i = obs.index(c, r);
    obs.instance[i] = 7;
    let think =
        "I have not moved yet. I see the <obj>Blue Sofa|[500,500]</obj> and the <obj>blue sofa.|[500,500]</obj>. \
                 I will go to the <target>floor|[500,800]</target>.";
    let gold = Decision::new(
        "walk ahead",
        Action::Move {
            target: Target {
                label: "floor".into(),
                point: [500, 800],
            },
        },
        think,
    )
    .unwrap();
    let path = [[-1.0, 0.0, 0.0], [10.0, 0.0, 0.0]];
    let a = Anchor::from_live(pose, obs.clone(), rig.clone(), &path, &gold, None, None).unwrap();
    assert_eq!(a.teacher_labels, vec!["Blue Sofa".to_string()]);
    assert_eq!(a.route_xy_m, vec![[-1.0, 0.0], [10.0, 0.0]]);
    let cat = |id: u16| (id == 7).then(|| "blue sofa".to_string());
    assert!(a.mask_contains("BLUE SOFA", [500, 500], &cat).unwrap());
    assert!(!a.mask_contains("chair", [500, 500], &cat).unwrap());
    assert!(!a.mask_contains("blue sofa", [100, 100], &cat).unwrap());
    assert!(a.mask_contains("blue sofa", [1001, 0], &cat).is_err());
    assert!(Anchor::from_live(pose, obs.clone(), rig.clone(), &path[..1], &gold, None, None).is_err());
    let small = Observation::new(10, 10);
    assert!(Anchor::from_live(pose, small, rig, &path, &gold, None, None).is_err());
    // Scoring the gold decision itself at this anchor: a correct MOVE with the teacher label inside its mask.
    let cfg = GearConfig::default();
    let map = a.goal_map(&cfg, &SupportParams::default()).unwrap();
    let ra = a.reward_anchor();
    let masks = |l: &str, p: [u16; 2]| a.mask_contains(l, p, &cat).unwrap_or(false);
    let b = score_decision(
        &gold,
        &ra,
        &map,
        &masks,
        &crate::protocol::MotionTolerances::default(),
        &cfg,
    );
    let q = map.cell_at([500, 800]).q();
    assert!(b.c_t && b.decision_correct && b.b_grd == 0.1);
    assert!((b.total - (0.3 + 0.2 + 0.5 * (2.0 * q - 1.0) + 0.1)).abs() < 1e-9);
}

#[test]
fn frame_endpoints_match_the_rig_unprojection() {
    let a = anchor_with([500, 800], true);
    let frame = a.frame(&GearConfig::default(), &SupportParams::default()).unwrap();
    let layout = a.rig.layout();
    let w = layout.width_px();
    let mut checked = 0;
    for row in (0..layout.height_px()).step_by(7) {
        for col in (0..w).step_by(13) {
            let px = layout.panel_pixel_from_stitched(col, row).unwrap();
            let want = a.rig.point_from_pixel_depth(&a.world_from_base, &a.obs, px).unwrap();
            let got = frame.endpoints_m[(row * w + col) as usize];
            match (want, got) {
                (None, None) => {}
                (Some(p), Some(q)) => {
                    assert!((p - q).length() < 1e-3, "pixel ({col}, {row}): {p:?} vs {q:?}");
                    checked += 1;
                }
                _ => panic!("pixel ({col}, {row}): {want:?} vs {got:?}"),
            }
        }
    }
    assert!(checked > 1000);
}

#[test]
fn non_horizontal_points_occupy_their_cell() {
    let p = SupportParams::default();
    // Floor around the agent and, 1 m ahead, a patch 15 cm up: a tread when its points are horizontal, a
    // wall fragment (lower part hidden) when they are not.
    let mut floor: Vec<(Vec3, bool)> = Vec::new();
    for i in 0..20 {
        for j in -5..5 {
            let (x, y) = (i as f32 * 0.1 + 0.05, j as f32 * 0.1 + 0.05);
            if (1.0..1.1).contains(&x) && (0.0..0.1).contains(&y) {
                continue;
            }
            floor.push((Vec3::new(x, y, 0.0), true));
        }
    }
    let patch = Vec3::new(1.05, 0.05, 0.15);
    let with = |flat: bool| {
        let mut pts = floor.clone();
        pts.push((patch, flat));
        SupportSurface::build_with_normals(pts, Vec3::ZERO, &p)
    };
    assert!((with(true).height_at(patch).unwrap() - 0.15).abs() < 1e-6);
    assert_eq!(with(false).height_at(patch), None);
    // One non-horizontal point among floor points occupies the whole cell.
    let mut pts = floor.clone();
    pts.push((Vec3::new(0.55, 0.05, 0.0), false));
    let s = SupportSurface::build_with_normals(pts, Vec3::ZERO, &p);
    assert_eq!(s.height_at(Vec3::new(0.52, 0.02, 0.0)), None);
    assert_eq!(s.height_at(Vec3::new(0.62, 0.02, 0.0)), Some(0.0));
}

/// The lazy per-pixel build (normals asked only in cells that could be support) equals flagging every
/// pixel first and building from the flags, on the analytic floor-and-wall anchor, with a box on the floor
/// and a few random invalid pixels (seeded), at every cell of the union of both grids.
#[test]
fn support_from_pixels_equals_the_eager_flagged_build() {
    use rand::{Rng, SeedableRng};
    let mut a = anchor_with([500, 800], true);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    for d in a.obs.depth_m.iter_mut() {
        if rng.random::<f32>() < 0.02 {
            *d = 0.0;
        }
    }
    let p = SupportParams::default();
    let frame = a.frame(&GearConfig::default(), &p).unwrap();
    let mut pts = frame.endpoints_m.clone();
    // A 40 cm box top 0.5 m up, 2 m ahead: its points are horizontal but far above the floor.
    for (k, e) in pts.iter_mut().enumerate() {
        if k % 97 == 0 {
            *e = Some(Vec3::new(
                2.0 + (k % 40) as f32 * 0.01,
                -0.2 + (k % 37) as f32 * 0.01,
                0.5,
            ));
        }
    }
    let mut test = a.horizontal_test(&pts, p.min_normal_z);
    let flags: Vec<bool> = (0..pts.len()).map(&mut test).collect();
    assert!(flags.iter().any(|&f| f) && flags.iter().any(|&f| !f));
    let eager = SupportSurface::build_with_normals(
        pts.iter().zip(&flags).filter_map(|(e, &f)| e.map(|e| (e, f))),
        frame.agent_m,
        &p,
    );
    let mut asked = 0usize;
    let mut test = a.horizontal_test(&pts, p.min_normal_z);
    let lazy = SupportSurface::build_from_pixels(
        &pts,
        |i| {
            asked += 1;
            test(i)
        },
        frame.agent_m,
        &p,
    );
    assert!(eager.len() > 100, "the floor is support: {} cells", eager.len());
    assert_eq!(eager.len(), lazy.len());
    for j in -120..120 {
        for i in -120..120 {
            let q = Vec3::new((i as f32 + 0.5) * p.cell_m, (j as f32 + 0.5) * p.cell_m, 0.0);
            assert_eq!(
                eager.height_at(q).map(f32::to_bits),
                lazy.height_at(q).map(f32::to_bits),
                "{q:?}"
            );
        }
    }
    // The wall's pixels sit in cells whose spread already occupies them: their normals were never needed.
    assert!(asked < pts.iter().flatten().count(), "asked {asked}");
}

#[test]
fn pixel_tables_match_the_layout_for_every_coordinate() {
    for rig in [
        CameraRig::groundingvln(GROUNDINGVLN_PITCH_DOWN_RAD).unwrap(),
        CameraRig::preset("vlm_ce").unwrap(),
    ] {
        let layout = rig.layout();
        let (cols, rows) = super::anchor::pixel_luts(layout).unwrap();
        for x in 0..=1000u16 {
            for y in (0..=1000u16).step_by(37).chain([1000]) {
                let px = layout.pixel_from_normalized(NormalizedPoint::new(i64::from(x), i64::from(y)).unwrap());
                let (c, r) = layout.stitched_from_panel_pixel(px).unwrap();
                assert_eq!(cols[usize::from(x)], (c as usize, px.panel), "x = {x}");
                assert_eq!(rows[usize::from(y)], r as usize, "y = {y}");
            }
        }
    }
}
