//! [`MetricsConfig`]: the thresholds and DTW variant of the VLN-CE metrics.

use serde::{Deserialize, Serialize};

use super::dtw::NdtwMode;
use crate::error::{EnvError, Result};

/// Metric settings (CONVENTIONS §2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsConfig {
    /// Success / oracle-success threshold on the geodesic distance to the goal, and the nDTW
    /// normalizer `d_th` (VLN-CE `SUCCESS_DISTANCE`), metres. Default 3.0.
    pub success_distance_m: f32,
    /// Exact DTW (default) or VLN-CE's FastDTW (radius 1).
    pub ndtw_mode: NdtwMode,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            success_distance_m: 3.0,
            ndtw_mode: NdtwMode::Exact,
        }
    }
}

impl MetricsConfig {
    /// Errors unless `success_distance_m` is finite and positive.
    pub fn validate(&self) -> Result<()> {
        if !(self.success_distance_m.is_finite() && self.success_distance_m > 0.0) {
            return Err(EnvError::Config {
                field: "metrics.success_distance_m".into(),
                reason: format!("= {} must be finite and > 0", self.success_distance_m),
            });
        }
        Ok(())
    }
}
