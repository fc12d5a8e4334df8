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

/// Entries of the linear -> sRGB table (index = round(linear * (N - 1))).
pub(crate) const LIN_LUT_SIZE: usize = 4096;

/// The linear -> sRGB u8 table.
pub(crate) fn linear_to_srgb_lut() -> Vec<u8> {
    (0..LIN_LUT_SIZE)
        .map(|i| {
            let l = i as f32 / (LIN_LUT_SIZE - 1) as f32;
            let s = if l <= 0.003_130_8 {
                12.92 * l
            } else {
                1.055 * l.powf(1.0 / 2.4) - 0.055
            };
            (s * 255.0).round().clamp(0.0, 255.0) as u8
        })
        .collect()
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
#[inline(always)]
fn hash2(i: i32, j: i32, salt: u32) -> f32 {
    let h = hash_u32((i as u32).wrapping_mul(0x9e37_79b1) ^ hash_u32((j as u32) ^ salt));
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Bilinear value noise in [0, 1) with smoothstep blending, unit lattice.
#[inline(always)]
fn value_noise(x: f32, y: f32, salt: u32) -> f32 {
    let (fx, fy) = (x.floor(), y.floor());
    let (i, j) = (fx as i32, fy as i32);
    let (tx, ty) = (x - fx, y - fy);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let a = hash2(i, j, salt);
    let b = hash2(i + 1, j, salt);
    let c = hash2(i, j + 1, salt);
    let d = hash2(i + 1, j + 1, salt);
    let top = a + (b - a) * sx;
    let bot = c + (d - c) * sx;
    top + (bot - top) * sy
}

/// Triangle wave in [-1, 1] with period 1.
#[inline(always)]
fn tri_wave(x: f32) -> f32 {
    (x - x.floor() - 0.5).abs() * 4.0 - 1.0
}

const PLANK_WIDTH_M: f32 = 0.16;
const PLANK_LENGTH_M: f32 = 1.40;
const PLANK_SEAM_M: f32 = 0.005;
const TILE_M: f32 = 0.30;
const GROUT_M: f32 = 0.006;
const WEAVE_M: f32 = 0.012;

/// Multiplicative pattern factor (linear light) at surface coordinates `(u, v)` metres: `u` runs
/// along the surface (world x on floors, the horizontal tangent on walls), `v` across it (world y
/// on floors, height on walls).
#[inline(always)]
pub(crate) fn pattern_factor(pattern: Pattern, u: f32, v: f32) -> f32 {
    match pattern {
        Pattern::Plain => 1.0,
        Pattern::Planks => {
            let rv = v * (1.0 / PLANK_WIDTH_M);
            let row = rv.floor();
            let across = (rv - row) * PLANK_WIDTH_M;
            let offset = hash2(row as i32, 17, 0x51a3) * PLANK_LENGTH_M;
            let ru = (u + offset) * (1.0 / PLANK_LENGTH_M);
            let col = ru.floor();
            let along = (ru - col) * PLANK_LENGTH_M;
            if across < PLANK_SEAM_M || along < PLANK_SEAM_M {
                return 0.45;
            }
            let tone = 0.80 + 0.35 * hash2(col as i32, row as i32, 0x0b1c);
            let grain = 1.0 + 0.08 * tri_wave(across * 55.0 + 2.5 * value_noise(u * 1.7, row, 0x77));
            tone * grain
        }
        Pattern::Tiles => {
            let (ru, rv) = (u * (1.0 / TILE_M), v * (1.0 / TILE_M));
            let (iu, iv) = (ru.floor(), rv.floor());
            let (au, av) = ((ru - iu) * TILE_M, (rv - iv) * TILE_M);
            if au < GROUT_M || av < GROUT_M {
                return 0.62;
            }
            0.93 + 0.12 * hash2(iu as i32, iv as i32, 0x7113)
        }
        Pattern::Paint => {
            0.97 + 0.05 * value_noise(u * 5.0, v * 5.0, 0xa1) + 0.03 * value_noise(u * 21.0, v * 21.0, 0xa2)
        }
        Pattern::Fabric => {
            let w = tri_wave(u * (1.0 / WEAVE_M)) * tri_wave(v * (1.0 / WEAVE_M));
            0.90 + 0.07 * w + 0.12 * value_noise(u * 4.0, v * 4.0, 0xfa)
        }
        Pattern::Noise => {
            0.78 + 0.26 * value_noise(u * 3.0, v * 3.0, 0x11) + 0.18 * value_noise(u * 11.0, v * 11.0, 0x12)
        }
        Pattern::Glass => 1.30 + 0.12 * tri_wave(0.8 * u + 1.4 * v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip_through_the_lut_is_exact() {
        let lut = linear_to_srgb_lut();
        for c in 0..=255u8 {
            let l = srgb_to_linear(c);
            let back = lut[(l * (LIN_LUT_SIZE - 1) as f32).round() as usize];
            assert!((back as i32 - c as i32).abs() <= 1, "{c} -> {l} -> {back}");
        }
        // mid grey: sRGB 188 is linear ~0.5 (the textbook value 0.5029)
        assert!((srgb_to_linear(188) - 0.5029).abs() < 1e-3);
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
        assert_eq!(pattern_factor(Pattern::Tiles, 0.9 + 0.002, 0.15), 0.62);
        assert!(pattern_factor(Pattern::Tiles, 0.9 + 0.15, 0.15) > 0.9);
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
