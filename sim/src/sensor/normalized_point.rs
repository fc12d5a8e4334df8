//! [`NormalizedPoint`]: an integer point `(x, y)` in `[0, 1000]²` over the whole stitched image, the
//! coordinates a VLM (Qwen3-VL convention) writes in `<target>LABEL|[X,Y]</target>` (DESIGN §2, §5).

use crate::error::{Result, SimError};

/// The largest normalized coordinate (inclusive).
pub const NORMALIZED_MAX: u16 = 1000;

/// An integer point in `[0, 1000]²`: `x` runs across all panels of the stitched image (left to
/// right), `y` down. Construct with [`NormalizedPoint::new`] or [`NormalizedPoint::from_f64`], which
/// reject anything out of range (never clamp); the mapping to pixels is
/// [`crate::sensor::StitchedLayout::image_point_from_normalized`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NormalizedPoint {
    x: u16,
    y: u16,
}

impl NormalizedPoint {
    /// A point from integers; errors ([`SimError::OutOfRange`]) unless both are in `[0, 1000]`.
    pub fn new(x: i64, y: i64) -> Result<Self> {
        let check = |name: &str, v: i64| {
            if (0..=NORMALIZED_MAX as i64).contains(&v) {
                Ok(v as u16)
            } else {
                Err(SimError::OutOfRange(format!(
                    "normalized {name} = {v} is outside [0, {NORMALIZED_MAX}]"
                )))
            }
        };
        Ok(NormalizedPoint {
            x: check("x", x)?,
            y: check("y", y)?,
        })
    }

    /// A point from floats (e.g. parsed JSON numbers): each must be a finite integer value in
    /// `[0, 1000]`; NaN, infinities, fractions and out-of-range values are errors, not rounded.
    pub fn from_f64(x: f64, y: f64) -> Result<Self> {
        for (name, v) in [("x", x), ("y", y)] {
            if !(v.is_finite() && v.fract() == 0.0) {
                return Err(SimError::OutOfRange(format!(
                    "normalized {name} = {v} is not an integer"
                )));
            }
            if !(0.0..=NORMALIZED_MAX as f64).contains(&v) {
                return Err(SimError::OutOfRange(format!(
                    "normalized {name} = {v} is outside [0, {NORMALIZED_MAX}]"
                )));
            }
        }
        Ok(NormalizedPoint {
            x: x as u16,
            y: y as u16,
        })
    }

    /// Horizontal coordinate in `[0, 1000]` (0 = left edge of the left panel).
    pub fn x(&self) -> u16 {
        self.x
    }

    /// Vertical coordinate in `[0, 1000]` (0 = top edge).
    pub fn y(&self) -> u16 {
        self.y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_is_enforced_not_clamped() {
        let p = NormalizedPoint::new(0, 1000).unwrap();
        assert_eq!((p.x(), p.y()), (0, 1000));
        for (x, y) in [(-1, 0), (0, -1), (1001, 5), (5, 1001), (i64::MAX, 0)] {
            let e = NormalizedPoint::new(x, y).unwrap_err().to_string();
            assert!(e.contains("outside [0, 1000]"), "{e}");
        }
        assert_eq!(
            NormalizedPoint::from_f64(12.0, 999.0).unwrap(),
            NormalizedPoint::new(12, 999).unwrap()
        );
        for (x, y) in [
            (f64::NAN, 0.0),
            (0.0, f64::INFINITY),
            (1.5, 3.0),
            (-1.0, 0.0),
            (1000.5, 0.0),
            (2000.0, 0.0),
        ] {
            assert!(NormalizedPoint::from_f64(x, y).is_err(), "{x} {y}");
        }
        assert!(NormalizedPoint::from_f64(f64::NAN, 1.0)
            .unwrap_err()
            .to_string()
            .contains("x"));
    }
}
