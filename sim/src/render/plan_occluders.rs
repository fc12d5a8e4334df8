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

/// Direction bins round the eye.
const BINS: usize = 4096;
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
    /// Unit direction of bin edge `i` (angle `i * 2π / BINS - π`).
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
            (0..BINS)
                .map(|i| {
                    let a = i as f64 * std::f64::consts::TAU / BINS as f64 - std::f64::consts::PI;
                    [a.cos() as f32, a.sin() as f32]
                })
                .collect()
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

/// The binned wall shadows round one eye (per-thread, rebuilt when the eye moves).
#[derive(Clone, Debug, Default)]
pub(crate) struct PlanShadow {
    /// Occluder set, eye position and nearest allowed leaf distance (bits) of the bins.
    key: Option<(u64, [u32; 5])>,
    eye: [f32; 3],
    /// Per bin: crossing distance of its nearest covering leaf (infinite: none), its height range.
    w: Vec<f32>,
    z0: Vec<f32>,
    z1: Vec<f32>,
    /// Per chunk of `CHUNK` bins: the largest distance, the highest bottom, the lowest top.
    chunk: Vec<(f32, f32, f32)>,
    /// The smallest distance of any bin: nothing nearer is behind a leaf.
    w_min: f32,
    /// Groups skipped since the counter was last read (for tests).
    pub(crate) skipped: u64,
}

/// Shortest wrap of an angle difference into `[-π, π]`.
fn wrap(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    if a > PI {
        a - TAU
    } else if a < -PI {
        a + TAU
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

impl PlanShadow {
    /// Bin the shadows of `occ` round `eye`, leaving out leaves nearer (plan) than `min_leaf_m`
    /// and farther than `max_leaf_m` (they and what lies behind them are beyond the far plane
    /// wherever they are in view); kept as they are when the last call had the same arguments (the
    /// cameras of a rig).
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
        self.w.clear();
        self.w.resize(BINS, f32::INFINITY);
        self.z0.resize(BINS, 0.0);
        self.z1.resize(BINS, 0.0);
        let bw = std::f32::consts::TAU / BINS as f32;
        let pi = std::f32::consts::PI;
        let e = [eye.x, eye.y];
        for l in &occ.leaves {
            if !(eye.z > l.z0 + Z_MARGIN_M && eye.z < l.z1 - Z_MARGIN_M) {
                continue;
            }
            let d = rect_distance(e, l.lo, l.hi);
            if d <= min_leaf_m || d > max_leaf_m {
                continue;
            }
            let (a, b) = if l.along_x {
                ([l.u0, l.line], [l.u1, l.line])
            } else {
                ([l.line, l.u0], [l.line, l.u1])
            };
            let aa = (a[1] - e[1]).atan2(a[0] - e[0]);
            let ab = (b[1] - e[1]).atan2(b[0] - e[0]);
            let d = wrap(ab - aa);
            let (start, span) = if d >= 0.0 { (aa, d) } else { (ab, -d) };
            // the bins entirely inside the leaf's angular span
            let k0 = ((start + pi) / bw).ceil() as i64;
            let k1 = ((start + span + pi) / bw).floor() as i64;
            let (off, axis) = if l.along_x {
                (l.line - e[1], 1)
            } else {
                (l.line - e[0], 0)
            };
            let cross = |k: i64| off * occ.inv_dirs[k.rem_euclid(BINS as i64) as usize][axis];
            if k1 <= k0 {
                continue;
            }
            let mut prev = cross(k0);
            for k in k0..k1 {
                let next = cross(k + 1);
                let w = prev.max(next);
                prev = next;
                let i = k.rem_euclid(BINS as i64) as usize;
                if w > 0.0 && w < self.w[i] {
                    (self.w[i], self.z0[i], self.z1[i]) = (w, l.z0, l.z1);
                }
            }
        }
        self.w_min = self.w.iter().fold(f32::INFINITY, |m, &v| m.min(v));
        self.chunk.clear();
        for c in 0..BINS / CHUNK {
            let r = c * CHUNK..(c + 1) * CHUNK;
            let w = self.w[r.clone()].iter().fold(0.0f32, |m, &v| m.max(v));
            let z0 = self.z0[r.clone()].iter().fold(f32::MIN, |m, &v| m.max(v));
            let z1 = self.z1[r].iter().fold(f32::MAX, |m, &v| m.min(v));
            self.chunk.push((w, z0, z1));
        }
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
        if !behind(self.w_min, f32::MIN, f32::MAX, d_near) {
            return false;
        }
        let bw = std::f32::consts::TAU / BINS as f32;
        let pi = std::f32::consts::PI;
        let ac = (center.y - ey).atan2(center.x - ex);
        // A visible group usually shows in the direction of its centre, where the ray meets its box
        // (the centre is inside it) at a point no nearer than the box's nearest in that bin.
        {
            let kc = ((ac + pi) / bw).floor() as i64;
            let i = kc.rem_euclid(BINS as i64) as usize;
            let (cx, cy) = (center.x - ex, center.y - ey);
            let len = cx.hypot(cy);
            let t = ray_entry([ex, ey], [cx / len, cy / len], [lo.x, lo.y], [hi.x, hi.y]);
            if t.is_none_or(|t| !behind(self.w[i], self.z0[i], self.z1[i], t.max(d_near))) {
                return false;
            }
        }
        let corners = [[lo.x, lo.y], [hi.x, lo.y], [lo.x, hi.y], [hi.x, hi.y]];
        // corner directions in bin units, unwrapped round the centre's direction
        let q = corners.map(|[x, y]| (ac + wrap((y - ey).atan2(x - ex) - ac) + pi) / bw);
        let qmin = q.iter().fold(f32::MAX, |m, &v| m.min(v));
        let qmax = q.iter().fold(f32::MIN, |m, &v| m.max(v));
        if !(qmin.is_finite() && qmax.is_finite()) {
            return false;
        }
        // a thousandth of a bin more on both sides: atan2's rounding never drops an edge bin
        let (k0, k1) = ((qmin - 1e-3).floor() as i64, (qmax + 1e-3).floor() as i64);
        // the nearest plan distance of the box within bins ka..kb (infinite: the box misses them)
        let in_bins = |ka: i64, kb: i64| {
            let mut d = f32::INFINITY;
            for j in [ka, kb + 1] {
                let [dx, dy] = occ.dirs[j.rem_euclid(BINS as i64) as usize];
                if let Some(t) = ray_entry([ex, ey], [dx, dy], [lo.x, lo.y], [hi.x, hi.y]) {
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
        let bin = |k: i64| {
            let i = k.rem_euclid(BINS as i64) as usize;
            (self.w[i], self.z0[i], self.z1[i])
        };
        // chunk by chunk (aligned to CHUNK, clipped to k0..=k1): the chunk's summary against the
        // box's nearest distance overall, then inside the chunk's wedge, then bin by bin
        let mut ka = k0;
        while ka <= k1 {
            let kb = (ka.div_euclid(CHUNK as i64) * CHUNK as i64 + CHUNK as i64 - 1).min(k1);
            let whole = ka.rem_euclid(CHUNK as i64) == 0 && kb - ka + 1 == CHUNK as i64;
            let mut d_chunk = None;
            if whole {
                let (w, z0, z1) = self.chunk[ka.rem_euclid(BINS as i64) as usize / CHUNK];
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
                let (w, z0, z1) = bin(k);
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
