//! Tests of the episode data model and the VLN-CE file format.

use std::io::{Read, Write};
use std::path::PathBuf;

use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use flate2::Compression;

use super::*;

/// A fresh scratch directory, removed when the guard drops (also when the test fails).
struct TmpDir(PathBuf);

impl std::ops::Deref for TmpDir {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl Drop for TmpDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp_dir(name: &str) -> TmpDir {
    let d = std::env::temp_dir().join(format!("gvln-episode-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TmpDir(d)
}

fn write_gz(path: &std::path::Path, text: &str) {
    let mut gz = GzEncoder::new(std::fs::File::create(path).unwrap(), Compression::default());
    gz.write_all(text.as_bytes()).unwrap();
    gz.finish().unwrap();
}

fn read_gz_json(path: &std::path::Path) -> serde_json::Value {
    let mut s = String::new();
    GzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_string(&mut s)
        .unwrap();
    serde_json::from_str(&s).unwrap()
}

fn subtask(text: &str, instruction: &str, wp: (usize, usize)) -> Subtask {
    let byte = instruction.find(text).unwrap();
    let char_start = instruction[..byte].chars().count();
    Subtask {
        text: text.into(),
        char_start,
        char_end: char_start + text.chars().count(),
        checklist: vec!["sofa".into(), "turn left".into()],
        waypoint_start: wp.0,
        waypoint_end: wp.1,
    }
}

fn sample_episode() -> Episode {
    let text = "Walk past the café sofa. Turn left and stop at the door.";
    let mut instruction = Instruction::new(text, InstructionStyle::R2r);
    instruction.subtasks = vec![
        subtask("Walk past the café sofa.", text, (0, 1)),
        subtask("Turn left and stop at the door.", text, (1, 2)),
    ];
    Episode {
        episode_id: "ep-1".into(),
        trajectory_id: "7".into(),
        scene_id: "gvln/house_42".into(),
        house_seed: Some(42),
        house_storeys: Some(1),
        split: "val_unseen".into(),
        start_position_m: [1.0, 2.0, 0.5],
        start_heading_rad: 0.3,
        goal_position_m: [4.25, -1.5, 0.0],
        goal_radius_m: 3.0,
        reference_path_m: vec![[1.0, 2.0, 0.0], [3.0, 2.0, 0.0], [4.25, -1.5, 0.0]],
        geodesic_distance_m: Some(6.1),
        instruction,
    }
}

fn invalid_message(e: &Episode) -> String {
    match e.validate() {
        Err(crate::EnvError::Invalid(m)) => m,
        other => panic!("expected Invalid, got {other:?}"),
    }
}

#[test]
fn sample_episode_validates_and_unicode_ranges_are_char_indices() {
    let e = sample_episode();
    e.validate().unwrap();
    // "café" makes byte and char offsets differ for the second subtask
    let s = &e.instruction.subtasks[1];
    assert_eq!(s.char_start, 25);
    assert_ne!(e.instruction.text.find("Turn").unwrap(), s.char_start);
}

#[test]
fn validate_names_the_offending_field() {
    type Mutation = Box<dyn Fn(&mut Episode)>;
    let cases: Vec<(Mutation, &str)> = vec![
        (Box::new(|e| e.start_position_m[1] = f32::NAN), "start_position_m"),
        (Box::new(|e| e.start_heading_rad = f32::INFINITY), "start_heading_rad"),
        (Box::new(|e| e.goal_radius_m = -1.0), "goal_radius_m"),
        (
            Box::new(|e| e.geodesic_distance_m = Some(f32::NAN)),
            "geodesic_distance_m",
        ),
        (
            Box::new(|e| e.reference_path_m[2][0] = f32::INFINITY),
            "reference_path_m[2]",
        ),
        (Box::new(|e| e.reference_path_m.clear()), "reference_path_m"),
        (Box::new(|e| e.scene_id.clear()), "scene_id"),
        (
            Box::new(|e| e.instruction.subtasks[0].text = "Walk past the cafe sofa.".into()),
            "subtasks[0].text",
        ),
        (
            Box::new(|e| e.instruction.subtasks[1].char_end = 500),
            "subtasks[1].char_start..char_end",
        ),
        (
            Box::new(|e| e.instruction.subtasks[1].checklist.truncate(1)),
            "subtasks[1].checklist",
        ),
        (
            Box::new(|e| e.instruction.subtasks[1].checklist[1] = " ".into()),
            "subtasks[1].checklist[1]",
        ),
        (
            Box::new(|e| e.instruction.subtasks[0].waypoint_start = 1),
            "subtasks[0].waypoint_start",
        ),
        (
            Box::new(|e| e.instruction.subtasks[1].waypoint_end = 3),
            "subtasks[1].waypoint_start..=waypoint_end",
        ),
        (
            Box::new(|e| e.instruction.subtasks[1].waypoint_end = 1),
            "subtasks[1].waypoint_end",
        ),
        (
            Box::new(|e| {
                e.instruction.subtasks[0].waypoint_end = 0;
                e.instruction.subtasks[1].waypoint_start = 2;
            }),
            "subtasks[1].waypoint_start",
        ),
        (
            Box::new(|e| {
                let s = e.instruction.subtasks.remove(0);
                e.instruction.subtasks.push(s);
            }),
            "subtasks[0].waypoint_start",
        ),
    ];
    for (i, (mutate, field)) in cases.iter().enumerate() {
        let mut e = sample_episode();
        mutate(&mut e);
        let m = invalid_message(&e);
        assert!(
            m.contains(field) && m.contains("ep-1"),
            "case {i}: {m:?} should name {field:?}"
        );
    }
    // overlapping text ranges (reordered texts with valid waypoints)
    let mut e = sample_episode();
    let text = e.instruction.text.clone();
    e.instruction.subtasks[1] = subtask("sofa. Turn left and stop at the door.", &text, (1, 2));
    assert!(invalid_message(&e).contains("subtasks[1].char_start"));
    // sharing a boundary waypoint or starting right after it are both contiguous
    let mut e = sample_episode();
    e.instruction.subtasks[1].waypoint_start = 2;
    e.validate().unwrap();
}

fn sample_set() -> EpisodeSet {
    let a = sample_episode();
    let mut b = sample_episode();
    b.episode_id = "ep-2".into();
    b.trajectory_id = String::new();
    b.house_seed = None;
    b.start_heading_rad = -2.9;
    b.geodesic_distance_m = None;
    b.instruction = Instruction::new("Go up the stairs, then wait by the plant.", InstructionStyle::Rxr);
    b.instruction.instruction_id = Some("1234".into());
    b.instruction.language = Some("en-IN".into());
    let mut set = EpisodeSet {
        episodes: vec![a, b],
        ..Default::default()
    };
    let vocab = Vocabulary::build(set.episodes.iter().map(|e| e.instruction.text.as_str()));
    set.tokenize(&vocab);
    set.ground_truth.insert(
        "ep-1".into(),
        GroundTruth {
            locations_m: vec![[1.0, 2.0, 0.0], [1.25, 2.0, 0.0]],
            actions: vec![1, 0],
        },
    );
    set.ground_truth.insert(
        "ep-2".into(),
        GroundTruth {
            locations_m: vec![[0.0, 0.0, 0.0]],
            actions: vec![],
        },
    );
    set
}

fn same_heading(a: f32, b: f32) -> bool {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    d < 1e-5 || std::f32::consts::TAU - d < 1e-5
}

#[test]
fn round_trip_ours() {
    let set = sample_set();
    assert!(set.episodes[0].instruction.tokens.len() > 5);
    let dir = tmp_dir("roundtrip");
    let (ep, gt) = set.save(&dir, "val_unseen").unwrap();
    assert_eq!(ep, dir.join("val_unseen.json.gz"));
    assert_eq!(gt, Some(dir.join("val_unseen_gt.json.gz")));
    let back = EpisodeSet::load_split(&dir, "val_unseen").unwrap();
    assert_eq!(back.word_list, set.word_list);
    assert_eq!(back.ground_truth, set.ground_truth);
    assert_eq!(back.episodes.len(), 2);
    for (a, b) in set.episodes.iter().zip(&back.episodes) {
        assert!(
            same_heading(a.start_heading_rad, b.start_heading_rad),
            "{} vs {}",
            a.start_heading_rad,
            b.start_heading_rad
        );
        let mut b = b.clone();
        b.start_heading_rad = a.start_heading_rad;
        assert_eq!(a, &b);
    }
}

/// `gvln eval --episodes-file` reads the ground truth VLN-CE keeps beside the episode file, and says
/// when there is none.
#[test]
fn ground_truth_is_found_beside_the_episode_file() {
    let set = sample_set();
    assert!(!set.ground_truth.is_empty());
    let dir = tmp_dir("beside");
    let (ep, gt) = set.save(&dir, "val_unseen").unwrap();
    let gt = gt.unwrap();
    let (back, found) = EpisodeSet::load_with_gt_beside(&ep).unwrap();
    assert_eq!(found.as_deref(), Some(gt.as_path()));
    assert_eq!(back.ground_truth, set.ground_truth);
    std::fs::remove_file(&gt).unwrap();
    let (back, found) = EpisodeSet::load_with_gt_beside(&ep).unwrap();
    assert!(found.is_none() && back.ground_truth.is_empty());
}

#[test]
fn written_file_is_habitat_frame_vlnce_schema() {
    let set = sample_set();
    let dir = tmp_dir("schema");
    let (ep, gt) = set.save(&dir, "val_unseen").unwrap();
    let doc = read_gz_json(&ep);
    let e0 = &doc["episodes"][0];
    // world (1, 2, 0.5) -> habitat (x, z, -y) = (1, 0.5, -2), worked by hand
    assert_eq!(e0["start_position"], serde_json::json!([1.0, 0.5, -2.0]));
    assert_eq!(e0["goals"][0]["position"], serde_json::json!([4.25, 0.0, 1.5]));
    assert_eq!(e0["goals"][0]["radius"], serde_json::json!(3.0));
    assert_eq!(e0["reference_path"][1], serde_json::json!([3.0, 0.0, -2.0]));
    assert_eq!(e0["episode_id"], "ep-1");
    assert_eq!(e0["trajectory_id"], "7");
    assert!((e0["info"]["geodesic_distance"].as_f64().unwrap() - 6.1).abs() < 1e-6);
    assert_eq!(e0["info"]["gvln"]["house_seed"], 42);
    assert_eq!(e0["info"]["gvln"]["style"], "r2r");
    assert_eq!(e0["info"]["gvln"]["subtasks"].as_array().unwrap().len(), 2);
    // heading 0.3 about world +Z is a yaw about Habitat +Y: q = (0, sin(a/2), 0, cos(a/2)), a = 0.3 - π/2
    let a = 0.3f64 - std::f64::consts::FRAC_PI_2;
    let q: Vec<f64> = e0["start_rotation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let want = [0.0, (a / 2.0).sin(), 0.0, (a / 2.0).cos()];
    assert!(q.iter().zip(want).all(|(x, y)| (x - y).abs() < 1e-6), "{q:?}");
    // VLN-CE builds `VLNExtendedEpisode(**episode)` (attrs, kw_only): every key must be one of its fields
    let allowed = [
        "episode_id",
        "scene_id",
        "start_position",
        "start_rotation",
        "info",
        "goals",
        "start_room",
        "shortest_paths",
        "reference_path",
        "instruction",
        "trajectory_id",
    ];
    for e in doc["episodes"].as_array().unwrap() {
        for k in e.as_object().unwrap().keys() {
            assert!(allowed.contains(&k.as_str()), "VLN-CE would reject episode key {k}");
        }
    }
    // R2R-only keys: no RxR instruction fields on the R2R record; RxR fields on the RxR record
    let ins0 = e0["instruction"].as_object().unwrap();
    let mut keys: Vec<&str> = ins0.keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(keys, ["instruction_text", "instruction_tokens"]);
    assert_eq!(doc["episodes"][1]["instruction"]["language"], "en-IN");
    assert!(doc["episodes"][1].get("trajectory_id").is_none());
    assert_eq!(doc["instruction_vocab"]["word_list"][0], "<pad>");
    let g = read_gz_json(&gt.unwrap());
    assert_eq!(g["ep-1"]["locations"][1], serde_json::json!([1.25, 0.0, -2.0]));
    assert_eq!(g["ep-1"]["actions"], serde_json::json!([1, 0]));
}

const R2R_FILE: &str = r#"{"episodes": [{"episode_id": 3, "trajectory_id": 4, "scene_id": "mp3d/zsNo4HB9uLZ/zsNo4HB9uLZ.glb",
  "start_position": [1.0, 0.5, -2.0], "start_rotation": [0, 0, 0, 1],
  "info": {"geodesic_distance": 8.5},
  "goals": [{"position": [3.0, 0.5, 1.0], "radius": 3.0}],
  "reference_path": [[1.0, 0.5, -2.0], [2.0, 0.5, 0.0], [3.0, 0.5, 1.0]],
  "instruction": {"instruction_text": "Walk forward. Stop.", "instruction_tokens": [2, 3, 4, 5, 4, 0, 0]}}],
  "instruction_vocab": {"word_list": ["<pad>", "<unk>", "walk", "forward", ".", "stop"], "num_vocab": 6}}"#;

const R2R_GT: &str =
    r#"{"3": {"locations": [[1.0, 0.5, -2.0], [1.0, 0.5, -1.75]], "actions": [1, 0], "forward_steps": 1}}"#;

const RXR_FILE: &str = r#"{"episodes": [{"episode_id": "11", "trajectory_id": "9", "scene_id": "mp3d/X/X.glb",
  "start_position": [-1.5, 0.25, 3.0], "start_rotation": [0.0, 0.7071067811865476, 0.0, 0.7071067811865476],
  "info": {"role": "guide"},
  "goals": [{"position": [0.0, 0.25, 0.0], "radius": 3.0}],
  "reference_path": [[-1.5, 0.25, 3.0], [0.0, 0.25, 0.0]],
  "instruction": {"instruction_id": 1234, "instruction_text": "You are facing a wall. Turn around.",
    "language": "en-US", "annotator_id": "7", "edit_distance": 0.12,
    "timed_instruction": [{"word": "You", "start_time": 0.5, "end_time": 0.7}]}}]}"#;

#[test]
fn loads_hand_written_r2r_file() {
    let dir = tmp_dir("r2r");
    let ep = dir.join("val_seen.json.gz");
    let gt = dir.join("val_seen_gt.json.gz");
    write_gz(&ep, R2R_FILE);
    write_gz(&gt, R2R_GT);
    let set = EpisodeSet::load(&ep, Some(&gt)).unwrap();
    let e = &set.episodes[0];
    assert_eq!(e.episode_id, "3");
    assert_eq!(e.trajectory_id, "4");
    // Habitat (1, 0.5, -2) -> world (1, 2, 0.5), by hand
    assert_eq!(e.start_position_m, [1.0, 2.0, 0.5]);
    assert_eq!(e.goal_position_m, [3.0, -1.0, 0.5]);
    assert_eq!(e.reference_path_m[1], [2.0, 0.0, 0.5]);
    // identity rotation faces Habitat -Z = world +Y: heading +90°
    assert!((e.start_heading_rad - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    assert_eq!(e.house_seed, None);
    assert_eq!(e.split, "val_seen");
    assert_eq!(e.geodesic_distance_m, Some(8.5));
    assert_eq!(e.instruction.style, InstructionStyle::R2r);
    assert!(e.instruction.subtasks.is_empty());
    assert_eq!(e.instruction.tokens, [2, 3, 4, 5, 4, 0, 0]);
    assert_eq!(set.vocabulary().unwrap().encode(&e.instruction.text), [2, 3, 4, 5, 4]);
    let g = &set.ground_truth["3"];
    assert_eq!(g.locations_m[1], [1.0, 1.75, 0.5]);
    assert_eq!(g.actions, [1, 0]);
}

#[test]
fn loads_hand_written_rxr_file_plain_or_gzipped() {
    let dir = tmp_dir("rxr");
    let gz = dir.join("val_unseen_guide.json.gz");
    write_gz(&gz, RXR_FILE);
    let plain = dir.join("val_unseen_guide.json");
    std::fs::write(&plain, RXR_FILE).unwrap();
    for path in [gz, plain] {
        let set = EpisodeSet::load(&path, None).unwrap();
        assert!(set.word_list.is_empty());
        let e = &set.episodes[0];
        assert_eq!(e.start_position_m, [-1.5, -3.0, 0.25]);
        // q = 90° about Habitat +Y turns forward -Z into -X = world -X: heading π
        assert!(
            same_heading(e.start_heading_rad, std::f32::consts::PI),
            "{}",
            e.start_heading_rad
        );
        assert_eq!(e.instruction.style, InstructionStyle::Rxr);
        assert_eq!(e.instruction.instruction_id.as_deref(), Some("1234"));
        assert_eq!(e.instruction.language.as_deref(), Some("en-US"));
        assert!(e.instruction.tokens.is_empty());
        assert_eq!(e.geodesic_distance_m, None);
        assert_eq!(e.split, "val_unseen_guide");
    }
}

fn load_err(text: &str) -> String {
    let dir = tmp_dir("bad");
    let p = dir.join("x.json.gz");
    write_gz(&p, text);
    match EpisodeSet::load(&p, None) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("loaded bad input {text}"),
    }
}

#[test]
fn bad_input_errors_name_episode_and_field() {
    let two = format!(
        r#"{{"episodes": [{0}, {1}], "instruction_vocab": {{"word_list": ["<pad>", "<unk>"]}}}}"#,
        r#"{"episode_id": 1, "scene_id": "s", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1],
           "goals": [{"position": [1, 0, 0], "radius": 3}], "reference_path": [[0, 0, 0]],
           "instruction": {"instruction_text": "go"}}"#,
        "EP2"
    );
    let ep2 = |body: &str| two.replace("EP2", body);
    let ok2 = r#"{"episode_id": 2, "scene_id": "s", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1],
           "goals": [{"position": [1, 0, 0], "radius": 3}], "reference_path": [[0, 0, 0]],
           "instruction": {"instruction_text": "go"}}"#;
    let m = load_err(&ep2(
        &ok2.replace("[0, 0, 0], \"start_rotation\"", "[0, 0], \"start_rotation\"")
    ));
    assert!(m.contains("episodes[1].start_position"), "{m}");
    let m = load_err(&ep2(&ok2.replace("[0, 0, 0, 1]", "[0, 0, 0, 2]")));
    assert!(m.contains("episodes[1]") && m.contains("start_rotation"), "{m}");
    let m = load_err(&ep2(&ok2.replace(r#"[{"position": [1, 0, 0], "radius": 3}]"#, "[]")));
    assert!(m.contains("episodes[1]") && m.contains("goals"), "{m}");
    let m = load_err(&ep2(
        &ok2.replace(r#""instruction_text": "go""#, r#""instruction_text": 5"#)
    ));
    assert!(m.contains("episodes[1].instruction.instruction_text"), "{m}");
    let m = load_err(&ep2(&ok2.replace("\"episode_id\": 2", "\"episode_id\": 1")));
    assert!(m.contains("episodes[1]") && m.contains("duplicate"), "{m}");
    let m = load_err(&ep2(&ok2.replace(
        r#""instruction_text": "go""#,
        r#""instruction_text": "go", "instruction_tokens": [7]"#,
    )));
    assert!(m.contains("episodes[1]") && m.contains("instruction.tokens[0]"), "{m}");
    let m = load_err(&ep2(&ok2.replace(
        "\"reference_path\"",
        r#""info": {"gvln": {"format": 1, "bogus": 1}}, "reference_path""#,
    )));
    assert!(m.contains("episodes[1].info.gvln"), "{m}");
    // the unmodified document loads
    let dir = tmp_dir("good");
    let p = dir.join("x.json.gz");
    write_gz(&p, &ep2(ok2));
    assert_eq!(EpisodeSet::load(&p, None).unwrap().episodes.len(), 2);
}

#[test]
fn truncated_gzip_names_the_episode_being_read() {
    let set = sample_set();
    let dir = tmp_dir("trunc");
    let (ep, _) = set.save(&dir, "val_unseen").unwrap();
    let bytes = std::fs::read(&ep).unwrap();
    // cut the compressed stream in the middle: the decoder fails while the parser is inside the episodes
    std::fs::write(&ep, &bytes[..bytes.len() / 2]).unwrap();
    let m = EpisodeSet::load(&ep, None).unwrap_err().to_string();
    assert!(m.contains("val_unseen.json.gz") && m.contains("episodes["), "{m}");
    let m = EpisodeSet::load(&dir.join("missing.json.gz"), None)
        .unwrap_err()
        .to_string();
    assert!(m.contains("missing.json.gz"), "{m}");
}

#[test]
fn save_rejects_invalid_sets() {
    let dir = tmp_dir("save-bad");
    let set = sample_set();
    let m = set.save(&dir, "train").unwrap_err().to_string();
    assert!(m.contains("episodes[0]") && m.contains("split"), "{m}");
    let mut bad = sample_set();
    bad.episodes[1].goal_position_m[0] = f32::NAN;
    let m = bad.save(&dir, "val_unseen").unwrap_err().to_string();
    assert!(m.contains("episodes[1]") && m.contains("goal_position_m"), "{m}");
    let mut bad = sample_set();
    bad.ground_truth.get_mut("ep-1").unwrap().locations_m[0][2] = f32::INFINITY;
    assert!(bad.save(&dir, "val_unseen").unwrap_err().to_string().contains("ep-1"));
    let mut bad = sample_set();
    bad.ground_truth.get_mut("ep-2").unwrap().locations_m.clear();
    let m = bad.save(&dir, "val_unseen").unwrap_err().to_string();
    assert!(m.contains("ep-2") && m.contains("`locations` is empty"), "{m}");
}

/// A `_gt` file that misses an episode, or holds an empty trajectory, is refused on load: nDTW would
/// otherwise fall back to the sparse reference path for that episode alone, without a word.
#[test]
fn ground_truth_files_cover_every_episode() {
    let dir = tmp_dir("gt-cover");
    let (ep, gt) = sample_set().save(&dir, "val_unseen").unwrap();
    let gt = gt.unwrap();
    assert_eq!(EpisodeSet::load(&ep, Some(&gt)).unwrap().ground_truth.len(), 2);
    let full = read_gz_json(&gt);
    let mut partial = full.clone();
    partial.as_object_mut().unwrap().remove("ep-2");
    write_gz(&gt, &partial.to_string());
    // the errors name the ground-truth file, where the fault is
    let gt_name = gt.display().to_string();
    let m = EpisodeSet::load(&ep, Some(&gt)).unwrap_err().to_string();
    assert!(
        m.contains("has no entry for episodes[1] (`ep-2`)") && m.contains(&gt_name),
        "{m}"
    );
    // an empty file is not "no ground truth": it misses every episode
    write_gz(&gt, "{}");
    let m = EpisodeSet::load(&ep, Some(&gt)).unwrap_err().to_string();
    assert!(
        m.contains("has no entry for episodes[0] (`ep-1`)") && m.contains(&gt_name),
        "{m}"
    );
    let mut empty = full.clone();
    empty["ep-1"]["locations"] = serde_json::json!([]);
    write_gz(&gt, &empty.to_string());
    let m = EpisodeSet::load(&ep, Some(&gt)).unwrap_err().to_string();
    assert!(
        m.contains("ground truth `ep-1`") && m.contains("`locations` is empty") && m.contains(&gt_name),
        "{m}"
    );
    // entries for episodes the file does not hold are allowed (a subset of a split's episodes)
    let mut extra = full.clone();
    extra["ep-9"] = full["ep-1"].clone();
    write_gz(&gt, &extra.to_string());
    assert_eq!(EpisodeSet::load(&ep, Some(&gt)).unwrap().ground_truth.len(), 3);
    // no ground truth at all is still a valid set (nDTW then uses every episode's reference path)
    assert!(EpisodeSet::load(&ep, None).unwrap().ground_truth.is_empty());
    // and saving one writes no `_gt` file, removing the stale one, so it loads back beside nothing
    let mut bare = sample_set();
    bare.ground_truth.clear();
    assert_eq!(bare.save(&dir, "val_unseen").unwrap(), (ep.clone(), None));
    assert!(!gt.exists());
    let (back, found) = EpisodeSet::load_with_gt_beside(&ep).unwrap();
    assert!(found.is_none() && back.ground_truth.is_empty() && back.episodes.len() == 2);
}
