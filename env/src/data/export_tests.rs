//! Exporter tests on a hand-built replay (no simulator): history holds only earlier retained responses,
//! filtered samples never enter it, the memory image marks a historical entity where its world point
//! projects (the front camera's principal point, computed from the mount), and an episode without a
//! surviving STOP is dropped whole.

use gvln_sim::math::Vec3;
use gvln_sim::robot::PlanarPose;
use gvln_sim::sensor::{CameraRig, Observation};

use super::*;
use crate::episode::{Episode, Instruction, InstructionStyle};
use crate::protocol::{parse_decision, Action, MotionSummary, Target, TurnDirection};

const W: u32 = 960;
const H: u32 = 256;

fn frame(shade: u8) -> Observation {
    let mut o = Observation::new(W, H);
    o.rgb.iter_mut().for_each(|v| *v = shade);
    o.depth_m.iter_mut().for_each(|d| *d = 2.0);
    o
}

fn facts() -> AnchorFacts {
    AnchorFacts {
        room_before: None,
        room_now: Some("hallway".into()),
        distance_travelled_m: 0.0,
        distance_since_previous_m: 0.0,
        heading_change_since_previous_rad: 0.0,
        collisions_since_previous: 0,
        distance_to_goal_m: 3.0,
        remaining_path_m: 3.0,
        subtask_count: 1,
        completed_subtasks: vec![],
        remaining_subtasks: vec![],
        checklist: vec!["sofa".into(), "door".into()],
        checklist_done: 0,
        next_landmark: Some("door".into()),
        subtask_progress: 0.5,
        turn_executed_rad: None,
        upcoming_turn_rad: None,
        arrived_waypoint: None,
        is_final_subtask: true,
        at_goal: false,
        target_distance_m: None,
        target_world_m: None,
    }
}

fn entity(label: &str, track: u32, point: [u16; 2], world_m: [f32; 3], reappeared: bool) -> GroundedEntity {
    GroundedEntity {
        label: label.into(),
        point,
        track_id: track,
        world_m,
        reappeared,
        instance_id: 7 + track as u16,
    }
}

fn record(index: usize, kind: AnchorKind, frame: usize, action: Action) -> AnchorRecord {
    AnchorRecord {
        episode_id: "ep/1".into(),
        index,
        kind,
        step: index * 10,
        pose: PlanarPose::new(0.0, 0.0, 0.0),
        frame,
        context_frames: vec![],
        subtask_index: 0,
        subtask: "walk down the hallway".into(),
        action,
        motion_since_previous: (index > 0).then_some(MotionSummary {
            distance_m: 1.5,
            heading_change_rad: 0.0,
            collisions: 0,
        }),
        entities: vec![],
        historical_entities: vec![],
        facts: facts(),
    }
}

fn mv(x: u16) -> Action {
    Action::Move {
        target: Target {
            label: "hallway floor".into(),
            point: [x, 800],
        },
    }
}

/// The world point on the front camera's optical axis, 3 m ahead, for the identity pose.
fn on_front_axis(rig: &CameraRig) -> [f32; 3] {
    let p = rig
        .camera(1)
        .unwrap()
        .base_from_camera()
        .transform_point(Vec3::new(0.0, 0.0, 3.0));
    [p.x, p.y, p.z]
}

fn replay(anchors: Vec<AnchorRecord>, stop_survived: bool) -> ReplayedEpisode {
    let mut ep_instr = Instruction::new("Walk down the hallway and stop.", InstructionStyle::R2r);
    ep_instr.subtasks = vec![];
    ReplayedEpisode {
        episode: Episode {
            episode_id: "ep/1".into(),
            trajectory_id: String::new(),
            scene_id: "test".into(),
            house_seed: None,
            house_storeys: None,
            split: "train".into(),
            start_position_m: [0.0; 3],
            start_heading_rad: 0.0,
            goal_position_m: [3.0, 0.0, 0.0],
            goal_radius_m: 3.0,
            reference_path_m: vec![[0.0; 3], [3.0, 0.0, 0.0]],
            geodesic_distance_m: Some(3.0),
            instruction: ep_instr,
        },
        route_m: vec![[0.0; 3], [3.0, 0.0, 0.0]],
        waypoint_steps: vec![(0, 0.0), (30, 0.1)],
        rig: CameraRig::preset("groundingvln").unwrap(),
        poses: vec![PlanarPose::new(0.0, 0.0, 0.0); 31],
        actions: vec![],
        collided: vec![],
        commands: vec![],
        frames: vec![frame(90), frame(100), frame(110), frame(120)],
        frame_steps: vec![0, 10, 20, 15],
        frames_rendered: 0,
        anchors,
        dropped: vec![],
        stop_survived,
        completed: true,
        stopping_radius_m: 0.5,
        terminal_tolerance_m: 0.5,
        final_distance_m: 0.2,
    }
}

fn exporter() -> EpisodeExporter<'static> {
    EpisodeExporter {
        teacher: None,
        filter: SampleFilter::default(),
        seed: 5,
    }
}

#[test]
fn history_context_and_memory_marks() {
    let rig = CameraRig::preset("groundingvln").unwrap();
    let ahead = on_front_axis(&rig);
    let mut a0 = record(0, AnchorKind::Arrival, 0, mv(500));
    a0.entities = vec![entity("sofa", 0, [500, 500], ahead, false)];
    let mut a1 = record(
        1,
        AnchorKind::PreTurn,
        1,
        Action::Turn {
            direction: TurnDirection::Left,
            target: None,
        },
    );
    a1.historical_entities = vec![entity("sofa", 0, [500, 500], ahead, false)];
    a1.context_frames = vec![3];
    let a2 = record(2, AnchorKind::Final, 2, Action::Stop);
    let (ex, gear) = exporter().export(&replay(vec![a0, a1, a2], true)).unwrap();
    assert_eq!(ex.episode_drop, None, "{:?}", ex.filtered);
    assert_eq!(ex.samples.len(), 3, "{:?}", ex.filtered);
    assert_eq!(gear.len(), 3);
    let s = &ex.samples;
    assert!(s[0].history.is_empty());
    assert_eq!(s[1].history, vec![s[0].response.clone()]);
    assert_eq!(s[2].history, vec![s[0].response.clone(), s[1].response.clone()]);
    assert_eq!(s[1].context_images, vec!["images/ep_1/ctx_00015.png".to_owned()]);
    assert_eq!(s[1].images().len(), 2);
    // `<obj>` at its first anchor; the memory recalls it afterwards.
    assert!(s[0].response.contains("<obj>sofa|[500,500]</obj>"));
    assert!(s[1].decision.think.contains("sofa"));
    for smp in s {
        parse_decision(&smp.response).unwrap();
        assert!(smp.prompt_messages().iter().all(|m| !m.content.contains(&smp.response)));
    }

    // The mark of the sofa: a ring of radius 8 px around the front principal point, on the memory image only.
    assert_eq!(s[1].memory_marks, 1);
    let png_of = |path: &str| ex.images.iter().find(|i| i.path == path).unwrap().png.clone();
    let decode = |bytes: Vec<u8>| {
        let mut r = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        r.next_frame(&mut buf).unwrap();
        buf
    };
    let memory = decode(png_of(&s[1].memory_image));
    let clean = decode(png_of(&s[1].clean_image));
    let raw = decode(png_of(&s[1].raw_image));
    assert_eq!(raw, frame(100).rgb);
    let at = |img: &[u8], x: u32, y: u32| {
        let i = 3 * (y * W + x) as usize;
        [img[i], img[i + 1], img[i + 2]]
    };
    let (cx, cy) = (480u32, 128u32);
    let ring = (cx + 7..=cx + 9).flat_map(|x| (cy - 1..=cy + 1).map(move |y| (x, y)));
    assert!(ring.clone().any(|(x, y)| at(&memory, x, y) == MEMORY_MARK_RGB));
    assert!(ring.clone().all(|(x, y)| at(&clean, x, y) == [100, 100, 100]));
    assert_eq!(at(&memory, cx, cy), [100, 100, 100]);
    // The first anchor has no history, so no marks.
    assert_eq!(s[0].memory_marks, 0);
    assert_eq!(decode(png_of(&s[0].memory_image)), decode(png_of(&s[0].clean_image)));
}

#[test]
fn filtered_samples_stay_out_of_history_and_a_lost_stop_drops_the_episode() {
    let a0 = record(0, AnchorKind::Arrival, 0, mv(500));
    let a1 = record(1, AnchorKind::MidDistance, 1, mv(100)); // left panel: not a visible front target
    let a2 = record(2, AnchorKind::Final, 2, Action::Stop);
    let (ex, _) = exporter()
        .export(&replay(vec![a0.clone(), a1.clone(), a2.clone()], true))
        .unwrap();
    assert_eq!(ex.samples.len(), 2);
    assert_eq!(ex.filtered.len(), 1);
    assert_eq!(ex.filtered[0].1.reason, FilterReason::NoVisibleMoveTarget);
    assert_eq!(ex.samples[1].history, vec![ex.samples[0].response.clone()]);

    let (ex, gear) = exporter().export(&replay(vec![a0.clone(), a2.clone()], false)).unwrap();
    assert_eq!(ex.episode_drop, Some(EpisodeDrop::StopNotLabelled));
    assert!(ex.samples.is_empty() && ex.images.is_empty() && gear.is_empty());

    struct Garbage;
    impl Teacher for Garbage {
        fn name(&self) -> String {
            "garbage".into()
        }
        fn rewrite(&self, _: &TeacherRequest<'_>) -> std::result::Result<String, String> {
            Ok("I think we should go left.".into())
        }
    }
    let e = EpisodeExporter {
        teacher: Some(&Garbage),
        ..exporter()
    };
    let (ex, _) = e.export(&replay(vec![a0, a2], true)).unwrap();
    assert_eq!(ex.episode_drop, Some(EpisodeDrop::StopFiltered));
    assert!(ex.samples.is_empty() && ex.images.is_empty());
    assert!(ex.filtered.iter().all(|(_, f)| f.reason == FilterReason::TeacherStatus));
}

fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let mut r = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// The encoder is lossless: images with noise, gradients, flat runs and odd sizes decode to the exact
/// pixels (the decoder is the png crate's inflate, independent of fdeflate's encoder).
#[test]
fn png_encoding_round_trips_exactly() {
    let mut state = 0x1234_5678_9abc_def0u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 24) as u8
    };
    for (w, h) in [(960u32, 256u32), (7, 5), (1, 1), (333, 2)] {
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        for (i, px) in rgb.iter_mut().enumerate() {
            let x = (i / 3) as u32 % w;
            let y = (i / 3) as u32 / w;
            *px = match (y / 2) % 3 {
                0 => next(),
                1 => (x * 255 / w.max(1)) as u8,
                _ => 77,
            };
        }
        let (dw, dh, back) = decode_png(&encode_png(w, h, &rgb).unwrap());
        assert_eq!((dw, dh), (w, h));
        assert_eq!(back, rgb, "{w}x{h}");
    }
    // A wrong buffer size is an error, not a panic.
    assert!(encode_png(4, 4, &[0u8; 10]).is_err());
}

/// No image is encoded twice: a memory rendering without marks is its clean file, a context frame with the
/// pixels of an earlier anchor's panorama is that panorama's file; every referenced path is a written file,
/// and no two written files hold the same pixels.
#[test]
fn equal_images_are_written_once_and_referenced_by_path() {
    let a0 = record(0, AnchorKind::Arrival, 0, mv(500));
    let mut a1 = record(1, AnchorKind::MidDistance, 1, mv(500));
    // Context frame 3 gets the pixels of anchor 0's frame (the agent stood still in between).
    a1.context_frames = vec![3];
    let a2 = record(2, AnchorKind::Final, 2, Action::Stop);
    let mut r = replay(vec![a0, a1, a2], true);
    r.frames[3] = frame(90);
    let (ex, _) = exporter().export(&r).unwrap();
    assert_eq!(ex.episode_drop, None, "{:?}", ex.filtered);
    let s = &ex.samples;
    assert_eq!(s.len(), 3);
    assert_eq!(s[1].context_images, vec!["images/ep_1/000_raw.png".to_owned()]);
    for smp in s {
        assert_eq!(smp.memory_marks, 0);
        assert_eq!(smp.memory_image, smp.clean_image);
        assert_ne!(
            smp.raw_image, smp.clean_image,
            "the seams make the clean rendering differ"
        );
    }
    let written: std::collections::BTreeMap<&str, Vec<u8>> = ex
        .images
        .iter()
        .map(|i| (i.path.as_str(), decode_png(&i.png).2))
        .collect();
    assert_eq!(written.len(), ex.images.len(), "a path written twice");
    assert_eq!(ex.images.len(), 6, "3 raw + 3 clean");
    for smp in s {
        for p in smp.images().iter().chain([&smp.raw_image, &smp.clean_image]) {
            assert!(written.contains_key(p.as_str()), "{p} is not written");
        }
    }
    assert_eq!(written["images/ep_1/000_raw.png"], frame(90).rgb);
    let pixels: Vec<&Vec<u8>> = written.values().collect();
    for i in 0..pixels.len() {
        for j in i + 1..pixels.len() {
            assert_ne!(pixels[i], pixels[j], "two files with equal pixels");
        }
    }
}
