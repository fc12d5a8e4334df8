//! Every landmark an instruction names must really be visible from its leg of the route. The
//! episode generator decides visibility with ray casts against the collision world; this test
//! checks its choices with the renderer, an independent path through the geometry (issue 4).

use gvln_env::episode::InstructionStyle;
use gvln_env::route::polyline;
use gvln_env::task::{route_analysis, EpisodeGenConfig, EpisodeGenerator, HouseContext, Split};
use gvln_sim::render::{CameraSpec, RenderScratch, Renderer, RgbdTarget};
use gvln_sim::robot::PlanarPose;
use gvln_sim::sensor::{CameraMount, MountedCamera};

#[test]
fn named_landmarks_appear_in_renders_from_their_leg() {
    let cfg = EpisodeGenConfig {
        episodes_per_house: 3,
        ..Default::default()
    };
    let gen = EpisodeGenerator::new(cfg.clone()).unwrap();
    let set = gen.generate(Split::ValUnseen, 18, InstructionStyle::Rxr, 1).unwrap();
    let spec = CameraSpec::from_hfov(96, 96, 100f32.to_radians(), 0.05, 20.0).unwrap();
    let mount = CameraMount {
        yaw_rad: 0.0,
        pitch_down_rad: 0.0,
        height_m: route_analysis::EYE_HEIGHT_M,
        forward_m: 0.0,
    };
    let cam = MountedCamera::new("probe", mount, spec).unwrap();
    let (mut rgb, mut depth, mut inst) = (vec![0u8; 96 * 96 * 3], vec![0f32; 96 * 96], vec![0u16; 96 * 96]);
    let mut scratch = RenderScratch::default();
    let (mut named, mut seen) = (0, 0);
    for ep in &set.episodes {
        let ctx = HouseContext::build(&cfg.house, &cfg.agent, ep.house_seed.unwrap()).unwrap();
        let renderer = Renderer::new(&ctx.scene);
        let wps: Vec<[f32; 2]> = ep.reference_path_m.iter().map(|p| [p[0], p[1]]).collect();
        let facts = route_analysis::route_facts(&ctx.scene, &ctx.world.physics, &wps, ep.start_heading_rad);
        for leg in &facts.legs {
            let (a, b) = (wps[leg.waypoint_start], wps[leg.waypoint_end]);
            for lm in &leg.landmarks {
                named += 1;
                let obj = ctx.scene.object(lm.instance).unwrap();
                let target = [obj.position_m[0], obj.position_m[1]];
                let visible = polyline::resample(&[a, b], 0.75).iter().any(|s| {
                    let yaw = polyline::heading(*s, target);
                    let base = PlanarPose::new(s[0], s[1], yaw).world_from_base();
                    let mut t = RgbdTarget::new(&mut rgb, &mut depth, &mut inst, 96, 96).unwrap();
                    renderer
                        .render(&spec, &(base * *cam.base_from_camera()), &mut t, &mut scratch)
                        .unwrap();
                    inst.iter().filter(|&&i| i == lm.instance).count() >= 3
                });
                seen += visible as u32;
                if !visible {
                    eprintln!(
                        "episode {}: {} ({}) not rendered from its leg",
                        ep.episode_id, lm.category, lm.instance
                    );
                }
            }
        }
    }
    assert!(named >= 20, "only {named} landmarks named");
    assert!(
        seen as f64 >= 0.95 * named as f64,
        "{seen}/{named} named landmarks visible in renders"
    );
}
