//! Lighting, colour conversion and the procedural surface patterns of the rasterizer.
//!
//! Lighting is done in linear RGB: the sRGB base colour is linearised, multiplied by a flat
//! per-triangle light factor (ambient + a directional "sun" from above + a weak fill from below,
//! so walls of different orientations and ceilings differ in tone) and by a per-pixel pattern factor
//! evaluated in WORLD coordinates (stable as the camera moves), then encoded back to sRGB.

use gvln_scenes::Pattern;

/// Colour written where no surface is hit (sRGB).
pub const BACKGROUND_RGB: [u8; 3] = [0, 0, 0];

/// Ambient light factor.
const AMBIENT: f32 = 0.30;
/// Directional light from above, toward the light (normalised at use).
const SUN_DIR: [f32; 3] = [0.40, 0.25, 0.88];
const SUN: f32 = 0.60;
/// Weak fill from below (light bounced off the floor), so ceilings are not flat ambient.
const FILL_DIR: [f32; 3] = [-0.55, -0.40, -0.73];
const FILL: f32 = 0.22;

/// Flat light factor for a unit world-space normal.
pub(crate) fn light_factor(n: [f32; 3]) -> f32 {
    let norm = |d: [f32; 3]| {
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        [d[0] / l, d[1] / l, d[2] / l]
    };
    let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    AMBIENT + SUN * dot(n, norm(SUN_DIR)).max(0.0) + FILL * dot(n, norm(FILL_DIR)).max(0.0)
}

/// sRGB u8 -> linear [0, 1] (exact IEC 61966-2-1 curve).
pub(crate) fn srgb_to_linear(c: u8) -> f32 {
    let s = c as f32 / 255.0;
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// 32-bit integer hash (lowbias32), deterministic on every platform.
#[inline(always)]
fn hash_u32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// Hash of a lattice point to [0, 1).
fn hash2(i: i32, j: i32, salt: u32) -> f32 {
    let h = hash_u32((i as u32).wrapping_mul(0x9e37_79b1) ^ hash_u32((j as u32) ^ salt));
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Bilinear value noise in [0, 1) with smoothstep blending on a unit lattice that wraps every
/// `period` cells (so textures tile seamlessly).
fn value_noise(x: f32, y: f32, period: i32, salt: u32) -> f32 {
    let (fx, fy) = (x.floor(), y.floor());
    let (i, j) = (fx as i32, fy as i32);
    let (tx, ty) = (x - fx, y - fy);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let h = |a: i32, b: i32| hash2(a.rem_euclid(period), b.rem_euclid(period), salt);
    let top = h(i, j) + (h(i + 1, j) - h(i, j)) * sx;
    let bot = h(i, j + 1) + (h(i + 1, j + 1) - h(i, j + 1)) * sx;
    top + (bot - top) * sy
}

/// Triangle wave in [-1, 1] with period 1.
fn tri_wave(x: f32) -> f32 {
    (x - x.floor() - 0.5).abs() * 4.0 - 1.0
}

/// Texels per side of a pattern texture (a power of two: coordinates wrap with a mask).
pub(crate) const TEX_SIZE: usize = 256;
/// Texels per metre: the texture tiles every `TEX_SIZE / TEX_PER_M` = 2.56 m of surface.
pub(crate) const TEX_PER_M: f32 = 100.0;
/// Texture period, metres. Every pattern feature below divides it, so tiles are seamless.
const PERIOD_M: f32 = TEX_SIZE as f32 / TEX_PER_M;
const PLANK_WIDTH_M: f32 = PERIOD_M / 16.0; // 0.16 m
const PLANK_LENGTH_M: f32 = PERIOD_M / 2.0; // 1.28 m
const PLANK_SEAM_M: f32 = 0.006;
const TILE_M: f32 = PERIOD_M / 8.0; // 0.32 m
const GROUT_M: f32 = 0.008;
const WEAVE_M: f32 = PERIOD_M / 64.0; // 4 cm
/// Lattice cells of value noise per texture period.
fn noise(u: f32, v: f32, cells: i32, salt: u32) -> f32 {
    let s = cells as f32 / PERIOD_M;
    value_noise(u * s, v * s, cells, salt)
}

/// Multiplicative pattern factor (linear light) at surface coordinates `(u, v)` metres, periodic
/// with [`PERIOD_M`] in both: `u` runs along the surface (world x on floors, the horizontal tangent on
/// walls), `v` across it (world y on floors, height on walls).
pub(crate) fn pattern_factor(pattern: Pattern, u: f32, v: f32) -> f32 {
    match pattern {
        Pattern::Plain => 1.0,
        Pattern::Planks => {
            let rv = v / PLANK_WIDTH_M;
            let row = rv.floor();
            let across = (rv - row) * PLANK_WIDTH_M;
            let rows = (PERIOD_M / PLANK_WIDTH_M).round() as i32;
            let row_i = (row as i32).rem_euclid(rows);
            let offset = hash2(row_i, 17, 0x51a3) * PLANK_LENGTH_M;
            let ru = (u + offset) / PLANK_LENGTH_M;
            let col = ru.floor();
            let along = (ru - col) * PLANK_LENGTH_M;
            if across < PLANK_SEAM_M || along < PLANK_SEAM_M {
                return 0.45;
            }
            let col_i = (col as i32).rem_euclid((PERIOD_M / PLANK_LENGTH_M).round() as i32);
            let tone = 0.80 + 0.35 * hash2(col_i, row_i, 0x0b1c);
            let grain = 1.0 + 0.08 * tri_wave(across * 50.0 + 2.5 * noise(u, row_i as f32 * PLANK_WIDTH_M, 4, 0x77));
            tone * grain
        }
        Pattern::Tiles => {
            let (ru, rv) = (u / TILE_M, v / TILE_M);
            let (iu, iv) = (ru.floor(), rv.floor());
            let (au, av) = ((ru - iu) * TILE_M, (rv - iv) * TILE_M);
            if au < GROUT_M || av < GROUT_M {
                return 0.62;
            }
            let n = (PERIOD_M / TILE_M).round() as i32;
            0.93 + 0.12 * hash2((iu as i32).rem_euclid(n), (iv as i32).rem_euclid(n), 0x7113)
        }
        Pattern::Paint => 0.97 + 0.05 * noise(u, v, 16, 0xa1) + 0.03 * noise(u, v, 64, 0xa2),
        Pattern::Fabric => {
            let w = tri_wave(u / WEAVE_M) * tri_wave(v / WEAVE_M);
            0.90 + 0.07 * w + 0.12 * noise(u, v, 8, 0xfa)
        }
        Pattern::Noise => 0.78 + 0.26 * noise(u, v, 8, 0x11) + 0.18 * noise(u, v, 32, 0x12),
        Pattern::Glass => 1.30 + 0.12 * tri_wave((u + 2.0 * v) / PLANK_LENGTH_M),
    }
}

/// Every pattern in a fixed order (the texture index of a pattern).
pub(crate) const PATTERNS: [Pattern; 7] = [
    Pattern::Plain,
    Pattern::Planks,
    Pattern::Tiles,
    Pattern::Paint,
    Pattern::Fabric,
    Pattern::Noise,
    Pattern::Glass,
];

/// Texture value of pattern factor 1.0: texels store `TEX_ONE * factor^(1/2.2)`.
pub(crate) const TEX_ONE: f32 = 128.0;

/// Pattern textures sampled at texel centres, one `TEX_SIZE²` block per pattern of [`PATTERNS`]
/// (row = v, column = u), plus 4 bytes of padding so 32-bit gathers stay in bounds.
///
/// Texels hold the factor in gamma space (`factor^(1/2.2)`), so the resolve pass scales an sRGB
/// colour directly: `(c * f)^(1/2.2) = c^(1/2.2) f^(1/2.2)` under the 2.2 power-law approximation
/// of the sRGB curve. Built once per process and shared.
pub(crate) fn textures() -> &'static [u8] {
    static TEX: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    TEX.get_or_init(|| {
        let n = TEX_SIZE * TEX_SIZE;
        let mut t = vec![0u8; PATTERNS.len() * n + 4];
        for (k, p) in PATTERNS.iter().enumerate() {
            for j in 0..TEX_SIZE {
                for i in 0..TEX_SIZE {
                    let (u, v) = ((i as f32 + 0.5) / TEX_PER_M, (j as f32 + 0.5) / TEX_PER_M);
                    let f = pattern_factor(*p, u, v).max(0.0).powf(1.0 / 2.2);
                    t[k * n + j * TEX_SIZE + i] = (TEX_ONE * f).round().clamp(0.0, 255.0) as u8;
                }
            }
        }
        t
    })
}

/// Index of a pattern's texture in [`textures`].
pub(crate) fn pattern_index(p: Pattern) -> usize {
    PATTERNS
        .iter()
        .position(|q| *q == p)
        .expect("every pattern has a texture")
}

/// Linear [0, 1] -> sRGB [0, 255] (continuous, exact IEC 61966-2-1 curve).
pub(crate) fn linear_to_srgb(l: f32) -> f32 {
    let l = l.clamp(0.0, 1.0);
    255.0
        * if l <= 0.003_130_8 {
            12.92 * l
        } else {
            1.055 * l.powf(1.0 / 2.4) - 0.055
        }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_curves_are_inverse() {
        for c in 0..=255u8 {
            let back = linear_to_srgb(srgb_to_linear(c));
            assert!((back - c as f32).abs() < 0.01, "{c} -> {back}");
        }
        // mid grey: sRGB 188 is linear ~0.5 (the textbook value 0.5029)
        assert!((srgb_to_linear(188) - 0.5029).abs() < 1e-3);
    }

    #[test]
    fn textures_hold_the_gamma_encoded_pattern() {
        let t = textures();
        let n = TEX_SIZE * TEX_SIZE;
        assert_eq!(t.len(), PATTERNS.len() * n + 4);
        assert!(t[..n].iter().all(|&x| x == TEX_ONE as u8), "plain is the identity");
        let k = pattern_index(Pattern::Tiles);
        // texel (0, 5) is in a grout line: 0.62^(1/2.2) * 128
        let want = (TEX_ONE * 0.62f32.powf(1.0 / 2.2)).round() as u8;
        assert_eq!(t[k * n + 5 * TEX_SIZE], want);
    }

    #[test]
    fn patterns_are_bounded_and_vary() {
        for p in [
            Pattern::Plain,
            Pattern::Planks,
            Pattern::Tiles,
            Pattern::Paint,
            Pattern::Fabric,
            Pattern::Noise,
            Pattern::Glass,
        ] {
            let vals: Vec<f32> = (0..2000)
                .map(|k| pattern_factor(p, k as f32 * 0.0137 - 7.0, k as f32 * 0.0071 - 3.0))
                .collect();
            // seamless tiling: the period shifts nothing
            for k in 0..50 {
                let (u, v) = (k as f32 * 0.0517 + 0.003, k as f32 * 0.0291 + 0.001);
                let a = pattern_factor(p, u, v);
                let b = pattern_factor(p, u + PERIOD_M, v - PERIOD_M);
                assert!((a - b).abs() < 0.02, "{p:?} not periodic at ({u}, {v}): {a} vs {b}");
            }
            let (lo, hi) = vals
                .iter()
                .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
            assert!(lo > 0.3 && hi < 1.6, "{p:?}: [{lo}, {hi}]");
            if p != Pattern::Plain {
                assert!(hi - lo > 0.04, "{p:?} is flat: [{lo}, {hi}]");
            }
        }
    }

    #[test]
    fn tiles_have_grout_at_the_period() {
        // a grout line sits at every multiple of the tile size, tile body between
        assert_eq!(pattern_factor(Pattern::Tiles, 0.96 + 0.002, 0.15), 0.62);
        assert!(pattern_factor(Pattern::Tiles, 0.96 + 0.15, 0.15) > 0.9);
    }

    #[test]
    fn light_is_brighter_facing_the_sun() {
        let up = light_factor([0.0, 0.0, 1.0]);
        let down = light_factor([0.0, 0.0, -1.0]);
        let east = light_factor([1.0, 0.0, 0.0]);
        let west = light_factor([-1.0, 0.0, 0.0]);
        assert!(up > east && east > west && down > AMBIENT && west > AMBIENT);
    }
}
