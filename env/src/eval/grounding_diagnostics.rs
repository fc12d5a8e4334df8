//! [`GroundingDiagnostics`]: the paper's "Grounding Accuracy Analysis" for any text policy.
//!
//! Per valid decision: grounding precision / recall of its `<obj>` / `<prev_obj>` tags against the
//! visible instances (a tag is correct when its point falls on an instance whose category equals
//! its label after ν — the renderer's instance masks stand in for a segmenter), action accuracy
//! against the pixel oracle's gold decision at the same state, pixel-goal Hit@10% (normalized L2
//! error ≤ 100 of 1000) and localization error when both decisions carry a target, and action
//! accuracy split by whether the decision's groundings were all correct. Counts are summed over
//! decisions (micro averages); [`GroundingDiagnostics::summary`] turns them into rates.

use serde::{Deserialize, Serialize};

use gvln_scenes::Scene;
use gvln_sim::sensor::StitchedLayout;

use crate::error::Result;
use crate::protocol::{grounding_metrics, nu, pixel_goal_metrics, Action, Decision};

/// Summed diagnostic counts of one episode (or of many, after [`GroundingDiagnostics::merge`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GroundingDiagnostics {
    /// Valid decisions scored.
    pub decisions: u32,
    /// Decisions whose action (and TURN direction) equals the gold decision's.
    pub action_correct: u32,
    /// `<obj>` + `<prev_obj>` tags.
    pub groundings: u32,
    /// Tags on an instance of their label.
    pub groundings_correct: u32,
    /// Instruction-relevant categories visible at decision time.
    pub relevant: u32,
    /// Relevant categories named by a correct tag.
    pub relevant_found: u32,
    /// Decisions where both the prediction and the gold decision carry a target.
    pub pixel_goals: u32,
    /// Of those, targets within 100 normalized units of the gold point.
    pub pixel_hits: u32,
    /// Normalized L2 errors of those targets (units of 1/1000 of the view).
    pub pixel_errors_norm: Vec<f64>,
    /// Decisions with at least one tag, all correct.
    pub grounded_decisions: u32,
    /// Of those, decisions with the correct action.
    pub grounded_action_correct: u32,
    /// Decisions with a wrong tag.
    pub misgrounded_decisions: u32,
    /// Of those, decisions with the correct action.
    pub misgrounded_action_correct: u32,
}

/// Rates derived from [`GroundingDiagnostics`]; `None` where nothing was counted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticsSummary {
    /// Decisions scored.
    pub decisions: u32,
    /// Grounding precision.
    pub precision: Option<f64>,
    /// Grounding recall.
    pub recall: Option<f64>,
    /// Harmonic mean of precision and recall.
    pub f1: Option<f64>,
    /// Action accuracy against the pixel oracle.
    pub action_accuracy: Option<f64>,
    /// Pixel-goal Hit@10%.
    pub hit_at_10: Option<f64>,
    /// Mean normalized localization error (of 1000).
    pub loc_error_mean: Option<f64>,
    /// 90th percentile of the normalized localization error.
    pub loc_error_p90: Option<f64>,
    /// Action accuracy when every tag of the decision was correct.
    pub action_accuracy_grounded: Option<f64>,
    /// Action accuracy when a tag was wrong.
    pub action_accuracy_misgrounded: Option<f64>,
}

fn ratio(a: u32, b: u32) -> Option<f64> {
    (b > 0).then(|| a as f64 / b as f64)
}

fn same_action(a: &Action, b: &Action) -> bool {
    match (a, b) {
        (Action::Move { .. }, Action::Move { .. }) | (Action::Stop, Action::Stop) => true,
        (Action::Turn { direction: x, .. }, Action::Turn { direction: y, .. }) => x == y,
        _ => false,
    }
}

impl GroundingDiagnostics {
    /// Score one valid decision against the gold decision at the same state. `instances` is the
    /// stitched instance buffer the policy saw; `instruction` the episode's instruction (a visible
    /// category is relevant when its noun occurs in it).
    pub fn score(
        &mut self,
        decision: &Decision,
        gold: &Decision,
        layout: &StitchedLayout,
        instances: &[u16],
        scene: &Scene,
        instruction: &str,
    ) -> Result<()> {
        let lut = scene.instance_lookup();
        let category_of = |id: u16| -> Option<&str> {
            let k = *lut.get(id as usize)?;
            (k > 0).then(|| scene.objects[k as usize - 1].category.as_str())
        };
        let text = format!(" {} ", nu(instruction).replace(|c: char| !c.is_alphanumeric(), " "));
        let mut visible: Vec<u16> = instances.iter().copied().filter(|&i| i != 0).collect();
        visible.sort_unstable();
        visible.dedup();
        let mut relevant: Vec<&str> = visible
            .iter()
            .filter_map(|&id| category_of(id))
            .filter(|c| text.contains(&format!(" {} ", nu(c))))
            .collect();
        relevant.sort_unstable();
        relevant.dedup();
        let g = grounding_metrics(decision, layout, instances, &category_of, &relevant)?;
        let correct = same_action(&decision.action, &gold.action);
        self.decisions += 1;
        self.action_correct += correct as u32;
        self.groundings += g.n_groundings as u32;
        self.groundings_correct += g.n_correct as u32;
        self.relevant += g.n_relevant as u32;
        self.relevant_found += g.n_relevant_found as u32;
        if g.n_groundings > 0 {
            if g.n_correct == g.n_groundings {
                self.grounded_decisions += 1;
                self.grounded_action_correct += correct as u32;
            } else {
                self.misgrounded_decisions += 1;
                self.misgrounded_action_correct += correct as u32;
            }
        }
        if let (Some(p), Some(q)) = (decision.target(), gold.target()) {
            let m = pixel_goal_metrics(p.point, q.point, layout)?;
            self.pixel_goals += 1;
            self.pixel_hits += m.hit as u32;
            self.pixel_errors_norm.push(m.error_norm);
        }
        Ok(())
    }

    /// Add another episode's counts.
    pub fn merge(&mut self, o: &GroundingDiagnostics) {
        self.decisions += o.decisions;
        self.action_correct += o.action_correct;
        self.groundings += o.groundings;
        self.groundings_correct += o.groundings_correct;
        self.relevant += o.relevant;
        self.relevant_found += o.relevant_found;
        self.pixel_goals += o.pixel_goals;
        self.pixel_hits += o.pixel_hits;
        self.pixel_errors_norm.extend_from_slice(&o.pixel_errors_norm);
        self.grounded_decisions += o.grounded_decisions;
        self.grounded_action_correct += o.grounded_action_correct;
        self.misgrounded_decisions += o.misgrounded_decisions;
        self.misgrounded_action_correct += o.misgrounded_action_correct;
    }

    /// The rates.
    pub fn summary(&self) -> DiagnosticsSummary {
        let precision = ratio(self.groundings_correct, self.groundings);
        let recall = ratio(self.relevant_found, self.relevant);
        let f1 = match (precision, recall) {
            (Some(p), Some(r)) if p + r > 0.0 => Some(2.0 * p * r / (p + r)),
            (Some(_), Some(_)) => Some(0.0),
            _ => None,
        };
        let mut errs = self.pixel_errors_norm.clone();
        errs.sort_by(f64::total_cmp);
        let loc_error_mean = (!errs.is_empty()).then(|| errs.iter().sum::<f64>() / errs.len() as f64);
        // nearest-rank percentile
        let loc_error_p90 = (!errs.is_empty()).then(|| errs[((0.9 * errs.len() as f64).ceil() as usize).max(1) - 1]);
        DiagnosticsSummary {
            decisions: self.decisions,
            precision,
            recall,
            f1,
            action_accuracy: ratio(self.action_correct, self.decisions),
            hit_at_10: ratio(self.pixel_hits, self.pixel_goals),
            loc_error_mean,
            loc_error_p90,
            action_accuracy_grounded: ratio(self.grounded_action_correct, self.grounded_decisions),
            action_accuracy_misgrounded: ratio(self.misgrounded_action_correct, self.misgrounded_decisions),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_from_counts_by_hand() {
        let d = GroundingDiagnostics {
            decisions: 4,
            action_correct: 3,
            groundings: 5,
            groundings_correct: 4,
            relevant: 4,
            relevant_found: 2,
            pixel_goals: 3,
            pixel_hits: 2,
            pixel_errors_norm: vec![50.0, 10.0, 300.0],
            grounded_decisions: 2,
            grounded_action_correct: 2,
            misgrounded_decisions: 1,
            misgrounded_action_correct: 0,
        };
        let s = d.summary();
        assert_eq!(s.precision, Some(0.8));
        assert_eq!(s.recall, Some(0.5));
        assert!((s.f1.unwrap() - 2.0 * 0.8 * 0.5 / 1.3).abs() < 1e-12);
        assert_eq!(s.action_accuracy, Some(0.75));
        assert_eq!(s.hit_at_10, Some(2.0 / 3.0));
        assert_eq!(s.loc_error_mean, Some(120.0));
        assert_eq!(s.loc_error_p90, Some(300.0));
        assert_eq!(s.action_accuracy_grounded, Some(1.0));
        assert_eq!(s.action_accuracy_misgrounded, Some(0.0));
        let empty = GroundingDiagnostics::default().summary();
        assert_eq!(
            (empty.precision, empty.loc_error_p90, empty.action_accuracy),
            (None, None, None)
        );
    }

    #[test]
    fn turn_direction_matters_for_action_accuracy() {
        use crate::protocol::TurnDirection;
        let l = Action::Turn {
            direction: TurnDirection::Left,
            target: None,
        };
        let r = Action::Turn {
            direction: TurnDirection::Right,
            target: None,
        };
        assert!(same_action(&l, &l.clone()) && !same_action(&l, &r) && !same_action(&l, &Action::Stop));
    }
}
