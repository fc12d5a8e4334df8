//! [`TopDownMapConfig`]: resolution and layers of a [`super::TopDownMap`].

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// How a top-down map is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopDownMapConfig {
    /// Size of one pixel on the ground, metres (default 0.025).
    pub m_per_px: f32,
    /// Blank border around the scene bounds, pixels (default 36; the scale bar sits in it).
    pub margin_px: u32,
    /// Integer scale of the 5x7 font for room names (default 2).
    pub room_text_scale: u32,
    /// Integer scale of the 5x7 font for furniture labels (default 1; 0 hides them).
    pub label_text_scale: u32,
    /// Tint the navigable cells of the grid passed to the map (default true).
    pub tint_navigable: bool,
}

impl Default for TopDownMapConfig {
    fn default() -> Self {
        TopDownMapConfig {
            m_per_px: 0.025,
            margin_px: 36,
            room_text_scale: 2,
            label_text_scale: 1,
            tint_navigable: true,
        }
    }
}

impl TopDownMapConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<()> {
        if !(self.m_per_px.is_finite() && self.m_per_px > 0.0) {
            return Err(SimError::config(
                "m_per_px",
                format!("must be finite and > 0, found {}", self.m_per_px),
            ));
        }
        if self.margin_px > 4096 {
            return Err(SimError::config(
                "margin_px",
                format!("must be <= 4096, found {}", self.margin_px),
            ));
        }
        if !(1..=8).contains(&self.room_text_scale) {
            return Err(SimError::config(
                "room_text_scale",
                format!("must be in 1..=8, found {}", self.room_text_scale),
            ));
        }
        if self.label_text_scale > 8 {
            return Err(SimError::config(
                "label_text_scale",
                format!("must be in 0..=8, found {}", self.label_text_scale),
            ));
        }
        Ok(())
    }
}
