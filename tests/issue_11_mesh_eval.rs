//! `gvln eval --episodes-file FILE.json.gz --scene-dir DIR` (issue 11): VLN-CE episode files
//! whose `scene_id`s name mesh files. Independent truth: the same episodes on the generated
//! houses themselves. Episodes are written in VLN-CE's format (Habitat frame) with their scenes
//! replaced by our own `scene.glb` exports under `mp3d/{name}/{name}.glb`, and a start height
//! of 0.3 m (a scan's floor is rarely at 0), which the loader must take as the floor.

mod common;

use std::process::Command;

use gvln_env::episode::InstructionStyle;
use gvln_env::task::Split;
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator};

fn gvln(args: &[&str]) -> String {
    common::gvln_stdout(args)
}

fn summary(dir: &std::path::Path, file: &std::path::Path, scene_dir: Option<&std::path::Path>) -> serde_json::Value {
    let json = dir.join(format!("summary-{}.json", scene_dir.is_some()));
    let mut args = vec![
        "eval",
        "--policy",
        "shortest-path",
        "--episodes-file",
        file.to_str().unwrap(),
        "--quiet",
        "--json",
        json.to_str().unwrap(),
    ];
    if let Some(d) = scene_dir {
        args.extend(["--scene-dir", d.to_str().unwrap()]);
    }
    gvln(&args);
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

#[test]
fn vlnce_episodes_on_mesh_scenes_score_like_on_the_generated_houses() {
    let dir = std::env::temp_dir().join(format!("gvln-issue11-eval-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = EpisodeGenConfig::default();
    let house_spec = cfg.house.clone();
    let set = EpisodeGenerator::new(cfg)
        .unwrap()
        .generate(Split::ValUnseen, 4, InstructionStyle::R2r, 3)
        .unwrap();
    let (houses, meshes) = (dir.join("houses"), dir.join("meshes"));
    set.save(&houses, "val_unseen").unwrap();
    let mut on_meshes = set.clone();
    let scenes = dir.join("scene_datasets");
    for ep in &mut on_meshes.episodes {
        let seed = ep.house_seed.take().unwrap();
        let name = format!("house{seed}");
        let file = scenes.join("mp3d").join(&name).join(format!("{name}.glb"));
        if !file.is_file() {
            let scene = gvln_scenes::HouseGenerator::new(house_spec.clone())
                .unwrap()
                .generate(seed)
                .unwrap();
            std::fs::create_dir_all(file.parent().unwrap()).unwrap();
            // the scan's floor 0.3 m up: the loader shifts it back by the start height
            let mut glb_scene = scene.clone();
            for o in &mut glb_scene.objects {
                for p in &mut o.parts {
                    p.center_m[2] += 0.3;
                }
            }
            std::fs::write(&file, gvln_scenes::to_glb(&glb_scene)).unwrap();
        }
        ep.scene_id = format!("mp3d/{name}/{name}.glb");
        ep.start_position_m[2] += 0.3;
        ep.goal_position_m[2] += 0.3;
    }
    on_meshes.save(&meshes, "val_unseen").unwrap();
    let a = summary(&dir, &houses.join("val_unseen.json.gz"), None);
    let b = summary(&dir, &meshes.join("val_unseen.json.gz"), Some(&scenes));
    assert_eq!(a["episodes"], 4);
    assert_eq!(b["episodes"], 4);
    for k in ["SR", "SPL", "NE", "TL"] {
        let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
        assert!((x - y).abs() <= 0.02 * (1.0 + x.abs()), "{k}: houses {x} vs meshes {y}");
    }
    assert!(a["SR"].as_f64().unwrap() > 0.5);
    // a scene that is not in the directory is a clear error
    let out = Command::new(env!("CARGO_BIN_EXE_gvln"))
        .args([
            "eval",
            "--policy",
            "shortest-path",
            "--episodes-file",
            meshes.join("val_unseen.json.gz").to_str().unwrap(),
            "--quiet",
            "--scene-dir",
            dir.join("nowhere").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mp3d/house"), "{err}");
    // both places looked in are named, and the "invalid input" prefix is not repeated inside
    assert!(
        err.contains("nowhere/mp3d/house") && err.contains(": no file "),
        "{err}"
    );
    assert_eq!(err.matches("invalid input").count(), 1, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
