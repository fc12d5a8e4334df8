//! [`PngEncoder`]: PNG files of RGB8 images, byte for byte the files `png` writes with
//! `Compression::Fastest` (the Up filter on every row, then fdeflate's single static Huffman code for
//! literal bytes and runs of zero bytes), in a fraction of its time.
//!
//! Why it exists: PNG encoding was about a sixth of a data build's CPU (BENCHMARKS.md, data engine).
//! fdeflate's compressor pushes every 64 bits through `io::Write` and branches on every 8-byte word,
//! and those branches mispredict: 74% of the words of a filtered panorama are zero, scattered among the
//! rest. This writes the same code words through a register bit writer into a reserved buffer, visits
//! only the non-zero words (from a bit mask), and takes any zero run of up to 258 bytes from one table
//! entry.
//!
//! Nothing of fdeflate's code is restated here. The literal/length and distance codes are read from
//! the dynamic-block header fdeflate writes (RFC 1951 §3.2.7) and rebuilt as canonical codes
//! (§3.2.2); [`PngEncoder::new`] then compresses a probe (every byte value, zero runs of every length
//! class) with both and keeps the fast path only if the streams are identical. Otherwise, and for
//! images whose compressed stream would exceed the stored size (where `png` falls back to stored
//! blocks), [`encode_png`](super::encode_png) calls `png` itself. The tests compare whole files with
//! `png`'s on renders and random images.

use std::sync::OnceLock;

use crate::error::{EnvError, Result};

/// PNG signature (PNG spec §5.2).
const SIGNATURE: [u8; 8] = [137, 80, 78, 71, 13, 10, 26, 10];
/// Filter type byte of the Up filter (PNG spec §9.2), the filter of `Compression::Fastest`.
const FILTER_UP: u8 = 2;
/// Literal/length symbol of the end of a block.
const END_OF_BLOCK: usize = 256;
/// Longest match length of deflate (symbol 285).
const MAX_MATCH: u32 = 258;
/// Order in which a dynamic block lists the code lengths of its code-length code (RFC 1951 §3.2.7).
const CL_ORDER: [usize; 19] = [16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15];
/// Most bits put between two flushes of [`Bits`] (four 12-bit literals or one match, plus the up to 7
/// pending bits, stay within the 64-bit accumulator).
const MAX_BITS_PER_FLUSH: u32 = 56;

/// The encoder's code tables (module docs). Built once per process by [`PngEncoder::shared`].
#[derive(Debug)]
pub struct PngEncoder {
    /// The zlib header and dynamic-block header fdeflate writes, `header_bits` bits long.
    header: Vec<u8>,
    header_bits: usize,
    /// Per byte value: its literal code, bit-reversed for LSB-first packing, `| length << 16`.
    literal: [u32; 256],
    /// Per match length 3..=258 (index `length - 3`): the length symbol's code, its extra bits and the
    /// code of distance 1, as one bit string `| bit count << 24`.
    run_of: [u32; 256],
    /// Per zero run of 0..=258 bytes (index `run`): its whole code (see [`PngEncoder::zero_run`])
    /// `| bit count << 56`; nothing for 0.
    short_run: [u64; 259],
    /// The end-of-block code `| length << 16`.
    end_of_block: u32,
}

/// LSB-first bit reader over a deflate stream (for the header only).
struct BitReader<'a> {
    data: &'a [u8],
    pos_bits: usize,
}

impl BitReader<'_> {
    fn bits(&mut self, n: usize) -> Option<u32> {
        let mut v = 0u32;
        for i in 0..n {
            let byte = *self.data.get(self.pos_bits / 8)?;
            v |= u32::from(byte >> (self.pos_bits % 8) & 1) << i;
            self.pos_bits += 1;
        }
        Some(v)
    }

    /// Decodes one symbol of the canonical code with `lengths` and `codes` (packed MSB-first).
    fn symbol(&mut self, lengths: &[u8], codes: &[u32]) -> Option<usize> {
        let (mut code, mut len) = (0u32, 0u8);
        while len < 16 {
            code = code << 1 | self.bits(1)?;
            len += 1;
            if let Some(s) = (0..lengths.len()).find(|&s| lengths[s] == len && codes[s] == code) {
                return Some(s);
            }
        }
        None
    }
}

/// Canonical Huffman codes (MSB-first values) of `lengths` (RFC 1951 §3.2.2); `None` if oversubscribed.
fn canonical_codes(lengths: &[u8]) -> Option<Vec<u32>> {
    let mut count = [0u32; 16];
    for &l in lengths {
        *count.get_mut(usize::from(l))? += 1;
    }
    count[0] = 0;
    let mut next = [0u32; 16];
    let mut code = 0u32;
    for bits in 1..16 {
        code = (code + count[bits - 1]) << 1;
        if count[bits] > 0 && code + count[bits] > 1 << bits {
            return None;
        }
        next[bits] = code;
    }
    let mut out = vec![0u32; lengths.len()];
    for (s, &l) in lengths.iter().enumerate() {
        if l > 0 {
            out[s] = next[usize::from(l)];
            next[usize::from(l)] += 1;
        }
    }
    Some(out)
}

/// `code`'s low `len` bits in reverse order (deflate sends Huffman codes most significant bit first).
fn reversed(code: u32, len: u8) -> u32 {
    if len == 0 {
        0
    } else {
        code.reverse_bits() >> (32 - u32::from(len))
    }
}

/// Symbol and extra-bit count of match length `len` (3..=258), RFC 1951 §3.2.5.
fn length_symbol(len: u32) -> (usize, u32, u32) {
    if len == MAX_MATCH {
        return (285, 0, 0);
    }
    let mut base = 3;
    for sym in 257..285 {
        let extra = if sym < 265 { 0 } else { (sym - 261) / 4 };
        let span = 1 << extra;
        if len < base + span {
            return (sym as usize, extra, len - base);
        }
        base += span;
    }
    unreachable!("lengths 3..=257 are covered by symbols 257..=284")
}

/// Branch-free LSB-first bit writer state: every flush stores 8 bytes at `pos` and advances by the
/// whole bytes, keeping fewer than 8 bits in `acc`. Kept apart from the buffer so that, inlined, its
/// fields live in registers (byte stores through the buffer could alias a `Vec`'s own fields).
#[derive(Clone, Copy, Debug)]
struct Bits {
    pos: usize,
    acc: u64,
    n: u32,
}

impl Bits {
    #[inline(always)]
    fn put(&mut self, bits: u64, n: u32) {
        self.acc |= bits << self.n;
        self.n += n;
    }

    /// At most [`MAX_BITS_PER_FLUSH`] bits may have been put since the last flush; `buf` must hold 8
    /// bytes past `pos` (the callers reserve them row by row).
    #[inline(always)]
    fn flush(&mut self, buf: &mut [u8]) {
        debug_assert!(self.n <= MAX_BITS_PER_FLUSH + 7);
        buf[self.pos..self.pos + 8].copy_from_slice(&self.acc.to_le_bytes());
        let bytes = self.n >> 3;
        self.pos += bytes as usize;
        self.acc = self.acc.checked_shr(bytes * 8).unwrap_or(0);
        self.n &= 7;
    }
}

/// Grows `out` (zero-filled) so that `bytes` more bytes and a flush's 8-byte store fit after `pos`.
fn reserve(out: &mut Vec<u8>, pos: usize, bytes: usize) {
    let need = pos + bytes + 8;
    if out.len() < need {
        let grown = need.max(2 * out.len());
        out.resize(grown, 0);
    }
}

impl PngEncoder {
    /// The process-wide tables, or `None` when fdeflate's stream could not be reproduced (then every
    /// image goes through `png`).
    pub fn shared() -> Option<&'static PngEncoder> {
        static SHARED: OnceLock<Option<PngEncoder>> = OnceLock::new();
        SHARED.get_or_init(|| PngEncoder::new().ok()).as_ref()
    }

    /// Reads fdeflate's code from its header and checks the fast path against fdeflate on a probe
    /// (module docs). Errors name the step that failed.
    pub fn new() -> Result<PngEncoder> {
        let bad = |what: &str| EnvError::Invalid(format!("png encoder: {what}"));
        let empty = fdeflate::Compressor::new(Vec::new())
            .and_then(|c| c.finish())
            .map_err(|e| bad(&format!("fdeflate: {e}")))?;
        if empty.len() < 2 {
            return Err(bad("fdeflate wrote no zlib header"));
        }
        let mut r = BitReader {
            data: &empty,
            pos_bits: 16,
        };
        let mut read = |n: usize| r.bits(n).ok_or_else(|| bad("fdeflate's header ends early"));
        let (_final, kind) = (read(1)?, read(2)?);
        if kind != 2 {
            return Err(bad("fdeflate's block is not a dynamic-code block"));
        }
        let (hlit, hdist, hclen) = (read(5)? as usize + 257, read(5)? as usize + 1, read(4)? as usize + 4);
        let mut cl = [0u8; 19];
        for &s in &CL_ORDER[..hclen] {
            cl[s] = read(3)? as u8;
        }
        let cl_codes = canonical_codes(&cl).ok_or_else(|| bad("oversubscribed code-length code"))?;
        let mut lengths: Vec<u8> = Vec::with_capacity(hlit + hdist);
        while lengths.len() < hlit + hdist {
            let s = r
                .symbol(&cl, &cl_codes)
                .ok_or_else(|| bad("invalid code-length code in fdeflate's header"))?;
            let mut read = |n: usize| r.bits(n).ok_or_else(|| bad("fdeflate's header ends early"));
            match s {
                0..=15 => lengths.push(s as u8),
                16 => {
                    let prev = *lengths.last().ok_or_else(|| bad("a repeat before any code length"))?;
                    let n = 3 + read(2)?;
                    lengths.extend(std::iter::repeat_n(prev, n as usize));
                }
                17 => lengths.extend(std::iter::repeat_n(0, 3 + read(3)? as usize)),
                _ => lengths.extend(std::iter::repeat_n(0, 11 + read(7)? as usize)),
            }
        }
        if lengths.len() != hlit + hdist {
            return Err(bad("code lengths overrun fdeflate's header"));
        }
        let header_bits = r.pos_bits;
        let (lit_len, dist_len) = lengths.split_at(hlit);
        let lit_codes = canonical_codes(lit_len).ok_or_else(|| bad("oversubscribed literal code"))?;
        let dist_codes = canonical_codes(dist_len).ok_or_else(|| bad("oversubscribed distance code"))?;
        let code = |s: usize| -> Result<(u32, u32)> {
            match lit_len.get(s) {
                Some(&l) if l > 0 && l <= 12 => Ok((reversed(lit_codes[s], l), u32::from(l))),
                _ => Err(bad(&format!(
                    "literal/length symbol {s} has no code of at most 12 bits"
                ))),
            }
        };
        let (d_code, d_len) = match dist_len.first() {
            Some(&l) if l > 0 => (reversed(dist_codes[0], l), u32::from(l)),
            _ => return Err(bad("distance 1 has no code")),
        };
        let mut literal = [0u32; 256];
        for (b, e) in literal.iter_mut().enumerate() {
            let (c, l) = code(b)?;
            *e = c | l << 16;
        }
        let mut run_of = [0u32; 256];
        for (i, e) in run_of.iter_mut().enumerate() {
            let (sym, extra_n, extra) = length_symbol(i as u32 + 3);
            let (c, l) = code(sym)?;
            let n = l + extra_n + d_len;
            if n > 24 {
                return Err(bad("a match code is longer than 24 bits"));
            }
            *e = (c | extra << l | d_code << (l + extra_n)) | n << 24;
        }
        if literal[0] & 0xffff != 0 {
            return Err(bad("the literal zero's code is not all zero bits"));
        }
        let zero = u64::from(literal[0] & 0xffff);
        let zero_n = literal[0] >> 16;
        let mut short_run = [0u64; 259];
        for (left, e) in short_run[1..].iter_mut().enumerate() {
            let (bits, n) = if left > 4 {
                let m = run_of[left - 3];
                (u64::from(m & 0xff_ffff), m >> 24)
            } else {
                (0..left).fold((0u64, 0u32), |(b, n), _| (b | zero << n, n + zero_n))
            };
            if zero_n + n > MAX_BITS_PER_FLUSH {
                return Err(bad("a zero run's code is longer than the bit writer holds"));
            }
            *e = zero | bits << zero_n | u64::from(zero_n + n) << 56;
        }
        let (c, l) = code(END_OF_BLOCK)?;
        let enc = PngEncoder {
            header: empty[..header_bits.div_ceil(8)].to_vec(),
            header_bits,
            literal,
            run_of,
            short_run,
            end_of_block: c | l << 16,
        };
        // The probe: every byte value, then zero runs from 1 to 600 bytes at every alignment.
        let mut probe: Vec<u8> = (0..=255u8).collect();
        for run in 1..600usize {
            probe.extend(std::iter::repeat_n(0, run));
            probe.push((run % 255) as u8 + 1);
        }
        let rows: Vec<&[u8]> = probe.chunks(1021).collect();
        let mut theirs = fdeflate::Compressor::new(Vec::new()).map_err(|e| bad(&format!("fdeflate: {e}")))?;
        for row in &rows {
            theirs.write_data(row).map_err(|e| bad(&format!("fdeflate: {e}")))?;
        }
        let theirs = theirs.finish().map_err(|e| bad(&format!("fdeflate: {e}")))?;
        let mut ours = Vec::new();
        enc.zlib_stream(&rows, &mut ours);
        if ours != theirs {
            return Err(bad("the probe's stream differs from fdeflate's"));
        }
        Ok(enc)
    }

    /// Appends the zlib stream of `rows` (each compressed as fdeflate compresses one `write_data` call)
    /// to `out`.
    fn zlib_stream(&self, rows: &[&[u8]], out: &mut Vec<u8>) {
        let (mut bits, mut adler) = self.begin(out);
        for row in rows {
            adler.write(row);
            self.row(out, &mut bits, row);
        }
        self.end(out, bits, &adler);
    }

    /// Starts a zlib stream at the end of `out`: fdeflate's header, bit for bit.
    fn begin(&self, out: &mut Vec<u8>) -> (Bits, simd_adler32::Adler32) {
        let whole = self.header_bits / 8;
        out.extend_from_slice(&self.header[..whole]);
        let mut bits = Bits {
            pos: out.len(),
            acc: 0,
            n: 0,
        };
        let rest = (self.header_bits % 8) as u32;
        if rest > 0 {
            bits.put(u64::from(self.header[whole]) & ((1 << rest) - 1), rest);
        }
        (bits, simd_adler32::Adler32::new())
    }

    /// Ends the stream: end of block, padding to a byte, the Adler-32 of the uncompressed bytes.
    fn end(&self, out: &mut Vec<u8>, mut bits: Bits, adler: &simd_adler32::Adler32) {
        reserve(out, bits.pos, 8);
        let e = self.end_of_block;
        bits.put(u64::from(e & 0xffff), e >> 16);
        bits.flush(out);
        out.truncate(bits.pos + usize::from(bits.n > 0));
        out.extend_from_slice(&adler.finish().to_be_bytes());
    }

    /// The literals of `word` but its first `skip_head` and last `skip_tail` bytes (zero bytes that
    /// belong to runs; together fewer than 8), in two groups of four (4 x 12 bits + 7 pending < 64).
    /// Without branches on the data: a skipped byte is a zero, whose code is all zero bits
    /// ([`PngEncoder::new`] checks), so the skipped head is shifted out and the tail's bits dropped.
    #[inline(always)]
    fn word_literals(&self, b: &mut Bits, buf: &mut [u8], word: &[u8; 8], skip_head: u32, skip_tail: u32) {
        let zero_n = self.literal[0] >> 16;
        let skips = [
            (skip_head.min(4), skip_tail.saturating_sub(4)),
            (skip_head.saturating_sub(4), skip_tail.min(4)),
        ];
        for (half, (head, tail)) in skips.into_iter().enumerate() {
            let e = |i: usize| self.literal[usize::from(word[4 * half + i])];
            let (a0, a1, a2, a3) = (e(0), e(1), e(2), e(3));
            let (n0, n1, n2) = (a0 >> 16, a1 >> 16, a2 >> 16);
            let bits = u64::from(a0 & 0xffff)
                | u64::from(a1 & 0xffff) << n0
                | u64::from(a2 & 0xffff) << (n0 + n1)
                | u64::from(a3 & 0xffff) << (n0 + n1 + n2);
            let n = n0 + n1 + n2 + (a3 >> 16);
            b.put(bits >> (head * zero_n), n - (head + tail) * zero_n);
            b.flush(buf);
        }
    }

    /// A run of `run` zero bytes as fdeflate writes it: one literal zero, then matches of distance 1
    /// (258 bytes each while at least 258 remain, then one of the rest if it is over 4 bytes, else
    /// literal zeros). Runs of up to 258 bytes are one table entry.
    /// `run` may be 0 (nothing is written): callers need not branch on whether a run is pending.
    #[inline(always)]
    fn zero_run(&self, b: &mut Bits, buf: &mut [u8], run: u32) {
        if run <= MAX_MATCH {
            let e = self.short_run[run as usize];
            b.put(e & ((1 << 56) - 1), (e >> 56) as u32);
            b.flush(buf);
            return;
        }
        let mut left = run - 1;
        let zero = self.literal[0];
        b.put(u64::from(zero & 0xffff), zero >> 16);
        b.flush(buf);
        while left >= MAX_MATCH {
            let e = self.run_of[(MAX_MATCH - 3) as usize];
            b.put(u64::from(e & 0xff_ffff), e >> 24);
            b.flush(buf);
            left -= MAX_MATCH;
        }
        // the rest without its leading literal zero: the entry's bits above that literal
        let e = self.short_run[left as usize + 1];
        let zero_n = zero >> 16;
        b.put((e & ((1 << 56) - 1)) >> zero_n, (e >> 56) as u32 - zero_n);
        b.flush(buf);
    }

    /// One `write_data` call of fdeflate. It reads 8-byte words; a run of zero bytes starts at a
    /// whole-zero word or at the zero bytes that end a word, takes in the following zero words and the
    /// zero bytes that begin the next non-zero word; every other byte (and the last `len % 8` bytes)
    /// is a literal. Most words of a filtered render are zero (74% in the data build's panoramas), so
    /// the loop visits only the non-zero ones, found from a bit mask, instead of branching on every word
    /// (those branches mispredict wherever zero and non-zero words alternate).
    fn row(&self, out: &mut Vec<u8>, bits: &mut Bits, data: &[u8]) {
        // at most 12 bits per literal, and a run's codes take fewer bits than its bytes' literals
        reserve(out, bits.pos, data.len() * 12 / 8 + 64);
        let buf = out.as_mut_slice();
        let mut b = *bits;
        let whole = data.len() / 8;
        let word_at = |k: usize| -> [u8; 8] { data[8 * k..8 * k + 8].try_into().expect("8-byte word") };
        let mut run = 0u32;
        let mut next = 0usize;
        for block in (0..whole).step_by(64) {
            let mut nonzero = 0u64;
            for i in 0..(whole - block).min(64) {
                nonzero |= u64::from(u64::from_le_bytes(word_at(block + i)) != 0) << i;
            }
            while nonzero != 0 {
                let k = block + nonzero.trailing_zeros() as usize;
                nonzero &= nonzero - 1;
                // the zero words since the last non-zero one extend the pending run
                run += 8 * (k - next) as u32;
                let word = word_at(k);
                let v = u64::from_le_bytes(word);
                let (head, tail) = (v.trailing_zeros() / 8, v.leading_zeros() / 8);
                // a pending run takes in the word's leading zeros; without one they are literals
                let first = if run > 0 { head } else { 0 };
                self.zero_run(&mut b, buf, run + first);
                self.word_literals(&mut b, buf, &word, first, tail);
                run = tail;
                next = k + 1;
            }
        }
        run += 8 * (whole - next) as u32;
        self.zero_run(&mut b, buf, run);
        let rest = &data[8 * whole..];
        let mut last = [0u8; 8];
        last[..rest.len()].copy_from_slice(rest);
        self.word_literals(&mut b, buf, &last, 0, 8 - rest.len() as u32);
        *bits = b;
    }

    /// The PNG file of an RGB8 image, `None` when its compressed stream would exceed the stored size
    /// or one IDAT chunk (the caller then uses `png`, which stores or splits such images). Errors on a
    /// buffer of the wrong size.
    pub fn encode(&self, width_px: u32, height_px: u32, rgb: &[u8]) -> Result<Option<Vec<u8>>> {
        let row_len = 3 * width_px as usize;
        if width_px == 0 || height_px == 0 || rgb.len() != row_len * height_px as usize {
            return Err(EnvError::Invalid(format!(
                "png encoding: {} bytes for a {width_px}x{height_px} RGB image (expected {})",
                rgb.len(),
                row_len * height_px as usize
            )));
        }
        let mut out = Vec::with_capacity(rgb.len() / 4);
        out.extend_from_slice(&SIGNATURE);
        let mut ihdr = [0u8; 13];
        ihdr[..4].copy_from_slice(&width_px.to_be_bytes());
        ihdr[4..8].copy_from_slice(&height_px.to_be_bytes());
        ihdr[8] = 8; // bit depth
        ihdr[9] = 2; // colour type RGB; compression, filter and interlace methods 0
        chunk(&mut out, b"IHDR", &ihdr);
        let idat_at = out.len();
        out.extend_from_slice(&[0, 0, 0, 0]);
        out.extend_from_slice(b"IDAT");
        // each row Up-filtered behind its filter byte, as `png` hands it to fdeflate
        let (mut bits, mut adler) = self.begin(&mut out);
        let mut filtered = vec![0u8; row_len + 1];
        filtered[0] = FILTER_UP;
        let mut prev: &[u8] = &[];
        for line in rgb.chunks_exact(row_len) {
            if prev.is_empty() {
                filtered[1..].copy_from_slice(line);
            } else {
                for ((d, &c), &p) in filtered[1..].iter_mut().zip(line).zip(prev) {
                    *d = c.wrapping_sub(p);
                }
            }
            adler.write(&filtered);
            self.row(&mut out, &mut bits, &filtered);
            prev = line;
        }
        self.end(&mut out, bits, &adler);
        let stored_len = (row_len + 1) * height_px as usize;
        let idat_len = out.len() - idat_at - 8;
        // png stores what fdeflate would grow, and splits IDAT data beyond 2^31 - 1 bytes
        if idat_len > fdeflate::StoredOnlyCompressor::<()>::compressed_size(stored_len)
            || idat_len > (u32::MAX >> 1) as usize
        {
            return Ok(None);
        }
        out[idat_at..idat_at + 4].copy_from_slice(&(idat_len as u32).to_be_bytes());
        let crc = crc32fast::hash(&out[idat_at + 4..]);
        out.extend_from_slice(&crc.to_be_bytes());
        chunk(&mut out, b"IEND", &[]);
        Ok(Some(out))
    }
}

/// Appends a PNG chunk (length, type, data, CRC of type and data; PNG spec §5.3).
fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let at = out.len();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    let crc = crc32fast::hash(&out[at..]);
    out.extend_from_slice(&crc.to_be_bytes());
}

#[cfg(test)]
mod tests {
    use super::super::export::{encode_png, encode_png_with_png};
    use super::*;

    /// The fast path is live: fdeflate's header parses and the probe's streams agree.
    #[test]
    fn the_code_read_from_fdeflate_reproduces_its_probe() {
        let enc = PngEncoder::new().unwrap();
        // fdeflate's literal zero is 2 bits of 0 (runs of up to 4 zeros are written as 0 bits)
        assert_eq!(enc.literal[0], 2 << 16);
        assert!(PngEncoder::shared().is_some());
    }

    /// The canonical codes of RFC 1951 §3.2.2's own example (lengths 3,3,3,3,3,2,4,4 for A..H).
    #[test]
    fn canonical_codes_follow_the_rfc_example() {
        let codes = canonical_codes(&[3, 3, 3, 3, 3, 2, 4, 4]).unwrap();
        assert_eq!(codes, vec![0b010, 0b011, 0b100, 0b101, 0b110, 0b00, 0b1110, 0b1111]);
        assert!(
            canonical_codes(&[1, 1, 1]).is_none(),
            "three 1-bit codes are oversubscribed"
        );
        assert_eq!(reversed(0b1110, 4), 0b0111);
    }

    /// RFC 1951 §3.2.5's length table at its class boundaries.
    #[test]
    fn length_symbols_follow_the_rfc_table() {
        let cases = [
            (3, (257, 0, 0)),
            (10, (264, 0, 0)),
            (11, (265, 1, 0)),
            (12, (265, 1, 1)),
            (18, (268, 1, 1)),
            (19, (269, 2, 0)),
            (34, (272, 2, 3)),
            (35, (273, 3, 0)),
            (67, (277, 4, 0)),
            (131, (281, 5, 0)),
            (227, (284, 5, 0)),
            (257, (284, 5, 30)),
            (258, (285, 0, 0)),
        ];
        for (len, want) in cases {
            assert_eq!(length_symbol(len), want, "length {len}");
        }
    }

    fn images() -> Vec<(u32, u32, Vec<u8>)> {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 24) as u8
        };
        let mut out = Vec::new();
        // 341 px: a row of 1,024 bytes, 128 whole words (two full 64-word blocks, no remainder)
        for (w, h) in [(960u32, 256u32), (1, 1), (2, 3), (7, 5), (333, 9), (86, 40), (341, 20)] {
            let n = (3 * w * h) as usize;
            // flat bands (long zero runs after the Up filter), gradients, noise, sparse dots, and zero
            // runs of every length ending at every offset of a word
            let mut rgb = vec![0u8; n];
            for (i, px) in rgb.iter_mut().enumerate() {
                let (x, y) = ((i / 3) as u32 % w, (i / 3) as u32 / w);
                *px = match (y / 2) % 5 {
                    0 => next(),
                    1 => (x * 255 / w) as u8,
                    2 => 77,
                    3 if (i % 97) < (y as usize % 23) => next(),
                    _ => ((x / 3 + y) % 4 == 0) as u8 * 200,
                };
            }
            out.push((w, h, rgb));
            out.push((w, h, vec![0; n]));
            out.push((w, h, (0..n).map(|_| next()).collect()));
        }
        out
    }

    /// Whole files equal `png`'s (`Compression::Fastest`) on every test image; noise that `png` stores
    /// uncompressed goes back to `png` and so also matches.
    #[test]
    fn files_equal_the_png_crates() {
        let enc = PngEncoder::new().unwrap();
        let mut fast = 0;
        for (k, (w, h, rgb)) in images().into_iter().enumerate() {
            let want = encode_png_with_png(w, h, &rgb).unwrap();
            match enc.encode(w, h, &rgb).unwrap() {
                Some(got) => {
                    assert!(got == want, "{w}x{h}: {} bytes against png's {}", got.len(), want.len());
                    fast += 1;
                }
                // images of a few pixels (the stream's 54-byte header) and pure noise are stored
                None => assert!(w * h < 100 || k % 3 == 2, "{w}x{h} image {k} was not compressed"),
            }
            assert!(encode_png(w, h, &rgb).unwrap() == want, "{w}x{h} through encode_png");
        }
        assert!(fast >= 8, "only {fast} images took the fast path");
    }

    /// Wrong buffer sizes and empty images are errors naming the sizes.
    #[test]
    fn bad_buffers_are_errors() {
        let enc = PngEncoder::new().unwrap();
        let e = enc.encode(4, 4, &[0u8; 10]).unwrap_err().to_string();
        assert!(e.contains("10 bytes") && e.contains("4x4") && e.contains("48"), "{e}");
        assert!(enc.encode(0, 4, &[]).is_err());
    }
}
