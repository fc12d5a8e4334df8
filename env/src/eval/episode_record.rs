//! [`EpisodeRecord`]: one evaluated episode, with everything needed to recompute its metrics.

use serde::{Deserialize, Serialize};

use crate::eval::GroundingDiagnostics;
use crate::metrics::EpisodeMetrics;

/// One line of the per-episode JSON-lines file (`--episodes-out`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Episode id.
    pub episode_id: String,
    /// Scene id.
    pub scene_id: String,
    /// Generated-house seed.
    pub house_seed: u64,
    /// Every metric (`stop_called`, `d0_m`, `ne_m` = final geodesic distance, ...).
    #[serde(flatten)]
    pub metrics: EpisodeMetrics,
    /// Decisions whose reply did not parse (each consumed one idle step); 0 for primitive policies.
    #[serde(default)]
    pub invalid_decisions: u32,
    /// Why the first invalid reply did not parse (`decision N: <the parser's error>`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_invalid_reason: Option<String>,
    /// Grounding diagnostics of every valid decision (decision policies only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grounding: Option<GroundingDiagnostics>,
    /// Agent position (world, metres) after reset and after each primitive step (STOP repeats
    /// the last one).
    pub positions_m: Vec<[f32; 3]>,
    /// The dense reference locations nDTW was computed against (world, metres).
    pub reference_locations_m: Vec<[f32; 3]>,
}
