//! [`Footprint`]: the horizontal cross-section of an upright obstacle, with the exact disk sweep
//! and overlap tests the agent's planar motion needs.

use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::partitioning::Bvh;

use crate::math::{Vec2, Vec3};

/// The cross-section of an upright part (a box yawed about +Z or a Z-axis cylinder) in the
/// floor plane, or the horizontal projection of a piece of a mesh triangle, world metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Footprint {
    /// A rectangle: centre, unit direction of its local x axis, half extents along local x / y.
    Rect {
        /// Centre.
        center: Vec2,
        /// Unit local x axis (local y is its counter-clockwise perpendicular).
        axis_x: Vec2,
        /// Half extents.
        half: Vec2,
    },
    /// A disk.
    Disk {
        /// Centre.
        center: Vec2,
        /// Radius.
        radius: f32,
    },
    /// A filled triangle, possibly degenerate (a wall triangle seen from above is a segment).
    Triangle {
        /// Corners, any winding.
        v: [Vec2; 3],
    },
}

/// Closest point to `p` on the segment `a b`.
fn closest_on_segment(p: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let ab = b - a;
    let len2 = ab.dot(ab);
    if len2 <= 0.0 {
        return a;
    }
    a + ab * ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
}

/// Whether `p` lies strictly inside the triangle (false for a degenerate one).
fn inside_triangle(p: Vec2, v: &[Vec2; 3]) -> bool {
    let c = |a: Vec2, b: Vec2| (b - a).perp_dot(p - a);
    let area = (v[1] - v[0]).perp_dot(v[2] - v[0]);
    if area == 0.0 || !area.is_finite() {
        return false;
    }
    let s = area.signum();
    (0..3).all(|k| s * c(v[k], v[(k + 1) % 3]) > 0.0)
}

/// Cosine below which a contact counts as a tangent graze, not a block (about 0.006°).
const GRAZE: f32 = 1e-4;

/// The first time `t ∈ [0, 1]` at which a point moving `p + t d` reaches distance `radius` of
/// `q`, for a point outside that circle.
fn ray_circle(p: Vec2, d: Vec2, q: Vec2, radius: f32) -> Option<f32> {
    let m = p - q;
    let a = d.dot(d);
    let b = m.dot(d);
    let c = m.dot(m) - radius * radius;
    if b >= 0.0 || a == 0.0 {
        return None; // moving away (or not moving)
    }
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    // stable root of a t² + 2 b t + c = 0 (smaller one, b < 0)
    let t = c / (-b + disc.sqrt());
    (0.0..=1.0).contains(&t).then_some(t)
}

impl Footprint {
    /// Axis-aligned bounds `(min, max)`, grown by `margin` metres.
    pub fn bounds(&self, margin: f32) -> (Vec2, Vec2) {
        match *self {
            Footprint::Rect { center, axis_x, half } => {
                let ext = Vec2::new(
                    axis_x.x.abs() * half.x + axis_x.y.abs() * half.y,
                    axis_x.y.abs() * half.x + axis_x.x.abs() * half.y,
                ) + Vec2::splat(margin);
                (center - ext, center + ext)
            }
            Footprint::Disk { center, radius } => {
                let ext = Vec2::splat(radius + margin);
                (center - ext, center + ext)
            }
            Footprint::Triangle { v } => (
                v[0].min(v[1]).min(v[2]) - Vec2::splat(margin),
                v[0].max(v[1]).max(v[2]) + Vec2::splat(margin),
            ),
        }
    }

    fn to_local(center: Vec2, axis_x: Vec2, p: Vec2) -> Vec2 {
        let r = p - center;
        Vec2::new(r.dot(axis_x), r.dot(axis_x.perp()))
    }

    fn to_world(axis_x: Vec2, v: Vec2) -> Vec2 {
        axis_x * v.x + axis_x.perp() * v.y
    }

    /// Distance from `p` to the footprint (0 inside) and the unit outward direction from the
    /// footprint towards `p` (for a point inside: out through the nearest side).
    pub fn distance_and_normal(&self, p: Vec2) -> (f32, Vec2) {
        match *self {
            Footprint::Rect { center, axis_x, half } => {
                let l = Self::to_local(center, axis_x, p);
                let q = l.abs() - half;
                if q.x > 0.0 || q.y > 0.0 {
                    let outside = q.max(Vec2::ZERO) * l.signum();
                    let d = outside.length();
                    (d, Self::to_world(axis_x, outside / d))
                } else if q.x > q.y {
                    (0.0, Self::to_world(axis_x, Vec2::new(l.x.signum(), 0.0)))
                } else {
                    (0.0, Self::to_world(axis_x, Vec2::new(0.0, l.y.signum())))
                }
            }
            Footprint::Disk { center, radius } => {
                let m = p - center;
                let len = m.length();
                let n = if len > 0.0 { m / len } else { Vec2::X };
                ((len - radius).max(0.0), n)
            }
            Footprint::Triangle { v } => {
                let mut best = (f32::INFINITY, Vec2::X, 0usize);
                for k in 0..3 {
                    let q = closest_on_segment(p, v[k], v[(k + 1) % 3]);
                    let d = (p - q).length();
                    if d < best.0 {
                        best = (d, p - q, k);
                    }
                }
                let (d, m, k) = best;
                if inside_triangle(p, &v) {
                    // out through the nearest edge: its normal pointing away from the third corner
                    let (a, b) = (v[k], v[(k + 1) % 3]);
                    let mut n = (b - a).perp().normalize_or(Vec2::X);
                    if n.dot(v[(k + 2) % 3] - a) > 0.0 {
                        n = -n;
                    }
                    return (0.0, n);
                }
                (d, if d > 0.0 { m / d } else { Vec2::X })
            }
        }
    }

    /// Sweep a disk of `radius` from `p` along `d` (`t ∈ [0, 1]`): the first `t` at which it
    /// touches the footprint and the unit contact normal (out of the footprint). A disk already
    /// touching or overlapping reports `t = 0` only if `d` goes further in.
    pub fn sweep_disk(&self, p: Vec2, d: Vec2, radius: f32) -> Option<(f32, Vec2)> {
        let (dist, n) = self.distance_and_normal(p);
        if dist <= radius {
            return (d.dot(n) < 0.0).then_some((0.0, n));
        }
        match *self {
            Footprint::Disk { center, radius: rd } => {
                let t = ray_circle(p, d, center, rd + radius)?;
                let n = (p + d * t - center).normalize_or(-d.normalize_or_zero());
                (n.dot(d) < -GRAZE * d.length()).then_some((t, n))
            }
            Footprint::Rect { center, axis_x, half } => {
                let lp = Self::to_local(center, axis_x, p);
                let ld = Vec2::new(d.dot(axis_x), d.dot(axis_x.perp()));
                let mut best: Option<(f32, Vec2)> = None;
                let mut consider = |t: f32, n: Vec2| {
                    if best.is_none_or(|(bt, _)| t < bt) {
                        best = Some((t, n));
                    }
                };
                // the two faces of each axis, grown by the radius, within the face's extent
                for axis in 0..2 {
                    let (pa, da, ha) = (lp[axis], ld[axis], half[axis]);
                    let (pb, db, hb) = (lp[1 - axis], ld[1 - axis], half[1 - axis]);
                    if da == 0.0 {
                        continue;
                    }
                    let side = -da.signum(); // the face the motion approaches
                    let t = (side * (ha + radius) - pa) / da;
                    if (0.0..=1.0).contains(&t) && (pb + t * db).abs() <= hb {
                        let mut n = Vec2::ZERO;
                        n[axis] = side;
                        consider(t, n);
                    }
                }
                // the four corners, grown to circles
                for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                    let corner = Vec2::new(sx * half.x, sy * half.y);
                    if let Some(t) = ray_circle(lp, ld, corner, radius) {
                        let n = (lp + ld * t - corner).normalize_or(-ld.normalize_or_zero());
                        // a grazing tangent touch (rounding either way) does not block
                        if n.dot(ld) < -GRAZE * ld.length() {
                            consider(t, n);
                        }
                    }
                }
                best.map(|(t, n)| (t, Self::to_world(axis_x, n)))
            }
            Footprint::Triangle { v } => {
                // starting more than `radius` away from a convex set, the disk first touches its
                // boundary: an edge grown by the radius, or a corner grown to a circle
                let mut best: Option<(f32, Vec2)> = None;
                let mut consider = |t: f32, n: Vec2| {
                    if best.is_none_or(|(bt, _)| t < bt) {
                        best = Some((t, n));
                    }
                };
                for k in 0..3 {
                    let (a, b) = (v[k], v[(k + 1) % 3]);
                    let ab = b - a;
                    let len = ab.length();
                    if len > 0.0 {
                        let u = ab / len;
                        // the edge's normal on p's side
                        let mut n = u.perp();
                        if n.dot(p - a) < 0.0 {
                            n = -n;
                        }
                        let (s0, ds) = (n.dot(p - a), n.dot(d));
                        if ds < 0.0 && s0 >= radius {
                            let t = (radius - s0) / ds;
                            let along = u.dot(p + d * t - a);
                            if (0.0..=1.0).contains(&t) && (0.0..=len).contains(&along) {
                                consider(t, n);
                            }
                        }
                    }
                    if let Some(t) = ray_circle(p, d, a, radius) {
                        let n = (p + d * t - a).normalize_or(-d.normalize_or_zero());
                        if n.dot(d) < -GRAZE * d.length() {
                            consider(t, n);
                        }
                    }
                }
                best
            }
        }
    }
}

/// The box a footprint BVH stores for the planar rectangle `(min, max)` (z spans [0, 1]: the
/// BVHs of the physics are planar).
pub(crate) fn planar_aabb((min, max): (Vec2, Vec2)) -> Aabb {
    Aabb::new(Vec3::new(min.x, min.y, 0.0), Vec3::new(max.x, max.y, 1.0))
}

/// The first footprint a disk of radius `r` swept from `from` along `motion` touches, over the
/// leaves of `bvh` (built with [`planar_aabb`]); `footprint(leaf)` gives a leaf's footprint, or
/// `None` to skip it. Returns `(toi, normal, leaf)`; ties go to the lower leaf, so results never
/// depend on traversal order.
pub(crate) fn first_disk_hit<'a>(
    bvh: &Bvh,
    from: Vec2,
    motion: Vec2,
    r: f32,
    footprint: impl Fn(usize) -> Option<&'a Footprint>,
) -> Option<(f32, Vec2, usize)> {
    let swept = planar_aabb((
        from.min(from + motion) - Vec2::splat(r),
        from.max(from + motion) + Vec2::splat(r),
    ));
    let mut best: Option<(f32, Vec2, usize)> = None;
    for leaf in bvh.leaves(|node| node.aabb().intersects(&swept)) {
        let leaf = leaf as usize;
        let Some(fp) = footprint(leaf) else { continue };
        if let Some((t, n)) = fp.sweep_disk(from, motion, r) {
            if best.is_none_or(|(bt, _, bi)| t < bt || (t == bt && leaf < bi)) {
                best = Some((t, n, leaf));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rect_sweep_face_and_corner() {
        let f = Footprint::Rect {
            center: Vec2::new(2.0, 0.0),
            axis_x: Vec2::X,
            half: Vec2::new(0.5, 1.0),
        };
        let (t, n) = f.sweep_disk(Vec2::ZERO, Vec2::new(2.0, 0.0), 0.1).unwrap();
        assert!((t - 0.7).abs() < 1e-6 && (n - Vec2::NEG_X).length() < 1e-6, "{t} {n:?}");
        // straight at the corner (1.5, 1.0) from (0.5, 2.0)
        let d = Vec2::new(1.0, -1.0).normalize() * 3.0;
        let (t, n) = f.sweep_disk(Vec2::new(0.5, 2.0), d, 0.1).unwrap();
        assert!((t * 3.0 - (std::f32::consts::SQRT_2 - 0.1)).abs() < 1e-5, "{t}");
        assert!((n - Vec2::new(-1.0, 1.0).normalize()).length() < 1e-4, "{n:?}");
        // passes beside it
        assert!(f.sweep_disk(Vec2::new(0.0, 1.2), Vec2::new(5.0, 0.0), 0.1).is_none());
        // touching and moving away / along / in
        let p = Vec2::new(1.4, 0.0);
        assert!(f.sweep_disk(p, Vec2::new(-1.0, 0.0), 0.1).is_none());
        assert!(f.sweep_disk(p, Vec2::new(0.0, 1.0), 0.1).is_none());
        assert_eq!(f.sweep_disk(p, Vec2::new(1.0, 0.0), 0.1).unwrap().0, 0.0);
    }

    #[test]
    fn yawed_rect_and_disk() {
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let f = Footprint::Rect {
            center: Vec2::ZERO,
            axis_x: Vec2::new(s, s),
            half: Vec2::new(1.0, 0.1),
        };
        // along +x at y = 0 the slab (|local y| <= 0.1) is met at x = -0.1·√2 - r·√2
        let (t, _) = f.sweep_disk(Vec2::new(-3.0, 0.0), Vec2::new(6.0, 0.0), 0.05).unwrap();
        assert!((t * 6.0 - (3.0 - 0.15 * std::f32::consts::SQRT_2)).abs() < 1e-5, "{t}");
        let c = Footprint::Disk {
            center: Vec2::new(0.0, 3.0),
            radius: 0.4,
        };
        let (t, n) = c.sweep_disk(Vec2::ZERO, Vec2::new(0.0, 4.0), 0.1).unwrap();
        assert!((t * 4.0 - 2.5).abs() < 1e-6 && (n - Vec2::NEG_Y).length() < 1e-6);
        assert_eq!(c.distance_and_normal(Vec2::new(0.0, 3.0)).0, 0.0);
        assert!((c.distance_and_normal(Vec2::new(1.0, 3.0)).0 - 0.6).abs() < 1e-6);
    }

    /// A triangle that is an axis-aligned right triangle equals, on its two legs, the rectangle
    /// it is half of; a degenerate one (a wall seen from above) is a thin segment.
    #[test]
    fn triangle_sweep_matches_rect_faces_and_segments() {
        let tri = Footprint::Triangle {
            v: [Vec2::new(1.5, -1.0), Vec2::new(1.5, 1.0), Vec2::new(2.5, 1.0)],
        };
        let rect = Footprint::Rect {
            center: Vec2::new(2.0, 0.0),
            axis_x: Vec2::X,
            half: Vec2::new(0.5, 1.0),
        };
        // along +x onto the shared face x = 1.5, and down onto the shared face y = 1
        for (p, d) in [
            (Vec2::new(0.0, 0.3), Vec2::new(2.0, 0.0)),
            (Vec2::new(0.0, -0.9), Vec2::new(2.0, 0.0)),
            (Vec2::new(2.2, 3.0), Vec2::new(0.0, -3.0)),
            (Vec2::new(0.5, 2.0), Vec2::new(1.0, -1.0).normalize() * 3.0),
        ] {
            let (a, b) = (tri.sweep_disk(p, d, 0.1).unwrap(), rect.sweep_disk(p, d, 0.1).unwrap());
            assert!(
                (a.0 - b.0).abs() < 1e-5 && (a.1 - b.1).length() < 1e-4,
                "{p:?}: {a:?} vs {b:?}"
            );
        }
        // beside the hypotenuse (direction (1, 2)): the foot of the perpendicular from (3, 0) is
        // (2.2, 0.4)
        let (dist, n) = tri.distance_and_normal(Vec2::new(3.0, 0.0));
        let want = (Vec2::new(3.0, 0.0) - Vec2::new(2.2, 0.4)).length();
        assert!((dist - want).abs() < 1e-5 && (n - Vec2::new(2.0, -1.0).normalize()).length() < 1e-4);
        assert_eq!(tri.distance_and_normal(Vec2::new(1.7, 0.5)).0, 0.0, "inside");
        let seg = Footprint::Triangle {
            v: [Vec2::new(0.0, 2.0), Vec2::new(0.0, -2.0), Vec2::new(0.0, 0.5)],
        };
        let (t, n) = seg.sweep_disk(Vec2::new(-1.0, 0.0), Vec2::new(2.0, 0.0), 0.2).unwrap();
        assert!(
            (t * 2.0 - 0.8).abs() < 1e-5 && (n - Vec2::NEG_X).length() < 1e-5,
            "{t} {n:?}"
        );
        // past its end, grazing the end circle from outside: free
        assert!(seg
            .sweep_disk(Vec2::new(-1.0, 2.25), Vec2::new(2.0, 0.0), 0.2)
            .is_none());
        assert!((seg.distance_and_normal(Vec2::new(0.3, 1.0)).0 - 0.3).abs() < 1e-6);
    }
}
