//! The multi-level GEAR reward of one sampled output (appendix Eqs. gear-invalid-reward …
//! gear-complete-reward), with every term kept in a [`RewardBreakdown`].

use std::collections::HashSet;

use serde::Serialize;

use super::{GearConfig, GoalMap};
use crate::protocol::{motion_penalty_applies, nu, parse_decision, Action, Decision, MotionSummary, MotionTolerances};

/// What the reward needs to know about the anchor besides its [`GoalMap`].
#[derive(Debug, Clone)]
pub struct RewardAnchor {
    /// The annotated action ā_t (with d̄_t for TURN and the gold target, whose presence selects the branch).
    pub gold_action: Action,
    /// The annotated subtask c̄_t.
    pub gold_subtask: String,
    /// L*_t: teacher grounding labels (compared after ν).
    pub teacher_labels: Vec<String>,
    /// The previous decision's reasoning, for ρ_cross (`None` at the first step).
    pub previous_reasoning: Option<String>,
    /// The mechanically recorded recent motion (`None` at the first step, checked as zero motion).
    pub recent_motion: Option<MotionSummary>,
    /// The front panel's normalized x range `[x0, x1]` (inclusive) of the stitched view.
    pub front_x: [u16; 2],
}

/// Every term of one sample's reward, for logging why it scored what it did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RewardBreakdown {
    /// The output failed strict validity (R = R_invalid = −1).
    pub invalid: bool,
    /// R_act.
    pub r_act: f64,
    /// R_task.
    pub r_task: f64,
    /// R_goal (or R̃_goal for a target-bearing gold TURN); 0 where the branch does not use it.
    pub r_goal: f64,
    /// D_t: the decision is correct.
    pub decision_correct: bool,
    /// C_t.
    pub c_t: bool,
    /// T_t.
    pub t_t: bool,
    /// A_t: a grounding label contains "move" or "turn".
    pub a_t: bool,
    /// B_grd.
    pub b_grd: f64,
    /// P_grd.
    pub p_grd: f64,
    /// P_motion.
    pub p_motion: f64,
    /// P_stop.
    pub p_stop: f64,
    /// ρ_cross.
    pub rho_cross: f64,
    /// H_t: gold MOVE, predicted MOVE to a non-navigable or off-front-panel target.
    pub h_t: bool,
    /// R̃_t, the action-conditional base reward (0 for invalid / H_t).
    pub base: f64,
    /// The final R_t.
    pub total: f64,
}

impl RewardBreakdown {
    fn invalid() -> Self {
        RewardBreakdown {
            invalid: true,
            r_act: 0.0,
            r_task: 0.0,
            r_goal: 0.0,
            decision_correct: false,
            c_t: false,
            t_t: false,
            a_t: false,
            b_grd: 0.0,
            p_grd: 0.0,
            p_motion: 0.0,
            p_stop: 0.0,
            rho_cross: 0.0,
            h_t: false,
            base: 0.0,
            total: -1.0,
        }
    }
}

/// `Q_d`: the outer quarter of the front panel on the side of turn direction `d` (left quarter for a left
/// turn, right quarter for a right turn; empty for `around`). `front_x` is the inclusive range of the
/// normalized x that fall in the front panel; a quarter is the `⌊n / 4⌋` outermost of its `n` values,
/// which on the stitched rigs are exactly the points whose pixel column lies in the panel's outer
/// quarter of columns (tested against the layout). A quarter of the continuous range would take one
/// value too many: the integer ends sit up to one unit inside the panel's real edges.
pub fn in_outer_quarter(p: [u16; 2], front_x: [u16; 2], d: crate::protocol::TurnDirection) -> bool {
    use crate::protocol::TurnDirection;
    let (x0, x1) = (u32::from(front_x[0]), u32::from(front_x[1]));
    let quarter = (x1.saturating_sub(x0) + 1) / 4;
    let x = u32::from(p[0]);
    match d {
        TurnDirection::Left => x >= x0 && x < x0 + quarter,
        TurnDirection::Right => x + quarter > x1 && x <= x1,
        TurnDirection::Around => false,
    }
}

/// R_act, the deterministic action matrix, at the paper's values (see [`action_reward_with`]).
pub fn action_reward(gold: &Action, pred: &Action, front_x: [u16; 2]) -> f64 {
    action_reward_with(gold, pred, front_x, &GearConfig::default())
}

/// Whether `pred` is the matching case of R_act: the same action and, for TURN, the same direction.
pub fn action_matches(gold: &Action, pred: &Action) -> bool {
    match (gold, pred) {
        (Action::Move { .. }, Action::Move { .. }) | (Action::Stop, Action::Stop) => true,
        (Action::Turn { direction: g, .. }, Action::Turn { direction: p, .. }) => g == p,
        _ => false,
    }
}

/// R_act, the deterministic action matrix, with the values of `cfg` (`act_*`).
pub fn action_reward_with(gold: &Action, pred: &Action, front_x: [u16; 2], cfg: &GearConfig) -> f64 {
    if action_matches(gold, pred) {
        return cfg.act_match;
    }
    match (gold, pred) {
        (Action::Turn { .. }, Action::Turn { .. }) => cfg.act_turn_wrong_direction,
        (Action::Turn { direction, .. }, Action::Move { target }) => {
            if in_outer_quarter(target.point, front_x, *direction) {
                cfg.act_move_in_turn_quarter
            } else {
                cfg.act_family_swap
            }
        }
        (Action::Move { .. }, Action::Turn { .. }) => cfg.act_family_swap,
        _ => cfg.act_other,
    }
}

/// R_task = 2·1[ν(ĉ) = ν(c̄)] − 1.
pub fn task_reward(pred: &str, gold: &str) -> f64 {
    if nu(pred) == nu(gold) {
        1.0
    } else {
        -1.0
    }
}

/// Words of `think` with each grounding tag (`<obj>…</obj>`, `<prev_obj>…</prev_obj>`, `<target>…</target>`)
/// masked to one token, lowercased, ASCII punctuation trimmed from word ends.
fn masked_words(think: &str) -> Vec<String> {
    let mut masked = String::with_capacity(think.len());
    let mut rest = think;
    while let Some(start) = rest.find('<') {
        masked.push_str(&rest[..start]);
        let after = &rest[start + 1..];
        let name_end = after.find('>').unwrap_or(after.len());
        let name = &after[..name_end];
        let close = format!("</{name}>");
        match after.find(&close) {
            Some(end) if !name.starts_with('/') => {
                masked.push_str(" \u{1}tag ");
                rest = &after[end + close.len()..];
            }
            _ => {
                masked.push(' ');
                rest = &after[name_end.min(after.len())..];
                rest = rest.strip_prefix('>').unwrap_or(rest);
            }
        }
    }
    masked.push_str(rest);
    masked
        .split_whitespace()
        .map(|w| w.trim_matches(|c: char| c.is_ascii_punctuation()).to_lowercase())
        .filter(|w| !w.is_empty())
        .collect()
}

fn four_grams(words: &[String]) -> HashSet<&[String]> {
    words.windows(4).collect()
}

/// ρ_cross: the fraction of unique 4-grams of `current` (markup masked) also present in `previous`; 0 when
/// `current` has no 4-gram.
pub fn rho_cross(current: &str, previous: &str) -> f64 {
    let (cw, pw) = (masked_words(current), masked_words(previous));
    let (cur, prev) = (four_grams(&cw), four_grams(&pw));
    if cur.is_empty() {
        return 0.0;
    }
    cur.iter().filter(|g| prev.contains(*g)).count() as f64 / cur.len() as f64
}

/// Phrases by which a reasoning states that navigation is incomplete (for P_stop), compared after ν.
/// The last four include the data engine's own mid-episode wording (its Progress Estimation stage),
/// so a STOP that repeats the SFT data's "still remaining" is caught.
const INCOMPLETE_PHRASES: [&str; 12] = [
    "not yet reached",
    "have not reached",
    "haven't reached",
    "not reached the",
    "still need to",
    "navigation is incomplete",
    "not finished",
    "continue to",
    "not reached yet",
    "still remaining",
    "not yet done",
    "is in progress",
];

/// Whether `think` states that navigation is incomplete (the P_stop trigger for a correct STOP).
pub fn states_incomplete(think: &str) -> bool {
    let t = nu(think);
    INCOMPLETE_PHRASES.iter().any(|p| t.contains(p))
}

/// Scores one raw model output at an anchor.
///
/// * `map`: the anchor's [`GoalMap`] (built with the gold action's F_t);
/// * `mask_contains(label, point)`: whether `point` falls inside a visible instance of `label` (the
///   renderer's instance masks standing in for SAM 3; `label` is ν-normalized);
/// * `motion_tol`: tolerances of the recent-motion check.
pub fn score_output(
    text: &str,
    anchor: &RewardAnchor,
    map: &GoalMap,
    mask_contains: &dyn Fn(&str, [u16; 2]) -> bool,
    motion_tol: &MotionTolerances,
    cfg: &GearConfig,
) -> RewardBreakdown {
    match parse_decision(text) {
        Ok(d) => score_decision(&d, anchor, map, mask_contains, motion_tol, cfg),
        Err(_) => RewardBreakdown::invalid(),
    }
}

/// [`score_output`] for an already strictly parsed decision.
pub fn score_decision(
    d: &Decision,
    anchor: &RewardAnchor,
    map: &GoalMap,
    mask_contains: &dyn Fn(&str, [u16; 2]) -> bool,
    motion_tol: &MotionTolerances,
    cfg: &GearConfig,
) -> RewardBreakdown {
    let gold = &anchor.gold_action;
    let pred = &d.action;
    let r_act = action_reward_with(gold, pred, anchor.front_x, cfg);
    let act_ok = action_matches(gold, pred);
    let r_task = task_reward(&d.subtask, &anchor.gold_subtask);
    let in_front = |p: [u16; 2]| p[0] >= anchor.front_x[0] && p[0] <= anchor.front_x[1];

    // R_goal: same action family with a target; −1 otherwise (missing target, other family).
    let same_family = std::mem::discriminant(gold) == std::mem::discriminant(pred);
    let pred_cell = pred.target().map(|t| (t.point, map.cell_at(t.point)));
    let r_goal_eq = match pred_cell {
        Some((_, c)) if same_family && c.valid => 2.0 * c.q() - 1.0,
        _ => -1.0,
    };
    let pred_valid_cell = matches!(pred_cell, Some((_, c)) if c.valid);

    let gold_has_target = gold.target().is_some();
    let (h_t, decision_correct) = match (gold, pred) {
        (Action::Move { .. }, Action::Move { target }) => {
            let ok = in_front(target.point) && map.cell_at(target.point).nav;
            (!ok, ok)
        }
        (Action::Move { .. }, _) => (false, false),
        _ => (false, act_ok),
    };

    let (base, r_goal) = match gold {
        Action::Move { .. } => {
            let w = cfg.move_weights;
            (w[0] * r_act + w[1] * r_task + w[2] * r_goal_eq, r_goal_eq)
        }
        Action::Turn {
            direction,
            target: Some(_),
        } => {
            let r_goal_t = match pred {
                Action::Turn { direction: p, .. } if p != direction => 0.0,
                _ => r_goal_eq,
            };
            let w = cfg.turn_target_weights;
            (w[0] * r_act + w[1] * r_task + w[2] * r_goal_t, r_goal_t)
        }
        _ => (cfg.plain_weights[0] * r_act + cfg.plain_weights[1] * r_task, 0.0),
    };

    // Grounding.
    let teacher: HashSet<String> = anchor.teacher_labels.iter().map(|l| nu(l)).collect();
    let predicted: Vec<(String, [u16; 2])> = d.evidence().map(|g| (nu(&g.label), g.point)).collect();
    let pred_labels: HashSet<&str> = predicted.iter().map(|(l, _)| l.as_str()).collect();
    let labels_present = !teacher.is_empty() && teacher.iter().all(|l| pred_labels.contains(l.as_str()));
    let c_t = teacher
        .iter()
        .all(|l| predicted.iter().any(|(pl, pp)| pl == l && mask_contains(l, *pp)));
    let t_t = !gold_has_target || matches!(pred_cell, Some((_, c)) if c.valid && c.q() >= cfg.grounding_target_q_min);
    let a_t = predicted.iter().any(|(l, _)| l.contains("move") || l.contains("turn"));
    let b_grd = if decision_correct && labels_present && c_t && t_t && !a_t {
        cfg.grounding_bonus
    } else {
        0.0
    };
    let extra = pred_labels.iter().any(|l| !teacher.contains(*l));
    let bad_context = !act_ok || (matches!(gold, Action::Move { .. }) && !pred_valid_cell);
    let p_grd = if bad_context && extra {
        cfg.grounding_penalty
    } else {
        0.0
    };

    // Nothing executed yet is a recorded motion too: zero, which the first sentence must state
    // ("I have not moved yet."); the paper makes no exception for the first decision.
    let recent = anchor.recent_motion.as_ref().unwrap_or(&MotionSummary::STILL);
    let p_motion = if motion_penalty_applies(&d.think, recent, motion_tol) {
        cfg.motion_penalty
    } else {
        0.0
    };
    let correct_stop = matches!((gold, pred), (Action::Stop, Action::Stop));
    let p_stop = if correct_stop && states_incomplete(&d.think) {
        cfg.stop_penalty
    } else {
        0.0
    };
    let rho = anchor
        .previous_reasoning
        .as_deref()
        .map_or(0.0, |prev| rho_cross(&d.think, prev));

    let total = if rho >= cfg.cross_copy_threshold {
        -1.0
    } else if h_t {
        (cfg.h_reward - p_grd).clamp(cfg.reward_clip[0], cfg.reward_clip[1])
    } else {
        (base + b_grd - p_motion - p_stop - p_grd).clamp(cfg.reward_clip[0], cfg.reward_clip[1])
    };
    RewardBreakdown {
        invalid: false,
        r_act,
        r_task,
        r_goal,
        decision_correct,
        c_t,
        t_t,
        a_t,
        b_grd,
        p_grd,
        p_motion,
        p_stop,
        rho_cross: rho,
        h_t,
        base: if h_t { 0.0 } else { base },
        total,
    }
}
