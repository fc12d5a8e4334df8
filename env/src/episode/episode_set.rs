//! [`EpisodeSet`]: a split's episodes, word list and ground-truth trajectories, with VLN-CE file IO.

use std::collections::{BTreeMap, HashSet};
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use flate2::Compression;
use serde::de::DeserializeOwned;

use super::habitat_file::{self as hf, FileDoc, FileGtDoc, FileVocab};
use super::{Episode, GroundTruth, Vocabulary};
use crate::error::{EnvError, Result};

/// The episodes of one split, the instruction word list and the dense ground-truth trajectories.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeSet {
    /// Episodes in file order.
    pub episodes: Vec<Episode>,
    /// `instruction_vocab.word_list` (empty for RxR files, which have none).
    pub word_list: Vec<String>,
    /// Ground truth by episode id (may hold ids that are not in `episodes`, as VLN-CE's files do).
    pub ground_truth: BTreeMap<String, GroundTruth>,
}

fn io_err(path: &Path, message: impl std::fmt::Display) -> EnvError {
    EnvError::Io {
        path: path.display().to_string(),
        message: message.to_string(),
    }
}

/// `val_unseen.json.gz` -> `val_unseen`.
fn split_from_path(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = name.strip_suffix(".gz").unwrap_or(&name);
    name.strip_suffix(".json").unwrap_or(name).to_string()
}

/// Reads gzipped (by magic number) or plain JSON, streaming, so an error — including a truncated
/// gzip stream — is reported at the JSON path where it happened.
fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let file = File::open(path).map_err(|e| io_err(path, e))?;
    let mut buf = BufReader::new(file);
    let gz = buf.fill_buf().map_err(|e| io_err(path, e))?.starts_with(&[0x1f, 0x8b]);
    let reader: Box<dyn Read> = if gz {
        Box::new(BufReader::new(GzDecoder::new(buf)))
    } else {
        Box::new(buf)
    };
    let mut de = serde_json::Deserializer::from_reader(reader);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let at = e.path().to_string();
        let inner = e.into_inner();
        let what = if inner.is_io() {
            "read failed (truncated or corrupt gzip?)"
        } else {
            "invalid"
        };
        io_err(path, format!("{what} at `{at}`: {inner}"))
    })?;
    de.end()
        .map_err(|e| io_err(path, format!("trailing data after the JSON document: {e}")))?;
    Ok(value)
}

fn write_json_gz<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let file = File::create(path).map_err(|e| io_err(path, e))?;
    let mut gz = GzEncoder::new(BufWriter::new(file), Compression::default());
    serde_json::to_writer(&mut gz, value).map_err(|e| io_err(path, e))?;
    let mut inner = gz.finish().map_err(|e| io_err(path, e))?;
    inner.flush().map_err(|e| io_err(path, e))
}

impl EpisodeSet {
    /// Tokenizes every instruction with `vocab` (filling `tokens`) and stores its word list.
    pub fn tokenize(&mut self, vocab: &Vocabulary) {
        for e in &mut self.episodes {
            e.instruction.tokens = vocab.encode(&e.instruction.text);
        }
        self.word_list = vocab.word_list().to_vec();
    }

    /// The word list as a [`Vocabulary`] (errors if it lacks `<pad>` at 0 or `<unk>`).
    pub fn vocabulary(&self) -> Result<Vocabulary> {
        Vocabulary::from_word_list(self.word_list.clone())
    }

    /// Checks every episode ([`Episode::validate`]), unique episode ids, tokens inside the word
    /// list, non-empty finite ground-truth locations, and, when the set has any ground truth, an
    /// entry for every episode. Errors name the episode index and field.
    pub fn validate(&self) -> Result<()> {
        let mut ids = HashSet::with_capacity(self.episodes.len());
        for (i, e) in self.episodes.iter().enumerate() {
            e.validate()
                .map_err(|err| EnvError::Invalid(format!("episodes[{i}]: {}", err.reason())))?;
            if !ids.insert(e.episode_id.as_str()) {
                return Err(EnvError::Invalid(format!(
                    "episodes[{i}]: episode_id `{}` is a duplicate",
                    e.episode_id
                )));
            }
            let n = self.word_list.len();
            if let Some((k, t)) = e
                .instruction
                .tokens
                .iter()
                .enumerate()
                .find(|(_, &t)| t as usize >= n.max(1))
            {
                return Err(EnvError::Invalid(format!(
                    "episodes[{i}] (`{}`): `instruction.tokens[{k}]` = {t} is outside the {n}-word word list",
                    e.episode_id
                )));
            }
        }
        for (id, g) in &self.ground_truth {
            g.validate(&format!("ground truth `{id}`"))?;
        }
        // Ground truth that misses an episode would silently score its nDTW against the sparse
        // reference path (the fallback meant for a set without any ground truth).
        if !self.ground_truth.is_empty() {
            if let Some((i, e)) = self
                .episodes
                .iter()
                .enumerate()
                .find(|(_, e)| !self.ground_truth.contains_key(&e.episode_id))
            {
                return Err(EnvError::Invalid(format!(
                    "episodes[{i}] (`{}`) has no ground truth, though the set has some (a `_gt` file covers every episode)",
                    e.episode_id
                )));
            }
        }
        Ok(())
    }

    /// Writes `{dir}/{split}.json.gz` and, when the set has ground truth, `{dir}/{split}_gt.json.gz` in
    /// VLN-CE's format (Habitat frame, see the [module docs](super)), creating `dir`. Validates first; every
    /// episode's `split` must equal `split`. Returns the episode file's path and the ground truth's, if
    /// written (a set without ground truth removes a `_gt` file left by an earlier save).
    ///
    /// ```
    /// use gvln_env::episode::{Episode, EpisodeSet, Instruction, InstructionStyle, Vocabulary};
    /// let episode = Episode {
    ///     episode_id: "1".into(),
    ///     trajectory_id: "1".into(),
    ///     scene_id: "gvln/house_7".into(),
    ///     house_seed: Some(7),
    ///     house_storeys: Some(1),
    ///     split: "val_unseen".into(),
    ///     start_position_m: [1.0, 2.0, 0.0],
    ///     start_heading_rad: 0.5,
    ///     goal_position_m: [4.0, 2.0, 0.0],
    ///     goal_radius_m: 3.0,
    ///     reference_path_m: vec![[1.0, 2.0, 0.0], [4.0, 2.0, 0.0]],
    ///     geodesic_distance_m: Some(3.0),
    ///     instruction: Instruction::new("Walk to the sofa.", InstructionStyle::R2r),
    /// };
    /// let mut set = EpisodeSet { episodes: vec![episode], ..Default::default() };
    /// set.tokenize(&Vocabulary::build(["Walk to the sofa."]));
    /// let dir = std::env::temp_dir().join(format!("gvln-doc-{}", std::process::id()));
    /// // no ground truth in this set, so no `_gt` file
    /// assert!(set.save(&dir, "val_unseen").unwrap().1.is_none());
    /// let back = EpisodeSet::load_split(&dir, "val_unseen").unwrap();
    /// assert_eq!(back.episodes[0].start_position_m, [1.0, 2.0, 0.0]);
    /// # std::fs::remove_dir_all(&dir).unwrap();
    /// ```
    pub fn save(&self, dir: &Path, split: &str) -> Result<(PathBuf, Option<PathBuf>)> {
        self.validate()?;
        if split.is_empty() || split.contains(['/', '\\']) {
            return Err(EnvError::Invalid(format!(
                "split {split:?} is not a plain file-name stem"
            )));
        }
        if let Some((i, e)) = self.episodes.iter().enumerate().find(|(_, e)| e.split != split) {
            return Err(EnvError::Invalid(format!(
                "episodes[{i}] (`{}`): `split` = {:?}, but saving split {split:?}",
                e.episode_id, e.split
            )));
        }
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        let ep_path = dir.join(format!("{split}.json.gz"));
        let gt_path = dir.join(format!("{split}_gt.json.gz"));
        let doc = FileDoc {
            episodes: self.episodes.iter().map(hf::episode_to_file).collect(),
            instruction_vocab: Some(FileVocab {
                word_list: self.word_list.clone(),
            }),
        };
        write_json_gz(&ep_path, &doc)?;
        // A set without ground truth writes no `_gt` file (an empty one would fail to load: it covers no
        // episode), and a stale one from an earlier save is removed so it cannot pair with these episodes.
        if self.ground_truth.is_empty() {
            if gt_path.exists() {
                std::fs::remove_file(&gt_path).map_err(|e| io_err(&gt_path, e))?;
            }
            return Ok((ep_path, None));
        }
        let gt: FileGtDoc = self
            .ground_truth
            .iter()
            .map(|(k, g)| (k.clone(), hf::gt_to_file(g)))
            .collect();
        write_json_gz(&gt_path, &gt)?;
        Ok((ep_path, Some(gt_path)))
    }

    /// Reads an episode file (ours, VLN-CE R2R `VLN-CE-v1` or RxR `RxR-VLN-CE-v1`; gzipped or
    /// plain JSON) and optionally its ground-truth file, converting to the world frame, then
    /// validates. Records without our `info.gvln` extension get `house_seed = None`, no subtasks,
    /// the split from the file name (`val_unseen.json.gz` -> `val_unseen`) and a style guessed from
    /// RxR's fields (`language`, `instruction_id`, `info.role`).
    pub fn load(path: &Path, gt_path: Option<&Path>) -> Result<Self> {
        let doc: FileDoc = read_json(path)?;
        let default_split = split_from_path(path);
        let mut episodes = Vec::with_capacity(doc.episodes.len());
        for (i, f) in doc.episodes.into_iter().enumerate() {
            let id = f.episode_id.clone();
            let e = hf::episode_from_file(f, &default_split)
                .map_err(|m| io_err(path, format!("episodes[{i}] (episode_id `{id}`).{m}")))?;
            episodes.push(e);
        }
        let mut set = Self {
            episodes,
            word_list: doc.instruction_vocab.map(|v| v.word_list).unwrap_or_default(),
            ground_truth: BTreeMap::new(),
        };
        if let Some(gt) = gt_path {
            let doc: FileGtDoc = read_json(gt)?;
            set.ground_truth = doc.into_iter().map(|(k, g)| (k, hf::gt_from_file(g))).collect();
            // errors in the ground truth name the ground-truth file; an empty one (`{}`) must not read
            // as "no ground truth" and silently score nDTW against the sparse reference paths
            for (id, g) in &set.ground_truth {
                g.validate(&format!("ground truth `{id}`"))
                    .map_err(|e| io_err(gt, e.reason()))?;
            }
            if let Some((i, e)) = set
                .episodes
                .iter()
                .enumerate()
                .find(|(_, e)| !set.ground_truth.contains_key(&e.episode_id))
            {
                return Err(io_err(
                    gt,
                    format!(
                        "has no entry for episodes[{i}] (`{}`) of {} (a `_gt` file covers every episode; \
                         entries for other episodes are allowed)",
                        e.episode_id,
                        path.display()
                    ),
                ));
            }
        }
        set.validate().map_err(|e| io_err(path, e.reason()))?;
        Ok(set)
    }

    /// [`load`](Self::load) of `{dir}/{split}.json.gz`, with `{dir}/{split}_gt.json.gz` if it exists.
    pub fn load_split(dir: &Path, split: &str) -> Result<Self> {
        let gt = dir.join(format!("{split}_gt.json.gz"));
        Self::load(
            &dir.join(format!("{split}.json.gz")),
            gt.exists().then_some(gt.as_path()),
        )
    }

    /// The ground-truth file VLN-CE keeps beside an episode file: `{dir}/{stem}_gt.json.gz` (or
    /// `{stem}_gt.json`) for `{dir}/{stem}.json.gz` (or `{stem}.json`), if one exists.
    pub fn gt_path_beside(path: &Path) -> Option<PathBuf> {
        let stem = split_from_path(path);
        let dir = path.parent().unwrap_or(Path::new(""));
        [format!("{stem}_gt.json.gz"), format!("{stem}_gt.json")]
            .into_iter()
            .map(|n| dir.join(n))
            .find(|p| p.is_file())
    }

    /// [`load`](Self::load) of `path` with the ground truth beside it
    /// ([`gt_path_beside`](Self::gt_path_beside)) when there is one; also returns that path.
    pub fn load_with_gt_beside(path: &Path) -> Result<(Self, Option<PathBuf>)> {
        let gt = Self::gt_path_beside(path);
        Ok((Self::load(path, gt.as_deref())?, gt))
    }

    /// The ground truth of an episode, if present.
    pub fn ground_truth_of(&self, episode_id: &str) -> Option<&GroundTruth> {
        self.ground_truth.get(episode_id)
    }
}
