//! [`RouteFacts`]: what an instruction may say about a route, extracted from geometry.
//!
//! The episode generator fills this from the reference path (rooms passed, heading changes,
//! landmarks that are actually visible from the path); the [`crate::instruction::InstructionWriter`]
//! turns it into text. Keeping the two apart means every word of an instruction is backed by a
//! fact about the house, and the writer can be tested without a house.

use serde::{Deserialize, Serialize};

/// A change of heading at the start of a leg, from the signed angle between two path segments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Turn {
    /// |Δheading| < 20°: keep going.
    Straight,
    /// 20° ≤ Δ < 60° to the left (counter-clockwise).
    SlightLeft,
    /// 20° ≤ Δ < 60° to the right.
    SlightRight,
    /// 60° ≤ Δ < 150° to the left.
    Left,
    /// 60° ≤ Δ < 150° to the right.
    Right,
    /// |Δ| ≥ 150°.
    Around,
}

impl Turn {
    /// Classify a signed heading change (radians, counter-clockwise positive, in (-π, π]).
    pub fn from_heading_change(delta_rad: f32) -> Turn {
        let d = delta_rad.to_degrees();
        let a = d.abs();
        if a < 20.0 {
            Turn::Straight
        } else if a >= 150.0 {
            Turn::Around
        } else if a < 60.0 {
            if d > 0.0 {
                Turn::SlightLeft
            } else {
                Turn::SlightRight
            }
        } else if d > 0.0 {
            Turn::Left
        } else {
            Turn::Right
        }
    }

    /// Short checklist phrase ("turn left"), or `None` for going straight.
    pub fn checklist_phrase(self) -> Option<&'static str> {
        match self {
            Turn::Straight => None,
            Turn::SlightLeft => Some("bear left"),
            Turn::SlightRight => Some("bear right"),
            Turn::Left => Some("turn left"),
            Turn::Right => Some("turn right"),
            Turn::Around => Some("turn around"),
        }
    }
}

/// Where a landmark is relative to the walker on a leg.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// On the left of the direction of travel.
    Left,
    /// On the right.
    Right,
    /// Straight ahead, at the end of the leg.
    Ahead,
}

/// A visible object near a leg of the route.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Landmark {
    /// Category noun ("sofa").
    pub category: String,
    /// Side relative to the direction of travel.
    pub side: Side,
    /// Instance id in the scene (for grounding checks later).
    pub instance: u16,
}

/// Which way a leg walks a stair flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StairDirection {
    /// Climbs ("go up the stairs").
    Up,
    /// Descends ("go down the stairs").
    Down,
}

/// Where a leg starts when the leg before it walked a flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StairPlace {
    /// On the upper floor after climbing ("at the top of the stairs").
    Top,
    /// On the lower floor after descending ("at the bottom of the stairs").
    Bottom,
    /// On a landing between two flights ("at the landing").
    Landing,
}

/// One leg of the route: from reference waypoint `waypoint_start` to `waypoint_end`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Leg {
    /// Index of the waypoint the leg starts at.
    pub waypoint_start: usize,
    /// Index of the waypoint the leg ends at (`waypoint_start + 1` for a single segment).
    pub waypoint_end: usize,
    /// Heading change at the leg's start (the first leg's is relative to the start heading).
    pub turn: Turn,
    /// Room noun the leg starts in, if known.
    pub from_room: Option<String>,
    /// Room noun the leg ends in, when it differs from `from_room`.
    pub enters_room: Option<String>,
    /// Landmarks visible along the leg, nearest first.
    pub landmarks: Vec<Landmark>,
    /// Length of the leg, metres (horizontal).
    pub length_m: f32,
    /// The flight this leg climbs or descends, if it walks one (legs of a single storey: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stairs: Option<StairDirection>,
    /// Where the leg starts when the previous leg walked a flight.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub after_stairs: Option<StairPlace>,
}

/// Everything the writer may say about a route.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RouteFacts {
    /// Legs in order; at least one.
    pub legs: Vec<Leg>,
    /// The landmark the agent should stop next to, if one is visible near the goal.
    pub goal_landmark: Option<Landmark>,
    /// Room noun the goal lies in.
    pub goal_room: Option<String>,
}
