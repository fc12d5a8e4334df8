//! [`RgbdTarget`]: caller-owned RGB, depth and instance buffers a camera renders into.

use crate::error::{Result, SimError};

/// Mutable views of one image's RGB (`[H, W, 3]` u8, sRGB), depth (`[H, W]` f32, metres, z-distance,
/// `0.0` = none) and instance (`[H, W]` u16, `0` = background) buffers, row-major, origin top-left.
///
/// A camera narrower than the image renders into the column band `[x_offset_px, x_offset_px + W)`
/// (the panels of a stitched view share one image this way); other columns are left untouched.
///
/// A target made with [`RgbdTarget::depth_only`] has no RGB (and optionally no instance) buffer:
/// the renderer then skips shading entirely, and the depth and instance ids it writes are bit for
/// bit those of a full render.
#[derive(Debug)]
pub struct RgbdTarget<'a> {
    pub(crate) rgb: Option<&'a mut [u8]>,
    pub(crate) depth_m: &'a mut [f32],
    pub(crate) instance: Option<&'a mut [u16]>,
    pub(crate) image_width_px: u32,
    pub(crate) image_height_px: u32,
    pub(crate) x_offset_px: u32,
}

impl<'a> RgbdTarget<'a> {
    /// Wrap buffers of an `image_width_px x image_height_px` image. Errors
    /// ([`SimError::BufferSize`]) if a buffer's length is not `W*H*3` (rgb) or `W*H` (depth, instance).
    pub fn new(
        rgb: &'a mut [u8],
        depth_m: &'a mut [f32],
        instance: &'a mut [u16],
        image_width_px: u32,
        image_height_px: u32,
    ) -> Result<Self> {
        if image_width_px == 0 || image_height_px == 0 {
            return Err(SimError::config(
                "image size",
                format!("must be at least 1x1, found {image_width_px}x{image_height_px}"),
            ));
        }
        let n = image_width_px as usize * image_height_px as usize;
        let check = |name: &'static str, got: usize, expected: usize| {
            if got == expected {
                Ok(())
            } else {
                Err(SimError::BufferSize { name, got, expected })
            }
        };
        check("rgb", rgb.len(), 3 * n)?;
        let mut t = RgbdTarget::depth_only(depth_m, Some(instance), image_width_px, image_height_px)?;
        t.rgb = Some(rgb);
        Ok(t)
    }

    /// Wrap the depth (`W*H` f32) and, if given, instance (`W*H` u16) buffers of an
    /// `image_width_px x image_height_px` image, without RGB: for users that need no colour (e.g.
    /// PointNav's depth observations). Same errors as [`RgbdTarget::new`].
    pub fn depth_only(
        depth_m: &'a mut [f32],
        instance: Option<&'a mut [u16]>,
        image_width_px: u32,
        image_height_px: u32,
    ) -> Result<Self> {
        if image_width_px == 0 || image_height_px == 0 {
            return Err(SimError::config(
                "image size",
                format!("must be at least 1x1, found {image_width_px}x{image_height_px}"),
            ));
        }
        let n = image_width_px as usize * image_height_px as usize;
        let check = |name: &'static str, got: usize, expected: usize| {
            if got == expected {
                Ok(())
            } else {
                Err(SimError::BufferSize { name, got, expected })
            }
        };
        check("depth_m", depth_m.len(), n)?;
        if let Some(i) = &instance {
            check("instance", i.len(), n)?;
        }
        Ok(RgbdTarget {
            rgb: None,
            depth_m,
            instance,
            image_width_px,
            image_height_px,
            x_offset_px: 0,
        })
    }

    /// Whether the target has an RGB buffer (false: depth only, shading skipped).
    pub fn has_rgb(&self) -> bool {
        self.rgb.is_some()
    }

    /// Whether the target has an instance-id buffer.
    pub fn has_instance(&self) -> bool {
        self.instance.is_some()
    }

    /// Render the next camera into columns `[x_offset_px, x_offset_px + camera width)`. Whether the
    /// camera fits is checked by the renderer.
    pub fn with_x_offset(mut self, x_offset_px: u32) -> Self {
        self.x_offset_px = x_offset_px;
        self
    }

    /// Change the column offset in place (for rendering several panels through one target).
    pub fn set_x_offset(&mut self, x_offset_px: u32) {
        self.x_offset_px = x_offset_px;
    }

    /// Image width, pixels.
    pub fn image_width_px(&self) -> u32 {
        self.image_width_px
    }

    /// Image height, pixels.
    pub fn image_height_px(&self) -> u32 {
        self.image_height_px
    }

    /// First column the next camera renders into.
    pub fn x_offset_px(&self) -> u32 {
        self.x_offset_px
    }

    /// Check that a `width_px x height_px` camera fits at the current offset.
    pub(crate) fn check_fits(&self, width_px: u32, height_px: u32) -> Result<()> {
        if height_px != self.image_height_px {
            return Err(SimError::OutOfRange(format!(
                "camera height {height_px} px differs from the target image height {} px",
                self.image_height_px
            )));
        }
        if self.x_offset_px as u64 + width_px as u64 > self.image_width_px as u64 {
            return Err(SimError::OutOfRange(format!(
                "camera columns [{}, {}) exceed the target image width {} px",
                self.x_offset_px,
                self.x_offset_px as u64 + width_px as u64,
                self.image_width_px
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_checked_and_named() {
        let (mut rgb, mut d, mut id) = (vec![0u8; 4 * 3 * 3], vec![0f32; 12], vec![0u16; 12]);
        let t = RgbdTarget::new(&mut rgb, &mut d, &mut id, 4, 3)
            .unwrap()
            .with_x_offset(2);
        assert!(t.check_fits(2, 3).is_ok());
        assert!(t.check_fits(3, 3).is_err());
        assert!(t.check_fits(2, 2).is_err());
        let mut short = vec![0f32; 11];
        match RgbdTarget::new(&mut rgb, &mut short, &mut id, 4, 3) {
            Err(SimError::BufferSize {
                name: "depth_m",
                got: 11,
                expected: 12,
            }) => {}
            other => panic!("{other:?}"),
        }
        let mut short_id = vec![0u16; 11];
        assert!(matches!(
            RgbdTarget::depth_only(&mut d, Some(&mut short_id), 4, 3),
            Err(SimError::BufferSize { name: "instance", .. })
        ));
        let t = RgbdTarget::depth_only(&mut d, None, 4, 3).unwrap();
        assert!(!t.has_rgb() && !t.has_instance());
        let mut short_rgb = vec![0u8; 12];
        assert!(matches!(
            RgbdTarget::new(&mut short_rgb, &mut d, &mut id, 4, 3),
            Err(SimError::BufferSize { name: "rgb", .. })
        ));
    }
}
