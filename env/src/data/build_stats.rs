//! [`BuildStats`]: the statistics report of a data build (`stats.json`, printed by `gvln data build`).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::gear_rl_set::GearRlSummary;

/// Mean, minimum and maximum of a count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct CountSummary {
    /// Mean (0 when empty).
    pub mean: f64,
    /// Minimum (0 when empty).
    pub min: usize,
    /// Maximum (0 when empty).
    pub max: usize,
}

impl CountSummary {
    /// The summary of `values`.
    pub fn of(values: &[usize]) -> CountSummary {
        if values.is_empty() {
            return CountSummary::default();
        }
        CountSummary {
            mean: values.iter().sum::<usize>() as f64 / values.len() as f64,
            min: values.iter().copied().min().unwrap_or(0),
            max: values.iter().copied().max().unwrap_or(0),
        }
    }
}

/// What a build produced and dropped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct BuildStats {
    /// The split.
    pub split: String,
    /// The build seed.
    pub seed: u64,
    /// Episodes generated.
    pub episodes: usize,
    /// Episodes with at least one exported sample.
    pub episodes_exported: usize,
    /// Whole-episode drops by reason.
    pub episode_drops: BTreeMap<String, usize>,
    /// The first (at most 5) replay errors, `episode: message`.
    pub replay_errors: Vec<String>,
    /// Anchors labelled by the replays (all episodes).
    pub anchors_labelled: usize,
    /// Stitched frames the replays' labelling rendered (all episodes; the executor's own depth renders
    /// not counted): the main cost of a sample after the replay itself.
    #[serde(default)]
    pub frames_rendered: usize,
    /// Samples exported.
    pub samples: usize,
    /// Exported samples per exported episode.
    pub anchors_per_episode: CountSummary,
    /// Exported samples by action (`MOVE`, `TURN`, `STOP`).
    pub action_mix: BTreeMap<String, usize>,
    /// TURN samples that carry a target.
    pub turns_with_target: usize,
    /// Exported samples by anchor kind.
    pub anchor_kinds: BTreeMap<String, usize>,
    /// Evidence groundings (`<obj>` + `<prev_obj>`) per sample.
    pub groundings_per_sample: CountSummary,
    /// `<obj>` tags over all samples.
    pub obj_tags: usize,
    /// `<prev_obj>` tags over all samples.
    pub prev_obj_tags: usize,
    /// Historical key objects marked per memory image.
    pub memory_marks_per_sample: CountSummary,
    /// History turns per sample.
    pub history_turns_per_sample: CountSummary,
    /// Context images per sample.
    pub context_images_per_sample: CountSummary,
    /// Samples filtered, by reason.
    pub filter_drops: BTreeMap<String, usize>,
    /// Candidate anchors the engine dropped, by reason.
    pub engine_drops: BTreeMap<String, usize>,
    /// Samples by teacher status (`template`, `rewritten`, `failed`), filtered ones included (a failed
    /// teacher's samples are all filtered).
    pub teacher_status: BTreeMap<String, usize>,
    /// The first few distinct reasons the teacher failed (connection errors, unusable replies).
    #[serde(default)]
    pub teacher_errors: Vec<String>,
    /// Image files written.
    pub images: usize,
    /// Bytes of image files written.
    pub image_bytes: u64,
    /// Image references that named an earlier file with the same pixels instead of writing a new one.
    #[serde(default)]
    pub images_reused: usize,
    /// The GEAR RL set, when exported.
    pub gear: Option<GearRlSummary>,
    /// The formats written.
    pub formats: Vec<String>,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Thread-seconds spent in the export stage (verbalizer, teacher, filters, image encoding and writing, GEAR
    /// maps), excluding the replay.
    pub export_cpu_s: f64,
    /// Exported samples per second of wall time.
    pub samples_per_s: f64,
    /// Worker threads.
    pub threads: usize,
}

fn pct(n: usize, d: usize) -> f64 {
    if d == 0 {
        0.0
    } else {
        100.0 * n as f64 / d as f64
    }
}

fn map_line(m: &BTreeMap<String, usize>) -> String {
    if m.is_empty() {
        return "none".to_owned();
    }
    m.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", ")
}

impl BuildStats {
    /// A human-readable report.
    pub fn table(&self) -> String {
        let get = |k: &str| self.action_mix.get(k).copied().unwrap_or(0);
        let (m, t, s) = (get("MOVE"), get("TURN"), get("STOP"));
        let mut out = String::new();
        out.push_str(&format!(
            "data build: split {}, seed {}, {} episodes -> {} exported ({} samples, {} images, {:.1} MB; {} image references reused an equal file)\n",
            self.split,
            self.seed,
            self.episodes,
            self.episodes_exported,
            self.samples,
            self.images,
            self.image_bytes as f64 / 1e6,
            self.images_reused
        ));
        out.push_str(&format!(
            "  anchors per exported episode: mean {:.2} (min {}, max {}); labelled by the replays: {}; frames rendered: {} ({} per sample)\n",
            self.anchors_per_episode.mean,
            self.anchors_per_episode.min,
            self.anchors_per_episode.max,
            self.anchors_labelled,
            self.frames_rendered,
            match self.samples {
                0 => "no samples, so none".to_owned(),
                n => format!("{:.2}", self.frames_rendered as f64 / n as f64),
            }
        ));
        out.push_str(&format!(
            "  action mix: MOVE {m} ({:.1}%), TURN {t} ({:.1}%, {} with a target), STOP {s} ({:.1}%)\n",
            pct(m, self.samples),
            pct(t, self.samples),
            self.turns_with_target,
            pct(s, self.samples)
        ));
        out.push_str(&format!("  anchor kinds: {}\n", map_line(&self.anchor_kinds)));
        out.push_str(&format!(
            "  groundings per sample: mean {:.2} (max {}); <obj> {}, <prev_obj> {}; memory marks per sample {:.2}\n",
            self.groundings_per_sample.mean,
            self.groundings_per_sample.max,
            self.obj_tags,
            self.prev_obj_tags,
            self.memory_marks_per_sample.mean
        ));
        out.push_str(&format!(
            "  history turns per sample {:.2}, context images per sample {:.2}\n",
            self.history_turns_per_sample.mean, self.context_images_per_sample.mean
        ));
        out.push_str(&format!("  filter drops: {}\n", map_line(&self.filter_drops)));
        out.push_str(&format!("  engine drops: {}\n", map_line(&self.engine_drops)));
        out.push_str(&format!("  episode drops: {}\n", map_line(&self.episode_drops)));
        for e in &self.replay_errors {
            out.push_str(&format!("  replay error: {e}\n"));
        }
        out.push_str(&format!("  teacher: {}\n", map_line(&self.teacher_status)));
        for e in &self.teacher_errors {
            out.push_str(&format!("  teacher error: {e}\n"));
        }
        if let Some(g) = &self.gear {
            out.push_str(&format!(
                "  GEAR RL set: {} anchors, MOVE/TURN/STOP {}/{}/{} = {:.3}/{:.3}/{:.3} (paper 0.50/0.30/0.20)\n",
                g.rows, g.by_action[0], g.by_action[1], g.by_action[2], g.mix[0], g.mix[1], g.mix[2]
            ));
        }
        out.push_str(&format!(
            "  {:.1} s on {} threads, {:.1} samples/s; export stage {:.1} thread-s ({:.0} samples/s per thread), the rest \
             is replay\n",
            self.seconds,
            self.threads,
            self.samples_per_s,
            self.export_cpu_s,
            self.samples as f64 / self.export_cpu_s.max(1e-9)
        ));
        out
    }
}
