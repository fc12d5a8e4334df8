//! A textured mesh written by a Python mesh library (`trimesh` + Pillow), imported and rendered:
//! each quadrant of a quad shows its texel. Runs the Python script only where `trimesh` and
//! Pillow import (interpreter: `$GVLN_TEST_PYTHON`, else the CI venv `.venv-ci/bin/python` at the
//! workspace root when it exists (scripts/test-python.sh installs both there), else `python3`);
//! skips with a note otherwise.

use gvln_scenes::{import_gltf, ImportOptions, UpAxis};
use gvln_sim::math::{Mat3, Pose, Rot3, Vec3};
use gvln_sim::render::{CameraSpec, RenderScratch, Renderer, RgbdTarget};

/// Writes `argv[1]`: the 2 m square x = 2 (|y|, |z| <= 1) facing -x, UVs in trimesh's
/// (OpenGL, bottom-up v) convention over a 2x2 image: top row red, green; bottom row blue, white.
const SCRIPT: &str = r#"
import sys
import numpy as np
import trimesh
from PIL import Image
img = Image.new("RGB", (2, 2))
img.putpixel((0, 0), (255, 0, 0)); img.putpixel((1, 0), (0, 255, 0))
img.putpixel((0, 1), (0, 0, 255)); img.putpixel((1, 1), (255, 255, 255))
v = np.array([[2, 1, -1], [2, -1, -1], [2, -1, 1], [2, 1, 1]], dtype=float)
f = np.array([[0, 1, 2], [0, 2, 3]])
uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
m = trimesh.Trimesh(v, f, visual=trimesh.visual.TextureVisuals(uv=uv, image=img), process=False)
m.export(sys.argv[1])
"#;

#[test]
fn a_trimesh_textured_glb_renders_its_texels() {
    let venv = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv-ci/bin/python");
    let python = std::env::var("GVLN_TEST_PYTHON").unwrap_or_else(|_| {
        if venv.exists() {
            venv.display().to_string()
        } else {
            "python3".into()
        }
    });
    let have = std::process::Command::new(&python)
        .args(["-c", "import trimesh, PIL, numpy"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !have {
        // An interpreter named on purpose (scripts/test-python.sh does, after installing trimesh)
        // must be able to run the test; only the fallback interpreters may skip it.
        assert!(
            std::env::var_os("GVLN_TEST_PYTHON").is_none(),
            "GVLN_TEST_PYTHON={python} cannot import trimesh, PIL and numpy"
        );
        eprintln!("skipped: {python} cannot import trimesh, PIL and numpy");
        return;
    }
    let dir = std::env::temp_dir().join(format!("gvln-trimesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("quad.glb");
    let out = std::process::Command::new(&python)
        .args(["-c", SCRIPT])
        .arg(&path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // trimesh writes the coordinates as given: keep them (Z up)
    let scene = import_gltf(
        &path,
        &ImportOptions {
            up_axis: UpAxis::Z,
            ..Default::default()
        },
    )
    .unwrap();
    let Some(m) = scene.meshes.first() else {
        panic!("no mesh")
    };
    let tex = m.texture.as_ref().expect("the base-colour texture is kept");
    assert_eq!((tex.width_px, tex.height_px), (2, 2));
    assert_eq!(m.uvs.len(), m.positions_m.len());

    // camera at the origin looking along +x: image right = world -y, image down = world -z
    let cam = CameraSpec::from_hfov(64, 64, 50f32.to_radians(), 0.05, 20.0).unwrap();
    let pose = Pose::from_parts(
        Vec3::ZERO,
        Rot3::from_mat3(&Mat3::from_cols(-Vec3::Y, -Vec3::Z, Vec3::X)),
    );
    let (mut rgb, mut depth, mut id) = (vec![0u8; 64 * 64 * 3], vec![0f32; 64 * 64], vec![0u16; 64 * 64]);
    let mut target = RgbdTarget::new(&mut rgb, &mut depth, &mut id, 64, 64).unwrap();
    Renderer::new(&scene)
        .render(&cam, &pose, &mut target, &mut RenderScratch::default())
        .unwrap();
    assert!(depth.iter().all(|d| (d - 2.0).abs() < 1e-4), "the quad fills the view");
    // the lit colour is the texel times one light factor: the channels that are zero stay zero
    let px = |x: usize, y: usize| {
        let i = 3 * (y * 64 + x);
        [rgb[i], rgb[i + 1], rgb[i + 2]]
    };
    for (x, y, want) in [
        (16, 16, [1, 0, 0]),
        (48, 16, [0, 1, 0]),
        (16, 48, [0, 0, 1]),
        (48, 48, [1, 1, 1]),
    ] {
        let c = px(x, y);
        for k in 0..3 {
            assert_eq!(
                c[k] > 0,
                want[k] == 1,
                "pixel ({x}, {y}) = {c:?}, want the texel {want:?}"
            );
        }
        if want == [1, 1, 1] {
            assert!(c[0] == c[1] && c[1] == c[2] && c[0] > 100, "{c:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
