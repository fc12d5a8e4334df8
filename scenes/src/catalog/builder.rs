//! [`LocalFrame`]: emits world-frame parts from an object's local frame.
//!
//! Local frame of a catalogue object: origin at the centre of its footprint at its base height,
//! +x towards its front (the direction it faces), +y to its left, +z up. A builder for an object of
//! depth `d` (along x), width `w` (along y) and height `h` keeps every part inside
//! `[-d/2, d/2] x [-w/2, w/2] x [0, h]`, so the footprint the generator reserved is exact.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::scene::{Material, Part, Pattern, Shape};

/// Shorthand for a material.
pub(crate) const fn mat(r: u8, g: u8, b: u8, pattern: Pattern) -> Material {
    Material::new([r, g, b], pattern)
}

/// Collects the parts of one object, posed in the world frame.
pub struct LocalFrame {
    origin_m: [f32; 3],
    yaw_rad: f32,
    cos: f32,
    sin: f32,
    /// The parts emitted so far, world frame.
    pub parts: Vec<Part>,
    rng: Pcg64Mcg,
}

impl LocalFrame {
    /// A frame at `origin_m` (world, metres) turned by `yaw_rad` about +Z; `variant` seeds palette
    /// choices so the same variant gives the same look.
    pub fn new(origin_m: [f32; 3], yaw_rad: f32, variant: u64) -> Self {
        let (sin, cos) = yaw_rad.sin_cos();
        LocalFrame {
            origin_m,
            yaw_rad,
            cos,
            sin,
            parts: Vec::with_capacity(16),
            rng: Pcg64Mcg::seed_from_u64(variant),
        }
    }

    fn to_world(&self, p: [f32; 3]) -> [f32; 3] {
        [
            self.origin_m[0] + self.cos * p[0] - self.sin * p[1],
            self.origin_m[1] + self.sin * p[0] + self.cos * p[1],
            self.origin_m[2] + p[2],
        ]
    }

    /// A box between two local corners (metres).
    pub fn cuboid(&mut self, min: [f32; 3], max: [f32; 3], material: Material) {
        let c = [
            0.5 * (min[0] + max[0]),
            0.5 * (min[1] + max[1]),
            0.5 * (min[2] + max[2]),
        ];
        let h = [
            0.5 * (max[0] - min[0]),
            0.5 * (max[1] - min[1]),
            0.5 * (max[2] - min[2]),
        ];
        debug_assert!(h.iter().all(|v| *v > 0.0), "degenerate box {min:?} {max:?}");
        let center_m = self.to_world(c);
        self.parts.push(Part {
            shape: Shape::Box { half_extents_m: h },
            center_m,
            yaw_rad: self.yaw_rad,
            material,
        });
    }

    /// An upright cylinder of radius `r` centred at local `(x, y)` from height `z0` to `z1` (metres).
    pub fn cylinder(&mut self, x: f32, y: f32, z0: f32, z1: f32, r: f32, material: Material) {
        debug_assert!(z1 > z0 && r > 0.0);
        let center_m = self.to_world([x, y, 0.5 * (z0 + z1)]);
        self.parts.push(Part {
            shape: Shape::Cylinder {
                radius_m: r,
                half_height_m: 0.5 * (z1 - z0),
            },
            center_m,
            yaw_rad: self.yaw_rad,
            material,
        });
    }

    /// Four legs of a `d` x `w` top, inset by `inset`, square section `s`, from 0 to `z1`.
    pub fn legs(&mut self, d: f32, w: f32, inset: f32, s: f32, z1: f32, material: Material) {
        for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let x = sx * (0.5 * d - inset - 0.5 * s);
            let y = sy * (0.5 * w - inset - 0.5 * s);
            self.cuboid(
                [x - 0.5 * s, y - 0.5 * s, 0.0],
                [x + 0.5 * s, y + 0.5 * s, z1],
                material,
            );
        }
    }

    /// One material from a palette (deterministic per variant).
    pub fn pick(&mut self, palette: &[Material]) -> Material {
        palette[self.rng.random_range(0..palette.len())]
    }

    /// A uniform number in `[lo, hi)` (deterministic per variant).
    pub fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        self.rng.random_range(lo..hi)
    }
}
