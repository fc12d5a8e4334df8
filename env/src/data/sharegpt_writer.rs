//! [`SharegptWriter`]: the LLaMA-Factory multimodal sharegpt export (CONVENTIONS §4.3).
//!
//! ```text
//! DIR/sharegpt.json       [{"messages": [{"role": "system"|"user"|"assistant", "content": "..."}], "images": [...]}, ...]
//! DIR/dataset_info.json   {"gvln_grounding_cot": {"file_name": "sharegpt.json", "formatting": "sharegpt",
//!                          "columns": {"messages": "messages", "images": "images"},
//!                          "tags": {"role_tag": "role", "content_tag": "content", "user_tag": "user",
//!                                   "assistant_tag": "assistant", "system_tag": "system"}}}
//! ```
//! One `<image>` per image, in order; image paths are relative to `DIR` (LLaMA-Factory resolves them against
//! `media_dir`, which defaults to `dataset_dir`: train with `dataset_dir: DIR`, `dataset: gvln_grounding_cot`).
//! Earlier assistant turns are context: set `mask_history: true` to supervise only the last response.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::sample::Sample;
use crate::{EnvError, Result};

/// The dataset name in `dataset_info.json`.
pub const SHAREGPT_DATASET: &str = "gvln_grounding_cot";
/// The data file name.
pub const SHAREGPT_FILE: &str = "sharegpt.json";

/// Streams samples into `sharegpt.json` (a JSON array) and writes `dataset_info.json` on finish.
#[derive(Debug)]
pub struct SharegptWriter {
    dir: PathBuf,
    out: BufWriter<File>,
    rows: usize,
}

fn io(path: &Path, e: impl std::fmt::Display) -> EnvError {
    EnvError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The `dataset_info.json` entry of the export.
pub fn dataset_info() -> serde_json::Value {
    serde_json::json!({
        SHAREGPT_DATASET: {
            "file_name": SHAREGPT_FILE,
            "formatting": "sharegpt",
            "columns": {"messages": "messages", "images": "images"},
            "tags": {
                "role_tag": "role",
                "content_tag": "content",
                "user_tag": "user",
                "assistant_tag": "assistant",
                "system_tag": "system"
            }
        }
    })
}

impl SharegptWriter {
    /// Starts `DIR/sharegpt.json` (overwritten if present).
    pub fn create(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        let path = dir.join(SHAREGPT_FILE);
        let mut out = BufWriter::new(File::create(&path).map_err(|e| io(&path, e))?);
        out.write_all(b"[").map_err(|e| io(&path, e))?;
        Ok(Self { dir, out, rows: 0 })
    }

    /// The row of `sample`.
    pub fn row(sample: &Sample) -> serde_json::Value {
        serde_json::json!({"messages": sample.messages(), "images": sample.images()})
    }

    /// Appends one sample.
    pub fn push(&mut self, sample: &Sample) -> Result<()> {
        let path = self.dir.join(SHAREGPT_FILE);
        let line = serde_json::to_string(&Self::row(sample)).map_err(|e| io(&path, e))?;
        let sep: &[u8] = if self.rows == 0 { b"\n" } else { b",\n" };
        self.out
            .write_all(sep)
            .and_then(|()| self.out.write_all(line.as_bytes()))
            .map_err(|e| io(&path, e))?;
        self.rows += 1;
        Ok(())
    }

    /// Closes the array and writes `dataset_info.json`; returns the row count.
    pub fn finish(mut self) -> Result<usize> {
        let path = self.dir.join(SHAREGPT_FILE);
        self.out
            .write_all(b"\n]\n")
            .and_then(|()| self.out.flush())
            .map_err(|e| io(&path, e))?;
        let info = self.dir.join("dataset_info.json");
        let text = serde_json::to_string_pretty(&dataset_info()).map_err(|e| io(&info, e))?;
        std::fs::write(&info, text + "\n").map_err(|e| io(&info, e))?;
        Ok(self.rows)
    }
}
