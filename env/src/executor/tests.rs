//! Executor tests against analytic geometry: open-floor arrival, a detour round a box that never
//! overlaps it, exact turns, missing depth, and bounded odometry noise.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use gvln_scenes::{category, Material, Object, Part, Pattern, Rect, Scene, Shape};
use gvln_sim::math::Vec3;
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::{AgentConfig, PlanarPose};
use gvln_sim::sensor::{CameraRig, DepthNoise, Observation};

use super::*;
use crate::task::HouseContext;

fn object(id: u16, cat: &str, collides: bool, center: [f32; 3], half: [f32; 3]) -> Object {
    Object {
        id,
        category: cat.into(),
        room: None,
        position_m: center,
        yaw_rad: 0.0,
        collides,
        parts: vec![Part {
            shape: Shape::Box { half_extents_m: half },
            center_m: center,
            yaw_rad: 0.0,
            material: Material::new([150, 120, 90], Pattern::Plain),
        }],
    }
}

/// An open 16 m floor plus the given standing boxes `(cx, cy, hx, hy, height)`.
fn scene(boxes: &[[f32; 5]]) -> Scene {
    let mut s = Scene::empty("exec", Rect::new([-8.0, -8.0], [8.0, 8.0]), 2.6);
    s.objects
        .push(object(1, category::FLOOR, false, [0.0, 0.0, -0.025], [8.0, 8.0, 0.025]));
    for (k, b) in boxes.iter().enumerate() {
        s.objects.push(object(
            k as u16 + 2,
            "cabinet",
            true,
            [b[0], b[1], 0.5 * b[4]],
            [b[2], b[3], 0.5 * b[4]],
        ));
    }
    s
}

struct Rig {
    ctx: HouseContext,
    renderer: Renderer,
    rig: CameraRig,
    obs: Observation,
    scratch: RenderScratch,
}

fn rig(scene: Scene, agent: &AgentConfig, start: PlanarPose) -> Rig {
    let mut ctx = HouseContext::from_scene(scene, agent, 0).unwrap();
    ctx.world.set_agent_pose(start.x_m, start.y_m, start.yaw_rad).unwrap();
    let renderer = Renderer::new(&ctx.scene);
    let rig = CameraRig::preset("groundingvln").unwrap();
    let obs = Observation::for_rig(&rig);
    Rig {
        ctx,
        renderer,
        rig,
        obs,
        scratch: RenderScratch::default(),
    }
}

fn env<'a>(r: &'a mut Rig, noise: DepthNoise) -> SimEnv<'a> {
    SimEnv::new(
        &mut r.ctx.world,
        &r.renderer,
        &r.rig,
        &mut r.obs,
        &mut r.scratch,
        noise,
        Pcg64Mcg::seed_from_u64(5),
        500,
        0.0,
    )
    .unwrap()
}

/// The MOVE command for the floor point `p` seen from the agent's true pose.
fn move_to(env: &SimEnv, p: [f32; 2]) -> ExecutorCommand {
    let proj = env
        .rig
        .project_world_point(&env.true_pose().world_from_base(), Vec3::new(p[0], p[1], 0.0))
        .unwrap()
        .expect("the goal is in view");
    ExecutorCommand::Move { point: proj.normalized }
}

#[test]
fn move_two_metres_ahead_on_an_empty_floor_arrives() {
    let agent = AgentConfig::r2r_ce();
    for noise in [DepthNoise::None, DepthNoise::d435()] {
        let start = PlanarPose::new(0.0, 0.0, 0.3);
        let mut r = rig(scene(&[]), &agent, start);
        let mut env = env(&mut r, noise);
        let goal = [2.0 * 0.3f32.cos(), 2.0 * 0.3f32.sin()];
        let mut ex = Executor::new(ExecutorConfig::default(), &agent, env.rig, start, 1).unwrap();
        let m = ex.execute(move_to(&env, goal), &mut env).unwrap();
        let p = env.true_pose();
        let err = (p.x_m - goal[0]).hypot(p.y_m - goal[1]);
        assert_eq!(m.reason, StopReason::Arrived, "{noise:?} {m:?}");
        assert!(err <= 0.25 + 0.02, "{noise:?}: ended {err} m from the goal");
        assert_eq!(m.collisions, 0);
        // 2 m at 0.25 m per step: at least 7 forward steps, and not many more
        assert!((7..=14).contains(&m.steps), "{m:?}");
        assert!((m.distance_m - 2.0).abs() < 0.35, "{m:?}");
        assert_eq!(env.positions_m.len(), m.steps as usize + 1);
    }
}

#[test]
fn move_behind_a_box_detours_without_overlapping_it() {
    let agent = AgentConfig::r2r_ce();
    // a 0.5 m high box x in [1.2, 1.6], y in [-0.5, 0.5]; the floor behind it at (3, 0) is visible
    // over its top (the ray to it passes x = 1.6 at z = 0.58 m)
    let b = [1.4f32, 0.0, 0.2, 0.5, 0.5];
    let start = PlanarPose::new(0.0, 0.0, 0.0);
    let mut r = rig(scene(&[b]), &agent, start);
    let mut env = env(&mut r, DepthNoise::None);
    let mut ex = Executor::new(ExecutorConfig::default(), &agent, env.rig, start, 1).unwrap();
    let cmd = move_to(&env, [3.0, 0.0]);
    let mut total = 0;
    let mut reason = StopReason::Budget;
    // the box hides part of the floor; a second MOVE from wherever the first ended is allowed
    for _ in 0..2 {
        let m = ex.execute(cmd, &mut env).unwrap();
        total += m.steps;
        reason = m.reason;
        if reason == StopReason::Arrived {
            break;
        }
    }
    assert_eq!(reason, StopReason::Arrived);
    let p = env.true_pose();
    assert!((p.x_m - 3.0).hypot(p.y_m) <= 0.27, "{p:?}");
    let footprint = |x: f32, y: f32| {
        let dx = ((x - b[0]).abs() - b[2]).max(0.0);
        let dy = ((y - b[1]).abs() - b[3]).max(0.0);
        dx.hypot(dy)
    };
    let mut max_lateral = 0.0f32;
    for q in &env.positions_m {
        assert!(footprint(q[0], q[1]) >= agent.radius_m - 1e-3, "{q:?} overlaps the box");
        max_lateral = max_lateral.max(q[1].abs());
    }
    assert!(
        max_lateral >= b[3] + agent.radius_m - 0.01,
        "no detour: max |y| {max_lateral}"
    );
    assert_eq!(env.collisions, 0, "the map saw the box; no contact needed");
    assert!(total < 60);
}

#[test]
fn turns_are_exact_quarter_and_half_turns() {
    for (agent, per_quarter) in [(AgentConfig::r2r_ce(), 6), (AgentConfig::rxr_ce(), 3)] {
        let start = PlanarPose::new(0.5, -0.5, 0.2);
        let mut r = rig(scene(&[]), &agent, start);
        let mut env = env(&mut r, DepthNoise::None);
        let mut ex = Executor::new(ExecutorConfig::default(), &agent, env.rig, start, 1).unwrap();
        let ang = |a: f32| gvln_sim::frames::wrap_angle(a);
        let m = ex.execute(ExecutorCommand::TurnLeft, &mut env).unwrap();
        assert_eq!(m.steps, per_quarter);
        assert!((ang(env.true_pose().yaw_rad - 0.2 - std::f32::consts::FRAC_PI_2)).abs() < 1e-5);
        assert!((m.heading_change_rad - std::f32::consts::FRAC_PI_2).abs() < 1e-5 && m.distance_m == 0.0);
        let m = ex.execute(ExecutorCommand::TurnRight, &mut env).unwrap();
        assert!((m.heading_change_rad + std::f32::consts::FRAC_PI_2).abs() < 1e-5);
        assert!(ang(env.true_pose().yaw_rad - 0.2).abs() < 1e-5);
        let m = ex.execute(ExecutorCommand::TurnAround, &mut env).unwrap();
        assert_eq!(m.steps, 2 * per_quarter);
        assert!(
            (m.heading_change_rad - std::f32::consts::PI).abs() < 1e-5,
            "not wrapped: {m:?}"
        );
        assert!(ang(env.true_pose().yaw_rad - 0.2 - std::f32::consts::PI).abs() < 1e-5);
        let p = env.true_pose();
        assert_eq!((p.x_m, p.y_m), (0.5, -0.5), "turns are in place");
        let m = ex.execute(ExecutorCommand::Stop, &mut env).unwrap();
        assert!(m.reason == StopReason::Stopped && env.stop_called && env.steps_left() == 0);
    }
}

#[test]
fn missing_depth_is_handled() {
    let agent = AgentConfig::r2r_ce();
    let start = PlanarPose::new(0.0, 0.0, 0.0);
    let mut r = rig(scene(&[]), &agent, start);
    let mut env = env(&mut r, DepthNoise::None);
    let mut ex = Executor::new(ExecutorConfig::default(), &agent, env.rig, start, 1).unwrap();
    // the top row of the front panel sees the empty sky: no depth and a ray that never meets the
    // floor -> NoDepth, nothing moves
    let sky = gvln_sim::sensor::NormalizedPoint::new(500, 0).unwrap();
    let m = ex.execute(ExecutorCommand::Move { point: sky }, &mut env).unwrap();
    assert_eq!((m.reason, m.steps), (StopReason::NoDepth, 0));
    // a 5x5 hole in the depth at a floor pixel: the nearest valid ground pixel is used instead
    let goal = [2.5f32, 0.0];
    let cmd = move_to(&env, goal);
    let ExecutorCommand::Move { point } = cmd else {
        unreachable!()
    };
    let px = env.rig.layout().pixel_from_normalized(point);
    let (c, rr) = env.rig.layout().stitched_from_panel_pixel(px).unwrap();
    for dv in -2i64..=2 {
        for du in -2i64..=2 {
            let i = env.obs.index((c as i64 + du) as u32, (rr as i64 + dv) as u32);
            env.obs.depth_m[i] = 0.0;
        }
    }
    let g = ex.goal_from_pixel(env.obs, point).unwrap().unwrap();
    // one pixel at 2.5 m covers about 1.5 cm of floor across and 5 cm along: 3 px off is < 0.2 m
    assert!((g.x - goal[0]).hypot(g.y - goal[1]) < 0.2, "{g:?}");
    let m = ex.execute(cmd, &mut env).unwrap();
    assert_eq!(m.reason, StopReason::Arrived);
    let p = env.true_pose();
    assert!((p.x_m - goal[0]).hypot(p.y_m - goal[1]) < 0.45);
}

#[test]
fn odometry_noise_changes_the_outcome_but_stays_bounded() {
    let agent = AgentConfig::r2r_ce();
    let goal = [3.5f32, 0.6];
    let run = |pose: PoseSource, seed: u64| {
        let start = PlanarPose::new(0.0, 0.0, 0.0);
        let mut r = rig(scene(&[]), &agent, start);
        let mut env = env(&mut r, DepthNoise::None);
        let cfg = ExecutorConfig {
            pose,
            odometry_noise: gvln_sim::sensor::OdometryNoise {
                drift_fraction: 0.05,
                heading_noise_rad_per_m: 0.02,
                turn_noise_fraction: 0.05,
            },
            ..Default::default()
        };
        let mut ex = Executor::new(cfg, &agent, env.rig, start, seed).unwrap();
        let cmd = move_to(&env, goal);
        let m = ex.execute(ExecutorCommand::TurnLeft, &mut env).unwrap();
        assert_eq!(m.reason, StopReason::Arrived);
        let _ = ex.execute(ExecutorCommand::TurnRight, &mut env).unwrap();
        let m = ex.execute(cmd, &mut env).unwrap();
        let (t, e) = (env.true_pose(), ex.estimated_pose());
        (m, t, e)
    };
    let (m0, t0, e0) = run(PoseSource::Gt, 1);
    assert_eq!(m0.reason, StopReason::Arrived);
    assert_eq!(t0, e0, "ground truth pose is exact");
    let mut differ = 0;
    for seed in 1..6 {
        let (m, t, e) = run(PoseSource::NoisyOdometry, seed);
        assert_eq!(m.reason, StopReason::Arrived, "seed {seed}");
        let est_err = (t.x_m - e.x_m).hypot(t.y_m - e.y_m);
        // 5% drift and 0.02 rad/m over ≈ 4 m plus 180° of turning: well under 0.5 m
        assert!(est_err < 0.5, "seed {seed}: estimate off by {est_err}");
        let goal_err = (t.x_m - goal[0]).hypot(t.y_m - goal[1]);
        assert!(
            goal_err <= 0.25 + est_err + 0.02,
            "seed {seed}: {goal_err} vs est err {est_err}"
        );
        differ += (t != t0) as u32;
    }
    assert!(differ >= 4, "noise must change where the agent ends ({differ}/5)");
}

#[test]
fn protocol_actions_map_to_commands() {
    use crate::protocol::{parse_decision, Action, Target, TurnDirection};
    let d = parse_decision(
        "<think>go to <target>door|[512,700]</target></think>\n{\"subtask\": \"s\", \"action\": \"MOVE\", \"target\": {\"label\": \"door\", \"point\": [512, 700]}}",
    )
    .unwrap();
    let ExecutorCommand::Move { point } = ExecutorCommand::from_action(&d.action).unwrap() else {
        panic!("{d:?}")
    };
    assert_eq!((point.x(), point.y()), (512, 700));
    let turn = |direction| {
        ExecutorCommand::from_action(&Action::Turn {
            direction,
            target: None,
        })
        .unwrap()
    };
    assert_eq!(turn(TurnDirection::Left), ExecutorCommand::TurnLeft);
    assert_eq!(turn(TurnDirection::Right), ExecutorCommand::TurnRight);
    assert_eq!(turn(TurnDirection::Around), ExecutorCommand::TurnAround);
    assert_eq!(
        ExecutorCommand::from_action(&Action::Stop).unwrap(),
        ExecutorCommand::Stop
    );
    let bad = Action::Move {
        target: Target {
            label: "x".into(),
            point: [1001, 0],
        },
    };
    assert!(ExecutorCommand::from_action(&bad)
        .unwrap_err()
        .to_string()
        .contains("1001"));
}
