//! GEAR in a two-storey house: an anchor rendered from the feet height unprojects its pixels from
//! there and seeds the support surface at the floor the agent stands on (the upper floor here),
//! scoring an upper-floor point with V_nav = 1 and Δh = 0; the same anchor with its base left at
//! z = 0 (the old planar pose) puts the point a storey lower, off the surface.

use gvln_sim::math::Vec3;
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::AgentConfig;
use gvln_sim::sensor::{CameraRig, Observation};
use gvln_sim::world::World;

use super::*;
use crate::executor::storey_tests::{flight_height, on_flight, straight_house};
use crate::protocol::{Action, Decision, Target};

#[test]
fn anchor_upstairs_seeds_the_support_at_the_feet_height() {
    let house = straight_house();
    let f = house.stairs[0].flights[0];
    let z1 = house.storeys[1].floor_z_m;
    let mut w = World::new(&house, AgentConfig::r2r_ce()).unwrap();
    // on the upper corridor above the middle of the flight, facing along it (+x)
    let mid = on_flight(&f, 0.5 * f.run_m(), 0.0);
    w.set_agent_pose_at_height(mid[0], -0.6, z1, 0.0).unwrap();
    let feet = w.agent_z_m();
    assert!((feet - z1).abs() < 1e-5);
    let rig = CameraRig::preset("groundingvln").unwrap();
    let renderer = Renderer::new(&house);
    let mut obs = Observation::for_rig(&rig);
    rig.render(
        &renderer,
        &w.agent_world_from_base(),
        &mut obs,
        &mut RenderScratch::default(),
    )
    .unwrap();
    // the gold point: the upper floor 1.7 m ahead
    let g = Vec3::new(mid[0] + 1.7, -0.6, z1);
    let proj = rig.project_world_point(&w.agent_world_from_base(), g).unwrap().unwrap();
    let point = [proj.normalized.x(), proj.normalized.y()];
    let route = [[mid[0], -0.6, z1], [mid[0] + 2.5, -0.6, z1]];
    let gold = Decision {
        subtask: "walk along the landing".into(),
        action: Action::Move {
            target: Target {
                label: "floor".into(),
                point,
            },
        },
        think: String::new(),
        groundings: vec![],
    };
    let planar = Anchor::from_live(w.agent_pose(), obs, rig, &route, &gold, None, None).unwrap();
    let anchor = planar.clone().with_feet_z(feet);
    assert_eq!(anchor.agent_m().z, feet);
    let e = anchor.endpoint(point).unwrap().unwrap();
    assert!((e - g).length() < 0.03, "gold endpoint {e:?} want {g:?}");
    let cfg = GearConfig::default();
    let support = SupportParams::default();
    let frame = anchor.frame(&cfg, &support).unwrap();
    let here = frame.support.height_at(Vec3::new(mid[0] + 1.6, -0.6, feet));
    assert!(here.is_some_and(|z| (z - z1).abs() < 0.01), "support ahead {here:?}");
    let geo = anchor.point_geometry(&frame, point).unwrap().unwrap();
    assert!(geo.v_nav && geo.dh_m.abs() < 0.01, "{geo:?}");
    // the planar anchor sees the same pixel a storey lower and finds no support under it
    let e0 = planar.endpoint(point).unwrap().unwrap();
    assert!((e0.z - (g.z - feet)).abs() < 0.03, "{e0:?}");
    let frame0 = planar.frame(&cfg, &support).unwrap();
    let geo0 = planar.point_geometry(&frame0, point).unwrap().unwrap();
    // on a flat floor the reconstruction is the same up to the shift (it is relative to the feet)
    assert_eq!((geo0.v_nav, frame0.support.len()), (geo.v_nav, frame.support.len()));
    assert!((geo0.dh_m - geo.dh_m).abs() < 1e-3, "{geo0:?} vs {geo:?}");
}

/// The support surface seen from `along_treads` tread lengths along the flight (feet on its support
/// there), facing up: V_nav and Δh of the centres of treads `ks` with the planar and the staircase
/// parameters.
fn tread_geometry(along_treads: f32, ks: &[u32]) -> Vec<(u32, PointGeometry, PointGeometry)> {
    let house = straight_house();
    let f = house.stairs[0].flights[0];
    let along = along_treads * f.tread_m;
    let mut w = World::new(&house, AgentConfig::r2r_ce()).unwrap();
    let yaw = f.direction[1].atan2(f.direction[0]);
    let xy = on_flight(&f, along, 0.0);
    w.set_agent_pose_at_height(xy[0], xy[1], flight_height(&f, along), yaw)
        .unwrap();
    let feet = w.agent_z_m();
    assert!((feet - flight_height(&f, along)).abs() < 1e-5);
    let rig = CameraRig::preset("groundingvln").unwrap();
    let stairs = SupportParams::stairs_for_rig(&rig).unwrap();
    assert!((1.3..1.7).contains(&stairs.blind_radius_m), "{stairs:?}");
    let renderer = Renderer::new(&house);
    let mut obs = Observation::for_rig(&rig);
    rig.render(
        &renderer,
        &w.agent_world_from_base(),
        &mut obs,
        &mut RenderScratch::default(),
    )
    .unwrap();
    let top = on_flight(&f, f.run_m() + 0.5, 0.0);
    let route = [[xy[0], xy[1], feet], [top[0], top[1], house.storeys[1].floor_z_m]];
    let mut out = Vec::new();
    for &k in ks {
        let g = on_flight(&f, (k as f32 - 0.5) * f.tread_m, 0.0);
        let want_z = f.foot_m[2] + k as f32 * f.rise_m;
        let wfb = w.agent_world_from_base();
        let proj = rig
            .project_world_point(&wfb, Vec3::new(g[0], g[1], want_z))
            .unwrap()
            .unwrap();
        let point = [proj.normalized.x(), proj.normalized.y()];
        let gold = Decision {
            subtask: "climb the stairs".into(),
            action: Action::Move {
                target: Target {
                    label: "stairs".into(),
                    point,
                },
            },
            think: String::new(),
            groundings: vec![],
        };
        let anchor = Anchor::from_live(w.agent_pose(), obs.clone(), rig.clone(), &route, &gold, None, None)
            .unwrap()
            .with_feet_z(feet);
        let e = anchor.endpoint(point).unwrap().unwrap();
        assert!((e.z - want_z).abs() < 0.01, "tread {k}: endpoint {e:?} want z {want_z}");
        let cfg = GearConfig::default();
        let geo = |sp: &SupportParams| {
            let frame = anchor.frame(&cfg, sp).unwrap();
            anchor.point_geometry(&frame, point).unwrap().unwrap()
        };
        out.push((k, geo(&SupportParams::default()), geo(&stairs)));
    }
    // the side wall 0.3 m above the first of those treads stays off the staircase surface
    let k0 = ks[0] as f32;
    let q = on_flight(&f, (k0 - 0.5) * f.tread_m, 0.5 * f.width_m - 0.05);
    let wall = Vec3::new(q[0], q[1], f.foot_m[2] + k0 * f.rise_m + 0.3);
    let wfb = w.agent_world_from_base();
    {
        let proj = rig
            .project_world_point(&wfb, wall)
            .unwrap()
            .expect("the wall is in view");
        let point = [proj.normalized.x(), proj.normalized.y()];
        let gold = Decision {
            subtask: "climb the stairs".into(),
            action: Action::Move {
                target: Target {
                    label: "wall".into(),
                    point,
                },
            },
            think: String::new(),
            groundings: vec![],
        };
        let anchor = Anchor::from_live(w.agent_pose(), obs.clone(), rig.clone(), &route, &gold, None, None)
            .unwrap()
            .with_feet_z(feet);
        let frame = anchor.frame(&GearConfig::default(), &stairs).unwrap();
        let geo = anchor.point_geometry(&frame, point).unwrap().unwrap();
        assert!(!geo.v_nav, "the wall is not support: {geo:?}");
    }
    out
}

#[test]
fn staircase_support_reaches_the_treads_ahead_with_zero_dh() {
    // at the foot (1.5 treads before the first riser) and standing on tread 3: treads ahead in view
    for (along, ks) in [(-1.5f32, [4u32, 5]), (2.5, [7, 8])] {
        for (k, planar, stairs) in tread_geometry(along, &ks) {
            println!(
                "from {along}: tread {k}: planar v_nav {} dh {:.3}; stairs v_nav {} dh {:.3}",
                planar.v_nav, planar.dh_m, stairs.v_nav, stairs.dh_m
            );
            // the planar surface cannot seed (the treads near the feet are never seen) or cross
            // the risers; the staircase surface reaches the tread at its own height
            assert!(!planar.v_nav, "from {along}: tread {k}: {planar:?}");
            assert!(stairs.v_nav, "from {along}: tread {k}: {stairs:?}");
            assert!(stairs.dh_m.abs() < 0.01, "from {along}: tread {k}: {stairs:?}");
        }
    }
}
