//! [`SemanticTable`]: HM3D-style semantic annotations (`*.semantic.txt`), and
//! [`import_hm3d_semantic`], which splits a semantic mesh into labelled objects by them.
//!
//! The text file has an optional header line, then one object per line:
//! `id,RRGGBB,"category",region` (the id a positive integer, the colour 6 hex digits, the
//! category in double quotes and possibly holding commas, the region an integer, -1 for none).
//! The semantic `.glb` paints every triangle of an object with that colour (glTF `COLOR_0`, read
//! as raw bytes). Each annotated object becomes one [`crate::Object`] with the file's category and,
//! when every id fits, the file's id as its instance id (else 1..n in table order); triangles of a
//! colour the table does not list become one object (last) of the import's default category. Regions
//! are parsed ([`SemanticEntry::region`]) but not turned into rooms: an imported scan has no room
//! polygons.

use std::collections::BTreeMap;
use std::path::Path;

use super::{build_scene, import_gltf, ImportOptions, PendingObject, SceneFacts};
use crate::error::{Result, SceneError};
use crate::scene::{Material, Pattern, Scene, Shape};
use crate::scene_mesh::SceneMesh;

/// One annotated object of a semantic file.
#[derive(Clone, Debug, PartialEq)]
pub struct SemanticEntry {
    /// The file's object id (positive).
    pub id: u32,
    /// Its key colour in the semantic mesh (sRGB bytes as written in hex).
    pub rgb: [u8; 3],
    /// Category, lowercased and trimmed.
    pub category: String,
    /// Region (room) index, `-1` for none.
    pub region: i64,
}

/// The entries of a `*.semantic.txt` file, in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SemanticTable {
    /// The annotated objects.
    pub entries: Vec<SemanticEntry>,
}

impl SemanticTable {
    /// Parse the text of a semantic file; `shown` names it in errors. Errors name the line.
    pub fn parse(text: &str, shown: &str) -> Result<SemanticTable> {
        let err = |line: usize, reason: String| SceneError::Import {
            path: shown.to_string(),
            reason: format!("line {line}: {reason}"),
        };
        let mut entries = Vec::new();
        let mut ids = std::collections::HashSet::new();
        let mut colours = std::collections::HashSet::new();
        for (k, raw) in text.lines().enumerate() {
            let line = raw.trim();
            // a header ("HM3D Semantic Annotations") or blank line carries no object
            if line.is_empty() || (k == 0 && !line.starts_with(|c: char| c.is_ascii_digit())) {
                continue;
            }
            let (Some(q0), Some(q1)) = (line.find('"'), line.rfind('"')) else {
                return Err(err(
                    k + 1,
                    format!("expected id,RRGGBB,\"category\",region, found {line:?}"),
                ));
            };
            if q1 <= q0 {
                return Err(err(k + 1, format!("unterminated category in {line:?}")));
            }
            let head: Vec<&str> = line[..q0].split(',').map(str::trim).collect();
            let tail = line[q1 + 1..].trim().trim_start_matches(',').trim();
            if head.len() != 3 || !head[2].is_empty() {
                return Err(err(
                    k + 1,
                    format!("expected id,RRGGBB,\"category\",region, found {line:?}"),
                ));
            }
            let id: u32 = head[0].parse().ok().filter(|&i| i > 0).ok_or_else(|| {
                err(
                    k + 1,
                    format!("object id must be a positive integer, found {:?}", head[0]),
                )
            })?;
            let hex = head[1];
            if hex.len() != 6 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
                return Err(err(k + 1, format!("colour must be 6 hex digits, found {hex:?}")));
            }
            let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).expect("checked hex");
            let rgb = [byte(0), byte(2), byte(4)];
            let region: i64 = tail
                .parse()
                .map_err(|_| err(k + 1, format!("region must be an integer, found {tail:?}")))?;
            if !ids.insert(id) {
                return Err(err(k + 1, format!("object id {id} repeated")));
            }
            if !colours.insert(rgb) {
                return Err(err(k + 1, format!("colour {hex} repeated")));
            }
            let category = line[q0 + 1..q1].trim().to_lowercase();
            entries.push(SemanticEntry {
                id,
                rgb,
                category,
                region,
            });
        }
        if entries.is_empty() {
            return Err(SceneError::Import {
                path: shown.to_string(),
                reason: "no annotated object".into(),
            });
        }
        Ok(SemanticTable { entries })
    }
}

/// Import an HM3D-style semantic mesh (`*.semantic.glb`, vertex colours = object keys) with its
/// `*.semantic.txt` table: one object per annotated object (see the module doc). `options` give
/// the frame change and offset as for [`import_gltf`].
pub fn import_hm3d_semantic(
    glb: impl AsRef<Path>,
    semantic_txt: impl AsRef<Path>,
    options: &ImportOptions,
) -> Result<Scene> {
    let (glb, txt) = (glb.as_ref(), semantic_txt.as_ref());
    let shown = txt.display().to_string();
    let text = std::fs::read_to_string(txt).map_err(|e| SceneError::Import {
        path: shown.clone(),
        reason: format!("cannot read it: {e}"),
    })?;
    let table = SemanticTable::parse(&text, &shown)?;
    let raw = import_gltf(
        glb,
        &ImportOptions {
            raw_vertex_colors: true,
            ..options.clone()
        },
    )?;
    split_by_semantics(&raw, &table, options, &glb.display().to_string())
}

/// One semantic object's triangles being collected: positions, triangles, double-sided.
type Group = (Vec<[f32; 3]>, Vec<[u32; 3]>, bool);

/// Regroup the triangles of `raw` (imported with raw vertex colours) by the table's colours.
fn split_by_semantics(raw: &Scene, table: &SemanticTable, options: &ImportOptions, shown: &str) -> Result<Scene> {
    let by_colour: std::collections::HashMap<[u8; 3], usize> =
        table.entries.iter().enumerate().map(|(i, e)| (e.rgb, i)).collect();
    // entry index (usize::MAX: not in the table) -> (positions, triangles, double-sided)
    let mut groups: BTreeMap<usize, Group> = BTreeMap::new();
    for obj in &raw.objects {
        for part in &obj.parts {
            let Shape::Mesh { mesh, .. } = part.shape else { continue };
            let m = &raw.meshes[mesh as usize];
            if m.colors_rgb.is_empty() {
                return Err(SceneError::Import {
                    path: shown.to_string(),
                    reason: format!("object {:?} has no vertex colours: not a semantic mesh", obj.category),
                });
            }
            for t in &m.triangles {
                // a triangle's key is its first vertex's colour (all three agree in a semantic mesh)
                let key = by_colour
                    .get(&m.colors_rgb[t[0] as usize])
                    .copied()
                    .unwrap_or(usize::MAX);
                let g = groups.entry(key).or_default();
                let base = g.0.len() as u32;
                g.0.extend(t.map(|v| m.positions_m[v as usize]));
                g.1.push([base, base + 1, base + 2]);
                g.2 |= m.double_sided;
            }
        }
    }
    let objects = groups
        .into_iter()
        .map(|(key, (positions_m, triangles, double_sided))| {
            let e = table.entries.get(key);
            let rgb = e.map_or([128; 3], |e| e.rgb);
            PendingObject {
                category: e.map_or_else(|| options.default_category.clone(), |e| e.category.clone()),
                wanted_id: e.and_then(|e| u16::try_from(e.id).ok()),
                room: None,
                collides: None,
                meshes: vec![(
                    SceneMesh {
                        positions_m,
                        triangles,
                        double_sided,
                        ..Default::default()
                    },
                    Material::new(rgb, Pattern::Plain),
                )],
            }
        })
        .collect();
    build_scene(
        shown,
        objects,
        SceneFacts::default(),
        options.name.clone().unwrap_or_else(|| raw.name.clone()),
    )
}
