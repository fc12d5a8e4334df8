//! GEAR set round trips: what is written is read back bit for bit, and rewards scored on the reopened set
//! equal rewards scored on the originals.

use std::collections::BTreeMap;
use std::path::PathBuf;

use gvln_sim::robot::PlanarPose;
use gvln_sim::sensor::{CameraRig, GROUNDINGVLN_PITCH_DOWN_RAD};

use super::anchor_tests::synth_obs;
use super::*;
use crate::protocol::{Action, Decision, MotionSummary, MotionTolerances, Target, TurnDirection};

/// A fresh, empty directory under the system temp dir (unique per test and process).
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gvln-gear-set-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn target(p: [u16; 2]) -> Target {
    Target {
        label: "floor".into(),
        point: p,
    }
}

/// Anchors on the analytic floor + wall scene at a rotated, translated pose, with instance ids and RGB
/// filled so every buffer carries information.
fn anchors() -> Vec<Anchor> {
    let rig = CameraRig::groundingvln(GROUNDINGVLN_PITCH_DOWN_RAD).unwrap();
    let pose = PlanarPose {
        x_m: 0.5,
        y_m: -0.25,
        yaw_rad: 0.2,
    };
    let mut obs = synth_obs(&rig, &pose.world_from_base(), true);
    for (i, v) in obs.instance.iter_mut().enumerate() {
        *v = (i % 5) as u16 * 1000;
    }
    for (i, v) in obs.rgb.iter_mut().enumerate() {
        *v = (i * 7 % 251) as u8;
    }
    let base = Anchor {
        obs,
        rig,
        world_from_base: pose.world_from_base(),
        route_xy_m: vec![[-1.0, 0.0], [3.0, 0.1], [3.5, 2.0]],
        gold_action: Action::Move {
            target: target([500, 800]),
        },
        gold_subtask: "walk ahead past the sofa".into(),
        teacher_labels: vec!["sofa".into()],
        previous_reasoning: Some("I turned left about 90 degrees. I see the sofa.".into()),
        recent_motion: Some(MotionSummary {
            distance_m: 1.3,
            heading_change_rad: 0.4,
            collisions: 1,
        }),
    };
    let turn = Anchor {
        gold_action: Action::Turn {
            direction: TurnDirection::Left,
            target: Some(target([150, 850])),
        },
        previous_reasoning: None,
        recent_motion: None,
        ..base.clone()
    };
    let stop = Anchor {
        gold_action: Action::Stop,
        teacher_labels: vec![],
        ..base.clone()
    };
    vec![base, turn, stop]
}

fn build_map(a: &Anchor) -> GoalMap {
    if a.gold_action.target().is_some() {
        a.goal_map(&GearConfig::default(), &SupportParams::default()).unwrap()
    } else {
        // A target-free anchor has no goal map to build; any map works (the reward ignores it).
        GoalMap::build(&GearConfig::default(), |_, _| PointScore::INVALID)
    }
}

fn outputs() -> Vec<String> {
    let d = |action: Action, subtask: &str, think: &str| Decision::new(subtask, action, think).unwrap().to_text();
    vec![
        d(
            Action::Move {
                target: target([500, 800]),
            },
            "walk ahead past the sofa",
            "I moved forward about 1.3 meters and turned left about 23 degrees, with 1 collision. I see the \
             <obj>sofa|[500,500]</obj>. I go to the <target>floor|[500,800]</target>.",
        ),
        d(
            Action::Move {
                target: target([480, 700]),
            },
            "walk ahead",
            "I have not moved yet. The <obj>chair|[40,40]</obj>. Go to <target>floor|[480,700]</target>.",
        ),
        d(
            Action::Move {
                target: target([100, 900]),
            },
            "walk ahead past the sofa",
            "I moved forward about 1.3 meters. Left floor <target>floor|[100,900]</target>.",
        ),
        d(
            Action::Turn {
                direction: TurnDirection::Left,
                target: Some(target([150, 850])),
            },
            "walk ahead past the sofa",
            "I moved forward about 1.3 meters and turned left about 23 degrees, with 1 collision. Turn to \
             <target>floor|[150,850]</target>.",
        ),
        d(
            Action::Turn {
                direction: TurnDirection::Right,
                target: None,
            },
            "walk ahead past the sofa",
            "I turned left about 90 degrees. I see the sofa.",
        ),
        d(
            Action::Stop,
            "walk ahead past the sofa",
            "I have arrived. I still need to continue to the door.",
        ),
        "<think>truncated".to_string(),
    ]
}

fn categories() -> BTreeMap<u16, String> {
    BTreeMap::from([(1000, "sofa".to_string()), (3000, "chair".to_string())])
}

#[test]
fn written_sets_read_back_identically_and_score_the_same() {
    let dir = temp_dir("roundtrip");
    let anchors = anchors();
    let maps: Vec<GoalMap> = anchors.iter().map(build_map).collect();
    let mut w = GearSetWriter::create(&dir).unwrap();
    let ids = ["ep0.step3", "ep0-step7", "ep_0_stop"];
    for (i, (a, m)) in anchors.iter().zip(&maps).enumerate() {
        let meta = serde_json::json!({"episode": "ep0", "k": i});
        w.push_with_categories(a, m, ids[i], meta, &categories()).unwrap();
    }
    let summary = w.finish().unwrap();
    assert_eq!((summary.anchors, summary.target_bearing), (3, 2));
    assert_eq!(
        summary.retained,
        usize::from(maps[0].retains([500, 800], &GearConfig::default()))
            + usize::from(maps[1].retains([150, 850], &GearConfig::default()))
    );

    let set = GearSet::open(&dir).unwrap();
    assert_eq!(set.len(), 3);
    assert_eq!(set.ids().collect::<Vec<_>>(), ids);
    assert_eq!(set.meta("ep0-step7").unwrap()["k"], 1);
    assert!(set.anchor("nope").is_err());
    let cfg = GearConfig::default();
    let tol = MotionTolerances::default();
    for (i, (a, m)) in anchors.iter().zip(&maps).enumerate() {
        let b = set.anchor(ids[i]).unwrap();
        assert_eq!(b.obs.rgb, a.obs.rgb);
        assert_eq!(b.obs.instance, a.obs.instance);
        assert_eq!(
            b.obs.depth_m.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
            a.obs.depth_m.iter().map(|d| d.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(b.world_from_base, a.world_from_base);
        assert_eq!(
            (&b.rig, &b.route_xy_m, &b.gold_action),
            (&a.rig, &a.route_xy_m, &a.gold_action)
        );
        assert_eq!(
            (&b.gold_subtask, &b.teacher_labels),
            (&a.gold_subtask, &a.teacher_labels)
        );
        assert_eq!(
            (&b.previous_reasoning, b.recent_motion),
            (&a.previous_reasoning, a.recent_motion)
        );
        let mb = set.goal_map(ids[i]).unwrap();
        assert_eq!(&mb, m);
        if a.gold_action.target().is_some() {
            // The reopened anchor rebuilds the very same map.
            assert_eq!(&build_map(&b), m);
        }
        let cats = categories();
        let ma = |l: &str, p: [u16; 2]| a.mask_contains(l, p, &|id| cats.get(&id).cloned()).unwrap_or(false);
        let mbm = |l: &str, p: [u16; 2]| set.mask_contains(&b, ids[i], l, p).unwrap_or(false);
        let mut totals = Vec::new();
        for text in outputs() {
            let ra = score_output(&text, &a.reward_anchor(), m, &ma, &tol, &cfg);
            let rb = score_output(&text, &b.reward_anchor(), &mb, &mbm, &tol, &cfg);
            assert_eq!(ra, rb, "anchor {} output {text}", ids[i]);
            totals.push(ra.total);
        }
        // The outputs exercise different branches (the comparison is not between constants).
        totals.sort_by(f64::total_cmp);
        totals.dedup();
        assert!(totals.len() >= 3, "anchor {}: {totals:?}", ids[i]);
    }
    let rec = set.record(ids[0]).unwrap();
    assert_eq!(rec.rig_name.as_deref(), Some("groundingvln"));
    assert_eq!(rec.valid_cells, maps[0].valid_count());
    assert!(rec.valid_cells > 0, "the analytic floor has valid cells");
    assert_eq!(set.record(ids[2]).unwrap().gold_cell, None);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_ids_duplicates_unfinished_and_corrupt_sets_are_errors() {
    let dir = temp_dir("errors");
    let a = &anchors()[0];
    let m = build_map(a);
    let mut w = GearSetWriter::create(&dir).unwrap();
    for bad in ["", "a/b", "..", "é"] {
        let e = w.push(a, &m, bad, serde_json::Value::Null).unwrap_err().to_string();
        assert!(e.contains("anchor id"), "{e}");
    }
    w.push(a, &m, "x", serde_json::Value::Null).unwrap();
    assert!(w
        .push(a, &m, "x", serde_json::Value::Null)
        .unwrap_err()
        .to_string()
        .contains("twice"));
    // Not finished: no manifest yet.
    assert!(GearSet::open(&dir).unwrap_err().to_string().contains("finish"));
    w.finish().unwrap();
    // A second writer on a finished set is refused.
    assert!(GearSetWriter::create(&dir)
        .unwrap_err()
        .to_string()
        .contains("already exists"));
    // A damaged array names its file.
    let q = dir.join("anchors/x/q.npy");
    let mut bytes = std::fs::read(&q).unwrap();
    bytes.truncate(bytes.len() - 3);
    std::fs::write(&q, bytes).unwrap();
    let set = GearSet::open(&dir).unwrap();
    let e = set.goal_map("x").unwrap_err().to_string();
    assert!(e.contains("q.npy") && e.contains("data bytes"), "{e}");
    // A malformed line names its line number.
    std::fs::write(dir.join("anchors.jsonl"), "{\"id\": 3}\n").unwrap();
    let e = GearSet::open(&dir).unwrap_err().to_string();
    assert!(e.contains("line 1"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn goal_map_from_parts_checks_lengths_and_masks() {
    let n = MAP_W * MAP_H;
    let (q, v) = (vec![0u8; n], vec![0u8; n]);
    assert!(GoalMap::from_parts(&q, &v, &v).is_ok());
    assert!(GoalMap::from_parts(&q[1..], &v, &v)
        .unwrap_err()
        .to_string()
        .contains("`q`"));
    let mut bad = v.clone();
    bad[MAP_W + 2] = 2;
    let e = GoalMap::from_parts(&q, &v, &bad).unwrap_err().to_string();
    assert!(e.contains("row 1, col 2"), "{e}");
}

#[test]
fn context_images_round_trip_and_bad_ones_are_errors() {
    let dir = temp_dir("context");
    let anchors = anchors();
    let maps: Vec<GoalMap> = anchors.iter().map(build_map).collect();
    let n = anchors[0].obs.rgb.len();
    let imgs: Vec<Vec<u8>> = (0..3u8)
        .map(|k| (0..n).map(|i| (i as u8).wrapping_mul(3).wrapping_add(k)).collect())
        .collect();
    let refs: Vec<&[u8]> = imgs.iter().map(Vec::as_slice).collect();
    let mut w = GearSetWriter::create(&dir).unwrap();
    let meta = serde_json::Value::Null;
    w.push_with_context(&anchors[0], &maps[0], "two", meta.clone(), &categories(), &refs[..2])
        .unwrap();
    w.push_with_context(&anchors[1], &maps[1], "none", meta.clone(), &categories(), &[])
        .unwrap();
    let four = [refs[0], refs[1], refs[2], refs[0]];
    let e = w
        .push_with_context(&anchors[2], &maps[2], "four", meta.clone(), &categories(), &four)
        .unwrap_err()
        .to_string();
    assert!(e.contains("4 context images") && e.contains("at most 3"), "{e}");
    let short = [&refs[0][1..]];
    let e = w
        .push_with_context(&anchors[2], &maps[2], "short", meta, &categories(), &short)
        .unwrap_err()
        .to_string();
    assert!(e.contains("context image 0") && e.contains(&n.to_string()), "{e}");
    w.finish().unwrap();

    let set = GearSet::open(&dir).unwrap();
    assert_eq!(set.len(), 2, "rejected anchors are not written");
    assert_eq!(set.context_images("two").unwrap(), imgs[..2].to_vec());
    assert!(set.context_images("none").unwrap().is_empty());
    assert!(set.record("none").unwrap().files.context.is_none());
    // the array on disk is numpy's [K, H, W, 3]
    let (h, w) = (anchors[0].obs.height_px as usize, anchors[0].obs.width_px as usize);
    let raw: Vec<u8> = super::npy_array::read_npy(&dir.join("anchors/two/context.npy"), &[2, h, w, 3]).unwrap();
    assert_eq!(raw, imgs[..2].concat());
    std::fs::remove_dir_all(&dir).unwrap();
}
