//! [`RenderScratch`]: per-thread working buffers of the rasterizer.

use crate::render::occlusion_tiles::OcclusionTiles;

/// Sentinel triangle id: no surface at this pixel.
pub(crate) const NO_TRIANGLE: u32 = u32::MAX;

/// Reusable per-thread buffers (the visibility buffer: 1/z and triangle id per pixel; the coarse
/// occlusion tiles; the draw order). Keep one per thread and pass it to every
/// [`crate::render::Renderer::render`] call; after the first frame of a given camera size nothing
/// is allocated.
#[derive(Clone, Debug, Default)]
pub struct RenderScratch {
    /// 1/z (1/metres) of the nearest surface so far, per camera pixel.
    pub(crate) inv_z: Vec<f32>,
    /// Renderer triangle index of that surface, or [`NO_TRIANGLE`].
    pub(crate) tri: Vec<u32>,
    /// Farthest stored depth per tile.
    pub(crate) tiles: OcclusionTiles,
    /// Draw order: (nearest camera z of the group's box, group index).
    pub(crate) order: Vec<(f32, u32)>,
}

impl RenderScratch {
    /// Size the buffers for a `w` x `h` camera (allocating only when they grow) and clear them:
    /// 1/z to `inv_far` (so anything beyond the far plane fails the depth test), ids to none.
    pub(crate) fn reset(&mut self, w: usize, h: usize, inv_far: f32) {
        // PAD spare elements let 8-wide kernels load past the last pixel
        let n = w * h + crate::render::raster::PAD;
        if self.inv_z.len() != n {
            self.inv_z.resize(n, 0.0);
            self.tri.resize(n, NO_TRIANGLE);
        }
        self.inv_z.fill(inv_far);
        self.tri.fill(NO_TRIANGLE);
        self.tiles.reset(w, h, inv_far);
    }
}
