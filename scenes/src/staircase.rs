//! [`Staircase`]: the analytic description of a generated staircase (flights and landings).
//!
//! The treads themselves are ordinary objects of category [`crate::category::STAIRS`]; this is
//! what navigation grids, tests and instruction text read instead of re-deriving the steps.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SceneError};
use crate::scene::Rect;

/// A staircase: flights of equal steps, joined by flat landings, from storey `from_storey` to
/// storey `from_storey + 1`.
///
/// ```
/// use gvln_scenes::{Flight, Landing, Rect, Staircase};
/// let f = Flight { foot_m: [0.0, 0.0, 0.0], direction: [1.0, 0.0], width_m: 1.0, risers: 4, rise_m: 0.2, tread_m: 0.3 };
/// assert!((f.run_m() - 0.9).abs() < 1e-6 && (f.height_m() - 0.8).abs() < 1e-6);
/// assert_eq!(f.surface_z_m([0.45, 0.2]), Some(0.4));
/// let s = Staircase { from_storey: 0, flights: vec![f], landings: Vec::<Landing>::new() };
/// s.validate("stairs[0]").unwrap();
/// # let _ = Rect::new([0.0, 0.0], [1.0, 1.0]);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Staircase {
    /// Index into [`crate::Scene::storeys`] of the storey at the foot.
    pub from_storey: u32,
    /// The flights, bottom first.
    pub flights: Vec<Flight>,
    /// Intermediate landings (between consecutive flights), with their height.
    pub landings: Vec<Landing>,
}

/// A straight flight of `risers` equal steps climbing along `direction`.
///
/// The foot edge (the first riser) is the segment of length `width_m` centred on `foot_m`,
/// across `direction`. Tread `i` (1 ..= `risers - 1`) spans `[(i-1) tread_m, i tread_m]` along
/// `direction` from the foot edge, its top at `foot_m[2] + i rise_m`; the last riser (at
/// `(risers-1) tread_m`) climbs onto the landing or floor above, at `foot_m[2] + risers rise_m`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Flight {
    /// Centre of the foot edge on the surface below, metres (z = that surface's height).
    pub foot_m: [f32; 3],
    /// Unit horizontal climbing direction (an axis: `[±1, 0]` or `[0, ±1]`).
    pub direction: [f32; 2],
    /// Clear width across the direction, metres.
    pub width_m: f32,
    /// Number of risers (>= 2).
    pub risers: u32,
    /// Height of every riser, metres.
    pub rise_m: f32,
    /// Depth of every tread, metres.
    pub tread_m: f32,
}

impl Flight {
    /// Height climbed by the flight, metres.
    pub fn height_m(&self) -> f32 {
        self.risers as f32 * self.rise_m
    }
    /// Horizontal run from the first to the last riser, metres.
    pub fn run_m(&self) -> f32 {
        (self.risers - 1) as f32 * self.tread_m
    }
    /// Slope length of the flight's walking line (hypotenuse of run and height), metres.
    pub fn slope_length_m(&self) -> f32 {
        self.run_m().hypot(self.height_m())
    }
}

/// A flat landing between two flights.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Landing {
    /// Its horizontal extent.
    pub rect: Rect,
    /// Height of its top, metres.
    pub z_m: f32,
}

impl Flight {
    /// The height of the tread under the horizontal point `p` (world, metres), or `None` when
    /// `p` is not over the flight's treads (`[0, run_m)` along, within the width across). The
    /// last riser's far side belongs to whatever is above (landing or floor).
    pub fn surface_z_m(&self, p: [f32; 2]) -> Option<f32> {
        let (along, across) = self.local(p);
        if !(0.0..self.run_m()).contains(&along) || across.abs() > 0.5 * self.width_m {
            return None;
        }
        let i = (along / self.tread_m).floor() + 1.0;
        Some(self.foot_m[2] + i * self.rise_m)
    }

    /// `p` (world xy) as (distance along the direction from the foot edge, offset across it).
    pub fn local(&self, p: [f32; 2]) -> (f32, f32) {
        let (dx, dy) = (p[0] - self.foot_m[0], p[1] - self.foot_m[1]);
        let [ux, uy] = self.direction;
        (dx * ux + dy * uy, -dx * uy + dy * ux)
    }

    /// Check the flight; `field` prefixes the error's field name.
    pub fn validate(&self, field: &str) -> Result<()> {
        if !self.foot_m.iter().all(|v| v.is_finite()) {
            return Err(SceneError::invalid(format!("{field}.foot_m"), "must be finite"));
        }
        let [ux, uy] = self.direction;
        let axis = (ux.abs() == 1.0 && uy == 0.0) || (ux == 0.0 && uy.abs() == 1.0);
        if !axis {
            return Err(SceneError::invalid(
                format!("{field}.direction"),
                format!("must be an axis direction ([±1, 0] or [0, ±1]), found [{ux}, {uy}]"),
            ));
        }
        for (name, v) in [
            ("width_m", self.width_m),
            ("rise_m", self.rise_m),
            ("tread_m", self.tread_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SceneError::invalid(
                    format!("{field}.{name}"),
                    format!("must be finite and > 0, found {v}"),
                ));
            }
        }
        if self.risers < 2 {
            return Err(SceneError::invalid(
                format!("{field}.risers"),
                format!("must be >= 2, found {}", self.risers),
            ));
        }
        Ok(())
    }
}

impl Staircase {
    /// Height of the stair surface (a tread or a landing) under `p`, if any.
    pub fn surface_z_m(&self, p: [f32; 2]) -> Option<f32> {
        self.flights
            .iter()
            .find_map(|f| f.surface_z_m(p))
            .or_else(|| self.landings.iter().find(|l| l.rect.contains(p)).map(|l| l.z_m))
    }

    /// Check the staircase: valid flights, one landing between consecutive flights, each flight
    /// starting where the previous one ends in height; `field` prefixes the error's field name.
    pub fn validate(&self, field: &str) -> Result<()> {
        if self.flights.is_empty() {
            return Err(SceneError::invalid(format!("{field}.flights"), "must not be empty"));
        }
        if self.landings.len() + 1 != self.flights.len() {
            return Err(SceneError::invalid(
                format!("{field}.landings"),
                format!(
                    "must hold one landing between consecutive flights ({} for {} flights), found {}",
                    self.flights.len() - 1,
                    self.flights.len(),
                    self.landings.len()
                ),
            ));
        }
        for (i, f) in self.flights.iter().enumerate() {
            f.validate(&format!("{field}.flights[{i}]"))?;
        }
        for (i, l) in self.landings.iter().enumerate() {
            let top = self.flights[i].foot_m[2] + self.flights[i].height_m();
            let next = self.flights[i + 1].foot_m[2];
            let ok = l.z_m.is_finite() && (l.z_m - top).abs() <= 1e-4 && (next - top).abs() <= 1e-4;
            if !ok {
                return Err(SceneError::invalid(
                    format!("{field}.landings[{i}].z_m"),
                    format!(
                        "must equal the top of flight {i} ({top}) and the foot of flight {} ({next}), found {}",
                        i + 1,
                        l.z_m
                    ),
                ));
            }
        }
        Ok(())
    }
}
