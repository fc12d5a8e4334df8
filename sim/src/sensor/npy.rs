//! A minimal `.npy` writer (NumPy format version 1.0) for observations: little-endian `<f4`
//! (depth), `<u2` (instance ids) and `|u1` (RGB), C order.
//!
//! Layout: the magic `\x93NUMPY`, version bytes `1 0`, a little-endian u16 header length, then an
//! ASCII dict `{'descr': '<f4', 'fortran_order': False, 'shape': (H, W), }` padded with spaces and
//! a final `\n` so the data starts at a multiple of 64 bytes, then the raw array.

use std::path::Path;

use crate::error::{Result, SimError};

/// An element type the writer supports.
pub trait NpyElement: Copy {
    /// NumPy dtype string (`<f4`, `<u2`, `|u1`).
    const DESCR: &'static str;
    /// Append the little-endian bytes of every value of `data` (one pass over a pre-sized buffer
    /// where the compiler makes it a block copy, not a length check per element).
    fn extend_le(data: &[Self], out: &mut Vec<u8>);
}

/// [`NpyElement::extend_le`] for a fixed-width type from its `to_le_bytes`.
macro_rules! extend_le_via {
    ($t:ty) => {
        fn extend_le(data: &[Self], out: &mut Vec<u8>) {
            const N: usize = std::mem::size_of::<$t>();
            let start = out.len();
            out.resize(start + N * data.len(), 0);
            for (dst, v) in out[start..].chunks_exact_mut(N).zip(data) {
                dst.copy_from_slice(&v.to_le_bytes());
            }
        }
    };
}

impl NpyElement for f32 {
    const DESCR: &'static str = "<f4";
    extend_le_via!(f32);
}

impl NpyElement for u16 {
    const DESCR: &'static str = "<u2";
    extend_le_via!(u16);
}

impl NpyElement for u8 {
    const DESCR: &'static str = "|u1";
    fn extend_le(data: &[Self], out: &mut Vec<u8>) {
        out.extend_from_slice(data);
    }
}

/// The `.npy` header (magic, version, length, padded dict) of `len` elements of `T` with `shape`
/// (C order). Errors if the shape's product is not `len`.
fn npy_header<T: NpyElement>(len: usize, shape: &[usize]) -> Result<Vec<u8>> {
    let n = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    if n != Some(len) {
        return Err(SimError::config(
            "shape",
            format!("{shape:?} does not hold {len} elements"),
        ));
    }
    let dims = match shape {
        [d] => format!("({d},)"),
        _ => format!(
            "({})",
            shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")
        ),
    };
    let mut header = format!("{{'descr': '{}', 'fortran_order': False, 'shape': {dims}, }}", T::DESCR);
    // magic (6) + version (2) + length (2) + header + '\n' must be a multiple of 64
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let header_len = u16::try_from(header.len())
        .map_err(|_| SimError::config("shape", "too many dimensions for an npy v1.0 header"))?;
    let mut out = Vec::with_capacity(10 + header.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&header_len.to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    Ok(out)
}

/// The `.npy` bytes of `data` with `shape` (C order). Errors if the shape's product is not
/// `data.len()`.
pub fn npy_bytes<T: NpyElement>(data: &[T], shape: &[usize]) -> Result<Vec<u8>> {
    let mut out = npy_header::<T>(data.len(), shape)?;
    out.reserve(std::mem::size_of_val(data));
    T::extend_le(data, &mut out);
    Ok(out)
}

/// Write `data` with `shape` to `path` as `.npy` (see the module docs).
pub fn write_npy<T: NpyElement>(path: impl AsRef<Path>, data: &[T], shape: &[usize]) -> Result<()> {
    write_npy_concat(path, &[data], shape)
}

/// Write the concatenation of `parts` with `shape` to `path` as `.npy`, the same file as
/// [`write_npy`] of the joined array. The data goes out in blocks of about 256 KiB through one
/// reused buffer: no copy of the whole array (megabytes for a few RGB frames) is made.
pub fn write_npy_concat<T: NpyElement>(path: impl AsRef<Path>, parts: &[&[T]], shape: &[usize]) -> Result<()> {
    use std::io::Write;
    const BLOCK_BYTES: usize = 256 * 1024;
    let path = path.as_ref();
    let io = |e: std::io::Error| SimError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let len = parts.iter().map(|p| p.len()).sum();
    let mut buf = npy_header::<T>(len, shape)?;
    let mut file = std::fs::File::create(path).map_err(io)?;
    let per_block = (BLOCK_BYTES / std::mem::size_of::<T>().max(1)).max(1);
    for part in parts {
        for block in part.chunks(per_block) {
            T::extend_le(block, &mut buf);
            if buf.len() >= BLOCK_BYTES {
                file.write_all(&buf).map_err(io)?;
                buf.clear();
            }
        }
    }
    file.write_all(&buf).map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parse a v1.0 header independently: (descr, fortran_order, shape, data offset).
    fn parse(bytes: &[u8]) -> (String, bool, Vec<usize>, usize) {
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let hl = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0, "data must start 64-aligned");
        let h = std::str::from_utf8(&bytes[10..10 + hl]).unwrap();
        assert!(h.ends_with('\n'));
        let field = |key: &str| {
            let i = h.find(&format!("'{key}': ")).unwrap() + key.len() + 4;
            h[i..].to_string()
        };
        let descr = field("descr")[1..4].to_string();
        let fortran = field("fortran_order").starts_with("True");
        let s = field("shape");
        let inner = &s[1..s.find(')').unwrap()];
        let shape = inner
            .split(',')
            .map(str::trim)
            .filter(|t| !t.is_empty())
            .map(|t| t.parse().unwrap())
            .collect();
        (descr, fortran, shape, 10 + hl)
    }

    #[test]
    fn header_parses_back_and_data_is_little_endian() {
        let depth: Vec<f32> = (0..6).map(|i| i as f32 * 0.5 - 1.0).collect();
        let b = npy_bytes(&depth, &[2, 3]).unwrap();
        let (descr, fortran, shape, off) = parse(&b);
        assert_eq!((descr.as_str(), fortran, shape), ("<f4", false, vec![2, 3]));
        let back: Vec<f32> = b[off..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, depth);

        let ids: Vec<u16> = vec![0, 1, 513, 65535, 7];
        let b = npy_bytes(&ids, &[5]).unwrap();
        let (descr, _, shape, off) = parse(&b);
        assert_eq!((descr.as_str(), shape), ("<u2", vec![5]));
        assert!(std::str::from_utf8(&b[10..off]).unwrap().contains("(5,)"));
        assert_eq!(&b[off..off + 6], &[0, 0, 1, 0, 1, 2]);

        let rgb = vec![9u8; 2 * 2 * 3];
        let (descr, _, shape, _) = parse(&npy_bytes(&rgb, &[2, 2, 3]).unwrap());
        assert_eq!((descr.as_str(), shape), ("|u1", vec![2, 2, 3]));
        assert!(npy_bytes(&rgb, &[5, 2]).unwrap_err().to_string().contains("shape"));
    }

    /// Parts written across several 256 KiB blocks (and an empty part) give the file of the joined
    /// array: its header parses to the whole shape and the data is every element's little-endian
    /// bytes, built here element by element.
    #[test]
    fn concatenated_parts_write_the_joined_array() {
        let dir = std::env::temp_dir().join(format!("gvln_npy_concat_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let depth: Vec<f32> = (0..300_001).map(|i| (i as f32).sqrt() - 7.0).collect();
        let (a, rest) = depth.split_at(70_003);
        let (b, c) = rest.split_at(150_000);
        let f = dir.join("depth.npy");
        write_npy_concat(&f, &[a, &[], b, c], &[300_001]).unwrap();
        let bytes = std::fs::read(&f).unwrap();
        let (descr, _, shape, off) = parse(&bytes);
        assert_eq!((descr.as_str(), shape), ("<f4", vec![300_001]));
        let mut want = Vec::new();
        for v in &depth {
            want.extend_from_slice(&v.to_le_bytes());
        }
        assert!(bytes[off..] == want[..], "data bytes differ");
        assert_eq!(bytes, npy_bytes(&depth, &[300_001]).unwrap());

        let frames: Vec<Vec<u8>> = (0..3)
            .map(|k| (0..200_000).map(|i| (i * 7 + k) as u8).collect())
            .collect();
        let parts: Vec<&[u8]> = frames.iter().map(|v| v.as_slice()).collect();
        let g = dir.join("rgb.npy");
        write_npy_concat(&g, &parts, &[3, 200, 1000]).unwrap();
        let bytes = std::fs::read(&g).unwrap();
        let (descr, _, shape, off) = parse(&bytes);
        assert_eq!((descr.as_str(), shape), ("|u1", vec![3, 200, 1000]));
        assert!(bytes[off..] == frames.concat()[..]);

        let ids: Vec<u16> = (0..5).collect();
        let err = write_npy_concat(dir.join("bad.npy"), &[&ids[..], &ids[..]], &[5]).unwrap_err();
        assert!(err.to_string().contains("does not hold 10 elements"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// If a Python with numpy is available (system `python3` or the peer venv), numpy itself
    /// loads the files; otherwise the test returns early (prints why).
    #[test]
    fn numpy_loads_the_files_if_available() {
        let venv = concat!(env!("CARGO_MANIFEST_DIR"), "/../benches/peers/.venv-peers/bin/python3");
        let python = ["python3", venv].into_iter().find(|py| {
            std::process::Command::new(py)
                .args(["-c", "import numpy"])
                .output()
                .is_ok_and(|o| o.status.success())
        });
        let Some(python) = python else {
            eprintln!("skipped: no python3 with numpy");
            return;
        };
        let dir = std::env::temp_dir().join(format!("gvln_npy_test_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (fd, fi) = (dir.join("d.npy"), dir.join("i.npy"));
        let depth: Vec<f32> = (0..12).map(|i| i as f32 * 0.25).collect();
        let ids: Vec<u16> = (0..12).map(|i| i * 1000).collect();
        write_npy(&fd, &depth, &[3, 4]).unwrap();
        write_npy(&fi, &ids, &[3, 4]).unwrap();
        let script = format!(
            "import numpy as np; d = np.load({:?}); i = np.load({:?}); \
             print(d.dtype.str, d.shape, d[2, 3], i.dtype.str, i.shape, int(i[1, 2]))",
            fd.display().to_string(),
            fi.display().to_string()
        );
        let out = std::process::Command::new(python)
            .args(["-c", &script])
            .output()
            .unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        // d[2, 3] = element 11 = 2.75; i[1, 2] = element 6 = 6000
        assert_eq!(
            String::from_utf8_lossy(&out.stdout).trim(),
            "<f4 (3, 4) 2.75 <u2 (3, 4) 6000"
        );
    }
}
