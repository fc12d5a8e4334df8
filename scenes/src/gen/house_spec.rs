//! [`HouseSpec`]: what kind of houses [`crate::HouseGenerator`] makes.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SceneError};

/// Static description of the houses to generate (sizes in metres, probabilities in `[0, 1]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HouseSpec {
    /// Fewest rooms in a house (>= 1).
    pub min_rooms: usize,
    /// Most rooms in a house (>= `min_rooms`, <= 12).
    pub max_rooms: usize,
    /// Range of the floor-plan grid cell size, metres (`0.9 <= min <= max <= 2.0`).
    pub cell_m: (f32, f32),
    /// Floor top to ceiling bottom, metres (2.3 ..= 5.0).
    pub wall_height_m: f32,
    /// Wall thickness, metres (0 < t <= 0.3); walls are centred on room boundaries.
    pub wall_thickness_m: f32,
    /// Range of the clear width of door openings, metres (0.6 <= min <= max, and
    /// `max <= 2 * cell_m.0 - 0.4` so a door fits on a two-cell wall).
    pub door_width_m: (f32, f32),
    /// Height of the lintel's underside above the floor, metres (1.9 ..= `wall_height_m` - 0.1).
    pub door_height_m: f32,
    /// Probability that a kitchen / living room / dining room connection is open-plan (no wall).
    pub open_plan_prob: f32,
    /// Multiplier of every optional furniture item's probability (0 = empty rooms, 0 ..= 3).
    pub furniture_density: f32,
    /// Whether windows are mounted on outside walls.
    pub windows: bool,
    /// Candidate floor plans tried per seed (with derived sub-seeds) before giving up (>= 1).
    pub max_attempts: u32,
    /// Number of storeys, 1 or 2. With 2 the house gets a stair hall along its south side (a
    /// straight or L-shaped staircase) and an upper floor over the same footprint; see
    /// `docs/storeys.md`. Left out of the JSON when 1, so single-storey spec files are unchanged.
    #[serde(skip_serializing_if = "is_one")]
    pub storeys: u32,
}

fn is_one(v: &u32) -> bool {
    *v == 1
}

impl Default for HouseSpec {
    fn default() -> Self {
        HouseSpec {
            min_rooms: 3,
            max_rooms: 9,
            cell_m: (1.0, 1.2),
            wall_height_m: 2.6,
            wall_thickness_m: 0.1,
            door_width_m: (0.8, 1.1),
            door_height_m: 2.1,
            open_plan_prob: 0.5,
            furniture_density: 1.0,
            windows: true,
            max_attempts: 32,
            storeys: 1,
        }
    }
}

fn bad(field: &str, reason: String) -> SceneError {
    SceneError::Spec {
        field: field.to_string(),
        reason,
    }
}

fn finite_in(field: &str, v: f32, lo: f32, hi: f32) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(bad(field, format!("must be finite and in [{lo}, {hi}], found {v}")))
    }
}

impl HouseSpec {
    /// Check every field; the error ([`SceneError::Spec`]) names the first offending one.
    pub fn validate(&self) -> Result<()> {
        if self.min_rooms < 1 {
            return Err(bad("min_rooms", "must be >= 1, found 0".into()));
        }
        if self.max_rooms < self.min_rooms {
            return Err(bad(
                "max_rooms",
                format!("must be >= min_rooms ({}), found {}", self.min_rooms, self.max_rooms),
            ));
        }
        if self.max_rooms > 12 {
            return Err(bad("max_rooms", format!("must be <= 12, found {}", self.max_rooms)));
        }
        finite_in("cell_m.0", self.cell_m.0, 0.9, 2.0)?;
        finite_in("cell_m.1", self.cell_m.1, self.cell_m.0, 2.0)?;
        finite_in("wall_height_m", self.wall_height_m, 2.3, 5.0)?;
        if !(self.wall_thickness_m.is_finite() && self.wall_thickness_m > 0.0 && self.wall_thickness_m <= 0.3) {
            return Err(bad(
                "wall_thickness_m",
                format!("must be finite and in (0, 0.3], found {}", self.wall_thickness_m),
            ));
        }
        let door_max = 2.0 * self.cell_m.0 - 0.4;
        finite_in("door_width_m.0", self.door_width_m.0, 0.6, door_max)?;
        finite_in("door_width_m.1", self.door_width_m.1, self.door_width_m.0, door_max)?;
        finite_in("door_height_m", self.door_height_m, 1.9, self.wall_height_m - 0.1)?;
        finite_in("open_plan_prob", self.open_plan_prob, 0.0, 1.0)?;
        finite_in("furniture_density", self.furniture_density, 0.0, 3.0)?;
        if !(1..=2).contains(&self.storeys) {
            return Err(bad("storeys", format!("must be 1 or 2, found {}", self.storeys)));
        }
        if self.max_attempts < 1 {
            return Err(bad("max_attempts", "must be >= 1, found 0".into()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(s: HouseSpec) -> String {
        match s.validate() {
            Err(SceneError::Spec { field, .. }) => field,
            other => panic!("expected a spec error, got {other:?}"),
        }
    }

    #[test]
    fn default_is_valid_and_bad_fields_are_named() {
        HouseSpec::default().validate().unwrap();
        let d = HouseSpec::default;
        assert_eq!(
            field_of(HouseSpec {
                min_rooms: 5,
                max_rooms: 4,
                ..d()
            }),
            "max_rooms"
        );
        assert_eq!(field_of(HouseSpec { min_rooms: 0, ..d() }), "min_rooms");
        assert_eq!(
            field_of(HouseSpec {
                door_width_m: (-0.9, 1.0),
                ..d()
            }),
            "door_width_m.0"
        );
        assert_eq!(
            field_of(HouseSpec {
                door_width_m: (0.9, 0.8),
                ..d()
            }),
            "door_width_m.1"
        );
        assert_eq!(
            field_of(HouseSpec {
                wall_thickness_m: -0.1,
                ..d()
            }),
            "wall_thickness_m"
        );
        assert_eq!(
            field_of(HouseSpec {
                wall_height_m: f32::NAN,
                ..d()
            }),
            "wall_height_m"
        );
        assert_eq!(
            field_of(HouseSpec {
                open_plan_prob: f32::NAN,
                ..d()
            }),
            "open_plan_prob"
        );
        assert_eq!(
            field_of(HouseSpec {
                furniture_density: -1.0,
                ..d()
            }),
            "furniture_density"
        );
        assert_eq!(
            field_of(HouseSpec {
                cell_m: (1.2, 1.0),
                ..d()
            }),
            "cell_m.1"
        );
        assert_eq!(field_of(HouseSpec { max_attempts: 0, ..d() }), "max_attempts");
    }

    #[test]
    fn serde_round_trip_and_unknown_field() {
        let s = HouseSpec {
            max_rooms: 5,
            ..HouseSpec::default()
        };
        let back: HouseSpec = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(s, back);
        let partial: HouseSpec = serde_json::from_str("{\"min_rooms\": 4}").unwrap();
        assert_eq!(partial.min_rooms, 4);
        assert!(serde_json::from_str::<HouseSpec>("{\"rooms\": 4}").is_err());
    }
}
