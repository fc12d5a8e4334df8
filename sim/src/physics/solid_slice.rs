//! [`SolidSlice`]: the horizontal cross-section of a closed mesh, for inside tests.
//!
//! A mesh is only a surface: an agent whose band crosses no triangle may still stand *inside* a
//! closed mesh (a wardrobe taller than the agent, the inside of a thick wall), where neither
//! [`crate::physics::band_footprints`] nor any sweep sees it. For a closed mesh the region the
//! agent's band meets is the union of the surface footprints and the cross-section at any one
//! height of the band (a column inside the solid at some heights and outside at others crosses
//! the surface inside the band), so one slice per closed mesh completes the obstacle. Open meshes
//! (scans) have no inside and get no slice.
//!
//! The cut's segments are oriented by the triangles' outward normals (counter-clockwise around
//! solid material seen from above), and the inside is where the winding number is **positive**:
//! overlapping closed parts (a sofa's seat and back) are a union, and a closed shell facing
//! inwards (a room modelled as a box seen from inside) encloses free space, not a solid.

use std::collections::HashMap;

use gvln_scenes::{InstanceId, SceneMesh};

use crate::math::Vec2;

/// The cross-section of a closed mesh at one height: oriented segments, solid where the winding
/// number is positive.
#[derive(Clone, Debug, PartialEq)]
pub struct SolidSlice {
    /// Segments of the cut, world metres.
    pub segments: Vec<[Vec2; 2]>,
    /// Bounds of the segments.
    pub min: Vec2,
    /// Bounds of the segments.
    pub max: Vec2,
    /// Instance id of the mesh's object.
    pub instance: InstanceId,
}

/// Whether every edge of the mesh (vertices compared by position to 10 µm) is shared by an even
/// number of triangles: a closed surface, or several.
pub fn is_closed(mesh: &SceneMesh) -> bool {
    let q = |p: [f32; 3]| p.map(|v| (v as f64 * 1e5).round() as i64);
    let mut count: HashMap<([i64; 3], [i64; 3]), u32> = HashMap::with_capacity(mesh.triangles.len() * 3 / 2);
    let n = mesh.positions_m.len();
    for t in &mesh.triangles {
        if t.iter().any(|&v| v as usize >= n) {
            return false;
        }
        for k in 0..3 {
            let (a, b) = (
                q(mesh.positions_m[t[k] as usize]),
                q(mesh.positions_m[t[(k + 1) % 3] as usize]),
            );
            let key = if a < b { (a, b) } else { (b, a) };
            *count.entry(key).or_insert(0) += 1;
        }
    }
    !count.is_empty() && count.values().all(|c| c % 2 == 0)
}

impl SolidSlice {
    /// The cut of `mesh` by the plane at height `z_m`, or `None` if it does not meet the mesh.
    /// A vertex exactly at `z_m` counts as above, so shared vertices and edges are cut once.
    pub fn new(mesh: &SceneMesh, z_m: f32, instance: InstanceId) -> Option<SolidSlice> {
        let n = mesh.positions_m.len();
        let mut segments = Vec::new();
        for t in &mesh.triangles {
            if t.iter().any(|&v| v as usize >= n) {
                continue;
            }
            let p = t.map(|v| mesh.positions_m[v as usize]);
            let above = p.map(|q| q[2] >= z_m);
            let ups = above.iter().filter(|&&a| a).count();
            if ups == 0 || ups == 3 {
                continue;
            }
            let mut pts = [Vec2::ZERO; 2];
            let mut k = 0;
            for i in 0..3 {
                let j = (i + 1) % 3;
                if above[i] != above[j] && k < 2 {
                    // interpolate from the lower vertex so both triangles of an edge agree bitwise
                    let (a, b) = if above[i] { (p[j], p[i]) } else { (p[i], p[j]) };
                    let s = (z_m - a[2]) / (b[2] - a[2]);
                    pts[k] = Vec2::new(a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]));
                    k += 1;
                }
            }
            if k == 2 {
                // solid on the left: direction z x n (n the outward normal)
                let e1 = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
                let e2 = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
                let (nx, ny) = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2]);
                if (pts[1] - pts[0]).dot(Vec2::new(-ny, nx)) < 0.0 {
                    pts.swap(0, 1);
                }
                segments.push(pts);
            }
        }
        if segments.is_empty() {
            return None;
        }
        let (mut min, mut max) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for s in &segments {
            for p in s {
                min = min.min(*p);
                max = max.max(*p);
            }
        }
        Some(SolidSlice {
            segments,
            min,
            max,
            instance,
        })
    }

    /// Whether `p` is inside the cut: positive winding number (crossings of the ray towards +x,
    /// +1 upwards, -1 downwards; a segment's lower end counts, its upper end does not, so a
    /// vertex on the ray is crossed once).
    pub fn contains(&self, p: Vec2) -> bool {
        if p.x < self.min.x || p.y < self.min.y || p.x > self.max.x || p.y > self.max.y {
            return false;
        }
        let mut winding = 0i32;
        for [a, b] in &self.segments {
            if (a.y <= p.y) != (b.y <= p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x > p.x {
                    winding += if b.y > a.y { 1 } else { -1 };
                }
            }
        }
        winding > 0
    }

    /// The row at height `y`: its crossings `(x, +1 upwards / -1 downwards)`, sorted by x. Between
    /// two consecutive crossings the winding number is minus the sum of the signs so far (the
    /// same rule as [`Self::contains`] for a closed cut).
    pub fn row_crossings(&self, y: f32, out: &mut Vec<(f32, i32)>) {
        out.clear();
        for [a, b] in &self.segments {
            if (a.y <= y) != (b.y <= y) {
                let x = a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x);
                out.push((x, if b.y > a.y { 1 } else { -1 }));
            }
        }
        out.sort_by(|p, q| p.0.total_cmp(&q.0));
    }

    /// The solid intervals `(x0, x1)` of the row at height `y`.
    pub fn row_intervals(&self, y: f32, scratch: &mut Vec<(f32, i32)>, out: &mut Vec<(f32, f32)>) {
        out.clear();
        self.row_crossings(y, scratch);
        let mut w = 0i32;
        for k in 0..scratch.len() {
            w -= scratch[k].1;
            if w > 0 && k + 1 < scratch.len() {
                let (x0, x1) = (scratch[k].0, scratch[k + 1].0);
                match out.last_mut() {
                    Some(last) if last.1 == x0 => last.1 = x1,
                    _ => out.push((x0, x1)),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(lo: [f32; 3], hi: [f32; 3]) -> SceneMesh {
        SceneMesh::cuboid(lo, hi)
    }

    #[test]
    fn a_cube_is_closed_and_its_slice_is_its_square() {
        let mut m = cube([1.0, 2.0, 0.0], [3.0, 2.5, 2.0]);
        assert!(is_closed(&m));
        let s = SolidSlice::new(&m, 0.85, 4).unwrap();
        for (p, inside) in [
            ((2.0, 2.2), true),
            ((1.01, 2.49), true),
            ((0.99, 2.2), false),
            ((2.0, 2.6), false),
            ((3.5, 2.25), false),
        ] {
            assert_eq!(s.contains(Vec2::new(p.0, p.1)), inside, "{p:?}");
        }
        let (mut scratch, mut xs) = (Vec::new(), Vec::new());
        s.row_intervals(2.2, &mut scratch, &mut xs);
        assert_eq!(xs.len(), 1);
        assert!((xs[0].0 - 1.0).abs() < 1e-6 && (xs[0].1 - 3.0).abs() < 1e-6, "{xs:?}");
        assert!(SolidSlice::new(&m, 2.5, 4).is_none(), "above the cube");
        // two overlapping cubes are their union (the overlap is inside, not a hole)
        let mut two = cube([0.0, 0.0, 0.0], [2.0, 2.0, 1.0]);
        let other = cube([1.0, 0.0, 0.0], [3.0, 2.0, 1.0]);
        two.triangles.extend(other.triangles.iter().map(|t| t.map(|v| v + 8)));
        two.positions_m.extend(other.positions_m);
        let u = SolidSlice::new(&two, 0.5, 1).unwrap();
        assert!(u.contains(Vec2::new(1.5, 1.0)) && u.contains(Vec2::new(0.5, 1.0)) && u.contains(Vec2::new(2.5, 1.0)));
        u.row_intervals(1.0, &mut scratch, &mut xs);
        assert_eq!(xs.len(), 1, "{xs:?}");
        assert!((xs[0].0 - 0.0).abs() < 1e-6 && (xs[0].1 - 3.0).abs() < 1e-6, "{xs:?}");
        // the same cube wound inwards (a room seen from inside) encloses nothing solid
        let mut room = cube([0.0, 0.0, 0.0], [4.0, 4.0, 2.5]);
        for t in &mut room.triangles {
            t.swap(1, 2);
        }
        assert!(is_closed(&room));
        assert!(!SolidSlice::new(&room, 0.8, 1).unwrap().contains(Vec2::new(2.0, 2.0)));
        // an open box (lid removed) is not closed
        m.triangles.truncate(10);
        m.triangles.extend_from_slice(&[[1, 3, 7]]);
        assert!(!is_closed(&m));
    }
}
