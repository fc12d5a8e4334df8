//! Reading back the `.npy` files of a GEAR set (format versions 1.0 and 2.0, C order, little-endian
//! `<f4`, `<u2`, `|u1`), checking dtype and shape; the writer is [`gvln_sim::sensor::npy`].

use std::path::Path;

use crate::{EnvError, Result};

/// An element type the reader supports (the writer's [`gvln_sim::sensor::npy::NpyElement`] types).
pub(crate) trait NpyRead: Copy {
    /// The accepted NumPy dtype strings (`|u1` may also be written `<u1`).
    const DESCRS: &'static [&'static str];
    /// Size of one element in bytes.
    const SIZE: usize;
    /// The value from its little-endian bytes (`b.len() == SIZE`).
    fn from_le(b: &[u8]) -> Self;
}

impl NpyRead for f32 {
    const DESCRS: &'static [&'static str] = &["<f4"];
    const SIZE: usize = 4;
    fn from_le(b: &[u8]) -> Self {
        f32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }
}

impl NpyRead for u16 {
    const DESCRS: &'static [&'static str] = &["<u2"];
    const SIZE: usize = 2;
    fn from_le(b: &[u8]) -> Self {
        u16::from_le_bytes([b[0], b[1]])
    }
}

impl NpyRead for u8 {
    const DESCRS: &'static [&'static str] = &["|u1", "<u1"];
    const SIZE: usize = 1;
    fn from_le(b: &[u8]) -> Self {
        b[0]
    }
}

fn bad(path: &Path, why: impl std::fmt::Display) -> EnvError {
    EnvError::Invalid(format!("{}: not a readable .npy array: {why}", path.display()))
}

/// The value text after `'key':` in a header dict.
fn header_field<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!("'{key}':");
    let i = header.find(&pat)? + pat.len();
    Some(header[i..].trim_start())
}

/// Parses `.npy` `bytes` (from `path`, for messages) as a C-order array of `T` with exactly `shape`.
pub(crate) fn parse_npy<T: NpyRead>(path: &Path, bytes: &[u8], shape: &[usize]) -> Result<Vec<T>> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad(path, "missing the \\x93NUMPY magic"));
    }
    let (header_len, start) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(bad(path, format!("unsupported format version {v}"))),
    };
    let header = bytes
        .get(start..start + header_len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| bad(path, "truncated or non-text header"))?;
    let descr = header_field(header, "descr")
        .and_then(|v| v.strip_prefix('\''))
        .and_then(|v| v.split('\'').next())
        .ok_or_else(|| bad(path, "no descr in the header"))?;
    if !T::DESCRS.contains(&descr) {
        return Err(bad(path, format!("dtype is {descr}, expected {}", T::DESCRS[0])));
    }
    let fortran = header_field(header, "fortran_order").ok_or_else(|| bad(path, "no fortran_order in the header"))?;
    if !fortran.starts_with("False") {
        return Err(bad(path, "Fortran order is not supported (C order expected)"));
    }
    let dims = header_field(header, "shape")
        .and_then(|v| v.strip_prefix('('))
        .and_then(|v| v.split(')').next())
        .ok_or_else(|| bad(path, "no shape in the header"))?;
    let got: Vec<usize> = dims
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<usize>()
                .map_err(|_| bad(path, format!("bad shape entry `{t}`")))
        })
        .collect::<Result<_>>()?;
    if got != shape {
        return Err(bad(path, format!("shape is {got:?}, expected {shape:?}")));
    }
    let n: usize = shape.iter().product();
    let data = &bytes[start + header_len..];
    if data.len() != n * T::SIZE {
        return Err(bad(
            path,
            format!("{} data bytes, shape {shape:?} needs {}", data.len(), n * T::SIZE),
        ));
    }
    Ok(data.chunks_exact(T::SIZE).map(T::from_le).collect())
}

/// Reads `path` as a C-order `.npy` array of `T` with exactly `shape`.
pub(crate) fn read_npy<T: NpyRead>(path: &Path, shape: &[usize]) -> Result<Vec<T>> {
    let bytes = std::fs::read(path).map_err(|e| EnvError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse_npy(path, &bytes, shape)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gvln_sim::sensor::npy::npy_bytes;

    #[test]
    fn reads_back_what_the_sim_writer_writes_and_rejects_mismatches() {
        let p = Path::new("x.npy");
        let depth: Vec<f32> = (0..12).map(|i| i as f32 * 0.25 - 1.0).collect();
        let b = npy_bytes(&depth, &[3, 4]).unwrap();
        assert_eq!(parse_npy::<f32>(p, &b, &[3, 4]).unwrap(), depth);
        let e = parse_npy::<f32>(p, &b, &[4, 3]).unwrap_err().to_string();
        assert!(e.contains("shape is [3, 4]"), "{e}");
        let e = parse_npy::<u16>(p, &b, &[3, 4]).unwrap_err().to_string();
        assert!(e.contains("dtype is <f4"), "{e}");
        let ids: Vec<u16> = vec![0, 1, 513, 65535];
        assert_eq!(parse_npy::<u16>(p, &npy_bytes(&ids, &[4]).unwrap(), &[4]).unwrap(), ids);
        let rgb: Vec<u8> = (0..18).collect();
        assert_eq!(
            parse_npy::<u8>(p, &npy_bytes(&rgb, &[2, 3, 3]).unwrap(), &[2, 3, 3]).unwrap(),
            rgb
        );
        // Truncated data and a wrong magic are errors, not panics.
        let mut t = npy_bytes(&rgb, &[2, 3, 3]).unwrap();
        t.pop();
        assert!(parse_npy::<u8>(p, &t, &[2, 3, 3])
            .unwrap_err()
            .to_string()
            .contains("data bytes"));
        assert!(parse_npy::<u8>(p, b"NUMPY....", &[1]).is_err());
        assert!(parse_npy::<u8>(p, b"", &[1]).is_err());
    }
}
