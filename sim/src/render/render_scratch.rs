//! [`RenderScratch`]: per-thread working buffers of the rasterizer.

use std::marker::PhantomData;
use std::ops::{Deref, DerefMut};

use crate::render::occlusion_tiles::OcclusionTiles;
use crate::render::plan_occluders::PlanShadow;

/// Sentinel triangle id: no surface at this pixel.
pub(crate) const NO_TRIANGLE: u32 = u32::MAX;

/// One cache line.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
struct Line([u32; 16]);

/// 4-byte plain values for which every bit pattern is valid.
pub(crate) trait Word: Copy {}
impl Word for f32 {}
impl Word for u32 {}

/// A growable buffer of 4-byte values whose first element starts a cache line, so the kernels'
/// 8-wide chunks at multiples of 8 elements never straddle two lines.
#[derive(Clone, Debug)]
pub(crate) struct AlignedBuf<T: Word> {
    lines: Vec<Line>,
    len: usize,
    _t: PhantomData<T>,
}

impl<T: Word> Default for AlignedBuf<T> {
    fn default() -> Self {
        AlignedBuf {
            lines: Vec::new(),
            len: 0,
            _t: PhantomData,
        }
    }
}

impl<T: Word> AlignedBuf<T> {
    /// Make the length `n` (reallocating only when the capacity must grow); contents unspecified.
    fn set_len(&mut self, n: usize) {
        self.lines.resize(n.div_ceil(16), Line([0; 16]));
        self.len = n;
    }
}

impl<T: Word> Deref for AlignedBuf<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        // SAFETY: the lines hold at least `len` initialised 4-byte words, any bit pattern of
        // which is a valid `T` (f32 or u32), and Line's alignment exceeds T's.
        unsafe { std::slice::from_raw_parts(self.lines.as_ptr() as *const T, self.len) }
    }
}

impl<T: Word> DerefMut for AlignedBuf<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        // SAFETY: as in `deref`, and the borrow is unique.
        unsafe { std::slice::from_raw_parts_mut(self.lines.as_mut_ptr() as *mut T, self.len) }
    }
}

/// Reusable per-thread buffers (the visibility buffer: 1/z and triangle id per pixel; the coarse
/// occlusion tiles; the draw order). Keep one per thread and pass it to every
/// [`crate::render::Renderer::render`] call; after the first frame of a given camera size nothing
/// is allocated.
#[derive(Clone, Debug, Default)]
pub struct RenderScratch {
    /// 1/z (1/metres) of the nearest surface so far, per camera pixel.
    pub(crate) inv_z: AlignedBuf<f32>,
    /// Renderer triangle index of that surface, or [`NO_TRIANGLE`].
    pub(crate) tri: AlignedBuf<u32>,
    /// Farthest stored depth per tile.
    pub(crate) tiles: OcclusionTiles,
    /// Draw order: (nearest camera z of the group's box, group index).
    pub(crate) order: Vec<(f32, u32)>,
    /// The walls' plan-view shadows round the last eye (shared by the cameras of a rig).
    pub(crate) plan: PlanShadow,
}

impl RenderScratch {
    /// Size the buffers for a `w` x `h` camera (allocating only when they grow) and clear them:
    /// 1/z to `inv_far` (so anything beyond the far plane fails the depth test), ids to none.
    pub(crate) fn reset(&mut self, w: usize, h: usize, inv_far: f32) {
        // PAD spare elements let 8-wide kernels load past the last pixel
        let n = w * h + crate::render::raster::PAD;
        if self.inv_z.len() != n {
            self.inv_z.set_len(n);
            self.tri.set_len(n);
        }
        self.inv_z.fill(inv_far);
        self.tri.fill(NO_TRIANGLE);
        self.tiles.reset(w, h, inv_far);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_start_a_cache_line_and_keep_their_length() {
        let mut s = RenderScratch::default();
        for (w, h) in [(3, 5), (61, 37), (320, 240), (4, 4)] {
            s.reset(w, h, 0.05);
            let n = w * h + crate::render::raster::PAD;
            assert_eq!((s.inv_z.len(), s.tri.len()), (n, n));
            assert_eq!(s.inv_z.as_ptr() as usize % 64, 0);
            assert_eq!(s.tri.as_ptr() as usize % 64, 0);
            assert!(s.inv_z.iter().all(|&v| v == 0.05) && s.tri.iter().all(|&t| t == NO_TRIANGLE));
        }
    }
}
