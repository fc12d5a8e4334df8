//! Grounding diagnostics of one decision (pure functions): are the `<obj>` / `<prev_obj>` tags on the
//! instances they name, and how far is the pixel goal from the gold one.
//!
//! Points map to pixels through [`StitchedLayout::pixel_from_normalized`] (the project's one mapping,
//! `sim/src/sensor/stitched_layout.rs`): `c = min(floor(x/1000·W), W-1)`, `r = min(floor(y/1000·H), H-1)`.

use super::decision::{Decision, GroundingKind};
use super::nu::nu;
use crate::error::{EnvError, Result};
use gvln_sim::sensor::{NormalizedPoint, StitchedLayout, NORMALIZED_MAX};
use serde::{Deserialize, Serialize};

/// Pixel-goal Hit@10%: the normalized L2 error must be at most 10% of the 1000-unit range.
pub const HIT_RADIUS_NORM: f64 = 100.0;

/// Per-decision grounding precision / recall / F1 of the evidential tags.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GroundingMetrics {
    /// Number of `<obj>` + `<prev_obj>` tags.
    pub n_groundings: usize,
    /// Tags whose point lies on an instance whose category equals the tag label after ν.
    pub n_correct: usize,
    /// Distinct instruction-relevant visible categories (after ν).
    pub n_relevant: usize,
    /// Relevant categories named by at least one correct tag.
    pub n_relevant_found: usize,
    /// `n_correct / n_groundings`; `None` without tags.
    pub precision: Option<f64>,
    /// `n_relevant_found / n_relevant`; `None` without relevant categories.
    pub recall: Option<f64>,
    /// Harmonic mean of precision and recall (0 when both are 0); `None` when either is `None`.
    pub f1: Option<f64>,
}

/// Pixel-goal error of a predicted point against a gold point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PixelGoalMetrics {
    /// L2 distance in normalized units ([0, 1000]² space).
    pub error_norm: f64,
    /// L2 distance in stitched-image pixels (`Δx/1000·W`, `Δy/1000·H`).
    pub error_px: f64,
    /// `error_norm <= HIT_RADIUS_NORM` (Hit@10%).
    pub hit: bool,
}

/// The instance id under a normalized point of the stitched instance buffer (`[H, W]` u16 row-major,
/// `0` = background). Errors on a buffer whose length is not `W·H` or a point outside [0, 1000]².
pub fn instance_at(layout: &StitchedLayout, instances: &[u16], point: [u16; 2]) -> Result<u16> {
    let (w, h) = (layout.width_px() as usize, layout.height_px() as usize);
    if instances.len() != w * h {
        return Err(EnvError::Invalid(format!(
            "instance buffer has {} pixels, the {w}x{h} stitched layout needs {}",
            instances.len(),
            w * h
        )));
    }
    let p = NormalizedPoint::new(i64::from(point[0]), i64::from(point[1]))?;
    let (c, r) = layout.stitched_from_panel_pixel(layout.pixel_from_normalized(p))?;
    Ok(instances[r as usize * w + c as usize])
}

/// Grounding precision / recall / F1 of `decision`'s `<obj>` and `<prev_obj>` tags (the `<target>` is the
/// pixel goal, see [`pixel_goal_metrics`]).
///
/// * `instances`: the stitched instance buffer of the current observation (`[H, W]`, `layout`'s size);
/// * `category_of`: instance id → category name (`None` for unknown ids and background);
/// * `relevant_categories`: the instruction-relevant categories visible in this observation (compared
///   after ν, duplicates merged).
///
/// A tag is correct when its point falls on an instance whose category equals the tag's label after ν.
pub fn grounding_metrics<'a>(
    decision: &Decision,
    layout: &StitchedLayout,
    instances: &[u16],
    category_of: &dyn Fn(u16) -> Option<&'a str>,
    relevant_categories: &[&str],
) -> Result<GroundingMetrics> {
    let mut relevant: Vec<String> = relevant_categories.iter().map(|c| nu(c)).collect();
    relevant.sort();
    relevant.dedup();
    let mut found = vec![false; relevant.len()];
    let (mut n_groundings, mut n_correct) = (0usize, 0usize);
    for g in decision.groundings.iter().filter(|g| g.kind != GroundingKind::Target) {
        n_groundings += 1;
        let id = instance_at(layout, instances, g.point)?;
        let label = nu(&g.label);
        let correct = id != 0 && category_of(id).is_some_and(|c| nu(c) == label);
        if correct {
            n_correct += 1;
            if let Ok(i) = relevant.binary_search(&label) {
                found[i] = true;
            }
        }
    }
    let n_relevant_found = found.iter().filter(|&&f| f).count();
    let precision = (n_groundings > 0).then(|| n_correct as f64 / n_groundings as f64);
    let recall = (!relevant.is_empty()).then(|| n_relevant_found as f64 / relevant.len() as f64);
    let f1 = match (precision, recall) {
        (Some(p), Some(r)) if p + r > 0.0 => Some(2.0 * p * r / (p + r)),
        (Some(_), Some(_)) => Some(0.0),
        _ => None,
    };
    Ok(GroundingMetrics {
        n_groundings,
        n_correct,
        n_relevant: relevant.len(),
        n_relevant_found,
        precision,
        recall,
        f1,
    })
}

/// Localization error and Hit@10% of a predicted pixel goal against the gold one. Errors on a point
/// outside [0, 1000]².
pub fn pixel_goal_metrics(predicted: [u16; 2], gold: [u16; 2], layout: &StitchedLayout) -> Result<PixelGoalMetrics> {
    for p in [predicted, gold] {
        NormalizedPoint::new(i64::from(p[0]), i64::from(p[1]))?;
    }
    let dx = f64::from(predicted[0]) - f64::from(gold[0]);
    let dy = f64::from(predicted[1]) - f64::from(gold[1]);
    let error_norm = dx.hypot(dy);
    let scale = f64::from(NORMALIZED_MAX);
    let error_px = (dx * f64::from(layout.width_px()) / scale).hypot(dy * f64::from(layout.height_px()) / scale);
    Ok(PixelGoalMetrics {
        error_norm,
        error_px,
        hit: error_norm <= HIT_RADIUS_NORM,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::parse_decision;

    /// Three 10x10 panels (W = 30, H = 10): instance 5 (chair) fills columns 0..10 of rows 0..5, instance 7
    /// (door) fills columns 20..30, instance 9 has no category; the rest is background.
    fn scene() -> (StitchedLayout, Vec<u16>) {
        let layout = StitchedLayout::new(&[10, 10, 10], 10).unwrap();
        let mut buf = vec![0u16; 300];
        for r in 0..10 {
            for c in 0..30 {
                buf[r * 30 + c] = match (c, r) {
                    (0..=9, 0..=4) => 5,
                    (20..=29, _) => 7,
                    (10..=12, 8..=9) => 9,
                    _ => 0,
                };
            }
        }
        (layout, buf)
    }

    fn category(id: u16) -> Option<&'static str> {
        match id {
            5 => Some("Chair"),
            7 => Some("door"),
            _ => None,
        }
    }

    #[test]
    fn points_map_to_the_documented_pixels() {
        let (layout, buf) = scene();
        // x = 100 -> X = 3; y = 200 -> Y = 2: pixel (3, 2), the chair.
        assert_eq!(instance_at(&layout, &buf, [100, 200]).unwrap(), 5);
        // y = 499 -> Y = 4.99, row 4 (chair); y = 500 -> row 5 (background).
        assert_eq!(instance_at(&layout, &buf, [333, 499]).unwrap(), 5);
        assert_eq!(instance_at(&layout, &buf, [333, 500]).unwrap(), 0);
        // x = 666 -> X = 19.98, column 19 (background); x = 667 -> 20.01, column 20 (door).
        assert_eq!(instance_at(&layout, &buf, [666, 0]).unwrap(), 0);
        assert_eq!(instance_at(&layout, &buf, [667, 0]).unwrap(), 7);
        // The 1000 edge clamps to the last pixel.
        assert_eq!(instance_at(&layout, &buf, [1000, 1000]).unwrap(), 7);
        assert!(instance_at(&layout, &buf[..299], [0, 0]).is_err());
        assert!(instance_at(&layout, &buf, [1001, 0]).is_err());
    }

    #[test]
    fn precision_recall_f1_on_a_hand_made_view() {
        let (layout, buf) = scene();
        let text = "<think>I see a <obj>chair.|[100,200]</obj>, the <prev_obj>Door|[1000,1000]</prev_obj>, a \
                    <obj>sofa|[500,500]</obj>, a <obj>door|[100,200]</obj> and <obj>box|[366,900]</obj>; go to \
                    <target>door|[800,500]</target>.</think>{\"subtask\": \"s\", \"action\": \"MOVE\", \
                    \"target\": {\"label\": \"door\", \"point\": [800, 500]}}";
        let d = parse_decision(text).unwrap();
        let m = grounding_metrics(&d, &layout, &buf, &category, &["chair", "Door", "lamp", "door."]).unwrap();
        // Correct: chair (on 5) and Door (on 7); wrong: sofa (background), door (on the chair), box (no category).
        assert_eq!((m.n_groundings, m.n_correct), (5, 2));
        assert_eq!((m.n_relevant, m.n_relevant_found), (3, 2));
        let (p, r) = (2.0 / 5.0, 2.0 / 3.0);
        assert!((m.precision.unwrap() - p).abs() < 1e-12);
        assert!((m.recall.unwrap() - r).abs() < 1e-12);
        assert!((m.f1.unwrap() - 2.0 * p * r / (p + r)).abs() < 1e-12);

        let none = parse_decision("<think>Nothing.</think>{\"subtask\": \"s\", \"action\": \"STOP\"}").unwrap();
        let m = grounding_metrics(&none, &layout, &buf, &category, &["chair"]).unwrap();
        assert_eq!((m.precision, m.recall, m.f1), (None, Some(0.0), None));
        let m = grounding_metrics(&d, &layout, &buf, &category, &[]).unwrap();
        assert_eq!(m.recall, None);
    }

    #[test]
    fn pixel_goal_hit_at_ten_percent() {
        let layout = StitchedLayout::new(&[10, 10, 10], 10).unwrap();
        // A 60-80-100 triangle: exactly on the radius is a hit.
        let m = pixel_goal_metrics([500, 500], [560, 580], &layout).unwrap();
        assert_eq!(m.error_norm, 100.0);
        assert!(m.hit);
        // 60/1000·30 = 1.8 px across, 80/1000·10 = 0.8 px down.
        assert!((m.error_px - (1.8f64 * 1.8 + 0.8 * 0.8).sqrt()).abs() < 1e-12);
        let m = pixel_goal_metrics([500, 500], [561, 580], &layout).unwrap();
        assert!(!m.hit && m.error_norm > 100.0);
        assert!(pixel_goal_metrics([0, 1001], [0, 0], &layout).is_err());
    }
}
