//! glTF 2.0 / GLB import ([`import_gltf`]) through the `gltf` crate.
//!
//! Every node of the default scene (or of every scene root when none is marked default) is
//! visited with its transform composed down the hierarchy; each node with a mesh becomes one
//! [`crate::Object`] with one mesh part per primitive. Triangle lists, strips and fans are read;
//! points and lines are skipped. A negative-determinant (mirroring) transform flips windings back
//! to counter-clockwise fronts. Node `extras` written by our exporter (`id`, `category`, `room`,
//! `collides`) and the scene's `extras.gvln` (bounds, rooms, doors) are honoured.

use std::path::Path;

use gltf::mesh::Mode;
use serde_json::Value;

use super::{
    build_scene, category_from_name, check_unit, guarded, linear_to_srgb_u8, ImportOptions, PendingObject, SceneFacts,
};
use crate::error::{Result, SceneError};
use crate::mesh_texture::MeshTexture;
use crate::scene::{Material, Pattern, Scene};
use crate::scene_mesh::SceneMesh;

/// Import a `.glb` or `.gltf` file (external buffers and images resolved next to it).
pub fn import_gltf(path: impl AsRef<Path>, options: &ImportOptions) -> Result<Scene> {
    let path = path.as_ref();
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
        path: shown.clone(),
        error: source,
    })?;
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene").to_string();
    import_bytes(&bytes, path.parent(), &shown, stem, options)
}

/// Import glTF/GLB bytes held in memory (buffers must be embedded: a GLB blob or data URIs).
pub fn import_gltf_slice(bytes: &[u8], options: &ImportOptions) -> Result<Scene> {
    import_bytes(bytes, None, "<memory>", "scene".to_string(), options)
}

fn import_bytes(
    bytes: &[u8],
    base: Option<&Path>,
    shown: &str,
    stem: String,
    options: &ImportOptions,
) -> Result<Scene> {
    let err = |reason: String| SceneError::Import {
        path: shown.to_string(),
        reason,
    };
    guarded(shown, || {
        let gltf::Gltf { document, blob } =
            gltf::Gltf::from_slice(bytes).map_err(|e| err(format!("not a valid glTF/GLB file: {e}")))?;
        check_uris(&document, base).map_err(err)?;
        let parents = check_tree(&document).map_err(err)?;
        let buffers =
            gltf::import_buffers(&document, base, blob).map_err(|e| err(format!("cannot load its buffers: {e}")))?;
        let images = if document.textures().next().is_some() {
            gltf::import_images(&document, base, &buffers).map_err(|e| err(format!("cannot load its images: {e}")))?
        } else {
            Vec::new()
        };
        let textures: Vec<Option<MeshTexture>> = images.iter().map(to_texture).collect();
        let mut objects = Vec::new();
        let roots: Vec<gltf::Node> = match document.default_scene().or_else(|| document.scenes().next()) {
            Some(s) => s.nodes().collect(),
            // no scene at all: every node that is nobody's child is a root
            None => document.nodes().filter(|n| parents[n.index()] == 0).collect(),
        };
        if let Some(r) = roots.iter().find(|r| parents[r.index()] > 0) {
            return Err(err(format!(
                "scene root node {} is also another node's child",
                r.index()
            )));
        }
        let mut stack: Vec<(gltf::Node, [[f32; 4]; 4], usize)> = roots.into_iter().map(|n| (n, IDENTITY, 0)).collect();
        let mut visited = 0usize;
        while let Some((node, parent, depth)) = stack.pop() {
            visited += 1;
            // a forest (check_tree) visits each node at most once per root listing it
            if depth > 256 || visited > parents.len() {
                return Err(err("node hierarchy too deep or cyclic".into()));
            }
            let m = mul(&parent, &node.transform().matrix());
            if let Some(mesh) = node.mesh() {
                objects.push(read_node(&node, &mesh, &m, &buffers, &textures, options, shown)?);
            }
            for c in node.children() {
                stack.push((c, m, depth + 1));
            }
        }
        // depth-first order reversed by the stack: restore file order so ids are stable
        objects.sort_by_key(|(i, _)| *i);
        let facts = document
            .default_scene()
            .or_else(|| document.scenes().next())
            .map(|s| scene_facts(s.extras()))
            .unwrap_or_default();
        let name = options.name.clone().or(facts.name.clone()).unwrap_or(stem);
        build_scene(shown, objects.into_iter().map(|(_, o)| o).collect(), facts, name)
    })
}

/// Errors unless the primitive's accessors have the types the glTF spec gives them: POSITION
/// float VEC3, indices an unsigned integer SCALAR, COLOR_0 VEC3/VEC4 float or normalized unsigned
/// integers, each attribute as many elements as POSITION. The reader would otherwise read the
/// bytes as the wrong type (or panic on them), and strides smaller than an element overlap.
fn check_accessors(prim: &gltf::Primitive) -> std::result::Result<(), String> {
    use gltf::accessor::{DataType, Dimensions};
    let stride_ok = |a: &gltf::Accessor| match a.view().and_then(|v| v.stride()) {
        Some(s) => s >= a.size(),
        None => true,
    };
    let pos = prim.get(&gltf::Semantic::Positions);
    if let Some(a) = &pos {
        if a.data_type() != DataType::F32 || a.dimensions() != Dimensions::Vec3 {
            return Err(format!(
                "POSITION (accessor {}) is {:?} {:?}, not float VEC3",
                a.index(),
                a.data_type(),
                a.dimensions()
            ));
        }
    }
    if let Some(a) = prim.indices() {
        if !matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32)
            || a.dimensions() != Dimensions::Scalar
        {
            return Err(format!(
                "indices (accessor {}) are {:?} {:?}, not an unsigned integer SCALAR",
                a.index(),
                a.data_type(),
                a.dimensions()
            ));
        }
        if !stride_ok(&a) {
            return Err(format!(
                "indices (accessor {}) have a byte stride smaller than an element",
                a.index()
            ));
        }
    }
    for (semantic, a) in prim.attributes() {
        if !stride_ok(&a) {
            return Err(format!(
                "{semantic:?} (accessor {}) has a byte stride smaller than an element",
                a.index()
            ));
        }
        if let (Some(p), false) = (&pos, semantic == gltf::Semantic::Positions) {
            if a.count() != p.count() {
                return Err(format!(
                    "{semantic:?} (accessor {}) has {} elements for {} positions",
                    a.index(),
                    a.count(),
                    p.count()
                ));
            }
        }
        if semantic == gltf::Semantic::Colors(0) {
            let float_or_norm = match a.data_type() {
                DataType::F32 => true,
                DataType::U8 | DataType::U16 => a.normalized(),
                _ => false,
            };
            if !float_or_norm || !matches!(a.dimensions(), Dimensions::Vec3 | Dimensions::Vec4) {
                return Err(format!(
                    "COLOR_0 (accessor {}) is {:?} {:?}, not VEC3/VEC4 float or normalized u8/u16",
                    a.index(),
                    a.data_type(),
                    a.dimensions()
                ));
            }
        }
    }
    Ok(())
}

/// The number of parents of every node; an error unless the nodes form a forest, as the glTF
/// spec requires. A node listed under two parents (or twice under one) would be read once per
/// path: a 2 KB file of 40 such nodes reaches its mesh 2^40 times.
fn check_tree(document: &gltf::Document) -> std::result::Result<Vec<u32>, String> {
    let mut parents = vec![0u32; document.nodes().count()];
    for n in document.nodes() {
        for c in n.children() {
            parents[c.index()] += 1;
            if parents[c.index()] > 1 {
                return Err(format!(
                    "node {} has more than one parent (node {} is one): glTF nodes must form a tree",
                    c.index(),
                    n.index()
                ));
            }
        }
    }
    Ok(parents)
}

/// Errors unless every external buffer and image URI names a regular file: a device such as
/// `/dev/zero` would be read without end.
fn check_uris(document: &gltf::Document, base: Option<&Path>) -> std::result::Result<(), String> {
    let external = |uri: &str| !uri.starts_with("data:");
    let check = |what: String, uri: &str| -> std::result::Result<(), String> {
        let decoded = urlencoding::decode(uri).map_err(|e| format!("{what} URI {uri:?} is not valid UTF-8: {e}"))?;
        let path = match base {
            Some(b) => b.join(decoded.as_ref()),
            None => Path::new(decoded.as_ref()).to_path_buf(),
        };
        match std::fs::metadata(&path) {
            Ok(m) if m.is_file() => Ok(()),
            Ok(_) => Err(format!("{what} URI {uri:?} ({}) is not a regular file", path.display())),
            Err(e) => Err(format!("{what} URI {uri:?} ({}): {e}", path.display())),
        }
    };
    for b in document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = b.source() {
            if external(uri) {
                check(format!("buffer {}", b.index()), uri)?;
            }
        }
    }
    for im in document.images() {
        if let gltf::image::Source::Uri { uri, .. } = im.source() {
            if external(uri) {
                check(format!("image {}", im.index()), uri)?;
            }
        }
    }
    Ok(())
}

const IDENTITY: [[f32; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Column-major 4x4 product `a * b`.
fn mul(a: &[[f32; 4]; 4], b: &[[f32; 4]; 4]) -> [[f32; 4]; 4] {
    std::array::from_fn(|c| std::array::from_fn(|r| (0..4).map(|k| a[k][r] * b[c][k]).sum()))
}

fn apply(m: &[[f32; 4]; 4], p: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r])
}

fn det3(m: &[[f32; 4]; 4]) -> f32 {
    m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2]) - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2])
        + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2])
}

fn to_texture(d: &gltf::image::Data) -> Option<MeshTexture> {
    use gltf::image::Format;
    let (w, h) = (d.width as usize, d.height as usize);
    let (channels, bytes_per) = match d.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        // float images are not base-colour textures in practice
        _ => return None,
    };
    let stride = channels * bytes_per;
    if d.pixels.len() < w * h * stride {
        return None;
    }
    // 16-bit channels are little-endian: the high byte is the second
    let byte = |px: &[u8], c: usize| px[c * bytes_per + bytes_per - 1];
    let rgba: Vec<u8> = d
        .pixels
        .chunks_exact(stride)
        .take(w * h)
        .flat_map(|px| match channels {
            1 => [byte(px, 0), byte(px, 0), byte(px, 0), 255],
            2 => [byte(px, 0), byte(px, 0), byte(px, 0), byte(px, 1)],
            3 => [byte(px, 0), byte(px, 1), byte(px, 2), 255],
            _ => [byte(px, 0), byte(px, 1), byte(px, 2), byte(px, 3)],
        })
        .collect();
    MeshTexture::new(d.width, d.height, rgba).ok()
}

fn extras_value(e: &gltf::json::Extras) -> Option<Value> {
    e.as_ref().and_then(|raw| serde_json::from_str(raw.get()).ok())
}

fn scene_facts(e: &gltf::json::Extras) -> SceneFacts {
    let Some(v) = extras_value(e) else {
        return SceneFacts::default();
    };
    fn field<T: serde::de::DeserializeOwned>(g: &Value, k: &str) -> Option<T> {
        serde_json::from_value(g[k].clone()).ok()
    }
    let g = &v["gvln"];
    SceneFacts {
        name: field(g, "name"),
        seed: field(g, "seed"),
        bounds_m: field(g, "bounds_m"),
        wall_height_m: field(g, "wall_height_m"),
        rooms: field(g, "rooms").unwrap_or_default(),
        doors: field(g, "doors").unwrap_or_default(),
    }
}

/// Pattern from our exporter's material name `"{Pattern:?} #rrggbb"`.
fn pattern_from_name(name: Option<&str>) -> Pattern {
    let word = name.and_then(|n| n.split_whitespace().next()).unwrap_or("");
    match word {
        "Planks" => Pattern::Planks,
        "Tiles" => Pattern::Tiles,
        "Paint" => Pattern::Paint,
        "Fabric" => Pattern::Fabric,
        "Noise" => Pattern::Noise,
        "Glass" => Pattern::Glass,
        _ => Pattern::Plain,
    }
}

#[allow(clippy::too_many_arguments)]
fn read_node(
    node: &gltf::Node,
    mesh: &gltf::Mesh,
    m: &[[f32; 4]; 4],
    buffers: &[gltf::buffer::Data],
    textures: &[Option<MeshTexture>],
    options: &ImportOptions,
    shown: &str,
) -> Result<(usize, PendingObject)> {
    let err = |reason: String| SceneError::Import {
        path: shown.to_string(),
        reason,
    };
    let label = node.name().or(mesh.name()).map(str::to_string);
    let extras = extras_value(node.extras());
    let ex = |k: &str| extras.as_ref().map(|v| v[k].clone()).unwrap_or(Value::Null);
    let category = ex("category")
        .as_str()
        .map(|s| s.to_string())
        .filter(|s| !s.trim().is_empty())
        .or_else(|| label.as_deref().and_then(category_from_name))
        .unwrap_or_else(|| options.default_category.clone());
    let flip = det3(m) < 0.0;
    let mut meshes = Vec::new();
    for (pi, prim) in mesh.primitives().enumerate() {
        let what = || {
            format!(
                "node {} ({:?}) primitive {pi}",
                node.index(),
                label.as_deref().unwrap_or("")
            )
        };
        let mode = prim.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            continue;
        }
        check_accessors(&prim).map_err(|m| err(format!("{}: {m}", what())))?;
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let Some(pos) = reader.read_positions() else {
            return Err(err(match prim.get(&gltf::Semantic::Positions) {
                Some(a) => format!(
                    "{}: its POSITION (accessor {}) cannot be read from the buffers",
                    what(),
                    a.index()
                ),
                None => format!("{} has no POSITION attribute", what()),
            }));
        };
        let positions_m: Vec<[f32; 3]> = pos.map(|p| options.to_world(apply(m, p))).collect();
        let n = positions_m.len();
        let idx: Vec<u32> = match (reader.read_indices(), prim.indices()) {
            (Some(i), _) => i.into_u32().collect(),
            // the reader gives None for an accessor whose data it cannot reach, too: reading the
            // primitive as a triangle soup instead would scramble it
            (None, Some(a)) => {
                return Err(err(format!(
                    "{}: its indices (accessor {}) cannot be read from the buffers",
                    what(),
                    a.index()
                )))
            }
            (None, None) => (0..n as u32).collect(),
        };
        if let Some(bad) = idx.iter().find(|&&i| i as usize >= n) {
            return Err(err(format!("{}: index {bad} out of range ({n} vertices)", what())));
        }
        let mut triangles: Vec<[u32; 3]> = match mode {
            Mode::Triangles => idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
            Mode::TriangleStrip => (2..idx.len())
                .map(|k| {
                    if k % 2 == 0 {
                        [idx[k - 2], idx[k - 1], idx[k]]
                    } else {
                        [idx[k - 1], idx[k - 2], idx[k]]
                    }
                })
                .collect(),
            _ => (2..idx.len()).map(|k| [idx[0], idx[k - 1], idx[k]]).collect(),
        };
        if flip {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        triangles.retain(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
        if triangles.is_empty() {
            continue;
        }
        let mat = prim.material();
        let pbr = mat.pbr_metallic_roughness();
        let f = pbr.base_color_factor();
        let factor = [f[0], f[1], f[2]];
        check_unit(&factor).map_err(|v| {
            err(format!(
                "{}: material {:?} has baseColorFactor {f:?}; colours are linear in [0, 1] (found {v})",
                what(),
                mat.name().unwrap_or("")
            ))
        })?;
        let material = Material::new(factor.map(linear_to_srgb_u8), pattern_from_name(mat.name()));
        // per-vertex linear colour: factor x COLOR_0; the texture multiplies it per pixel
        let vcol: Option<Vec<[f32; 3]>> = reader.read_colors(0).map(|c| c.into_rgb_f32().collect());
        if let Some(vc) = &vcol {
            if vc.len() != n {
                return Err(err(format!(
                    "{}: COLOR_0 has {} colours for {n} vertices",
                    what(),
                    vc.len()
                )));
            }
            if let Some((v, c)) = vc.iter().enumerate().find(|(_, c)| check_unit(&c[..]).is_err()) {
                return Err(err(format!(
                    "{}: COLOR_0 of vertex {v} is {c:?}, outside [0, 1]",
                    what()
                )));
            }
        }
        let tex = pbr.base_color_texture().and_then(|info| {
            let img = info.texture().source().index();
            let t = textures.get(img)?.as_ref()?;
            let uv: Vec<[f32; 2]> = reader.read_tex_coords(info.tex_coord())?.into_f32().collect();
            // a texture needs one finite UV per vertex; a primitive without is shown untextured
            (uv.len() == n && uv.iter().flatten().all(|c| c.is_finite())).then(|| (t.clone(), uv))
        });
        let colors_rgb = match &vcol {
            // semantic keys: the stored bytes exactly
            Some(_) if options.raw_vertex_colors => reader
                .read_colors(0)
                .map(|c| c.into_rgb_u8().collect::<Vec<[u8; 3]>>())
                .filter(|c| c.len() == n)
                .unwrap_or_default(),
            Some(vc) if vc.len() == n => vc
                .iter()
                .map(|c| std::array::from_fn::<f32, 3, _>(|k| factor[k] * c[k]).map(linear_to_srgb_u8))
                .collect(),
            _ => Vec::new(),
        };
        let (texture, uvs) = match tex {
            Some((t, uv)) => (Some(t), uv),
            None => (None, Vec::new()),
        };
        meshes.push((
            SceneMesh {
                positions_m,
                triangles,
                colors_rgb,
                double_sided: mat.double_sided(),
                uvs,
                texture,
            },
            material,
        ));
    }
    let wanted_id = ex("id").as_u64().and_then(|v| u16::try_from(v).ok());
    Ok((
        node.index(),
        PendingObject {
            category,
            wanted_id,
            room: ex("room").as_u64().and_then(|v| u32::try_from(v).ok()),
            collides: ex("collides").as_bool(),
            meshes,
        },
    ))
}
