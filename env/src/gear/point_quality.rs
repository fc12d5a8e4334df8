//! The per-point quantities of one candidate endpoint and Q_t(p) (appendix Eqs. for κ_t, V_score, Q_t).

use super::GearConfig;

/// The geometry of one candidate endpoint P_t(p) relative to the anchor, all in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointGeometry {
    /// V_nav(p): the endpoint is close enough to the reconstructed connected support surface.
    pub v_nav: bool,
    /// p ∈ F_t: in the front panel (gold MOVE) or anywhere in the stitched view (target-bearing TURN).
    pub in_score_region: bool,
    /// d_a(p) = ‖P_t(p) − P_t^a‖.
    pub d_a_m: f64,
    /// s(p): route arc length of the endpoint's projection.
    pub s_m: f64,
    /// s_t^a: the agent's route arc length.
    pub s_agent_m: f64,
    /// s_t^*: route arc length of the annotated endpoint P_t^*.
    pub s_star_m: f64,
    /// d⊥(p): lateral distance from the reference route.
    pub d_perp_m: f64,
    /// d_e(p) = ‖P_t(p) − P_t^*‖.
    pub d_e_m: f64,
    /// Δh(p): height residual of the endpoint above the local support surface.
    pub dh_m: f64,
}

/// The score of one point: V_score(p), Q_t(p) (0 when invalid) and V_nav(p).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointScore {
    /// V_score(p).
    pub v_score: bool,
    /// Q_t(p); 0 for an invalid point.
    pub q: f64,
    /// V_nav(p), kept separately for the cell-level physical indicator.
    pub v_nav: bool,
}

impl PointScore {
    /// The score of a point with no valid endpoint (no depth, sky, out of range): all false, Q = 0.
    pub const INVALID: PointScore = PointScore {
        v_score: false,
        q: 0.0,
        v_nav: false,
    };
}

/// κ_t = clip(d_t^*/2.0, 0.33, 1.0), the near-target tightening factor; `d_star_m` = ‖P_t^* − P_t^a‖.
pub fn kappa(d_star_m: f64, cfg: &GearConfig) -> f64 {
    (d_star_m / cfg.kappa_divisor_m).clamp(cfg.kappa_min, cfg.kappa_max)
}

/// V_score(p) (the score-validity indicator) for the anchor's κ_t.
pub fn v_score(g: &PointGeometry, kappa_t: f64, cfg: &GearConfig) -> bool {
    g.v_nav
        && g.in_score_region
        && g.d_a_m >= cfg.eta_d_m
        && g.s_m - g.s_agent_m >= cfg.eta_s_m
        && g.d_perp_m <= kappa_t * cfg.eta_perp_m
        && g.dh_m.abs() <= cfg.eta_h_m
}

/// The unconditional Q formula: 0.25·exp(−d⊥²/2(0.5κ)²) + 0.35·exp(−(s−s*)²/2·0.75²) + 0.40·exp(−d_e²/2κ²).
pub fn q_formula(g: &PointGeometry, kappa_t: f64, cfg: &GearConfig) -> f64 {
    let gauss = |x: f64, sigma: f64| (-(x * x) / (2.0 * sigma * sigma)).exp();
    cfg.w_lateral * gauss(g.d_perp_m, cfg.sigma_lateral_per_kappa_m * kappa_t)
        + cfg.w_progress * gauss(g.s_m - g.s_star_m, cfg.sigma_progress_m)
        + cfg.w_endpoint * gauss(g.d_e_m, cfg.sigma_endpoint_per_kappa_m * kappa_t)
}

/// V_score(p), Q_t(p) (0 for an invalid point, as the appendix defines) and V_nav(p).
pub fn score_point(g: &PointGeometry, kappa_t: f64, cfg: &GearConfig) -> PointScore {
    let valid = v_score(g, kappa_t, cfg);
    PointScore {
        v_score: valid,
        q: if valid { q_formula(g, kappa_t, cfg) } else { 0.0 },
        v_nav: g.v_nav,
    }
}
