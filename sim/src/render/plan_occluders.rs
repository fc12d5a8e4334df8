//! [`PlanOccluders`] and [`PlanShadow`]: whole-group culling behind solid walls, worked out in plan
//! view (2.5D).
//!
//! A wall leaf is a solid axis-aligned box spanning heights `[z0, z1]`. If the eye's height lies in
//! `[z0, z1]`, a ray from the eye to any point whose height also lies in `[z0, z1]` and whose plan
//! position is behind the leaf's centre line (within the leaf's length) crosses that line inside
//! the box: it enters the box first through a front face, which is drawn and nearer. Everything
//! such a point could write loses the depth test, so a group whose whole bounding box is behind
//! leaves in that sense can be skipped without changing one pixel.
//!
//! Per eye, [`PlanShadow`] bins the directions round the eye (4096 bins). Each bin keeps the
//! nearest leaf that covers the whole bin: the largest distance at which a ray of the bin crosses
//! that leaf's centre line (the distance is convex in the angle, so the largest is at an edge of the
//! bin), and the leaf's height range. A group is hidden when, in every bin its plan box meets, it
//! lies beyond that distance, and the crossing height of every ray to it stays inside the leaf's
//! height range (which covers the floor and ceiling slabs of the room behind, whose boxes end at
//! the wall's bottom and top). This is what the per-tile occlusion test cannot see: a wall behind
//! a wall is skipped even when a door gap elsewhere in its screen box shows far things.
//!
//! Margins (2 cm at the leaves' ends, 2 mm plus 10⁻⁴ of the distance in depth, 2 mm in height) are
//! far larger than the float error of the test and of the rasterization, so culling never
//! changes a pixel; tests compare against rendering without it. Leaves nearer the eye than the
//! near plane allows (a clipped wall shows what is behind it) are left out.

use std::sync::atomic::{AtomicU64, Ordering};

use gvln_scenes::{category, Scene, Shape};

use crate::math::Vec3;

/// Direction bins round the eye, uniform in [`pseudo_angle`].
const BINS: usize = 4096;
/// Width of a bin in pseudo-angle units (a full turn is 4).
const BIN_WIDTH: f32 = 4.0 / BINS as f32;
/// Bins per summary chunk.
const CHUNK: usize = 16;
/// Leaves are shortened by this at both ends, metres.
const END_MARGIN_M: f32 = 0.02;
/// A group must lie this much beyond the crossing distance (plus `DEPTH_MARGIN_REL` of it).
const DEPTH_MARGIN_M: f32 = 0.002;
const DEPTH_MARGIN_REL: f32 = 1e-4;
/// Crossing heights must stay this far inside a leaf's height range, metres.
const Z_MARGIN_M: f32 = 0.002;
/// The eye must be at least this far (plan) from a group's box to test it, metres.
const MIN_GROUP_DISTANCE_M: f32 = 0.1;

/// One solid wall leaf in plan: its box and the centre line along its longer side.
#[derive(Clone, Copy, Debug)]
struct Leaf {
    lo: [f32; 2],
    hi: [f32; 2],
    z0: f32,
    z1: f32,
    /// The centre line runs along world x (at y = `line`) or along world y (at x = `line`).
    along_x: bool,
    line: f32,
    /// Extent of the centre line along its axis, shortened by the end margin.
    u0: f32,
    u1: f32,
}

/// The solid wall leaves of a scene (immutable, shared by all frames).
#[derive(Clone, Debug, Default)]
pub(crate) struct PlanOccluders {
    /// Unique per construction (clones share it: same leaves), so a scratch reused for another
    /// scene never reads bins built for this one.
    id: u64,
    leaves: Vec<Leaf>,
    /// Unit direction of bin edge `i` (pseudo-angle `i * 4 / BINS`, see [`pseudo_angle`]).
    dirs: Vec<[f32; 2]>,
    /// Its reciprocal components (infinite where a component is 0).
    inv_dirs: Vec<[f32; 2]>,
}

impl PlanOccluders {
    /// The axis-aligned box parts of the scene's walls.
    pub(crate) fn from_scene(scene: &Scene) -> PlanOccluders {
        let mut leaves = Vec::new();
        for o in scene.objects.iter().filter(|o| o.category == category::WALL) {
            for p in &o.parts {
                let Shape::Box { half_extents_m: h } = p.shape else {
                    continue;
                };
                if p.yaw_rad != 0.0 || !h.iter().chain(&p.center_m).all(|v| v.is_finite()) {
                    continue;
                }
                let c = p.center_m;
                let along_x = h[0] >= h[1];
                let (line, u0, u1) = if along_x {
                    (c[1], c[0] - h[0] + END_MARGIN_M, c[0] + h[0] - END_MARGIN_M)
                } else {
                    (c[0], c[1] - h[1] + END_MARGIN_M, c[1] + h[1] - END_MARGIN_M)
                };
                if u1 <= u0 || h[2] <= Z_MARGIN_M {
                    continue;
                }
                leaves.push(Leaf {
                    lo: [c[0] - h[0], c[1] - h[1]],
                    hi: [c[0] + h[0], c[1] + h[1]],
                    z0: c[2] - h[2],
                    z1: c[2] + h[2],
                    along_x,
                    line,
                    u0,
                    u1,
                });
            }
        }
        let dirs = if leaves.is_empty() {
            Vec::new()
        } else {
            (0..BINS).map(|i| direction_of(i as f64 * BIN_WIDTH as f64)).collect()
        };
        static NEXT_ID: AtomicU64 = AtomicU64::new(1);
        PlanOccluders {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            leaves,
            inv_dirs: dirs.iter().map(|d| d.map(|v| 1.0 / v)).collect(),
            dirs,
        }
    }

    /// Whether there is nothing to cull with.
    pub(crate) fn is_empty(&self) -> bool {
        self.leaves.is_empty()
    }
}

/// The binned wall shadows round one eye (per-thread). [`PlanShadow::prepare`] only lists the leaves
/// in view of the eye, nearest first; a chunk of bins is filled the first time a query needs it
/// (mostly the bins in front of the cameras), from the nearest leaves until the chunk is covered
/// by leaves nearer than the next one.
#[derive(Clone, Debug, Default)]
pub(crate) struct PlanShadow {
    /// Occluder set, eye position, nearest and farthest allowed leaf distance (bits) of the bins.
    key: Option<(u64, [u32; 5])>,
    eye: [f32; 3],
    /// The leaves in use, by plan distance.
    views: Vec<LeafView>,
    /// Per bin: crossing distance of its nearest covering leaf (infinite: none), its height range.
    w: Vec<f32>,
    z0: Vec<f32>,
    z1: Vec<f32>,
    /// Per chunk of `CHUNK` bins: filled yet; the largest distance, highest bottom, lowest top.
    filled: Vec<bool>,
    chunk: Vec<(f32, f32, f32)>,
    /// Groups skipped since the counter was last read (for tests).
    pub(crate) skipped: u64,
}

/// A leaf as seen from the eye.
#[derive(Clone, Copy, Debug)]
struct LeafView {
    /// Plan distance from the eye to the leaf's box (no crossing distance is smaller).
    d: f32,
    /// The bins `k0..k0 + len` (unwrapped, `k0` in `0..BINS`) it covers entirely.
    k0: i64,
    len: i64,
    /// Centre line offset from the eye along its normal axis (0 = x, 1 = y).
    off: f32,
    axis: usize,
    z0: f32,
    z1: f32,
}

/// Pseudo-angle of the plan direction `(dx, dy)` (not both 0) in `[0, 4)`: 0 along +x, 1 along +y,
/// 2 along -x, 3 along -y, increasing counter-clockwise like the angle, without a trigonometric call.
fn pseudo_angle(dx: f32, dy: f32) -> f32 {
    if dy >= 0.0 {
        if dx >= 0.0 {
            dy / (dx + dy)
        } else {
            1.0 - dx / (dy - dx)
        }
    } else if dx < 0.0 {
        2.0 - dy / (-dx - dy)
    } else {
        3.0 + dx / (dx - dy)
    }
}

/// The unit direction of pseudo-angle `p` (in `[0, 4]`).
fn direction_of(p: f64) -> [f32; 2] {
    let v = if p < 1.0 {
        [1.0 - p, p]
    } else if p < 2.0 {
        [1.0 - p, 2.0 - p]
    } else if p < 3.0 {
        [p - 3.0, 2.0 - p]
    } else {
        [p - 3.0, p - 4.0]
    };
    let n = v[0].hypot(v[1]);
    [(v[0] / n) as f32, (v[1] / n) as f32]
}

/// Shortest wrap of a pseudo-angle difference into `[-2, 2]` (half a turn).
fn wrap(a: f32) -> f32 {
    if a > 2.0 {
        a - 4.0
    } else if a < -2.0 {
        a + 4.0
    } else {
        a
    }
}

/// Plan distance from `p` to the rectangle `[lo, hi]` (0 inside).
fn rect_distance(p: [f32; 2], lo: [f32; 2], hi: [f32; 2]) -> f32 {
    let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
    let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
    dx.hypot(dy)
}

/// Bin index of an unwrapped bin number.
fn bin_index(k: i64) -> usize {
    k.rem_euclid(BINS as i64) as usize
}

impl PlanShadow {
    /// List the leaves of `occ` for binning round `eye`, leaving out leaves nearer (plan) than
    /// `min_leaf_m` and farther than `max_leaf_m` (they and what lies behind them are beyond the far
    /// plane wherever they are in view); kept as they are when the last call had the same
    /// arguments (the cameras of a rig).
    pub(crate) fn prepare(&mut self, occ: &PlanOccluders, eye: Vec3, min_leaf_m: f32, max_leaf_m: f32) {
        let key = (
            occ.id,
            [
                eye.x.to_bits(),
                eye.y.to_bits(),
                eye.z.to_bits(),
                min_leaf_m.to_bits(),
                max_leaf_m.to_bits(),
            ],
        );
        if self.key == Some(key) {
            return;
        }
        self.key = Some(key);
        self.eye = [eye.x, eye.y, eye.z];
        let e = [eye.x, eye.y];
        self.views.clear();
        for l in &occ.leaves {
            if !(eye.z > l.z0 + Z_MARGIN_M && eye.z < l.z1 - Z_MARGIN_M) {
                continue;
            }
            let d = rect_distance(e, l.lo, l.hi);
            if !(d > min_leaf_m && d <= max_leaf_m) {
                continue;
            }
            let (a, b) = if l.along_x {
                ([l.u0, l.line], [l.u1, l.line])
            } else {
                ([l.line, l.u0], [l.line, l.u1])
            };
            let pa = pseudo_angle(a[0] - e[0], a[1] - e[1]);
            let pb = pseudo_angle(b[0] - e[0], b[1] - e[1]);
            let turn = wrap(pb - pa);
            let (start, span) = if turn >= 0.0 { (pa, turn) } else { (pb, -turn) };
            // the bins entirely inside the leaf's angular span
            let k0 = (start / BIN_WIDTH).ceil() as i64;
            let k1 = ((start + span) / BIN_WIDTH).floor() as i64;
            if k1 <= k0 {
                continue;
            }
            let (off, axis) = if l.along_x {
                (l.line - e[1], 1)
            } else {
                (l.line - e[0], 0)
            };
            self.views.push(LeafView {
                d,
                k0: k0.rem_euclid(BINS as i64),
                len: k1 - k0,
                off,
                axis,
                z0: l.z0,
                z1: l.z1,
            });
        }
        self.views.sort_unstable_by(|a, b| a.d.total_cmp(&b.d));
        self.w.resize(BINS, f32::INFINITY);
        self.z0.resize(BINS, 0.0);
        self.z1.resize(BINS, 0.0);
        self.chunk.resize(BINS / CHUNK, (f32::INFINITY, 0.0, 0.0));
        self.filled.clear();
        self.filled.resize(BINS / CHUNK, false);
    }

    /// Fill chunk `c` if not done yet: per bin the nearest leaf covering it entirely.
    fn ensure(&mut self, occ: &PlanOccluders, c: usize) {
        if self.filled[c] {
            return;
        }
        self.filled[c] = true;
        let base = (c * CHUNK) as i64;
        let bins = c * CHUNK..(c + 1) * CHUNK;
        self.w[bins.clone()].fill(f32::INFINITY);
        let mut most = f32::INFINITY;
        for v in &self.views {
            // every bin already holds a leaf nearer than anything this or a later leaf can offer
            if most <= v.d {
                break;
            }
            let mut changed = false;
            for shift in [0, BINS as i64] {
                let (ka, kb) = (v.k0.max(base + shift), (v.k0 + v.len).min(base + shift + CHUNK as i64));
                for k in ka..kb {
                    let cross = |j: i64| v.off * occ.inv_dirs[bin_index(j)][v.axis];
                    let w = cross(k).max(cross(k + 1));
                    let i = (k - shift) as usize;
                    if w > 0.0 && w < self.w[i] {
                        (self.w[i], self.z0[i], self.z1[i]) = (w, v.z0, v.z1);
                        changed = true;
                    }
                }
            }
            if changed {
                most = self.w[bins.clone()].iter().fold(0.0f32, |m, &x| m.max(x));
            }
        }
        let z0 = self.z0[bins.clone()].iter().fold(f32::MIN, |m, &x| m.max(x));
        let z1 = self.z1[bins].iter().fold(f32::MAX, |m, &x| m.min(x));
        self.chunk[c] = (most, z0, z1);
    }

    /// Bin `k` (unwrapped) after filling its chunk.
    fn bin(&mut self, occ: &PlanOccluders, k: i64) -> (f32, f32, f32) {
        let i = bin_index(k);
        self.ensure(occ, i / CHUNK);
        (self.w[i], self.z0[i], self.z1[i])
    }

    /// Whether every point of the world box (`center`, `half`) is hidden behind the binned leaves.
    pub(crate) fn hides(&mut self, occ: &PlanOccluders, center: Vec3, half: Vec3) -> bool {
        let (lo, hi) = (center - half, center + half);
        let [ex, ey, ez] = self.eye;
        let d_near = rect_distance([ex, ey], [lo.x, lo.y], [hi.x, hi.y]);
        if d_near.is_nan() || d_near < MIN_GROUP_DISTANCE_M || !(lo.z.is_finite() && hi.z.is_finite()) {
            return false;
        }
        // the leaf at distance w (heights z0..z1) hides what lies at plan distance >= d beyond it
        let behind = |w: f32, z0: f32, z1: f32, d: f32| {
            let t = w / d;
            w * (1.0 + DEPTH_MARGIN_REL) + DEPTH_MARGIN_M < d
                && ez + t * (lo.z - ez) >= z0 + Z_MARGIN_M
                && ez + t * (hi.z - ez) <= z1 - Z_MARGIN_M
        };
        // no crossing distance is below the nearest leaf's plan distance
        match self.views.first() {
            Some(v) if behind(v.d, f32::MIN, f32::MAX, d_near) => {}
            _ => return false,
        }
        let (cx, cy) = (center.x - ex, center.y - ey);
        let pc = pseudo_angle(cx, cy);
        if !pc.is_finite() {
            return false;
        }
        // A visible group usually shows in the direction of its centre, where the ray meets its box
        // (the centre is inside it) at a point no nearer than the box's nearest in that bin.
        {
            let (w, z0, z1) = self.bin(occ, (pc / BIN_WIDTH).floor() as i64);
            let len = cx.hypot(cy);
            let t = ray_entry([ex, ey], [cx / len, cy / len], [lo.x, lo.y], [hi.x, hi.y]);
            if t.is_none_or(|t| !behind(w, z0, z1, t.max(d_near))) {
                return false;
            }
        }
        let corners = [[lo.x, lo.y], [hi.x, lo.y], [lo.x, hi.y], [hi.x, hi.y]];
        // corner directions in bin units, unwrapped round the centre's direction
        let q = corners.map(|[x, y]| (pc + wrap(pseudo_angle(x - ex, y - ey) - pc)) / BIN_WIDTH);
        let qmin = q.iter().fold(f32::MAX, |m, &v| m.min(v));
        let qmax = q.iter().fold(f32::MIN, |m, &v| m.max(v));
        if !(qmin.is_finite() && qmax.is_finite()) {
            return false;
        }
        // a thousandth of a bin more on both sides: rounding never drops an edge bin
        let (k0, k1) = ((qmin - 1e-3).floor() as i64, (qmax + 1e-3).floor() as i64);
        // the nearest plan distance of the box within bins ka..=kb (infinite: the box misses them)
        let in_bins = |ka: i64, kb: i64| {
            let mut d = f32::INFINITY;
            for j in [ka, kb + 1] {
                if let Some(t) = ray_entry([ex, ey], occ.dirs[bin_index(j)], [lo.x, lo.y], [hi.x, hi.y]) {
                    d = d.min(t);
                }
            }
            for (c, &qc) in corners.iter().zip(&q) {
                if qc >= ka as f32 - 1e-3 && qc <= (kb + 1) as f32 + 1e-3 {
                    d = d.min((c[0] - ex).hypot(c[1] - ey));
                }
            }
            // a millimetre less for the rounding of the entry distances
            if d.is_finite() {
                (d - 1e-3).max(d_near)
            } else {
                d
            }
        };
        // chunk by chunk (aligned to CHUNK, clipped to k0..=k1): the chunk's summary against the
        // box's nearest distance overall, then inside the chunk's wedge, then bin by bin
        let mut ka = k0;
        while ka <= k1 {
            let kb = (ka.div_euclid(CHUNK as i64) * CHUNK as i64 + CHUNK as i64 - 1).min(k1);
            let c = bin_index(ka) / CHUNK;
            self.ensure(occ, c);
            let whole = ka.rem_euclid(CHUNK as i64) == 0 && kb - ka + 1 == CHUNK as i64;
            let mut d_chunk = None;
            if whole {
                let (w, z0, z1) = self.chunk[c];
                if behind(w, z0, z1, d_near) {
                    ka = kb + 1;
                    continue;
                }
                if w.is_finite() {
                    let d = in_bins(ka, kb);
                    if behind(w, z0, z1, d) {
                        ka = kb + 1;
                        continue;
                    }
                    d_chunk = Some(d);
                }
            }
            for k in ka..=kb {
                let i = bin_index(k);
                let (w, z0, z1) = (self.w[i], self.z0[i], self.z1[i]);
                if behind(w, z0, z1, d_near) {
                    continue;
                }
                if !w.is_finite() && k != k0 && k != k1 {
                    // every direction strictly inside the box's span meets the box
                    return false;
                }
                let dc = *d_chunk.get_or_insert_with(|| in_bins(ka, kb));
                if behind(w, z0, z1, dc) {
                    continue;
                }
                let d = in_bins(k, k);
                if d.is_finite() && !behind(w, z0, z1, d) {
                    return false;
                }
            }
            ka = kb + 1;
        }
        self.skipped += 1;
        true
    }
}

/// Entry distance of the ray `e + t dir` (t ≥ 0) into the rectangle `[lo, hi]`, if it meets it.
fn ray_entry(e: [f32; 2], dir: [f32; 2], lo: [f32; 2], hi: [f32; 2]) -> Option<f32> {
    let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
    for k in 0..2 {
        if dir[k] == 0.0 {
            if e[k] < lo[k] || e[k] > hi[k] {
                return None;
            }
        } else {
            let (a, b) = ((lo[k] - e[k]) / dir[k], (hi[k] - e[k]) / dir[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t0 <= t1).then_some(t0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_angles_increase_with_the_angle_and_invert() {
        let mut last = -1.0f32;
        for i in 0..3600 {
            let a = (i as f64 / 10.0).to_radians();
            let p = pseudo_angle(a.cos() as f32, a.sin() as f32);
            assert!((0.0..4.0).contains(&p) && p >= last, "{i}: {p} after {last}");
            last = p;
            let d = direction_of(p as f64);
            assert!(
                (d[0] as f64 - a.cos()).abs() < 1e-5 && (d[1] as f64 - a.sin()).abs() < 1e-5,
                "{i}: {d:?}"
            );
        }
        for (v, p) in [
            ([1.0, 0.0], 0.0),
            ([0.0, 2.0], 1.0),
            ([-3.0, 0.0], 2.0),
            ([0.0, -1.0], 3.0),
        ] {
            assert_eq!(pseudo_angle(v[0], v[1]), p);
        }
    }
}
