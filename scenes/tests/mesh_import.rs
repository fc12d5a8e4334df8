//! Mesh import against independent truths: our own glb export round-tripped, a glTF with a node
//! hierarchy and an OBJ+MTL written by hand here, and malformed files.

use gvln_scenes::import::{import_gltf_slice, is_mesh_file};
use gvln_scenes::{
    import_gltf, import_obj, import_scene_file, HouseGenerator, HouseSpec, ImportOptions, Pattern, Scene, SceneError,
    Shape, TriMesh, UpAxis,
};

/// A fresh directory under the system temp dir for one test.
fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gvln-mesh-import-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn key(p: [f32; 3]) -> [i64; 3] {
    p.map(|v| (v * 1e4).round() as i64)
}

#[test]
fn own_glb_export_round_trips_ids_labels_rooms_materials_and_triangles() {
    let gen = HouseGenerator::new(HouseSpec::default()).unwrap();
    for seed in [2u64, 7] {
        let scene = gen.generate(seed).unwrap();
        let back = import_gltf_slice(&gvln_scenes::to_glb(&scene), &ImportOptions::default()).unwrap();
        assert_eq!(back.name, scene.name);
        assert_eq!(back.seed, scene.seed);
        assert_eq!(back.bounds_m, scene.bounds_m);
        assert_eq!(back.rooms, scene.rooms);
        assert_eq!(back.doors, scene.doors);
        assert_eq!(back.objects.len(), scene.objects.len());
        let (want, got) = (TriMesh::from_scene(&scene), TriMesh::from_scene(&back));
        assert_eq!(want.len(), got.len());
        for (k, (a, b)) in scene.objects.iter().zip(&back.objects).enumerate() {
            assert_eq!(
                (a.id, &a.category, a.room, a.collides),
                (b.id, &b.category, b.room, b.collides)
            );
            assert!(b.parts.iter().all(|p| matches!(p.shape, Shape::Mesh { .. })));
            // the same world-frame triangles (as sets of corner triples), whatever the order
            let tris = |m: &TriMesh, k: usize| {
                let mut v: Vec<[[i64; 3]; 3]> = m.object_triangles[k]
                    .clone()
                    .map(|t| m.triangles[t as usize].map(|i| key(m.positions_m[i as usize])))
                    .collect();
                v.sort();
                v
            };
            assert_eq!(tris(&want, k), tris(&got, k), "object {} {}", a.id, a.category);
            // every part colour and pattern survives (the glb has one primitive per material)
            let mut pa: Vec<_> = a
                .parts
                .iter()
                .map(|p| (p.material.rgb, p.material.pattern as u8))
                .collect();
            let mut pb: Vec<_> = b
                .parts
                .iter()
                .map(|p| (p.material.rgb, p.material.pattern as u8))
                .collect();
            pa.sort();
            pa.dedup();
            pb.sort();
            assert_eq!(pa, pb, "object {}", a.id);
        }
        // a mesh scene is a scene file like any other
        let text = back.to_json();
        assert_eq!(Scene::from_json(&text).unwrap(), back);
    }
}

/// A minimal GLB container around a JSON document and a binary chunk.
fn glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut js = serde_json::to_vec(json).unwrap();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// One triangle (file frame, Y up) under a parent translated by (1, 0, 0) and a child scaled
/// by 2 (then a mirrored copy): positions compose as T * S * p, the Y-up file becomes Z-up, a
/// mirror keeps the front face, and the vertex colour times the base colour factor is the colour.
#[test]
fn hand_written_gltf_node_hierarchy_colours_and_frames() {
    let pos: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    // COLOR_0 (linear): pure red, green, blue at the corners
    let col: [[f32; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut bin: Vec<u8> = Vec::new();
    for v in pos.iter().chain(&col) {
        for x in v {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "Parent", "translation": [1.0, 0.0, 0.0], "children": [1, 2]},
            {"name": "Chair 3", "mesh": 0, "scale": [2.0, 2.0, 2.0]},
            {"name": "mirror", "mesh": 0, "scale": [-1.0, 1.0, 1.0]}
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 1.0, 1.0, 1.0]}}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 36}
        ],
        "buffers": [{"byteLength": 72}]
    });
    let bytes = glb(&doc, &bin);
    let s = import_gltf_slice(&bytes, &ImportOptions::default()).unwrap();
    assert_eq!(s.objects.len(), 2);
    let chair = &s.objects[0];
    assert_eq!(
        chair.category, "chair",
        "the label's trailing number is not part of the category"
    );
    assert_eq!(s.objects[1].category, "mirror");
    let Shape::Mesh { mesh, .. } = chair.parts[0].shape else {
        panic!()
    };
    let m = &s.meshes[mesh as usize];
    // file (x, y, z) -> parent T(S p) = (1 + 2x, 2y, 2z) -> world (x, -z, y)
    assert_eq!(m.positions_m, vec![[1.0, 0.0, 0.0], [3.0, 0.0, 0.0], [1.0, 0.0, 2.0]]);
    // red x 0.5 factor: linear 0.5 -> sRGB 188; green and blue x 1
    assert_eq!(m.colors_rgb, vec![[188, 0, 0], [0, 255, 0], [0, 0, 255]]);
    assert_eq!(chair.parts[0].material.rgb, [188, 255, 255]);
    // front faces: the file's triangle faces +z (towards the viewer), i.e. world -y; the mirrored
    // copy must face the same way after the winding fix
    for o in &s.objects {
        let Shape::Mesh { mesh, .. } = o.parts[0].shape else {
            panic!()
        };
        let [a, b, c] = s.meshes[mesh as usize].triangle(0);
        let (e1, e2) = (
            [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
            [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
        );
        let ny = e1[2] * e2[0] - e1[0] * e2[2];
        assert!(ny < 0.0, "{}: normal y {ny}", o.category);
    }
    // our exporter writes the vertex colours back (COLOR_0 with a white material): the same
    // coloured corners after a second round trip
    let again = import_gltf_slice(&gvln_scenes::to_glb(&s), &ImportOptions::default()).unwrap();
    let corners = |sc: &Scene| {
        let mut v: Vec<([i64; 3], [u8; 3])> = sc
            .meshes
            .iter()
            .flat_map(|m| {
                m.triangles
                    .iter()
                    .flatten()
                    .map(|&i| (key(m.positions_m[i as usize]), m.colors_rgb[i as usize]))
            })
            .collect();
        v.sort();
        v
    };
    assert_eq!(corners(&again), corners(&s));
    // the same file declared Z-up keeps the coordinates
    let z = import_gltf_slice(
        &bytes,
        &ImportOptions {
            up_axis: UpAxis::Z,
            offset_m: [0.0, 0.0, -1.0],
            ..Default::default()
        },
    )
    .unwrap();
    let Shape::Mesh { mesh, .. } = z.objects[0].parts[0].shape else {
        panic!()
    };
    assert_eq!(z.meshes[mesh as usize].positions_m[2], [1.0, 2.0, -1.0]);
}

const OBJ: &str = "\
# a 1 m crate standing on a 4 m x 3 m floor, Y up, plus a red marker triangle (vertex colours:
# tobj wants them on every vertex or on none)
mtllib room.mtl
o floor
v 0 0 0 1 1 1
v 4 0 0 1 1 1
v 4 0 -3 1 1 1
v 0 0 -3 1 1 1
usemtl oak
f 1 2 3 4
o crate
v 1 0 -1 1 1 1
v 2 0 -1 1 1 1
v 2 1 -1 1 1 1
v 1 1 -1 1 1 1
v 1 0 -2 1 1 1
v 2 0 -2 1 1 1
v 2 1 -2 1 1 1
v 1 1 -2 1 1 1
usemtl red
f 5 6 7 8
f 6 10 11 7
f 10 9 12 11
f 9 5 8 12
f 8 7 11 12
f 9 10 6 5
o marker
v 3 1 -1 1 0 0
v 3.5 1 -1 1 0 0
v 3 1.5 -1 1 0 0
usemtl oak
f 13 14 15
";

const MTL: &str = "\
newmtl oak
Kd 0.5 0.25 0.0
newmtl red
Kd 1.0 0.0 0.0
";

#[test]
fn hand_written_obj_and_mtl() {
    let dir = temp_dir("obj");
    let path = dir.join("room.obj");
    std::fs::write(&path, OBJ).unwrap();
    std::fs::write(dir.join("room.mtl"), MTL).unwrap();
    assert!(is_mesh_file(&path));
    let s = import_scene_file(&path, &ImportOptions::default()).unwrap();
    assert_eq!(s.name, "room");
    let cats: Vec<&str> = s.objects.iter().map(|o| o.category.as_str()).collect();
    assert_eq!(cats, ["floor", "crate", "marker"]);
    assert_eq!(s.objects.iter().map(|o| o.id).collect::<Vec<_>>(), [1, 2, 3]);
    assert!(!s.objects[0].collides, "floors are not obstacles");
    assert!(s.objects[1].collides);
    let mesh_of = |k: usize| {
        let Shape::Mesh { mesh, .. } = s.objects[k].parts[0].shape else {
            panic!()
        };
        &s.meshes[mesh as usize]
    };
    // quads are split in two; the crate's six faces are twelve triangles
    assert_eq!(mesh_of(0).triangles.len(), 2);
    assert_eq!(mesh_of(1).triangles.len(), 12);
    // Y up -> Z up: file (x, y, z) is world (x, -z, y): the floor spans y in [0, 3] at z = 0
    let (lo, hi) = mesh_of(0).bounds_m().unwrap();
    assert_eq!((lo, hi), ([0.0, 0.0, 0.0], [4.0, 3.0, 0.0]));
    let (lo, hi) = mesh_of(1).bounds_m().unwrap();
    assert_eq!((lo, hi), ([1.0, 1.0, 0.0], [2.0, 2.0, 1.0]));
    // the floor faces up (counter-clockwise seen from +z after the axis change)
    let [a, b, c] = mesh_of(0).triangle(0);
    assert!((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 0.0);
    // Kd is linear: 0.5 -> 188, 0.25 -> 137 (times white vertex colours)
    assert_eq!(s.objects[0].parts[0].material.rgb, [188, 137, 0]);
    assert_eq!(mesh_of(0).colors_rgb, vec![[188, 137, 0]; 4]);
    assert_eq!(s.objects[1].parts[0].material.pattern, Pattern::Plain);
    // Kd (0.5, 0.25, 0) times the red vertex colours
    assert_eq!(mesh_of(2).colors_rgb, vec![[188, 0, 0]; 3]);
    // bounds: the geometry plus a 5 cm margin
    assert!((s.bounds_m.min_m[0] + 0.05).abs() < 1e-6 && (s.bounds_m.max_m[1] - 3.05).abs() < 1e-6);
    // Z up declared: the file's coordinates unchanged
    let z = import_obj(
        &path,
        &ImportOptions {
            up_axis: UpAxis::Z,
            ..Default::default()
        },
    )
    .unwrap();
    let Shape::Mesh { mesh, .. } = z.objects[0].parts[0].shape else {
        panic!()
    };
    assert_eq!(z.meshes[mesh as usize].positions_m[2], [4.0, 0.0, -3.0]);
    let _ = std::fs::remove_dir_all(&dir);
}

fn import_reason(r: gvln_scenes::Result<Scene>) -> String {
    match r {
        Err(SceneError::Import { reason, .. }) => reason,
        Err(e) => e.to_string(),
        Ok(_) => panic!("a bad file was accepted"),
    }
}

#[test]
fn bad_files_are_clear_errors_never_panics() {
    let dir = temp_dir("bad");
    let scene = HouseGenerator::new(HouseSpec::default()).unwrap().generate(3).unwrap();
    let bytes = gvln_scenes::to_glb(&scene);
    for cut in [0, 4, 12, 20, 100, bytes.len() / 2, bytes.len() - 1] {
        let r = import_gltf_slice(&bytes[..cut], &ImportOptions::default());
        assert!(r.is_err(), "cut at {cut}");
    }
    let e = import_reason(import_gltf_slice(b"hello, not a mesh", &ImportOptions::default()));
    assert!(e.contains("not a valid glTF"), "{e}");
    // a glTF whose index points past its vertices
    let mut bin = Vec::new();
    for x in [0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend_from_slice(&x.to_le_bytes());
    }
    for i in [0u32, 1, 7] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR"}
        ],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 12}],
        "buffers": [{"byteLength": 48}]
    });
    let e = import_reason(import_gltf_slice(&glb(&doc, &bin), &ImportOptions::default()));
    assert!(e.contains("index 7 out of range"), "{e}");
    // files on disk
    let missing = dir.join("nope.glb");
    assert!(import_gltf(&missing, &ImportOptions::default()).is_err());
    let e = import_reason(import_scene_file(dir.join("scene.ply"), &ImportOptions::default()));
    assert!(e.contains("unknown mesh file extension"), "{e}");
    let obj = dir.join("bad.obj");
    // the import error of an OBJ file with this text
    let obj_reason = |text: &str| {
        std::fs::write(&obj, text).unwrap();
        import_reason(import_obj(&obj, &ImportOptions::default()))
    };
    let e = obj_reason("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    assert!(
        e.contains("face vertex index out of bounds") && !e.contains("line"),
        "{e}"
    );
    // a line tobj cannot parse is named with its number and text (tobj gives neither)
    for (text, want) in [
        (
            "v 0 0 0\nv 1 0 0\n\nv 0 x 0\nf 1 2 3\n",
            "position parse error (line 4: `v 0 x 0`)",
        ),
        (
            "v 0 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            "scaling (w) by zero (line 1: `v 0 0 0 0`)",
        ),
        ("v 0 0 0\nv 1 0 0 1 1\nv 0 1 0\nf 1 2 3\n", "(line 2: `v 1 0 0 1 1`)"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5\nf 1 2 3\n",
            "texcoord parse error (line 4: `vt 0.5`)",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0\nf 1 2 3\n",
            "normal parse error (line 4: `vn 0 0`)",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1/2/3/4 2 3\n",
            "face parse error (line 5: `f 1/2/3/4 2 3`)",
        ),
        (
            "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 three\r\n",
            "face parse error (line 4: `f 1 2 three`)",
        ),
    ] {
        let e = obj_reason(text);
        assert!(e.contains(want), "{text:?}: {e}");
    }
    let e = obj_reason("mtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(
        e.contains("MTL file") && e.contains("missing.mtl") && e.contains("not a readable file"),
        "{e}"
    );
    let e = obj_reason("v 0 0 0\nv 1 0 0\n");
    assert!(e.contains("no triangles"), "{e}");
    obj_reason("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    // one bad vertex among good ones is named, and so is a stray far one (it would otherwise
    // surface as a navigation grid too large for its cell size)
    let e = obj_reason("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1e39 0 -2\nf 1 2 3\nf 2 3 4\n");
    assert!(e.contains("vertex 3 is not finite"), "{e}");
    let e = obj_reason("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1e30 0 -2\nf 1 2 3\nf 2 3 4\n");
    assert!(e.contains("more than 1000 m"), "{e}");
    // colours outside [0, 1] are errors naming the material or vertex, not clamped
    std::fs::write(dir.join("hot.mtl"), "newmtl hot\nKd 1e30 -5 0.5\n").unwrap();
    let e = obj_reason("mtllib hot.mtl\nusemtl hot\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(
        e.contains("material \"hot\": Kd") && e.contains("outside [0, 1]"),
        "{e}"
    );
    let e = obj_reason("v 0 0 0 5 -1 0\nv 1 0 0 0 0 0\nv 0 1 0 0 0 0\nf 1 2 3\n");
    assert!(e.contains("vertex colour of vertex 0"), "{e}");
    let mut hot = doc.clone();
    hot["materials"] =
        serde_json::json!([{"name": "hot", "pbrMetallicRoughness": {"baseColorFactor": [5.0, -1.0, 1.0, 1.0]}}]);
    hot["meshes"][0]["primitives"][0]["material"] = 0.into();
    // (without the out-of-range index of `doc`: a triangle soup of its three vertices)
    hot["meshes"][0]["primitives"][0]
        .as_object_mut()
        .unwrap()
        .remove("indices");
    let e = import_reason(import_gltf_slice(&glb(&hot, &bin), &ImportOptions::default()));
    assert!(e.contains("material \"hot\" has baseColorFactor"), "{e}");
    // accessors of the wrong type are refused instead of read as floats (or panicking the reader)
    for (k, field, value, needle) in [
        (
            1,
            "componentType",
            serde_json::json!(5126),
            "indices (accessor 1) are F32",
        ),
        (
            0,
            "type",
            serde_json::json!("VEC2"),
            "POSITION (accessor 0) is F32 Vec2",
        ),
        (
            0,
            "componentType",
            serde_json::json!(5121),
            "POSITION (accessor 0) is U8",
        ),
    ] {
        let mut bad = doc.clone();
        bad["accessors"][k][field] = value;
        let e = import_reason(import_gltf_slice(&glb(&bad, &bin), &ImportOptions::default()));
        assert!(e.contains(needle), "{field}: {e}");
    }
    let mut past = doc.clone();
    past["accessors"][0]["byteOffset"] = 1_000_000.into();
    let e = import_reason(import_gltf_slice(&glb(&past, &bin), &ImportOptions::default()));
    assert!(e.contains("POSITION (accessor 0) cannot be read"), "{e}");
    // files that are devices would be read without end: refused before any reader opens them
    let e = obj_reason("mtllib /dev/zero\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(e.contains("MTL"), "{e}");
    let gltf_path = dir.join("zero.gltf");
    let mut zero = doc.clone();
    zero["buffers"] = serde_json::json!([{"byteLength": 48, "uri": "/dev/zero"}]);
    std::fs::write(&gltf_path, serde_json::to_vec(&zero).unwrap()).unwrap();
    let e = import_reason(import_gltf(&gltf_path, &ImportOptions::default()));
    assert!(
        e.contains("buffer 0 URI \"/dev/zero\"") && e.contains("not a regular file"),
        "{e}"
    );
    // an indices accessor the reader cannot reach is an error, not a triangle soup
    let mut unreadable = doc.clone();
    unreadable["accessors"][1]["byteOffset"] = 1_000_000.into();
    let e = import_reason(import_gltf_slice(&glb(&unreadable, &bin), &ImportOptions::default()));
    assert!(e.contains("indices (accessor 1) cannot be read"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A node listed under two parents would be read once per path (2^40 times for 40 such nodes):
/// glTF nodes must form a tree, and a file whose nodes do not is refused at once.
#[test]
fn node_graphs_that_are_not_trees_are_refused() {
    let mut bin = Vec::new();
    for x in [0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend_from_slice(&x.to_le_bytes());
    }
    let mut nodes: Vec<serde_json::Value> = (0..40)
        .map(|k| serde_json::json!({"children": [k + 1, k + 1]}))
        .collect();
    nodes.push(serde_json::json!({"mesh": 0}));
    let doc = |nodes: &[serde_json::Value], roots: &[usize]| {
        serde_json::json!({
            "asset": {"version": "2.0"}, "scenes": [{"nodes": roots}], "nodes": nodes,
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]}],
            "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
            "buffers": [{"byteLength": 36}]
        })
    };
    let e = import_reason(import_gltf_slice(
        &glb(&doc(&nodes, &[0]), &bin),
        &ImportOptions::default(),
    ));
    assert!(e.contains("node 1 has more than one parent"), "{e}");
    // a root that is also somebody's child
    let chain = [serde_json::json!({"children": [1]}), serde_json::json!({"mesh": 0})];
    let e = import_reason(import_gltf_slice(
        &glb(&doc(&chain, &[0, 1]), &bin),
        &ImportOptions::default(),
    ));
    assert!(e.contains("scene root node 1 is also another node's child"), "{e}");
    // the same chain as a tree imports
    let s = import_gltf_slice(&glb(&doc(&chain, &[0]), &bin), &ImportOptions::default());
    assert!(s.is_ok() || !import_reason(s).contains("parent"));
}

/// A 2x1 PNG: left texel red, right texel blue (sRGB).
fn red_blue_png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(2, 1, |x, _| {
        if x == 0 {
            image::Rgb([255, 0, 0])
        } else {
            image::Rgb([0, 0, 255])
        }
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// Base-colour textures are kept with the UVs for per-pixel sampling: the decoded RGBA texels
/// of the PNG, the file's TEXCOORD_0 as they are, the base colour factor in the material (no
/// vertex colours); an OBJ's `map_Kd` likewise, with its bottom-up `vt` flipped to top-down.
#[test]
fn textures_are_kept_with_their_uvs() {
    let png = red_blue_png();
    let pos: [[f32; 3]; 6] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [2.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [2.0, 1.0, 0.0],
    ];
    let uv: [[f32; 2]; 6] = [[0.1, 0.5], [0.2, 0.5], [0.3, 0.5], [0.6, 0.5], [0.8, 0.5], [1.9, 0.5]];
    let mut bin: Vec<u8> = Vec::new();
    for v in pos {
        for x in v {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    for v in uv {
        for x in v {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    let img_off = bin.len();
    bin.extend_from_slice(&png);
    let doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"name": "poster", "mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 0.5, 1.0],
            "baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}],
        "images": [{"bufferView": 2, "mimeType": "image/png"}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 6, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [3.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC2"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 72},
            {"buffer": 0, "byteOffset": 72, "byteLength": 48},
            {"buffer": 0, "byteOffset": img_off, "byteLength": png.len()}
        ],
        "buffers": [{"byteLength": bin.len()}]
    });
    let s = import_gltf_slice(&glb(&doc, &bin), &ImportOptions::default()).unwrap();
    let Shape::Mesh { mesh, .. } = s.objects[0].parts[0].shape else {
        panic!()
    };
    let m = &s.meshes[mesh as usize];
    let red_blue = gvln_scenes::MeshTexture::new(2, 1, vec![255, 0, 0, 255, 0, 0, 255, 255]).unwrap();
    assert_eq!(m.texture.as_ref(), Some(&red_blue));
    assert_eq!(m.uvs, uv);
    assert!(m.colors_rgb.is_empty());
    // factor (1, 1, 0.5) linear: 0.5 is sRGB 188
    assert_eq!(s.objects[0].parts[0].material.rgb, [255, 255, 188]);
    // u = 0.1 samples the left texel, 1.9 wraps to 0.9: the right one
    assert_eq!(red_blue.sample_rgb(uv[0][0], uv[0][1]), [255, 0, 0]);
    assert_eq!(red_blue.sample_rgb(uv[5][0], uv[5][1]), [0, 0, 255]);
    // the scene survives JSON with its texture
    let back: Scene = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(back.meshes, s.meshes);
    // parts that use one image share one decoded copy (88 KB of PNG decoded once per part was 3 GB)
    let mut twice = doc.clone();
    twice["nodes"] = serde_json::json!([{"name": "poster", "mesh": 0}, {"name": "poster", "mesh": 0}]);
    twice["scenes"] = serde_json::json!([{"nodes": [0, 1]}]);
    let s2 = import_gltf_slice(&glb(&twice, &bin), &ImportOptions::default()).unwrap();
    let textures: Vec<&gvln_scenes::MeshTexture> = s2.meshes.iter().filter_map(|m| m.texture.as_ref()).collect();
    assert_eq!(textures.len(), 2);
    assert!(std::sync::Arc::ptr_eq(&textures[0].rgba, &textures[1].rgba));

    let dir = temp_dir("tex");
    std::fs::write(dir.join("poster.png"), &png).unwrap();
    std::fs::write(dir.join("poster.mtl"), "newmtl paper\nKd 1 1 1\nmap_Kd poster.png\n").unwrap();
    let obj = "mtllib poster.mtl\no poster\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.1 0.9\nvt 0.2 0.9\nvt 0.3 0.9\n\
               v 2 0 0\nv 3 0 0\nv 2 1 0\nvt 0.6 0.1\nvt 0.7 0.1\nvt 0.8 0.1\nusemtl paper\nf 1/1 2/2 3/3\nf 4/4 5/5 6/6\n";
    std::fs::write(dir.join("poster.obj"), obj).unwrap();
    let s = import_obj(dir.join("poster.obj"), &ImportOptions::default()).unwrap();
    let Shape::Mesh { mesh, .. } = s.objects[0].parts[0].shape else {
        panic!()
    };
    let m = &s.meshes[mesh as usize];
    assert_eq!(m.texture.as_ref(), Some(&red_blue));
    let two = format!(
        "{obj}o again\nv 0 0 1\nv 1 0 1\nv 0 1 1\nvt 0.1 0.9\nvt 0.2 0.9\nvt 0.3 0.9\nusemtl paper\nf 7/7 8/8 9/9\n"
    );
    std::fs::write(dir.join("two.obj"), two).unwrap();
    let s2 = import_obj(dir.join("two.obj"), &ImportOptions::default()).unwrap();
    let textures: Vec<&gvln_scenes::MeshTexture> = s2.meshes.iter().filter_map(|m| m.texture.as_ref()).collect();
    assert_eq!(textures.len(), 2, "two objects, one material");
    assert!(std::sync::Arc::ptr_eq(&textures[0].rgba, &textures[1].rgba));
    // by position (file y is world z): vt (0.1, 0.9) at x = 0 becomes (0.1, 0.1), vt (0.6, 0.1) at x = 2 (0.6, 0.9)
    for (p, uv) in m.positions_m.iter().zip(&m.uvs) {
        let want = match (p[0] as i32, p[2] as i32) {
            (0, 0) => [0.1, 0.1],
            (1, 0) => [0.2, 0.1],
            (0, 1) => [0.3, 0.1],
            (2, 0) => [0.6, 0.9],
            (3, 0) => [0.7, 0.9],
            _ => [0.8, 0.9],
        };
        assert!(
            (uv[0] - want[0]).abs() < 1e-6 && (uv[1] - want[1]).abs() < 1e-6,
            "{p:?}: {uv:?}"
        );
    }
    let missing = "mtllib poster2.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl paper\nf 1 2 3\n";
    std::fs::write(dir.join("poster2.mtl"), "newmtl paper\nKd 1 1 1\nmap_Kd nowhere.png\n").unwrap();
    std::fs::write(dir.join("poster2.obj"), missing).unwrap();
    let e = import_reason(import_obj(dir.join("poster2.obj"), &ImportOptions::default()));
    assert!(e.contains("nowhere.png"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// An HM3D-style semantic mesh written in the test: triangles painted with the key colours of a
/// `*.semantic.txt` become one object per annotated object with its category and id; a colour
/// the table lacks becomes one object of the default category (then ids are 1..n in table
/// order); malformed tables are errors naming the line.
#[test]
fn hm3d_semantic_files_label_objects_by_vertex_colour() {
    use gvln_scenes::import::{import_hm3d_semantic, SemanticTable};
    // four triangles in the plane z = 0 (file y up: world z = file y), non-indexed; keys:
    // chair 0x0a8014 (two triangles), wall 0xff0001, and an unlisted 0x010203
    let keys: [[u8; 3]; 4] = [[0x0a, 0x80, 0x14], [0x0a, 0x80, 0x14], [0xff, 0x00, 0x01], [1, 2, 3]];
    let mut bin = Vec::new();
    for t in 0..4 {
        let x = 2.0 * t as f32;
        for p in [[x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x, 0.0, -1.0]] {
            for c in p {
                bin.extend_from_slice(&f32::to_le_bytes(c));
            }
        }
    }
    let col_off = bin.len();
    for k in keys {
        for _ in 0..3 {
            bin.extend_from_slice(&[k[0], k[1], k[2], 255]);
        }
    }
    let doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 12, "type": "VEC3", "min": [0.0, 0.0, -1.0], "max": [7.0, 0.0, 0.0]},
            {"bufferView": 1, "componentType": 5121, "normalized": true, "count": 12, "type": "VEC4"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": col_off},
            {"buffer": 0, "byteOffset": col_off, "byteLength": 48}
        ],
        "buffers": [{"byteLength": bin.len()}]
    });
    let dir = temp_dir("semantic");
    std::fs::write(dir.join("x.semantic.glb"), glb(&doc, &bin)).unwrap();
    let txt = "HM3D Semantic Annotations\n7,0A8014,\"Chair\",2\n12,FF0001,\"wall, painted\",-1\n";
    std::fs::write(dir.join("x.semantic.txt"), txt).unwrap();
    let s = import_hm3d_semantic(
        dir.join("x.semantic.glb"),
        dir.join("x.semantic.txt"),
        &ImportOptions::default(),
    )
    .unwrap();
    let got: Vec<(u16, &str, usize)> = s
        .objects
        .iter()
        .map(|o| {
            let Shape::Mesh { mesh, .. } = o.parts[0].shape else {
                panic!()
            };
            (o.id, o.category.as_str(), s.meshes[mesh as usize].triangles.len())
        })
        .collect();
    // the unlisted colour forces sequential ids
    assert_eq!(got, [(1, "chair", 2), (2, "wall, painted", 1), (3, "mesh", 1)]);
    // the chair's triangles are the first two (x in [0, 3]), in the world frame (z = file y = 0)
    let Shape::Mesh { mesh, .. } = s.objects[0].parts[0].shape else {
        panic!()
    };
    let m = &s.meshes[mesh as usize];
    assert!(m
        .positions_m
        .iter()
        .all(|p| p[0] <= 3.0 && p[2] == 0.0 && (0.0..=1.0).contains(&p[1])));
    // without the unlisted triangle the file's ids are kept
    let txt3 = format!("{txt}3,010203,\"rug\",0\n");
    std::fs::write(dir.join("y.semantic.txt"), txt3).unwrap();
    let s = import_hm3d_semantic(
        dir.join("x.semantic.glb"),
        dir.join("y.semantic.txt"),
        &ImportOptions::default(),
    )
    .unwrap();
    let ids: Vec<(u16, &str)> = s.objects.iter().map(|o| (o.id, o.category.as_str())).collect();
    assert_eq!(ids, [(7, "chair"), (12, "wall, painted"), (3, "rug")]);
    // bad tables: the line is named
    for (bad, want) in [
        ("1,0A80,\"chair\",0", "line 1: colour"),
        ("x\n0,0A8014,\"chair\",0", "line 2: object id"),
        (
            "1,0A8014,\"chair\",0\n2,0A8014,\"sofa\",1",
            "line 2: colour 0A8014 repeated",
        ),
        ("1,0A8014,chair,0", "line 1: expected"),
        ("header only", "no annotated object"),
    ] {
        let e = SemanticTable::parse(bad, "t.txt").unwrap_err().to_string();
        assert!(e.contains(want), "{bad:?}: {e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A reader panic (here gltf-json's index out of bounds on a POSITION naming accessor 9) is an import error, and
/// its "thread panicked at" text is not printed: the test runs the import in a child process (this
/// test binary again) and reads what it wrote to stderr.
#[test]
fn reader_panics_are_errors_without_a_panic_message() {
    let mut bin = Vec::new();
    for x in [0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 2.0] {
        bin.extend_from_slice(&x.to_le_bytes());
    }
    let doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 9}}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "SCALAR"}
        ],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 12}],
        "buffers": [{"byteLength": 48}]
    });
    if std::env::var_os("GVLN_CHILD_IMPORT").is_some() {
        let e = import_reason(import_gltf_slice(&glb(&doc, &bin), &ImportOptions::default()));
        eprintln!("child error: {e}");
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "reader_panics_are_errors_without_a_panic_message",
            "--nocapture",
        ])
        .env("GVLN_CHILD_IMPORT", "1")
        .env_remove("RUST_BACKTRACE")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("child error: malformed file (the reader failed:"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
