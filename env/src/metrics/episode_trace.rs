//! [`EpisodeTrace`]: what the metrics need to know about one finished episode.

/// The record of one episode, in the world frame (Z up, metres).
#[derive(Clone, Copy, Debug)]
pub struct EpisodeTrace<'a> {
    /// Ground-truth agent positions: one after reset, then one after **each** primitive action,
    /// STOP included (so `len() = 1 + steps`). Turns and STOP repeat the previous position.
    pub positions_m: &'a [[f32; 3]],
    /// Whether the episode ended by the agent's STOP (false: timeout or abort).
    pub stop_called: bool,
    /// Number of primitive steps the simulator reported as collisions.
    pub collisions: u32,
    /// Number of policy decisions (VLM calls for a grounded policy; one per primitive step for a
    /// primitive-action policy, which decides every action).
    pub decisions: u32,
    /// The dense ground-truth trajectory (`_gt.json.gz` `locations`, world frame) nDTW compares to.
    pub reference_locations_m: &'a [[f32; 3]],
}
