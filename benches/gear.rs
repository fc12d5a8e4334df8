//! GEAR speed: building one anchor's goal reward map at the default `groundingvln` rig, and scoring a group
//! of G = 8 outputs once the map exists (issue 6 targets: ≤ 10 ms and ≤ 1 ms on one core).
//!
//! Two anchors: real rendered ones (the first front-panel gold-MOVE anchors of the pixel oracle's closed loop
//! on generated val_unseen episodes 0..4 at seed 0, as `gvln gear map` draws them) and the analytic one
//! (floor z = 0 and a wall at x = 4 m, depth by ray intersection). Run: `cargo bench --bench gear`.

use std::time::Instant;

use gvln_env::episode::InstructionStyle;
use gvln_env::executor::{Executor, ExecutorCommand, ExecutorConfig, PoseSource, SimEnv};
use gvln_env::gear::{geodesic_route_m, score_output, Anchor, GearConfig, SupportParams, SupportSurface};
use gvln_env::policy::{PixelOracle, PixelOracleConfig};
use gvln_env::protocol::{Action, Decision, MotionTolerances, Target, TurnDirection};
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, HouseContext, Split};
use gvln_sim::math::{Pose, Rot3, Vec3};
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::sensor::{CameraRig, DepthNoise, Observation, GROUNDINGVLN_PITCH_DOWN_RAD};
use rand::SeedableRng;

/// The first front-panel gold-MOVE anchor of the oracle's closed loop on each of the first `n` val_unseen
/// episodes (seed 0) that has one within 30 decisions.
fn live_anchors(n: usize) -> Vec<Anchor> {
    let gen_cfg = EpisodeGenConfig::default();
    let set = EpisodeGenerator::new(gen_cfg.clone())
        .unwrap()
        .generate(Split::ValUnseen, n, InstructionStyle::R2r, 0)
        .unwrap();
    let rig = CameraRig::preset("groundingvln").unwrap();
    let mut out = Vec::new();
    for ep in &set.episodes {
        let mut ctx = HouseContext::build(&gen_cfg.house, &gen_cfg.agent, ep.house_seed.unwrap()).unwrap();
        let renderer = Renderer::new(&ctx.scene);
        let (mut obs, mut scratch) = (Observation::for_rig(&rig), RenderScratch::default());
        let mut oracle = PixelOracle::new(ep, PixelOracleConfig::default()).unwrap();
        let route = geodesic_route_m(&ctx.grid, &ep.reference_path_m);
        let s = ep.start_position_m;
        ctx.world.set_agent_pose(s[0], s[1], ep.start_heading_rad).unwrap();
        let start = ctx.world.agent_pose();
        let HouseContext { scene, grid, world, .. } = &mut ctx;
        let mut env = SimEnv::new(
            world,
            &renderer,
            &rig,
            &mut obs,
            &mut scratch,
            DepthNoise::None,
            rand_pcg::Pcg64Mcg::seed_from_u64(0),
            500,
            s[2],
        )
        .unwrap();
        let exec_cfg = ExecutorConfig {
            pose: PoseSource::Gt,
            ..Default::default()
        };
        let mut exec = Executor::new(exec_cfg, &gen_cfg.agent, &rig, start, 0).unwrap();
        let mut last = None;
        for _ in 0..30 {
            exec.sync(&env).unwrap();
            let pose = env.true_pose();
            let gold = oracle.gold(pose, env.obs, &rig, scene, grid, last.as_ref()).unwrap();
            if let Action::Move { target } = &gold.action {
                let a = Anchor::from_live(pose, env.obs.clone(), rig.clone(), &route, &gold, None, None).unwrap();
                let [x0, x1] = a.front_x();
                if (x0..=x1).contains(&target.point[0]) {
                    out.push(a);
                    break;
                }
            }
            let cmd = ExecutorCommand::from_action(&gold.action).unwrap();
            if cmd == ExecutorCommand::Stop || env.steps_left() == 0 {
                break;
            }
            let m = exec.execute(cmd, &mut env).unwrap();
            if m.steps == 0 && env.steps_left() > 0 {
                env.idle().unwrap();
            }
            last = Some(m);
        }
    }
    out
}

fn anchor() -> Anchor {
    let rig = CameraRig::groundingvln(GROUNDINGVLN_PITCH_DOWN_RAD).unwrap();
    let pose = Pose::from_parts(Vec3::ZERO, Rot3::IDENTITY);
    let mut obs = Observation::for_rig(&rig);
    let layout = rig.layout().clone();
    for row in 0..layout.height_px() {
        for col in 0..layout.width_px() {
            let ray = rig
                .ray_in_world(&pose, layout.panel_pixel_from_stitched(col, row).unwrap().centre())
                .unwrap();
            let mut d = f32::INFINITY;
            if ray.direction.z < 0.0 {
                d = -ray.origin_m.z / ray.direction.z;
            }
            if ray.direction.x > 0.0 {
                d = d.min((4.0 - ray.origin_m.x) / ray.direction.x);
            }
            let i = obs.index(col, row);
            obs.depth_m[i] = if d.is_finite() && d < 10.0 { d } else { 0.0 };
        }
    }
    Anchor {
        obs,
        rig,
        world_from_base: pose,
        route_xy_m: vec![[-1.0, 0.0], [10.0, 0.0]],
        gold_action: Action::Move {
            target: Target {
                label: "floor".into(),
                point: [500, 800],
            },
        },
        gold_subtask: "walk ahead".into(),
        teacher_labels: vec!["sofa".into()],
        previous_reasoning: Some("I have not moved. I see a hallway.".into()),
        recent_motion: None,
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time_build(name: &str, a: &Anchor) -> gvln_env::gear::GoalMap {
    let cfg = GearConfig::default();
    let sp = SupportParams::default();
    let mut build_ms = Vec::new();
    let mut map = a.goal_map(&cfg, &sp).unwrap();
    for _ in 0..20 {
        let t = Instant::now();
        map = std::hint::black_box(a.goal_map(&cfg, &sp).unwrap());
        build_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let mut frame_ms = Vec::new();
    for _ in 0..20 {
        let t = Instant::now();
        std::hint::black_box(a.frame(&cfg, &sp).unwrap());
        frame_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let endpoints = a.frame(&cfg, &sp).unwrap().endpoints_m;
    let mut surf_ms = Vec::new();
    for _ in 0..20 {
        let t = Instant::now();
        std::hint::black_box(SupportSurface::build(
            endpoints.iter().flatten().copied(),
            a.agent_m(),
            &sp,
        ));
        surf_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "  support surface alone (all points horizontal): median {:.2} ms",
        median(surf_ms)
    );
    println!(
        "gear map build, {name} (groundingvln 960x256, 256x68 cells, {} valid): median {:.2} ms, of which the \
         anchor frame (unprojection + normals + support surface) {:.2} ms",
        map.valid_count(),
        median(build_ms),
        median(frame_ms)
    );
    map
}

fn main() {
    let cfg = GearConfig::default();
    for (i, a) in live_anchors(5).iter().enumerate() {
        time_build(&format!("rendered anchor {i}"), a);
    }
    let a = anchor();
    let map = time_build("analytic anchor", &a);

    let texts: Vec<String> = (0..8u16)
        .map(|i| {
            let action = match i % 4 {
                0 | 1 => Action::Move {
                    target: Target {
                        label: "floor".into(),
                        point: [450 + 10 * i, 700 + 20 * i],
                    },
                },
                2 => Action::Turn {
                    direction: TurnDirection::Left,
                    target: None,
                },
                _ => Action::Stop,
            };
            let mut think = format!("I have not moved. I see the <obj>sofa|[{},500]</obj> ahead.", 400 + i);
            if let Some(t) = action.target() {
                think.push_str(&format!(" I will go to the {}.", t.tag()));
            }
            Decision::new("walk ahead", action, think).unwrap().to_text()
        })
        .collect();
    let ra = a.reward_anchor();
    let masks = |l: &str, p: [u16; 2]| l == "sofa" && p[1] == 500;
    let tol = MotionTolerances::default();
    let mut score_us = Vec::new();
    let mut total = 0.0;
    for _ in 0..200 {
        let t = Instant::now();
        for text in &texts {
            total += score_output(text, &ra, &map, &masks, &tol, &cfg).total;
        }
        score_us.push(t.elapsed().as_secs_f64() * 1e6);
    }
    std::hint::black_box(total);
    println!(
        "gear scoring G = 8 outputs (parse + reward): median {:.1} µs",
        median(score_us)
    );
}
