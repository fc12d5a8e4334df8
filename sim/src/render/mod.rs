//! The software RGB-D-semantic rasterizer: one pass writes sRGB colour, metric depth (z-distance)
//! and instance ids for a pinhole camera (DESIGN §2 frames).
//!
//! * [`CameraSpec`]: intrinsics (pixel-centre convention documented there) and clip planes.
//! * [`RgbdTarget`]: caller-owned buffers, possibly a column band of a wider (stitched) image.
//! * [`Renderer`]: immutable, `Send + Sync` scene geometry; [`Renderer::render`] draws one camera.
//! * [`RenderScratch`]: per-thread reusable buffers (no allocation per frame after warm-up).

mod camera_spec;
mod occlusion_tiles;
mod plan_occluders;
mod raster;
mod render_scratch;
mod renderer;
mod rgbd_target;
mod shading;

pub use camera_spec::{camera_ray, CameraSpec, MAX_IMAGE_SIDE_PX};
pub use render_scratch::RenderScratch;
pub use renderer::Renderer;
pub use rgbd_target::RgbdTarget;
pub use shading::BACKGROUND_RGB;

#[cfg(test)]
mod tests;
