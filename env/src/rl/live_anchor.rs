//! [`LiveAnchor`]: one GEAR anchor ready for scoring — the [`Anchor`], its [`GoalMap`], the
//! instance categories behind C_t's masks, and what the prompt of that decision shows — taken at a
//! live closed-loop state or loaded from a GEAR set.

use std::sync::Arc;

use serde::Serialize;

use gvln_scenes::Scene;

use crate::error::{EnvError, Result};
use crate::gear::{score_decision, Anchor, GearConfig, GearSet, GoalMap, RewardAnchor, RewardBreakdown};
use crate::protocol::{build_messages, parse_decision, ChatMessage, Decision, MotionTolerances, PromptInput, RgbImage};

/// Why an output got R_invalid: the protocol error's stable code and its message.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct InvalidReason {
    /// [`crate::protocol::ProtocolError::code`], e.g. `missing_think`.
    pub code: String,
    /// The error message (names the first violation).
    pub message: String,
}

/// One scored output.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GearScore {
    /// Every reward term (`total` is R_t; −1 = R_invalid for a malformed output).
    pub breakdown: RewardBreakdown,
    /// Set when the output failed the strict parser.
    pub invalid_reason: Option<InvalidReason>,
    /// Whether GEAR would train on the anchor scored ([`LiveAnchor::retained`]); `None` when it
    /// was not built (a malformed output in `gvln/Grounded-v0`, which does not build the state's
    /// map). A closed loop reaches states the retention rule drops; mask their rewards to train as
    /// the paper does.
    pub anchor_retained: Option<bool>,
}

/// The category of every instance id of a scene (`[id]`, `None` for background / no object).
pub fn instance_categories(scene: &Scene) -> Arc<Vec<Option<String>>> {
    let lut = scene.instance_lookup();
    Arc::new(
        lut.iter()
            .map(|&k| (k > 0).then(|| scene.objects[k as usize - 1].category.clone()))
            .collect(),
    )
}

/// A GEAR anchor with everything scoring and prompting need.
#[derive(Clone, Debug)]
pub struct LiveAnchor {
    /// Stable id (`[A-Za-z0-9_.-]`): `"env{j}.ep{episode_id}.d{decision_index}"` for live anchors.
    pub id: String,
    /// The anchor (observation, rig, pose, route, gold annotations).
    pub anchor: Anchor,
    /// Its goal reward map (all cells invalid when the gold action has no target or the map could
    /// not be built: see `map_note`).
    pub map: GoalMap,
    /// Why the map is empty, when it is for a reason other than a target-less gold action.
    pub map_note: Option<String>,
    /// The gold decision (from the pixel oracle; `None` for anchors read from a GEAR set, which
    /// store only the gold action and subtask).
    pub gold: Option<Decision>,
    /// Category of each instance id (C_t's masks).
    pub categories: Arc<Vec<Option<String>>>,
    /// The episode's instruction (`None` for anchors read from a GEAR set: their prompts are in
    /// the export's `gear_prompts.jsonl`).
    pub instruction: Option<String>,
    /// The instruction's subtasks.
    pub subtasks: Vec<String>,
    /// Up to 3 previous valid outputs (full text), oldest first: the prompt's history.
    pub history: Vec<String>,
    /// Up to 3 stitched RGB images of earlier decision steps (each the size of `anchor.obs.rgb`),
    /// oldest first: the prompt's context images. Set with [`LiveAnchor::with_context_images`].
    context_images: Vec<Arc<Vec<u8>>>,
    reward_anchor: RewardAnchor,
}

impl LiveAnchor {
    /// Whether GEAR would train on this anchor (paper: a target-bearing anchor is retained only when
    /// its annotated cell has V = 1 and Q ≥ 0.80, `cfg.retain_q_min`): always for a gold action
    /// without a pixel goal, else when the map was built and retains the gold target's cell.
    pub fn retained(&self, cfg: &GearConfig) -> bool {
        match self.anchor.gold_action.target() {
            None => true,
            Some(t) => self.map_note.is_none() && self.map.retains(t.point, cfg),
        }
    }

    /// Anchor `id` of a GEAR set on disk ([`GearSet`]): its stored observation, goal map and
    /// instance categories.
    pub fn from_gear_set(set: &GearSet, id: &str) -> Result<Self> {
        let r = set.record(id)?;
        let anchor = set.anchor(id)?;
        let map = set.goal_map(id)?;
        let max = r.instance_categories.keys().copied().max().unwrap_or(0) as usize;
        let mut cats = vec![None; max + 1];
        for (k, v) in &r.instance_categories {
            cats[*k as usize] = Some(v.clone());
        }
        let reward_anchor = anchor.reward_anchor();
        // Sets written by `AnchorSet::save` keep the prompt parts in `meta`.
        let meta = &r.meta;
        let strings = |k: &str| -> Vec<String> {
            meta.get(k)
                .and_then(|v| v.as_array())
                .map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
                .unwrap_or_default()
        };
        let gold = meta
            .get("gold_text")
            .and_then(|v| v.as_str())
            .and_then(|t| crate::protocol::parse_decision(t).ok());
        LiveAnchor {
            id: id.to_string(),
            anchor,
            map,
            map_note: None,
            gold,
            categories: Arc::new(cats),
            instruction: meta.get("instruction").and_then(|v| v.as_str()).map(str::to_string),
            subtasks: strings("subtasks"),
            history: strings("history"),
            context_images: Vec::new(),
            reward_anchor,
        }
        .with_context_images(set.context_images(id)?.into_iter().map(Arc::new).collect())
    }

    /// Assemble an anchor; builds the goal map when the gold action has a target (a gold pixel
    /// without valid depth leaves the map empty and says why in `map_note`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        id: String,
        anchor: Anchor,
        gold: Option<Decision>,
        categories: Arc<Vec<Option<String>>>,
        instruction: Option<String>,
        subtasks: Vec<String>,
        history: Vec<String>,
        cfg: &GearConfig,
    ) -> Result<Self> {
        Self::with_support(
            id,
            anchor,
            gold,
            categories,
            instruction,
            subtasks,
            history,
            cfg,
            &crate::gear::SupportParams::default(),
        )
    }

    /// [`LiveAnchor::new`] with the goal map's support surface built with `support` (a
    /// multi-storey state passes [`crate::gear::SupportParams::stairs_for_rig`]).
    #[allow(clippy::too_many_arguments)]
    pub fn with_support(
        id: String,
        anchor: Anchor,
        gold: Option<Decision>,
        categories: Arc<Vec<Option<String>>>,
        instruction: Option<String>,
        subtasks: Vec<String>,
        history: Vec<String>,
        cfg: &GearConfig,
        support: &crate::gear::SupportParams,
    ) -> Result<Self> {
        let empty = || GoalMap::build(cfg, |_, _| crate::gear::PointScore::INVALID);
        let (map, map_note) = if anchor.gold_action.target().is_some() {
            match anchor.goal_map(cfg, support) {
                Ok(m) => (m, None),
                Err(e) => (empty(), Some(e.to_string())),
            }
        } else {
            (empty(), None)
        };
        let reward_anchor = anchor.reward_anchor();
        Ok(LiveAnchor {
            id,
            anchor,
            map,
            map_note,
            gold,
            categories,
            instruction,
            subtasks,
            history,
            context_images: Vec::new(),
            reward_anchor,
        })
    }

    /// The anchor with `images` as its prompt's context images (earlier decision steps' stitched
    /// RGB, oldest first). Errors on more than [`crate::protocol::MAX_CONTEXT_IMAGES`] or on an
    /// image whose size differs from the anchor's observation.
    pub fn with_context_images(mut self, images: Vec<Arc<Vec<u8>>>) -> Result<Self> {
        let lens: Vec<usize> = images.iter().map(|i| i.len()).collect();
        self.anchor
            .check_context_images(&format!("anchor {}", self.id), &lens)?;
        self.context_images = images;
        Ok(self)
    }

    /// The prompt's context images (stitched RGB, oldest first).
    pub fn context_images(&self) -> &[Arc<Vec<u8>>] {
        &self.context_images
    }

    /// The reward-side view of the anchor.
    pub fn reward_anchor(&self) -> &RewardAnchor {
        &self.reward_anchor
    }

    fn mask_contains(&self, label: &str, point: [u16; 2]) -> bool {
        let cats = &self.categories;
        let category_of = |id: u16| cats.get(id as usize).cloned().flatten();
        self.anchor.mask_contains(label, point, &category_of).unwrap_or(false)
    }

    /// Score a parsed decision.
    pub fn score_decision(&self, d: &Decision, cfg: &GearConfig, tol: &MotionTolerances) -> RewardBreakdown {
        let masks = |l: &str, p: [u16; 2]| self.mask_contains(l, p);
        score_decision(d, &self.reward_anchor, &self.map, &masks, tol, cfg)
    }

    /// Score one raw output (what [`crate::gear::score_output`] does, keeping the parse error).
    pub fn score(&self, text: &str, cfg: &GearConfig, tol: &MotionTolerances) -> GearScore {
        let anchor_retained = Some(self.retained(cfg));
        match parse_decision(text) {
            Ok(d) => GearScore {
                breakdown: self.score_decision(&d, cfg, tol),
                invalid_reason: None,
                anchor_retained,
            },
            Err(e) => GearScore {
                breakdown: crate::gear::score_output(text, &self.reward_anchor, &self.map, &|_, _| false, tol, cfg),
                invalid_reason: Some(InvalidReason {
                    code: e.code().into(),
                    message: e.to_string(),
                }),
                anchor_retained,
            },
        }
    }

    /// The chat messages of this decision's prompt ([`build_messages`]: system protocol,
    /// instruction and subtasks, history, the context images and the current stitched image as
    /// PNG data URLs).
    pub fn messages(&self) -> Result<Vec<ChatMessage>> {
        let Some(instruction) = &self.instruction else {
            return Err(EnvError::Invalid(format!(
                "anchor {}: a GEAR-set anchor stores no prompt (the export's gear_prompts.jsonl has it)",
                self.id
            )));
        };
        let o = &self.anchor.obs;
        let img = RgbImage::new(o.width_px, o.height_px, &o.rgb).map_err(|e| EnvError::Invalid(e.to_string()))?;
        let context = self
            .context_images
            .iter()
            .map(|c| RgbImage::new(o.width_px, o.height_px, c))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| EnvError::Invalid(e.to_string()))?;
        let subtasks: Vec<String> = self.subtasks.iter().filter(|s| !s.trim().is_empty()).cloned().collect();
        build_messages(&PromptInput {
            instruction,
            subtasks: &subtasks,
            history: &self.history,
            context_images: &context,
            current: img,
        })
        .map_err(|e| EnvError::Invalid(format!("anchor {}: prompt: {e}", self.id)))
    }
}
