//! [`StitchedLayout`]: how the panels of a rig tile the stitched image (left | front | right), and
//! the one pair of mappings between normalized coordinates and panel pixels.
//!
//! # The mapping (DESIGN §2)
//! Let the stitched image be `W` pixels wide (all panels side by side) and `H` high, with continuous
//! coordinates `X ∈ [0, W]`, `Y ∈ [0, H]` (pixel `(c, r)` covers `[c, c+1) × [r, r+1)`, centre
//! `(c + 0.5, r + 0.5)`).
//!
//! * normalized -> continuous: `X = x / 1000 · W`, `Y = y / 1000 · H` (exact, no rounding).
//! * continuous -> pixel: `c = min(floor(X), W - 1)`, `r = min(floor(Y), H - 1)`; only `x = 1000`
//!   (`X = W`) and `y = 1000` use the clamp to the last pixel.
//! * The panel of a point is the panel whose column band `[offset, offset + width)` contains `c`
//!   (a point exactly on a seam belongs to the panel on its right); panel-local `u = X - offset`.
//! * continuous -> normalized: `x = round(X · 1000 / W)`, `y = round(Y · 1000 / H)` (half away from
//!   zero); a pixel maps through its centre. Points outside `[0, W] × [0, H]` are errors.
//!
//! So pixel -> normalized -> pixel returns the same pixel whenever `W, H < 1000` (the normalized
//! step `W/1000` is then below one pixel), and in general lands within half a normalized step.

use crate::error::{Result, SimError};
use crate::sensor::normalized_point::{NormalizedPoint, NORMALIZED_MAX};

/// An integer pixel of one panel: `u_px` column and `v_px` row inside the panel (origin top-left).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PanelPixel {
    /// Panel index, left to right.
    pub panel: usize,
    /// Column inside the panel, pixels.
    pub u_px: u32,
    /// Row, pixels.
    pub v_px: u32,
}

impl PanelPixel {
    /// The continuous position of this pixel's centre, `(u + 0.5, v + 0.5)`.
    pub fn centre(&self) -> ImagePoint {
        ImagePoint {
            panel: self.panel,
            u_px: self.u_px as f32 + 0.5,
            v_px: self.v_px as f32 + 0.5,
        }
    }
}

/// A continuous position in one panel: `u_px ∈ [0, width]`, `v_px ∈ [0, height]` (pixel `(i, j)`
/// covers `[i, i+1) × [j, j+1)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImagePoint {
    /// Panel index, left to right.
    pub panel: usize,
    /// Horizontal position inside the panel, pixels from its left edge.
    pub u_px: f32,
    /// Vertical position, pixels from the top edge.
    pub v_px: f32,
}

/// The column bands of the panels in the stitched image. All panels share one height.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StitchedLayout {
    x_offsets_px: Vec<u32>,
    widths_px: Vec<u32>,
    width_px: u32,
    height_px: u32,
}

impl StitchedLayout {
    /// Panels of the given widths placed left to right, all `height_px` high.
    /// Errors on no panels, a zero size, or a total width that overflows `u32`.
    pub fn new(panel_widths_px: &[u32], height_px: u32) -> Result<Self> {
        if panel_widths_px.is_empty() {
            return Err(SimError::config("cameras", "a rig needs at least one camera"));
        }
        if height_px == 0 {
            return Err(SimError::config("height_px", "must be > 0"));
        }
        let mut x_offsets_px = Vec::with_capacity(panel_widths_px.len());
        let mut x = 0u32;
        for (i, &w) in panel_widths_px.iter().enumerate() {
            if w == 0 {
                return Err(SimError::config(format!("cameras[{i}].width_px"), "must be > 0"));
            }
            x_offsets_px.push(x);
            x = x
                .checked_add(w)
                .ok_or_else(|| SimError::config("cameras", "total stitched width overflows u32"))?;
        }
        Ok(StitchedLayout {
            x_offsets_px,
            widths_px: panel_widths_px.to_vec(),
            width_px: x,
            height_px,
        })
    }

    /// Width of the stitched image (sum of panel widths), pixels.
    pub fn width_px(&self) -> u32 {
        self.width_px
    }

    /// Height of the stitched image (= every panel's height), pixels.
    pub fn height_px(&self) -> u32 {
        self.height_px
    }

    /// Number of panels.
    pub fn panel_count(&self) -> usize {
        self.widths_px.len()
    }

    /// First stitched column of panel `panel`. Panics on a bad index (use [`Self::panel_count`]).
    pub fn panel_x_offset_px(&self, panel: usize) -> u32 {
        self.x_offsets_px[panel]
    }

    /// Width of panel `panel`, pixels. Panics on a bad index.
    pub fn panel_width_px(&self, panel: usize) -> u32 {
        self.widths_px[panel]
    }

    fn check_panel(&self, panel: usize) -> Result<()> {
        if panel < self.panel_count() {
            Ok(())
        } else {
            Err(SimError::OutOfRange(format!(
                "panel {panel} does not exist (the rig has {})",
                self.panel_count()
            )))
        }
    }

    /// The panel containing stitched column `c` (`c < width`).
    fn panel_of_column(&self, c: u32) -> usize {
        // offsets are sorted; the last offset <= c
        self.x_offsets_px.partition_point(|&o| o <= c) - 1
    }

    /// Normalized -> continuous panel position: `X = x/1000·W`, `Y = y/1000·H`, in the panel that
    /// contains pixel `min(floor(X), W-1)` (see the module docs). At `x = 1000` the result is the
    /// right edge `u = width` of the last panel.
    pub fn image_point_from_normalized(&self, p: NormalizedPoint) -> ImagePoint {
        // (x·W)/1000 with an exact integer product, so seams land exactly on integers
        let x = (p.x() as u64 * self.width_px as u64) as f64 / NORMALIZED_MAX as f64;
        let y = (p.y() as u64 * self.height_px as u64) as f64 / NORMALIZED_MAX as f64;
        let c = (x.floor() as u32).min(self.width_px - 1);
        let panel = self.panel_of_column(c);
        ImagePoint {
            panel,
            u_px: (x - self.x_offsets_px[panel] as f64) as f32,
            v_px: y as f32,
        }
    }

    /// Normalized -> the panel pixel containing it: `c = min(floor(x/1000·W), W-1)`,
    /// `r = min(floor(y/1000·H), H-1)` (see the module docs).
    pub fn pixel_from_normalized(&self, p: NormalizedPoint) -> PanelPixel {
        // integer arithmetic: floor(x W / 1000) exactly
        let c = ((p.x() as u64 * self.width_px as u64) / NORMALIZED_MAX as u64) as u32;
        let r = ((p.y() as u64 * self.height_px as u64) / NORMALIZED_MAX as u64) as u32;
        let (c, r) = (c.min(self.width_px - 1), r.min(self.height_px - 1));
        let panel = self.panel_of_column(c);
        PanelPixel {
            panel,
            u_px: c - self.x_offsets_px[panel],
            v_px: r,
        }
    }

    /// Continuous panel position -> normalized: `x = round(X·1000/W)`, `y = round(Y·1000/H)` with
    /// `X = offset + u`. Errors on a bad panel, a non-finite value, or `u ∉ [0, width]`,
    /// `v ∉ [0, H]`.
    pub fn normalized_from_image_point(&self, p: ImagePoint) -> Result<NormalizedPoint> {
        self.check_panel(p.panel)?;
        let w = self.widths_px[p.panel] as f32;
        let h = self.height_px as f32;
        if !(p.u_px.is_finite() && (0.0..=w).contains(&p.u_px)) {
            return Err(SimError::OutOfRange(format!(
                "u = {} px is outside panel {} ([0, {w}])",
                p.u_px, p.panel
            )));
        }
        if !(p.v_px.is_finite() && (0.0..=h).contains(&p.v_px)) {
            return Err(SimError::OutOfRange(format!("v = {} px is outside [0, {h}]", p.v_px)));
        }
        let x = (self.x_offsets_px[p.panel] as f64 + p.u_px as f64) * NORMALIZED_MAX as f64 / self.width_px as f64;
        let y = p.v_px as f64 * NORMALIZED_MAX as f64 / self.height_px as f64;
        NormalizedPoint::new(x.round() as i64, y.round() as i64)
    }

    /// Panel pixel -> normalized, through the pixel's centre. Errors if the pixel is outside its panel.
    pub fn normalized_from_pixel(&self, px: PanelPixel) -> Result<NormalizedPoint> {
        self.check_panel(px.panel)?;
        if px.u_px >= self.widths_px[px.panel] || px.v_px >= self.height_px {
            return Err(SimError::OutOfRange(format!(
                "pixel ({}, {}) is outside panel {} ({}x{})",
                px.u_px, px.v_px, px.panel, self.widths_px[px.panel], self.height_px
            )));
        }
        self.normalized_from_image_point(px.centre())
    }

    /// Stitched column/row -> panel pixel. Errors outside the stitched image.
    pub fn panel_pixel_from_stitched(&self, x_px: u32, y_px: u32) -> Result<PanelPixel> {
        if x_px >= self.width_px || y_px >= self.height_px {
            return Err(SimError::OutOfRange(format!(
                "stitched pixel ({x_px}, {y_px}) is outside {}x{}",
                self.width_px, self.height_px
            )));
        }
        let panel = self.panel_of_column(x_px);
        Ok(PanelPixel {
            panel,
            u_px: x_px - self.x_offsets_px[panel],
            v_px: y_px,
        })
    }

    /// Panel pixel -> stitched `(column, row)`. Errors if the pixel is outside its panel.
    pub fn stitched_from_panel_pixel(&self, px: PanelPixel) -> Result<(u32, u32)> {
        self.check_panel(px.panel)?;
        if px.u_px >= self.widths_px[px.panel] || px.v_px >= self.height_px {
            return Err(SimError::OutOfRange(format!(
                "pixel ({}, {}) is outside panel {}",
                px.u_px, px.v_px, px.panel
            )));
        }
        Ok((self.x_offsets_px[px.panel] + px.u_px, px.v_px))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gvln() -> StitchedLayout {
        StitchedLayout::new(&[320, 320, 320], 256).unwrap()
    }

    #[test]
    fn pixel_centre_round_trips_exactly_below_1000_px() {
        for layout in [
            gvln(),
            StitchedLayout::new(&[640], 480).unwrap(),
            StitchedLayout::new(&[256], 256).unwrap(),
        ] {
            for x in 0..layout.width_px() {
                for y in (0..layout.height_px()).step_by(7).chain([layout.height_px() - 1]) {
                    let px = layout.panel_pixel_from_stitched(x, y).unwrap();
                    let n = layout.normalized_from_pixel(px).unwrap();
                    // within half a normalized step of the centre, by the definition x = X·1000/W
                    let xc = (x as f64 + 0.5) * 1000.0 / layout.width_px() as f64;
                    let yc = (y as f64 + 0.5) * 1000.0 / layout.height_px() as f64;
                    assert!((n.x() as f64 - xc).abs() <= 0.5 && (n.y() as f64 - yc).abs() <= 0.5);
                    assert_eq!(layout.pixel_from_normalized(n), px, "({x}, {y}) -> {n:?}");
                }
            }
        }
    }

    #[test]
    fn wide_images_round_trip_within_half_a_step() {
        // 3 x 640 = 1920 px: the normalized grid is coarser than the pixels.
        let l = StitchedLayout::new(&[640, 640, 640], 480).unwrap();
        let step_px = 1920.0 / 1000.0;
        for x in 0..1920 {
            let px = l.panel_pixel_from_stitched(x, 10).unwrap();
            let n = l.normalized_from_pixel(px).unwrap();
            let back = l.image_point_from_normalized(n);
            let xb = l.panel_x_offset_px(back.panel) as f64 + back.u_px as f64;
            assert!((xb - (x as f64 + 0.5)).abs() <= 0.5 * step_px + 1e-3, "{x}: {xb}");
        }
    }

    #[test]
    fn normalized_to_pixel_by_hand() {
        let l = gvln();
        let at = |x, y| l.pixel_from_normalized(NormalizedPoint::new(x, y).unwrap());
        // X = x · 0.96: x = 0 -> column 0; x = 333 -> 319.68 -> left panel's last column;
        // x = 334 -> 320.64 -> front panel column 0; x = 500 -> 480 -> front column 160 (the centre);
        // x = 1000 -> 960 -> clamped to column 959 = right panel column 319.
        assert_eq!(
            at(0, 0),
            PanelPixel {
                panel: 0,
                u_px: 0,
                v_px: 0
            }
        );
        assert_eq!(
            at(333, 500),
            PanelPixel {
                panel: 0,
                u_px: 319,
                v_px: 128
            }
        );
        assert_eq!(
            at(334, 500),
            PanelPixel {
                panel: 1,
                u_px: 0,
                v_px: 128
            }
        );
        assert_eq!(
            at(500, 1000),
            PanelPixel {
                panel: 1,
                u_px: 160,
                v_px: 255
            }
        );
        assert_eq!(
            at(1000, 999),
            PanelPixel {
                panel: 2,
                u_px: 319,
                v_px: 255
            }
        );
        // 1000/3 is not an integer, so no normalized x falls exactly on the 320 seam; 2/3 of the way
        // x = 667 -> 640.32 -> right panel column 0; x = 666 -> 639.36 -> front column 319.
        assert_eq!(at(667, 0).panel, 2);
        assert_eq!(
            at(666, 0),
            PanelPixel {
                panel: 1,
                u_px: 319,
                v_px: 0
            }
        );
        // continuous: x = 1000 is the right edge of the last panel
        let e = l.image_point_from_normalized(NormalizedPoint::new(1000, 1000).unwrap());
        assert_eq!((e.panel, e.u_px, e.v_px), (2, 320.0, 256.0));
        // the continuous point always lies inside (or on the right/bottom edge of) its pixel
        for x in 0..=1000 {
            let n = NormalizedPoint::new(x, 1000 - x).unwrap();
            let (ip, px) = (l.image_point_from_normalized(n), l.pixel_from_normalized(n));
            assert_eq!(ip.panel, px.panel);
            assert!(ip.u_px >= px.u_px as f32 && ip.u_px <= px.u_px as f32 + 1.0);
            assert!(ip.v_px >= px.v_px as f32 && ip.v_px <= px.v_px as f32 + 1.0);
        }
    }

    #[test]
    fn seam_points_belong_to_the_right_panel() {
        // 1000 px wide: x = 250 is exactly the seam at column 250.
        let l = StitchedLayout::new(&[250, 500, 250], 100).unwrap();
        let p = NormalizedPoint::new(250, 0).unwrap();
        assert_eq!(
            l.pixel_from_normalized(p),
            PanelPixel {
                panel: 1,
                u_px: 0,
                v_px: 0
            }
        );
        let ip = l.image_point_from_normalized(p);
        assert_eq!((ip.panel, ip.u_px), (1, 0.0));
        // and the left panel's right edge maps to the same normalized x
        let n = l
            .normalized_from_image_point(ImagePoint {
                panel: 0,
                u_px: 250.0,
                v_px: 0.0,
            })
            .unwrap();
        assert_eq!(n, p);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let l = gvln();
        assert!(l
            .normalized_from_pixel(PanelPixel {
                panel: 3,
                u_px: 0,
                v_px: 0
            })
            .is_err());
        assert!(l
            .normalized_from_pixel(PanelPixel {
                panel: 0,
                u_px: 320,
                v_px: 0
            })
            .is_err());
        assert!(l
            .normalized_from_pixel(PanelPixel {
                panel: 0,
                u_px: 0,
                v_px: 256
            })
            .is_err());
        for (u, v) in [
            (-0.1, 0.0),
            (320.1, 0.0),
            (0.0, 256.5),
            (f32::NAN, 0.0),
            (0.0, f32::INFINITY),
        ] {
            let e = l.normalized_from_image_point(ImagePoint {
                panel: 1,
                u_px: u,
                v_px: v,
            });
            assert!(e.is_err(), "{u} {v}");
        }
        assert!(l.panel_pixel_from_stitched(960, 0).is_err());
        assert_eq!(
            l.stitched_from_panel_pixel(PanelPixel {
                panel: 2,
                u_px: 5,
                v_px: 6
            })
            .unwrap(),
            (645, 6)
        );
        assert!(StitchedLayout::new(&[], 10).is_err());
        assert!(StitchedLayout::new(&[10, 0], 10)
            .unwrap_err()
            .to_string()
            .contains("cameras[1].width_px"));
        assert!(StitchedLayout::new(&[10], 0).is_err());
    }
}
