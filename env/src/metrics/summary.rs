//! [`Summary`] and [`summarize`]: means over episodes, the VLN-CE results table and the JSON record.

use serde::{Deserialize, Serialize};

use super::episode_metrics::EpisodeMetrics;
use crate::error::{EnvError, Result};

/// Means of [`EpisodeMetrics`] over a set of episodes. Rates (`OS`, `SR`, `SPL`, `nDTW`, `SDTW`) are
/// fractions in `[0, 1]` (the table prints them as percentages); distances in metres; counts are
/// per-episode means. Serialized keys are the VLN-CE names.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of episodes.
    pub episodes: usize,
    /// Mean navigation error, metres.
    #[serde(rename = "NE")]
    pub ne_m: f64,
    /// Oracle success rate.
    #[serde(rename = "OS")]
    pub os: f64,
    /// Success rate.
    #[serde(rename = "SR")]
    pub sr: f64,
    /// Mean SPL.
    #[serde(rename = "SPL")]
    pub spl: f64,
    /// Mean nDTW.
    #[serde(rename = "nDTW")]
    pub ndtw: f64,
    /// Mean SDTW.
    #[serde(rename = "SDTW")]
    pub sdtw: f64,
    /// Mean trajectory length, metres.
    #[serde(rename = "TL")]
    pub tl_m: f64,
    /// Mean collisions per episode.
    pub collisions: f64,
    /// Mean primitive steps per episode (STOP included).
    pub steps: f64,
    /// Mean high-level decisions per episode.
    pub decisions: f64,
}

/// Means over `episodes`. Errors on an empty slice (a mean of nothing is not a number) and on a
/// non-finite value (naming the episode index), so a summary never holds NaN or inf.
pub fn summarize(episodes: &[EpisodeMetrics]) -> Result<Summary> {
    if episodes.is_empty() {
        return Err(EnvError::Invalid("summarize: no episodes".into()));
    }
    for (i, m) in episodes.iter().enumerate() {
        let vals = [m.ne_m, m.spl, m.ndtw, m.sdtw, m.tl_m, m.d0_m, m.oracle_ne_m];
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(EnvError::Invalid(format!(
                "summarize: episode {i} has a non-finite metric: {m:?}"
            )));
        }
    }
    let n = episodes.len() as f64;
    let mean = |f: &dyn Fn(&EpisodeMetrics) -> f64| episodes.iter().map(f).sum::<f64>() / n;
    let rate = |f: &dyn Fn(&EpisodeMetrics) -> bool| episodes.iter().filter(|m| f(m)).count() as f64 / n;
    Ok(Summary {
        episodes: episodes.len(),
        ne_m: mean(&|m| m.ne_m),
        os: rate(&|m| m.os),
        sr: rate(&|m| m.success),
        spl: mean(&|m| m.spl),
        ndtw: mean(&|m| m.ndtw),
        sdtw: mean(&|m| m.sdtw),
        tl_m: mean(&|m| m.tl_m),
        collisions: mean(&|m| f64::from(m.collisions)),
        steps: mean(&|m| f64::from(m.steps)),
        decisions: mean(&|m| f64::from(m.decisions)),
    })
}

/// Table columns: header, value. Rates as percentages with one decimal, as VLN-CE papers print.
const COLUMNS: [&str; 10] = [
    "NE↓ (m)",
    "OS↑ (%)",
    "SR↑ (%)",
    "SPL↑ (%)",
    "nDTW↑ (%)",
    "SDTW↑ (%)",
    "TL (m)",
    "steps",
    "decisions",
    "collisions",
];

/// The keys of [`Summary::to_json`], in schema order.
pub const SUMMARY_JSON_KEYS: [&str; 13] = [
    "policy",
    "episodes",
    "NE",
    "OS",
    "SR",
    "SPL",
    "nDTW",
    "SDTW",
    "TL",
    "collisions",
    "steps",
    "decisions",
    "seconds",
];

impl Summary {
    /// A Markdown results table in the VLN-CE layout (NE↓ OS↑ SR↑ SPL↑ nDTW↑ SDTW↑ TL, then steps,
    /// decisions, collisions), headed by `title` and the episode count.
    pub fn table(&self, title: &str) -> String {
        let cells = [
            format!("{:.2}", self.ne_m),
            format!("{:.1}", 100.0 * self.os),
            format!("{:.1}", 100.0 * self.sr),
            format!("{:.1}", 100.0 * self.spl),
            format!("{:.1}", 100.0 * self.ndtw),
            format!("{:.1}", 100.0 * self.sdtw),
            format!("{:.2}", self.tl_m),
            format!("{:.1}", self.steps),
            format!("{:.1}", self.decisions),
            format!("{:.2}", self.collisions),
        ];
        let widths: Vec<usize> = COLUMNS
            .iter()
            .zip(&cells)
            .map(|(h, c)| h.chars().count().max(c.chars().count()))
            .collect();
        let pad = |s: &str, w: usize| format!("{}{s}", " ".repeat(w - s.chars().count()));
        let row = |items: Vec<String>| format!("| {} |", items.join(" | "));
        let mut out = format!("{title} ({} episodes)\n", self.episodes);
        out += &row(COLUMNS.iter().zip(&widths).map(|(h, &w)| pad(h, w)).collect());
        out.push('\n');
        out += &row(widths.iter().map(|&w| format!("{}:", "-".repeat(w - 1))).collect());
        out.push('\n');
        out += &row(cells.iter().zip(&widths).map(|(c, &w)| pad(c, w)).collect());
        out.push('\n');
        out
    }

    /// The summary record: the [`SUMMARY_JSON_KEYS`] (`policy`, `episodes`, `NE`, `OS`, `SR`, `SPL`,
    /// `nDTW`, `SDTW`, `TL`, `collisions`, `steps`, `decisions`, `seconds`), matching
    /// [`Summary::json_schema`]. `seconds` is the wall-clock evaluation time; it must be finite
    /// and >= 0.
    pub fn to_json(&self, policy: &str, seconds: f64) -> Result<serde_json::Value> {
        if !(seconds.is_finite() && seconds >= 0.0) {
            return Err(EnvError::Invalid(format!(
                "summary: seconds = {seconds} must be finite and >= 0"
            )));
        }
        let mut v = serde_json::to_value(self).map_err(|e| EnvError::Invalid(format!("summary: {e}")))?;
        let obj = v.as_object_mut().expect("Summary serializes to an object");
        obj.insert("policy".into(), policy.into());
        obj.insert("seconds".into(), seconds.into());
        Ok(v)
    }

    /// JSON Schema (draft 2020-12) of [`Summary::to_json`]'s record.
    pub fn json_schema() -> serde_json::Value {
        let rate = |d: &str| serde_json::json!({"type": "number", "minimum": 0.0, "maximum": 1.0, "description": d});
        let nonneg = |d: &str| serde_json::json!({"type": "number", "minimum": 0.0, "description": d});
        serde_json::json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "gvln evaluation summary",
            "type": "object",
            "required": SUMMARY_JSON_KEYS,
            "additionalProperties": false,
            "properties": {
                "policy": {"type": "string", "description": "policy name"},
                "episodes": {"type": "integer", "minimum": 1, "description": "number of episodes"},
                "NE": nonneg("mean navigation error (geodesic, m)"),
                "OS": rate("oracle success rate"),
                "SR": rate("success rate (STOP and geodesic < success distance)"),
                "SPL": rate("mean success weighted by path length"),
                "nDTW": rate("mean normalized dynamic time warping"),
                "SDTW": rate("mean success-weighted nDTW"),
                "TL": nonneg("mean trajectory length (euclidean, m)"),
                "collisions": nonneg("mean collisions per episode"),
                "steps": nonneg("mean primitive actions per episode, STOP included"),
                "decisions": nonneg("mean high-level decisions per episode"),
                "seconds": nonneg("wall-clock evaluation time (s)"),
                "invalid_decisions": nonneg("mean unparseable decisions per episode (decision policies only)"),
                "grounding": {"type": "object", "description": "grounding diagnostics (decision policies only)"}
            }
        })
    }
}
