//! [`SceneMesh`]: world-frame triangles of an imported (scanned or authored) scene part.
//!
//! A mesh part is an ordinary [`Part`] whose shape is [`Shape::Mesh`]: it keeps the part's
//! material (base colour and pattern), belongs to an [`crate::Object`] with an instance id and
//! category like any primitive, and its triangles live here, already in the world frame (Z up,
//! metres), so no consumer composes transforms.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SceneError};
use crate::mesh_texture::MeshTexture;
use crate::scene::{Material, Part, Shape};

/// Triangles in the world frame, with optional per-vertex colours and an optional base-colour
/// texture mapped through per-vertex UVs (glTF `TEXCOORD_0`, OBJ `vt`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneMesh {
    /// Vertex positions, world frame, metres.
    pub positions_m: Vec<[f32; 3]>,
    /// Vertex indices; the front face winds counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex sRGB colour (empty: the part material's colour everywhere).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub colors_rgb: Vec<[u8; 3]>,
    /// Both faces are visible (glTF `doubleSided`); otherwise back faces are culled.
    #[serde(default)]
    pub double_sided: bool,
    /// Per-vertex texture coordinates in glTF's convention (see [`MeshTexture`]); empty, or one
    /// per vertex when there is a texture.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub uvs: Vec<[f32; 2]>,
    /// Base-colour texture sampled per pixel through [`SceneMesh::uvs`], multiplied by the vertex
    /// (or material) colour; `None`: no texture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<MeshTexture>,
}

impl SceneMesh {
    /// The closed axis-aligned box `lo`..`hi` as 12 outward-wound (counter-clockwise seen from outside)
    /// triangles over its 8 corners, without colours: the simplest closed mesh, for tests and fixtures.
    pub fn cuboid(lo: [f32; 3], hi: [f32; 3]) -> SceneMesh {
        let corner = |i: usize| {
            [
                if i & 1 == 0 { lo[0] } else { hi[0] },
                if i & 2 == 0 { lo[1] } else { hi[1] },
                if i & 4 == 0 { lo[2] } else { hi[2] },
            ]
        };
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        SceneMesh {
            positions_m: (0..8).map(corner).collect(),
            triangles,
            colors_rgb: Vec::new(),
            double_sided: false,
            uvs: Vec::new(),
            texture: None,
        }
    }

    /// Axis-aligned bounds `(min, max)` of the vertices that triangles use, or `None` if there are
    /// no triangles. Indices out of range are skipped (see [`SceneMesh::validate`]).
    pub fn bounds_m(&self) -> Option<([f32; 3], [f32; 3])> {
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        let mut any = false;
        for t in &self.triangles {
            for &v in t {
                let Some(p) = self.positions_m.get(v as usize) else {
                    continue;
                };
                any = true;
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        any.then_some((lo, hi))
    }

    /// The part that shows this mesh as `scene.meshes[index]`: centred on the mesh's bounding
    /// box, yaw 0. `None` for a mesh without triangles.
    pub fn part(&self, index: u32, material: Material) -> Option<Part> {
        let (lo, hi) = self.bounds_m()?;
        Some(Part {
            shape: Shape::Mesh {
                mesh: index,
                half_extents_m: std::array::from_fn(|k| 0.5 * (hi[k] - lo[k])),
            },
            center_m: std::array::from_fn(|k| 0.5 * (lo[k] + hi[k])),
            yaw_rad: 0.0,
            material,
        })
    }

    /// The three corners of triangle `t` (world metres). Panics if `t` or an index is out of
    /// range, which [`SceneMesh::validate`] excludes.
    pub fn triangle(&self, t: usize) -> [[f32; 3]; 3] {
        self.triangles[t].map(|i| self.positions_m[i as usize])
    }

    /// Check the invariants consumers rely on; `field` prefixes the named offending field.
    pub fn validate(&self, field: &str) -> Result<()> {
        if self.triangles.is_empty() {
            return Err(SceneError::invalid(format!("{field}.triangles"), "must not be empty"));
        }
        for (i, p) in self.positions_m.iter().enumerate() {
            if let Some(k) = (0..3).find(|&k| !p[k].is_finite()) {
                return Err(SceneError::invalid(
                    format!("{field}.positions_m[{i}][{k}]"),
                    format!("must be finite, found {}", p[k]),
                ));
            }
        }
        let n = self.positions_m.len();
        for (i, t) in self.triangles.iter().enumerate() {
            if let Some(k) = (0..3).find(|&k| t[k] as usize >= n) {
                return Err(SceneError::invalid(
                    format!("{field}.triangles[{i}][{k}]"),
                    format!("vertex {} out of range (the mesh has {n} vertices)", t[k]),
                ));
            }
        }
        if !self.colors_rgb.is_empty() && self.colors_rgb.len() != n {
            return Err(SceneError::invalid(
                format!("{field}.colors_rgb"),
                format!(
                    "has {} colours for {n} vertices (empty or one per vertex)",
                    self.colors_rgb.len()
                ),
            ));
        }
        match (&self.texture, self.uvs.len()) {
            (None, 0) => {}
            (None, _) => {
                return Err(SceneError::invalid(
                    format!("{field}.uvs"),
                    "texture coordinates without a texture",
                ))
            }
            (Some(t), k) => {
                t.validate(&format!("{field}.texture"))?;
                if k != n {
                    return Err(SceneError::invalid(
                        format!("{field}.uvs"),
                        format!("has {k} texture coordinates for {n} vertices (a texture needs one per vertex)"),
                    ));
                }
                if let Some((i, j)) = self
                    .uvs
                    .iter()
                    .enumerate()
                    .find_map(|(i, uv)| (0..2).find(|&j| !uv[j].is_finite()).map(|j| (i, j)))
                {
                    return Err(SceneError::invalid(
                        format!("{field}.uvs[{i}][{j}]"),
                        format!("must be finite, found {}", self.uvs[i][j]),
                    ));
                }
            }
        }
        Ok(())
    }
}
