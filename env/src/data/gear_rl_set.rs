//! [`GearRlSetWriter`]: the GEAR RL set of a build — anchors with their reward maps in the GEAR set layout
//! (`DIR/gear/`, [`crate::gear::GearSetWriter`], documented in `docs/gear_set.md`) and `DIR/gear_prompts.jsonl`,
//! one row per anchor with the prompt a policy sees, so TRL / verl load it as a dataset and
//! `gvln.gear.RewardFunction` scores completions by `anchor_id`.
//!
//! # Sampling (paper §3.5: MOVE/TURN/STOP = 0.50/0.30/0.20)
//! Contributing episodes are spread evenly over the build ([`gear_slot`]); each offers up to
//! [`GearQuota::CANDIDATES`] candidates per action, drawn in a seeded [`Pcg64Mcg`] order
//! ([`candidate_order`]) among its exported samples (target-bearing ones only when their gold cell passes the
//! GEAR retention rule: V = 1 and Q ≥ 0.80). The writer then
//! takes, in episode order, up to [`ROWS_PER_EPISODE`] rows per episode, each time from the action whose
//! count lags its target share the most, and only while some available action lags it ([`pick_class`]), so
//! every action stays within one row of its share; a class that runs short is made up by later episodes. All of this depends only on the seed and the episode order, never on the thread count.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use super::sample::Sample;
use crate::gear::{Anchor, GearSetSummary, GearSetWriter, GoalMap};
use crate::protocol::Action;
use crate::{EnvError, Result};

/// The paper's sampling mix, MOVE / TURN / STOP.
pub const GEAR_MIX: [f64; 3] = [0.50, 0.30, 0.20];
/// Rows one contributing episode adds at most (one STOP, the rest MOVE and TURN).
pub const ROWS_PER_EPISODE: usize = 5;
/// The GEAR set's directory inside the export.
pub const GEAR_DIR: &str = "gear";
/// The prompt dataset file inside the export.
pub const GEAR_PROMPTS_FILE: &str = "gear_prompts.jsonl";

/// Candidate counts one contributing episode offers, per action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct GearQuota;

impl GearQuota {
    /// Candidates per action, MOVE / TURN / STOP.
    pub const CANDIDATES: [usize; 3] = [6, 3, 1];
}

/// The action class of a decision: 0 MOVE, 1 TURN, 2 STOP.
pub fn action_class(a: &Action) -> usize {
    match a {
        Action::Move { .. } => 0,
        Action::Turn { .. } => 1,
        Action::Stop => 2,
    }
}

/// Whether episode `index` of `episodes` contributes to a set of about `rows` rows: the
/// `ceil(rows / ROWS_PER_EPISODE)` contributing episodes are spread evenly over the build.
pub fn gear_slot(index: usize, episodes: usize, rows: usize) -> bool {
    if episodes == 0 || rows == 0 {
        return false;
    }
    let slots = rows.div_ceil(ROWS_PER_EPISODE).min(episodes);
    (index + 1) * slots / episodes > index * slots / episodes
}

/// The candidate order of one episode's samples: per class (MOVE, TURN, STOP) the indices into `samples`
/// shuffled with `Pcg64Mcg::seed_from_u64(seed)`. The builder takes candidates from the front of each pool
/// until [`GearQuota::CANDIDATES`] of them pass the GEAR retention rule.
pub fn candidate_order(samples: &[Sample], seed: u64) -> [Vec<usize>; 3] {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    [0, 1, 2].map(|class| {
        let mut pool: Vec<usize> = (0..samples.len())
            .filter(|&i| action_class(&samples[i].decision.action) == class)
            .collect();
        pool.shuffle(&mut rng);
        pool
    })
}

/// The class to take next given the counts so far and which classes still have candidates: the available
/// class with the largest deficit `GEAR_MIX[c]·(n + 1) − counts[c]` (ties: the lower class), provided that
/// deficit is positive, so no class ever runs more than one row above its target share. `None` when no
/// available class lags its share (the episode contributes no more rows).
pub fn pick_class(counts: [usize; 3], available: [bool; 3]) -> Option<usize> {
    let n: usize = counts.iter().sum();
    (0..3)
        .filter(|&c| available[c])
        .map(|c| (c, GEAR_MIX[c] * (n + 1) as f64 - counts[c] as f64))
        .filter(|&(_, d)| d > 1e-9)
        .fold(None, |best: Option<(usize, f64)>, (c, d)| match best {
            Some((_, bd)) if bd >= d => best,
            _ => Some((c, d)),
        })
        .map(|(c, _)| c)
}

/// One candidate row: the sample and its GEAR anchor with the goal map.
#[derive(Debug, Clone)]
pub struct GearRow {
    /// The sample (prompt, images, id).
    pub sample: Sample,
    /// Its anchor.
    pub anchor: Anchor,
    /// The anchor's goal reward map.
    pub map: GoalMap,
    /// Instance id → category of the anchor's grounded entities (for C_t's mask test).
    pub categories: std::collections::BTreeMap<u16, String>,
}

/// What the RL set holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GearRlSummary {
    /// Rows written.
    pub rows: usize,
    /// Rows per action, MOVE / TURN / STOP.
    pub by_action: [usize; 3],
    /// Achieved shares, MOVE / TURN / STOP.
    pub mix: [f64; 3],
    /// The GEAR set's own summary; its `dir` is relative to the export (`gear`).
    pub gear_set: GearSetSummary,
}

/// Writes `DIR/gear/` and `DIR/gear_prompts.jsonl` (module docs).
#[derive(Debug)]
pub struct GearRlSetWriter {
    root: PathBuf,
    set: GearSetWriter,
    prompts_path: PathBuf,
    prompts: BufWriter<File>,
    counts: [usize; 3],
    split: String,
}

fn io(path: &Path, e: impl std::fmt::Display) -> EnvError {
    EnvError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

impl GearRlSetWriter {
    /// Starts the set inside export directory `dir` (the `gear/` subdirectory must not hold a set yet).
    pub fn create(dir: impl AsRef<Path>, split: &str) -> Result<Self> {
        let dir = dir.as_ref();
        let set = GearSetWriter::create(dir.join(GEAR_DIR))?;
        let prompts_path = dir.join(GEAR_PROMPTS_FILE);
        let prompts = BufWriter::new(File::create(&prompts_path).map_err(|e| io(&prompts_path, e))?);
        Ok(Self {
            root: dir.to_path_buf(),
            set,
            prompts_path,
            prompts,
            counts: [0; 3],
            split: split.to_owned(),
        })
    }

    /// Rows per action so far, MOVE / TURN / STOP.
    pub fn counts(&self) -> [usize; 3] {
        self.counts
    }

    /// Takes up to [`ROWS_PER_EPISODE`] of one episode's candidate `rows` by [`pick_class`] and writes them.
    pub fn push_episode(&mut self, rows: &[GearRow]) -> Result<usize> {
        let mut used = vec![false; rows.len()];
        let mut taken = 0;
        while taken < ROWS_PER_EPISODE {
            let mut available = [false; 3];
            for (r, u) in rows.iter().zip(&used) {
                if !u {
                    available[action_class(&r.sample.decision.action)] = true;
                }
            }
            let Some(class) = pick_class(self.counts, available) else {
                break;
            };
            let Some(i) = (0..rows.len()).find(|&i| !used[i] && action_class(&rows[i].sample.decision.action) == class)
            else {
                break;
            };
            used[i] = true;
            self.push(&rows[i])?;
            taken += 1;
        }
        Ok(taken)
    }

    /// Writes one row: the anchor and map into the GEAR set under the sample id, with the prompt's
    /// parts in `meta` (`instruction`, `subtasks`, `history`, `gold_text` = the exported response)
    /// and its context images (decoded from the export's PNG files, which must already be written)
    /// as the anchor's `context.npy`; the prompt row into `gear_prompts.jsonl`.
    pub fn push(&mut self, row: &GearRow) -> Result<()> {
        let s = &row.sample;
        let meta = serde_json::json!({
            "episode_id": s.episode_id,
            "anchor_index": s.anchor_index,
            "anchor_kind": s.anchor_kind,
            "split": self.split,
            "instruction": s.instruction,
            "subtasks": s.subtasks,
            "history": s.history,
            "gold_text": s.response,
            "prompt_images": s.images(),
        });
        let (w, h) = (row.anchor.obs.width_px, row.anchor.obs.height_px);
        let mut context = Vec::with_capacity(s.context_images.len());
        for rel in &s.context_images {
            let path = self.root.join(rel);
            let (cw, ch, rgb) = decode_png_rgb(&path).map_err(|e| io(&path, e))?;
            if (cw, ch) != (w, h) {
                return Err(io(
                    &path,
                    format!("context image is {cw}x{ch}, the anchor's stitched view is {w}x{h}"),
                ));
            }
            context.push(rgb);
        }
        let context: Vec<&[u8]> = context.iter().map(Vec::as_slice).collect();
        self.set
            .push_with_context(&row.anchor, &row.map, &s.id, meta, &row.categories, &context)?;
        let gold = serde_json::to_value(&s.decision.action).map_err(|e| io(&self.prompts_path, e))?;
        let line = serde_json::json!({
            "anchor_id": s.id,
            "episode_id": s.episode_id,
            "action": s.decision.action.name(),
            "prompt": s.trl_prompt(),
            "images": s.images(),
            "data_source": "gvln/gear",
            "ability": "vln",
            "reward_model": {"style": "rule", "ground_truth": {"action": gold, "subtask": s.decision.subtask}},
            "extra_info": {"anchor_id": s.id, "gear_set": GEAR_DIR, "split": self.split},
        });
        let text = serde_json::to_string(&line).map_err(|e| io(&self.prompts_path, e))?;
        writeln!(self.prompts, "{text}").map_err(|e| io(&self.prompts_path, e))?;
        self.counts[action_class(&s.decision.action)] += 1;
        Ok(())
    }

    /// Finishes both files.
    pub fn finish(mut self) -> Result<GearRlSummary> {
        self.prompts.flush().map_err(|e| io(&self.prompts_path, e))?;
        let mut gear_set = self.set.finish()?;
        // relative to the export, like every path in it: stats.json then reads the same wherever
        // the export was written (and however `--out` was spelled)
        gear_set.dir = GEAR_DIR.into();
        let rows: usize = self.counts.iter().sum();
        let mix = self
            .counts
            .map(|c| if rows == 0 { 0.0 } else { c as f64 / rows as f64 });
        Ok(GearRlSummary {
            rows,
            by_action: self.counts,
            mix,
            gear_set,
        })
    }
}

/// Decodes an 8-bit RGB PNG (what the export writes) into `(width, height, rgb)`; `Err` says why
/// a file does not qualify.
/// Decodes an 8-bit RGB PNG (what the export writes) to `(width, height, pixels)`; `Err` says why it
/// cannot (unreadable, not a PNG, another colour type or bit depth).
pub fn decode_png_rgb(path: &Path) -> std::result::Result<(u32, u32, Vec<u8>), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .map_err(|e| format!("not a PNG: {e}"))?;
    let size = reader.output_buffer_size().ok_or("PNG too large")?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("PNG does not decode: {e}"))?;
    if (info.color_type, info.bit_depth) != (png::ColorType::Rgb, png::BitDepth::Eight) {
        return Err(format!(
            "PNG is {:?} {:?}, an 8-bit RGB image is needed",
            info.color_type, info.bit_depth
        ));
    }
    buf.truncate(info.buffer_size());
    Ok((info.width, info.height, buf))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pick_class_follows_the_mix_and_never_overshoots() {
        // With every class always available, 100 picks give exactly 50/30/20.
        let mut counts = [0usize; 3];
        for _ in 0..100 {
            let c = pick_class(counts, [true; 3]).unwrap();
            counts[c] += 1;
            let n: usize = counts.iter().sum();
            for k in 0..3 {
                assert!(counts[k] as f64 <= GEAR_MIX[k] * n as f64 + 1.0, "{counts:?}");
            }
        }
        assert_eq!(counts, [50, 30, 20]);
        // STOP alone is taken only while it lags its 20%.
        assert_eq!(pick_class([0, 0, 0], [false, false, true]), Some(2));
        assert_eq!(pick_class([0, 0, 1], [false, false, true]), None);
        assert_eq!(pick_class([5, 3, 1], [false, false, true]), Some(2));
        assert_eq!(pick_class([1, 1, 1], [false, false, false]), None);
    }

    #[test]
    fn gear_slots_spread_evenly() {
        let slots: Vec<usize> = (0..100).filter(|&i| gear_slot(i, 100, 100)).collect();
        assert_eq!(slots.len(), 20);
        assert!(slots.windows(2).all(|w| w[1] - w[0] == 5), "{slots:?}");
        assert_eq!((0..10).filter(|&i| gear_slot(i, 10, 1000)).count(), 10);
        assert!(!gear_slot(0, 10, 0));
    }
}
