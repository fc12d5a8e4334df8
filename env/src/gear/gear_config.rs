//! Every GEAR constant (paper appendix "Detailed GEAR Reward Definitions" and "Group-Relative
//! Optimization Details"); `Default` is the paper's values.

use serde::{Deserialize, Serialize};

use crate::{EnvError, Result};

/// GEAR constants. Distances in metres; weights and rewards dimensionless.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GearConfig {
    /// η_d: minimum executed distance `d_a(p)` of a score-valid endpoint (m).
    pub eta_d_m: f64,
    /// η_s: minimum forward route progress `Δs(p)` (m).
    pub eta_s_m: f64,
    /// η⊥: maximum lateral route distance before κ scaling (m).
    pub eta_perp_m: f64,
    /// η_h: maximum |height residual| from the support surface (m).
    pub eta_h_m: f64,
    /// The distance divisor of κ_t = clip(d*/divisor, κ_min, κ_max) (m).
    pub kappa_divisor_m: f64,
    /// Lower clip of κ_t.
    pub kappa_min: f64,
    /// Upper clip of κ_t.
    pub kappa_max: f64,
    /// Weight λ_r of the lateral term of Q.
    pub w_lateral: f64,
    /// Weight λ_p of the progress term of Q.
    pub w_progress: f64,
    /// Weight λ_e of the endpoint term of Q.
    pub w_endpoint: f64,
    /// σ_r / κ_t: the lateral width factor (σ_r = factor·κ_t, m).
    pub sigma_lateral_per_kappa_m: f64,
    /// σ_p: the progress width (m, not κ-scaled).
    pub sigma_progress_m: f64,
    /// σ_e / κ_t: the endpoint width factor (σ_e = factor·κ_t, m).
    pub sigma_endpoint_per_kappa_m: f64,
    /// R_act when the action (and, for TURN, the direction) matches the annotation.
    pub act_match: f64,
    /// R_act for a gold TURN answered with a TURN of the wrong direction.
    pub act_turn_wrong_direction: f64,
    /// R_act for a gold TURN answered with a MOVE whose target lies in the outer quarter Q_d̄ of the front
    /// panel on the turn's side.
    pub act_move_in_turn_quarter: f64,
    /// R_act for the other MOVE/TURN family swaps (gold MOVE → TURN, gold TURN → MOVE outside Q_d̄).
    pub act_family_swap: f64,
    /// R_act otherwise (premature STOP, any wrong answer to a gold STOP).
    pub act_other: f64,
    /// Minimum cell quality Q_{t,j} for V_{t,j} = 1.
    pub cell_q_min: f64,
    /// Minimum gold-cell quality to retain a target-bearing anchor.
    pub retain_q_min: f64,
    /// Minimum predicted-target quality for T_t = 1.
    pub grounding_target_q_min: f64,
    /// The grounding bonus B_grd.
    pub grounding_bonus: f64,
    /// The grounding penalty P_grd.
    pub grounding_penalty: f64,
    /// P_motion.
    pub motion_penalty: f64,
    /// P_stop.
    pub stop_penalty: f64,
    /// ρ_cross threshold at and above which the reward is overridden to −1.
    pub cross_copy_threshold: f64,
    /// The fixed reward of H_t before subtracting P_grd.
    pub h_reward: f64,
    /// R̃_t weights `[act, task, goal]` for a gold MOVE.
    pub move_weights: [f64; 3],
    /// R̃_t weights `[act, task, goal]` for a target-bearing gold TURN.
    pub turn_target_weights: [f64; 3],
    /// R̃_t weights `[act, task]` for a target-free gold TURN or a gold STOP.
    pub plain_weights: [f64; 2],
    /// The final clip range `[lo, hi]` of R_t.
    pub reward_clip: [f64; 2],
    /// G: sampled outputs per anchor.
    pub group_size: usize,
    /// ε_A: the advantage standard-deviation floor.
    pub eps_a: f64,
    /// τ_var: groups with σ below this get weight 0.
    pub tau_var: f64,
    /// w_wrong: weight of a group with variation but no correct decision.
    pub w_wrong: f64,
}

impl Default for GearConfig {
    fn default() -> Self {
        Self {
            eta_d_m: 0.30,
            eta_s_m: 0.30,
            eta_perp_m: 1.50,
            eta_h_m: 0.75,
            kappa_divisor_m: 2.0,
            kappa_min: 0.33,
            kappa_max: 1.0,
            w_lateral: 0.25,
            w_progress: 0.35,
            w_endpoint: 0.40,
            sigma_lateral_per_kappa_m: 0.50,
            sigma_progress_m: 0.75,
            sigma_endpoint_per_kappa_m: 1.00,
            act_match: 1.0,
            act_turn_wrong_direction: -0.5,
            act_move_in_turn_quarter: -0.75,
            act_family_swap: -0.9,
            act_other: -1.0,
            cell_q_min: 0.25,
            retain_q_min: 0.80,
            grounding_target_q_min: 0.50,
            grounding_bonus: 0.10,
            grounding_penalty: 0.10,
            motion_penalty: 0.05,
            stop_penalty: 0.50,
            cross_copy_threshold: 0.85,
            h_reward: -0.50,
            move_weights: [0.30, 0.20, 0.50],
            turn_target_weights: [0.65, 0.20, 0.15],
            plain_weights: [0.80, 0.20],
            reward_clip: [-1.0, 1.1],
            group_size: 8,
            eps_a: 0.05,
            tau_var: 0.02,
            w_wrong: 0.40,
        }
    }
}

impl GearConfig {
    /// Checks every constant: finite, widths and ε_A positive, thresholds in range; names the bad field.
    pub fn validate(&self) -> Result<()> {
        let fields = [
            ("eta_d_m", self.eta_d_m),
            ("eta_s_m", self.eta_s_m),
            ("eta_perp_m", self.eta_perp_m),
            ("eta_h_m", self.eta_h_m),
            ("kappa_divisor_m", self.kappa_divisor_m),
            ("kappa_min", self.kappa_min),
            ("kappa_max", self.kappa_max),
            ("w_lateral", self.w_lateral),
            ("w_progress", self.w_progress),
            ("w_endpoint", self.w_endpoint),
            ("sigma_lateral_per_kappa_m", self.sigma_lateral_per_kappa_m),
            ("sigma_progress_m", self.sigma_progress_m),
            ("sigma_endpoint_per_kappa_m", self.sigma_endpoint_per_kappa_m),
            ("act_match", self.act_match),
            ("act_turn_wrong_direction", self.act_turn_wrong_direction),
            ("act_move_in_turn_quarter", self.act_move_in_turn_quarter),
            ("act_family_swap", self.act_family_swap),
            ("act_other", self.act_other),
            ("cell_q_min", self.cell_q_min),
            ("retain_q_min", self.retain_q_min),
            ("grounding_target_q_min", self.grounding_target_q_min),
            ("grounding_bonus", self.grounding_bonus),
            ("grounding_penalty", self.grounding_penalty),
            ("motion_penalty", self.motion_penalty),
            ("stop_penalty", self.stop_penalty),
            ("cross_copy_threshold", self.cross_copy_threshold),
            ("h_reward", self.h_reward),
            ("eps_a", self.eps_a),
            ("tau_var", self.tau_var),
            ("w_wrong", self.w_wrong),
        ];
        let arrays = [
            ("move_weights", &self.move_weights[..]),
            ("turn_target_weights", &self.turn_target_weights[..]),
            ("plain_weights", &self.plain_weights[..]),
            ("reward_clip", &self.reward_clip[..]),
        ];
        for (name, a) in arrays {
            if a.iter().any(|v| !v.is_finite()) {
                return Err(EnvError::Invalid(format!(
                    "gear config: {name} = {a:?} has a non-finite entry"
                )));
            }
        }
        if self.reward_clip[0] > self.reward_clip[1] {
            return Err(EnvError::Invalid(format!(
                "gear config: reward_clip = {:?} has lo > hi",
                self.reward_clip
            )));
        }
        for (name, v) in fields {
            if !v.is_finite() {
                return Err(EnvError::Invalid(format!("gear config: {name} = {v} is not finite")));
            }
        }
        let positive = [
            ("kappa_divisor_m", self.kappa_divisor_m),
            ("kappa_min", self.kappa_min),
            ("sigma_lateral_per_kappa_m", self.sigma_lateral_per_kappa_m),
            ("sigma_progress_m", self.sigma_progress_m),
            ("sigma_endpoint_per_kappa_m", self.sigma_endpoint_per_kappa_m),
            ("eps_a", self.eps_a),
        ];
        for (name, v) in positive {
            if v <= 0.0 {
                return Err(EnvError::Invalid(format!("gear config: {name} = {v} must be > 0")));
            }
        }
        let non_negative = [
            ("eta_d_m", self.eta_d_m),
            ("eta_perp_m", self.eta_perp_m),
            ("eta_h_m", self.eta_h_m),
            ("w_lateral", self.w_lateral),
            ("w_progress", self.w_progress),
            ("w_endpoint", self.w_endpoint),
            ("grounding_bonus", self.grounding_bonus),
            ("grounding_penalty", self.grounding_penalty),
            ("motion_penalty", self.motion_penalty),
            ("stop_penalty", self.stop_penalty),
            ("tau_var", self.tau_var),
        ];
        for (name, v) in non_negative {
            if v < 0.0 {
                return Err(EnvError::Invalid(format!("gear config: {name} = {v} must be >= 0")));
            }
        }
        // "R_act < 1" in P_grd means "not the matching case": the match must be the strict maximum.
        for (name, v) in [
            ("act_turn_wrong_direction", self.act_turn_wrong_direction),
            ("act_move_in_turn_quarter", self.act_move_in_turn_quarter),
            ("act_family_swap", self.act_family_swap),
            ("act_other", self.act_other),
        ] {
            if v >= self.act_match {
                return Err(EnvError::Invalid(format!(
                    "gear config: {name} = {v} must be below act_match = {} (the matching action scores highest)",
                    self.act_match
                )));
            }
        }
        let w_sum = self.w_lateral + self.w_progress + self.w_endpoint;
        if w_sum > 1.0 + 1e-12 {
            return Err(EnvError::Invalid(format!(
                "gear config: Q weights w_lateral + w_progress + w_endpoint = {w_sum} exceed 1 (Q must fit [0, 1])"
            )));
        }
        if self.kappa_max < self.kappa_min {
            return Err(EnvError::Invalid(format!(
                "gear config: kappa_max = {} is below kappa_min = {}",
                self.kappa_max, self.kappa_min
            )));
        }
        let unit = [
            ("cell_q_min", self.cell_q_min),
            ("retain_q_min", self.retain_q_min),
            ("grounding_target_q_min", self.grounding_target_q_min),
            ("cross_copy_threshold", self.cross_copy_threshold),
            ("w_wrong", self.w_wrong),
        ];
        for (name, v) in unit {
            if !(0.0..=1.0).contains(&v) {
                return Err(EnvError::Invalid(format!(
                    "gear config: {name} = {v} must be in [0, 1]"
                )));
            }
        }
        if self.group_size < 2 {
            return Err(EnvError::Invalid(format!(
                "gear config: group_size = {} must be >= 2 (a group needs a spread)",
                self.group_size
            )));
        }
        Ok(())
    }
}
