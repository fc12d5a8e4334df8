//! [`TriMesh`]: a scene's parts triangulated, for renderers and exporters.
//!
//! Boxes become 12 triangles with flat normals (24 vertices); upright cylinders become an n-gon
//! prism whose segment count keeps the chord error (sagitta) under [`CYLINDER_MAX_SAGITTA_M`], so
//! a rendered silhouette stays within a few millimetres of the analytic shape. Triangles wind
//! counter-clockwise seen from outside (outward normals), which renderers use for back-face culling.
//! [`Shape::Mesh`] parts contribute their [`SceneMesh`] triangles as they are (twice, once per
//! winding, when double-sided), with flat normals, and their per-vertex colours in
//! [`TriMesh::colors_rgb`].

use crate::mesh_texture::MeshTexture;
use crate::scene::{InstanceId, Material, Part, Scene, SceneMesh, Shape};

/// Largest distance between a cylinder and its polygonal approximation, metres.
pub const CYLINDER_MAX_SAGITTA_M: f32 = 0.002;

/// Triangles of a whole scene, with per-triangle instance id and material.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions in the world frame, metres.
    pub positions_m: Vec<[f32; 3]>,
    /// Unit vertex normals in the world frame.
    pub normals: Vec<[f32; 3]>,
    /// Vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Instance id of each triangle's object.
    pub triangle_instance: Vec<InstanceId>,
    /// Index into [`TriMesh::materials`] of each triangle.
    pub triangle_material: Vec<u16>,
    /// Distinct materials.
    pub materials: Vec<Material>,
    /// For each object in scene order: the range of triangles it owns.
    pub object_triangles: Vec<std::ops::Range<u32>>,
    /// Per-vertex sRGB colour, or empty when no part has vertex colours (then every vertex has
    /// its triangle material's colour). Once non-empty it holds one colour per vertex.
    pub colors_rgb: Vec<[u8; 3]>,
    /// Per-vertex texture coordinates (see [`MeshTexture`]): empty when no part is textured,
    /// else one per vertex (`[0, 0]` on untextured parts).
    pub uvs: Vec<[f32; 2]>,
    /// The textured parts' textures.
    pub textures: Vec<MeshTexture>,
    /// Index into [`TriMesh::textures`] of each triangle (`None`: untextured): empty when no
    /// part is textured, else one entry per triangle.
    pub triangle_texture: Vec<Option<u32>>,
}

/// Number of segments for a cylinder of this radius (between 8 and 64).
pub fn cylinder_segments(radius_m: f32) -> usize {
    let c = (1.0 - CYLINDER_MAX_SAGITTA_M / radius_m.max(1e-6)).clamp(-1.0, 1.0);
    let n = (std::f32::consts::PI / c.acos()).ceil() as usize;
    n.clamp(8, 64)
}

impl TriMesh {
    /// Triangulate every part of every object of the scene.
    pub fn from_scene(scene: &Scene) -> TriMesh {
        let mut mesh = TriMesh::default();
        for obj in &scene.objects {
            let start = mesh.triangles.len() as u32;
            for part in &obj.parts {
                match part.shape {
                    Shape::Mesh { mesh: m, .. } => {
                        // a dangling index is a validation error; an unvalidated scene skips it
                        if let Some(src) = scene.meshes.get(m as usize) {
                            mesh.push_mesh(src, part.material, obj.id);
                        }
                    }
                    _ => mesh.push_part(part, obj.id),
                }
            }
            mesh.object_triangles.push(start..mesh.triangles.len() as u32);
        }
        mesh
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    fn material_index(&mut self, m: Material) -> u16 {
        if let Some(i) = self.materials.iter().position(|x| *x == m) {
            return i as u16;
        }
        self.materials.push(m);
        (self.materials.len() - 1) as u16
    }

    /// Append a mesh part's triangles (world frame) with `material`; vertex indices out of
    /// range and non-finite vertices are skipped (validation rejects them).
    pub fn push_mesh(&mut self, src: &SceneMesh, material: Material, instance: InstanceId) {
        let mat = self.material_index(material);
        let coloured = !src.colors_rgb.is_empty() || !self.colors_rgb.is_empty();
        if coloured && self.colors_rgb.len() < self.positions_m.len() {
            self.fill_colors();
        }
        let n = src.positions_m.len();
        // a texture needs one finite UV per vertex (validation); otherwise the part is untextured
        let texture = src.texture.as_ref().filter(|t| {
            t.validate("").is_ok() && src.uvs.len() == n && src.uvs.iter().flatten().all(|c| c.is_finite())
        });
        let tex_index = texture.map(|t| {
            self.textures.push(t.clone());
            (self.textures.len() - 1) as u32
        });
        if tex_index.is_some() {
            self.uvs.resize(self.positions_m.len(), [0.0; 2]);
            self.triangle_texture.resize(self.triangles.len(), None);
        }
        // once a part is textured, every vertex has a UV and every triangle a texture entry
        let textured = !self.textures.is_empty();
        for &ti in &spatial_order(src) {
            let t = &src.triangles[ti as usize];
            if t.iter().any(|&v| v as usize >= n) {
                continue;
            }
            let p = t.map(|v| src.positions_m[v as usize]);
            let e1 = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
            let e2 = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
            let c = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            let len = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            // degenerate or non-finite triangles have no normal and cover nothing
            if !(len.is_finite() && len > 0.0) {
                continue;
            }
            let nrm = c.map(|x| x / len);
            let windings: &[[usize; 3]] = if src.double_sided {
                &[[0, 1, 2], [0, 2, 1]]
            } else {
                &[[0, 1, 2]]
            };
            for (w, order) in windings.iter().enumerate() {
                let base = self.positions_m.len() as u32;
                let sign = if w == 0 { 1.0 } else { -1.0 };
                for &k in order {
                    self.positions_m.push(p[k]);
                    self.normals.push(nrm.map(|x| sign * x));
                    if coloured {
                        let rgb = src.colors_rgb.get(t[k] as usize).copied().unwrap_or(material.rgb);
                        self.colors_rgb.push(rgb);
                    }
                    if textured {
                        let uv = if tex_index.is_some() {
                            src.uvs[t[k] as usize]
                        } else {
                            [0.0; 2]
                        };
                        self.uvs.push(uv);
                    }
                }
                self.push_tri([base, base + 1, base + 2], instance, mat);
                if textured {
                    *self.triangle_texture.last_mut().expect("pushed above") = tex_index;
                }
            }
        }
    }

    /// Give every vertex so far its triangle material's colour (the first time a part brings
    /// vertex colours).
    fn fill_colors(&mut self) {
        let mut c = vec![[0u8; 3]; self.positions_m.len()];
        for (t, &m) in self.triangles.iter().zip(&self.triangle_material) {
            for &v in t {
                c[v as usize] = self.materials[m as usize].rgb;
            }
        }
        self.colors_rgb = c;
    }

    /// Append one primitive part's triangles. A [`Shape::Mesh`] part needs its scene's mesh
    /// ([`TriMesh::push_mesh`]) and adds nothing here.
    pub fn push_part(&mut self, part: &Part, instance: InstanceId) {
        let mat = self.material_index(part.material);
        let (s, c) = part.yaw_rad.sin_cos();
        let [cx, cy, cz] = part.center_m;
        // local (x, y, z) -> world, rotating about +Z by the part's yaw
        let to_world = |p: [f32; 3]| [cx + c * p[0] - s * p[1], cy + s * p[0] + c * p[1], cz + p[2]];
        let rot = |n: [f32; 3]| [c * n[0] - s * n[1], s * n[0] + c * n[1], n[2]];
        match part.shape {
            Shape::Box {
                half_extents_m: [hx, hy, hz],
            } => {
                // (normal, u axis, v axis) per face; u x v = normal so the quad winds CCW outside.
                let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
                    ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
                    ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
                    ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
                    ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
                    ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
                    ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
                ];
                let h = [hx, hy, hz];
                for (n, u, v) in faces {
                    let base = self.positions_m.len() as u32;
                    for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                        let p: [f32; 3] = std::array::from_fn(|k| (n[k] + su * u[k] + sv * v[k]) * h[k]);
                        self.positions_m.push(to_world(p));
                        self.normals.push(rot(n));
                    }
                    self.push_tri([base, base + 1, base + 2], instance, mat);
                    self.push_tri([base, base + 2, base + 3], instance, mat);
                }
            }
            Shape::Cylinder {
                radius_m: r,
                half_height_m: hh,
            } => {
                let n = cylinder_segments(r);
                let ang = |i: usize| 2.0 * std::f32::consts::PI * (i % n) as f32 / n as f32;
                // side: two rings with radial normals
                let side = self.positions_m.len() as u32;
                for i in 0..n {
                    let (sa, ca) = ang(i).sin_cos();
                    for z in [-hh, hh] {
                        self.positions_m.push(to_world([r * ca, r * sa, z]));
                        self.normals.push(rot([ca, sa, 0.0]));
                    }
                }
                for i in 0..n as u32 {
                    let j = (i + 1) % n as u32;
                    let (b0, t0, b1, t1) = (side + 2 * i, side + 2 * i + 1, side + 2 * j, side + 2 * j + 1);
                    self.push_tri([b0, b1, t1], instance, mat);
                    self.push_tri([b0, t1, t0], instance, mat);
                }
                // caps: fans around a centre vertex
                for (z, nz) in [(hh, 1.0f32), (-hh, -1.0f32)] {
                    let centre = self.positions_m.len() as u32;
                    self.positions_m.push(to_world([0.0, 0.0, z]));
                    self.normals.push([0.0, 0.0, nz]);
                    for i in 0..n {
                        let (sa, ca) = ang(i).sin_cos();
                        self.positions_m.push(to_world([r * ca, r * sa, z]));
                        self.normals.push([0.0, 0.0, nz]);
                    }
                    for i in 0..n as u32 {
                        let (a, b) = (centre + 1 + i, centre + 1 + (i + 1) % n as u32);
                        if nz > 0.0 {
                            self.push_tri([centre, a, b], instance, mat);
                        } else {
                            self.push_tri([centre, b, a], instance, mat);
                        }
                    }
                }
            }
            Shape::Mesh { .. } => {}
        }
        if !self.colors_rgb.is_empty() {
            self.colors_rgb.resize(self.positions_m.len(), part.material.rgb);
        }
        if !self.textures.is_empty() {
            self.uvs.resize(self.positions_m.len(), [0.0; 2]);
        }
    }

    fn push_tri(&mut self, t: [u32; 3], instance: InstanceId, mat: u16) {
        self.triangles.push(t);
        self.triangle_instance.push(instance);
        self.triangle_material.push(mat);
        if !self.textures.is_empty() {
            self.triangle_texture.push(None);
        }
    }
}

/// Triangle indices of `m` in Morton (Z-curve) order of their centroids (10 bits per axis over
/// the mesh's box): consecutive triangles are then near each other, which keeps a renderer's
/// culling groups of consecutive triangles small for any file order. Small meshes keep theirs.
fn spatial_order(m: &SceneMesh) -> Vec<u32> {
    let all: Vec<u32> = (0..m.triangles.len() as u32).collect();
    let n = m.positions_m.len();
    let Some((lo, hi)) = m.bounds_m() else { return all };
    if m.triangles.len() <= 64 {
        return all;
    }
    let spread = |x: u32| {
        // 10 bits -> every third bit of 30
        let mut x = x & 0x3ff;
        x = (x | (x << 16)) & 0x0300_00ff;
        x = (x | (x << 8)) & 0x0300_f00f;
        x = (x | (x << 4)) & 0x030c_30c3;
        (x | (x << 2)) & 0x0924_9249
    };
    let code = |t: &[u32; 3]| -> u32 {
        if t.iter().any(|&v| v as usize >= n) {
            return u32::MAX;
        }
        let mut c = 0;
        for k in 0..3 {
            let mean = t.iter().map(|&v| m.positions_m[v as usize][k]).sum::<f32>() / 3.0;
            let span = (hi[k] - lo[k]).max(1e-6);
            let q = (((mean - lo[k]) / span) * 1023.0).clamp(0.0, 1023.0) as u32;
            c |= spread(q) << k;
        }
        c
    };
    let codes: Vec<u32> = m.triangles.iter().map(code).collect();
    let mut order = all;
    // stable: equal codes keep file order, so the result is deterministic
    order.sort_by_key(|&i| codes[i as usize]);
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Pattern, Rect};

    fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
    fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    fn mesh_of(shape: Shape, yaw: f32) -> TriMesh {
        let mut m = TriMesh::default();
        let part = Part {
            shape,
            center_m: [1.0, 2.0, 0.5],
            yaw_rad: yaw,
            material: Material::new([1, 2, 3], Pattern::Plain),
        };
        m.push_part(&part, 7);
        m
    }

    /// Closed, outward-wound meshes: the divergence theorem gives the analytic volume, and each
    /// triangle's geometric normal points away from the centre.
    fn check_closed_outward(m: &TriMesh, volume: f32, centre: [f32; 3]) {
        let mut v6 = 0.0f32;
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions_m[i as usize]);
            let (a0, b0, c0) = (sub(a, centre), sub(b, centre), sub(c, centre));
            v6 += dot(a0, cross(b0, c0));
            let n = cross(sub(b, a), sub(c, a));
            let mid = [
                (a0[0] + b0[0] + c0[0]) / 3.0,
                (a0[1] + b0[1] + c0[1]) / 3.0,
                (a0[2] + b0[2] + c0[2]) / 3.0,
            ];
            assert!(dot(n, mid) > 0.0, "inward triangle {t:?}");
        }
        let got = v6 / 6.0;
        assert!((got - volume).abs() < 0.01 * volume, "volume {got} vs {volume}");
    }

    #[test]
    fn box_is_closed_and_outward() {
        let m = mesh_of(
            Shape::Box {
                half_extents_m: [0.5, 0.25, 0.1],
            },
            0.7,
        );
        assert_eq!(m.triangles.len(), 12);
        check_closed_outward(&m, 1.0 * 0.5 * 0.2, [1.0, 2.0, 0.5]);
        assert!(m.triangle_instance.iter().all(|&i| i == 7));
    }

    #[test]
    fn cylinder_is_closed_outward_and_close_to_analytic() {
        let r = 0.4;
        let m = mesh_of(
            Shape::Cylinder {
                radius_m: r,
                half_height_m: 0.3,
            },
            0.2,
        );
        let n = cylinder_segments(r);
        // polygon area = n/2 r^2 sin(2pi/n) -> within 1% of pi r^2 by the sagitta bound
        check_closed_outward(&m, std::f32::consts::PI * r * r * 0.6, [1.0, 2.0, 0.5]);
        assert!(r * (1.0 - (std::f32::consts::PI / n as f32).cos()) <= CYLINDER_MAX_SAGITTA_M + 1e-6);
    }

    #[test]
    fn scene_mesh_tracks_object_ranges() {
        let mut s = Scene::empty("t", Rect::new([0.0, 0.0], [1.0, 1.0]), 2.6);
        for id in 1..=3u16 {
            s.objects.push(crate::scene::Object {
                id,
                category: "box".into(),
                room: None,
                position_m: [0.0; 3],
                yaw_rad: 0.0,
                collides: true,
                parts: vec![Part {
                    shape: Shape::Box {
                        half_extents_m: [0.1; 3],
                    },
                    center_m: [id as f32, 0.0, 0.0],
                    yaw_rad: 0.0,
                    material: Material::new([id as u8, 0, 0], Pattern::Plain),
                }],
            });
        }
        let m = TriMesh::from_scene(&s);
        assert_eq!(m.object_triangles, vec![0..12, 12..24, 24..36]);
        assert_eq!(m.materials.len(), 3);
        assert_eq!(m.triangle_instance[13], 2);
    }
}
