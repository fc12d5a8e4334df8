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

/// One projected triangle, ready for the row loop: edge functions `A x + B y + C >= thr` (thr =
/// 0 for the edge's owner, the smallest positive float otherwise, i.e. `> 0`), 1/z = plane · (x,
/// y, 1), and per-edge conservative row-span bounds `x(y) = bx + y bs` (plus offsets; infinite
/// offsets disable an edge's bound).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TriSetup {
    pub a: [f32; 3],
    pub b: [f32; 3],
    pub c: [f32; 3],
    pub thr: [f32; 3],
    pub plane: [f32; 3],
    pub bx: [f32; 3],
    pub bs: [f32; 3],
    pub lo_off: [f32; 3],
    pub hi_off: [f32; 3],
    /// Clamped bounding box: columns `x0..=x1` (as floats), rows `y0..=y1`.
    pub x0: f32,
    pub x1: f32,
    pub y0: usize,
    pub y1: usize,
    pub tri: u32,
    /// Row stride of the visibility buffer.
    pub w: usize,
    /// Whether the per-edge row bounds are worth computing (not for narrow triangles).
    pub bounded: bool,
}

/// Candidate columns `xs..=xe` of the row at pixel-centre height `py`; the exact test decides.
#[inline(always)]
pub(crate) fn row_bounds(s: &TriSetup, py: f32) -> Option<(usize, usize)> {
    let (mut lo, mut hi) = (s.x0, s.x1);
    if !s.bounded {
        return Some((lo as usize, hi as usize));
    }
    for k in 0..3 {
        let xb = s.bx[k] + py * s.bs[k];
        lo = lo.max((xb + s.lo_off[k]).ceil());
        hi = hi.min((xb + s.hi_off[k]).floor());
    }
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// Rasterize one triangle into the visibility buffer (scalar), marking written tiles.
#[inline(always)]
pub(crate) fn raster_scalar(s: &TriSetup, inv_z: &mut [f32], tri: &mut [u32], tiles: Option<&mut OcclusionTiles>) {
    if let Some(t) = tiles {
        t.mark_box((s.x0 as usize, s.x1 as usize), (s.y0, s.y1));
    }
    for y in s.y0..=s.y1 {
        let py = y as f32 + 0.5;
        let Some((xs, xe)) = row_bounds(s, py) else { continue };
        let rb = [0, 1, 2].map(|k| s.b[k] * py + s.c[k]);
        let zrow = s.plane[1] * py + s.plane[2];
        let row = y * s.w;
        for x in xs..=xe {
            let px = x as f32 + 0.5;
            let e0 = s.a[0] * px + rb[0];
            let e1 = s.a[1] * px + rb[1];
            let e2 = s.a[2] * px + rb[2];
            let iz = s.plane[0] * px + zrow;
            let i = row + x;
            // depth ties go to the lower triangle id (never over the background's id), so the
            // result does not depend on the drawing order
            let old = inv_z[i];
            let wins = iz > old || (iz == old && (s.tri as i32) < (tri[i] as i32));
            if e0 >= s.thr[0] && e1 >= s.thr[1] && e2 >= s.thr[2] && wins {
                inv_z[i] = iz;
                tri[i] = s.tri;
            }
        }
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
    use super::{row_bounds, OcclusionTiles, RunShade, TriSetup};
    use std::arch::x86_64::*;

    /// Per-triangle constants of the AVX2 span fill.
    struct Consts {
        lanes: __m256,
        lane_i: __m256i,
        a: [__m256; 3],
        t: [__m256; 3],
        pa: __m256,
        id: __m256i,
    }

    /// Per-row constants: edge functions and 1/z at x = 0.
    struct Row {
        r: [__m256; 3],
        zr: __m256,
    }

    /// Depth-test and write the 8 pixels `x..x + 8` of a row, lanes `< hi` only.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn chunk(k: &Consts, r: &Row, p: *mut f32, q: *mut __m256i, x: usize, hi: i32) {
        // px = x + 0.5 + lane: exact, the same value as the scalar x as f32 + 0.5
        let px = _mm256_add_ps(_mm256_set1_ps(x as f32), k.lanes);
        let e0 = _mm256_add_ps(_mm256_mul_ps(k.a[0], px), r.r[0]);
        let e1 = _mm256_add_ps(_mm256_mul_ps(k.a[1], px), r.r[1]);
        let e2 = _mm256_add_ps(_mm256_mul_ps(k.a[2], px), r.r[2]);
        let iz = _mm256_add_ps(_mm256_mul_ps(k.pa, px), r.zr);
        let old = _mm256_loadu_ps(p);
        let mut m = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GE_OQ>(e0, k.t[0]),
            _mm256_cmp_ps::<_CMP_GE_OQ>(e1, k.t[1]),
        );
        m = _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_GE_OQ>(e2, k.t[2]));
        let in_span = _mm256_cmpgt_epi32(_mm256_set1_epi32(hi), k.lane_i);
        m = _mm256_and_ps(m, _mm256_castsi256_ps(in_span));
        let tie = _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_EQ_OQ>(iz, old));
        let mut m = _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_GT_OQ>(iz, old));
        let old_t = if _mm256_movemask_ps(tie) != 0 {
            // ties go to the lower id, signed so the background (u32::MAX = -1) never loses
            let old_t = _mm256_loadu_si256(q);
            let lower = _mm256_castsi256_ps(_mm256_cmpgt_epi32(old_t, k.id));
            m = _mm256_or_ps(m, _mm256_and_ps(tie, lower));
            Some(old_t)
        } else {
            None
        };
        if _mm256_movemask_ps(m) == 0 {
            return;
        }
        _mm256_storeu_ps(p, _mm256_blendv_ps(old, iz, m));
        let old_t = old_t.unwrap_or_else(|| _mm256_loadu_si256(q));
        _mm256_storeu_si256(q, _mm256_blendv_epi8(old_t, k.id, _mm256_castps_si256(m)));
    }

    /// AVX2 [`super::raster_scalar`]. The buffers must extend 8 elements past the last row.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn raster(s: &TriSetup, inv_z: &mut [f32], tri: &mut [u32], tiles: Option<&mut OcclusionTiles>) {
        assert!(s.y1 * s.w + s.w + 8 <= inv_z.len() && inv_z.len() == tri.len() && (s.x1 as usize) < s.w);
        let k = Consts {
            lanes: _mm256_setr_ps(0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5),
            lane_i: _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
            a: s.a.map(|v| _mm256_set1_ps(v)),
            t: s.thr.map(|v| _mm256_set1_ps(v)),
            pa: _mm256_set1_ps(s.plane[0]),
            id: _mm256_set1_epi32(s.tri as i32),
        };
        let row_consts = |py: f32| Row {
            r: [0, 1, 2].map(|e| _mm256_set1_ps(s.b[e] * py + s.c[e])),
            zr: _mm256_set1_ps(s.plane[1] * py + s.plane[2]),
        };
        if let Some(t) = tiles {
            t.mark_box((s.x0 as usize, s.x1 as usize), (s.y0, s.y1));
        }
        for y in s.y0..=s.y1 {
            let py = y as f32 + 0.5;
            let Some((xs, xe)) = row_bounds(s, py) else { continue };
            let r = row_consts(py);
            let row = y * s.w;
            let mut x = xs;
            while x <= xe {
                let p = inv_z.as_mut_ptr().add(row + x);
                let q = tri.as_mut_ptr().add(row + x) as *mut __m256i;
                chunk(&k, &r, p, q, x, (xe + 1 - x) as i32);
                x += 8;
            }
        }
    }

    /// Resolve pixels `x..e` of one row showing one triangle (AVX2 [`super::shade_scalar`]):
    /// writes colour, depth and instance id; `rgb`, `depth` and `inst` start at the row, which has
    /// `w` pixels.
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
        inst: &mut [u16],
        instance: u16,
    ) {
        assert!(e <= w && e + 7 <= inv_z.len() && rgb.len() >= 3 * w && depth.len() >= w && inst.len() >= w);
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
        while x < e {
            let iz = _mm256_loadu_ps(inv_z.as_ptr().add(x));
            let zv = _mm256_div_ps(one, iz);
            let f = match s.tex {
                None => flat,
                Some(base) => {
                    let xf = _mm256_add_ps(_mm256_set1_ps(x as f32), lanes);
                    let u = _mm256_add_ps(cu, _mm256_mul_ps(zv, _mm256_add_ps(au, _mm256_mul_ps(xf, bu))));
                    let v = _mm256_add_ps(cv, _mm256_mul_ps(zv, _mm256_add_ps(av, _mm256_mul_ps(xf, bv))));
                    let iu = _mm256_and_si256(_mm256_cvttps_epi32(u), mask);
                    let iv = _mm256_and_si256(_mm256_cvttps_epi32(v), mask);
                    let idx = _mm256_add_epi32(
                        _mm256_set1_epi32(base as i32),
                        _mm256_or_si256(_mm256_slli_epi32::<8>(iv), iu),
                    );
                    let t = _mm256_i32gather_epi32::<1>(tex.as_ptr() as *const i32, idx);
                    _mm256_cvtepi32_ps(_mm256_and_si256(t, mask))
                }
            };
            let ch = |k: __m256| _mm256_cvttps_epi32(_mm256_min_ps(_mm256_add_ps(_mm256_mul_ps(k, f), half), max));
            let packed = _mm256_or_si256(
                ch(k0),
                _mm256_or_si256(_mm256_slli_epi32::<8>(ch(k1)), _mm256_slli_epi32::<16>(ch(k2))),
            );
            let n = (e - x).min(8);
            if n == 8 && x + 10 <= w {
                // two 16-byte stores; the 4 spare bytes land on pixels x+8, x+9 of this row,
                // which are written later (runs go left to right)
                let bytes = _mm256_shuffle_epi8(packed, pack);
                let p = rgb.as_mut_ptr().add(3 * x);
                _mm_storeu_si128(p as *mut __m128i, _mm256_castsi256_si128(bytes));
                _mm_storeu_si128(p.add(12) as *mut __m128i, _mm256_extracti128_si256::<1>(bytes));
                _mm256_storeu_ps(depth.as_mut_ptr().add(x), zv);
                _mm_storeu_si128(inst.as_mut_ptr().add(x) as *mut __m128i, id8);
            } else {
                let mut c = [0u32; 8];
                let mut z = [0f32; 8];
                _mm256_storeu_si256(c.as_mut_ptr() as *mut __m256i, packed);
                _mm256_storeu_ps(z.as_mut_ptr(), zv);
                for (k, ck) in c.iter().enumerate().take(n) {
                    let o = 3 * (x + k);
                    rgb[o..o + 3].copy_from_slice(&ck.to_le_bytes()[..3]);
                }
                depth[x..x + n].copy_from_slice(&z[..n]);
                inst[x..x + n].fill(instance);
            }
            x += n;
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
