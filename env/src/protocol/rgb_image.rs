//! [`RgbImage`]: a borrowed RGB8 buffer and its PNG / data-URL encodings for the prompt.

use super::prompt_error::PromptError;
use base64::Engine;

/// A borrowed RGB image, row-major `[H, W, 3]` u8, origin top-left (STYLE §7.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RgbImage<'a> {
    width_px: u32,
    height_px: u32,
    rgb: &'a [u8],
}

impl<'a> RgbImage<'a> {
    /// Wraps `rgb`; errors unless both sizes are > 0 and `rgb.len() == width_px * height_px * 3`.
    pub fn new(width_px: u32, height_px: u32, rgb: &'a [u8]) -> Result<Self, PromptError> {
        let bad = |reason: String| PromptError::BadImage {
            what: "rgb".to_owned(),
            reason,
        };
        if width_px == 0 || height_px == 0 {
            return Err(bad(format!("size {width_px}x{height_px} must be > 0")));
        }
        let want = (width_px as usize)
            .checked_mul(height_px as usize)
            .and_then(|n| n.checked_mul(3))
            .ok_or_else(|| bad(format!("size {width_px}x{height_px} overflows")))?;
        if rgb.len() != want {
            return Err(bad(format!(
                "buffer has {} bytes, {width_px}x{height_px}x3 needs {want}",
                rgb.len()
            )));
        }
        Ok(Self {
            width_px,
            height_px,
            rgb,
        })
    }

    /// Width, pixels.
    pub fn width_px(&self) -> u32 {
        self.width_px
    }

    /// Height, pixels.
    pub fn height_px(&self) -> u32 {
        self.height_px
    }

    /// The pixels, row-major RGB.
    pub fn rgb(&self) -> &'a [u8] {
        self.rgb
    }

    /// PNG encoding (8-bit RGB, default compression).
    pub fn to_png(&self) -> Result<Vec<u8>, PromptError> {
        let bad = |e: png::EncodingError| PromptError::BadImage {
            what: "png".to_owned(),
            reason: e.to_string(),
        };
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width_px, self.height_px);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(bad)?;
            writer.write_image_data(self.rgb).map_err(bad)?;
            writer.finish().map_err(bad)?;
        }
        Ok(out)
    }

    /// `data:image/png;base64,...` for an OpenAI `image_url` content part.
    pub fn data_url(&self) -> Result<String, PromptError> {
        let png = self.to_png()?;
        Ok(format!(
            "data:image/png;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(png)
        ))
    }
}
