//! [`GroundTruth`]: the dense oracle trajectory of an episode (VLN-CE `{split}_gt.json.gz`).

use serde::{Deserialize, Serialize};

/// Primitive action ids as VLN-CE stores them in `_gt.json.gz` `"actions"`.
pub mod action {
    /// STOP.
    pub const STOP: u8 = 0;
    /// MOVE_FORWARD.
    pub const FORWARD: u8 = 1;
    /// TURN_LEFT.
    pub const LEFT: u8 = 2;
    /// TURN_RIGHT.
    pub const RIGHT: u8 = 3;
}

/// The oracle trajectory of one episode: what nDTW compares against.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Agent positions along the oracle route, world frame (Z up), metres, about 0.25 m apart.
    pub locations_m: Vec<[f32; 3]>,
    /// Oracle primitive actions ([`action`] ids: 0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT); empty when the
    /// file has none.
    pub actions: Vec<u8>,
}

impl GroundTruth {
    /// Checks that there is at least one location and every one is finite; `what` prefixes the error
    /// (e.g. the episode id).
    pub fn validate(&self, what: &str) -> crate::Result<()> {
        if self.locations_m.is_empty() {
            return Err(crate::EnvError::Invalid(format!(
                "{what}: `locations` is empty (the reference trajectory needs at least its start)"
            )));
        }
        for (i, p) in self.locations_m.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(crate::EnvError::Invalid(format!(
                    "{what}: locations[{i}] = {p:?} is not finite"
                )));
            }
        }
        Ok(())
    }
}
