//! Importers of scanned or authored scenes: glTF 2.0 / GLB ([`import_gltf`], via the `gltf`
//! crate) and Wavefront OBJ + MTL ([`import_obj`], via `tobj`), into a [`Scene`] whose objects
//! are made of [`crate::Shape::Mesh`] parts.
//!
//! **Frame change at this boundary:** files are Y-up by default ([`UpAxis::Y`], as glTF and
//! Habitat/HM3D scans are); positions become world Z-up (DESIGN §2), then
//! [`ImportOptions::offset_m`] is added. Every error is a [`SceneError::Import`] naming the file
//! and what is wrong; a malformed file never panics (the third-party readers run behind
//! `catch_unwind` as a last guard).
//!
//! What is read, for both formats: triangles (polygons fan-triangulated), object names as
//! categories, per-vertex colours, the base colour (glTF `baseColorFactor`, MTL `Kd`, taken as
//! linear RGB), and the base-colour texture kept with the `TEXCOORD_0` UVs
//! ([`crate::MeshTexture`]; the renderer samples it per pixel, nearest texel, repeat).
//! Files written by our own exporter ([`crate::to_glb`]) carry their instance ids, categories,
//! rooms, collision flags, patterns and the house's rooms, doors and bounds, and round-trip them.

mod gltf_import;
mod import_options;
mod obj_import;
mod semantic_table;

pub use gltf_import::{import_gltf, import_gltf_slice};
pub use import_options::{ImportOptions, UpAxis};
pub use obj_import::import_obj;
pub use semantic_table::{import_hm3d_semantic, SemanticEntry, SemanticTable};

use crate::error::{Result, SceneError};
use crate::scene::{category, Door, InstanceId, Material, Object, Rect, Room, Scene};
use crate::scene_mesh::SceneMesh;

/// Import a mesh scene by file extension: `.glb`/`.gltf` or `.obj`.
pub fn import_scene_file(path: impl AsRef<std::path::Path>, options: &ImportOptions) -> Result<Scene> {
    let path = path.as_ref();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "glb" | "gltf" => import_gltf(path, options),
        "obj" => import_obj(path, options),
        _ => Err(SceneError::Import {
            path: path.display().to_string(),
            reason: format!("unknown mesh file extension {ext:?} (expected .glb, .gltf or .obj)"),
        }),
    }
}

/// Whether a scene file path names a mesh file the importers read.
pub fn is_mesh_file(path: impl AsRef<std::path::Path>) -> bool {
    matches!(
        path.as_ref()
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref(),
        Some("glb" | "gltf" | "obj")
    )
}

/// One object as read from a file, before instance ids are settled.
pub(crate) struct PendingObject {
    pub category: String,
    /// Instance id the file asks for (our own exports), kept when every object's is usable.
    pub wanted_id: Option<InstanceId>,
    pub room: Option<u32>,
    pub collides: Option<bool>,
    pub meshes: Vec<(SceneMesh, Material)>,
}

/// Scene-level facts a file may carry (our own exports do).
#[derive(Default)]
pub(crate) struct SceneFacts {
    pub name: Option<String>,
    pub seed: Option<u64>,
    pub bounds_m: Option<Rect>,
    pub wall_height_m: Option<f32>,
    pub rooms: Vec<Room>,
    pub doors: Vec<Door>,
}

/// Category from a node or object name: our exporter's label `"{category} {id}"` loses its id;
/// other names are kept (lowercased, trimmed).
pub(crate) fn category_from_name(name: &str) -> Option<String> {
    let name = name.trim();
    if name.is_empty() {
        return None;
    }
    let base = match name.rsplit_once(' ') {
        Some((head, tail)) if !head.trim().is_empty() && tail.bytes().all(|b| b.is_ascii_digit()) => head,
        _ => name,
    };
    Some(base.trim().to_lowercase())
}

/// Largest horizontal extent of an imported scene, metres: building scans span tens of metres,
/// and the navigation grid (5 cm cells, at most 2^26 of them) covers about 400 m at most.
pub const MAX_EXTENT_M: f32 = 1000.0;

/// Assemble and validate the scene: ids, mesh parts, bounds.
pub(crate) fn build_scene(
    path: &str,
    objects: Vec<PendingObject>,
    facts: SceneFacts,
    default_name: String,
) -> Result<Scene> {
    let err = |reason: String| SceneError::Import {
        path: path.to_string(),
        reason,
    };
    let objects: Vec<PendingObject> = objects.into_iter().filter(|o| !o.meshes.is_empty()).collect();
    if objects.is_empty() {
        return Err(err("no triangles found (no mesh with a triangle primitive)".into()));
    }
    if objects.len() > InstanceId::MAX as usize {
        return Err(err(format!(
            "{} objects, more than the {} instance ids",
            objects.len(),
            InstanceId::MAX
        )));
    }
    // keep the file's ids only if all are present, non-zero and distinct
    let mut seen = std::collections::HashSet::new();
    let keep_ids = objects
        .iter()
        .all(|o| o.wanted_id.is_some_and(|id| id != 0 && seen.insert(id)));
    let room_ids: std::collections::HashSet<u32> = facts.rooms.iter().map(|r| r.id).collect();
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    let mut scene = Scene::empty(
        facts.name.clone().unwrap_or(default_name),
        Rect::new([0.0, 0.0], [1.0, 1.0]),
        2.6,
    );
    for (k, o) in objects.into_iter().enumerate() {
        let id = if keep_ids {
            o.wanted_id.expect("checked above")
        } else {
            k as InstanceId + 1
        };
        let mut parts = Vec::new();
        for (m, material) in o.meshes {
            if let Some((v, p)) = m
                .positions_m
                .iter()
                .enumerate()
                .find(|(_, p)| !p.iter().all(|c| c.is_finite()))
            {
                return Err(err(format!(
                    "object {k} ({:?}): vertex {v} is not finite ({p:?} m in the world frame)",
                    o.category
                )));
            }
            let index = scene.meshes.len() as u32;
            let Some(part) = m.part(index, material) else { continue };
            if let Some((a, b)) = m.bounds_m() {
                for j in 0..3 {
                    lo[j] = lo[j].min(a[j]);
                    hi[j] = hi[j].max(b[j]);
                }
            }
            scene.meshes.push(m);
            parts.push(part);
        }
        if parts.is_empty() {
            continue;
        }
        let (mut plo, mut phi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in &parts {
            if let crate::Shape::Mesh { half_extents_m: h, .. } = p.shape {
                for j in 0..3 {
                    plo[j] = plo[j].min(p.center_m[j] - h[j]);
                    phi[j] = phi[j].max(p.center_m[j] + h[j]);
                }
            }
        }
        let cat = o.category;
        // floors and ceilings are not obstacles (the agent stands on the one and never reaches
        // the other), as in generated houses
        let collides = o.collides.unwrap_or(cat != category::FLOOR && cat != category::CEILING);
        scene.objects.push(Object {
            id,
            room: o.room.filter(|r| room_ids.contains(r)),
            // footprint centre on the object's lowest point, like furniture
            position_m: [0.5 * (plo[0] + phi[0]), 0.5 * (plo[1] + phi[1]), plo[2]],
            yaw_rad: 0.0,
            collides,
            parts,
            category: cat,
        });
    }
    if !lo.iter().chain(&hi).all(|v| v.is_finite()) {
        return Err(err("no finite vertex".into()));
    }
    // a stray far vertex would otherwise surface as a navigation grid too large for its cell size
    let (w, d) = (hi[0] - lo[0], hi[1] - lo[1]);
    if w.max(d) > MAX_EXTENT_M {
        return Err(err(format!(
            "the geometry spans {w:.0} x {d:.0} m (x {} to {}, y {} to {} m in the world frame), more than {MAX_EXTENT_M} m: a vertex far from the rest, or the wrong unit or --mesh-up?",
            lo[0], hi[0], lo[1], hi[1]
        )));
    }
    scene.bounds_m = facts.bounds_m.unwrap_or_else(|| {
        // a hair of margin so geometry on the bounds still has grid cells around it
        let m = 0.05;
        Rect::new([lo[0] - m, lo[1] - m], [hi[0] + m, hi[1] + m])
    });
    scene.wall_height_m = facts.wall_height_m.unwrap_or_else(|| {
        if hi[2] - lo[2].max(0.0) > 0.1 {
            hi[2] - lo[2].max(0.0)
        } else {
            2.6
        }
    });
    scene.seed = facts.seed;
    scene.rooms = facts.rooms;
    scene.doors = facts.doors;
    scene
        .validate()
        .map_err(|e| err(format!("the imported scene is invalid: {e}")))?;
    Ok(scene)
}

thread_local! {
    /// Whether this thread is inside [`guarded`], whose panics are reported as import errors.
    static IN_GUARD: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Run a third-party reader, turning a panic inside it into an import error. The panic's own
/// message ("thread panicked at ...") is not printed: the error carries it.
pub(crate) fn guarded<T>(path: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
    static QUIET_HOOK: std::sync::Once = std::sync::Once::new();
    QUIET_HOOK.call_once(|| {
        // panics elsewhere (other threads, or this one outside a reader) still go to the hook
        // that was installed before
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_GUARD.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
    let outer = IN_GUARD.with(|g| g.replace(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    IN_GUARD.with(|g| g.set(outer));
    result.unwrap_or_else(|p| {
        let what = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Err(SceneError::Import {
            path: path.to_string(),
            reason: format!("malformed file (the reader failed: {what})"),
        })
    })
}

/// `Err(the first value)` unless every value is finite and in [0, 1] (linear colour).
pub(crate) fn check_unit(values: &[f32]) -> std::result::Result<(), f32> {
    match values.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        Some(&v) => Err(v),
        None => Ok(()),
    }
}

/// Linear [0, 1] to sRGB 8-bit.
pub(crate) fn linear_to_srgb_u8(l: f32) -> u8 {
    let l = if l.is_nan() { 0.0 } else { l.clamp(0.0, 1.0) };
    let s = if l <= 0.003_130_8 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (255.0 * s).round().clamp(0.0, 255.0) as u8
}
