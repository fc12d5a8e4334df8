//! [`Canvas`]: an RGB8 image with the few raster primitives the map needs.
//!
//! Coordinates are continuous pixel coordinates `(u, v)`: u right, v down, origin at the top-left
//! corner of the image; pixel `(x, y)` covers `[x, x + 1) x [y, y + 1)` and is painted by a shape
//! when its centre `(x + 0.5, y + 0.5)` lies inside the shape (no anti-aliasing, so tests can
//! predict every pixel).

use super::font::{glyph, ADVANCE, GLYPH_H, GLYPH_W};

/// An RGB image, row-major `[height][width][3]`, origin top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Canvas {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

/// Linear blend of `dst` towards `src` by `alpha` in [0, 1].
fn mix(dst: [u8; 3], src: [u8; 3], alpha: f32) -> [u8; 3] {
    let a = alpha.clamp(0.0, 1.0);
    [0, 1, 2].map(|k| (dst[k] as f32 * (1.0 - a) + src[k] as f32 * a).round() as u8)
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: u32, height: u32, background: [u8; 3]) -> Canvas {
        let n = width as usize * height as usize;
        let mut rgb = Vec::with_capacity(n * 3);
        for _ in 0..n {
            rgb.extend_from_slice(&background);
        }
        Canvas { width, height, rgb }
    }
    /// A canvas over existing row-major RGB8 pixels; errors when the length is not `width·height·3`.
    pub fn from_rgb(width: u32, height: u32, rgb: Vec<u8>) -> crate::Result<Canvas> {
        let expected = width as usize * height as usize * 3;
        if rgb.len() != expected {
            return Err(crate::SimError::BufferSize {
                name: "rgb",
                got: rgb.len(),
                expected,
            });
        }
        Ok(Canvas { width, height, rgb })
    }
    /// Copy `other` into this canvas with its top-left corner at pixel `(x, y)` (clipped).
    pub fn paste(&mut self, other: &Canvas, x: u32, y: u32) {
        for row in 0..other.height.min(self.height.saturating_sub(y)) {
            let w = other.width.min(self.width.saturating_sub(x)) as usize;
            let src = (row as usize * other.width as usize) * 3;
            let dst = ((y + row) as usize * self.width as usize + x as usize) * 3;
            self.rgb[dst..dst + 3 * w].copy_from_slice(&other.rgb[src..src + 3 * w]);
        }
    }
    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// The pixels, row-major RGB8.
    pub fn data(&self) -> &[u8] {
        &self.rgb
    }
    /// Colour of pixel `(x, y)`, `None` off the image.
    pub fn get(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let k = (y as usize * self.width as usize + x as usize) * 3;
        Some([self.rgb[k], self.rgb[k + 1], self.rgb[k + 2]])
    }
    /// Blend pixel `(x, y)` towards `rgb` by `alpha` (1 = replace); ignored off the image.
    pub fn blend(&mut self, x: i64, y: i64, rgb: [u8; 3], alpha: f32) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let k = (y as usize * self.width as usize + x as usize) * 3;
        let out = if alpha >= 1.0 {
            rgb
        } else {
            mix([self.rgb[k], self.rgb[k + 1], self.rgb[k + 2]], rgb, alpha)
        };
        self.rgb[k..k + 3].copy_from_slice(&out);
    }

    /// Call `f(x, y, u, v)` for each pixel whose centre `(u, v)` is in the box `[u0, u1] x [v0, v1]`.
    fn scan(&mut self, u0: f32, v0: f32, u1: f32, v1: f32, mut f: impl FnMut(&mut Self, i64, i64, f32, f32)) {
        if !(u0.is_finite() && v0.is_finite() && u1.is_finite() && v1.is_finite()) {
            return;
        }
        let x0 = (u0 - 0.5).ceil().max(0.0) as i64;
        let y0 = (v0 - 0.5).ceil().max(0.0) as i64;
        let x1 = ((u1 - 0.5).floor() as i64).min(self.width as i64 - 1);
        let y1 = ((v1 - 0.5).floor() as i64).min(self.height as i64 - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                f(self, x, y, x as f32 + 0.5, y as f32 + 0.5);
            }
        }
    }

    /// Fill the axis-aligned box `[u0, u1] x [v0, v1]` (pixel coordinates).
    pub fn fill_rect(&mut self, u0: f32, v0: f32, u1: f32, v1: f32, rgb: [u8; 3], alpha: f32) {
        self.scan(u0, v0, u1, v1, |c, x, y, _, _| c.blend(x, y, rgb, alpha));
    }

    /// Fill a convex polygon (vertices in either winding order).
    pub fn fill_convex(&mut self, pts: &[[f32; 2]], rgb: [u8; 3], alpha: f32) {
        if pts.len() < 3 {
            return;
        }
        let (bu0, bv0, bu1, bv1) = bbox(pts, 0.0);
        // Orientation of the polygon, so "inside" is the same side of every edge.
        let area: f32 = (0..pts.len())
            .map(|k| {
                let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum();
        let sign = if area >= 0.0 { 1.0 } else { -1.0 };
        self.scan(bu0, bv0, bu1, bv1, |c, x, y, u, v| {
            let inside = (0..pts.len()).all(|k| {
                let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
                sign * ((b[0] - a[0]) * (v - a[1]) - (b[1] - a[1]) * (u - a[0])) >= 0.0
            });
            if inside {
                c.blend(x, y, rgb, alpha);
            }
        });
    }

    /// Stroke a closed polygon's edges with lines `width_px` wide.
    pub fn stroke_closed(&mut self, pts: &[[f32; 2]], width_px: f32, rgb: [u8; 3], alpha: f32) {
        for k in 0..pts.len() {
            self.line(pts[k], pts[(k + 1) % pts.len()], width_px, rgb, alpha);
        }
    }

    /// A straight line `width_px` wide with round caps (all pixels within `width_px / 2` of it).
    pub fn line(&mut self, a: [f32; 2], b: [f32; 2], width_px: f32, rgb: [u8; 3], alpha: f32) {
        let hw = 0.5 * width_px.max(0.0);
        let (bu0, bv0, bu1, bv1) = bbox(&[a, b], hw);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        self.scan(bu0, bv0, bu1, bv1, |c, x, y, u, v| {
            let t = if len2 > 0.0 {
                (((u - a[0]) * dx + (v - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (px, py) = (a[0] + t * dx - u, a[1] + t * dy - v);
            if px * px + py * py <= hw * hw {
                c.blend(x, y, rgb, alpha);
            }
        });
    }

    /// A polyline `width_px` wide; overlapping joints are painted once (so `alpha` < 1 stays even).
    pub fn polyline(&mut self, pts: &[[f32; 2]], width_px: f32, rgb: [u8; 3], alpha: f32) {
        if pts.is_empty() {
            return;
        }
        let hw = 0.5 * width_px.max(0.0);
        // Clip the box to the image, then mark each segment's pixels in a mask over it (work is
        // proportional to the segments' own boxes, not segments x whole box).
        let (bu0, bv0, bu1, bv1) = bbox(pts, hw);
        if !(bu0.is_finite() && bv0.is_finite() && bu1.is_finite() && bv1.is_finite()) {
            return;
        }
        let x0 = (bu0 - 0.5).ceil().max(0.0) as i64;
        let y0 = (bv0 - 0.5).ceil().max(0.0) as i64;
        let x1 = ((bu1 - 0.5).floor() as i64).min(self.width as i64 - 1);
        let y1 = ((bv1 - 0.5).floor() as i64).min(self.height as i64 - 1);
        if x0 > x1 || y0 > y1 {
            return;
        }
        let mw = (x1 - x0 + 1) as usize;
        let mut mask = vec![false; mw * (y1 - y0 + 1) as usize];
        let single = [pts[0], pts[0]];
        let segs: Vec<&[[f32; 2]]> = if pts.len() == 1 {
            vec![&single[..]]
        } else {
            pts.windows(2).collect()
        };
        for w in segs {
            let (a, b) = (w[0], w[1]);
            let (su0, sv0, su1, sv1) = bbox(&[a, b], hw);
            let sx0 = ((su0 - 0.5).ceil() as i64).max(x0);
            let sy0 = ((sv0 - 0.5).ceil() as i64).max(y0);
            let sx1 = ((su1 - 0.5).floor() as i64).min(x1);
            let sy1 = ((sv1 - 0.5).floor() as i64).min(y1);
            for y in sy0..=sy1 {
                for x in sx0..=sx1 {
                    if seg_dist2([x as f32 + 0.5, y as f32 + 0.5], a, b) <= hw * hw {
                        mask[(y - y0) as usize * mw + (x - x0) as usize] = true;
                    }
                }
            }
        }
        for (k, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
            self.blend(x0 + (k % mw) as i64, y0 + (k / mw) as i64, rgb, alpha);
        }
    }

    /// A filled disc of radius `r_px` centred at `c` (pixel centres at distance ≤ r).
    pub fn disc(&mut self, c: [f32; 2], r_px: f32, rgb: [u8; 3], alpha: f32) {
        self.scan(c[0] - r_px, c[1] - r_px, c[0] + r_px, c[1] + r_px, |cv, x, y, u, v| {
            if (u - c[0]).powi(2) + (v - c[1]).powi(2) <= r_px * r_px {
                cv.blend(x, y, rgb, alpha);
            }
        });
    }

    /// A circle outline of radius `r_px`, `width_px` wide, centred on the radius.
    pub fn ring(&mut self, c: [f32; 2], r_px: f32, width_px: f32, rgb: [u8; 3], alpha: f32) {
        let hw = 0.5 * width_px.max(0.0);
        let ro = r_px + hw;
        self.scan(c[0] - ro, c[1] - ro, c[0] + ro, c[1] + ro, |cv, x, y, u, v| {
            let d = ((u - c[0]).powi(2) + (v - c[1]).powi(2)).sqrt();
            if (d - r_px).abs() <= hw {
                cv.blend(x, y, rgb, alpha);
            }
        });
    }

    /// Text with its top-left corner at pixel `(x, y)`, each font pixel `scale` x `scale` image
    /// pixels.
    pub fn draw_text(&mut self, x: i64, y: i64, text: &str, scale: u32, rgb: [u8; 3]) {
        let s = scale.max(1) as i64;
        if y >= self.height as i64 || y + GLYPH_H as i64 * s <= 0 {
            return;
        }
        for (n, ch) in text.chars().enumerate() {
            let gx = x + n as i64 * ADVANCE as i64 * s;
            // glyphs right of the canvas are never seen: stop there (a label can be megabytes)
            if gx >= self.width as i64 {
                break;
            }
            if gx + GLYPH_W as i64 * s <= 0 {
                continue;
            }
            let g = glyph(ch);
            for (col, bits) in g.iter().enumerate().take(GLYPH_W as usize) {
                for row in 0..GLYPH_H as i64 {
                    if bits >> row & 1 == 1 {
                        for dy in 0..s {
                            for dx in 0..s {
                                self.blend(gx + col as i64 * s + dx, y + row * s + dy, rgb, 1.0);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Text with a one-pixel (times `scale`) halo of `halo` around every glyph pixel, for
    /// legibility over busy backgrounds.
    pub fn draw_text_halo(&mut self, x: i64, y: i64, text: &str, scale: u32, rgb: [u8; 3], halo: [u8; 3]) {
        let s = scale.max(1) as i64;
        for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
            self.draw_text(x + dx * s.min(2), y + dy * s.min(2), text, scale, halo);
        }
        self.draw_text(x, y, text, scale, rgb);
    }
}

/// Pixel-space bounding box of points, grown by `pad`.
fn bbox(pts: &[[f32; 2]], pad: f32) -> (f32, f32, f32, f32) {
    let mut b = (f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY);
    for p in pts {
        b = (b.0.min(p[0]), b.1.min(p[1]), b.2.max(p[0]), b.3.max(p[1]));
    }
    (b.0 - pad, b.1 - pad, b.2 + pad, b.3 + pad)
}

/// Squared distance from `p` to segment `ab`.
fn seg_dist2(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a[0] + t * dx - p[0]).powi(2) + (a[1] + t * dy - p[1]).powi(2)
}
