//! [`SwiftWriter`]: the ms-swift custom-dataset export (CONVENTIONS §4.4): `DIR/swift.jsonl`, one
//! `{"messages": [{"role", "content"}], "images": [...]}` per line, `<image>` at each image's insertion point,
//! image paths relative to `DIR` (run ms-swift from `DIR`, or rewrite them to absolute paths).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::sample::Sample;
use crate::{EnvError, Result};

/// The data file name.
pub const SWIFT_FILE: &str = "swift.jsonl";

/// Streams samples into `swift.jsonl`.
#[derive(Debug)]
pub struct SwiftWriter {
    path: PathBuf,
    out: BufWriter<File>,
    rows: usize,
}

fn io(path: &Path, e: impl std::fmt::Display) -> EnvError {
    EnvError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

impl SwiftWriter {
    /// Starts `DIR/swift.jsonl` (overwritten if present).
    pub fn create(dir: impl AsRef<Path>) -> Result<Self> {
        let path = dir.as_ref().join(SWIFT_FILE);
        let out = BufWriter::new(File::create(&path).map_err(|e| io(&path, e))?);
        Ok(Self { path, out, rows: 0 })
    }

    /// Appends one sample.
    pub fn push(&mut self, sample: &Sample) -> Result<()> {
        let row = serde_json::json!({"messages": sample.messages(), "images": sample.images()});
        let line = serde_json::to_string(&row).map_err(|e| io(&self.path, e))?;
        writeln!(self.out, "{line}").map_err(|e| io(&self.path, e))?;
        self.rows += 1;
        Ok(())
    }

    /// Flushes; returns the row count.
    pub fn finish(mut self) -> Result<usize> {
        self.out.flush().map_err(|e| io(&self.path, e))?;
        Ok(self.rows)
    }
}
