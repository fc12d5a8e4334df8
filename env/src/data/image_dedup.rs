//! [`ImageDedup`]: the image files of one episode's export, addressed by content, so an image whose
//! pixels equal a file already written (a memory rendering without marks equals its clean variant; a
//! context frame taken where the agent stood still equals an earlier one) is referenced by that file's
//! path instead of being encoded and written again. PNG encoding is the largest part of the export.
//!
//! Files of a sample are *pending* until the sample is retained ([`ImageDedup::commit`]): a filtered
//! sample's files are never written, so later samples must not point at them ([`ImageDedup::discard`]).

use std::borrow::Cow;
use std::collections::HashMap;

use super::export::{encode_png, ImageFile};
use crate::Result;

/// One written (or pending) file: its path and the pixels it holds (kept to compare exactly on a hash
/// match, so a collision can never alias two different images). Pixels of the episode's frames are
/// borrowed, renderings are moved in: no image is copied.
#[derive(Debug, Clone)]
struct Entry<'a> {
    path: String,
    width_px: u32,
    height_px: u32,
    rgb: Cow<'a, [u8]>,
}

/// Content-addressed image files of one episode (module docs); `'a` is the borrow of the episode's
/// frames whose pixels it compares against.
#[derive(Debug, Default)]
pub struct ImageDedup<'a> {
    committed: HashMap<u64, Vec<Entry<'a>>>,
    pending: Vec<(u64, Entry<'a>)>,
    /// References of the pending sample that named an existing file instead of encoding.
    pending_reused: usize,
}

/// A fast 64-bit hash of the pixels and the size (word-wise multiply-rotate in four independent lanes,
/// so the multiplies overlap instead of forming one chain through the image; not cryptographic: a match
/// is confirmed by comparing the bytes).
fn content_hash(width_px: u32, height_px: u32, rgb: &[u8]) -> u64 {
    const K: u64 = 0x9e37_79b9_7f4a_7c15;
    let mix = |h: u64, v: u64| (h ^ v).wrapping_mul(K).rotate_left(27);
    let seed = (u64::from(width_px) << 32 | u64::from(height_px)).wrapping_mul(K);
    let mut lanes = [seed, seed ^ 1, seed ^ 2, seed ^ 3];
    let mut blocks = rgb.chunks_exact(32);
    for b in &mut blocks {
        for (k, lane) in lanes.iter_mut().enumerate() {
            let v = u64::from_le_bytes(b[8 * k..8 * k + 8].try_into().expect("8 bytes"));
            *lane = mix(*lane, v);
        }
    }
    let mut h = lanes.iter().fold(0u64, |h, &l| mix(h, l));
    for &b in blocks.remainder() {
        h = mix(h, u64::from(b));
    }
    h ^ (rgb.len() as u64)
}

impl<'a> ImageDedup<'a> {
    /// An empty store (one per episode).
    pub fn new() -> Self {
        Self::default()
    }

    fn find(&self, hash: u64, width_px: u32, height_px: u32, rgb: &[u8]) -> Option<&str> {
        let same = |e: &Entry| e.width_px == width_px && e.height_px == height_px && *e.rgb == *rgb;
        if let Some(e) = self.committed.get(&hash).and_then(|v| v.iter().find(|e| same(e))) {
            return Some(&e.path);
        }
        self.pending
            .iter()
            .find(|(h, e)| *h == hash && same(e))
            .map(|(_, e)| e.path.as_str())
    }

    /// The path holding these pixels: an existing (committed or pending) file with equal pixels, or `path`
    /// after encoding the image into `files` as a pending file. `rgb` is RGB8, `width_px * height_px * 3`
    /// bytes (checked by the encoder): a borrow of a frame that outlives the store, or an owned
    /// rendering, kept without a copy.
    pub fn file(
        &mut self,
        path: &str,
        width_px: u32,
        height_px: u32,
        rgb: impl Into<Cow<'a, [u8]>>,
        files: &mut Vec<ImageFile>,
    ) -> Result<String> {
        let rgb = rgb.into();
        let hash = content_hash(width_px, height_px, &rgb);
        if let Some(p) = self.find(hash, width_px, height_px, &rgb).map(str::to_owned) {
            self.pending_reused += 1;
            return Ok(p);
        }
        files.push(ImageFile {
            path: path.to_owned(),
            png: encode_png(width_px, height_px, &rgb)?,
        });
        self.pending.push((
            hash,
            Entry {
                path: path.to_owned(),
                width_px,
                height_px,
                rgb,
            },
        ));
        Ok(path.to_owned())
    }

    /// [`ImageDedup::file`] for pixels equal to those the previous call of this sample returned `path`
    /// for: that call registered them (or found them), so the lookup would return `path` again; this
    /// counts the reference without hashing or comparing the image. `path` must be such a return value.
    pub fn same_as(&mut self, path: &str) -> String {
        debug_assert!(
            self.pending.iter().any(|(_, e)| e.path == path)
                || self.committed.values().flatten().any(|e| e.path == path),
            "{path} is not a file of this store"
        );
        self.pending_reused += 1;
        path.to_owned()
    }

    /// The pending files were written (their sample was retained): later samples may reference them.
    /// Returns how many of the sample's images were references to existing files.
    pub fn commit(&mut self) -> usize {
        for (h, e) in self.pending.drain(..) {
            self.committed.entry(h).or_default().push(e);
        }
        std::mem::take(&mut self.pending_reused)
    }

    /// The pending files were not written (their sample was filtered).
    pub fn discard(&mut self) {
        self.pending.clear();
        self.pending_reused = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(v: u8) -> Vec<u8> {
        let mut rgb = vec![v; 4 * 3 * 3];
        rgb[5] = v.wrapping_add(1);
        rgb
    }

    /// Equal pixels share one file, different pixels (or sizes) never do; a discarded sample's files are
    /// not referenced later, a committed sample's are.
    #[test]
    fn equal_images_share_a_file_only_once_written() {
        let mut d = ImageDedup::new();
        let mut files = Vec::new();
        assert_eq!(d.file("a.png", 4, 3, img(1), &mut files).unwrap(), "a.png");
        // Same sample, same pixels: referenced.
        assert_eq!(d.file("b.png", 4, 3, img(1), &mut files).unwrap(), "a.png");
        // Different pixels, or the same bytes at another size: encoded.
        assert_eq!(d.file("c.png", 4, 3, img(2), &mut files).unwrap(), "c.png");
        assert_eq!(d.file("d.png", 3, 4, img(1), &mut files).unwrap(), "d.png");
        assert_eq!(files.len(), 3);
        d.discard();
        // The filtered sample's files were not written: encode again.
        let mut files = Vec::new();
        assert_eq!(d.file("e.png", 4, 3, img(1), &mut files).unwrap(), "e.png");
        assert_eq!(d.commit(), 0);
        assert_eq!(d.file("f.png", 4, 3, img(1), &mut files).unwrap(), "e.png");
        assert_eq!(d.commit(), 1);
        assert_eq!(files.len(), 1);
        assert_eq!(files[0].path, "e.png");
        // A reference to the same pixels counts as a reuse without a file.
        assert_eq!(d.file("g.png", 4, 3, img(3), &mut files).unwrap(), "g.png");
        assert_eq!(d.same_as("g.png"), "g.png");
        assert_eq!(d.commit(), 1);
        assert_eq!(files.len(), 2);
    }

    /// Borrowed frames and owned renderings are compared alike: equal pixels share the first file
    /// whichever way either came in.
    #[test]
    fn borrowed_and_owned_pixels_match_each_other() {
        let frame = img(7);
        let mut d = ImageDedup::new();
        let mut files = Vec::new();
        assert_eq!(
            d.file("raw.png", 4, 3, frame.as_slice(), &mut files).unwrap(),
            "raw.png"
        );
        assert_eq!(d.file("copy.png", 4, 3, img(7), &mut files).unwrap(), "raw.png");
        assert_eq!(d.file("other.png", 4, 3, img(8), &mut files).unwrap(), "other.png");
        d.commit();
        assert_eq!(
            d.file("again.png", 4, 3, frame.as_slice(), &mut files).unwrap(),
            "raw.png"
        );
        assert_eq!(files.len(), 2);
    }
}
