//! Pictures of observations for people: a depth colormap, instance colours, vertical stacking
//! into one strip, and PNG writing. Display only: nothing here feeds back into the simulation.

use std::path::Path;

use crate::error::{Result, SimError};
use crate::sensor::observation::Observation;

/// The Turbo colormap (Google, 2019) at `t ∈ [0, 1]`, from its published degree-5 polynomial
/// approximation; dark blue at 0, red at 1.
fn turbo(t: f32) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0) as f64;
    let r =
        0.13572138 + x * (4.6153926 + x * (-42.66032258 + x * (132.13108234 + x * (-152.94239396 + x * 59.28637943))));
    let g = 0.09140261 + x * (2.19418839 + x * (4.84296658 + x * (-14.18503333 + x * (4.27729857 + x * 2.82956604))));
    let b =
        0.1066733 + x * (12.64194608 + x * (-60.58204836 + x * (110.36276771 + x * (-89.90310912 + x * 27.34824973))));
    [r, g, b].map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
}

fn check_len(name: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(SimError::BufferSize { name, got, expected })
    }
}

/// Depth `[H, W]` (metres, `0` = invalid) to RGB `[H, W, 3]` with the Turbo colormap over
/// `[0, max_m]`: near = blue, `max_m` and beyond = dark red (display saturation), invalid
/// (zero, negative, non-finite) = black. Errors on a wrong buffer length or `max_m <= 0`.
pub fn depth_colormap(depth_m: &[f32], width_px: u32, height_px: u32, max_m: f32) -> Result<Vec<u8>> {
    check_len("depth_m", depth_m.len(), width_px as usize * height_px as usize)?;
    if !(max_m.is_finite() && max_m > 0.0) {
        return Err(SimError::config(
            "max_m",
            format!("must be finite and > 0, found {max_m}"),
        ));
    }
    let mut out = Vec::with_capacity(3 * depth_m.len());
    for &d in depth_m {
        let c = if d.is_finite() && d > 0.0 {
            turbo(d / max_m)
        } else {
            [0; 3]
        };
        out.extend_from_slice(&c);
    }
    Ok(out)
}

/// The display colour of an instance id: `0` (background) is black, every other id a stable
/// pseudo-random colour (a hash of the id, each channel in `[64, 255]` so it never looks black).
pub fn instance_color(id: u16) -> [u8; 3] {
    if id == 0 {
        return [0; 3];
    }
    // splitmix64 finaliser: a fixed bijective mix, so colours never change between runs
    let mut z = (id as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    [0, 8, 16].map(|s| 64 + ((z >> s) & 0xFF) as u8 % 192)
}

/// Instance ids `[H, W]` to RGB `[H, W, 3]` with [`instance_color`].
pub fn instance_colors(instance: &[u16]) -> Vec<u8> {
    instance.iter().flat_map(|&i| instance_color(i)).collect()
}

/// Stack RGB images of the same width top to bottom into one; returns the pixels and the total
/// height. Errors if an image's length is not a whole number of `width_px` RGB rows.
pub fn stack_vertically(width_px: u32, images: &[&[u8]]) -> Result<(Vec<u8>, u32)> {
    let row = 3 * width_px as usize;
    if row == 0 {
        return Err(SimError::config("width_px", "must be > 0"));
    }
    let mut out = Vec::with_capacity(images.iter().map(|i| i.len()).sum());
    for (k, img) in images.iter().enumerate() {
        if img.len() % row != 0 {
            return Err(SimError::config(
                format!("images[{k}]"),
                format!(
                    "has {} bytes, not a multiple of one {width_px}-px RGB row ({row})",
                    img.len()
                ),
            ));
        }
        out.extend_from_slice(img);
    }
    let h = (out.len() / row) as u32;
    Ok((out, h))
}

/// One strip for people: the observation's RGB, its depth colormap (`max_depth_m`) and its
/// instance colours, top to bottom. Returns the pixels, width and height.
pub fn observation_strip(obs: &Observation, max_depth_m: f32) -> Result<(Vec<u8>, u32, u32)> {
    let (w, h) = (obs.width_px, obs.height_px);
    check_len("rgb", obs.rgb.len(), 3 * w as usize * h as usize)?;
    check_len("instance", obs.instance.len(), w as usize * h as usize)?;
    let depth = depth_colormap(&obs.depth_m, w, h, max_depth_m)?;
    let inst = instance_colors(&obs.instance);
    let (pixels, total_h) = stack_vertically(w, &[&obs.rgb, &depth, &inst])?;
    Ok((pixels, w, total_h))
}

/// Write an RGB `[H, W, 3]` image as an 8-bit PNG.
pub fn write_png_rgb(path: impl AsRef<Path>, rgb: &[u8], width_px: u32, height_px: u32) -> Result<()> {
    let path = path.as_ref();
    check_len("rgb", rgb.len(), 3 * width_px as usize * height_px as usize)?;
    let io = |e: &dyn std::fmt::Display| SimError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let file = std::fs::File::create(path).map_err(|e| io(&e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width_px, height_px);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| io(&e))?;
    writer.write_image_data(rgb).map_err(|e| io(&e))?;
    writer.finish().map_err(|e| io(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colormap_ends_invalid_and_order() {
        let d = [0.0, 0.5, 5.0, 10.0, f32::NAN, -1.0, 20.0];
        let c = depth_colormap(&d, 7, 1, 10.0).unwrap();
        let px = |i: usize| [c[3 * i], c[3 * i + 1], c[3 * i + 2]];
        for i in [0, 4, 5] {
            assert_eq!(px(i), [0, 0, 0]);
        }
        // Turbo: near is blue-dominant, far is red-dominant, the middle is green-dominant
        let (near, mid, far) = (px(1), px(2), px(3));
        assert!(near[2] > near[0], "{near:?}");
        assert!(mid[1] > mid[0] && mid[1] > mid[2], "{mid:?}");
        assert!(far[0] > far[2] && far[0] > far[1], "{far:?}");
        assert_eq!(px(6), far); // saturates beyond max_m
        assert!(depth_colormap(&d, 3, 1, 10.0).is_err());
        assert!(depth_colormap(&d, 7, 1, 0.0).is_err());
    }

    #[test]
    fn instance_colours_are_stable_and_distinct() {
        assert_eq!(instance_color(0), [0, 0, 0]);
        let cs: Vec<[u8; 3]> = (1..=500).map(instance_color).collect();
        assert!(cs.iter().all(|c| c.iter().all(|&v| v >= 64)));
        let distinct: std::collections::HashSet<_> = cs.iter().collect();
        assert!(distinct.len() >= 499);
        assert_eq!(instance_colors(&[3, 0]), [instance_color(3), [0; 3]].concat());
    }

    #[test]
    fn stacking_and_png_round_trip() {
        let a = vec![10u8; 2 * 3];
        let b = vec![20u8; 2 * 2 * 3];
        let (s, h) = stack_vertically(2, &[&a, &b]).unwrap();
        assert_eq!(h, 3);
        assert_eq!(&s[..6], &a[..]);
        assert!(stack_vertically(2, &[&a[..5]])
            .unwrap_err()
            .to_string()
            .contains("images[0]"));

        let mut obs = Observation::new(4, 2);
        obs.rgb.iter_mut().enumerate().for_each(|(i, v)| *v = i as u8);
        obs.depth_m[3] = 2.0;
        obs.instance[5] = 9;
        let (strip, w, h) = observation_strip(&obs, 5.0).unwrap();
        assert_eq!((w, h, strip.len()), (4, 6, 4 * 6 * 3));
        // decode with the png crate (an independent reader)
        let path = std::env::temp_dir().join(format!("gvln_strip_{}.png", std::process::id()));
        write_png_rgb(&path, &strip, w, h).unwrap();
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!((info.width, info.height, info.color_type), (4, 6, png::ColorType::Rgb));
        assert_eq!(&buf[..info.buffer_size()], &strip[..]);
        // rows 2..4 are the depth map: pixel 3 coloured, pixel 0 black; rows 4..6 instance colours
        assert_eq!(&buf[2 * 12..2 * 12 + 3], &[0, 0, 0]);
        assert_ne!(&buf[2 * 12 + 9..2 * 12 + 12], &[0, 0, 0]);
        assert_eq!(&buf[4 * 12 + 15..4 * 12 + 18], &instance_color(9));
        assert!(write_png_rgb("/nonexistent_dir/x.png", &strip, w, h).is_err());
    }
}
