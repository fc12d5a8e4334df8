//! [`Observation`]: the stitched RGB-D-instance image of a rig, allocated once and rewritten every
//! frame.

use crate::sensor::camera_rig::CameraRig;

/// One stitched frame, row-major `[H, W, C]` with origin top-left, panels left | front | right:
/// `rgb` is `[H, W, 3]` sRGB u8, `depth_m` `[H, W]` z-distance in metres (`0.0` = no valid depth),
/// `instance` `[H, W]` scene instance ids (`0` = background; never shown to a policy).
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// `[H, W, 3]` sRGB bytes.
    pub rgb: Vec<u8>,
    /// `[H, W]` depth, metres (z-distance along each panel's optical axis).
    pub depth_m: Vec<f32>,
    /// `[H, W]` instance ids.
    pub instance: Vec<u16>,
    /// Stitched width `W`, pixels.
    pub width_px: u32,
    /// Height `H`, pixels.
    pub height_px: u32,
}

impl Observation {
    /// Zeroed buffers of `width_px x height_px`.
    pub fn new(width_px: u32, height_px: u32) -> Self {
        let n = width_px as usize * height_px as usize;
        Observation {
            rgb: vec![0; 3 * n],
            depth_m: vec![0.0; n],
            instance: vec![0; n],
            width_px,
            height_px,
        }
    }

    /// Buffers sized for `rig`'s stitched view (allocate once, render into it every frame).
    pub fn for_rig(rig: &CameraRig) -> Self {
        Observation::new(rig.layout().width_px(), rig.layout().height_px())
    }

    /// Row-major index of stitched pixel `(x_px, y_px)` in `depth_m` / `instance` (times 3 for
    /// `rgb`). No bounds check beyond the slice's own.
    pub fn index(&self, x_px: u32, y_px: u32) -> usize {
        y_px as usize * self.width_px as usize + x_px as usize
    }
}
