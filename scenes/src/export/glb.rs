//! glTF 2.0 binary (`.glb`) export of a [`Scene`].
//!
//! **Frame change at this boundary:** glTF is Y-up, so every position and normal is rotated by
//! -90° about X: world `(x, y, z)` (Z up, DESIGN §2) becomes glTF `(x, z, -y)`. One node per object,
//! named with its label `"{category} {id}"` and carrying `extras = {id, category, room, collides}`;
//! one glTF material per distinct part colour (base colour converted from sRGB to linear, as glTF
//! wants). Mesh parts with vertex colours get a `COLOR_0` attribute (linear) and a white material
//! of their pattern, so viewers show the colours unscaled. The glTF scene's `extras.gvln` holds
//! the house's name, seed, bounds, wall height, rooms and doors, which [`crate::import_gltf`]
//! reads back.
//! The JSON is assembled as plain data and checked by parsing it into `gltf_json::Root`, so the
//! output never depends on which optional `gltf-json` features a build enables.

use serde_json::{json, Value};

use crate::mesh::TriMesh;
use crate::scene::Scene;

/// World (Z up) to glTF (Y up): rotate -90° about X.
pub fn world_to_gltf(p: [f32; 3]) -> [f32; 3] {
    [p[0], p[2], -p[1]]
}

/// glTF (Y up) back to world (Z up); the inverse of [`world_to_gltf`].
pub fn gltf_to_world(p: [f32; 3]) -> [f32; 3] {
    [p[0], -p[2], p[1]]
}

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The scene as a `.glb` file (see the module doc for the frame and naming conventions).
pub fn to_glb(scene: &Scene) -> Vec<u8> {
    let mesh = TriMesh::from_scene(scene);
    let mut bin: Vec<u8> = Vec::new();
    let mut views: Vec<Value> = Vec::new();
    let mut accessors: Vec<Value> = Vec::new();
    let mut meshes: Vec<Value> = Vec::new();
    let mut nodes: Vec<Value> = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: u32| -> usize {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let off = bin.len();
        bin.extend_from_slice(bytes);
        views.push(json!({"buffer": 0, "byteOffset": off, "byteLength": bytes.len(), "target": target}));
        views.len() - 1
    };
    let mut remap = vec![u32::MAX; mesh.positions_m.len()];
    // white materials (one per pattern) for vertex-coloured primitives, after the part colours
    let mut white: Vec<crate::scene::Pattern> = Vec::new();
    for (oi, obj) in scene.objects.iter().enumerate() {
        let range = mesh.object_triangles[oi].clone();
        let mut mats: Vec<u16> = mesh.triangle_material[range.start as usize..range.end as usize].to_vec();
        mats.sort_unstable();
        mats.dedup();
        let mut prims = Vec::new();
        for m in mats {
            let (mut pos, mut nrm, mut idx): (Vec<f32>, Vec<f32>, Vec<u32>) = (Vec::new(), Vec::new(), Vec::new());
            let mut col: Vec<f32> = Vec::new();
            let mat_rgb = mesh.materials[m as usize].rgb;
            let mut coloured = false;
            let mut used = Vec::new();
            let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
            for t in range.clone() {
                if mesh.triangle_material[t as usize] != m {
                    continue;
                }
                for &v in &mesh.triangles[t as usize] {
                    if remap[v as usize] == u32::MAX {
                        remap[v as usize] = (pos.len() / 3) as u32;
                        used.push(v);
                        let p = world_to_gltf(mesh.positions_m[v as usize]);
                        for k in 0..3 {
                            lo[k] = lo[k].min(p[k]);
                            hi[k] = hi[k].max(p[k]);
                        }
                        pos.extend_from_slice(&p);
                        nrm.extend_from_slice(&world_to_gltf(mesh.normals[v as usize]));
                        if let Some(c) = mesh.colors_rgb.get(v as usize) {
                            coloured |= *c != mat_rgb;
                            col.extend(c.map(srgb_to_linear));
                        }
                    }
                    idx.push(remap[v as usize]);
                }
            }
            for v in used {
                remap[v as usize] = u32::MAX;
            }
            let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
            let n_vert = pos.len() / 3;
            let vp = push_view(&mut bin, &f32s(&pos), 34962);
            let vn = push_view(&mut bin, &f32s(&nrm), 34962);
            let vi = push_view(
                &mut bin,
                &idx.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>(),
                34963,
            );
            let a = accessors.len();
            accessors.push(
                json!({"bufferView": vp, "componentType": 5126, "count": n_vert, "type": "VEC3",
                "min": lo, "max": hi}),
            );
            accessors.push(json!({"bufferView": vn, "componentType": 5126, "count": n_vert, "type": "VEC3"}));
            accessors.push(json!({"bufferView": vi, "componentType": 5125, "count": idx.len(), "type": "SCALAR"}));
            if coloured && col.len() == pos.len() {
                let vc = push_view(&mut bin, &f32s(&col), 34962);
                let ac = accessors.len();
                accessors.push(json!({"bufferView": vc, "componentType": 5126, "count": n_vert, "type": "VEC3"}));
                let pattern = mesh.materials[m as usize].pattern;
                let w = white.iter().position(|p| *p == pattern).unwrap_or_else(|| {
                    white.push(pattern);
                    white.len() - 1
                });
                prims.push(
                    json!({"attributes": {"POSITION": a, "NORMAL": a + 1, "COLOR_0": ac}, "indices": a + 2,
                    "material": mesh.materials.len() + w, "mode": 4}),
                );
            } else {
                prims.push(json!({"attributes": {"POSITION": a, "NORMAL": a + 1}, "indices": a + 2,
                    "material": m, "mode": 4}));
            }
        }
        let label = format!("{} {}", obj.category, obj.id);
        let extras = json!({"id": obj.id, "category": obj.category, "room": obj.room, "collides": obj.collides});
        if prims.is_empty() {
            nodes.push(json!({"name": label, "extras": extras}));
        } else {
            meshes.push(json!({"name": label, "primitives": prims}));
            nodes.push(json!({"name": label, "mesh": meshes.len() - 1, "extras": extras}));
        }
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut materials: Vec<Value> = mesh
        .materials
        .iter()
        .map(|m| {
            let c = m.rgb.map(srgb_to_linear);
            json!({"name": format!("{:?} #{:02x}{:02x}{:02x}", m.pattern, m.rgb[0], m.rgb[1], m.rgb[2]),
                "pbrMetallicRoughness": {"baseColorFactor": [c[0], c[1], c[2], 1.0],
                "metallicFactor": 0.0, "roughnessFactor": 0.9}})
        })
        .collect();
    for p in &white {
        materials.push(json!({"name": format!("{p:?} vertex colours"),
            "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0],
            "metallicFactor": 0.0, "roughnessFactor": 0.9}}));
    }
    let facts = json!({"gvln": {"name": scene.name, "seed": scene.seed, "bounds_m": scene.bounds_m,
        "wall_height_m": scene.wall_height_m, "rooms": scene.rooms, "doors": scene.doors}});
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "gvln-scenes"},
        "scene": 0,
        "scenes": [{"name": scene.name, "nodes": (0..nodes.len()).collect::<Vec<_>>(), "extras": facts}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    if meshes_empty(&doc) {
        let o = doc.as_object_mut().expect("object");
        for k in ["meshes", "accessors", "bufferViews", "buffers", "materials"] {
            o.remove(k);
        }
    }
    // the document must be a glTF root (types and required fields) whatever we assembled
    let text = serde_json::to_string(&doc).expect("json");
    debug_assert!(
        serde_json::from_str::<gltf_json::Root>(&text).is_ok(),
        "not a glTF root"
    );
    let mut js = text.into_bytes();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let has_bin = !bin.is_empty();
    let total = 12 + 8 + js.len() + if has_bin { 8 + bin.len() } else { 0 };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    if has_bin {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}

fn meshes_empty(doc: &Value) -> bool {
    doc["meshes"].as_array().is_none_or(|m| m.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HouseGenerator, HouseSpec};

    #[test]
    fn frame_change_round_trips_and_is_a_rotation() {
        let p = [1.0, 2.0, 3.0];
        assert_eq!(gltf_to_world(world_to_gltf(p)), p);
        // world up (+Z) is glTF up (+Y); world +Y (north) is glTF -Z
        assert_eq!(world_to_gltf([0.0, 0.0, 1.0]), [0.0, 1.0, 0.0]);
        assert_eq!(world_to_gltf([0.0, 1.0, 0.0]), [0.0, 0.0, -1.0]);
    }

    #[test]
    fn gltf_crate_reads_nodes_names_triangles_and_bounds() {
        let scene = HouseGenerator::new(HouseSpec::default()).unwrap().generate(5).unwrap();
        let bytes = to_glb(&scene);
        let g = gltf::Gltf::from_slice(&bytes).expect("a valid glb");
        let blob = g.blob.as_ref().expect("binary chunk");
        assert_eq!(g.document.nodes().count(), scene.objects.len());
        let mesh = TriMesh::from_scene(&scene);
        let (mut tris, mut lo, mut hi) = (0usize, [f32::MAX; 3], [f32::MIN; 3]);
        for (node, obj) in g.document.nodes().zip(&scene.objects) {
            assert_eq!(node.name(), Some(format!("{} {}", obj.category, obj.id).as_str()));
            let Some(m) = node.mesh() else { continue };
            for prim in m.primitives() {
                let reader = prim.reader(|_| Some(&blob[..]));
                tris += reader.read_indices().unwrap().into_u32().count() / 3;
                for p in reader.read_positions().unwrap() {
                    let w = gltf_to_world(p);
                    for k in 0..3 {
                        lo[k] = lo[k].min(w[k]);
                        hi[k] = hi[k].max(w[k]);
                    }
                }
            }
        }
        assert_eq!(tris, mesh.len());
        // bounds of the scene from its parts, computed independently of the mesh
        let (mut slo, mut shi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for p in scene.objects.iter().flat_map(|o| &o.parts) {
            let (s, c) = p.yaw_rad.sin_cos();
            let (hx, hy, hz) = match p.shape {
                crate::Shape::Box { half_extents_m: h } | crate::Shape::Mesh { half_extents_m: h, .. } => {
                    (c.abs() * h[0] + s.abs() * h[1], s.abs() * h[0] + c.abs() * h[1], h[2])
                }
                crate::Shape::Cylinder {
                    radius_m,
                    half_height_m,
                } => (radius_m, radius_m, half_height_m),
            };
            for (k, e) in [hx, hy, hz].iter().enumerate() {
                slo[k] = slo[k].min(p.center_m[k] - e);
                shi[k] = shi[k].max(p.center_m[k] + e);
            }
        }
        for k in 0..3 {
            assert!(
                (lo[k] - slo[k]).abs() < 1e-3 && (hi[k] - shi[k]).abs() < 1e-3,
                "axis {k}: {lo:?} {hi:?} vs {slo:?} {shi:?}"
            );
        }
        // extras carry id, category and room
        let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
        let n0 = &doc["nodes"][0];
        assert_eq!(n0["extras"]["id"], scene.objects[0].id);
        assert_eq!(n0["extras"]["category"], scene.objects[0].category.as_str());
    }
}
