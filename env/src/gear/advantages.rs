//! Group-relative advantages and the sampled-token KL proxy (appendix "Group-Relative Optimization Details").

use super::GearConfig;
use crate::{EnvError, Result};

/// One sampled output as the advantage computation sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupSample {
    /// Its scalar reward R_t.
    pub reward: f64,
    /// It was a valid output.
    pub valid: bool,
    /// Its decision was correct (D_t).
    pub correct: bool,
}

/// The group weight w_x: 0 when every output is invalid or σ < τ_var; w_wrong when no decision is correct;
/// 1 otherwise.
pub fn group_weight(group: &[GroupSample], sigma: f64, cfg: &GearConfig) -> f64 {
    if group.iter().all(|s| !s.valid) || sigma < cfg.tau_var {
        0.0
    } else if !group.iter().any(|s| s.correct) {
        cfg.w_wrong
    } else {
        1.0
    }
}

/// A_i = w_x·(r_i − r̄_x)/max(σ_x, ε_A) for consecutive groups of `cfg.group_size` samples (σ is the
/// population standard deviation). Errors when the sample count is not a multiple of G or a reward is not
/// finite.
pub fn advantages(samples: &[GroupSample], cfg: &GearConfig) -> Result<Vec<f64>> {
    let g = cfg.group_size;
    if g == 0 || !samples.len().is_multiple_of(g) {
        return Err(EnvError::Invalid(format!(
            "advantages: {} samples is not a whole number of groups of G = {g}",
            samples.len()
        )));
    }
    if let Some(i) = samples.iter().position(|s| !s.reward.is_finite()) {
        return Err(EnvError::Invalid(format!(
            "advantages: reward {i} is {}",
            samples[i].reward
        )));
    }
    let mut out = Vec::with_capacity(samples.len());
    for group in samples.chunks(g) {
        let n = group.len() as f64;
        let mean = group.iter().map(|s| s.reward).sum::<f64>() / n;
        let sigma = (group.iter().map(|s| (s.reward - mean).powi(2)).sum::<f64>() / n).sqrt();
        let w = group_weight(group, sigma, cfg);
        out.extend(group.iter().map(|s| w * (s.reward - mean) / sigma.max(cfg.eps_a)));
    }
    Ok(out)
}

/// The sampled-token KL proxy exp(Δ) − Δ − 1, Δ = log π_SFT − log π_θ of the sampled token.
pub fn kl_proxy(delta: f64) -> f64 {
    delta.exp() - delta - 1.0
}
