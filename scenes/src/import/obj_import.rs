//! Wavefront OBJ (+ MTL) import ([`import_obj`]) through the `tobj` crate.
//!
//! Each OBJ object/group (`o`/`g`) becomes one [`crate::Object`] named by it, one mesh part per
//! material used. Polygons are fan-triangulated by `tobj`. Colour: MTL `Kd` (taken as linear
//! RGB, like glTF's factor), times `v x y z r g b` vertex colours where present, and the
//! `map_Kd` texture kept with the `vt` UVs (flipped to glTF's top-down `v`) for per-pixel
//! sampling.

use std::path::Path;

use super::{
    build_scene, category_from_name, check_unit, guarded, linear_to_srgb_u8, ImportOptions, PendingObject, SceneFacts,
};
use crate::error::{Result, SceneError};
use crate::mesh_texture::MeshTexture;
use crate::scene::{Material, Pattern, Scene};
use crate::scene_mesh::SceneMesh;

/// Import an `.obj` file; an `mtllib` it names is read relative to it and must load.
pub fn import_obj(path: impl AsRef<Path>, options: &ImportOptions) -> Result<Scene> {
    let path = path.as_ref();
    let shown = path.display().to_string();
    let err = |reason: String| SceneError::Import {
        path: shown.clone(),
        reason,
    };
    if !path.is_file() {
        return Err(err("no such file".into()));
    }
    guarded(&shown, || {
        let load = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ignore_points: true,
            ignore_lines: true,
        };
        let base = path.parent().unwrap_or(Path::new("."));
        let file = std::fs::File::open(path).map_err(|e| err(format!("cannot open: {e}")))?;
        // tobj's own loader opens whatever `mtllib` names; a device such as /dev/zero would be
        // read without end, so only regular files are handed to it
        // the MTL files asked for, so a failure can name them
        let asked = std::cell::RefCell::new(Vec::<std::path::PathBuf>::new());
        let load_mtl = |mtl: &Path| {
            let full = base.join(mtl);
            asked.borrow_mut().push(full.clone());
            if !full.is_file() {
                return Err(tobj::LoadError::OpenFileFailed);
            }
            tobj::load_mtl(&full)
        };
        let (models, materials) = tobj::load_obj_buf(&mut std::io::BufReader::new(file), &load, load_mtl)
            .map_err(|e| err(format!("not a valid OBJ file: {e}{}", error_line(path, &e))))?;
        let names_mtl = std::fs::read_to_string(path)
            .map(|t| t.lines().any(|l| l.trim_start().starts_with("mtllib")))
            .unwrap_or(false);
        let materials = match materials {
            Ok(m) => m,
            Err(e) if names_mtl => {
                let files: Vec<String> = asked.borrow().iter().map(|p| p.display().to_string()).collect();
                let what = match e {
                    tobj::LoadError::OpenFileFailed => "not a readable file".to_string(),
                    e => e.to_string(),
                };
                return Err(err(format!("cannot load its MTL file {}: {what}", files.join(", "))));
            }
            Err(_) => Vec::new(),
        };
        let mut textures: Vec<Option<MeshTexture>> = Vec::with_capacity(materials.len());
        for m in &materials {
            textures.push(match &m.diffuse_texture {
                Some(file) if !file.trim().is_empty() => Some(
                    load_texture(&base.join(file.trim()))
                        .map_err(|e| err(format!("material {:?}: cannot read texture {file:?}: {e}", m.name)))?,
                ),
                _ => None,
            });
        }
        let mut objects: Vec<PendingObject> = Vec::new();
        for model in &models {
            let mesh = &model.mesh;
            let n = mesh.positions.len() / 3;
            let positions_m: Vec<[f32; 3]> = (0..n)
                .map(|v| {
                    options.to_world([
                        mesh.positions[3 * v],
                        mesh.positions[3 * v + 1],
                        mesh.positions[3 * v + 2],
                    ])
                })
                .collect();
            let mut triangles = Vec::with_capacity(mesh.indices.len() / 3);
            for t in mesh.indices.chunks_exact(3) {
                if let Some(bad) = t.iter().find(|&&i| i as usize >= n) {
                    return Err(err(format!("object {:?}: vertex index {bad} out of range", model.name)));
                }
                if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                    triangles.push([t[0], t[1], t[2]]);
                }
            }
            if triangles.is_empty() {
                continue;
            }
            let mtl = mesh.material_id.and_then(|i| materials.get(i));
            let kd = mtl.and_then(|m| m.diffuse).unwrap_or([0.8, 0.8, 0.8]);
            if let Err(v) = check_unit(&kd) {
                return Err(err(format!(
                    "material {:?}: Kd {kd:?} is outside [0, 1] (found {v})",
                    mtl.map_or("", |m| m.name.as_str())
                )));
            }
            if let Some(v) = mesh.vertex_color.chunks(3).position(|c| check_unit(c).is_err()) {
                return Err(err(format!(
                    "object {:?}: vertex colour of vertex {} is {:?}, outside [0, 1]",
                    model.name,
                    v,
                    &mesh.vertex_color[3 * v..(3 * v + 3).min(mesh.vertex_color.len())]
                )));
            }
            let material = Material::new(kd.map(linear_to_srgb_u8), Pattern::Plain);
            let tex = mesh.material_id.and_then(|i| textures.get(i)).and_then(|t| t.as_ref());
            let has_vc = mesh.vertex_color.len() == 3 * n && n > 0;
            let has_uv = mesh.texcoords.len() == 2 * n && n > 0;
            let colors_rgb = if has_vc {
                (0..n)
                    .map(|v| {
                        std::array::from_fn::<f32, 3, _>(|k| kd[k] * mesh.vertex_color[3 * v + k])
                            .map(linear_to_srgb_u8)
                    })
                    .collect()
            } else {
                Vec::new()
            };
            // OBJ's v runs bottom-up, glTF's (ours) top-down
            let (texture, uvs) = match tex {
                Some(t) if has_uv && mesh.texcoords.iter().all(|c| c.is_finite()) => (
                    Some(t.clone()),
                    (0..n)
                        .map(|v| [mesh.texcoords[2 * v], 1.0 - mesh.texcoords[2 * v + 1]])
                        .collect(),
                ),
                _ => (None, Vec::new()),
            };
            let category = category_from_name(&model.name).unwrap_or_else(|| options.default_category.clone());
            let part = (
                SceneMesh {
                    positions_m,
                    triangles,
                    colors_rgb,
                    double_sided: false,
                    uvs,
                    texture,
                },
                material,
            );
            // tobj splits an object per material: parts of one named object stay together
            match objects.last_mut() {
                Some(o) if o.category == category && !model.name.is_empty() => o.meshes.push(part),
                _ => objects.push(PendingObject {
                    category,
                    wanted_id: None,
                    room: None,
                    collides: None,
                    meshes: vec![part],
                }),
            }
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene").to_string();
        build_scene(
            &shown,
            objects,
            SceneFacts::default(),
            options.name.clone().unwrap_or(stem),
        )
    })
}

/// `" (line N: `text`)"` for the line of `path` that a per-line tobj parse error `e` comes from,
/// found by tobj's own rules for that directive (the first line breaking them is where tobj
/// stopped); `""` for errors that are not tied to one line (out-of-range indices are checked
/// when an object ends).
fn error_line(path: &Path, e: &tobj::LoadError) -> String {
    use tobj::LoadError as E;
    let Ok(bytes) = std::fs::read(path) else {
        return String::new();
    };
    let text = String::from_utf8_lossy(&bytes);
    let float = |w: &str| w.parse::<f32>().is_ok(); // tobj's `Float`
                                                    // at least n leading floats (tobj reads exactly n, then looks at what follows)
    let floats = |w: &[&str], n: usize| w.len() >= n && w[..n].iter().all(|x| float(x));
    let bad = |words: &[&str]| -> Option<E> {
        let (&first, rest) = words.split_first()?;
        match first {
            "v" if !floats(rest, 3) => Some(E::PositionParseError),
            "v" => match &rest[3..] {
                [] | [_, _, _] => None,
                [w] if !float(w) => Some(E::PositionParseError),
                [w] if w.parse::<f32>() == Ok(0.0) => Some(E::ScalingByZeroError),
                [_] => None,
                _ => Some(E::ColorParseError),
            },
            "vt" if !floats(rest, 2) => Some(E::TexcoordParseError),
            "vn" if !floats(rest, 3) => Some(E::NormalParseError),
            "f" | "l" => rest
                .iter()
                .any(|v| {
                    let parts: Vec<&str> = v.split('/').collect();
                    parts.len() > 3 || parts.iter().any(|p| !p.is_empty() && p.parse::<isize>().is_err())
                })
                .then_some(E::FaceParseError),
            _ => None,
        }
    };
    for (i, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if bad(&words).as_ref() == Some(e) {
            let shown: String = line.trim().chars().take(80).collect();
            return format!(" (line {}: `{shown}`)", i + 1);
        }
    }
    String::new()
}

fn load_texture(path: &Path) -> std::result::Result<MeshTexture, String> {
    if !path.is_file() {
        return Err(format!("{} is not a regular file", path.display()));
    }
    let img = image::open(path).map_err(|e| e.to_string())?.to_rgba8();
    let (w, h) = (img.width(), img.height());
    MeshTexture::new(w, h, img.into_raw()).map_err(|e| e.to_string())
}
