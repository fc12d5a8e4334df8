//! [`PrimitiveAction`]: the VLN-CE discrete action space.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// The VLN-CE primitive actions, in Habitat's index order (STOP = 0, MOVE_FORWARD = 1,
/// TURN_LEFT = 2, TURN_RIGHT = 3). Distances and angles come from
/// [`crate::robot::AgentConfig`] (`forward_step_m`, `turn_angle_rad`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PrimitiveAction {
    /// End the episode; the agent does not move.
    Stop,
    /// Move `forward_step_m` along the heading (collide-and-slide).
    MoveForward,
    /// Rotate in place by `+turn_angle_rad` (counter-clockwise).
    TurnLeft,
    /// Rotate in place by `-turn_angle_rad` (clockwise).
    TurnRight,
}

impl PrimitiveAction {
    /// Every action, in index order.
    pub const ALL: [PrimitiveAction; 4] = [
        PrimitiveAction::Stop,
        PrimitiveAction::MoveForward,
        PrimitiveAction::TurnLeft,
        PrimitiveAction::TurnRight,
    ];

    /// Habitat's action index.
    pub fn index(self) -> u8 {
        self as u8
    }

    /// The action with Habitat's index `i`; an error for anything but 0..=3.
    pub fn from_index(i: u8) -> Result<Self> {
        Self::ALL
            .get(i as usize)
            .copied()
            .ok_or_else(|| SimError::OutOfRange(format!("primitive action index {i} is not in 0..=3")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_round_trip_and_habitat_order() {
        for a in PrimitiveAction::ALL {
            assert_eq!(PrimitiveAction::from_index(a.index()).unwrap(), a);
        }
        assert_eq!(PrimitiveAction::MoveForward.index(), 1);
        assert!(PrimitiveAction::from_index(4).unwrap_err().to_string().contains('4'));
        assert_eq!(
            serde_json::to_string(&PrimitiveAction::TurnLeft).unwrap(),
            "\"turn_left\""
        );
    }
}
