//! GEAR speed: building one anchor's goal reward map at the default `groundingvln` rig, and scoring a group
//! of G = 8 outputs once the map exists (issue 6 targets: ≤ 10 ms and ≤ 1 ms on one core).
//!
//! The anchor is analytic (floor z = 0 and a wall at x = 4 m, depth by ray intersection), so the map has
//! valid, walkable-off-route and obstacle regions. Run: `cargo bench --bench gear`.

use std::time::Instant;

use gvln_env::gear::{score_output, Anchor, GearConfig, SupportParams};
use gvln_env::protocol::{Action, Decision, MotionTolerances, Target, TurnDirection};
use gvln_sim::math::{Pose, Rot3, Vec3};
use gvln_sim::sensor::{CameraRig, Observation, GROUNDINGVLN_PITCH_DOWN_RAD};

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

fn main() {
    let a = anchor();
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
    println!(
        "  of which the anchor frame (unprojection + support surface): median {:.2} ms",
        median(frame_ms)
    );
    let valid = (0..68)
        .flat_map(|r| (0..256).map(move |c| (r, c)))
        .filter(|&(r, c)| map.cell(r, c).unwrap().valid)
        .count();
    println!(
        "gear map build (groundingvln 960x256, 256x68 cells, {valid} valid): median {:.2} ms",
        median(build_ms)
    );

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
