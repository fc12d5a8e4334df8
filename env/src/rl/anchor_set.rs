//! [`AnchorSet`]: GEAR anchors addressed by id, scored G outputs at a time in parallel with their
//! group-relative advantages — the engine behind `gvln/GearAnchors-v0` and `gvln.gear`.

use std::collections::HashMap;
use std::sync::Arc;

use rayon::prelude::*;

use crate::error::{EnvError, Result};
use crate::gear::{advantages, GearConfig, GroupSample};
use crate::protocol::MotionTolerances;
use crate::rl::{GearScore, GroundedEnv, GroundedEnvConfig, HouseCache, LiveAnchor, ObsSlot};

/// The scores of `N` groups of `G` outputs, row-major `[N, G]`.
#[derive(Clone, Debug)]
pub struct GroupScores {
    /// Outputs per group.
    pub group_size: usize,
    /// R_t of every output.
    pub rewards: Vec<f64>,
    /// Every output's breakdown (and parse error).
    pub scores: Vec<GearScore>,
    /// A_i of every output ([`crate::gear::advantages`] with G = `group_size`).
    pub advantages: Vec<f64>,
}

/// A set of anchors with the GEAR constants they are scored under.
#[derive(Clone, Debug)]
pub struct AnchorSet {
    anchors: Vec<LiveAnchor>,
    by_id: HashMap<String, usize>,
    gear: GearConfig,
    tolerances: MotionTolerances,
}

/// How many decisions per requested anchor [`AnchorSet::from_live`] may pass before it gives up
/// (about one state in five fails the retention rule).
pub const MAX_LIVE_DECISIONS_PER_ANCHOR: usize = 20;

impl AnchorSet {
    /// A set over `anchors` (ids must be unique).
    pub fn new(anchors: Vec<LiveAnchor>, gear: GearConfig, tolerances: MotionTolerances) -> Result<Self> {
        gear.validate()?;
        let mut by_id = HashMap::with_capacity(anchors.len());
        for (i, a) in anchors.iter().enumerate() {
            if by_id.insert(a.id.clone(), i).is_some() {
                return Err(EnvError::Invalid(format!("anchor id {:?} appears twice", a.id)));
            }
        }
        Ok(AnchorSet {
            anchors,
            by_id,
            gear,
            tolerances,
        })
    }

    /// `count` anchors at live closed-loop states: `num_envs` grounded envs (ids `0..num_envs`,
    /// reset with `seed`) each follow the pixel oracle's gold decisions, and every decision state
    /// they pass that GEAR retains ([`LiveAnchor::retained`]: a target-bearing gold needs its cell
    /// valid with Q ≥ 0.80, as for the data engine's GEAR set) is an anchor (episodes restart when
    /// one ends). Anchors are ordered env by env, decision by decision, so the set depends only on
    /// the arguments (runs on the current rayon pool; the thread count changes nothing). Errors if
    /// an env passes [`MAX_LIVE_DECISIONS_PER_ANCHOR`] times its share of decisions without
    /// collecting it.
    pub fn from_live(cfg: &GroundedEnvConfig, count: usize, num_envs: usize, seed: u64) -> Result<Self> {
        if count == 0 || num_envs == 0 {
            return Err(EnvError::Config {
                field: if count == 0 { "count" } else { "num_envs" }.into(),
                reason: "must be >= 1".into(),
            });
        }
        let cache = Arc::new(HouseCache::new(cfg.nav.house_cache_size.saturating_mul(num_envs)));
        let per_env = count.div_ceil(num_envs);
        let runs: Vec<Vec<LiveAnchor>> = (0..num_envs as u64)
            .into_par_iter()
            .map(|j| -> Result<Vec<LiveAnchor>> {
                let mut env = GroundedEnv::with_shared(cfg.clone(), j, cache.clone())?;
                let spec = crate::rl::BatchEnv::batch_obs_spec(&env);
                let (mut rgb, mut depth, mut tokens) = (
                    vec![0u8; spec.rgb_len()],
                    vec![0f32; spec.depth_len()],
                    vec![0i64; spec.tokens],
                );
                macro_rules! slot {
                    () => {
                        ObsSlot {
                            rgb: &mut rgb,
                            depth_m: &mut depth,
                            tokens: &mut tokens,
                            goal: &mut [],
                        }
                    };
                }
                env.reset(Some(seed), slot!())?;
                let mut out = Vec::with_capacity(per_env);
                let budget = per_env.saturating_mul(MAX_LIVE_DECISIONS_PER_ANCHOR);
                let mut decisions = 0usize;
                while out.len() < per_env {
                    if decisions == budget {
                        return Err(EnvError::Invalid(format!(
                            "env {j}: only {} of {per_env} live states in {budget} decisions satisfy GEAR's retention rule (a target-bearing gold cell valid with Q >= {})",
                            out.len(),
                            cfg.gear.retain_q_min
                        )));
                    }
                    decisions += 1;
                    let a = env.anchor_here()?.clone();
                    let text = a.gold.as_ref().expect("live anchors have a gold decision").to_text();
                    if a.retained(&cfg.gear) {
                        out.push(a);
                    }
                    let r = env.step(&text, slot!())?;
                    if r.terminated || r.truncated {
                        env.reset(None, slot!())?;
                    }
                }
                // Ids are unique per env; several envs may pass the same episode.
                for a in &mut out {
                    a.id = format!("env{j}.{}", a.id);
                }
                Ok(out)
            })
            .collect::<Result<_>>()?;
        let mut anchors: Vec<LiveAnchor> = runs.into_iter().flatten().collect();
        anchors.truncate(count);
        AnchorSet::new(anchors, cfg.gear.clone(), cfg.motion_tolerances)
    }

    /// Every anchor of the GEAR set at `dir` (a directory with `manifest.json`, or an export whose
    /// `gear/` subdirectory is one), in file order, scored under `gear` and `tolerances`.
    pub fn open(dir: &std::path::Path, gear: GearConfig, tolerances: MotionTolerances) -> Result<Self> {
        let dir = if dir.join("manifest.json").exists() || !dir.join("gear").join("manifest.json").exists() {
            dir.to_path_buf()
        } else {
            dir.join("gear")
        };
        let set = crate::gear::GearSet::open(&dir)?;
        let ids: Vec<String> = set.ids().map(str::to_string).collect();
        let anchors = ids
            .par_iter()
            .map(|id| LiveAnchor::from_gear_set(&set, id))
            .collect::<Result<Vec<_>>>()?;
        AnchorSet::new(anchors, gear, tolerances)
    }

    /// Write the set as a GEAR set at `dir` ([`crate::gear::GearSetWriter`], with each anchor's
    /// instance categories and context images; meta: `instruction`, `subtasks`, `history`,
    /// `gold_text`), so it can be reopened with [`AnchorSet::open`].
    pub fn save(&self, dir: &std::path::Path) -> Result<crate::gear::GearSetSummary> {
        let mut w = crate::gear::GearSetWriter::create(dir)?;
        for a in &self.anchors {
            let cats: std::collections::BTreeMap<u16, String> = a
                .categories
                .iter()
                .enumerate()
                .filter_map(|(i, c)| c.clone().map(|c| (i as u16, c)))
                .collect();
            let meta = serde_json::json!({
                "instruction": a.instruction,
                "subtasks": a.subtasks,
                "history": a.history,
                "gold_text": a.gold.as_ref().map(|g| g.to_text()),
            });
            let context: Vec<&[u8]> = a.context_images().iter().map(|c| c.as_slice()).collect();
            w.push_with_context(&a.anchor, &a.map, &a.id, meta, &cats, &context)?;
        }
        w.finish()
    }

    /// Number of anchors.
    pub fn len(&self) -> usize {
        self.anchors.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.anchors.is_empty()
    }

    /// The anchors, in order.
    pub fn anchors(&self) -> &[LiveAnchor] {
        &self.anchors
    }

    /// The GEAR constants.
    pub fn gear_config(&self) -> &GearConfig {
        &self.gear
    }

    /// The motion-check tolerances.
    pub fn tolerances(&self) -> &MotionTolerances {
        &self.tolerances
    }

    /// Index of the anchor with id `id`.
    pub fn find(&self, id: &str) -> Option<usize> {
        self.by_id.get(id).copied()
    }

    /// Anchor `i`, or an error naming the range.
    pub fn get(&self, i: usize) -> Result<&LiveAnchor> {
        self.anchors.get(i).ok_or_else(|| {
            EnvError::Invalid(format!(
                "anchor index {i} out of range (the set has {})",
                self.anchors.len()
            ))
        })
    }

    /// Score one output at anchor `i`.
    pub fn score(&self, i: usize, text: &str) -> Result<GearScore> {
        Ok(self.get(i)?.score(text, &self.gear, &self.tolerances))
    }

    /// Score `completions[k]` (G >= 2 outputs each, the same G for every group) at anchor
    /// `indices[k]`, in parallel on the current rayon pool, and compute the group-relative
    /// advantages with the set's ε_A, τ_var and w_wrong.
    pub fn score_groups(&self, indices: &[usize], completions: &[Vec<String>]) -> Result<GroupScores> {
        if indices.len() != completions.len() {
            return Err(EnvError::Invalid(format!(
                "{} anchors but {} groups of completions",
                indices.len(),
                completions.len()
            )));
        }
        let g = completions.first().map_or(0, |c| c.len());
        // one completion has no group to be relative to: its advantage would be 0 whatever it
        // scored (gear::advantages refuses group_size 1 for the same reason)
        if g < 2 {
            return Err(EnvError::Invalid(format!(
                "every group needs at least 2 completions (G >= 2: GEAR's advantages compare a group's outputs), group 0 has {g}"
            )));
        }
        if let Some(k) = completions.iter().position(|c| c.len() != g) {
            return Err(EnvError::Invalid(format!(
                "group {k} has {} completions, group 0 has {g}: every group needs the same G",
                completions[k].len()
            )));
        }
        for &i in indices {
            self.get(i)?;
        }
        let scores: Vec<GearScore> = indices
            .par_iter()
            .zip(completions.par_iter())
            .flat_map_iter(|(&i, group)| {
                let a = &self.anchors[i];
                group.iter().map(move |t| a.score(t, &self.gear, &self.tolerances))
            })
            .collect();
        let rewards: Vec<f64> = scores.iter().map(|s| s.breakdown.total).collect();
        let advantages = group_advantages(&scores, g, &self.gear)?;
        Ok(GroupScores {
            group_size: g,
            rewards,
            scores,
            advantages,
        })
    }
}

/// [`crate::gear::advantages`] over scored outputs in consecutive groups of `g` (valid = parsed,
/// correct = D_t), with `cfg`'s ε_A, τ_var and w_wrong.
pub fn group_advantages(scores: &[GearScore], g: usize, cfg: &GearConfig) -> Result<Vec<f64>> {
    let samples: Vec<GroupSample> = scores
        .iter()
        .map(|s| GroupSample {
            reward: s.breakdown.total,
            valid: !s.breakdown.invalid,
            correct: s.breakdown.decision_correct,
        })
        .collect();
    let cfg = GearConfig {
        group_size: g,
        ..cfg.clone()
    };
    advantages(&samples, &cfg)
}
