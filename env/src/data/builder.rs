//! [`DatasetBuilder`]: `gvln data build` — generate a split's episodes, replay them with the
//! [`DataEngine`], export filtered samples ([`EpisodeExporter`]) and write the trainers' formats.
//!
//! ```text
//! OUT/samples.jsonl        one line per sample: id, episode, anchor, action, teacher status, motion, images, response
//! OUT/sharegpt.json        LLaMA-Factory (+ OUT/dataset_info.json)                 [--format sharegpt]
//! OUT/swift.jsonl          ms-swift                                                [--format swift]
//! OUT/gear/                GEAR set (anchors with reward maps) + OUT/gear_prompts.jsonl   [--format gear]
//! OUT/images/<episode>/    NNN_raw.png, NNN_memory.png, NNN_clean.png, ctx_SSSSS.png
//! OUT/stats.json           BuildStats
//! ```
//! Episodes are replayed in parallel on the current rayon pool, houses scheduled in fixed windows of
//! episodes, and written in episode order by a thread of their own ([`DataEngine::stream_episodes`]), so
//! every output byte is the same for any thread count.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::build_stats::{BuildStats, CountSummary};
use super::export::{EpisodeDrop, EpisodeExport, EpisodeExporter};
use super::filters::{FilterReason, SampleFilter};
use super::gear_rl_set::{candidate_order, gear_slot, GearQuota, GearRlSetWriter, GearRow};
use super::sharegpt_writer::SharegptWriter;
use super::swift_writer::SwiftWriter;
use super::teacher::{Teacher, TeacherStatus};
use super::{DataEngine, DataEngineConfig, ReplayedEpisode};
use crate::gear::{GearConfig, GoalMap, SupportParams, MAP_H, MAP_W};
use crate::protocol::{Action, GroundingKind};
use crate::task::{EpisodeGenerator, Split};
use crate::{EnvError, Result};

/// The index file of every build.
pub const SAMPLES_FILE: &str = "samples.jsonl";
/// The statistics file.
pub const STATS_FILE: &str = "stats.json";

/// Which formats a build writes (`samples.jsonl` and the images always).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ExportFormats {
    /// LLaMA-Factory sharegpt.
    pub sharegpt: bool,
    /// ms-swift jsonl.
    pub swift: bool,
    /// The GEAR RL set.
    pub gear: bool,
}

impl Default for ExportFormats {
    fn default() -> Self {
        Self {
            sharegpt: true,
            swift: true,
            gear: true,
        }
    }
}

impl ExportFormats {
    /// Parses a comma-separated list of `sharegpt`, `swift`, `gear`.
    pub fn parse(list: &str) -> Result<Self> {
        let mut f = Self {
            sharegpt: false,
            swift: false,
            gear: false,
        };
        let bad = |reason: String| EnvError::Config {
            field: "format".into(),
            reason,
        };
        for name in list.split(',').map(str::trim) {
            let slot = match name {
                "sharegpt" => &mut f.sharegpt,
                "swift" => &mut f.swift,
                "gear" => &mut f.gear,
                "" => {
                    return Err(bad(format!(
                        "{list:?} has an empty entry; expected a list of sharegpt, swift, gear"
                    )))
                }
                other => return Err(bad(format!("unknown format {other:?}; expected sharegpt, swift, gear"))),
            };
            if *slot {
                return Err(bad(format!("{name} is listed twice in {list:?}")));
            }
            *slot = true;
        }
        Ok(f)
    }

    /// The enabled names.
    pub fn names(&self) -> Vec<String> {
        [("sharegpt", self.sharegpt), ("swift", self.swift), ("gear", self.gear)]
            .into_iter()
            .filter(|(_, on)| *on)
            .map(|(n, _)| n.to_owned())
            .collect()
    }
}

/// Settings of a build.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildConfig {
    /// The split to generate episodes from.
    pub split: Split,
    /// Episodes to generate (> 0).
    pub episodes: usize,
    /// The build seed (episodes, stopping radii, phrasing, GEAR sampling).
    pub seed: u64,
    /// The formats.
    pub formats: ExportFormats,
    /// Target size of the GEAR RL set, rows (about; see `gear_rl_set.rs`).
    pub gear_rows: usize,
    /// Episodes per scheduling window of [`DataEngine::stream_episodes`] (bounds the results that wait
    /// for an earlier episode's; does not change the output).
    pub chunk_episodes: usize,
    /// The data engine's settings.
    pub engine: DataEngineConfig,
}

impl BuildConfig {
    /// Defaults for `episodes` episodes of `split`: every format, a GEAR set of about one row per episode.
    pub fn new(split: Split, episodes: usize, seed: u64) -> Self {
        Self {
            split,
            episodes,
            seed,
            formats: ExportFormats::default(),
            gear_rows: episodes,
            chunk_episodes: 64,
            engine: DataEngineConfig::default(),
        }
    }
}

/// Builds datasets (module docs).
pub struct DatasetBuilder {
    cfg: BuildConfig,
    engine: DataEngine,
}

fn io(path: &Path, e: impl std::fmt::Display) -> EnvError {
    EnvError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// What one episode's worker returns to the writer.
struct Done {
    /// Seconds spent exporting (verbalizer, teacher, filters, images, GEAR rows), not replaying.
    export_s: f64,
    export: EpisodeExport,
    gear: Vec<GearRow>,
    image_bytes: u64,
}

impl DatasetBuilder {
    /// A builder; errors on a bad config.
    pub fn new(cfg: BuildConfig) -> Result<Self> {
        if cfg.episodes == 0 {
            return Err(EnvError::Config {
                field: "episodes".into(),
                reason: "must be > 0".into(),
            });
        }
        if cfg.chunk_episodes == 0 {
            return Err(EnvError::Config {
                field: "chunk_episodes".into(),
                reason: "must be > 0".into(),
            });
        }
        let engine = DataEngine::new(cfg.engine.clone())?;
        Ok(Self { cfg, engine })
    }

    /// Builds into `out` (created; must not hold files yet). `progress` is called with the number of
    /// episodes done so far. Returns the statistics (also written to `OUT/stats.json`).
    pub fn build(
        &self,
        out: &Path,
        teacher: Option<&dyn Teacher>,
        progress: Option<&(dyn Fn(usize) + Sync)>,
    ) -> Result<BuildStats> {
        let t0 = Instant::now();
        if out.exists() {
            let mut entries = std::fs::read_dir(out).map_err(|e| io(out, e))?;
            if entries.next().is_some() {
                return Err(EnvError::Invalid(format!(
                    "{} is not empty; build into a new directory",
                    out.display()
                )));
            }
        }
        std::fs::create_dir_all(out.join("images")).map_err(|e| io(out, e))?;
        let cfg = &self.cfg;
        let ecfg = self.engine.config();
        let set = EpisodeGenerator::new(ecfg.episodes.clone())?.generate(
            cfg.split,
            cfg.episodes,
            ecfg.instruction_style,
            cfg.seed,
        )?;
        let index_of: HashMap<String, usize> = set
            .episodes
            .iter()
            .enumerate()
            .map(|(i, e)| (e.episode_id.clone(), i))
            .collect();

        let samples_path = out.join(SAMPLES_FILE);
        let mut index = BufWriter::new(File::create(&samples_path).map_err(|e| io(&samples_path, e))?);
        let mut sharegpt = cfg.formats.sharegpt.then(|| SharegptWriter::create(out)).transpose()?;
        let mut swift = cfg.formats.swift.then(|| SwiftWriter::create(out)).transpose()?;
        let mut gear = cfg
            .formats
            .gear
            .then(|| GearRlSetWriter::create(out, cfg.split.name()))
            .transpose()?;
        let exporter = EpisodeExporter {
            teacher,
            filter: SampleFilter::default(),
            seed: cfg.seed,
        };
        let mut stats = BuildStats {
            split: cfg.split.name().to_owned(),
            seed: cfg.seed,
            episodes: set.episodes.len(),
            formats: cfg.formats.names(),
            threads: rayon::current_num_threads(),
            ..Default::default()
        };
        let (mut per_episode, mut groundings, mut marks, mut hist, mut ctx) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let done_count = AtomicUsize::new(0);
        let gear_on = cfg.formats.gear;
        let episode = |replay| {
            let t = Instant::now();
            let r = self.episode(&exporter, replay, out, &index_of, gear_on).map(|mut d| {
                d.export_s = t.elapsed().as_secs_f64();
                d
            });
            let n = done_count.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = progress {
                p(n);
            }
            r
        };
        // Files are written in episode order on the stream's own thread while the workers replay.
        self.engine
            .stream_episodes(&set, cfg.seed, cfg.chunk_episodes, episode, |i, r: Result<Done>| {
                let d = r?;
                let ep = &set.episodes[i];
                stats.export_cpu_s += d.export_s;
                let ex = d.export;
                stats.anchors_labelled += ex.anchors;
                stats.frames_rendered += ex.frames_rendered;
                for r in &ex.engine_drops {
                    *stats.engine_drops.entry(r.as_str().to_owned()).or_default() += 1;
                }
                for (_, f) in &ex.filtered {
                    *stats.filter_drops.entry(f.reason.as_str().to_owned()).or_default() += 1;
                    if f.reason == FilterReason::TeacherStatus {
                        *stats.teacher_status.entry("failed".to_owned()).or_default() += 1;
                        if stats.teacher_errors.len() < 5 && !stats.teacher_errors.contains(&f.message) {
                            stats.teacher_errors.push(f.message.clone());
                        }
                    }
                }
                if let Some(drop) = ex.episode_drop {
                    *stats.episode_drops.entry(drop.as_str().to_owned()).or_default() += 1;
                    if drop == EpisodeDrop::ReplayError && stats.replay_errors.len() < 5 {
                        let msg = ex.error.clone().unwrap_or_default();
                        stats.replay_errors.push(format!("{}: {msg}", ep.episode_id));
                    }
                    return Ok(());
                }
                stats.episodes_exported += 1;
                per_episode.push(ex.samples.len());
                stats.image_bytes += d.image_bytes;
                stats.images += ex.images.len();
                stats.images_reused += ex.images_reused;
                for s in &ex.samples {
                    stats.samples += 1;
                    *stats.action_mix.entry(s.decision.action.name().to_owned()).or_default() += 1;
                    if matches!(s.decision.action, Action::Turn { target: Some(_), .. }) {
                        stats.turns_with_target += 1;
                    }
                    *stats.anchor_kinds.entry(s.anchor_kind.as_str().to_owned()).or_default() += 1;
                    let obj = s
                        .decision
                        .groundings
                        .iter()
                        .filter(|g| g.kind == GroundingKind::Obj)
                        .count();
                    let prev = s
                        .decision
                        .groundings
                        .iter()
                        .filter(|g| g.kind == GroundingKind::PrevObj)
                        .count();
                    stats.obj_tags += obj;
                    stats.prev_obj_tags += prev;
                    groundings.push(obj + prev);
                    marks.push(s.memory_marks);
                    hist.push(s.history.len());
                    ctx.push(s.context_images.len());
                    let status = match &s.teacher {
                        TeacherStatus::Template => "template",
                        TeacherStatus::Rewritten { .. } => "rewritten",
                        TeacherStatus::Failed { .. } => "failed",
                    };
                    *stats.teacher_status.entry(status.to_owned()).or_default() += 1;
                    let line = serde_json::to_string(s).map_err(|e| io(&samples_path, e))?;
                    writeln!(index, "{line}").map_err(|e| io(&samples_path, e))?;
                    if let Some(w) = sharegpt.as_mut() {
                        w.push(s)?;
                    }
                    if let Some(w) = swift.as_mut() {
                        w.push(s)?;
                    }
                }
                if let Some(w) = gear.as_mut() {
                    w.push_episode(&d.gear)?;
                }
                Ok(())
            })?;
        index.flush().map_err(|e| io(&samples_path, e))?;
        if let Some(w) = sharegpt {
            w.finish()?;
        }
        if let Some(w) = swift {
            w.finish()?;
        }
        if let Some(w) = gear {
            stats.gear = Some(w.finish()?);
        }
        stats.anchors_per_episode = CountSummary::of(&per_episode);
        stats.groundings_per_sample = CountSummary::of(&groundings);
        stats.memory_marks_per_sample = CountSummary::of(&marks);
        stats.history_turns_per_sample = CountSummary::of(&hist);
        stats.context_images_per_sample = CountSummary::of(&ctx);
        stats.seconds = t0.elapsed().as_secs_f64();
        stats.samples_per_s = stats.samples as f64 / stats.seconds.max(1e-9);
        let path = out.join(STATS_FILE);
        let text = serde_json::to_string_pretty(&stats).map_err(|e| io(&path, e))?;
        std::fs::write(&path, text + "\n").map_err(|e| io(&path, e))?;
        Ok(stats)
    }

    /// One episode: export, write its images, and build its GEAR candidate rows.
    fn episode(
        &self,
        exporter: &EpisodeExporter<'_>,
        replay: Result<ReplayedEpisode>,
        out: &Path,
        index_of: &HashMap<String, usize>,
        gear_on: bool,
    ) -> Result<Done> {
        let replay = match replay {
            Ok(r) => r,
            Err(e) => {
                return Ok(Done {
                    export_s: 0.0,
                    export: EpisodeExport {
                        episode_drop: Some(EpisodeDrop::ReplayError),
                        error: Some(e.to_string()),
                        ..Default::default()
                    },
                    gear: Vec::new(),
                    image_bytes: 0,
                })
            }
        };
        let (mut export, candidates) = exporter.export(&replay)?;
        let mut image_bytes = 0u64;
        for img in export.images.iter_mut() {
            let path = out.join(&img.path);
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
            }
            std::fs::write(&path, &img.png).map_err(|e| io(&path, e))?;
            image_bytes += img.png.len() as u64;
            img.png = Vec::new();
        }
        let mut gear = Vec::new();
        let ep_index = index_of.get(&replay.episode.episode_id).copied().unwrap_or(0);
        if gear_on && !export.samples.is_empty() && gear_slot(ep_index, self.cfg.episodes, self.cfg.gear_rows) {
            let gcfg = GearConfig::default();
            let support = SupportParams::default();
            let empty = vec![0u8; MAP_H * MAP_W];
            let build_row = |i: usize| -> Result<Option<GearRow>> {
                let c = &candidates[i];
                let anchor = c.record.gear_anchor(&replay, c.previous_reasoning.clone())?;
                // Anchors without a pixel goal (TURN without target, STOP) carry an empty map: their reward
                // does not read it. A target whose map cannot be built (no depth at the gold point) is skipped.
                let map = match anchor.gold_action.target() {
                    None => GoalMap::from_parts(&empty, &empty, &empty)?,
                    Some(t) => match anchor.goal_map(&gcfg, &support) {
                        Ok(m) if m.retains(t.point, &gcfg) => m,
                        _ => return Ok(None),
                    },
                };
                let categories = c
                    .record
                    .entities
                    .iter()
                    .map(|e| (e.instance_id, e.label.clone()))
                    .collect();
                Ok(Some(GearRow {
                    sample: export.samples[c.sample].clone(),
                    anchor,
                    map,
                    categories,
                }))
            };
            let seed = self.cfg.seed ^ (ep_index as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
            let order = candidate_order(&export.samples, seed);
            let mut rows: Vec<(usize, GearRow)> = Vec::new();
            for (class, pool) in order.iter().enumerate() {
                let mut kept = 0;
                for &i in pool {
                    if kept == GearQuota::CANDIDATES[class] {
                        break;
                    }
                    // The retention rule needs the map, so candidates are built until enough pass.
                    if let Some(row) = build_row(i)? {
                        rows.push((i, row));
                        kept += 1;
                    }
                }
            }
            rows.sort_by_key(|(i, _)| *i);
            gear = rows.into_iter().map(|(_, r)| r).collect();
        }
        self.engine.recycle_frames(replay.frames);
        Ok(Done {
            export_s: 0.0,
            export,
            gear,
            image_bytes,
        })
    }
}
