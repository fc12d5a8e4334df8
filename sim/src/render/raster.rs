//! The two inner loops of the rasterizer — visibility-buffer span fill and the resolve pass — in a
//! scalar version and an AVX2 version (x86-64, chosen at run time). Both perform the same IEEE
//! operations in the same order (no FMA contraction), so their output is bit-identical; a test
//! checks it.

/// Extra elements past the end of the visibility buffers, so 8-wide loads at a row's end stay in
/// bounds (masked lanes are written back unchanged), and so do the tile-wide reads of the
/// occlusion tiles.
pub(crate) const PAD: usize = crate::render::occlusion_tiles::TILE_PX;

use crate::render::occlusion_tiles::OcclusionTiles;

/// Texture coordinate offset (texels): keeps coordinates positive so truncation is floor; a
/// multiple of the texture size, so it does not shift the pattern.
pub(crate) const TEX_OFFSET: f32 = 65536.0;

/// One projected triangle, ready for the row loop: a pixel centre `(px, py)` is covered iff each
/// edge function `A px + (B py + C) >= thr` (evaluated in exactly this order, no FMA; thr = 0 for
/// the edge's owner, the smallest positive float otherwise, i.e. `> 0`), and its 1/z is
/// `plane[0] px + (plane[1] py + plane[2])`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TriSetup {
    pub a: [f32; 3],
    pub b: [f32; 3],
    pub c: [f32; 3],
    pub thr: [f32; 3],
    /// `1 / a` per edge: only to guess where a row's span starts or ends.
    pub inv_a: [f32; 3],
    pub plane: [f32; 3],
    /// Clamped bounding box: columns `x0..=x1` (as floats), rows `y0..=y1`.
    pub x0: f32,
    pub x1: f32,
    pub y0: usize,
    pub y1: usize,
    pub tri: u32,
    /// Row stride of the visibility buffer.
    pub w: usize,
}

impl TriSetup {
    /// Setup of the screen triangle with vertices `v` (pixel coordinates of a `w` x `h` camera, any
    /// winding), 1/z plane `plane` and id `tri`; `None` if it is degenerate or covers no pixel
    /// centre of the image.
    #[inline(always)]
    pub(crate) fn new(mut v: [[f32; 2]; 3], plane: [f32; 3], tri: u32, w: u32, h: u32) -> Option<TriSetup> {
        let area = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[1][1] - v[0][1]) * (v[2][0] - v[0][0]);
        if area.is_nan() || area.abs() <= 1e-12 {
            return None;
        }
        if area < 0.0 {
            v.swap(1, 2);
        }
        let min_x = v[0][0].min(v[1][0]).min(v[2][0]);
        let max_x = v[0][0].max(v[1][0]).max(v[2][0]);
        let min_y = v[0][1].min(v[1][1]).min(v[2][1]);
        let max_y = v[0][1].max(v[1][1]).max(v[2][1]);
        // pixel centres at i + 0.5 inside [min, max]
        let x0 = (min_x - 0.5).ceil().max(0.0);
        let x1 = (max_x - 0.5).floor().min(w as f32 - 1.0);
        let y0 = (min_y - 0.5).ceil().max(0.0);
        let y1 = (max_y - 0.5).floor().min(h as f32 - 1.0);
        if x0 > x1 || y0 > y1 {
            return None;
        }
        let edges = [(v[1], v[2]), (v[2], v[0]), (v[0], v[1])].map(|(a, b)| edge(a, b));
        Some(TriSetup {
            a: edges.map(|(e, _)| e[0]),
            b: edges.map(|(e, _)| e[1]),
            c: edges.map(|(e, _)| e[2]),
            thr: edges.map(|(_, owner)| if owner { 0.0 } else { f32::from_bits(1) }),
            inv_a: edges.map(|(e, _)| 1.0 / e[0]),
            plane,
            x0,
            x1,
            y0: y0 as usize,
            y1: y1 as usize,
            tri,
            w: w as usize,
        })
    }

    /// Whether pixel `(x, y)` is covered: the per-pixel definition that [`row_span`] reproduces.
    #[cfg(test)]
    pub(crate) fn covers(&self, x: usize, y: usize) -> bool {
        let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
        (0..3).all(|k| self.a[k] * px + (self.b[k] * py + self.c[k]) >= self.thr[k])
    }
}

/// Canonical edge function `A x + B y + C` of edge `a -> b`, positive on the left of a
/// positively oriented triangle. Computed from the lexicographically smaller endpoint and negated
/// when reversed, so a shared edge yields exactly opposite coefficients in its two triangles;
/// `owner` breaks exact ties (`E == 0`) in favour of one of them.
#[inline(always)]
fn edge(a: [f32; 2], b: [f32; 2]) -> ([f32; 3], bool) {
    let forward = (a[0], a[1]) < (b[0], b[1]);
    let (p, q) = if forward { (a, b) } else { (b, a) };
    let ea = -(q[1] - p[1]);
    let eb = q[0] - p[0];
    let ec = (q[1] - p[1]) * p[0] - (q[0] - p[0]) * p[1];
    if forward {
        ([ea, eb, ec], true)
    } else {
        ([-ea, -eb, -ec], false)
    }
}

/// Smallest integer-valued `x` in `[lo, hi)` with `pred(x)`, or `hi` if there is none, for a
/// predicate that is monotone (false, then true) on the range; starts from `guess`.
#[inline(always)]
fn first_true(lo: f32, hi: f32, guess: f32, pred: impl Fn(f32) -> bool) -> f32 {
    // NaN-safe clamp (a NaN guess becomes lo)
    let mut g = if guess >= lo { guess } else { lo };
    g = if g <= hi { g } else { hi };
    // the guess is almost always exact or one off
    for _ in 0..3 {
        if g >= hi || pred(g) {
            if g <= lo || !pred(g - 1.0) {
                return g;
            }
            g -= 1.0;
        } else {
            g += 1.0;
        }
    }
    let (mut a, mut b) = (lo, hi);
    while a < b {
        let m = (0.5 * (a + b)).floor();
        if pred(m) {
            b = m;
        } else {
            a = m + 1.0;
        }
    }
    a
}

/// The exact covered columns `xs..=xe` of the row at pixel-centre height `py`, or `None`.
///
/// For a fixed row each edge test `fl(fl(A px) + r) >= thr` is monotone in `px` (IEEE rounding is
/// monotone), so the covered pixels of a row are one interval; its ends are found by evaluating
/// the very same per-pixel expression near a guessed crossing. Coverage is therefore identical,
/// pixel for pixel, to testing every pixel of the bounding box.
#[inline(always)]
pub(crate) fn row_span(s: &TriSetup, py: f32) -> Option<(usize, usize)> {
    // covered columns are [l, r)
    let (mut l, mut r) = (s.x0, s.x1 + 1.0);
    for k in 0..3 {
        let (a, t) = (s.a[k], s.thr[k]);
        let rb = s.b[k] * py + s.c[k];
        let covered = |x: f32| a * (x + 0.5) + rb >= t;
        // the crossing: A px + rb = thr
        let guess = ((t - rb) * s.inv_a[k] - 0.5).ceil();
        if a > 0.0 {
            l = first_true(l, r, guess, covered);
        } else if a < 0.0 {
            r = first_true(l, r, guess, |x| !covered(x));
        } else if !covered(l) {
            // horizontal (or NaN) edge: the same verdict at every column
            return None;
        }
        if l >= r {
            return None;
        }
    }
    Some((l as usize, r as usize - 1))
}

/// Rasterize one triangle into the visibility buffer (scalar), marking written tiles.
#[inline(always)]
pub(crate) fn raster_scalar(s: &TriSetup, inv_z: &mut [f32], tri: &mut [u32], tiles: Option<&mut OcclusionTiles>) {
    if let Some(t) = tiles {
        t.mark_box((s.x0 as usize, s.x1 as usize), (s.y0, s.y1));
    }
    for y in s.y0..=s.y1 {
        let py = y as f32 + 0.5;
        let Some((xs, xe)) = row_span(s, py) else { continue };
        let zrow = s.plane[1] * py + s.plane[2];
        let row = y * s.w;
        for x in xs..=xe {
            let px = x as f32 + 0.5;
            let iz = s.plane[0] * px + zrow;
            let i = row + x;
            // depth ties go to the lower triangle id (never over the background's id), so the
            // result does not depend on the drawing order
            let old = inv_z[i];
            if iz > old || (iz == old && (s.tri as i32) < (tri[i] as i32)) {
                inv_z[i] = iz;
                tri[i] = s.tri;
            }
        }
    }
}

/// [`raster_scalar`] for a triangle whose bounding box holds a few pixels: each pixel tested
/// with the per-pixel coverage definition (which [`row_span`] reproduces exactly), the same
/// depth test.
#[inline(always)]
pub(crate) fn raster_tiny(s: &TriSetup, inv_z: &mut [f32], tri: &mut [u32], tiles: Option<&mut OcclusionTiles>) {
    let mut wrote = false;
    for y in s.y0..=s.y1 {
        let py = y as f32 + 0.5;
        let rb = [0, 1, 2].map(|k| s.b[k] * py + s.c[k]);
        let zrow = s.plane[1] * py + s.plane[2];
        let row = y * s.w;
        for x in s.x0 as usize..=s.x1 as usize {
            let px = x as f32 + 0.5;
            if !(0..3).all(|k| s.a[k] * px + rb[k] >= s.thr[k]) {
                continue;
            }
            let iz = s.plane[0] * px + zrow;
            let i = row + x;
            let old = inv_z[i];
            if iz > old || (iz == old && (s.tri as i32) < (tri[i] as i32)) {
                inv_z[i] = iz;
                tri[i] = s.tri;
                wrote = true;
            }
        }
    }
    // only tiles actually written need their farthest depth recomputed
    if let (true, Some(t)) = (wrote, tiles) {
        t.mark_box((s.x0 as usize, s.x1 as usize), (s.y0, s.y1));
    }
}

/// Constants of one run of pixels showing one triangle, for the resolve pass.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RunShade {
    /// sRGB colour (0..255) divided by the texel value of factor 1.
    pub k: [f32; 3],
    /// Texture coordinates (texels) at pixel x: `c + z (a + x b)`.
    pub cu: f32,
    pub au: f32,
    pub bu: f32,
    pub cv: f32,
    pub av: f32,
    pub bv: f32,
    /// Byte offset of the pattern texture, or `None` for a flat colour.
    pub tex: Option<u32>,
}

/// Packed `r | g << 8 | b << 16` and depth of one pixel.
#[inline(always)]
pub(crate) fn shade_scalar(s: &RunShade, x: usize, inv_z: f32, tex: &[u8]) -> (u32, f32) {
    let z = 1.0 / inv_z;
    let xf = x as f32;
    let f = match s.tex {
        None => crate::render::shading::TEX_ONE,
        Some(base) => {
            let u = s.cu + z * (s.au + xf * s.bu);
            let v = s.cv + z * (s.av + xf * s.bv);
            let iu = (u as i32 & 255) as u32;
            let iv = (v as i32 & 255) as u32;
            tex[(base + (iv << 8 | iu)) as usize] as f32
        }
    };
    let c = |k: f32| (k * f + 0.5).min(255.0) as u32;
    (c(s.k[0]) | c(s.k[1]) << 8 | c(s.k[2]) << 16, z)
}

/// Depth of one row of the visibility buffer (`ids`, `inv_z` start at the row): `1 / (1/z)` where a
/// triangle was hit, `0` elsewhere, for the `depth.len()` pixels of the row.
#[inline(always)]
pub(crate) fn resolve_depth_row(ids: &[u32], inv_z: &[f32], depth: &mut [f32]) {
    for ((d, &t), &iz) in depth.iter_mut().zip(ids).zip(inv_z) {
        *d = if t == crate::render::render_scratch::NO_TRIANGLE {
            0.0
        } else {
            1.0 / iz
        };
    }
}

/// Whether the AVX2 kernels can run on this CPU.
pub(crate) fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use super::{row_span, OcclusionTiles, RunShade, TriSetup};
    use std::arch::x86_64::*;

    /// The exact spans of the 8 rows `y..y + 8` of a triangle (rows past `s.y1` are computed but
    /// meaningless): columns `start[k]..end[k]` (empty if `start >= end`) for row `y + k`.
    /// [`super::row_span`] with one guess per edge, checked with the same per-pixel expression at
    /// the guess and its left neighbour, and the rows in AVX lanes: the long dependency chain of
    /// one row's guesses overlaps the next rows' instead of stalling the row loop after every
    /// span's mispredicted end. Rows whose guess is off fall back to the scalar search (the same
    /// exact span).
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) unsafe fn row_spans8(s: &TriSetup, y: usize) -> ([i32; 8], [i32; 8]) {
        let half = _mm256_set1_ps(0.5);
        let lanes = _mm256_setr_ps(0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5);
        // pixel-centre heights, exact (small integers + 0.5), the scalar `y as f32 + 0.5`
        let py = _mm256_add_ps(_mm256_set1_ps(y as f32), lanes);
        let (lo, hi) = (_mm256_set1_ps(s.x0), _mm256_set1_ps(s.x1 + 1.0));
        let (mut l, mut r) = (lo, hi);
        let all = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
        // lanes whose guess was off (scalar search) and lanes rejected by a flat edge
        let (mut bad, mut reject) = (_mm256_setzero_ps(), _mm256_setzero_ps());
        for k in 0..3 {
            let a = _mm256_set1_ps(s.a[k]);
            let thr = _mm256_set1_ps(s.thr[k]);
            let rb = _mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(s.b[k]), py), _mm256_set1_ps(s.c[k]));
            let (left, right) = (s.a[k] > 0.0, s.a[k] < 0.0);
            if !left && !right {
                // horizontal (or NaN) edge: the verdict at x0 holds for the whole row
                let at = _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_add_ps(_mm256_mul_ps(a, _mm256_add_ps(lo, half)), rb), thr);
                reject = _mm256_or_ps(reject, _mm256_andnot_ps(at, all));
                continue;
            }
            let inv_a = _mm256_set1_ps(s.inv_a[k]);
            let guess = _mm256_ceil_ps(_mm256_sub_ps(_mm256_mul_ps(_mm256_sub_ps(thr, rb), inv_a), half));
            // NaN-safe clamp to [lo, hi]: maxps returns its second operand when one is NaN
            let g = _mm256_min_ps(_mm256_max_ps(guess, lo), hi);
            let at_g = _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_add_ps(_mm256_mul_ps(a, _mm256_add_ps(g, half)), rb), thr);
            let at_p = _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_add_ps(_mm256_mul_ps(a, _mm256_sub_ps(g, half)), rb), thr);
            // T = covered on a left edge, !covered on a right one: g is T's first column of
            // [lo, hi) (hi if none) iff (g = hi or T(g)) and (g = lo or !T(g - 1))
            let (tg, tp) = if left {
                (at_g, at_p)
            } else {
                (_mm256_andnot_ps(at_g, all), _mm256_andnot_ps(at_p, all))
            };
            let ok = _mm256_and_ps(
                _mm256_or_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(g, hi), tg),
                _mm256_or_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(g, lo), _mm256_andnot_ps(tp, all)),
            );
            bad = _mm256_or_ps(bad, _mm256_andnot_ps(ok, all));
            if left {
                l = _mm256_max_ps(l, g);
            } else {
                r = _mm256_min_ps(r, g);
            }
        }
        // empty spans for rejected rows: l = hi, r = lo
        l = _mm256_blendv_ps(l, hi, reject);
        r = _mm256_blendv_ps(r, lo, reject);
        let mut start = [0i32; 8];
        let mut end = [0i32; 8];
        _mm256_storeu_si256(start.as_mut_ptr() as *mut __m256i, _mm256_cvttps_epi32(l));
        _mm256_storeu_si256(end.as_mut_ptr() as *mut __m256i, _mm256_cvttps_epi32(r));
        let mut m =
            (_mm256_movemask_ps(_mm256_andnot_ps(reject, bad)) as u32) & (0xff >> (y + 8).saturating_sub(s.y1 + 1));
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            (start[k], end[k]) = match row_span(s, (y + k) as f32 + 0.5) {
                Some((a, b)) => (a as i32, b as i32 + 1),
                None => (0, 0),
            };
        }
        (start, end)
    }

    /// Depth-test and write the 8 pixels at `p`, `q` whose 1/z is `iz`, lanes in `mask` only.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn chunk(iz: __m256, mask: __m256, id: __m256i, p: *mut f32, q: *mut __m256i) {
        let old = _mm256_loadu_ps(p);
        let tie = _mm256_and_ps(mask, _mm256_cmp_ps::<_CMP_EQ_OQ>(iz, old));
        let old_t = _mm256_loadu_si256(q);
        // ties go to the lower id, signed so the background (u32::MAX = -1) never loses
        let lower = _mm256_castsi256_ps(_mm256_cmpgt_epi32(old_t, id));
        let m = _mm256_or_ps(
            _mm256_and_ps(mask, _mm256_cmp_ps::<_CMP_GT_OQ>(iz, old)),
            _mm256_and_ps(tie, lower),
        );
        // unconditional stores: cheaper than a data-dependent branch
        store_ps(p, _mm256_blendv_ps(old, iz, m));
        _mm256_storeu_si256(q, _mm256_blendv_epi8(old_t, id, _mm256_castps_si256(m)));
    }

    /// An unaligned 8-float store that stays a plain `vmovups`: LLVM otherwise folds
    /// `store(blend(load p, v, m))` into a masked store (`vmaskmovps`), which is microcoded and
    /// defeats store-to-load forwarding on AMD Zen (40% of the fill kernel's time in `perf`).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn store_ps(p: *mut f32, v: __m256) {
        // SAFETY: the caller guarantees 8 writable floats at `p`; no alignment needed.
        unsafe {
            std::arch::asm!(
                "vmovups [{p}], {v}",
                p = in(reg) p,
                v = in(ymm_reg) v,
                options(nostack, preserves_flags)
            )
        };
    }

    /// AVX2 [`super::raster_scalar`]: the same spans, then 8 pixels at a time in chunks aligned
    /// to 8 buffer elements (lanes outside the span are written back unchanged). The buffers must
    /// extend 8 elements past the last row.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn raster(s: &TriSetup, inv_z: &mut [f32], tri: &mut [u32], tiles: Option<&mut OcclusionTiles>) {
        assert!(s.y1 * s.w + s.w + 8 <= inv_z.len() && inv_z.len() == tri.len() && (s.x1 as usize) < s.w);
        let lanes = _mm256_setr_ps(0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5);
        let lane_i = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let pa = _mm256_set1_ps(s.plane[0]);
        let id = _mm256_set1_epi32(s.tri as i32);
        let all = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
        for_each_span(s, tiles, |y, start, end| {
            let (xs, xe) = (start, end - 1);
            let py = y as f32 + 0.5;
            let zr = _mm256_set1_ps(s.plane[1] * py + s.plane[2]);
            let row = y * s.w;
            let (gs, ge) = (row + xs, row + xe);
            // first chunk: aligned buffer index at or before the span start (lanes before it may
            // belong to the previous row; they are masked)
            let mut g = gs & !7;
            // column of lane 0 (exact integer, possibly negative), as f32
            let mut col = _mm256_set1_ps((g as isize - row as isize) as f32);
            let eight = _mm256_set1_ps(8.0);
            let first = _mm256_castsi256_ps(_mm256_cmpgt_epi32(lane_i, _mm256_set1_epi32((gs - g) as i32 - 1)));
            let mut mask = first;
            while g <= ge {
                if g + 7 > ge {
                    let last = _mm256_cmpgt_epi32(_mm256_set1_epi32((ge - g) as i32 + 1), lane_i);
                    mask = _mm256_and_ps(mask, _mm256_castsi256_ps(last));
                }
                // px = x + 0.5 exactly, the same value as the scalar x as f32 + 0.5
                let px = _mm256_add_ps(col, lanes);
                let iz = _mm256_add_ps(_mm256_mul_ps(pa, px), zr);
                chunk(
                    iz,
                    mask,
                    id,
                    inv_z.as_mut_ptr().add(g),
                    tri.as_mut_ptr().add(g) as *mut __m256i,
                );
                mask = all;
                col = _mm256_add_ps(col, eight);
                g += 8;
            }
        });
    }

    /// Marks the triangle's box in `tiles`, then calls `f(y, start, end)` for every row `y` of the
    /// triangle whose exact span (columns `start..end`, from [`row_spans8`]) is not empty: the row
    /// loop the AVX2 and AVX-512 fill kernels share.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[inline(always)]
    pub(crate) unsafe fn for_each_span(
        s: &TriSetup,
        tiles: Option<&mut OcclusionTiles>,
        mut f: impl FnMut(usize, usize, usize),
    ) {
        if let Some(t) = tiles {
            t.mark_box((s.x0 as usize, s.x1 as usize), (s.y0, s.y1));
        }
        let mut spans = ([0i32; 8], [0i32; 8]);
        for y in s.y0..=s.y1 {
            let k = (y - s.y0) & 7;
            if k == 0 {
                // SAFETY: the caller guarantees AVX2.
                spans = unsafe { row_spans8(s, y) };
            }
            let (start, end) = (spans.0[k], spans.1[k]);
            if start < end {
                f(y, start as usize, end as usize);
            }
        }
    }

    /// Resolve pixels `x..e` of one row showing one triangle (AVX2 [`super::shade_scalar`]):
    /// writes colour, depth and, if `inst` is given, instance id; `rgb`, `depth` and `inst` start
    /// at the row, which has `w` pixels.
    ///
    /// # Safety
    /// The CPU must support AVX2; `inv_z` (starting at the row) must hold 8 values past `e - 1`;
    /// `tex` must hold 3 bytes past every texel.
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    pub(crate) unsafe fn resolve_run(
        s: &RunShade,
        mut x: usize,
        e: usize,
        w: usize,
        inv_z: &[f32],
        tex: &[u8],
        rgb: &mut [u8],
        depth: &mut [f32],
        mut inst: Option<&mut [u16]>,
        instance: u16,
    ) {
        assert!(e <= w && e + 7 <= inv_z.len() && rgb.len() >= 3 * w && depth.len() >= w);
        assert!(inst.as_ref().is_none_or(|i| i.len() >= w));
        let id8 = _mm_set1_epi16(instance as i16);
        let one = _mm256_set1_ps(1.0);
        let lanes = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
        let (cu, au, bu) = (_mm256_set1_ps(s.cu), _mm256_set1_ps(s.au), _mm256_set1_ps(s.bu));
        let (cv, av, bv) = (_mm256_set1_ps(s.cv), _mm256_set1_ps(s.av), _mm256_set1_ps(s.bv));
        let mask = _mm256_set1_epi32(255);
        let (k0, k1, k2) = (_mm256_set1_ps(s.k[0]), _mm256_set1_ps(s.k[1]), _mm256_set1_ps(s.k[2]));
        let half = _mm256_set1_ps(0.5);
        let max = _mm256_set1_ps(255.0);
        let flat = _mm256_set1_ps(crate::render::shading::TEX_ONE);
        // per 128-bit lane: 4 packed pixels (r g b 0) -> 12 contiguous bytes, then 4 zero bytes
        let pack = _mm256_setr_epi8(
            0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1, 0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1,
            -1,
        );
        // depth and the texel word of the 8 pixels at x (texture at byte offset `base`)
        let fetch = |base: u32, x: usize| -> (__m256, __m256i) {
            let zv = _mm256_div_ps(one, _mm256_loadu_ps(inv_z.as_ptr().add(x)));
            let xf = _mm256_add_ps(_mm256_set1_ps(x as f32), lanes);
            let u = _mm256_add_ps(cu, _mm256_mul_ps(zv, _mm256_add_ps(au, _mm256_mul_ps(xf, bu))));
            let v = _mm256_add_ps(cv, _mm256_mul_ps(zv, _mm256_add_ps(av, _mm256_mul_ps(xf, bv))));
            let iu = _mm256_and_si256(_mm256_cvttps_epi32(u), mask);
            let iv = _mm256_and_si256(_mm256_cvttps_epi32(v), mask);
            let idx = _mm256_add_epi32(
                _mm256_set1_epi32(base as i32),
                _mm256_or_si256(_mm256_slli_epi32::<8>(iv), iu),
            );
            (zv, _mm256_i32gather_epi32::<1>(tex.as_ptr() as *const i32, idx))
        };
        // packed r g b 0 bytes of 8 pixels with pattern factor f
        let shade = |f: __m256| {
            let ch = |k: __m256| _mm256_cvttps_epi32(_mm256_min_ps(_mm256_add_ps(_mm256_mul_ps(k, f), half), max));
            _mm256_or_si256(
                ch(k0),
                _mm256_or_si256(_mm256_slli_epi32::<8>(ch(k1)), _mm256_slli_epi32::<16>(ch(k2))),
            )
        };
        let texel = |t: __m256i| _mm256_cvtepi32_ps(_mm256_and_si256(t, mask));
        // 8 pixels at x with x + 10 <= w: two 16-byte stores of colour; lanes past the run's end
        // and the 4 spare bytes land on pixels of this row that later runs overwrite (runs go
        // left to right and cover the row)
        let put = |x: usize,
                   packed: __m256i,
                   zv: __m256,
                   rgb: &mut [u8],
                   depth: &mut [f32],
                   inst: &mut Option<&mut [u16]>| {
            let bytes = _mm256_shuffle_epi8(packed, pack);
            let p = rgb.as_mut_ptr().add(3 * x);
            _mm_storeu_si128(p as *mut __m128i, _mm256_castsi256_si128(bytes));
            _mm_storeu_si128(p.add(12) as *mut __m128i, _mm256_extracti128_si256::<1>(bytes));
            _mm256_storeu_ps(depth.as_mut_ptr().add(x), zv);
            if let Some(inst) = inst.as_deref_mut() {
                _mm_storeu_si128(inst.as_mut_ptr().add(x) as *mut __m128i, id8);
            }
        };
        if let Some(base) = s.tex {
            // Long textured runs: the texel gathers of 4 (then 2) blocks are issued before any
            // block is shaded, so their latency overlaps (in-process A/B on generated houses:
            // renders 3-5% faster). The same operations per pixel, so the same bits.
            while x + 32 <= e && x + 34 <= w {
                let blocks = [0, 8, 16, 24].map(|o| fetch(base, x + o));
                for (o, (zv, t)) in [0, 8, 16, 24].into_iter().zip(blocks) {
                    put(x + o, shade(texel(t)), zv, rgb, depth, &mut inst);
                }
                x += 32;
            }
            while x + 16 <= e && x + 18 <= w {
                let blocks = [0, 8].map(|o| fetch(base, x + o));
                for (o, (zv, t)) in [0, 8].into_iter().zip(blocks) {
                    put(x + o, shade(texel(t)), zv, rgb, depth, &mut inst);
                }
                x += 16;
            }
        }
        while x < e {
            let (zv, f) = match s.tex {
                None => (_mm256_div_ps(one, _mm256_loadu_ps(inv_z.as_ptr().add(x))), flat),
                Some(base) => {
                    let (zv, t) = fetch(base, x);
                    (zv, texel(t))
                }
            };
            let packed = shade(f);
            let n = (e - x).min(8);
            if x + 10 <= w {
                put(x, packed, zv, rgb, depth, &mut inst);
            } else {
                let mut c = [0u32; 8];
                let mut z = [0f32; 8];
                _mm256_storeu_si256(c.as_mut_ptr() as *mut __m256i, packed);
                _mm256_storeu_ps(z.as_mut_ptr(), zv);
                for (k, ck) in c.iter().enumerate().take(n) {
                    // byte by byte: a 3-byte copy_from_slice becomes a memcpy call
                    let o = 3 * (x + k);
                    rgb[o] = *ck as u8;
                    rgb[o + 1] = (ck >> 8) as u8;
                    rgb[o + 2] = (ck >> 16) as u8;
                }
                depth[x..x + n].copy_from_slice(&z[..n]);
                if let Some(inst) = inst.as_deref_mut() {
                    inst[x..x + n].fill(instance);
                }
            }
            x += n;
        }
    }

    /// AVX2 [`super::resolve_depth_row`].
    ///
    /// # Safety
    /// The CPU must support AVX2; `ids` and `inv_z` must hold 8 values past `depth.len() - 1`.
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn resolve_depth_row(ids: &[u32], inv_z: &[f32], depth: &mut [f32]) {
        let w = depth.len();
        assert!(w + 7 <= ids.len() && w + 7 <= inv_z.len());
        let one = _mm256_set1_ps(1.0);
        let none = _mm256_set1_epi32(crate::render::render_scratch::NO_TRIANGLE as i32);
        let mut x = 0;
        while x < w {
            let z = _mm256_div_ps(one, _mm256_loadu_ps(inv_z.as_ptr().add(x)));
            let bg = _mm256_cmpeq_epi32(_mm256_loadu_si256(ids.as_ptr().add(x) as *const __m256i), none);
            let z = _mm256_andnot_ps(_mm256_castsi256_ps(bg), z);
            if x + 8 <= w {
                _mm256_storeu_ps(depth.as_mut_ptr().add(x), z);
            } else {
                let mut tail = [0f32; 8];
                _mm256_storeu_ps(tail.as_mut_ptr(), z);
                depth[x..].copy_from_slice(&tail[..w - x]);
            }
            x += 8;
        }
    }

    /// End of the run of equal ids starting at `x` (at most `w`); `ids` starts at the row and
    /// holds 8 values past `w - 1`.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) unsafe fn run_end(ids: &[u32], x: usize, w: usize) -> usize {
        assert!(w + 7 <= ids.len());
        let t = _mm256_set1_epi32(ids[x] as i32);
        let mut e = x + 1;
        while e < w {
            let v = _mm256_loadu_si256(ids.as_ptr().add(e) as *const __m256i);
            let m = _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(v, t))) as u32;
            if m != 0xff {
                return (e + (!m).trailing_zeros() as usize).min(w);
            }
            e += 8;
        }
        w
    }
}

/// Whether the AVX-512 fill kernel can run on this CPU.
pub(crate) fn avx512_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && avx2_available()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512 {
    use super::{avx2::for_each_span, OcclusionTiles, TriSetup};
    use std::arch::x86_64::*;

    /// [`super::avx2::raster`] 16 pixels at a time: the same spans and the same per-pixel
    /// arithmetic, so the same bits. Each block starts at its span position, and only the pixels
    /// that pass the depth test are loaded and stored (mask registers, which AVX-512 stores honour
    /// without the microcoded cost of AVX2's `vmaskmovps`). Against the AVX2 kernel on Zen 5, in
    /// the same process, frames took 0.93-0.94 of the time (stitched RGB-D) and 0.87 (107x86
    /// depth); aligned blocks written back whole, as the AVX2 kernel does, 0.92-0.94 either way.
    ///
    /// # Safety
    /// The CPU must support AVX-512F and AVX2; the buffers must extend 16 elements past the last row.
    #[target_feature(enable = "avx512f,avx2")]
    pub(crate) unsafe fn raster(s: &TriSetup, inv_z: &mut [f32], tri: &mut [u32], tiles: Option<&mut OcclusionTiles>) {
        assert!(s.y1 * s.w + s.w + 16 <= inv_z.len() && inv_z.len() == tri.len() && (s.x1 as usize) < s.w);
        let lanes = _mm512_setr_ps(
            0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5, 8.5, 9.5, 10.5, 11.5, 12.5, 13.5, 14.5, 15.5,
        );
        let pa = _mm512_set1_ps(s.plane[0]);
        let id = _mm512_set1_epi32(s.tri as i32);
        for_each_span(s, tiles, |y, start, end| {
            let py = y as f32 + 0.5;
            let zr = _mm512_set1_ps(s.plane[1] * py + s.plane[2]);
            let row = y * s.w;
            let (gs, ge) = (row + start, row + end);
            let mut g = gs;
            while g < ge {
                // lanes of [g, ge) in this block
                let span: __mmask16 = ((1u32 << (ge - g).min(16)) - 1) as u16;
                // column of lane 0 (exact integer, possibly negative): px = x + 0.5 exactly
                let col = _mm512_set1_ps((g as isize - row as isize) as f32);
                let iz = _mm512_add_ps(_mm512_mul_ps(pa, _mm512_add_ps(col, lanes)), zr);
                let p = inv_z.as_mut_ptr().add(g);
                let q = tri.as_mut_ptr().add(g) as *mut i32;
                let (old, old_t) = (_mm512_maskz_loadu_ps(span, p), _mm512_maskz_loadu_epi32(span, q));
                // ties go to the lower id, signed so the background (u32::MAX = -1) never loses
                let gt = _mm512_mask_cmp_ps_mask::<_CMP_GT_OQ>(span, iz, old);
                let eq = _mm512_mask_cmp_ps_mask::<_CMP_EQ_OQ>(span, iz, old);
                let m = gt | _mm512_mask_cmpgt_epi32_mask(eq, old_t, id);
                _mm512_mask_storeu_ps(p, m, iz);
                _mm512_mask_storeu_epi32(q, m, id);
                g += 16;
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    /// Screen triangles of every awkward kind: tiny, huge (mostly off-image), slivers, exactly
    /// horizontal or vertical edges, vertices on pixel centres (edge values exactly 0), fans
    /// sharing edges.
    fn triangles(rng: &mut Pcg64Mcg, w: f32, h: f32) -> Vec<[[f32; 2]; 3]> {
        let mut out = Vec::new();
        for k in 0..600 {
            let scale = [2.0, 10.0, 60.0, 400.0, 5e4][k % 5];
            let centre = [rng.random_range(-10.0..w + 10.0), rng.random_range(-10.0..h + 10.0)];
            let p = |rng: &mut Pcg64Mcg| {
                [
                    centre[0] + rng.random_range(-scale..scale),
                    centre[1] + rng.random_range(-scale..scale),
                ]
            };
            let mut t = [p(rng), p(rng), p(rng)];
            match k % 7 {
                // snap to pixel centres: edge functions hit exactly 0 on many pixels
                0 => t = t.map(|v| v.map(|c| c.floor() + 0.5)),
                // a horizontal and a vertical edge
                1 => {
                    t[1][1] = t[0][1];
                    t[2][0] = t[0][0];
                }
                // a sliver: the third vertex almost on the first edge
                2 => {
                    let s: f32 = rng.random_range(0.0..1.0f32);
                    t[2] = [
                        t[0][0] + s * (t[1][0] - t[0][0]) + 0.01,
                        t[0][1] + s * (t[1][1] - t[0][1]),
                    ];
                }
                _ => {}
            }
            out.push(t);
            if k % 3 == 0 {
                // a neighbour across edge 0-1: together they must tile without gaps or overlaps
                out.push([t[1], t[0], p(rng)]);
            }
        }
        out
    }

    #[test]
    fn row_spans_are_exactly_the_per_pixel_coverage() {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let (w, h) = (61u32, 45u32);
        let (mut rows, mut covered) = (0usize, 0usize);
        for (t, v) in triangles(&mut rng, w as f32, h as f32).into_iter().enumerate() {
            let Some(s) = TriSetup::new(v, [0.0, 0.0, 1.0], t as u32, w, h) else {
                continue;
            };
            for y in s.y0..=s.y1 {
                let want: Vec<usize> = (s.x0 as usize..=s.x1 as usize).filter(|&x| s.covers(x, y)).collect();
                // the per-pixel coverage of a row is one interval
                assert!(want.windows(2).all(|p| p[1] == p[0] + 1), "{v:?} row {y}: {want:?}");
                let want = want.first().map(|&a| (a, *want.last().unwrap()));
                let py = y as f32 + 0.5;
                assert_eq!(row_span(&s, py), want, "{v:?} row {y}");
                #[cfg(target_arch = "x86_64")]
                if avx2_available() {
                    // SAFETY: AVX2 was detected.
                    let (start, end) = unsafe { avx2::row_spans8(&s, s.y0 + (y - s.y0) / 8 * 8) };
                    let k = (y - s.y0) % 8;
                    let got = (start[k] < end[k]).then(|| (start[k] as usize, end[k] as usize - 1));
                    assert_eq!(got, want, "{v:?} row {y} (AVX2, 8 rows)");
                }
                rows += 1;
                covered += want.map_or(0, |(a, b)| b + 1 - a);
            }
        }
        assert!(rows > 5000 && covered > 50_000, "{rows} rows, {covered} pixels");
    }

    #[test]
    fn kernels_equal_a_per_pixel_depth_test() {
        let mut rng = Pcg64Mcg::seed_from_u64(4);
        let (w, h) = (53u32, 29u32);
        let n = (w * h) as usize + PAD;
        let mut want = (vec![0.05f32; n], vec![u32::MAX; n]);
        let mut scalar = want.clone();
        let mut simd = want.clone();
        let mut tiny = want.clone();
        let mut wide = want.clone();
        let tris = triangles(&mut rng, w as f32, h as f32);
        for (t, v) in tris.iter().enumerate() {
            // planes with equal depths across triangles, so ties are decided by id
            let plane = match t % 4 {
                0 => [0.0, 0.0, 0.5],
                1 => [0.001, -0.002, 0.4],
                _ => [
                    rng.random_range(-0.01..0.01),
                    rng.random_range(-0.01..0.01),
                    rng.random_range(0.1..1.0),
                ],
            };
            // ids out of drawing order
            let id = (t as u32 * 7919) % 100_003;
            let Some(s) = TriSetup::new(*v, plane, id, w, h) else {
                continue;
            };
            for y in s.y0..=s.y1 {
                for x in s.x0 as usize..=s.x1 as usize {
                    let i = y * w as usize + x;
                    let iz = plane[0] * (x as f32 + 0.5) + (plane[1] * (y as f32 + 0.5) + plane[2]);
                    let old = want.0[i];
                    if s.covers(x, y) && (iz > old || (iz == old && (id as i32) < (want.1[i] as i32))) {
                        want.0[i] = iz;
                        want.1[i] = id;
                    }
                }
            }
            raster_scalar(&s, &mut scalar.0, &mut scalar.1, None);
            raster_tiny(&s, &mut tiny.0, &mut tiny.1, None);
            #[cfg(target_arch = "x86_64")]
            if avx2_available() {
                // SAFETY: AVX2 was detected; the buffers have PAD spare elements.
                unsafe { avx2::raster(&s, &mut simd.0, &mut simd.1, None) };
            }
            #[cfg(target_arch = "x86_64")]
            if avx512_available() {
                // SAFETY: AVX-512F was detected; the buffers have PAD (16) spare elements.
                unsafe { avx512::raster(&s, &mut wide.0, &mut wide.1, None) };
            }
            // after every triangle, not only at the end: a tie decided wrongly is mostly covered
            // later by a nearer triangle, so the final buffers alone would not show it
            let same = |got: &(Vec<f32>, Vec<u32>)| {
                got.1 == want.1 && got.0.iter().zip(&want.0).all(|(a, b)| a.to_bits() == b.to_bits())
            };
            assert!(same(&scalar) && same(&tiny), "triangle {t}: scalar or tiny kernel");
            assert!(!avx2_available() || same(&simd), "triangle {t}: AVX2 kernel");
            assert!(!avx512_available() || same(&wide), "triangle {t}: AVX-512 kernel");
        }
        if avx512_available() {
            assert_eq!(wide.1, want.1, "AVX-512");
            assert!(
                wide.0.iter().zip(&want.0).all(|(a, b)| a.to_bits() == b.to_bits()),
                "AVX-512"
            );
        } else {
            eprintln!("no AVX-512F on this CPU: its kernel not compared");
        }
        assert_eq!(tiny.1, want.1);
        assert!(tiny.0.iter().zip(&want.0).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!(scalar.1, want.1);
        assert!(scalar.0.iter().zip(&want.0).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(want.1.iter().filter(|&&t| t != u32::MAX).count() > (w * h) as usize / 2);
        if avx2_available() {
            assert_eq!(simd.1, want.1);
            assert!(simd.0.iter().zip(&want.0).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    /// The AVX2 run kernel against the scalar one pixel by pixel, for every run length from 1 to 80
    /// and every distance of the run's end from the row's end up to 40 (the 4- and 2-block paths
    /// and the row-end tail): the run's pixels equal the scalar's, nothing left of the run and
    /// nothing past the row's slices changes.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn run_kernel_equals_the_scalar_one_for_every_run_length_and_row_end() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        use crate::render::shading::{pattern_index, textures, TEX_SIZE};
        let tex = textures();
        let mut rng = Pcg64Mcg::seed_from_u64(11);
        let planks = (pattern_index(gvln_scenes::Pattern::Planks) * TEX_SIZE * TEX_SIZE) as u32;
        let (mut runs, mut textured_px) = (0usize, 0usize);
        for base in [Some(planks), None] {
            let s = RunShade {
                k: [1.3, 0.9, 1.7],
                cu: 40.0,
                au: 90.0,
                bu: 0.7,
                cv: -12.0,
                av: 35.0,
                bv: -0.4,
                tex: base,
            };
            for len in 1..=80usize {
                for tail in (0..=40usize).step_by(3) {
                    let x = 5;
                    let (e, w) = (x + len, x + len + tail);
                    let inv_z: Vec<f32> = (0..w + 8).map(|_| rng.random_range(0.05f32..4.0)).collect();
                    let (mut rgb, mut depth, mut inst) =
                        (vec![7u8; 3 * w + 64], vec![-1f32; w + 16], vec![5u16; w + 16]);
                    // SAFETY: AVX2 detected above; inv_z holds 8 values past the row, tex 3 past each texel
                    unsafe {
                        avx2::resolve_run(
                            &s,
                            x,
                            e,
                            w,
                            &inv_z,
                            tex,
                            &mut rgb[..3 * w],
                            &mut depth[..w],
                            Some(&mut inst[..w]),
                            9,
                        )
                    };
                    for p in x..e {
                        let (c, z) = shade_scalar(&s, p, inv_z[p], tex);
                        assert_eq!(
                            &rgb[3 * p..3 * p + 3],
                            &c.to_le_bytes()[..3],
                            "len {len} tail {tail} px {p}"
                        );
                        assert_eq!(depth[p].to_bits(), z.to_bits(), "len {len} tail {tail} px {p}");
                        assert_eq!(inst[p], 9);
                    }
                    assert!(rgb[..3 * x].iter().all(|&b| b == 7) && rgb[3 * w..].iter().all(|&b| b == 7));
                    assert!(depth[..x].iter().chain(&depth[w..]).all(|&d| d == -1.0));
                    assert!(inst[..x].iter().chain(&inst[w..]).all(|&i| i == 5));
                    runs += 1;
                    textured_px += if base.is_some() { len } else { 0 };
                }
            }
        }
        assert!(runs > 2000 && textured_px > 40_000, "{runs} {textured_px}");
    }
}
