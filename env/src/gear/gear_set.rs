//! A GEAR set on disk: anchors with their goal reward maps, readable from Rust ([`GearSet`]) and from
//! Python with `json` + `numpy.load` (layout in `docs/gear_set.md`).
//!
//! ```text
//! DIR/manifest.json              {"format": "gvln-gear-set", "version": 1, "anchors": N, ...}  (written by finish)
//! DIR/anchors.jsonl              one JSON object per anchor (GearSetRecord), in push order
//! DIR/anchors/<id>/rgb.npy       |u1 [H, W, 3]   stitched sRGB
//! DIR/anchors/<id>/depth.npy     <f4 [H, W]      depth in m (z-distance along each panel's axis, 0 = invalid)
//! DIR/anchors/<id>/instance.npy  <u2 [H, W]      instance ids (0 = background)
//! DIR/anchors/<id>/q.npy         |u1 [68, 256]   quantized Q_{t,j} = round(255·Q)
//! DIR/anchors/<id>/valid.npy     |u1 [68, 256]   V_{t,j} (0/1)
//! DIR/anchors/<id>/nav.npy       |u1 [68, 256]   V^nav_{t,j} (0/1)
//! DIR/anchors/<id>/context.npy   |u1 [K, H, W, 3] the prompt's K <= 3 earlier stitched images, oldest first
//!                                                 (only when K > 0; `files.context` names it)
//! ```

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use gvln_sim::math::{Pose, Rot3, Vec3};
use gvln_sim::sensor::npy::{write_npy, write_npy_concat, NpyElement};
use gvln_sim::sensor::{CameraRig, Observation, CAMERA_RIG_PRESETS};
use serde::{Deserialize, Serialize};

use super::npy_array::{read_npy, NpyRead};
use super::{Anchor, GearConfig, GoalMap, MAP_H, MAP_W};
use crate::protocol::{Action, MotionSummary, COORD_MAX};
use crate::{EnvError, Result};

/// The `format` string of `manifest.json`.
pub const GEAR_SET_FORMAT: &str = "gvln-gear-set";
/// The layout version this code writes and reads.
pub const GEAR_SET_VERSION: u32 = 1;

/// A rigid pose as stored: translation (m) and unit quaternion `[x, y, z, w]` (world frame, DESIGN §2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseRecord {
    /// Translation, metres.
    pub translation_m: [f32; 3],
    /// Rotation quaternion `[x, y, z, w]`.
    pub rotation_xyzw: [f32; 4],
}

impl PoseRecord {
    /// The record of `pose`.
    pub fn from_pose(pose: &Pose) -> PoseRecord {
        let (t, r) = (pose.translation, pose.rotation);
        PoseRecord {
            translation_m: [t.x, t.y, t.z],
            rotation_xyzw: [r.x, r.y, r.z, r.w],
        }
    }

    /// The pose. Errors on a non-finite entry or a quaternion whose norm is not 1 (± 1e-3).
    pub fn to_pose(&self) -> Result<Pose> {
        let [x, y, z, w] = self.rotation_xyzw;
        let all = self.translation_m.iter().chain(self.rotation_xyzw.iter());
        if all.into_iter().any(|v| !v.is_finite()) {
            return Err(EnvError::Invalid(format!(
                "gear set: pose {self:?} has a non-finite entry"
            )));
        }
        let norm = (x * x + y * y + z * z + w * w).sqrt();
        if (norm - 1.0).abs() > 1e-3 {
            return Err(EnvError::Invalid(format!(
                "gear set: pose rotation {:?} has norm {norm}, a unit quaternion is needed",
                self.rotation_xyzw
            )));
        }
        let t = self.translation_m;
        Ok(Pose::from_parts(
            Vec3::new(t[0], t[1], t[2]),
            Rot3::from_xyzw(x, y, z, w),
        ))
    }
}

/// The per-anchor array files, relative to the set directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearSetFiles {
    /// `|u1 [H, W, 3]` stitched RGB.
    pub rgb: String,
    /// `<f4 [H, W]` depth (m).
    pub depth: String,
    /// `<u2 [H, W]` instance ids.
    pub instance: String,
    /// `|u1 [68, 256]` quantized Q.
    pub q: String,
    /// `|u1 [68, 256]` V_{t,j}.
    pub valid: String,
    /// `|u1 [68, 256]` V^nav_{t,j}.
    pub nav: String,
    /// `|u1 [K, H, W, 3]` the prompt's context images (earlier decision steps, oldest first);
    /// absent when the anchor has none (and in sets written before context images were stored).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub context: Option<String>,
}

/// The annotated (gold) cell j(p̄) of a target-bearing anchor, as stored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldCellRecord {
    /// Map row.
    pub row: usize,
    /// Map column.
    pub col: usize,
    /// Quantized Q of the cell.
    pub q_u8: u8,
    /// V_{t,j}.
    pub valid: bool,
    /// V^nav_{t,j}.
    pub nav: bool,
    /// The retention rule at the default [`GearConfig`] (V = 1 and Q ≥ 0.80).
    pub retained: bool,
}

impl GoldCellRecord {
    /// The record of gold point `point`'s cell in `map` (retention at the default [`GearConfig`]), as the
    /// writer stores it and [`GearSet::verify_record`] expects it.
    fn of(map: &GoalMap, point: [u16; 2]) -> GoldCellRecord {
        let (row, col) = GoalMap::cell_index(point);
        let c = map.cell_at(point);
        GoldCellRecord {
            row,
            col,
            q_u8: c.q_u8,
            valid: c.valid,
            nav: c.nav,
            retained: map.retains(point, &GearConfig::default()),
        }
    }
}

/// One line of `anchors.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearSetRecord {
    /// The anchor id (unique in the set; `[A-Za-z0-9_.-]`, also its array directory name).
    pub id: String,
    /// ā_t (with d̄_t and p̄_t), the protocol's action JSON.
    pub gold_action: Action,
    /// c̄_t.
    pub gold_subtask: String,
    /// L*_t.
    pub teacher_labels: Vec<String>,
    /// The previous decision's reasoning.
    pub previous_reasoning: Option<String>,
    /// The recorded recent motion.
    pub recent_motion: Option<MotionSummary>,
    /// The agent base pose `world_from_base`.
    pub world_from_base: PoseRecord,
    /// The reference route, world XY (m).
    pub route_xy_m: Vec<[f64; 2]>,
    /// The preset name when the rig equals a preset (`groundingvln`, ...), else `None`.
    pub rig_name: Option<String>,
    /// The full rig (cameras with mounts and intrinsics), always stored.
    pub rig: CameraRig,
    /// Stitched width W (px).
    pub width_px: u32,
    /// Stitched height H (px).
    pub height_px: u32,
    /// The array files.
    pub files: GearSetFiles,
    /// Category of each instance id visible in the anchor (for C_t's mask test without the scene).
    pub instance_categories: BTreeMap<u16, String>,
    /// The gold cell, for target-bearing anchors.
    pub gold_cell: Option<GoldCellRecord>,
    /// Number of cells with V_{t,j} = 1.
    pub valid_cells: usize,
    /// K, the number of context images in `files.context` (0 when there are none).
    #[serde(default)]
    pub context_images: usize,
    /// Free-form caller metadata (episode id, split, step, ...).
    pub meta: serde_json::Value,
}

/// What [`GearSetWriter::finish`] wrote.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GearSetSummary {
    /// The set directory.
    pub dir: PathBuf,
    /// Anchors written.
    pub anchors: usize,
    /// Target-bearing anchors (gold MOVE, or TURN with a target).
    pub target_bearing: usize,
    /// Target-bearing anchors passing the retention rule at the default config.
    pub retained: usize,
    /// Anchors whose map has at least one valid cell.
    pub with_valid_cells: usize,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    format: String,
    version: u32,
    anchors: usize,
    target_bearing: usize,
    retained: usize,
    with_valid_cells: usize,
    map_h: usize,
    map_w: usize,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> EnvError {
    EnvError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn check_id(id: &str) -> Result<()> {
    let ok = !id.is_empty()
        && id != "."
        && id != ".."
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if ok {
        Ok(())
    } else {
        Err(EnvError::Invalid(format!(
            "gear set: anchor id `{id}` must be non-empty ASCII letters, digits, `_`, `-` or `.` (it names a directory)"
        )))
    }
}

/// Writes a GEAR set: [`GearSetWriter::create`], [`GearSetWriter::push`] per anchor, [`GearSetWriter::finish`].
#[derive(Debug)]
pub struct GearSetWriter {
    dir: PathBuf,
    jsonl: BufWriter<File>,
    ids: HashSet<String>,
    summary: GearSetSummary,
}

impl GearSetWriter {
    /// Starts a set in `dir` (created if missing). Errors if `dir` already holds a set (`anchors.jsonl` or
    /// `manifest.json`).
    pub fn create(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        std::fs::create_dir_all(dir.join("anchors")).map_err(|e| io_err(&dir, e))?;
        for f in ["anchors.jsonl", "manifest.json"] {
            if dir.join(f).exists() {
                return Err(EnvError::Invalid(format!(
                    "gear set: {} already exists; write a new set into an empty directory",
                    dir.join(f).display()
                )));
            }
        }
        let path = dir.join("anchors.jsonl");
        let jsonl = BufWriter::new(File::create(&path).map_err(|e| io_err(&path, e))?);
        Ok(GearSetWriter {
            summary: GearSetSummary {
                dir: dir.clone(),
                anchors: 0,
                target_bearing: 0,
                retained: 0,
                with_valid_cells: 0,
            },
            dir,
            jsonl,
            ids: HashSet::new(),
        })
    }

    /// Appends `anchor` with its `map` under `anchor_id` (unique, `[A-Za-z0-9_.-]`) and caller `meta`.
    /// Instance categories are not stored (C_t needs [`GearSetWriter::push_with_categories`]).
    pub fn push(&mut self, anchor: &Anchor, map: &GoalMap, anchor_id: &str, meta: serde_json::Value) -> Result<()> {
        self.push_with_categories(anchor, map, anchor_id, meta, &BTreeMap::new())
    }

    /// [`GearSetWriter::push`] storing `instance_categories` (instance id → category, e.g. from the scene)
    /// so readers can run C_t's mask test ([`GearSet::mask_contains`]).
    pub fn push_with_categories(
        &mut self,
        anchor: &Anchor,
        map: &GoalMap,
        anchor_id: &str,
        meta: serde_json::Value,
        instance_categories: &BTreeMap<u16, String>,
    ) -> Result<()> {
        self.push_with_context(anchor, map, anchor_id, meta, instance_categories, &[])
    }

    /// [`GearSetWriter::push_with_categories`] also storing the prompt's context images (at most
    /// [`crate::protocol::MAX_CONTEXT_IMAGES`] stitched RGB images of earlier decision steps, oldest
    /// first, each the anchor's `W x H`), so a reader can rebuild the prompt the policy saw.
    pub fn push_with_context(
        &mut self,
        anchor: &Anchor,
        map: &GoalMap,
        anchor_id: &str,
        meta: serde_json::Value,
        instance_categories: &BTreeMap<u16, String>,
        context_rgb: &[&[u8]],
    ) -> Result<()> {
        check_id(anchor_id)?;
        let lens: Vec<usize> = context_rgb.iter().map(|c| c.len()).collect();
        anchor.check_context_images(&format!("gear set: anchor `{anchor_id}`"), &lens)?;
        if self.ids.contains(anchor_id) {
            return Err(EnvError::Invalid(format!(
                "gear set: anchor id `{anchor_id}` is used twice"
            )));
        }
        let (w, h) = (anchor.obs.width_px as usize, anchor.obs.height_px as usize);
        let layout = anchor.rig.layout();
        if (w, h) != (layout.width_px() as usize, layout.height_px() as usize)
            || anchor.obs.rgb.len() != 3 * w * h
            || anchor.obs.depth_m.len() != w * h
            || anchor.obs.instance.len() != w * h
        {
            return Err(EnvError::Invalid(format!(
                "gear set: anchor `{anchor_id}`'s observation buffers do not match its {w}x{h} size or the rig's \
                 {}x{} stitched view",
                layout.width_px(),
                layout.height_px()
            )));
        }
        let rel = |name: &str| format!("anchors/{anchor_id}/{name}.npy");
        let files = GearSetFiles {
            rgb: rel("rgb"),
            depth: rel("depth"),
            instance: rel("instance"),
            q: rel("q"),
            valid: rel("valid"),
            nav: rel("nav"),
            context: (!context_rgb.is_empty()).then(|| rel("context")),
        };
        let adir = self.dir.join("anchors").join(anchor_id);
        std::fs::create_dir_all(&adir).map_err(|e| io_err(&adir, e))?;
        fn put<T: NpyElement>(dir: &Path, rel: &str, data: &[T], shape: &[usize]) -> Result<()> {
            Ok(write_npy(dir.join(rel), data, shape)?)
        }
        put(&self.dir, &files.rgb, &anchor.obs.rgb, &[h, w, 3])?;
        put(&self.dir, &files.depth, &anchor.obs.depth_m, &[h, w])?;
        put(&self.dir, &files.instance, &anchor.obs.instance, &[h, w])?;
        put(&self.dir, &files.q, &map.q_u8(), &[MAP_H, MAP_W])?;
        put(&self.dir, &files.valid, &map.valid_mask(), &[MAP_H, MAP_W])?;
        put(&self.dir, &files.nav, &map.nav_mask(), &[MAP_H, MAP_W])?;
        if let Some(c) = &files.context {
            write_npy_concat(self.dir.join(c), context_rgb, &[context_rgb.len(), h, w, 3])?;
        }

        let gold_cell = anchor.gold_action.target().map(|t| GoldCellRecord::of(map, t.point));
        let rig_name = CAMERA_RIG_PRESETS
            .iter()
            .find(|n| CameraRig::preset(n).is_ok_and(|r| r == anchor.rig))
            .map(|n| n.to_string());
        let valid_cells = map.valid_count();
        let record = GearSetRecord {
            id: anchor_id.to_string(),
            gold_action: anchor.gold_action.clone(),
            gold_subtask: anchor.gold_subtask.clone(),
            teacher_labels: anchor.teacher_labels.clone(),
            previous_reasoning: anchor.previous_reasoning.clone(),
            recent_motion: anchor.recent_motion,
            world_from_base: PoseRecord::from_pose(&anchor.world_from_base),
            route_xy_m: anchor.route_xy_m.clone(),
            rig_name,
            rig: anchor.rig.clone(),
            width_px: anchor.obs.width_px,
            height_px: anchor.obs.height_px,
            files,
            instance_categories: instance_categories.clone(),
            gold_cell,
            valid_cells,
            context_images: context_rgb.len(),
            meta,
        };
        let line = serde_json::to_string(&record)
            .map_err(|e| EnvError::Invalid(format!("gear set: anchor `{anchor_id}` does not serialize: {e}")))?;
        let path = self.dir.join("anchors.jsonl");
        writeln!(self.jsonl, "{line}").map_err(|e| io_err(&path, e))?;
        self.ids.insert(anchor_id.to_string());
        let s = &mut self.summary;
        s.anchors += 1;
        s.with_valid_cells += usize::from(valid_cells > 0);
        if let Some(g) = gold_cell {
            s.target_bearing += 1;
            s.retained += usize::from(g.retained);
        }
        Ok(())
    }

    /// Flushes `anchors.jsonl` and writes `manifest.json`; the set is then readable by [`GearSet::open`].
    pub fn finish(mut self) -> Result<GearSetSummary> {
        let path = self.dir.join("anchors.jsonl");
        self.jsonl.flush().map_err(|e| io_err(&path, e))?;
        let s = &self.summary;
        let m = Manifest {
            format: GEAR_SET_FORMAT.into(),
            version: GEAR_SET_VERSION,
            anchors: s.anchors,
            target_bearing: s.target_bearing,
            retained: s.retained,
            with_valid_cells: s.with_valid_cells,
            map_h: MAP_H,
            map_w: MAP_W,
        };
        let mpath = self.dir.join("manifest.json");
        let text = serde_json::to_string_pretty(&m).map_err(|e| io_err(&mpath, e))?;
        std::fs::write(&mpath, text + "\n").map_err(|e| io_err(&mpath, e))?;
        Ok(self.summary)
    }
}

/// A GEAR set opened for reading (records in memory, arrays loaded on demand).
#[derive(Debug, Clone)]
pub struct GearSet {
    dir: PathBuf,
    records: Vec<GearSetRecord>,
    index: HashMap<String, usize>,
}

impl GearSet {
    /// Opens the set in `dir`. Errors on a missing or foreign manifest (an unfinished set has none), a
    /// version mismatch, a malformed line (named by line number) or a duplicate id.
    pub fn open(dir: impl AsRef<Path>) -> Result<GearSet> {
        let dir = dir.as_ref().to_path_buf();
        let mpath = dir.join("manifest.json");
        let text = std::fs::read_to_string(&mpath).map_err(|e| {
            io_err(
                &mpath,
                format!("{e} (a set is complete only after GearSetWriter::finish)"),
            )
        })?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| io_err(&mpath, e))?;
        if m.format != GEAR_SET_FORMAT || m.version != GEAR_SET_VERSION {
            return Err(EnvError::Invalid(format!(
                "{}: format {} version {}, this reader needs {GEAR_SET_FORMAT} version {GEAR_SET_VERSION}",
                mpath.display(),
                m.format,
                m.version
            )));
        }
        if (m.map_h, m.map_w) != (MAP_H, MAP_W) {
            return Err(EnvError::Invalid(format!(
                "{}: maps are {}x{}, this reader needs {MAP_H}x{MAP_W}",
                mpath.display(),
                m.map_h,
                m.map_w
            )));
        }
        let path = dir.join("anchors.jsonl");
        let f = File::open(&path).map_err(|e| io_err(&path, e))?;
        let mut records = Vec::new();
        let mut index = HashMap::new();
        for (i, line) in BufReader::new(f).lines().enumerate() {
            let line = line.map_err(|e| io_err(&path, e))?;
            if line.trim().is_empty() {
                continue;
            }
            let r: GearSetRecord = serde_json::from_str(&line)
                .map_err(|e| EnvError::Invalid(format!("{} line {}: {e}", path.display(), i + 1)))?;
            check_id(&r.id)?;
            if index.insert(r.id.clone(), records.len()).is_some() {
                return Err(EnvError::Invalid(format!(
                    "{} line {}: anchor id `{}` is used twice",
                    path.display(),
                    i + 1,
                    r.id
                )));
            }
            records.push(r);
        }
        if records.len() != m.anchors {
            return Err(EnvError::Invalid(format!(
                "{}: {} anchors, the manifest says {}",
                path.display(),
                records.len(),
                m.anchors
            )));
        }
        Ok(GearSet { dir, records, index })
    }

    /// Number of anchors.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// No anchors.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// The anchor ids in push order.
    pub fn ids(&self) -> impl Iterator<Item = &str> {
        self.records.iter().map(|r| r.id.as_str())
    }

    /// The set directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The stored record of `id`; errors on an unknown id.
    pub fn record(&self, id: &str) -> Result<&GearSetRecord> {
        self.index
            .get(id)
            .map(|&i| &self.records[i])
            .ok_or_else(|| EnvError::Invalid(format!("gear set {}: no anchor `{id}`", self.dir.display())))
    }

    /// The caller metadata of `id`.
    pub fn meta(&self, id: &str) -> Result<&serde_json::Value> {
        Ok(&self.record(id)?.meta)
    }

    fn read<T: NpyRead>(&self, rel: &str, shape: &[usize]) -> Result<Vec<T>> {
        read_npy(&self.dir.join(rel), shape)
    }

    /// The anchor `id` with its observation arrays loaded. Errors on arrays of the wrong dtype or shape
    /// or a rig whose stitched view is not the stored size.
    pub fn anchor(&self, id: &str) -> Result<Anchor> {
        let r = self.record(id)?;
        r.rig.validate()?;
        let (w, h) = (r.width_px as usize, r.height_px as usize);
        let layout = r.rig.layout();
        if (w, h) != (layout.width_px() as usize, layout.height_px() as usize) {
            return Err(EnvError::Invalid(format!(
                "gear set anchor `{id}`: stored size {w}x{h}, its rig's stitched view is {}x{}",
                layout.width_px(),
                layout.height_px()
            )));
        }
        let obs = Observation {
            rgb: self.read(&r.files.rgb, &[h, w, 3])?,
            depth_m: self.read(&r.files.depth, &[h, w])?,
            instance: self.read(&r.files.instance, &[h, w])?,
            width_px: r.width_px,
            height_px: r.height_px,
        };
        Ok(Anchor {
            obs,
            rig: r.rig.clone(),
            world_from_base: r.world_from_base.to_pose()?,
            route_xy_m: r.route_xy_m.clone(),
            gold_action: r.gold_action.clone(),
            gold_subtask: r.gold_subtask.clone(),
            teacher_labels: r.teacher_labels.clone(),
            previous_reasoning: r.previous_reasoning.clone(),
            recent_motion: r.recent_motion,
        })
    }

    /// The stored context images of `id` (stitched RGB, `W*H*3` bytes each, oldest first; empty
    /// when the anchor has none). Errors on a record whose count exceeds the protocol's limit or
    /// whose array has the wrong dtype or shape.
    pub fn context_images(&self, id: &str) -> Result<Vec<Vec<u8>>> {
        let r = self.record(id)?;
        let k = r.context_images;
        let max = crate::protocol::MAX_CONTEXT_IMAGES;
        if k > max {
            return Err(EnvError::Invalid(format!(
                "gear set anchor `{id}`: {k} context images recorded, at most {max} are allowed"
            )));
        }
        let (w, h) = (r.width_px as usize, r.height_px as usize);
        if w * h == 0 {
            return Err(EnvError::Invalid(format!(
                "gear set anchor `{id}`: stored size {w}x{h}"
            )));
        }
        match (&r.files.context, k) {
            (None, 0) => Ok(Vec::new()),
            (Some(rel), k) if k > 0 => {
                let all: Vec<u8> = self.read(rel, &[k, h, w, 3])?;
                Ok(all.chunks_exact(3 * w * h).map(<[u8]>::to_vec).collect())
            }
            (f, k) => Err(EnvError::Invalid(format!(
                "gear set anchor `{id}`: context_images = {k} but files.context is {f:?}"
            ))),
        }
    }

    /// Checks that `id`'s record agrees with its stored goal map, as the writer derived it: the gold
    /// target's coordinates are in [0, 1000]², `gold_cell` is present exactly for a target-bearing gold
    /// action and equals that point's cell (row, column, `q_u8`, V, V^nav and the default retention rule),
    /// and `valid_cells` counts the map's valid cells. `gvln data audit` runs it on every anchor; a
    /// hand-edited record would otherwise score rewards against a map it does not describe.
    pub fn verify_record(&self, id: &str) -> Result<()> {
        let r = self.record(id)?;
        let map = self.goal_map(id)?;
        let bad = |what: String| Err(EnvError::Invalid(format!("gear set anchor `{id}`: {what}")));
        let target = r.gold_action.target();
        if let Some(t) = target {
            if t.point.iter().any(|&c| c > COORD_MAX) {
                return bad(format!("gold target point {:?} is outside [0, {COORD_MAX}]²", t.point));
            }
        }
        let expected = target.map(|t| GoldCellRecord::of(&map, t.point));
        if r.gold_cell != expected {
            return bad(format!(
                "gold_cell {:?} does not match the gold action's cell in the stored map, {expected:?}",
                r.gold_cell
            ));
        }
        if r.valid_cells != map.valid_count() {
            return bad(format!(
                "valid_cells = {} but the stored map has {} valid cells",
                r.valid_cells,
                map.valid_count()
            ));
        }
        Ok(())
    }

    /// The stored goal map of `id`.
    pub fn goal_map(&self, id: &str) -> Result<GoalMap> {
        let r = self.record(id)?;
        let s = [MAP_H, MAP_W];
        GoalMap::from_parts(
            &self.read::<u8>(&r.files.q, &s)?,
            &self.read::<u8>(&r.files.valid, &s)?,
            &self.read::<u8>(&r.files.nav, &s)?,
        )
    }

    /// C_t's mask test at a stored anchor: whether normalized `point` falls inside a visible instance whose
    /// stored category equals `label` after ν (as [`Anchor::mask_contains`] with the stored categories).
    pub fn mask_contains(&self, anchor: &Anchor, id: &str, label: &str, point: [u16; 2]) -> Result<bool> {
        let cats = &self.record(id)?.instance_categories;
        anchor.mask_contains(label, point, &|i| cats.get(&i).cloned())
    }
}
