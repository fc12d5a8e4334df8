//! VLN-CE metrics as habitat-lab v0.1.7 and VLN-CE implement them (CONVENTIONS §2): NE, OS, SR,
//! SPL, nDTW, SDTW, TL, steps, collisions, plus decisions.
//!
//! Pure functions with no simulator dependency: the caller passes a geodesic-to-goal function and
//! an [`EpisodeTrace`] (world frame). Summary of the definitions:
//! * **NE** geodesic distance to the goal at the end; **oracle NE** its minimum along the path.
//! * **OS** the geodesic distance was ever `< success_distance_m` (3.0 m), STOP not required.
//! * **SR** STOP called and final geodesic `< 3.0` (a timeout fails even inside 3 m).
//! * **SPL** `success · d0 / max(d0, p)`, `d0` = geodesic at reset, `p` = **euclidean** path length.
//! * **TL** euclidean path length. **steps** primitive actions, STOP included.
//! * **nDTW** `exp(-DTW / (|R| · 3.0))`, euclidean 3-D, agent positions deduplicated when
//!   consecutive ones are equal, `R` the dense ground truth; exact DTW by default,
//!   [`NdtwMode::FastDtw`] reproduces VLN-CE's FastDTW (radius 1), which can only overestimate DTW
//!   (so its nDTW is ≤ the exact one; they agree on short paths). **SDTW** `success · nDTW`.
//!   Note: VLN-CE itself defaults to FastDTW; pick [`NdtwMode::FastDtw`] to compare with its tables.

mod dtw;
mod episode_metrics;
mod episode_trace;
mod metrics_config;
mod summary;

pub use dtw::{dtw, euclidean, fast_dtw, NdtwMode};
pub use episode_metrics::{episode_metrics, EpisodeMetrics};
pub use episode_trace::EpisodeTrace;
pub use metrics_config::MetricsConfig;
pub use summary::{summarize, Summary, SUMMARY_JSON_KEYS};

#[cfg(test)]
mod tests;
