//! [`OcclusionTiles`]: the coarse depth buffer of the occlusion culling — per 16x16-pixel tile, the
//! smallest 1/z stored in the visibility buffer (its farthest surface), recomputed lazily.

/// Side of the square tiles, pixels (16 measured faster than 8 on generated houses; at least 8,
/// the raster kernels' padding).
pub(crate) const TILE_PX: usize = 16;

/// Per-tile farthest depth of the visibility buffer, for conservative occlusion tests.
#[derive(Clone, Debug, Default)]
pub(crate) struct OcclusionTiles {
    /// Per tile: bits of the smallest stored 1/z (stored 1/z are positive, so integer order is
    /// float order); valid where not `dirty`.
    min: Vec<u32>,
    /// Per tile: written since `min` was computed.
    dirty: Vec<bool>,
    /// Tiles per row; camera width and height (pixels).
    tiles_x: usize,
    w: usize,
    h: usize,
    /// Screen triangles skipped as hidden since the reset (for tests).
    pub(crate) skipped: u64,
}

impl OcclusionTiles {
    /// Size for a `w` x `h` camera whose visibility buffer holds `inv_far` everywhere.
    pub(crate) fn reset(&mut self, w: usize, h: usize, inv_far: f32) {
        let (tx, ty) = (w.div_ceil(TILE_PX), h.div_ceil(TILE_PX));
        self.min.resize(tx * ty, 0);
        self.dirty.resize(tx * ty, false);
        self.min.fill(inv_far.to_bits());
        self.dirty.fill(false);
        (self.tiles_x, self.w, self.h) = (tx, w, h);
        self.skipped = 0;
    }

    /// Whether `bound` is smaller than every 1/z stored in tile `(tx, ty)`, i.e. a surface whose
    /// 1/z there never exceeds `bound` is hidden (loses every depth test, ties included).
    #[inline(always)]
    fn hides(&mut self, inv_z: &[f32], tx: usize, ty: usize, bound: f32) -> bool {
        // all stored 1/z are positive; a NaN or non-positive bound is never hidden
        if bound.is_nan() || bound <= 0.0 {
            return false;
        }
        let k = ty * self.tiles_x + tx;
        if self.dirty[k] {
            self.min[k] = self.min_of(inv_z, tx, ty);
            self.dirty[k] = false;
        }
        bound.to_bits() < self.min[k]
    }

    /// Whether `bound` hides every tile meeting pixel columns `x0..=x1`, rows `y0..=y1`.
    pub(crate) fn hides_box(&mut self, inv_z: &[f32], x: (usize, usize), y: (usize, usize), bound: f32) -> bool {
        for ty in y.0 / TILE_PX..=y.1 / TILE_PX {
            for tx in x.0 / TILE_PX..=x.1 / TILE_PX {
                if !self.hides(inv_z, tx, ty, bound) {
                    return false;
                }
            }
        }
        self.skipped += 1;
        true
    }

    /// A lower bound (bits) of the smallest 1/z stored in the tiles meeting pixel columns
    /// `x0..=x1`, rows `y0..=y1`: a surface whose 1/z stays below it there is hidden. Dirty
    /// tiles are not recomputed: writes only raise stored 1/z, so a stale minimum is a lower
    /// bound and the test stays conservative, without re-reading 256 pixels per test (the
    /// per-triangle [`OcclusionTiles::hides_box`] refreshes them). Stops early (returning the
    /// running minimum) once it is `<= floor`.
    pub(crate) fn box_min(&self, x: (usize, usize), y: (usize, usize), floor: u32) -> u32 {
        let mut m = u32::MAX;
        for ty in y.0 / TILE_PX..=y.1 / TILE_PX {
            for tx in x.0 / TILE_PX..=x.1 / TILE_PX {
                m = m.min(self.min[ty * self.tiles_x + tx]);
                if m <= floor {
                    return m;
                }
            }
        }
        m
    }

    /// Count one group or triangle skipped as hidden (for tests).
    pub(crate) fn note_skipped(&mut self) {
        self.skipped += 1;
    }

    /// Note that pixel columns `x.0..=x.1`, rows `y.0..=y.1` may have been written.
    #[inline(always)]
    pub(crate) fn mark_box(&mut self, x: (usize, usize), y: (usize, usize)) {
        for ty in y.0 / TILE_PX..=y.1 / TILE_PX {
            let r = ty * self.tiles_x;
            self.dirty[r + x.0 / TILE_PX..=r + x.1 / TILE_PX].fill(true);
        }
    }

    /// Smallest stored 1/z (bits) of one tile, or of a superset of it: whole tile rows are read even
    /// past the right image edge (the next row's values, or the buffer's padding), which can only
    /// lower the minimum, so the hiding test stays conservative.
    #[inline(always)]
    fn min_of(&self, inv_z: &[f32], tx: usize, ty: usize) -> u32 {
        let (xs, ys) = (tx * TILE_PX, ty * TILE_PX);
        let ye = (ys + TILE_PX).min(self.h);
        let mut m = [f32::INFINITY; TILE_PX];
        for y in ys..ye {
            let row: &[f32; TILE_PX] = inv_z[y * self.w + xs..y * self.w + xs + TILE_PX].try_into().unwrap();
            for (m, &v) in m.iter_mut().zip(row) {
                // stored values are never NaN: this is minps-friendly min
                *m = if v < *m { v } else { *m };
            }
        }
        m.iter()
            .fold(f32::INFINITY, |a, &b| if b < a { b } else { a })
            .to_bits()
    }
}
