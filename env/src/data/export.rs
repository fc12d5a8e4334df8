//! [`EpisodeExporter`]: turns one [`ReplayedEpisode`] into filtered [`Sample`]s with their images
//! (paper appendix "Export and quality control").
//!
//! Per retained anchor, in step order:
//! 1. facts → [`Verbalizer`] (phrasing seed `mix(seed, episode, anchor)`) → optional [`Teacher`];
//! 2. the input images are rendered: the raw stitched panorama, the visual-memory image (the panorama with
//!    panel seams and the historical key objects of [`AnchorRecord::historical_entities`] marked where their
//!    world points reproject now) and the same rendering without the marks, plus up to 3 between-anchor
//!    context frames ([`AnchorRecord::context_frames`]);
//! 3. the sample gets at most the 3 previous *retained* responses of the episode as history;
//! 4. [`SampleFilter::check`]; a retained response joins the episode's memory only now, after its input was
//!    rendered, so no sample sees its own labels.
//!
//! An episode whose STOP did not survive — no STOP label from the replay, or the STOP sample filtered — is
//! dropped whole (no samples, no images).

use std::collections::BTreeSet;

use gvln_sim::math::Vec3;
use gvln_sim::sensor::{Observation, StitchedLayout};
use gvln_sim::viz::Canvas;
use serde::{Deserialize, Serialize};

use super::anchor_record::AnchorRecord;
use super::data_engine::hash_str;
use super::filters::{FilterFailure, SampleFilter};
use super::image_dedup::ImageDedup;
use super::png_encoder::PngEncoder;
use super::replayed_episode::{DropReason, ReplayedEpisode};
use super::sample::Sample;
use super::teacher::{apply_teacher, Teacher, TeacherRequest};
use super::verbalizer::{Mention, VerbalFacts, Verbalizer};
use crate::protocol::{nu, Action, MotionSummary, MAX_CONTEXT_IMAGES, MAX_HISTORY_TURNS};
use crate::{EnvError, Result};

/// Colour of the historical key-object marks on the memory image.
pub const MEMORY_MARK_RGB: [u8; 3] = [255, 176, 0];
/// Colour of the panel seams on the memory image.
const SEAM_RGB: [u8; 3] = [250, 250, 250];
/// At most this many remembered labels are recalled in History Recall (most recent kept).
const MAX_RECALLED: usize = 4;

/// An encoded image file of the export.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageFile {
    /// Path relative to the export directory.
    pub path: String,
    /// PNG bytes.
    pub png: Vec<u8>,
}

/// Why a whole episode produced no samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeDrop {
    /// The replay failed (house, ground truth or executor error).
    ReplayError,
    /// The replay gave no STOP label (`ReplayedEpisode::stop_survived` false).
    StopNotLabelled,
    /// The STOP sample was filtered.
    StopFiltered,
}

impl EpisodeDrop {
    /// The snake_case name.
    pub fn as_str(self) -> &'static str {
        match self {
            EpisodeDrop::ReplayError => "replay_error",
            EpisodeDrop::StopNotLabelled => "stop_not_labelled",
            EpisodeDrop::StopFiltered => "stop_filtered",
        }
    }
}

/// One exported sample's GEAR ingredients (kept only for the rows the build samples).
#[derive(Debug, Clone)]
pub struct GearCandidate {
    /// Index of the sample in [`EpisodeExport::samples`].
    pub sample: usize,
    /// The anchor's record (for [`AnchorRecord::gear_anchor`]).
    pub record: AnchorRecord,
    /// The think text of the previous retained response, the anchor's `previous_reasoning`.
    pub previous_reasoning: Option<String>,
}

/// The export of one episode.
#[derive(Debug, Clone, Default)]
pub struct EpisodeExport {
    /// The episode's id.
    pub episode_id: String,
    /// The retained samples, in anchor order (empty when the episode was dropped).
    pub samples: Vec<Sample>,
    /// The image files of the retained samples.
    pub images: Vec<ImageFile>,
    /// Image references of the retained samples that named an earlier file with the same pixels.
    pub images_reused: usize,
    /// Anchors the replay labelled.
    pub anchors: usize,
    /// Stitched frames the replay's labelling rendered ([`ReplayedEpisode::frames_rendered`]).
    pub frames_rendered: usize,
    /// Samples filtered: `(sample id, failure)`.
    pub filtered: Vec<(String, FilterFailure)>,
    /// Candidate anchors the engine dropped, by reason.
    pub engine_drops: Vec<DropReason>,
    /// Set when the whole episode was dropped.
    pub episode_drop: Option<EpisodeDrop>,
    /// The replay error, when `episode_drop` is `ReplayError`.
    pub error: Option<String>,
}

/// Exports episodes (cheap to share across threads).
#[derive(Clone, Copy)]
pub struct EpisodeExporter<'a> {
    /// The teacher, if any.
    pub teacher: Option<&'a dyn Teacher>,
    /// The filters.
    pub filter: SampleFilter,
    /// The build seed (phrasing streams derive from it).
    pub seed: u64,
}

/// A file-name-safe form of an id: `[A-Za-z0-9_.-]` kept, anything else `_`.
pub fn safe_id(id: &str) -> String {
    let s: String = id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s == "." || s == ".." {
        format!("_{s}")
    } else {
        s
    }
}

fn mix(a: u64, b: u64) -> u64 {
    // splitmix64 finaliser over the pair: independent streams per (episode, anchor).
    let mut z = a ^ b.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// PNG bytes of an RGB8 image: `png`'s file with `Compression::Fastest` (the export is bound by
/// encoding), written by [`PngEncoder`] when it reproduces that stream and by `png` otherwise.
pub fn encode_png(width_px: u32, height_px: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    if let Some(enc) = PngEncoder::shared() {
        if let Some(bytes) = enc.encode(width_px, height_px, rgb)? {
            return Ok(bytes);
        }
    }
    encode_png_with_png(width_px, height_px, rgb)
}

/// [`encode_png`] through the `png` crate itself (the reference [`PngEncoder`] reproduces).
pub fn encode_png_with_png(width_px: u32, height_px: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    let bad = |e: png::EncodingError| EnvError::Invalid(format!("png encoding: {e}"));
    let mut out = Vec::with_capacity(rgb.len() / 4);
    {
        let mut enc = png::Encoder::new(&mut out, width_px, height_px);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // fdeflate's ultra-fast mode with the Up filter (`Compression::Fastest`): ~2x faster than `Fast`
        // (which filters every row adaptively), lossless like every PNG setting.
        enc.set_compression(png::Compression::Fastest);
        let mut w = enc.write_header().map_err(bad)?;
        w.write_image_data(rgb).map_err(bad)?;
        w.finish().map_err(bad)?;
    }
    Ok(out)
}

/// The verbalizer facts of `record`; `remembered` holds the labels grounded at earlier anchors.
pub fn verbal_facts(record: &AnchorRecord, remembered: &[String]) -> VerbalFacts {
    let f = &record.facts;
    let mut subtasks = f.completed_subtasks.clone();
    subtasks.push(record.subtask.clone());
    subtasks.extend(f.remaining_subtasks.iter().cloned());
    let split = f.checklist_done.min(f.checklist.len());
    VerbalFacts {
        motion: record.motion_since_previous.unwrap_or(MotionSummary::STILL),
        current_subtask: f.completed_subtasks.len(),
        subtasks,
        all_complete: matches!(record.action, Action::Stop),
        checklist_done: f.checklist[..split].to_vec(),
        checklist_open: f.checklist[split..].to_vec(),
        room: f.room_now.clone(),
        mentions: record
            .entities
            .iter()
            .map(|e| Mention {
                label: e.label.clone(),
                point: e.point,
                recalled: e.reappeared,
            })
            .collect(),
        remembered: remembered.to_vec(),
        action: record.action.clone(),
    }
}

/// Draws the visual-memory rendering of `obs`: panel seams, and with `marks` each historical key object
/// (label, world point) that reprojects into the view at `pose` as a ring with its label. Returns the RGB
/// and how many marks were drawn.
pub fn render_memory(
    obs: &Observation,
    rig: &gvln_sim::sensor::CameraRig,
    world_from_base: &gvln_sim::math::Pose,
    marks: &[(String, [f32; 3])],
) -> Result<(Vec<u8>, usize)> {
    let mut c = Canvas::from_rgb(obs.width_px, obs.height_px, obs.rgb.clone())?;
    let layout: &StitchedLayout = rig.layout();
    for p in 1..layout.panel_count() {
        let x = layout.panel_x_offset_px(p) as f32;
        c.line([x, 0.0], [x, obs.height_px as f32], 1.0, SEAM_RGB, 0.6);
    }
    let mut drawn = 0;
    for (label, w) in marks {
        let Some(pr) = rig.project_world_point(world_from_base, Vec3::new(w[0], w[1], w[2]))? else {
            continue;
        };
        let x = layout.panel_x_offset_px(pr.image.panel) as f32 + pr.image.u_px;
        let y = pr.image.v_px;
        c.ring([x, y], 8.0, 2.0, MEMORY_MARK_RGB, 1.0);
        c.draw_text_halo(x as i64 + 10, y as i64 - 3, label, 1, MEMORY_MARK_RGB, [0, 0, 0]);
        drawn += 1;
    }
    Ok((c.data().to_vec(), drawn))
}

impl EpisodeExporter<'_> {
    /// Exports `replay` (module docs). `Err` only for an internal failure (image encoding, a frame index out
    /// of range); filtered samples and dropped episodes are reported in the result.
    pub fn export(&self, replay: &ReplayedEpisode) -> Result<(EpisodeExport, Vec<GearCandidate>)> {
        let ep = &replay.episode;
        let mut out = EpisodeExport {
            episode_id: ep.episode_id.clone(),
            anchors: replay.anchors.len(),
            frames_rendered: replay.frames_rendered,
            engine_drops: replay.dropped.iter().map(|(_, r)| *r).collect(),
            ..Default::default()
        };
        if !replay.stop_survived {
            out.episode_drop = Some(EpisodeDrop::StopNotLabelled);
            return Ok((out, Vec::new()));
        }
        let eid = safe_id(&ep.episode_id);
        let ep_seed = mix(self.seed, hash_str(&ep.episode_id));
        let layout = replay.rig.layout();
        let mut history: Vec<String> = Vec::new();
        let mut last_think: Option<String> = None;
        let mut remembered: Vec<String> = Vec::new();
        let mut established: BTreeSet<u32> = BTreeSet::new();
        let mut dedup = ImageDedup::new();
        let mut gear = Vec::new();
        let mut stop_ok = false;
        let frame_of = |i: usize| {
            replay.frame(i).ok_or_else(|| {
                EnvError::Invalid(format!(
                    "episode {}: frame {i} of {} is missing",
                    ep.episode_id,
                    replay.frames.len()
                ))
            })
        };
        for record in &replay.anchors {
            let id = format!("{eid}_{:03}", record.index);
            let obs = frame_of(record.frame)?;
            let facts = verbal_facts(record, &remembered[remembered.len().saturating_sub(MAX_RECALLED)..]);
            let draft = Verbalizer.verbalize(&facts, mix(ep_seed, record.index as u64))?;
            let request = TeacherRequest {
                instruction: &ep.instruction.text,
                facts: &facts,
                draft: &draft,
            };
            let (decision, teacher) = apply_teacher(self.teacher, &request);

            // Input side first: images from the frame and from entities of earlier anchors only.
            let pose = record.pose.world_from_base();
            let marks: Vec<(String, [f32; 3])> = record
                .historical_entities
                .iter()
                .map(|e| (e.label.clone(), e.world_m))
                .collect();
            let memory_from_past = record
                .historical_entities
                .iter()
                .all(|e| established.contains(&e.track_id));
            // The clean variant equals the memory rendering when no mark was drawn: render it only otherwise.
            let (memory_rgb, memory_marks) = render_memory(obs, &replay.rig, &pose, &marks)?;
            let clean_rgb = if memory_marks > 0 {
                Some(render_memory(obs, &replay.rig, &pose, &[])?.0)
            } else {
                None
            };
            let dir = format!("images/{eid}");
            let (w, h) = (obs.width_px, obs.height_px);
            let mut images = Vec::new();
            let raw_path = dedup.file(
                &format!("{dir}/{:03}_raw.png", record.index),
                w,
                h,
                obs.rgb.as_slice(),
                &mut images,
            )?;
            let clean_name = format!("{dir}/{:03}_clean.png", record.index);
            let memory_name = format!("{dir}/{:03}_memory.png", record.index);
            let (clean_path, memory_path) = match clean_rgb {
                Some(clean) => {
                    let c = dedup.file(&clean_name, w, h, clean, &mut images)?;
                    (c, dedup.file(&memory_name, w, h, memory_rgb, &mut images)?)
                }
                // no mark drawn: the memory rendering is the clean variant's pixels
                None => {
                    let c = dedup.file(&clean_name, w, h, memory_rgb, &mut images)?;
                    let m = dedup.same_as(&c);
                    (c, m)
                }
            };
            let mut context_images = Vec::new();
            for &f in record.context_frames.iter().rev().take(MAX_CONTEXT_IMAGES).rev() {
                let fo = frame_of(f)?;
                let step = replay.frame_steps.get(f).copied().unwrap_or(f);
                let p = dedup.file(
                    &format!("{dir}/ctx_{step:05}.png"),
                    fo.width_px,
                    fo.height_px,
                    fo.rgb.as_slice(),
                    &mut images,
                )?;
                context_images.push(p);
            }
            let sample = Sample {
                id: id.clone(),
                episode_id: ep.episode_id.clone(),
                anchor_index: record.index,
                anchor_kind: record.kind,
                instruction: ep.instruction.text.clone(),
                subtasks: facts.subtasks.clone(),
                history: history[history.len().saturating_sub(MAX_HISTORY_TURNS)..].to_vec(),
                context_images,
                memory_image: memory_path,
                raw_image: raw_path,
                clean_image: clean_path,
                memory_marks,
                response: decision.to_text(),
                decision,
                teacher,
                motion: facts.motion,
            };
            // Later anchors may mark this anchor's entities and recall their labels, whatever the filter says:
            // they were observed.
            for e in &record.entities {
                established.insert(e.track_id);
                if !remembered.iter().any(|l| nu(l) == nu(&e.label)) {
                    remembered.push(e.label.clone());
                }
            }
            match self.filter.check(&sample, Some((obs, layout)), memory_from_past) {
                Err(f) => {
                    dedup.discard();
                    out.filtered.push((id, f));
                }
                Ok(()) => {
                    // The response joins the memory only after its own input was rendered.
                    let previous_reasoning = last_think.replace(sample.decision.think.clone());
                    history.push(sample.response.clone());
                    stop_ok |= matches!(sample.decision.action, Action::Stop);
                    gear.push(GearCandidate {
                        sample: out.samples.len(),
                        record: record.clone(),
                        previous_reasoning,
                    });
                    out.samples.push(sample);
                    out.images.append(&mut images);
                    out.images_reused += dedup.commit();
                }
            }
        }
        if !stop_ok {
            out.episode_drop = Some(EpisodeDrop::StopFiltered);
            out.samples.clear();
            out.images.clear();
            out.images_reused = 0;
            gear.clear();
        }
        Ok((out, gear))
    }
}
