//! `gvln render --scene scene.glb` end to end: the glb `gvln house` writes renders like the
//! house's scene.json from the same pose, and a map.png of the mesh scene is written (issue 11).

mod common;

fn gvln(args: &[&str]) -> String {
    common::gvln_stdout(args)
}

/// The u16 payload of an .npy file we wrote (header length at bytes 8..10, format 1.0).
fn npy_u16(path: &std::path::Path) -> Vec<u16> {
    let b = std::fs::read(path).unwrap();
    let header = u16::from_le_bytes([b[8], b[9]]) as usize;
    b[10 + header..]
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect()
}

#[test]
fn glb_of_a_house_renders_like_its_scene_json() {
    let dir = std::env::temp_dir().join(format!("gvln-mesh-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let house = dir.join("house");
    gvln(&["house", "--seed", "5", "--out", house.to_str().unwrap()]);
    let (a, b) = (dir.join("json"), dir.join("glb"));
    let line = gvln(&[
        "render",
        "--scene",
        house.join("scene.json").to_str().unwrap(),
        "--seed",
        "5",
        "--npy",
        "--out",
        a.to_str().unwrap(),
    ]);
    // "WxH view from (x, y, yaw deg): ..."
    let inner = line
        .split("view from (")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .unwrap();
    let pose: Vec<String> = inner
        .split(", ")
        .map(|s| s.trim_end_matches(" deg").to_string())
        .collect();
    let pose = pose.join(",");
    gvln(&[
        "render",
        "--scene",
        house.join("scene.json").to_str().unwrap(),
        "--pose",
        &pose,
        "--npy",
        "--out",
        a.to_str().unwrap(),
    ]);
    gvln(&[
        "render",
        "--scene",
        house.join("scene.glb").to_str().unwrap(),
        "--pose",
        &pose,
        "--npy",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert!(b.join("map.png").is_file() && b.join("rgb.png").is_file());
    let (ia, ib) = (npy_u16(&a.join("instance.npy")), npy_u16(&b.join("instance.npy")));
    assert_eq!(ia.len(), ib.len());
    let same = ia.iter().zip(&ib).filter(|(x, y)| x == y).count();
    assert!(same as f64 >= 0.995 * ia.len() as f64, "{same}/{}", ia.len());
    assert!(ia.iter().any(|&i| i != 0));
    let _ = std::fs::remove_dir_all(&dir);
}
