//! [`RgbdTarget`]: caller-owned RGB, depth and instance buffers a camera renders into.

use std::marker::PhantomData;
use std::ops::Range;
use std::ptr::NonNull;

use crate::error::{Result, SimError};

/// Mutable views of one image's RGB (`[H, W, 3]` u8, sRGB), depth (`[H, W]` f32, metres, z-distance,
/// `0.0` = none) and instance (`[H, W]` u16, `0` = background) buffers, row-major, origin top-left.
///
/// A camera narrower than the image renders into the column band `[x_offset_px, x_offset_px + W)`
/// (the panels of a stitched view share one image this way); other columns are left untouched.
/// [`RgbdTarget::split_at_column`] splits a target into two that own disjoint column ranges, so
/// the panels of one image can be rendered on different threads.
///
/// A target made with [`RgbdTarget::depth_only`] has no RGB (and optionally no instance) buffer:
/// the renderer then skips shading entirely, and the depth and instance ids it writes are bit for
/// bit those of a full render. [`RgbdTarget::without_instance`] has RGB and depth only.
#[derive(Debug)]
pub struct RgbdTarget<'a> {
    // Raw parts of the caller's buffers (lengths checked at construction): a split target shares
    // the rows with its sibling, so it cannot hold `&mut` slices of them. Every access goes
    // through `row`, which only hands out columns of `columns`.
    rgb: Option<NonNull<u8>>,
    depth_m: NonNull<f32>,
    instance: Option<NonNull<u16>>,
    pub(crate) image_width_px: u32,
    pub(crate) image_height_px: u32,
    pub(crate) x_offset_px: u32,
    /// The columns this target may write; the whole width unless split.
    columns: Range<u32>,
    _buffers: PhantomData<(&'a mut [u8], &'a mut [f32], &'a mut [u16])>,
}

// SAFETY: a target is a unique borrow of its buffers' `columns` (split siblings own disjoint
// column ranges), like a `&mut [T]` of plain data, which is `Send`.
unsafe impl Send for RgbdTarget<'_> {}

/// One row of a target's column band: the RGB (if any), depth and instance (if any) slices.
pub(crate) struct TargetRow<'r> {
    pub(crate) rgb: Option<&'r mut [u8]>,
    pub(crate) depth_m: &'r mut [f32],
    pub(crate) instance: Option<&'r mut [u16]>,
}

fn check_len(name: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(SimError::BufferSize { name, got, expected })
    }
}

fn pixel_count(image_width_px: u32, image_height_px: u32) -> Result<usize> {
    if image_width_px == 0 || image_height_px == 0 {
        return Err(SimError::config(
            "image size",
            format!("must be at least 1x1, found {image_width_px}x{image_height_px}"),
        ));
    }
    Ok(image_width_px as usize * image_height_px as usize)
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
        let mut t = RgbdTarget::without_instance(rgb, depth_m, image_width_px, image_height_px)?;
        check_len("instance", instance.len(), t.pixels())?;
        t.instance = Some(NonNull::from(instance).cast());
        Ok(t)
    }

    /// Wrap the RGB (`W*H*3` u8) and depth (`W*H` f32) buffers of an `image_width_px x
    /// image_height_px` image, without instance ids: the shaded observation alone (e.g. Nav-v0's),
    /// with the same colour and depth bits as [`RgbdTarget::new`]. Same errors.
    pub fn without_instance(
        rgb: &'a mut [u8],
        depth_m: &'a mut [f32],
        image_width_px: u32,
        image_height_px: u32,
    ) -> Result<Self> {
        let n = pixel_count(image_width_px, image_height_px)?;
        check_len("rgb", rgb.len(), 3 * n)?;
        let mut t = RgbdTarget::depth_only(depth_m, None, image_width_px, image_height_px)?;
        t.rgb = Some(NonNull::from(rgb).cast());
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
        let n = pixel_count(image_width_px, image_height_px)?;
        check_len("depth_m", depth_m.len(), n)?;
        if let Some(i) = &instance {
            check_len("instance", i.len(), n)?;
        }
        Ok(RgbdTarget {
            rgb: None,
            depth_m: NonNull::from(depth_m).cast(),
            instance: instance.map(|i| NonNull::from(i).cast()),
            image_width_px,
            image_height_px,
            x_offset_px: 0,
            columns: 0..image_width_px,
            _buffers: PhantomData,
        })
    }

    fn pixels(&self) -> usize {
        self.image_width_px as usize * self.image_height_px as usize
    }

    /// A target over the same buffers and columns that borrows this one (to split it while keeping
    /// it for later).
    pub fn reborrow(&mut self) -> RgbdTarget<'_> {
        RgbdTarget {
            columns: self.columns.clone(),
            _buffers: PhantomData,
            ..*self
        }
    }

    /// Split into the columns `[first, x_px)` and `[x_px, end)` of this target's band, each a
    /// target of the same image that renders only there (offset at its first column): the panels of
    /// a stitched view rendered in parallel. Errors if `x_px` is outside the band.
    pub fn split_at_column(self, x_px: u32) -> Result<(RgbdTarget<'a>, RgbdTarget<'a>)> {
        let Range { start, end } = self.columns.clone();
        if !(start..=end).contains(&x_px) {
            return Err(SimError::OutOfRange(format!(
                "split column {x_px} is outside the target's column range [{start}, {end}]"
            )));
        }
        let part = |columns: Range<u32>| RgbdTarget {
            rgb: self.rgb,
            depth_m: self.depth_m,
            instance: self.instance,
            image_width_px: self.image_width_px,
            image_height_px: self.image_height_px,
            x_offset_px: columns.start,
            columns,
            _buffers: PhantomData,
        };
        Ok((part(start..x_px), part(x_px..end)))
    }

    /// The columns this target may render into: the whole width unless it was split.
    pub fn columns(&self) -> Range<u32> {
        self.columns.clone()
    }

    /// Columns `[x0, x0 + w)` of row `y`. Panics outside the target's columns or rows: the
    /// renderer checks the camera fits ([`RgbdTarget::check_fits`]) before it asks.
    #[inline(always)]
    pub(crate) fn row(&mut self, y: usize, x0: usize, w: usize) -> TargetRow<'_> {
        assert!(
            y < self.image_height_px as usize
                && x0 >= self.columns.start as usize
                && x0 + w <= self.columns.end as usize,
            "row {y}, columns [{x0}, {}) outside the target",
            x0 + w
        );
        let o = y * self.image_width_px as usize + x0;
        // SAFETY: the buffers hold W*H (rgb: 3*W*H) elements (checked at construction) and the
        // range lies in row y inside `columns`, which no sibling target may touch; the slices
        // borrow `self` mutably, so they do not overlap other rows handed out by this target.
        unsafe {
            TargetRow {
                rgb: self
                    .rgb
                    .map(|p| std::slice::from_raw_parts_mut(p.as_ptr().add(3 * o), 3 * w)),
                depth_m: std::slice::from_raw_parts_mut(self.depth_m.as_ptr().add(o), w),
                instance: self
                    .instance
                    .map(|p| std::slice::from_raw_parts_mut(p.as_ptr().add(o), w)),
            }
        }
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
        let end = self.x_offset_px as u64 + width_px as u64;
        if end > self.image_width_px as u64 {
            return Err(SimError::OutOfRange(format!(
                "camera columns [{}, {end}) exceed the target image width {} px",
                self.x_offset_px, self.image_width_px
            )));
        }
        let Range { start, end: last } = self.columns;
        if self.x_offset_px < start || end > last as u64 {
            return Err(SimError::OutOfRange(format!(
                "camera columns [{}, {end}) are outside this split target's columns [{start}, {last})",
                self.x_offset_px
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
