//! [`audit_dir`]: the offline audit of an export (`gvln data audit DIR`, paper appendix "Export and quality
//! control": "an offline audit revalidates the mixed think–JSON schema, agreement between parsed and serialized
//! targets, message–image chains, coordinates, and every assistant response retained in the history").
//!
//! For every row of `sharegpt.json`, `swift.jsonl` (those present) and of `samples.jsonl` (always):
//! * the conversation passes [`SampleFilter::check_turns`]: roles, at most 3 history turns, one `<image>` per
//!   image, at most 3 context images, every history turn parses, no grounding tag in a user message;
//! * the response passes [`SampleFilter::check_response`] with the recorded motion of `samples.jsonl`: the
//!   protocol parser (tags, coordinates in [0, 1000]², one `<target>` equal to the JSON target), the four
//!   stages, the P_motion sentence, action agreement, no leak phrase;
//! * every image path exists under `DIR` and decodes as a PNG (each file decoded once), all of one size
//!   (every image is a stitched view of the one rig; another size is a replaced or resized file);
//! * the format rows agree with `samples.jsonl` (same count, same prompt and history, same response, same
//!   images);
//! * every episode has a STOP sample;
//! * `gear_prompts.jsonl` rows name anchors of `gear/` and their images exist; every anchor's stored
//!   arrays (observation, goal map, context images) load with their dtype and shape, masks 0 or 1, and its
//!   record agrees with its map ([`GearSet::verify_record`]: gold point in range, gold cell, valid-cell
//!   count); a `gear/` directory without `gear_prompts.jsonl` (or the reverse) is a failure.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::builder::SAMPLES_FILE;
use super::filters::SampleFilter;
use super::gear_rl_set::{GEAR_DIR, GEAR_PROMPTS_FILE};
use super::sample::{Sample, SftMessage};
use super::sharegpt_writer::SHAREGPT_FILE;
use super::swift_writer::SWIFT_FILE;
use crate::gear::GearSet;
use crate::protocol::{parse_decision, Action, Role};
use crate::{EnvError, Result};

/// One audit failure.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct AuditFailure {
    /// The file, relative to the export directory.
    pub file: String,
    /// The row (0-based line or array index), if the failure belongs to one.
    pub row: Option<usize>,
    /// What failed.
    pub reason: String,
}

/// The audit's result.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct AuditReport {
    /// Rows checked over all files.
    pub rows: usize,
    /// Distinct image files decoded.
    pub images: usize,
    /// Episodes seen in `samples.jsonl`.
    pub episodes: usize,
    /// GEAR prompt rows checked.
    pub gear_rows: usize,
    /// Every failure, in file then row order.
    pub failures: Vec<AuditFailure>,
}

impl AuditReport {
    /// Whether the export passed.
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }
}

#[derive(Deserialize)]
struct Row {
    messages: Vec<SftMessage>,
    images: Vec<String>,
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| EnvError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// The records of a JSON Lines text, in order. A blank line (the exporter writes none) is a failure of
/// its own, named by its 1-based line number, and is not a row: the rows after it keep their
/// indices, so one stray line does not misalign every later comparison with `samples.jsonl`.
fn jsonl_records<'a>(text: &'a str, file: &str, push: &dyn Fn(&str, Option<usize>, String)) -> Vec<&'a str> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            push(
                file,
                None,
                format!("line {} is blank (rows are counted without it)", n + 1),
            );
        } else {
            out.push(line);
        }
    }
    out
}

/// Whether an image path of a row points outside the export directory (absolute, or through `..`).
fn leaves_dir(p: &str) -> bool {
    Path::new(p).is_absolute() || p.split('/').any(|c| c == "..")
}

/// A decoded PNG's width and height, or why it does not decode.
type PngSize = std::result::Result<(u32, u32), String>;

/// Decodes a PNG fully (8-bit RGB, as the export writes); `Err` says why it fails.
fn decode_png(path: &Path) -> PngSize {
    super::gear_rl_set::decode_png_rgb(path).map(|(w, h, _)| (w, h))
}

/// Audits the export in `dir` (module docs). `Err` only when `samples.jsonl` cannot be read at all; every
/// other problem is a failure in the report.
pub fn audit_dir(dir: &Path) -> Result<AuditReport> {
    let filter = SampleFilter::default();
    let mut report = AuditReport::default();
    // Failures are collected through a shared RefCell so the row closure and the code after it can both add.
    let failures = std::cell::RefCell::new(Vec::<AuditFailure>::new());
    let report_push = |file: &str, row: Option<usize>, reason: String| {
        failures.borrow_mut().push(AuditFailure {
            file: file.to_owned(),
            row,
            reason,
        })
    };

    let text = read_text(&dir.join(SAMPLES_FILE))?;
    let mut samples: Vec<Option<Sample>> = Vec::new();
    for (i, line) in jsonl_records(&text, SAMPLES_FILE, &report_push).into_iter().enumerate() {
        match serde_json::from_str::<Sample>(line) {
            Ok(s) => samples.push(Some(s)),
            Err(e) => {
                report_push(SAMPLES_FILE, Some(i), format!("not a sample: {e}"));
                samples.push(None);
            }
        }
    }
    let mut images: BTreeSet<String> = BTreeSet::new();
    let mut check_row = |file: &str, i: usize, messages: &[SftMessage], imgs: &[String]| {
        report.rows += 1;
        let sample = samples.get(i).and_then(|s| s.as_ref());
        if let Err(f) = filter.check_turns(messages, imgs.len()) {
            report_push(file, Some(i), format!("{}: {}", f.reason.as_str(), f.message));
        }
        match messages.last() {
            Some(m) if m.role == Role::Assistant => {
                match filter.check_response(&m.content, sample.map(|s| &s.motion)) {
                    Err(f) => report_push(file, Some(i), format!("{}: {}", f.reason.as_str(), f.message)),
                    Ok(d) => {
                        if let Some(s) = sample {
                            if d.action != s.decision.action {
                                report_push(
                                    file,
                                    Some(i),
                                    format!(
                                        "the response's action {:?} differs from the recorded decision's {:?}",
                                        d.action, s.decision.action
                                    ),
                                );
                            }
                        }
                    }
                }
                if let Some(s) = sample {
                    if s.response != m.content {
                        report_push(
                            file,
                            Some(i),
                            format!("the response differs from {SAMPLES_FILE} row {i}"),
                        );
                    }
                }
            }
            _ => report_push(
                file,
                Some(i),
                "the last message is not the assistant's response".to_owned(),
            ),
        }
        if let Some(s) = sample {
            if s.images() != imgs {
                report_push(file, Some(i), format!("the images differ from {SAMPLES_FILE} row {i}"));
            }
            // the prompt and history turns (the response is compared above): an edited instruction or
            // history in either file is a disagreement
            let expected = s.messages();
            let (ours, theirs) = (
                &messages[..messages.len().saturating_sub(1)],
                &expected[..expected.len().saturating_sub(1)],
            );
            if ours != theirs {
                let k = ours
                    .iter()
                    .zip(theirs)
                    .position(|(a, b)| a != b)
                    .unwrap_or(ours.len().min(theirs.len()));
                report_push(
                    file,
                    Some(i),
                    format!("message {k} of the conversation differs from {SAMPLES_FILE} row {i}'s"),
                );
            }
        }
        for p in imgs {
            if leaves_dir(p) {
                report_push(file, Some(i), format!("image path {p:?} leaves the export directory"));
            } else {
                images.insert(p.clone());
            }
        }
    };

    // samples.jsonl itself: its own chat layout; its raw and clean renderings must decode too.
    let mut variants = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        if let Some(s) = s {
            check_row(SAMPLES_FILE, i, &s.messages(), &s.images());
            for (key, p) in [("raw_image", &s.raw_image), ("clean_image", &s.clean_image)] {
                if leaves_dir(p) {
                    report_push(
                        SAMPLES_FILE,
                        Some(i),
                        format!("{key} path {p:?} leaves the export directory"),
                    );
                } else {
                    variants.push(p.clone());
                }
            }
        }
    }
    let formats: [(&str, bool); 2] = [(SHAREGPT_FILE, true), (SWIFT_FILE, false)];
    for (file, is_array) in formats {
        let path = dir.join(file);
        if !path.exists() {
            continue;
        }
        let text = match read_text(&path) {
            Ok(t) => t,
            Err(e) => {
                report_push(file, None, e.to_string());
                continue;
            }
        };
        let rows: Vec<std::result::Result<Row, String>> = if is_array {
            match serde_json::from_str::<Vec<serde_json::Value>>(&text) {
                Ok(v) => v
                    .into_iter()
                    .map(|r| serde_json::from_value(r).map_err(|e| e.to_string()))
                    .collect(),
                Err(e) => {
                    report_push(file, None, format!("not a JSON array: {e}"));
                    continue;
                }
            }
        } else {
            jsonl_records(&text, file, &report_push)
                .into_iter()
                .map(|l| serde_json::from_str(l).map_err(|e| e.to_string()))
                .collect()
        };
        if rows.len() != samples.len() {
            report_push(
                file,
                None,
                format!("{} rows, {SAMPLES_FILE} has {}", rows.len(), samples.len()),
            );
        }
        for (i, r) in rows.iter().enumerate() {
            match r {
                Ok(r) => check_row(file, i, &r.messages, &r.images),
                Err(e) => report_push(file, Some(i), format!("malformed row: {e}")),
            }
        }
    }
    if dir.join(SHAREGPT_FILE).exists() {
        match read_text(&dir.join("dataset_info.json")).map(|t| serde_json::from_str::<serde_json::Value>(&t)) {
            Ok(Ok(v)) if v == super::sharegpt_writer::dataset_info() => {}
            Ok(Ok(_)) => report_push("dataset_info.json", None, "does not describe sharegpt.json".to_owned()),
            Ok(Err(e)) => report_push("dataset_info.json", None, format!("not JSON: {e}")),
            Err(e) => report_push("dataset_info.json", None, e.to_string()),
        }
    }

    // Episodes: every one needs its STOP, in the response itself (the row check compares it with the
    // recorded decision).
    let mut stops: BTreeMap<&str, bool> = BTreeMap::new();
    for s in samples.iter().flatten() {
        let e = stops.entry(s.episode_id.as_str()).or_insert(false);
        *e |= parse_decision(&s.response).is_ok_and(|d| matches!(d.action, Action::Stop));
    }
    if samples.is_empty() {
        report_push(SAMPLES_FILE, None, "no samples".to_owned());
    }
    let mut ids: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, s) in samples.iter().enumerate() {
        if let Some(s) = s {
            if let Some(first) = ids.insert(s.id.as_str(), i) {
                report_push(
                    SAMPLES_FILE,
                    Some(i),
                    format!("sample id {:?} repeats row {first}", s.id),
                );
            }
        }
    }
    report.episodes = stops.len();
    for (ep, ok) in &stops {
        if !ok {
            report_push(SAMPLES_FILE, None, format!("episode {ep} has no STOP sample"));
        }
    }

    // GEAR prompts.
    let gpath = dir.join(GEAR_PROMPTS_FILE);
    // a `gear/` directory without its prompts is a broken set, not "no GEAR set": audit it (the missing
    // file is then reported)
    if gpath.exists() || dir.join(GEAR_DIR).exists() {
        let set = GearSet::open(dir.join(GEAR_DIR));
        match (read_text(&gpath), set) {
            (Ok(text), Ok(set)) => {
                for (i, line) in jsonl_records(&text, GEAR_PROMPTS_FILE, &report_push)
                    .into_iter()
                    .enumerate()
                {
                    report.gear_rows += 1;
                    let v: serde_json::Value = match serde_json::from_str(line) {
                        Ok(v) => v,
                        Err(e) => {
                            report_push(GEAR_PROMPTS_FILE, Some(i), format!("not JSON: {e}"));
                            continue;
                        }
                    };
                    let id = v["anchor_id"].as_str().unwrap_or_default();
                    if set.record(id).is_err() {
                        report_push(
                            GEAR_PROMPTS_FILE,
                            Some(i),
                            format!("anchor {id:?} is not in {GEAR_DIR}/"),
                        );
                    }
                    let prompt_images = v["prompt"]
                        .as_array()
                        .map(|msgs| {
                            msgs.iter()
                                .filter_map(|m| m["content"].as_array())
                                .flatten()
                                .filter(|p| p["type"] == "image")
                                .count()
                        })
                        .unwrap_or(0);
                    let imgs: Vec<String> = v["images"]
                        .as_array()
                        .map(|a| a.iter().filter_map(|s| s.as_str().map(str::to_owned)).collect())
                        .unwrap_or_default();
                    let (imgs, outside): (Vec<String>, Vec<String>) = imgs.into_iter().partition(|p| !leaves_dir(p));
                    for p in outside {
                        report_push(
                            GEAR_PROMPTS_FILE,
                            Some(i),
                            format!("image path {p:?} leaves the export directory"),
                        );
                    }
                    if prompt_images != imgs.len() || imgs.is_empty() {
                        report_push(
                            GEAR_PROMPTS_FILE,
                            Some(i),
                            format!("{prompt_images} image parts for {} images", imgs.len()),
                        );
                    }
                    images.extend(imgs);
                }
                // Every anchor's arrays load: dtype, shape and 0/1 masks (what a reward call reads),
                // in parallel (a few MB each).
                let ids: Vec<&str> = set.ids().collect();
                let bad: Vec<String> = ids
                    .par_iter()
                    .filter_map(|id| {
                        let load = set
                            .anchor(id)
                            .and_then(|_| set.verify_record(id))
                            .and_then(|_| set.context_images(id));
                        load.err().map(|e| format!("anchor {id:?}: {}", e.reason()))
                    })
                    .collect();
                for reason in bad {
                    report_push(GEAR_DIR, None, reason);
                }
            }
            (Err(e), _) => report_push(GEAR_PROMPTS_FILE, None, e.to_string()),
            (_, Err(e)) => report_push(GEAR_DIR, None, e.to_string()),
        }
    }

    // Images: each distinct file decoded once, in parallel.
    images.extend(variants);
    let list: Vec<String> = images.into_iter().collect();
    report.images = list.len();
    let decoded: Vec<(&String, PngSize)> = list.par_iter().map(|p| (p, decode_png(&dir.join(p)))).collect();
    let mut sizes: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    for (_, r) in &decoded {
        if let Ok(wh) = r {
            *sizes.entry(*wh).or_default() += 1;
        }
    }
    // the most common size is the export's (ties: the smaller, deterministically)
    let common = sizes
        .iter()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        .map(|(wh, _)| *wh);
    for (p, r) in decoded {
        match (r, common) {
            (Err(e), _) => report_push("images", None, format!("{p}: {e}")),
            (Ok((w, h)), Some((cw, ch))) if (w, h) != (cw, ch) => report_push(
                "images",
                None,
                format!("{p}: {w}x{h} px, where the export's other images are {cw}x{ch} px"),
            ),
            _ => {}
        }
    }
    report.failures = failures.into_inner();
    Ok(report)
}
