//! Tests of the data engine's geometric core on generated houses, against independent truths: a
//! fresh physics run of the logged actions, the renderer's depth and instance buffers, analytic
//! projection round trips.

use std::sync::OnceLock;

use gvln_sim::render::Renderer;
use gvln_sim::robot::PrimitiveAction;
use gvln_sim::sensor::CameraRig;
use gvln_sim::world::World;

use super::*;
use crate::episode::{EpisodeSet, InstructionStyle};
use crate::task::{EpisodeGenConfig, EpisodeGenerator, HouseContext, Split};

/// A few short episodes (generated once per test binary).
pub(crate) fn episodes() -> &'static EpisodeSet {
    static SET: OnceLock<EpisodeSet> = OnceLock::new();
    SET.get_or_init(|| {
        let gen = EpisodeGenerator::new(EpisodeGenConfig {
            episodes_per_house: 2,
            max_geodesic_m: 12.0,
            ..Default::default()
        })
        .unwrap();
        gen.generate(Split::ValUnseen, 4, InstructionStyle::R2r, 11).unwrap()
    })
}

fn house_of(ep: &crate::episode::Episode) -> HouseContext {
    let cfg = DataEngineConfig::default();
    HouseContext::build(&cfg.episodes.house, &cfg.agent, ep.house_seed.unwrap()).unwrap()
}

/// The replay never teleports: consecutive poses differ by at most one primitive step (0.25 m or
/// 15°, never both), and re-running the logged actions on a FRESH world from the start pose with the
/// plain physics reproduces every pose exactly.
#[test]
fn replay_never_teleports_and_matches_an_independent_physics_run() {
    let cfg = DataEngineConfig::default();
    let rig = CameraRig::preset(&cfg.rig).unwrap();
    let mut completed = 0;
    for ep in episodes().episodes.iter().take(2) {
        let mut house = house_of(ep);
        let renderer = Renderer::new(&house.scene);
        let route = RouteResampler::from_config(&cfg)
            .resample(&ep.reference_path_m)
            .unwrap();
        let r = Replay::run(&cfg, &mut house, &renderer, &rig, ep, &route, 5).unwrap();
        assert_eq!(r.poses.len(), r.actions.len() + 1);
        assert!(
            r.actions.len() > 10,
            "episode {} replayed only {} steps",
            ep.episode_id,
            r.actions.len()
        );
        for (i, w) in r.poses.windows(2).enumerate() {
            let d = (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m);
            let t = gvln_sim::frames::wrap_angle(w[1].yaw_rad - w[0].yaw_rad).abs();
            assert!(d <= cfg.agent.forward_step_m + 1e-4, "step {i}: jumped {d} m");
            assert!(t <= cfg.agent.turn_angle_rad + 1e-4, "step {i}: turned {t} rad");
            assert!(d < 1e-6 || t < 1e-6, "step {i}: moved and turned");
        }
        let mut world = World::new(&house.scene, cfg.agent.clone()).unwrap();
        let s = ep.start_position_m;
        world.set_agent_pose(s[0], s[1], ep.start_heading_rad).unwrap();
        for (i, &a) in r.actions.iter().enumerate() {
            if a != PrimitiveAction::Stop {
                world.step_primitive(a);
            }
            assert_eq!(world.agent_pose(), r.poses[i + 1], "step {i} ({a:?}) differs");
        }
        completed += r.completed as usize;
        let g = ep.goal_position_m;
        let last = r.poses.last().unwrap();
        eprintln!(
            "episode {}: {} steps, {} commands, completed {}, final distance {:.2} m",
            ep.episode_id,
            r.actions.len(),
            r.commands.len(),
            r.completed,
            (last.x_m - g[0]).hypot(last.y_m - g[1])
        );
    }
    assert!(completed >= 1, "no replay reached the goal");
}
