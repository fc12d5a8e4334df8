//! [`EpisodeMetrics`] and [`episode_metrics`]: the VLN-CE measures of one episode.

use serde::{Deserialize, Serialize};

use super::dtw::{dtw, euclidean, fast_dtw, NdtwMode};
use super::episode_trace::EpisodeTrace;
use super::metrics_config::MetricsConfig;
use crate::error::{EnvError, Result};

/// The metrics of one episode, as habitat-lab v0.1.7 and VLN-CE define them (CONVENTIONS §2).
/// Distances in metres; every value is finite.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Navigation error: geodesic distance to the goal at the end.
    pub ne_m: f64,
    /// Oracle success: the geodesic distance was below the success distance at some position
    /// after an action.
    pub os: bool,
    /// Success: STOP was called and the final geodesic distance is below the success distance
    /// (strict `<`; a timeout is a failure even inside it).
    pub success: bool,
    /// Success weighted by path length: `success · d0 / max(d0, TL)`.
    pub spl: f64,
    /// Normalized DTW: `exp(-DTW / (|R| · success_distance))`, euclidean 3-D, in `(0, 1]`.
    pub ndtw: f64,
    /// Success-weighted nDTW: `success · nDTW`.
    pub sdtw: f64,
    /// Trajectory length: sum of euclidean step displacements.
    pub tl_m: f64,
    /// Collision count (from the trace).
    pub collisions: u32,
    /// Primitive actions taken, STOP included.
    pub steps: u32,
    /// High-level decisions (from the trace).
    pub decisions: u32,
    /// Geodesic distance to the goal at reset (SPL's `d0`).
    pub d0_m: f64,
    /// Oracle navigation error: the smallest geodesic distance to the goal after an action.
    pub oracle_ne_m: f64,
    /// Whether the episode ended by STOP.
    pub stop_called: bool,
}

fn finite3(p: &[f32; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

fn f64x3(p: &[f32; 3]) -> [f64; 3] {
    p.map(f64::from)
}

/// Computes the metrics of one episode.
///
/// `geodesic_to_goal(p)` returns the geodesic distance in metres from world point `p` to the goal
/// (the caller snaps `p` to its navigation surface); it is called once per trace position. Errors
/// (never NaN/inf in the result): an invalid `cfg`; an empty trace or reference; a non-finite
/// position (naming its index); `stop_called` with fewer than two positions (reset + STOP); a
/// non-finite or negative geodesic value (naming the step index — an unreachable goal is an
/// episode-generation error, not a metric).
///
/// Conventions (VLN-CE's `habitat_extensions/measures.py`): oracle success, oracle navigation
/// error and the nDTW path use the positions after each action, not the reset position (VLN-CE
/// measures nothing at reset: a first FORWARD leaves the start out of the path, a first turn keeps
/// it as the position after the turn); positions are appended to the nDTW path only when they
/// differ from the previous one; DTW uses euclidean distance; and SPL is 1 when success, `d0 = 0` and `TL = 0`
/// (the limit of `d0 / max(d0, TL)` for an optimal zero-length path; habitat would divide 0 by 0).
///
/// ```
/// use gvln_env::metrics::{episode_metrics, EpisodeTrace, MetricsConfig};
/// // four 0.25 m steps towards a goal 1.5 m ahead, then STOP (which does not move)
/// let pos = [[0.0, 0.0, 0.0], [0.25, 0.0, 0.0], [0.5, 0.0, 0.0], [0.75, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
/// let goal = [1.5f32, 0.0, 0.0];
/// let geodesic = |p: [f32; 3]| (goal[0] - p[0]).hypot(goal[1] - p[1]); // open floor
/// let trace = EpisodeTrace {
///     positions_m: &pos,
///     stop_called: true,
///     collisions: 0,
///     decisions: 1,
///     reference_locations_m: &pos[1..5],
/// };
/// let m = episode_metrics(&trace, &geodesic, &MetricsConfig::default()).unwrap();
/// assert!(m.success && m.steps == 5);
/// assert!((m.spl - 1.0).abs() < 1e-9); // d0 = 1.5 >= path 1.0
/// assert_eq!(m.ndtw, 1.0); // the path (the positions after each action) is the reference
/// ```
pub fn episode_metrics(
    trace: &EpisodeTrace,
    geodesic_to_goal: &dyn Fn([f32; 3]) -> f32,
    cfg: &MetricsConfig,
) -> Result<EpisodeMetrics> {
    cfg.validate()?;
    let bad = |m: String| Err(EnvError::Invalid(format!("episode trace: {m}")));
    let pos = trace.positions_m;
    if pos.is_empty() {
        return bad("`positions_m` is empty (expected the position after reset first)".into());
    }
    if trace.reference_locations_m.is_empty() {
        return bad("`reference_locations_m` is empty".into());
    }
    if let Some(i) = pos.iter().position(|p| !finite3(p)) {
        return bad(format!("`positions_m[{i}]` = {:?} is not finite", pos[i]));
    }
    if let Some(i) = trace.reference_locations_m.iter().position(|p| !finite3(p)) {
        return bad(format!(
            "`reference_locations_m[{i}]` = {:?} is not finite",
            trace.reference_locations_m[i]
        ));
    }
    if trace.stop_called && pos.len() < 2 {
        return bad("`stop_called` but `positions_m` has no position after the STOP action".into());
    }
    let steps = u32::try_from(pos.len() - 1).map_err(|_| EnvError::Invalid("episode trace: too many steps".into()))?;
    let sd = f64::from(cfg.success_distance_m);

    let mut geo = Vec::with_capacity(pos.len());
    for (i, &p) in pos.iter().enumerate() {
        let g = geodesic_to_goal(p);
        if !(g.is_finite() && g >= 0.0) {
            return bad(format!(
                "geodesic_to_goal returned {g} at step {i} (position {p:?}); it must be finite and >= 0"
            ));
        }
        geo.push(f64::from(g));
    }
    // VLN-CE's oracle measures and its nDTW path update after every action and measure nothing at
    // reset, so the reset position counts only through the positions equal to it (after a turn or a
    // blocked step); a trace with no action keeps it so the values stay finite.
    let measured = if pos.len() > 1 { 1 } else { 0 };
    let d0 = geo[0];
    let ne = *geo.last().expect("non-empty");
    let oracle_ne = geo[measured..].iter().copied().fold(f64::INFINITY, f64::min);
    let os = geo[measured..].iter().any(|&g| g < sd);
    let success = trace.stop_called && ne < sd;

    let tl: f64 = pos.windows(2).map(|w| euclidean(&f64x3(&w[0]), &f64x3(&w[1]))).sum();
    let spl = match (success, d0.max(tl)) {
        (false, _) => 0.0,
        (true, den) if den > 0.0 => d0 / den,
        (true, _) => 1.0,
    };

    let mut path: Vec<[f64; 3]> = Vec::with_capacity(pos.len());
    let mut last: Option<[f32; 3]> = None;
    for p in &pos[measured..] {
        if last != Some(*p) {
            path.push(f64x3(p));
            last = Some(*p);
        }
    }
    let reference: Vec<[f64; 3]> = trace.reference_locations_m.iter().map(f64x3).collect();
    let dtw_m = match cfg.ndtw_mode {
        NdtwMode::Exact => dtw(&path, &reference, euclidean),
        NdtwMode::FastDtw => fast_dtw(&path, &reference, 1, euclidean),
    };
    if !dtw_m.is_finite() {
        return bad(format!("DTW distance {dtw_m} is not finite (coordinates too large?)"));
    }
    let ndtw = (-dtw_m / (reference.len() as f64 * sd)).exp();
    let sdtw = if success { ndtw } else { 0.0 };

    Ok(EpisodeMetrics {
        ne_m: ne,
        os,
        success,
        spl,
        ndtw,
        sdtw,
        tl_m: tl,
        collisions: trace.collisions,
        steps,
        decisions: trace.decisions,
        d0_m: d0,
        oracle_ne_m: oracle_ne,
        stop_called: trace.stop_called,
    })
}
