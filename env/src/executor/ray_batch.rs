//! [`RayBatch`]: the executor's sampled pixel rays and their integration into the [`LocalMap`].
//!
//! [`RayBatch::integrate`] gives exactly the map of integrating ray after ray through
//! [`LocalMap::add_hit`] (the executor did that until it became a third of the data engine's replay):
//! the per-ray arithmetic (back-projection, the rotation into the world, the cell division and floor)
//! runs as one branch-free pass over structure-of-arrays rays that the compiler vectorizes (AVX2 where
//! the CPU has it), giving each ray a cell code, then the hits are counted in ray order. The same IEEE
//! operations in the same order (no fused multiply-add), so the same bits; a ray whose cell lies
//! outside the map (or whose coordinates are too large for the 32-bit floor) goes through
//! `add_hit` itself, and when that grows the map the remaining codes are recomputed.

use gvln_sim::math::Vec3;

use crate::executor::LocalMap;

/// The code of a ray that adds nothing (no depth, beyond range, or neither floor nor obstacle).
const SKIP: u32 = u32::MAX;
/// Code flag: an obstacle hit (else floor support).
const OBSTACLE: u32 = 1 << 31;
/// Code flag: the cell is outside the map; `add_hit` handles the ray.
const OUTSIDE: u32 = 1 << 30;
/// Code bits of the cell index (a map has at most (200 m / cell)^2 cells, far below 2^30).
const CELL: u32 = OUTSIDE - 1;
/// Beyond this |cell coordinate| the 32-bit floor could differ from `floor_i64`: such rays go slow.
const MAX_FAST_COORD: f32 = (1u32 << 30) as f32;

/// What one integration needs besides the rays and the map (metres, radians).
#[derive(Clone, Copy, Debug)]
pub(crate) struct IntegrationParams {
    /// Estimated pose of the base: x, y and the heading's sine and cosine.
    pub x_m: f32,
    pub y_m: f32,
    pub sin: f32,
    pub cos: f32,
    /// Depth beyond this is skipped.
    pub max_range_m: f32,
    /// |z| within this is floor support.
    pub floor_band_m: f32,
    /// Obstacle points lie strictly between these heights.
    pub lo_m: f32,
    pub hi_m: f32,
}

/// Sampled rays in the base frame, as structure of arrays, with the per-frame scratch.
#[derive(Clone, Debug)]
pub(crate) struct RayBatch {
    index: Vec<usize>,
    ox: Vec<f32>,
    oy: Vec<f32>,
    oz: Vec<f32>,
    dx: Vec<f32>,
    dy: Vec<f32>,
    dz: Vec<f32>,
    depth: Vec<f32>,
    codes: Vec<u32>,
    avx2: bool,
}

/// The map's binning geometry as the codes pass sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Binning {
    origin: [f32; 2],
    offset: [i32; 2],
    width: u32,
    height: u32,
    cell_m: f32,
}

impl Binning {
    /// `None` when the offsets or sizes do not fit the 32-bit arithmetic (then every ray goes slow).
    fn of(map: &LocalMap) -> Option<Binning> {
        let (origin, offset, (w, h), cell_m) = map.binning();
        Some(Binning {
            origin,
            offset: [i32::try_from(offset[0]).ok()?, i32::try_from(offset[1]).ok()?],
            width: u32::try_from(w).ok().filter(|&w| w < CELL)?,
            height: u32::try_from(h).ok().filter(|&h| h < CELL)?,
            cell_m,
        })
        .filter(|b| (b.width as u64) * (b.height as u64) <= CELL as u64)
    }
}

impl RayBatch {
    /// A batch of rays: (index into the stitched depth image, origin, unit direction), base frame.
    pub(crate) fn new(rays: impl IntoIterator<Item = (usize, Vec3, Vec3)>) -> RayBatch {
        let mut b = RayBatch {
            index: Vec::new(),
            ox: Vec::new(),
            oy: Vec::new(),
            oz: Vec::new(),
            dx: Vec::new(),
            dy: Vec::new(),
            dz: Vec::new(),
            depth: Vec::new(),
            codes: Vec::new(),
            avx2: avx2_available(),
        };
        for (i, o, d) in rays {
            b.index.push(i);
            b.ox.push(o.x);
            b.oy.push(o.y);
            b.oz.push(o.z);
            b.dx.push(d.x);
            b.dy.push(d.y);
            b.dz.push(d.z);
        }
        b.depth = vec![0.0; b.index.len()];
        b.codes = vec![SKIP; b.index.len()];
        b
    }

    /// Use the AVX2 build of the codes pass where available (`true`, the default) or not: both give
    /// the same codes; the switch exists for tests.
    #[cfg(test)]
    pub(crate) fn with_simd(mut self, enabled: bool) -> RayBatch {
        self.avx2 = enabled && avx2_available();
        self
    }

    /// Ray `k`: (stitched index, origin, direction).
    #[cfg(test)]
    pub(crate) fn ray(&self, k: usize) -> (usize, Vec3, Vec3) {
        (
            self.index[k],
            Vec3::new(self.ox[k], self.oy[k], self.oz[k]),
            Vec3::new(self.dx[k], self.dy[k], self.dz[k]),
        )
    }

    /// Number of rays.
    pub(crate) fn len(&self) -> usize {
        self.index.len()
    }

    /// Integrate `depth_m` (the stitched depth image the indices point into) into `map`, bit for bit
    /// what [`RayBatch::integrate_scalar`] does. Panics like it if `depth_m` is too small.
    pub(crate) fn integrate(&mut self, map: &mut LocalMap, depth_m: &[f32], p: &IntegrationParams) {
        for (d, &i) in self.depth.iter_mut().zip(&self.index) {
            *d = depth_m[i];
        }
        let n = self.len();
        let mut bin = Binning::of(map);
        self.fill_codes(0, bin, p);
        let mut i = 0;
        while i < n {
            let code = self.codes[i];
            if code == SKIP {
            } else if code & OUTSIDE == 0 {
                map.count_hit((code & CELL) as usize, code & OBSTACLE == 0);
            } else {
                let (xy, floor) = self.ray_point(i, p).expect("an outside code has a point");
                map.add_hit(xy, floor);
                let now = Binning::of(map);
                if now != bin {
                    bin = now;
                    self.fill_codes(i + 1, bin, p);
                }
            }
            i += 1;
        }
    }

    /// Elevation mode ([`LocalMap::enable_elevation`]): every ray's world point (feet at `feet_z_m`)
    /// below the agent's head, `p.hi_m` above the feet, joins its cell's height span. Ray by ray (no
    /// batching: multi-storey worlds only; the planar path above is untouched).
    pub(crate) fn integrate_elevated(&self, map: &mut LocalMap, depth_m: &[f32], p: &IntegrationParams, feet_z_m: f32) {
        for (i, &k) in self.index.iter().enumerate() {
            let d = depth_m[k];
            if !(d > 0.0 && d <= p.max_range_m) {
                continue;
            }
            let b = Vec3::new(self.ox[i], self.oy[i], self.oz[i]) + d * Vec3::new(self.dx[i], self.dy[i], self.dz[i]);
            if b.z >= p.hi_m {
                continue;
            }
            map.add_height(Vec3::new(
                p.x_m + p.cos * b.x - p.sin * b.y,
                p.y_m + p.sin * b.x + p.cos * b.y,
                feet_z_m + b.z,
            ));
        }
    }

    /// The reference: every ray through [`RayBatch::ray_point`] and [`LocalMap::add_hit`] in order.
    #[cfg(test)]
    pub(crate) fn integrate_scalar(&self, map: &mut LocalMap, depth_m: &[f32], p: &IntegrationParams) {
        for (i, &k) in self.index.iter().enumerate() {
            if let Some((xy, floor)) = self.ray_point_at(i, depth_m[k], p) {
                map.add_hit(xy, floor);
            }
        }
    }

    fn ray_point(&self, i: usize, p: &IntegrationParams) -> Option<([f32; 2], bool)> {
        self.ray_point_at(i, self.depth[i], p)
    }

    /// World xy of ray `i` at depth `d` and whether it is floor support; `None` when it adds nothing.
    #[inline]
    fn ray_point_at(&self, i: usize, d: f32, p: &IntegrationParams) -> Option<([f32; 2], bool)> {
        if !(d > 0.0 && d <= p.max_range_m) {
            return None;
        }
        let b = Vec3::new(self.ox[i], self.oy[i], self.oz[i]) + d * Vec3::new(self.dx[i], self.dy[i], self.dz[i]);
        let xy = [p.x_m + p.cos * b.x - p.sin * b.y, p.y_m + p.sin * b.x + p.cos * b.y];
        if b.z.abs() <= p.floor_band_m {
            Some((xy, true))
        } else if b.z > p.lo_m && b.z < p.hi_m {
            Some((xy, false))
        } else {
            None
        }
    }

    fn fill_codes(&mut self, from: usize, bin: Option<Binning>, p: &IntegrationParams) {
        let Some(bin) = bin else {
            // Geometry beyond 32 bits: every contributing ray goes through add_hit.
            for i in from..self.len() {
                self.codes[i] = match self.ray_point(i, p) {
                    None => SKIP,
                    Some(_) => OUTSIDE,
                };
            }
            return;
        };
        let RayBatch {
            ox,
            oy,
            oz,
            dx,
            dy,
            dz,
            depth,
            codes,
            avx2,
            ..
        } = self;
        let s = Slices {
            ox: &ox[from..],
            oy: &oy[from..],
            oz: &oz[from..],
            dx: &dx[from..],
            dy: &dy[from..],
            dz: &dz[from..],
            depth: &depth[from..],
        };
        let out = &mut codes[from..];
        #[cfg(target_arch = "x86_64")]
        if *avx2 {
            // SAFETY: `avx2` is only set when the CPU has AVX2.
            unsafe { codes_avx2(&s, out, &bin, p) };
            return;
        }
        let _ = avx2;
        codes_generic(&s, out, &bin, p);
    }
}

struct Slices<'a> {
    ox: &'a [f32],
    oy: &'a [f32],
    oz: &'a [f32],
    dx: &'a [f32],
    dy: &'a [f32],
    dz: &'a [f32],
    depth: &'a [f32],
}

fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`codes_generic`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn codes_avx2(s: &Slices, out: &mut [u32], bin: &Binning, p: &IntegrationParams) {
    codes_generic(s, out, bin, p)
}

/// The cell code of every ray: the arithmetic of `RayBatch::ray_point_at` and `LocalMap::raw_cell`
/// without branches (selects only), so that it vectorizes.
// `max(..).min(..)`, not `clamp`: clamp keeps NaN, which the unchecked conversion must never see.
#[allow(clippy::manual_clamp)]
#[inline(always)]
fn codes_generic(s: &Slices, out: &mut [u32], bin: &Binning, p: &IntegrationParams) {
    let n = out.len();
    let (ox, oy, oz) = (&s.ox[..n], &s.oy[..n], &s.oz[..n]);
    let (dx, dy, dz, depth) = (&s.dx[..n], &s.dy[..n], &s.dz[..n], &s.depth[..n]);
    for i in 0..n {
        let d = depth[i];
        let valid = d > 0.0 && d <= p.max_range_m;
        // Vec3 `o + d * dir`, component by component.
        let bx = ox[i] + d * dx[i];
        let by = oy[i] + d * dy[i];
        let bz = oz[i] + d * dz[i];
        let x = p.x_m + p.cos * bx - p.sin * by;
        let y = p.y_m + p.sin * bx + p.cos * by;
        let floor = bz.abs() <= p.floor_band_m;
        let obstacle = bz > p.lo_m && bz < p.hi_m;
        let qx = (x - bin.origin[0]) / bin.cell_m;
        let qy = (y - bin.origin[1]) / bin.cell_m;
        // floor_i64 in 32 bits: exact while |q| < 2^30 (`fast` below). Clamped first (NaN becomes the
        // lower bound), so the unchecked conversion always has a representable integer and vectorizes
        // (a saturating `as i32` does not).
        let cx = qx.max(-MAX_FAST_COORD).min(MAX_FAST_COORD).floor();
        let cy = qy.max(-MAX_FAST_COORD).min(MAX_FAST_COORD).floor();
        // SAFETY: cx and cy are integers within ±2^30, representable in i32.
        let (fx, fy) = unsafe { (cx.to_int_unchecked::<i32>(), cy.to_int_unchecked::<i32>()) };
        let ix = fx.wrapping_sub(bin.offset[0]);
        let iy = fy.wrapping_sub(bin.offset[1]);
        let fast = qx.abs() < MAX_FAST_COORD && qy.abs() < MAX_FAST_COORD;
        let inside = fast && (ix as u32) < bin.width && (iy as u32) < bin.height;
        let cell = (iy as u32).wrapping_mul(bin.width).wrapping_add(ix as u32);
        let kind = if floor { 0 } else { OBSTACLE };
        let code = if inside { cell | kind } else { OUTSIDE | kind };
        out[i] = if valid && (floor || obstacle) { code } else { SKIP };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    fn params(x: f32, y: f32, yaw: f32) -> IntegrationParams {
        let (s, c) = yaw.sin_cos();
        IntegrationParams {
            x_m: x,
            y_m: y,
            sin: s,
            cos: c,
            max_range_m: 5.0,
            floor_band_m: 0.06,
            lo_m: 0.1,
            hi_m: 1.2,
        }
    }

    /// Random rays from a camera 1 m up looking around and down, depths including holes, NaN, out of
    /// range and far points that make the map grow: the batch gives exactly the ray-by-ray map, with
    /// and without AVX2, over frames from poses that walk off the initial extent.
    #[test]
    fn batch_integration_equals_ray_by_ray() {
        let mut rng = Pcg64Mcg::seed_from_u64(11);
        let n = 3000;
        let rays: Vec<(usize, Vec3, Vec3)> = (0..n)
            .map(|i| {
                let az: f32 = rng.random_range(-3.2..3.2);
                let el: f32 = rng.random_range(-1.2..0.6);
                let dir = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
                (i, Vec3::new(rng.random_range(-0.1..0.1), 0.0, 1.0), dir)
            })
            .collect();
        for simd in [true, false] {
            let mut batch = RayBatch::new(rays.iter().copied()).with_simd(simd);
            let mut fast = LocalMap::new(0.05, [0.0, 0.0], 2.0);
            let mut slow = fast.clone();
            for frame in 0..12 {
                let depth: Vec<f32> = (0..n)
                    .map(|_| match rng.random_range(0..20) {
                        0 => 0.0,
                        1 => f32::NAN,
                        2 => 9.0,
                        3 => f32::INFINITY,
                        _ => rng.random_range(0.01..5.0),
                    })
                    .collect();
                let p = params(frame as f32 * 1.7 - 6.0, 0.3 * frame as f32, 0.9 * frame as f32);
                batch.integrate(&mut fast, &depth, &p);
                batch.integrate_scalar(&mut slow, &depth, &p);
                assert_eq!(fast.binning(), slow.binning(), "simd {simd} frame {frame}");
                assert!(fast.hits_equal(&slow), "simd {simd} frame {frame}: hit counts differ");
            }
            // the walk grew the map well past its initial 2 m
            assert!(fast.dims().0 > 80, "{:?}", fast.dims());
        }
    }
}
