//! Tests of the data engine's geometric core on generated houses, against independent truths: a
//! fresh physics run of the logged actions, the renderer's depth and instance buffers, analytic
//! projection round trips.

use std::sync::OnceLock;

use gvln_sim::render::Renderer;
use gvln_sim::robot::PrimitiveAction;
use gvln_sim::sensor::{CameraRig, Observation};
use gvln_sim::world::World;

use super::*;
use crate::episode::{EpisodeSet, InstructionStyle};
use crate::error::{EnvError, Result};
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

/// Replays of the first `n` test episodes with `cfg`, on `threads` rayon threads.
fn replays(cfg: DataEngineConfig, n: usize, threads: usize) -> Vec<ReplayedEpisode> {
    let engine = DataEngine::new(cfg).unwrap();
    let mut set = episodes().clone();
    set.episodes.truncate(n);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| engine.map_episodes(&set, 3, |r| r.unwrap()).unwrap())
}

fn shared_replays() -> &'static [ReplayedEpisode] {
    static R: OnceLock<Vec<ReplayedEpisode>> = OnceLock::new();
    R.get_or_init(|| replays(DataEngineConfig::default(), 3, 2))
}

/// Every MOVE target pixel, back-projected with the frame's depth, lands on the executed trajectory
/// ahead (within 0.15 m + 2% of its distance), on a floor instance in the front panel, and a physics
/// ray from the camera to that trajectory point meets no collider (visibility agrees with rapier, an
/// engine independent of the rasterizer).
#[test]
fn move_targets_back_project_onto_the_executed_trajectory_and_are_visible() {
    let mut checked = 0;
    for r in shared_replays() {
        let house = house_of(&r.episode);
        for a in &r.anchors {
            let crate::protocol::Action::Move { target } = &a.action else {
                continue;
            };
            let obs = r.anchor_frame(a).unwrap();
            let n = gvln_sim::sensor::NormalizedPoint::new(target.point[0] as i64, target.point[1] as i64).unwrap();
            let px = r.rig.layout().pixel_from_normalized(n);
            assert_eq!(px.panel, crate::gear::FRONT_PANEL, "{a:?}");
            let wfb = a.pose.world_from_base();
            let q = r
                .rig
                .point_from_normalized(&wfb, obs, n)
                .unwrap()
                .expect("target pixel has depth");
            assert!(q.z.abs() < 0.07, "target pixel is not on the floor: {q:?}");
            let (c, row) = r.rig.layout().stitched_from_panel_pixel(px).unwrap();
            let inst = obs.instance[obs.index(c, row)];
            assert_eq!(house.scene.object(inst).map(|o| o.category.as_str()), Some("floor"));
            let ahead: Vec<[f32; 2]> = r.poses[a.step..].iter().map(|p| [p.x_m, p.y_m]).collect();
            let off = ahead
                .windows(2)
                .map(|w| crate::route::polyline::point_segment_dist([q.x, q.y], w[0], w[1]))
                .fold(f32::INFINITY, f32::min);
            let d = (q.x - a.pose.x_m).hypot(q.y - a.pose.y_m);
            assert!(
                off <= 0.15 + 0.02 * d,
                "target {q:?} is {off} m off the executed trajectory"
            );
            let t = a.facts.target_world_m.unwrap();
            let cam = r.rig.ray_in_world(&wfb, px.centre()).unwrap().origin_m;
            let goal = gvln_sim::math::Vec3::new(t[0], t[1], 0.02);
            let dir = goal - cam;
            let hit = house.world.physics.cast_ray(cam, dir, dir.length() - 0.05);
            assert!(hit.is_none(), "target {t:?} occluded by {hit:?}");
            assert!(a.facts.target_distance_m.unwrap() >= DataEngineConfig::default().min_target_m);
            checked += 1;
        }
    }
    assert!(checked >= 4, "only {checked} MOVE targets checked");
}

/// STOP appears only as the final anchor, on the last subtask, with the pose inside the terminal
/// tolerance max(r, 0.35 m), r in [0, 1]; with a tolerance no executor can meet (r = 0, floor 1 mm)
/// no STOP survives and the drop says why.
#[test]
fn stop_only_inside_the_terminal_tolerance() {
    let mut stops = 0;
    for r in shared_replays() {
        assert!((0.0..=1.0).contains(&r.stopping_radius_m));
        assert_eq!(r.terminal_tolerance_m, r.stopping_radius_m.max(0.35));
        for (i, a) in r.anchors.iter().enumerate() {
            if a.action == crate::protocol::Action::Stop {
                stops += 1;
                assert_eq!(i, r.anchors.len() - 1);
                assert_eq!(a.kind, AnchorKind::Final);
                let g = r.episode.goal_position_m;
                assert!((a.pose.x_m - g[0]).hypot(a.pose.y_m - g[1]) <= r.terminal_tolerance_m);
                assert!(a.facts.is_final_subtask && a.facts.remaining_subtasks.is_empty());
            }
        }
        assert_eq!(
            r.stop_survived,
            r.anchors.last().map(|a| &a.action) == Some(&crate::protocol::Action::Stop)
        );
    }
    assert!(stops >= 1, "no STOP at all");
    let strict = replays(
        DataEngineConfig {
            max_stop_radius_m: 0.0,
            stop_tolerance_floor_m: 0.001,
            ..Default::default()
        },
        2,
        1,
    );
    for r in strict {
        assert!(!r.stop_survived, "STOP survived {} m from the goal", r.final_distance_m);
        assert!(r.dropped.iter().any(|d| d.1 == DropReason::StopOutsideTolerance));
    }
}

/// Groundings: every entity point lies on a pixel of its own instance whose category is its label
/// (the renderer's instance buffer is the truth), its world point is within 5 m, and a track keeps
/// one physical object: the same instance id at every anchor where it is visible.
#[test]
fn groundings_are_in_their_masks_and_tracks_keep_their_object() {
    let mut seen = 0;
    let mut prev = 0;
    for r in shared_replays() {
        let house = house_of(&r.episode);
        let mut object_of: std::collections::BTreeMap<u32, u16> = Default::default();
        for a in &r.anchors {
            let obs = r.anchor_frame(a).unwrap();
            for e in &a.entities {
                let n = gvln_sim::sensor::NormalizedPoint::new(e.point[0] as i64, e.point[1] as i64).unwrap();
                let id = crate::protocol::instance_at(r.rig.layout(), &obs.instance, e.point).unwrap();
                assert_eq!(id, e.instance_id, "{e:?} at {n:?}");
                assert_eq!(house.scene.object(id).unwrap().category, e.label);
                assert!((e.world_m[0] - a.pose.x_m).hypot(e.world_m[1] - a.pose.y_m) <= 5.0);
                let first = *object_of.entry(e.track_id).or_insert(e.instance_id);
                assert_eq!(first, e.instance_id, "track {} switched objects", e.track_id);
                seen += 1;
                prev += e.reappeared as usize;
            }
        }
    }
    assert!(
        seen >= 6 && prev >= 1,
        "{seen} groundings, {prev} prev: the test must exercise both"
    );
}

/// The same seed gives bit-identical replays and labels on 1 and 2 threads.
#[test]
fn deterministic_across_thread_counts() {
    let digest = |rs: &[ReplayedEpisode]| {
        rs.iter()
            .map(|r| {
                format!(
                    "{}|{:?}|{}|{}",
                    serde_json::to_string(&r.anchors).unwrap(),
                    r.poses,
                    r.stopping_radius_m,
                    r.frames
                        .iter()
                        .map(|f| f.rgb.iter().map(|&b| b as u64).sum::<u64>())
                        .sum::<u64>()
                )
            })
            .collect::<Vec<_>>()
    };
    let one = replays(DataEngineConfig::default(), 2, 1);
    assert_eq!(digest(&one), digest(&shared_replays()[..2]));
}

/// Frames handed back to the engine are rendered into without clearing: a replay whose every frame
/// comes from spares full of garbage (colour 0xab, depth NaN, ids 0xffff) gives the same frames and the
/// same anchors as one on fresh frames, so every pixel of every buffer is written.
#[test]
fn recycled_frames_render_the_same_bits() {
    let engine = DataEngine::new(DataEngineConfig::default()).unwrap();
    let mut set = episodes().clone();
    set.episodes.truncate(1);
    let fresh = engine.map_episodes(&set, 1, |r| r.unwrap()).unwrap().remove(0);
    assert!(!fresh.frames.is_empty());
    // the first replay returned its labelling-only frames and context buffers: drop those spares
    let _ = std::mem::take(&mut *engine.pool.free_for_tests());
    let rig = CameraRig::preset(&DataEngineConfig::default().rig).unwrap();
    let garbage: Vec<Observation> = (0..ObservationPool::CAPACITY)
        .map(|_| {
            let mut o = Observation::for_rig(&rig);
            o.rgb.fill(0xab);
            o.depth_m.fill(f32::NAN);
            o.instance.fill(0xffff);
            o
        })
        .collect();
    engine.recycle_frames(garbage);
    let again = engine.map_episodes(&set, 1, |r| r.unwrap()).unwrap().remove(0);
    assert!(
        engine.pool.len() < ObservationPool::CAPACITY,
        "the replay took no spare frame"
    );
    assert_eq!(again.frames.len(), fresh.frames.len());
    for (k, (a, b)) in again.frames.iter().zip(&fresh.frames).enumerate() {
        assert!(a == b, "frame {k} differs from the fresh render");
    }
    assert_eq!(
        serde_json::to_string(&again.anchors).unwrap(),
        serde_json::to_string(&fresh.anchors).unwrap()
    );
}

/// `map_episodes` hands every episode's result back at its place in the set, whatever order the
/// workers ran the houses in: episodes of two houses interleaved, no ground truth (so each result is
/// the error naming its episode, without a replay), on 1 and 3 threads.
#[test]
fn map_episodes_returns_results_in_set_order_across_houses() {
    let engine = DataEngine::new(DataEngineConfig::default()).unwrap();
    let base = episodes();
    let (a, b): (Vec<_>, Vec<_>) = base
        .episodes
        .iter()
        .partition(|e| e.house_seed == base.episodes[0].house_seed);
    assert!(
        a.len() >= 2 && b.len() >= 2,
        "the test set has two houses of two episodes"
    );
    let mut set = base.clone();
    set.episodes = vec![b[0].clone(), a[0].clone(), b[1].clone(), a[1].clone()];
    set.ground_truth.clear();
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let got = pool
            .install(|| engine.map_episodes(&set, 3, |r| r.err().map(|e| e.to_string()).unwrap_or_default()))
            .unwrap();
        assert_eq!(got.len(), set.episodes.len());
        for (msg, ep) in got.iter().zip(&set.episodes) {
            assert!(
                msg.contains(&format!("episode {}:", ep.episode_id)),
                "{threads} threads: {msg:?} is not episode {}'s",
                ep.episode_id
            );
        }
    }
}

/// `stream_episodes` hands the sink every episode once, in set order, for windows smaller than a
/// house's episodes and on 1 and 3 threads; a sink error stops the stream, is returned, and the sink
/// is not called again; a zero window is a config error; a panic in the sink reaches the caller. No
/// ground truth: each result is the error naming its episode, without a replay.
#[test]
fn stream_episodes_feeds_the_sink_in_set_order_and_stops_at_its_error() {
    let engine = DataEngine::new(DataEngineConfig::default()).unwrap();
    let base = episodes();
    let mut set = base.clone();
    // episodes of the two houses interleaved, so a window holds both houses
    let (a, b): (Vec<_>, Vec<_>) = base
        .episodes
        .iter()
        .partition(|e| e.house_seed == base.episodes[0].house_seed);
    set.episodes = vec![b[0].clone(), a[0].clone(), b[1].clone(), a[1].clone()];
    set.ground_truth.clear();
    let name = |r: Result<ReplayedEpisode>| r.err().map(|e| e.to_string()).unwrap_or_default();
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for window in [1, 3, 4, 100] {
            let mut seen = Vec::new();
            pool.install(|| {
                engine.stream_episodes(&set, 3, window, name, |i, msg| {
                    seen.push((i, msg));
                    Ok(())
                })
            })
            .unwrap();
            let order: Vec<usize> = seen.iter().map(|s| s.0).collect();
            assert_eq!(order, vec![0, 1, 2, 3], "{threads} threads, window {window}");
            for ((_, msg), ep) in seen.iter().zip(&set.episodes) {
                assert!(msg.contains(&format!("episode {}:", ep.episode_id)), "{msg:?}");
            }
        }
        let mut calls = Vec::new();
        let err = pool
            .install(|| {
                engine.stream_episodes(&set, 3, 2, name, |i, _| {
                    calls.push(i);
                    if i == 1 {
                        Err(EnvError::Invalid("disk full".into()))
                    } else {
                        Ok(())
                    }
                })
            })
            .unwrap_err();
        assert!(err.to_string().contains("disk full"), "{err}");
        assert_eq!(calls, vec![0, 1], "{threads} threads");
    }
    let err = engine.stream_episodes(&set, 3, 0, name, |_, _| Ok(())).unwrap_err();
    assert!(err.to_string().contains("window"), "{err}");
    // a panicking sink reaches the caller (no hang waiting for the workers)
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        engine.stream_episodes(&set, 3, 1, name, |_, _| -> Result<()> { panic!("a bug in the sink") })
    }));
    let payload = caught.expect_err("the sink's panic propagates");
    assert_eq!(payload.downcast_ref::<&str>(), Some(&"a bug in the sink"));
}

/// Every record converts to a GEAR anchor carrying its frame, pose and labels; GEAR's own
/// execution-aware map (support surface from the depth, route projection on the reference path) keeps
/// most MOVE labels (gold cell navigable with Q >= 0.8): the geometry-owned targets agree with an
/// independent scorer.
#[test]
fn records_make_gear_anchors_whose_maps_keep_the_move_labels() {
    let cfg = crate::gear::GearConfig::default();
    let support = crate::gear::SupportParams::default();
    let (mut moves, mut kept) = (0, 0);
    for r in shared_replays() {
        let mut previous = None;
        for a in &r.anchors {
            let g = a.gear_anchor(r, previous.clone()).unwrap();
            assert_eq!(g.gold_action, a.action);
            assert_eq!(g.gold_subtask, a.subtask);
            assert_eq!(g.obs.depth_m, r.anchor_frame(a).unwrap().depth_m);
            assert_eq!(g.recent_motion, a.motion_since_previous);
            if let crate::protocol::Action::Move { target } = &a.action {
                moves += 1;
                kept += g.goal_map(&cfg, &support).unwrap().retains(target.point, &cfg) as usize;
            }
            previous = Some(format!("anchor {}", a.index));
        }
    }
    assert!(
        moves >= 3 && kept * 3 >= moves * 2,
        "GEAR keeps {kept} of {moves} MOVE labels"
    );
}

/// Replay-level anchor rules: anchors strictly ordered by step with frames rendered at their own
/// pose; every pre-turn anchor starts an executed rotation of at least 60° whose sign is the TURN
/// direction; every post-turn anchor follows a rotation of at least 60°.
#[test]
fn replay_anchors_follow_the_executed_rotations() {
    use gvln_sim::render::RenderScratch;
    use gvln_sim::sensor::Observation;
    let mut turns = 0;
    for r in shared_replays() {
        let house = house_of(&r.episode);
        let renderer = Renderer::new(&house.scene);
        for w in r.anchors.windows(2) {
            assert!(w[0].step < w[1].step);
        }
        let a = &r.anchors[r.anchors.len() / 2];
        let mut fresh = Observation::for_rig(&r.rig);
        r.rig
            .render(
                &renderer,
                &a.pose.world_from_base(),
                &mut fresh,
                &mut RenderScratch::default(),
            )
            .unwrap();
        assert_eq!(&fresh, r.anchor_frame(a).unwrap());
        let runs = AnchorSelector::turn_runs(&r.poses, &r.actions);
        for a in &r.anchors {
            match a.kind {
                AnchorKind::PreTurn => {
                    let run = runs
                        .iter()
                        .find(|t| t.start_step == a.step)
                        .expect("a rotation starts here");
                    assert!(run.rotation_rad.abs() >= 60f32.to_radians() - 1e-4);
                    let crate::protocol::Action::Turn { direction, .. } = a.action else {
                        panic!("pre-turn anchor labelled {:?}", a.action)
                    };
                    use crate::protocol::TurnDirection::*;
                    match direction {
                        Left => assert!(run.rotation_rad > 0.0),
                        Right => assert!(run.rotation_rad < 0.0),
                        Around => assert!(run.rotation_rad.abs() >= 135f32.to_radians()),
                    }
                    turns += 1;
                }
                AnchorKind::PostTurn => {
                    let run = runs
                        .iter()
                        .find(|t| t.end_step == a.step)
                        .expect("a rotation ends here");
                    assert!(run.rotation_rad.abs() >= 60f32.to_radians() - 1e-4);
                }
                _ => {}
            }
        }
    }
    assert!(turns >= 1);
}

/// The data engine renders a MOVE candidate's frame only when `move_target_possible` says geometry
/// allows a target: checked against the frame-based labeller on real replays, for windows of many
/// lengths. Every window with a target must be "possible" (else the engine would drop a genuine
/// target), and every window whose floor lies in the cameras' blind zone must not be (else nothing
/// is saved). The blind zone is worked out by hand from the rig: no camera sees the floor nearer
/// than h / tan(pitch + atan((H - cy) / fy)), where its lowest ray meets the floor.
#[test]
fn move_targets_are_only_skipped_where_geometry_rules_them_out() {
    use gvln_sim::sensor::{GROUNDINGVLN_PITCH_DOWN_RAD, PRESET_CAMERA_HEIGHT_M};
    let cfg = DataEngineConfig::default();
    let spec = *CameraRig::preset("groundingvln").unwrap().cameras()[0].spec();
    let lowest_rad = GROUNDINGVLN_PITCH_DOWN_RAD + ((spec.height_px as f32 - spec.cy_px) / spec.fy_px).atan();
    let blind_m = PRESET_CAMERA_HEIGHT_M / lowest_rad.tan();
    // The analytic blind distance is the rig's: floor just inside it projects nowhere, just outside
    // it into the front panel.
    let rig = CameraRig::preset("groundingvln").unwrap();
    let at = |x: f32| {
        let pose = gvln_sim::robot::PlanarPose::new(0.0, 0.0, 0.0).world_from_base();
        rig.project_world_point(&pose, gvln_sim::math::Vec3::new(x, 0.0, 0.0))
            .unwrap()
    };
    assert!(
        at(blind_m - 0.05).is_none() && at(blind_m + 0.05).is_some(),
        "blind zone {blind_m} m"
    );
    let (mut targets, mut skipped, mut blind) = (0, 0, 0);
    for r in shared_replays() {
        let house = house_of(&r.episode);
        let renderer = Renderer::new(&house.scene);
        let turns = AnchorSelector::turn_runs(&r.poses, &r.actions);
        let labels = LabelAssembler::new(
            &cfg,
            &r.episode,
            &house.scene,
            &house.grid,
            &r.rig,
            &r.poses,
            &turns,
            cfg.stop_tolerance_floor_m,
        );
        let last = r.poses.len() - 1;
        for step in (0..last).step_by(5) {
            let obs = r.render_step(&renderer, step).unwrap();
            for next in [step + 1, step + 3, step + 6, step + 12, step + 24, last] {
                let next = next.min(last);
                let possible = labels.move_target_possible(step, next).unwrap();
                let target = labels.move_target(step, next, &obs).unwrap();
                let here = r.poses[step];
                let reach_m = r.poses[step..=next]
                    .iter()
                    .map(|p| (p.x_m - here.x_m).hypot(p.y_m - here.y_m))
                    .fold(0.0f32, f32::max);
                if reach_m < blind_m - 0.05 {
                    assert!(
                        !possible,
                        "step {step}..{next} stays within {reach_m} m, in the blind zone"
                    );
                    blind += 1;
                }
                assert!(
                    possible || target.is_none(),
                    "step {step}..{next}: skipped a real target {target:?}"
                );
                targets += usize::from(target.is_some());
                skipped += usize::from(!possible);
            }
        }
    }
    assert!(
        targets >= 5 && skipped >= blind && blind >= 5,
        "{targets} targets, {skipped} skipped windows, {blind} in the blind zone"
    );
}

/// `frames_rendered` counts every kept frame once, and beyond those only frames of MOVE candidates
/// whose target then proved invisible (each such step carries a `NoVisibleMoveTarget` drop).
#[test]
fn frames_rendered_are_the_kept_frames_and_the_dropped_move_candidates() {
    for r in shared_replays() {
        let misses = r
            .dropped
            .iter()
            .filter(|d| d.1 == DropReason::NoVisibleMoveTarget)
            .count();
        assert!(
            r.frames_rendered >= r.frames.len() && r.frames_rendered <= r.frames.len() + misses,
            "{}: {} rendered, {} kept, {misses} invisible MOVE targets",
            r.episode.episode_id,
            r.frames_rendered,
            r.frames.len()
        );
        assert_eq!(r.frames.len(), r.frame_steps.len());
    }
}

/// The data engine's PNG files are `png`'s own (`Compression::Fastest`) for the replays' real
/// renders, every kept frame of the shared replays, through the fast writer (not its fallback).
#[test]
fn exported_pngs_of_renders_are_the_png_crates_files() {
    let enc = super::PngEncoder::new().unwrap();
    let mut n = 0;
    for r in shared_replays() {
        for o in &r.frames {
            let want = super::encode_png_with_png(o.width_px, o.height_px, &o.rgb).unwrap();
            let got = enc.encode(o.width_px, o.height_px, &o.rgb).unwrap();
            assert!(
                got.as_ref() == Some(&want),
                "episode {}: a frame's file differs",
                r.episode.episode_id
            );
            n += 1;
        }
    }
    assert!(n >= 10, "only {n} frames");
}

/// A turn the checklist reports done has been executed: every done item naming left or right has
/// an executed turn of that sense (at least 20°, the instruction writer's smallest) ending by the
/// anchor, and a pre-turn anchor never reports its own upcoming turn done unless an earlier turn of
/// that sense ended (the verbalizer's "Done so far" must not contradict the TURN label).
#[test]
fn done_checklist_turns_were_executed() {
    let mut checked = 0;
    for r in shared_replays() {
        let runs = AnchorSelector::turn_runs(&r.poses, &r.actions);
        for a in &r.anchors {
            let f = &a.facts;
            assert!(f.checklist_done <= f.checklist.len());
            if f.subtask_progress >= 1.0 {
                assert_eq!(f.checklist_done, f.checklist.len());
                continue;
            }
            for item in &f.checklist[..f.checklist_done] {
                let words: Vec<&str> = item.split(' ').collect();
                let sense = if words.contains(&"left") {
                    1.0
                } else if words.contains(&"right") {
                    -1.0
                } else {
                    continue;
                };
                checked += 1;
                assert!(
                    runs.iter()
                        .any(|t| t.end_step <= a.step && t.rotation_rad * sense >= 20f32.to_radians()),
                    "{} anchor {} ({:?}): {item:?} done without an executed turn; runs {runs:?}",
                    a.episode_id,
                    a.index,
                    a.kind
                );
            }
        }
    }
    // the episodes must exercise the rule
    assert!(checked >= 1, "no done turn item in the shared replays");
}
