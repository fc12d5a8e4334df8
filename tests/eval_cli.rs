//! `gvln eval` end to end: the summary has the documented keys, and the per-episode JSON lines
//! carry enough to recompute the metrics independently (issue 4).

mod common;

use std::process::Command;

fn gvln(args: &[&str]) -> std::process::Output {
    common::run_gvln(args)
}

#[test]
fn eval_summary_and_episode_lines_are_consistent() {
    let dir = std::env::temp_dir().join(format!("gvln-eval-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (json, lines, plots) = (dir.join("summary.json"), dir.join("episodes.jsonl"), dir.join("plots"));
    let out = gvln(&[
        "eval",
        "--policy",
        "shortest-path",
        "--split",
        "val_unseen",
        "--episodes",
        "6",
        "--seed",
        "0",
        "--quiet",
        "--json",
        json.to_str().unwrap(),
        "--episodes-out",
        lines.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
    ]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("NE") && table.contains("SPL") && table.contains("nDTW"),
        "{table}"
    );

    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for key in [
        "policy",
        "episodes",
        "NE",
        "OS",
        "SR",
        "SPL",
        "nDTW",
        "SDTW",
        "TL",
        "collisions",
        "steps",
        "decisions",
        "seconds",
    ] {
        assert!(summary.get(key).is_some(), "summary lacks {key}: {summary}");
    }
    assert_eq!(summary["policy"], "shortest-path");
    assert_eq!(summary["episodes"], 6);
    for rate in ["OS", "SR", "SPL", "nDTW", "SDTW"] {
        let v = summary[rate].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&v), "{rate} = {v}");
    }

    let records: Vec<serde_json::Value> = std::fs::read_to_string(&lines)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), 6);
    let (mut sr, mut tl_sum) = (0.0, 0.0);
    for r in &records {
        for key in [
            "episode_id",
            "success",
            "stop_called",
            "d0_m",
            "ne_m",
            "positions_m",
            "reference_locations_m",
        ] {
            assert!(r.get(key).is_some(), "record lacks {key}");
        }
        // recompute TL and SPL from the positions, independently of the evaluator
        let pos: Vec<[f64; 3]> = serde_json::from_value(r["positions_m"].clone()).unwrap();
        let tl: f64 = pos
            .windows(2)
            .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
            .sum();
        assert!(
            (tl - r["tl_m"].as_f64().unwrap()).abs() < 1e-3,
            "TL {tl} vs {}",
            r["tl_m"]
        );
        let success = r["success"].as_bool().unwrap();
        let d0 = r["d0_m"].as_f64().unwrap();
        let spl = if success { d0 / d0.max(tl) } else { 0.0 };
        assert!(
            (spl - r["spl"].as_f64().unwrap()).abs() < 1e-3,
            "SPL {spl} vs {}",
            r["spl"]
        );
        // success = STOP called and final geodesic < 3 m
        assert_eq!(
            success,
            r["stop_called"].as_bool().unwrap() && r["ne_m"].as_f64().unwrap() < 3.0
        );
        sr += success as u8 as f64;
        tl_sum += tl;
    }
    assert!((summary["SR"].as_f64().unwrap() - sr / 6.0).abs() < 1e-9);
    assert!((summary["TL"].as_f64().unwrap() - tl_sum / 6.0).abs() < 1e-3);
    assert_eq!(std::fs::read_dir(&plots).unwrap().count(), 6, "one plot per episode");
    std::fs::remove_dir_all(&dir).ok();
}

/// `gvln eval --policy http --endpoint URL --model m` and `extra`.
fn http_eval(endpoint: &'static str, extra: &[&'static str]) -> Vec<&'static str> {
    let mut args = vec!["eval", "--policy", "http", "--endpoint", endpoint, "--model", "m"];
    args.extend_from_slice(extra);
    args
}

#[test]
fn bad_arguments_are_clear_errors() {
    for (args, needle) in [
        (vec!["eval", "--policy", "oracle"], "shortest-path"),
        (vec!["eval", "--split", "valunseen"], "val_unseen"),
        (vec!["eval", "--depth-noise", "kinect"], "d435"),
        (vec!["eval", "--task", "r2r"], "r2r_ce"),
        // counts no split can hold are errors, not allocation panics
        (
            vec!["eval", "--episodes", "18446744073709551615"],
            "episodes asked of split",
        ),
        (
            vec![
                "episodes",
                "--count",
                "18446744073709551615",
                "--out",
                "x/val_unseen.json.gz",
            ],
            "episodes asked of split",
        ),
        (
            vec!["planners", "--houses", "18446744073709551615", "--pairs", "1"],
            "bench.houses",
        ),
        (
            vec!["planners", "--houses", "1", "--pairs", "18446744073709551615"],
            "bench.pairs",
        ),
        // flags that would otherwise be ignored
        (vec!["eval", "--threads", "0"], "at least 1"),
        // a mistyped thread count fails at once instead of creating threads for minutes
        (vec!["eval", "--threads", "100000"], "at most 1024"),
        (vec!["eval", "--episodes", "0"], "at least 1"),
        (vec!["eval", "--episodes", "-1"], "at least 1"),
        (vec!["data", "build", "--episodes", "0", "--out", "x"], "at least 1"),
        (
            vec!["episodes", "--count", "0", "--out", "x/val_unseen.json.gz"],
            "at least 1",
        ),
        (vec!["planners", "--houses", "0"], "at least 1"),
        (
            vec!["episodes", "--count", "1", "--out", "x/test.json.gz"],
            "must be named val_unseen.json.gz",
        ),
        (vec!["eval", "--policy", "shortest-path", "--video", "v"], "--video"),
        (vec!["eval", "--depth-noise", "none,none"], "twice"),
        (vec!["eval", "--cross-floor-fraction", "0.7"], "--storeys 2"),
        (vec!["episodes", "--cross-floor-fraction", "0.7"], "--storeys 2"),
        (vec!["render", "--mesh-up", "z"], "mesh file"),
        (vec!["planners", "--plot-cases", "0"], "--plots"),
        (
            vec!["planners", "--plots", "p", "--plot-cases", "0,0"],
            "lists case 0 twice",
        ),
        (vec!["planners", "--max-steps", "0"], "--max-steps"),
        (vec!["planners", "--planners", ""], "--planners \"\" has an empty entry"),
        (vec!["planners", "--planners", "astar,,oracle"], "has an empty entry"),
        // flags of another mode are errors, not ignored
        (vec!["eval", "--vlm-retries", "5"], "--policy http"),
        (vec!["eval", "--vlm-timeout-s", "10"], "--policy http"),
        (vec!["eval", "--scene-dir", "/tmp"], "--scene-dir resolves"),
        (
            vec![
                "data",
                "build",
                "--format",
                "sharegpt",
                "--gear-anchors",
                "5",
                "--out",
                "x",
            ],
            "--gear-anchors sizes the GEAR RL set",
        ),
        (
            vec!["data", "build", "--gear-anchors", "0", "--out", "x"],
            "empty GEAR RL set",
        ),
        // a timeout Duration cannot hold (it panicked) or rounds to zero, and unbounded retries
        (
            http_eval("http://127.0.0.1:1", &["--vlm-timeout-s", "nan"]),
            "--vlm-timeout-s: NaN s is outside",
        ),
        (
            http_eval("http://127.0.0.1:1", &["--vlm-timeout-s", "1e30"]),
            "--vlm-timeout-s: 1000000000000000000000000000000 s is outside",
        ),
        (
            http_eval("http://127.0.0.1:1", &["--vlm-timeout-s", "1e-30"]),
            "--vlm-timeout-s",
        ),
        (
            http_eval("http://127.0.0.1:1", &["--vlm-retries", "1000000"]),
            "--vlm-retries 1000000 is more than 100",
        ),
        (http_eval("http://127.0.0.1:99999", &[]), "port \"99999\""),
        // degree flags are named in degrees, not as the camera's radian fields
        (
            vec!["render", "--pitch-deg", "90"],
            "--pitch-deg 90 must be in (-90, 90) degrees",
        ),
        (vec!["eval", "--rig-pitch-deg", "90"], "--rig-pitch-deg 90 must be in"),
        (
            vec!["render", "--width", "64", "--height", "64", "--hfov-deg", "0"],
            "--hfov-deg 0 must be in (0, 180) degrees",
        ),
        (vec!["render", "--pose", "1,2,1e30"], "outside [-720, 720]"),
        (
            vec!["gear", "map", "--episode", "999999", "--out", "x"],
            "--episode 999999 is out of range",
        ),
        // negative values reach the value checks instead of clap's "unexpected argument"
        (
            vec!["render", "--rig", "vlm_ce", "--pitch-deg", "-30"],
            "--pitch-deg applies",
        ),
        (vec!["render", "--pose", "-1,2,0"], "outside the scene's bounds"),
        (
            vec!["drive", "--start", "-40,2,0", "--actions", "F"],
            "outside the scene's bounds",
        ),
        // above the roof every camera sees nothing
        (vec!["render", "--z-m", "1e30"], "the eye is outside the scene"),
        (vec!["render", "--z-m", "-5"], "the eye is outside the scene"),
        // the OS error once, not twice (it was both the message and its source)
        (
            vec!["render", "--scene", "/nonexistent/x.glb"],
            "x.glb: No such file or directory (os error 2)\n",
        ),
        // outputs are checked before the run, not after it
        (
            vec!["eval", "--json", "/proc/gvln-x.json", "--episodes", "1"],
            "cannot write",
        ),
        (
            vec!["eval", "--policy", "shortest-path", "--endpoint", "http://x"],
            "--policy http",
        ),
        (
            vec!["eval", "--episodes-file", "x.json.gz", "--split", "train"],
            "--split",
        ),
        (
            vec!["data", "build", "--format", "swift,swift", "--out", "x"],
            "listed twice",
        ),
        (vec!["data", "build", "--format", "", "--out", "x"], "empty entry"),
        (vec!["render", "--rig", "vlm_ce", "--pitch-deg", "30"], "--pitch-deg"),
        (vec!["render", "--height", "10"], "--width"),
        // poses outside the house: every view would be empty
        (vec!["render", "--pose", "500,2,0"], "outside the scene's bounds"),
        (
            vec!["drive", "--start=-40,2,0", "--actions", "F"],
            "outside the scene's bounds",
        ),
        (
            vec![
                "render",
                "--rig",
                "r2r_ce",
                "--width",
                "64",
                "--height",
                "64",
                "--hfov-deg",
                "90",
            ],
            "--rig",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_gvln")).args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn episodes_command_writes_vlnce_files_that_load_back() {
    let dir = std::env::temp_dir().join(format!("gvln-episodes-cli-{}", std::process::id()));
    let out = dir.join("val_unseen.json.gz");
    gvln(&[
        "episodes",
        "--split",
        "val_unseen",
        "--style",
        "rxr",
        "--count",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    let set = gvln_env::episode::EpisodeSet::load(&out, Some(&dir.join("val_unseen_gt.json.gz"))).unwrap();
    assert_eq!(set.episodes.len(), 5);
    assert!(set
        .episodes
        .iter()
        .all(|e| !e.instruction.subtasks.is_empty() && e.house_seed.is_some()));
    // and the evaluator runs the saved file, with the ground truth beside it (nDTW against the dense
    // path): the same metrics as the set generated in memory
    let file = gvln(&[
        "eval",
        "--episodes-file",
        out.to_str().unwrap(),
        "--quiet",
        "--json",
        dir.join("f.json").to_str().unwrap(),
    ]);
    assert!(!String::from_utf8_lossy(&file.stderr).contains("no ground truth"));
    gvln(&[
        "eval",
        "--split",
        "val_unseen",
        "--style",
        "rxr",
        "--episodes",
        "5",
        "--quiet",
        "--json",
        dir.join("m.json").to_str().unwrap(),
    ]);
    let read = |n: &str| -> serde_json::Value { serde_json::from_slice(&std::fs::read(dir.join(n)).unwrap()).unwrap() };
    let (f, m) = (read("f.json"), read("m.json"));
    // (the file's quaternion heading round-trips to within float rounding, so allow a little; the
    // sparse-path fallback this guards against scored nDTW 15% against 96%)
    for k in ["nDTW", "SDTW", "SR"] {
        let (a, b) = (f[k].as_f64().unwrap(), m[k].as_f64().unwrap());
        assert!((a - b).abs() <= 0.02, "{k}: {f} vs {m}");
    }
    // without it the evaluator says what it falls back to
    std::fs::remove_file(dir.join("val_unseen_gt.json.gz")).unwrap();
    let bare = gvln(&["eval", "--episodes-file", out.to_str().unwrap(), "--quiet"]);
    assert!(String::from_utf8_lossy(&bare.stderr).contains("no ground truth"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn video_writes_one_animated_gif_per_episode() {
    let dir = std::env::temp_dir().join(format!("gvln-video-cli-{}", std::process::id()));
    gvln(&[
        "eval",
        "--policy",
        "pixel-oracle",
        "--episodes",
        "1",
        "--quiet",
        "--video",
        dir.to_str().unwrap(),
    ]);
    let gifs: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(gifs.len(), 1, "{gifs:?}");
    let bytes = std::fs::read(&gifs[0]).unwrap();
    assert!(bytes.starts_with(b"GIF89a"), "not a GIF");
    // more than one frame: the graphic-control extension introduces each frame
    assert!(bytes.windows(2).filter(|w| w == &[0x21, 0xF9]).count() >= 2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn gear_map_draws_the_reward_map_over_the_stitched_view() {
    let dir = std::env::temp_dir().join(format!("gvln-gear-cli-{}", std::process::id()));
    let out = gvln(&["gear", "map", "--episode", "5", "--out", dir.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("valid cells of 256x68"), "{text}");
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(dir.join("gear_map.png")).unwrap(),
    ));
    let info = decoder.read_info().unwrap().info().clone();
    assert_eq!((info.width, info.height), (960, 256), "the stitched groundingvln view");
    std::fs::remove_dir_all(&dir).ok();
}

/// An episode file with no episodes is an error naming the file, not an empty summary.
#[test]
fn an_empty_episode_file_is_refused() {
    use std::io::Write;
    let dir = std::env::temp_dir().join(format!("gvln-empty-episodes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("val_unseen.json.gz");
    let mut gz = flate2::write::GzEncoder::new(std::fs::File::create(&path).unwrap(), flate2::Compression::fast());
    gz.write_all(br#"{"episodes": []}"#).unwrap();
    gz.finish().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_gvln"))
        .args(["eval", "--episodes-file", path.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("has no episodes to evaluate"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
