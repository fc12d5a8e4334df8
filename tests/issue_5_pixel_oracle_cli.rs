//! Issue 5 (grounded decisions): `gvln eval --policy pixel-oracle` runs the whole
//! parse -> execute -> measure pipeline from the command line, `--depth-noise none,d435` compares
//! both conditions on the same episodes, and misuse of the new flags is a clear error.

use std::process::Command;

fn gvln(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gvln"))
        .args(args)
        .output()
        .expect("run gvln")
}

#[test]
fn pixel_oracle_side_by_side_depth_noise_table() {
    let dir = std::env::temp_dir().join(format!("gvln-issue5-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("summary.json");
    let out = gvln(&[
        "eval",
        "--policy",
        "pixel-oracle",
        "--episodes",
        "3",
        "--quiet",
        "--depth-noise",
        "none,d435",
        "--max-sr-drop",
        "1.0",
        "--json",
        json.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("depth noise none") && stdout.contains("depth noise d435"),
        "{stdout}"
    );
    assert!(
        stdout.contains("ΔSR") && stdout.contains("decisions per episode"),
        "{stdout}"
    );
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let (a, b) = (&v["conditions"]["none"], &v["conditions"]["d435"]);
    assert_eq!(a["policy"], "pixel-oracle");
    assert_eq!((a["episodes"].as_u64(), b["episodes"].as_u64()), (Some(3), Some(3)));
    // the reported drop is the difference of the two SRs, recomputed here
    let drop = a["SR"].as_f64().unwrap() - b["SR"].as_f64().unwrap();
    assert!((v["sr_drop"].as_f64().unwrap() - drop).abs() < 1e-12);
    // decisions are VLM calls: at least one per episode, fewer than primitive steps
    let (d, s) = (a["decisions"].as_f64().unwrap(), a["steps"].as_f64().unwrap());
    assert!(d >= 1.0 && d < s, "decisions {d} steps {s}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn new_flags_reject_bad_values() {
    for (args, needle) in [
        (vec!["eval", "--policy", "pixel_oracle"], "pixel-oracle"),
        (vec!["eval", "--pose", "rtabmap"], "noisy_odometry"),
        (vec!["eval", "--max-sr-drop", "0.05"], "two --depth-noise"),
        (vec!["eval", "--depth-noise", "none,kinect"], "d435"),
        (
            vec!["eval", "--depth-noise", "none,d435", "--max-sr-drop", "5"],
            "[0, 1]",
        ),
    ] {
        let out = gvln(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
