//! [`MeshTexture`]: a mesh part's decoded base-colour texture (sRGB RGBA8), sampled per pixel by
//! the renderer through the mesh's UVs.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::{Result, SceneError};

/// A decoded base-colour image, row-major from the top row, 4 bytes (sRGB R, G, B, alpha) per
/// texel.
///
/// UVs follow glTF: `(0, 0)` is the top-left corner of the image, `u` runs right and `v` down,
/// one unit per image side. Sampling is **nearest texel with repeat wrap**: texel column
/// `floor(u * width) mod width`, row `floor(v * height) mod height` (texel centres sit at
/// `(i + 0.5) / width`). Alpha is kept but not used: surfaces are opaque.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshTexture {
    /// Texels per row.
    pub width_px: u32,
    /// Rows.
    pub height_px: u32,
    /// `4 * width_px * height_px` bytes, RGBA per texel, sRGB colour. Shared: the parts of a mesh
    /// file that use one image hold one decoded copy of it (a clone is a reference count).
    pub rgba: Arc<[u8]>,
}

impl MeshTexture {
    /// A texture from its size and RGBA bytes; an error unless the sizes agree and are non-zero.
    pub fn new(width_px: u32, height_px: u32, rgba: impl Into<Arc<[u8]>>) -> Result<MeshTexture> {
        let t = MeshTexture {
            width_px,
            height_px,
            rgba: rgba.into(),
        };
        t.validate("texture")?;
        Ok(t)
    }

    /// Index of the texel that `(u, v)` samples (nearest, repeat), or `None` for a non-finite
    /// coordinate. Texels are `4 * index..4 * index + 4` of [`MeshTexture::rgba`].
    #[inline(always)]
    pub fn texel_index(&self, u: f32, v: f32) -> Option<usize> {
        if !(u.is_finite() && v.is_finite()) {
            return None;
        }
        let wrap = |t: f32, n: u32| -> usize {
            // floor, then the true (Euclidean) remainder: repeat in both directions
            let i = (t * n as f32).floor() as i64;
            i.rem_euclid(n as i64) as usize
        };
        Some(wrap(v, self.height_px) * self.width_px as usize + wrap(u, self.width_px))
    }

    /// sRGB colour of the texel that `(u, v)` samples; white for a non-finite coordinate.
    #[inline(always)]
    pub fn sample_rgb(&self, u: f32, v: f32) -> [u8; 3] {
        match self.texel_index(u, v) {
            Some(i) => [self.rgba[4 * i], self.rgba[4 * i + 1], self.rgba[4 * i + 2]],
            None => [255; 3],
        }
    }

    /// Check the size invariant; `field` prefixes the named offending field.
    pub fn validate(&self, field: &str) -> Result<()> {
        if self.width_px == 0 || self.height_px == 0 {
            return Err(SceneError::invalid(
                format!("{field}.width_px"),
                format!("must be non-zero, found {}x{}", self.width_px, self.height_px),
            ));
        }
        let want = 4 * self.width_px as u64 * self.height_px as u64;
        if self.rgba.len() as u64 != want {
            return Err(SceneError::invalid(
                format!("{field}.rgba"),
                format!(
                    "has {} bytes, a {}x{} RGBA image needs {want}",
                    self.rgba.len(),
                    self.width_px,
                    self.height_px
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_texel_repeats_in_both_directions() {
        // 4x2 texels, texel k has red = k
        let rgba: Vec<u8> = (0..8u8).flat_map(|k| [k, 0, 0, 255]).collect();
        let t = MeshTexture::new(4, 2, rgba).unwrap();
        assert_eq!(t.texel_index(0.0, 0.0), Some(0));
        assert_eq!(t.texel_index(0.26, 0.0), Some(1));
        assert_eq!(t.texel_index(0.99, 0.51), Some(7));
        // repeat: one period right / up / left gives the same texel
        assert_eq!(t.texel_index(1.26, 0.0), Some(1));
        assert_eq!(t.texel_index(-0.74, -1.0), Some(1));
        assert_eq!(t.texel_index(-0.01, -0.01), Some(7));
        assert_eq!(t.sample_rgb(0.6, 0.7), [6, 0, 0]);
        assert_eq!(t.texel_index(f32::NAN, 0.0), None);
        assert_eq!(t.sample_rgb(f32::INFINITY, 0.0), [255; 3]);
    }

    #[test]
    fn bad_sizes_are_errors() {
        assert!(MeshTexture::new(0, 2, vec![]).is_err());
        let e = MeshTexture::new(2, 2, vec![0; 15]).unwrap_err().to_string();
        assert!(e.contains("16"), "{e}");
        // round trip through JSON
        let t = MeshTexture::new(1, 1, vec![1, 2, 3, 4]).unwrap();
        let back: MeshTexture = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
        assert_eq!(back, t);
    }
}
