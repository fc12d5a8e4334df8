//! Executor tests in multi-storey worlds against analytic stair geometry: the cameras ride on the
//! feet, the elevation map marks treads as support at their analytic heights and the flight's
//! side walls as obstacles, a pixel goal up a flight is reached on its tread, and goals beyond a
//! railing or an unguarded drop are never reached by stepping off an edge.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use gvln_scenes::{
    category, Flight, HouseGenerator, HouseSpec, Material, Object, Part, Pattern, Rect, Scene, Shape, Storey,
};
use gvln_sim::math::Vec3;
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::AgentConfig;
use gvln_sim::sensor::{CameraRig, DepthNoise, Observation};

use super::*;
use crate::task::HouseContext;

/// The first two-storey house (seeds from 0) with a straight staircase.
pub(crate) fn straight_house() -> Scene {
    let gen = HouseGenerator::new(HouseSpec {
        storeys: 2,
        ..HouseSpec::default()
    })
    .unwrap();
    (0..64)
        .map(|s| gen.generate(s).unwrap())
        .find(|h| h.stairs[0].flights.len() == 1)
        .expect("a straight staircase among 64 seeds")
}

/// The analytic support height at distance `along` from the foot edge of `f` (docs of `Flight`).
pub(crate) fn flight_height(f: &Flight, along: f32) -> f32 {
    let run = (f.risers - 1) as f32 * f.tread_m;
    if along < 0.0 {
        f.foot_m[2]
    } else if along < run {
        f.foot_m[2] + ((along / f.tread_m).floor() + 1.0) * f.rise_m
    } else {
        f.foot_m[2] + f.risers as f32 * f.rise_m
    }
}

/// World xy at `along` the flight's centre line and `lateral` to its left.
pub(crate) fn on_flight(f: &Flight, along: f32, lateral: f32) -> [f32; 2] {
    let u = f.direction;
    [
        f.foot_m[0] + along * u[0] - lateral * u[1],
        f.foot_m[1] + along * u[1] + lateral * u[0],
    ]
}

struct Bench {
    ctx: HouseContext,
    renderer: Renderer,
    rig: CameraRig,
    obs: Observation,
    scratch: RenderScratch,
}

/// `scene` with the agent at `(x, y)`, feet on the support at most the climb above `z_m`.
fn bench(scene: Scene, agent: &AgentConfig, x: f32, y: f32, z_m: f32, yaw: f32) -> Bench {
    let mut ctx = HouseContext::from_scene(scene, agent, 0).unwrap();
    ctx.world.set_agent_pose_at_height(x, y, z_m, yaw).unwrap();
    let renderer = Renderer::new(&ctx.scene);
    let rig = CameraRig::preset("groundingvln").unwrap();
    let obs = Observation::for_rig(&rig);
    Bench {
        ctx,
        renderer,
        rig,
        obs,
        scratch: RenderScratch::default(),
    }
}

fn env<'a>(b: &'a mut Bench) -> SimEnv<'a> {
    env_with(b, DepthNoise::None, 5)
}

/// [`env`] with depth noise `noise` drawn from `seed`.
fn env_with<'a>(b: &'a mut Bench, noise: DepthNoise, seed: u64) -> SimEnv<'a> {
    SimEnv::new(
        &mut b.ctx.world,
        &b.renderer,
        &b.rig,
        &mut b.obs,
        &mut b.scratch,
        noise,
        Pcg64Mcg::seed_from_u64(seed),
        500,
        0.0,
    )
    .unwrap()
}

/// The climb to tread `TREAD` of [`straight_house`]'s flight: the flight, the heading up it, an
/// executor config with a 0.1 m arrival radius, the goal's distance along the flight (the
/// tread's centre) and its feet height.
const TREAD: u32 = 4;
fn tread_climb() -> (Scene, Flight, f32, ExecutorConfig, f32, f32) {
    let house = straight_house();
    let f = house.stairs[0].flights[0];
    let yaw = f.direction[1].atan2(f.direction[0]);
    let cfg = ExecutorConfig {
        arrival_radius_m: 0.1,
        ..Default::default()
    };
    let goal_along = (TREAD as f32 - 0.5) * f.tread_m;
    let want_z = f.foot_m[2] + TREAD as f32 * f.rise_m;
    (house, f, yaw, cfg, goal_along, want_z)
}

/// The MOVE command for world point `p` as the agent's cameras (at its feet height) see it.
fn move_to(env: &SimEnv, p: Vec3) -> ExecutorCommand {
    let proj = env
        .rig
        .project_world_point(&env.world.agent_world_from_base(), p)
        .unwrap()
        .expect("the goal is in view");
    ExecutorCommand::Move { point: proj.normalized }
}

fn executor(env: &SimEnv, agent: &AgentConfig, cfg: ExecutorConfig) -> Executor {
    Executor::new(cfg, agent, env.rig, env.true_pose(), 1).unwrap()
}

/// Every step's feet height changes by at most the climb (no fall) and equals `want(x, y)` when given.
fn assert_no_fall(env: &SimEnv, agent: &AgentConfig) {
    for w in env.positions_m.windows(2) {
        let dz = (w[1][2] - w[0][2]).abs();
        assert!(
            dz <= agent.max_climb_m + 1e-4,
            "a fall or jump: {:?} -> {:?}",
            w[0],
            w[1]
        );
    }
}

#[test]
fn sim_env_renders_from_the_feet_height() {
    let house = straight_house();
    let f = house.stairs[0].flights[0];
    let agent = AgentConfig::r2r_ce();
    // on tread 5, facing up the flight
    let along = 4.5 * f.tread_m;
    let xy = on_flight(&f, along, 0.0);
    let yaw = f.direction[1].atan2(f.direction[0]);
    let mut b = bench(house.clone(), &agent, xy[0], xy[1], flight_height(&f, along), yaw);
    let z = b.ctx.world.agent_z_m();
    assert!((z - (f.foot_m[2] + 5.0 * f.rise_m)).abs() < 1e-5, "feet z {z}");
    let centre = gvln_sim::sensor::NormalizedPoint::new(500, 500).unwrap();
    let mount_z = b
        .rig
        .ray_in_base(b.rig.layout().pixel_from_normalized(centre).centre())
        .unwrap()
        .origin_m
        .z;
    let env = env(&mut b);
    assert_eq!(env.positions_m[0][2], z, "positions carry the feet height");
    // the front camera's centre ray starts at feet z + the mount height
    let ray = env
        .rig
        .world_ray_from_normalized(&env.world.agent_world_from_base(), centre)
        .unwrap();
    assert!(
        (ray.origin_m.z - (z + mount_z)).abs() < 1e-5,
        "{} vs {z} + {mount_z}",
        ray.origin_m.z
    );
    // and the render was made there: a pixel low in the front panel, unprojected from the feet
    // pose, lies on the flight's analytic surface (a z = 0 camera would see the treads 0.97 m
    // lower and higher up the flight)
    let mut ex = executor(&env, &agent, ExecutorConfig::default());
    ex.sync(&env).unwrap();
    assert_eq!(ex.estimated_z_m(), z);
    let p = ex
        .goal_from_pixel(env.obs, gvln_sim::sensor::NormalizedPoint::new(500, 950).unwrap())
        .unwrap()
        .expect("depth below the centre");
    let a = (p.x - f.foot_m[0]) * f.direction[0] + (p.y - f.foot_m[1]) * f.direction[1];
    let want = flight_height(&f, a);
    assert!(
        (p.z - want).abs() < 0.01 || (p.z - flight_height(&f, a - 0.01)).abs() < 0.01,
        "point {p:?} along {a}: z {} want {want}",
        p.z
    );
}

#[test]
fn local_map_on_the_stairs_marks_treads_free_and_side_walls_occupied() {
    let house = straight_house();
    let f = house.stairs[0].flights[0];
    let agent = AgentConfig::r2r_ce();
    let yaw = f.direction[1].atan2(f.direction[0]);
    // 0.4 m before the foot, on the centre line, facing up
    let xy = on_flight(&f, -0.4, 0.0);
    let mut b = bench(house.clone(), &agent, xy[0], xy[1], 0.0, yaw);
    let env = env(&mut b);
    let mut ex = executor(&env, &agent, ExecutorConfig::default());
    ex.sync(&env).unwrap();
    let map = ex.map();
    assert!(map.has_elevation());
    // treads 3..=5 (higher ones are seen nearly edge-on from 1.25 m: mostly their risers), round their centres and 0.3 m either side of the centre line: every seen cell
    // is free with the tread's analytic height as support, and most are seen
    let (mut seen, mut total) = (0, 0);
    for k in 3..=5u32 {
        let seen_before = seen;
        let want = f.foot_m[2] + k as f32 * f.rise_m;
        for da in [-0.05f32, 0.0, 0.05] {
            let along = (k as f32 - 0.5) * f.tread_m + da;
            for lat in [-0.3f32, 0.0, 0.3] {
                let q = on_flight(&f, along, lat);
                total += 1;
                match map.state_at(q) {
                    CellState::Unknown => continue,
                    s => assert_eq!(s, CellState::Free, "tread {k} along {along} lateral {lat}"),
                }
                let z = map.support_z_at(q).unwrap();
                assert!(
                    (z - want).abs() < 0.01,
                    "tread {k} lateral {lat}: support {z} want {want}"
                );
                seen += 1;
            }
        }
        assert!(seen > seen_before, "tread {k}: no cell seen");
    }
    println!("tread cells seen: {seen} of {total}");
    // the side walls (`width_m` apart between centre lines, 0.1 m thick): their inner faces are
    // obstacle cells along the visible treads
    let half_clear = 0.5 * f.width_m - 0.05;
    for k in 3..=5u32 {
        let along = (k as f32 - 0.5) * f.tread_m;
        for side in [-1.0f32, 1.0] {
            let hit = (0..5).any(|c| {
                let q = on_flight(&f, along, side * (half_clear - 0.02 + 0.02 * c as f32));
                map.state_at(q) == CellState::Obstacle
            });
            assert!(hit, "tread {k}: no wall cell on side {side}");
        }
    }
    // the planner crosses the treads: a path from here to tread 6 stays between the walls
    let goal = on_flight(&f, 5.5 * f.tread_m, 0.0);
    let blocked = map.inflated(agent.radius_m + 0.05);
    let path = map
        .plan(&blocked, xy, goal, 2.0, agent.radius_m + 0.1, 0.0, 0.0)
        .expect("a path up the flight");
    for p in &path {
        let lat = (p[0] - f.foot_m[0]) * -f.direction[1] + (p[1] - f.foot_m[1]) * f.direction[0];
        assert!(
            lat.abs() <= half_clear - agent.radius_m,
            "path point {p:?} lateral {lat}"
        );
    }
}

#[test]
fn executor_climbs_a_straight_flight_to_a_pixel_goal_on_a_tread() {
    let (house, f, yaw, cfg, goal_along, want_z) = tread_climb();
    let agent = AgentConfig::r2r_ce();
    // tread 4's centre, six 0.25 m steps from the start on the level approach
    let k = TREAD;
    let start_along = goal_along - 6.0 * 0.25;
    assert!(start_along < -agent.radius_m, "starts on the approach");
    let s = on_flight(&f, start_along, 0.0);
    let mut b = bench(house.clone(), &agent, s[0], s[1], 0.0, yaw);
    let mut env = env(&mut b);
    let g = on_flight(&f, goal_along, 0.0);
    let cmd = move_to(&env, Vec3::new(g[0], g[1], want_z));
    let mut ex = executor(&env, &agent, cfg.clone());
    let m = ex.execute(cmd, &mut env).unwrap();
    assert_eq!(m.reason, StopReason::Arrived, "{m:?}");
    let goal_m = m.goal_m.unwrap();
    assert!((goal_m[2] - want_z).abs() < 0.01, "goal {goal_m:?} want z {want_z}");
    let p = env.true_pose();
    let z = env.world.agent_z_m();
    assert!((z - want_z).abs() < 0.01, "feet z {z} want tread {k}'s {want_z}");
    let err = (p.x_m - g[0]).hypot(p.y_m - g[1]);
    assert!(err <= cfg.arrival_radius_m + 0.02, "ended {err} m from the goal");
    assert_eq!(m.collisions, 0, "{m:?}");
    // every step's feet height is the analytic tread height under the centre
    for q in &env.positions_m {
        let a = (q[0] - f.foot_m[0]) * f.direction[0] + (q[1] - f.foot_m[1]) * f.direction[1];
        assert!((q[2] - flight_height(&f, a)).abs() < 1e-4, "{q:?} along {a}");
    }
    assert_no_fall(&env, &agent);
    println!(
        "climb to tread {k}: {m:?}, end ({}, {}, {z}), goal {goal_m:?}",
        p.x_m, p.y_m
    );
}

#[test]
fn executor_reaches_the_upper_floor_from_high_on_the_flight() {
    let house = straight_house();
    let f = house.stairs[0].flights[0];
    let agent = AgentConfig::r2r_ce();
    let yaw = f.direction[1].atan2(f.direction[0]);
    let cfg = ExecutorConfig {
        arrival_radius_m: 0.1,
        ..Default::default()
    };
    let run = f.run_m();
    let z1 = house.storeys[1].floor_z_m;
    // 0.45 m past the last riser, on the upper floor; six steps back down the flight
    let goal_along = run + 0.45;
    let start_along = goal_along - 6.0 * 0.25;
    let s = on_flight(&f, start_along, 0.0);
    let mut b = bench(house.clone(), &agent, s[0], s[1], flight_height(&f, start_along), yaw);
    let g = on_flight(&f, goal_along, 0.0);
    {
        // the goal is standable on the upper floor (analytic truth checked by the physics)
        let mut w = gvln_sim::world::World::new(&house, agent.clone()).unwrap();
        w.set_agent_pose_at_height(g[0], g[1], z1, yaw).unwrap();
        assert!((w.agent_z_m() - z1).abs() < 1e-5);
    }
    let mut env = env(&mut b);
    let cmd = move_to(&env, Vec3::new(g[0], g[1], z1));
    let mut ex = executor(&env, &agent, cfg.clone());
    let m = ex.execute(cmd, &mut env).unwrap();
    assert_eq!(m.reason, StopReason::Arrived, "{m:?}");
    let p = env.true_pose();
    let z = env.world.agent_z_m();
    assert!((z - z1).abs() < 0.01, "feet z {z} want the upper floor {z1}");
    assert!((p.x_m - g[0]).hypot(p.y_m - g[1]) <= cfg.arrival_radius_m + 0.02);
    assert_eq!(m.collisions, 0, "{m:?}");
    assert_no_fall(&env, &agent);
}

#[test]
fn goal_beyond_the_stairwell_railing_is_not_reached_over_the_edge() {
    let house = straight_house();
    let f = house.stairs[0].flights[0];
    let agent = AgentConfig::r2r_ce();
    let z1 = house.storeys[1].floor_z_m;
    // on the upper corridor above the middle of the flight, facing the stairwell railing
    let mid = on_flight(&f, 0.5 * f.run_m(), 0.0);
    let mut b = bench(house.clone(), &agent, mid[0], -0.6, z1, -std::f32::consts::FRAC_PI_2);
    let mut env = env(&mut b);
    // the far (south) wall of the stairwell, 1.4 m above the upper floor, across the drop
    let far = Vec3::new(mid[0], f.foot_m[1] - 0.5 * f.width_m - 0.05, z1 + 1.4);
    let cmd = move_to(&env, far);
    let mut ex = executor(&env, &agent, ExecutorConfig::default());
    let m = ex.execute(cmd, &mut env).unwrap();
    assert_no_fall(&env, &agent);
    // over the stairwell footprint the feet are always on the flight's analytic surface (reached by
    // walking round and down the stairs, never by stepping over the railing); elsewhere on the
    // upper floor
    let rail_y = f.foot_m[1] + 0.5 * f.width_m + 0.05;
    for q in &env.positions_m {
        let a = (q[0] - f.foot_m[0]) * f.direction[0] + (q[1] - f.foot_m[1]) * f.direction[1];
        if q[1] < rail_y && a < f.run_m() {
            assert!(
                (q[2] - flight_height(&f, a)).abs() < 1e-4,
                "{q:?} over the flight at along {a}"
            );
        } else {
            assert!((q[2] - z1).abs() < 1e-4, "{q:?} left the upper floor");
        }
    }
    println!("railing: {m:?}");
}

fn slab(id: u16, cat: &str, min: [f32; 2], max: [f32; 2], z0: f32, z1: f32) -> Object {
    let r = Rect::new(min, max);
    Object {
        id,
        category: cat.into(),
        room: None,
        position_m: [r.center_m()[0], r.center_m()[1], z0],
        yaw_rad: 0.0,
        collides: false,
        parts: vec![Part {
            shape: Shape::Box {
                half_extents_m: [0.5 * r.width_m(), 0.5 * r.depth_m(), 0.5 * (z1 - z0)],
            },
            center_m: [r.center_m()[0], r.center_m()[1], 0.5 * (z0 + z1)],
            yaw_rad: 0.0,
            material: Material::new([128, 128, 128], Pattern::Plain),
        }],
    }
}

/// A floor, two 0.2 m steps (0.3 m treads from x = 0) and a 0.6 m high platform x in [0.6, 2.6],
/// y in [-1, 1] with unguarded edges (sim/tests/storeys.rs's platform).
fn platform_scene() -> Scene {
    let mut s = Scene::empty("platform", Rect::new([-5.0, -5.0], [5.0, 5.0]), 2.6);
    s.objects
        .push(slab(1, category::FLOOR, [-5.0, -5.0], [5.0, 5.0], -0.05, 0.0));
    s.objects
        .push(slab(2, category::STAIRS, [0.0, -0.5], [0.3, 0.5], 0.0, 0.2));
    s.objects
        .push(slab(3, category::STAIRS, [0.3, -0.5], [0.6, 0.5], 0.0, 0.4));
    s.objects
        .push(slab(4, category::STAIRS, [0.6, -1.0], [2.6, 1.0], 0.0, 0.6));
    s.storeys = vec![Storey { floor_z_m: 0.0 }, Storey { floor_z_m: 0.6 }];
    s.validate().unwrap();
    s
}

#[test]
fn goal_beyond_an_unguarded_drop_is_not_reached_by_walking_off_it() {
    let agent = AgentConfig::r2r_ce();
    let mut b = bench(platform_scene(), &agent, 1.0, 0.0, 0.6, 0.0);
    assert!((b.ctx.world.agent_z_m() - 0.6).abs() < 1e-6);
    let mut env = env(&mut b);
    // the floor 1.2 m beyond the far edge x = 2.6 (the edge hides the floor up to x ≈ 3.37)
    let cmd = move_to(&env, Vec3::new(3.8, 0.0, 0.0));
    let mut ex = executor(&env, &agent, ExecutorConfig::default());
    let m = ex.execute(cmd, &mut env).unwrap();
    let goal = m.goal_m.unwrap();
    assert!((goal[0] - 3.8).abs() < 0.05 && goal[2].abs() < 0.01, "{goal:?}");
    assert_no_fall(&env, &agent);
    // the floor beyond the far edge is never stepped onto from the platform, and the MOVE does not
    // end as arrived standing on the platform over it (the goal's level is checked)
    let z = env.world.agent_z_m();
    for q in &env.positions_m {
        assert!(
            q[0] <= 2.6 + 1e-3 || q[2] < 0.5,
            "{q:?} beyond the edge on the platform"
        );
    }
    if m.reason == StopReason::Arrived {
        assert!(z.abs() < 0.01, "arrived at z {z}");
    }
    assert!(m.collisions <= ExecutorConfig::default().max_collisions, "{m:?}");
    println!("drop: {m:?}");
}

#[test]
fn a_riser_higher_than_the_climb_is_not_planned_up() {
    // the platform's 0.6 m east face seen from the ground: a goal on the platform is not planned
    // up the face (the 0.2 m steps on the far side are unseen: the MOVE ends blocked, untouched)
    let agent = AgentConfig::r2r_ce();
    let mut b = bench(platform_scene(), &agent, 4.4, 0.0, 0.0, std::f32::consts::PI);
    let mut env = env(&mut b);
    let cmd = move_to(&env, Vec3::new(2.2, 0.0, 0.6));
    let mut ex = executor(&env, &agent, ExecutorConfig::default());
    ex.sync(&env).unwrap();
    // the face x = 2.6 is an obstacle in the map, the platform top is support at 0.6
    let face = (0..6).any(|c| ex.map().state_at([2.6 + 0.01 * c as f32, 0.0]) == CellState::Obstacle);
    assert!(face, "the 0.6 m face is an obstacle");
    let top = ex.map().support_z_at([2.2, 0.0]).expect("the platform top is seen");
    assert!((top - 0.6).abs() < 0.01, "top {top}");
    let m = ex.execute(cmd, &mut env).unwrap();
    assert_no_fall(&env, &agent);
    for q in &env.positions_m {
        // never on the platform from its east face
        if q[2] > 0.5 {
            assert!(q[0] <= 2.6, "{q:?}");
        }
    }
    assert_eq!((m.reason, m.collisions), (StopReason::Blocked, 0), "{m:?}");
    println!("face: {m:?}");
}

#[test]
fn single_storey_maps_stay_planar() {
    // the elevation mode is for multi-storey worlds only: on one storey the map keeps its planar
    // hit counts (what the unchanged executor tests check bit for bit)
    let agent = AgentConfig::r2r_ce();
    let mut s = Scene::empty("flat", Rect::new([-4.0, -4.0], [4.0, 4.0]), 2.6);
    s.objects
        .push(slab(1, category::FLOOR, [-4.0, -4.0], [4.0, 4.0], -0.05, 0.0));
    let mut b = bench(s, &agent, 0.0, 0.0, 0.0, 0.0);
    let env = env(&mut b);
    assert!(!env.is_multi_storey());
    let mut ex = executor(&env, &agent, ExecutorConfig::default());
    ex.sync(&env).unwrap();
    assert!(!ex.map().has_elevation());
    assert_eq!(ex.estimated_z_m(), 0.0);
    assert_eq!(ex.map().state_at([2.0, 0.0]), CellState::Free);
    assert_eq!(ex.map().support_z_at([2.0, 0.0]), None);
}

#[test]
fn executor_climbs_the_flight_under_depth_noise() {
    let (house, f, yaw, cfg, goal_along, want_z) = tread_climb();
    let agent = AgentConfig::r2r_ce();
    let s = on_flight(&f, goal_along - 1.5, 0.0);
    let g = on_flight(&f, goal_along, 0.0);
    for seed in 0..5u64 {
        let mut b = bench(house.clone(), &agent, s[0], s[1], 0.0, yaw);
        let mut env = env_with(&mut b, DepthNoise::d435(), seed);
        let cmd = move_to(&env, Vec3::new(g[0], g[1], want_z));
        let mut ex = executor(&env, &agent, cfg.clone());
        let m = ex.execute(cmd, &mut env).unwrap();
        let p = env.true_pose();
        let (z, err) = (env.world.agent_z_m(), (p.x_m - g[0]).hypot(p.y_m - g[1]));
        assert_eq!(m.reason, StopReason::Arrived, "seed {seed}: {m:?}");
        assert!((z - want_z).abs() < 0.01, "seed {seed}: feet z {z} want {want_z}");
        assert!(err <= cfg.arrival_radius_m + 0.02, "seed {seed}: {err} m from the goal");
        assert_no_fall(&env, &agent);
    }
}

#[test]
fn executor_climbs_onto_the_landing_of_an_l_staircase() {
    let gen = HouseGenerator::new(HouseSpec {
        storeys: 2,
        ..HouseSpec::default()
    })
    .unwrap();
    let house = (0..64)
        .map(|s| gen.generate(s).unwrap())
        .find(|h| h.stairs[0].flights.len() == 2)
        .expect("an L staircase among 64 seeds");
    let st = &house.stairs[0];
    let (f, landing) = (st.flights[0], st.landings[0]);
    let agent = AgentConfig::r2r_ce();
    let yaw = f.direction[1].atan2(f.direction[0]);
    let cfg = ExecutorConfig {
        arrival_radius_m: 0.1,
        ..Default::default()
    };
    // the landing's centre line, 0.45 m past the first flight's last riser; six steps back
    let goal_along = f.run_m() + 0.45;
    let s = on_flight(&f, goal_along - 1.5, 0.0);
    let g = on_flight(&f, goal_along, 0.0);
    assert!(landing.rect.contains(g), "{g:?} on the landing {:?}", landing.rect);
    let mut b = bench(
        house.clone(),
        &agent,
        s[0],
        s[1],
        flight_height(&f, goal_along - 1.5),
        yaw,
    );
    let mut env = env(&mut b);
    let cmd = move_to(&env, Vec3::new(g[0], g[1], landing.z_m));
    let mut ex = executor(&env, &agent, cfg.clone());
    let m = ex.execute(cmd, &mut env).unwrap();
    assert_eq!(m.reason, StopReason::Arrived, "{m:?}");
    let z = env.world.agent_z_m();
    assert!(
        (z - landing.z_m).abs() < 0.01,
        "feet z {z} want the landing's {}",
        landing.z_m
    );
    let p = env.true_pose();
    assert!((p.x_m - g[0]).hypot(p.y_m - g[1]) <= cfg.arrival_radius_m + 0.02);
    assert_eq!(m.collisions, 0, "{m:?}");
    assert_no_fall(&env, &agent);
}
