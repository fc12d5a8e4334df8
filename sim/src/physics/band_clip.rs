//! The part of a mesh triangle inside the agent's height band, seen from above.
//!
//! The agent is an upright cylinder spanning `[lo, hi]` that moves horizontally, so a mesh
//! triangle blocks it exactly where the piece of the triangle with `lo <= z <= hi`, projected on
//! the floor, comes within the agent's radius. That piece is a convex polygon (a triangle cut by
//! two parallel planes); its projection is convex too and is returned fan-triangulated.

use crate::math::Vec2;
use crate::physics::Footprint;

/// Footprints of the piece of triangle `tri` (world metres) with `lo <= z <= hi`; none when the
/// triangle's z range does not overlap the open band `(lo, hi)` (a face exactly at the step
/// height `lo` or at the agent's top `hi` does not block, like a primitive part touching the band).
pub fn band_footprints(tri: [[f32; 3]; 3], lo: f32, hi: f32, out: &mut Vec<Footprint>) {
    let zmin = tri[0][2].min(tri[1][2]).min(tri[2][2]);
    let zmax = tri[0][2].max(tri[1][2]).max(tri[2][2]);
    if !(zmin < hi && zmax > lo) {
        return;
    }
    // Sutherland-Hodgman against z >= lo, then z <= hi
    let mut poly: Vec<[f32; 3]> = tri.to_vec();
    for (plane, keep_above) in [(lo, true), (hi, false)] {
        let inside = |p: &[f32; 3]| if keep_above { p[2] >= plane } else { p[2] <= plane };
        let mut next = Vec::with_capacity(poly.len() + 1);
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            if inside(&a) {
                next.push(a);
            }
            if inside(&a) != inside(&b) {
                let s = (plane - a[2]) / (b[2] - a[2]);
                next.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), plane]);
            }
        }
        poly = next;
        if poly.is_empty() {
            return;
        }
    }
    let p: Vec<Vec2> = poly.iter().map(|q| Vec2::new(q[0], q[1])).collect();
    if p.len() < 3 {
        // cannot happen for a proper clip, but a point or segment still blocks
        let b = *p.last().unwrap_or(&p[0]);
        out.push(Footprint::Triangle { v: [p[0], b, b] });
        return;
    }
    for k in 1..p.len() - 1 {
        out.push(Footprint::Triangle {
            v: [p[0], p[k], p[k + 1]],
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_triangle_is_cut_to_the_band_and_a_face_at_the_step_height_is_free() {
        // a vertical triangle in the plane y = 0: base from x = 0 to 2 at z = 0, apex (0, 0, 2)
        let tri = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]];
        let mut out = Vec::new();
        band_footprints(tri, 0.2, 1.5, &mut out);
        assert!(!out.is_empty());
        // its shadow is the segment x in [0, 1.8] (the hypotenuse is at x = 1.8 at z = 0.2)
        let (lo, hi) = out
            .iter()
            .fold((Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)), |(a, b), f| {
                let (l, h) = f.bounds(0.0);
                (a.min(l), b.max(h))
            });
        assert!(
            (lo - Vec2::ZERO).length() < 1e-6 && (hi - Vec2::new(1.8, 0.0)).length() < 1e-6,
            "{lo:?} {hi:?}"
        );
        // a horizontal face at exactly z = lo, or wholly below, or above hi: nothing
        for z in [0.2, 0.1, 1.6] {
            let mut out = Vec::new();
            band_footprints([[0.0, 0.0, z], [1.0, 0.0, z], [0.0, 1.0, z]], 0.2, 1.5, &mut out);
            assert!(out.is_empty(), "z = {z}");
        }
        // a table top inside the band covers its own area
        let mut out = Vec::new();
        band_footprints([[0.0, 0.0, 0.7], [1.0, 0.0, 0.7], [0.0, 1.0, 0.7]], 0.2, 1.5, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].distance_and_normal(Vec2::new(0.2, 0.2)).0, 0.0);
    }
}
