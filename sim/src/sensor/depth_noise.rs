//! [`DepthNoise`]: depth-sensor noise models applied to rendered z-depth (metres, `0` = invalid).
//!
//! The `d435` model is the paper's appendix "Robustness to Depth Noise" (eq. `stereo-depth-noise`):
//! a stereo camera with baseline `B` measures disparity `d = fx·B/Z` pixels; Gaussian sub-pixel error
//! `ε ~ N(0, σd²)` is added, the disparity is quantized to steps of `q` pixels, and depth is
//! reconstructed as `Ẑ = fx·B/d̂`:
//!
//! ```text
//! d = fx B / Z,   d~ = d + ε,   d^ = q round(d~ / q),   Z^ = fx B / d^
//! ```
//!
//! Only finite `Z` with `min < Z < max` (strict, `0.17 < Z < 5` m by default) is measured; anything
//! else, a non-positive `d^`, and any `Z^` that is non-finite or outside `(min, max)` becomes `0.0`
//! (no valid depth). Out-of-range depths are **not** clamped to the limits, which would create
//! artificial surfaces at 5 m. To first order `σZ ≈ Z²σd/(fx B)`; quantization adds `q²/12` to the
//! disparity variance (Sheppard's correction), i.e. `σZ ≈ Z²·sqrt(σd² + q²/12)/(fx B)`.

use rand::Rng;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::sensor::camera_rig::CameraRig;
use crate::sensor::observation::Observation;

/// A depth-noise model. Serialized with a `model` tag: `{"model": "none"}` or
/// `{"model": "d435", "baseline_m": 0.05, ...}`. New sensor models are new variants.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum DepthNoise {
    /// Depth is passed through unchanged.
    #[default]
    None,
    /// Stereo disparity noise and quantization (Intel RealSense D435-like), see the module docs.
    D435 {
        /// Stereo baseline `B`, metres (paper: 0.05).
        baseline_m: f32,
        /// Standard deviation of the disparity error `σd`, pixels (paper: 0.08).
        sigma_disparity_px: f32,
        /// Disparity quantization step `q`, pixels (paper: 1/32).
        quantization_px: f32,
        /// Exclusive lower limit of measurable depth, metres (paper: 0.17).
        min_depth_m: f32,
        /// Exclusive upper limit of measurable depth, metres (paper: 5.0).
        max_depth_m: f32,
    },
}

/// Names accepted by [`DepthNoise::preset`].
pub const DEPTH_NOISE_PRESETS: [&str; 2] = ["none", "d435"];

impl DepthNoise {
    /// The paper's D435 parameters: `B = 0.05 m`, `σd = 0.08 px`, `q = 1/32 px`, `(0.17, 5) m`.
    pub const fn d435() -> Self {
        DepthNoise::D435 {
            baseline_m: 0.05,
            sigma_disparity_px: 0.08,
            quantization_px: 1.0 / 32.0,
            min_depth_m: 0.17,
            max_depth_m: 5.0,
        }
    }

    /// A named preset: `"none"` or `"d435"`. The error lists the valid names.
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "none" => Ok(DepthNoise::None),
            "d435" => Ok(Self::d435()),
            _ => Err(SimError::config(
                "depth_noise",
                format!("unknown preset `{name}`; valid: {}", DEPTH_NOISE_PRESETS.join(", ")),
            )),
        }
    }

    /// Check the parameters; the error names the offending field.
    pub fn validate(&self) -> Result<()> {
        match *self {
            DepthNoise::None => Ok(()),
            DepthNoise::D435 {
                baseline_m,
                sigma_disparity_px,
                quantization_px,
                min_depth_m,
                max_depth_m,
            } => {
                let positive = |name: &str, v: f32| {
                    if v.is_finite() && v > 0.0 {
                        Ok(())
                    } else {
                        Err(SimError::config(
                            format!("depth_noise.{name}"),
                            format!("must be finite and > 0, found {v}"),
                        ))
                    }
                };
                positive("baseline_m", baseline_m)?;
                positive("quantization_px", quantization_px)?;
                if !(sigma_disparity_px.is_finite() && sigma_disparity_px >= 0.0) {
                    return Err(SimError::config(
                        "depth_noise.sigma_disparity_px",
                        format!("must be finite and >= 0, found {sigma_disparity_px}"),
                    ));
                }
                if !(min_depth_m.is_finite() && min_depth_m >= 0.0) {
                    return Err(SimError::config(
                        "depth_noise.min_depth_m",
                        format!("must be finite and >= 0, found {min_depth_m}"),
                    ));
                }
                if !(max_depth_m.is_finite() && max_depth_m > min_depth_m) {
                    return Err(SimError::config(
                        "depth_noise.max_depth_m",
                        format!("must be finite and > min_depth_m ({min_depth_m}), found {max_depth_m}"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// Apply the model in place to the depth of ONE camera (metres, z-distance, `0` = invalid).
    ///
    /// `fx_px` is that camera's horizontal focal length in pixels (each panel of a rig has its own).
    /// The D435 model draws exactly one standard normal from `rng` per element, valid or not, in
    /// slice order, so the noise of a pixel does not depend on which other pixels are valid and the
    /// same seed gives the same bits. Errors on invalid parameters or a non-positive `fx_px`.
    pub fn apply(&self, depth_m: &mut [f32], fx_px: f32, rng: &mut Pcg64Mcg) -> Result<()> {
        self.validate()?;
        let DepthNoise::D435 {
            baseline_m,
            sigma_disparity_px,
            quantization_px,
            min_depth_m,
            max_depth_m,
        } = *self
        else {
            return Ok(());
        };
        if !(fx_px.is_finite() && fx_px > 0.0) {
            return Err(SimError::config(
                "fx_px",
                format!("must be finite and > 0, found {fx_px}"),
            ));
        }
        let p = StereoParams {
            fxb: fx_px as f64 * baseline_m as f64,
            sigma_px: sigma_disparity_px as f64,
            q_px: quantization_px as f64,
            min_m: min_depth_m,
            max_m: max_depth_m,
        };
        for z in depth_m.iter_mut() {
            let eps: f64 = rng.sample(StandardNormal);
            *z = p.measure(*z, eps);
        }
        Ok(())
    }
}

impl DepthNoise {
    /// Apply the model to a stitched observation of `rig`, panel by panel with each panel's own
    /// `fx` ([`DepthNoise::apply`] on each row of the panel's column band; panels left to right,
    /// rows top to bottom, so the draw order is fixed). Errors if `obs` is not sized for `rig`.
    pub fn apply_to_observation(&self, rig: &CameraRig, obs: &mut Observation, rng: &mut Pcg64Mcg) -> Result<()> {
        let l = rig.layout();
        let (w, h) = (l.width_px(), l.height_px());
        if (obs.width_px, obs.height_px) != (w, h) {
            return Err(SimError::config(
                "observation",
                format!(
                    "is {}x{} but the rig's stitched view is {w}x{h}",
                    obs.width_px, obs.height_px
                ),
            ));
        }
        self.apply_to_depth(rig, &mut obs.depth_m, rng)
    }

    /// [`DepthNoise::apply_to_observation`] on a bare stitched depth buffer of `rig` (`[H, W]`,
    /// row-major), for callers that render straight into their own buffers; the same values are
    /// drawn in the same order. Errors if the buffer's length is not `W*H`.
    pub fn apply_to_depth(&self, rig: &CameraRig, depth_m: &mut [f32], rng: &mut Pcg64Mcg) -> Result<()> {
        let l = rig.layout();
        let (w, h) = (l.width_px() as usize, l.height_px() as usize);
        if depth_m.len() != w * h {
            return Err(SimError::BufferSize {
                name: "depth_m",
                got: depth_m.len(),
                expected: w * h,
            });
        }
        if *self == DepthNoise::None {
            return Ok(());
        }
        for (i, cam) in rig.cameras().iter().enumerate() {
            let (x0, pw) = (l.panel_x_offset_px(i) as usize, l.panel_width_px(i) as usize);
            for row in depth_m.chunks_exact_mut(w) {
                self.apply(&mut row[x0..x0 + pw], cam.spec().fx_px, rng)?;
            }
        }
        Ok(())
    }
}

/// The D435 model with `fx·B` folded in; f64 inside so quantization is exact for realistic values.
#[derive(Clone, Copy, Debug)]
struct StereoParams {
    fxb: f64,
    sigma_px: f64,
    q_px: f64,
    min_m: f32,
    max_m: f32,
}

impl StereoParams {
    /// `Ẑ` before the output range check, or `None` for a non-positive quantized disparity.
    /// `eps_unit` is a standard-normal draw (scaled by `σd` here).
    fn reconstruct(&self, z_m: f32, eps_unit: f64) -> Option<f64> {
        let d = self.fxb / z_m as f64;
        let d_noisy = d + self.sigma_px * eps_unit;
        let d_hat = self.q_px * (d_noisy / self.q_px).round();
        (d_hat > 0.0).then(|| self.fxb / d_hat)
    }

    /// The measured depth of one pixel: `0.0` unless input and output are inside `(min, max)`.
    fn measure(&self, z_m: f32, eps_unit: f64) -> f32 {
        let inside = |z: f32| z.is_finite() && z > self.min_m && z < self.max_m;
        if !inside(z_m) {
            return 0.0;
        }
        match self.reconstruct(z_m, eps_unit) {
            // the f64 -> f32 rounding could land exactly on a limit; `inside` checks the f32 value
            Some(z_hat) if inside(z_hat as f32) => z_hat as f32,
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The groundingvln front camera: 320 px wide, HFOV 60 deg.
    fn fx() -> f32 {
        160.0 / 30f32.to_radians().tan()
    }

    fn params(fx_px: f32) -> StereoParams {
        StereoParams {
            fxb: fx_px as f64 * 0.05,
            sigma_px: 0.08,
            q_px: 1.0 / 32.0,
            min_m: 0.17,
            max_m: 5.0,
        }
    }

    fn std_dev(xs: &[f64]) -> f64 {
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        (xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)).sqrt()
    }

    #[test]
    fn paper_sigma_figures_are_the_first_order_formula() {
        // Independent arithmetic: σZ = Z² σd / (fx B) with fx = 160/tan(30°) ≈ 277.13 px.
        assert!((fx() - 277.128).abs() < 0.01);
        let first_order_cm = |z: f64| 100.0 * z * z * 0.08 / (fx() as f64 * 0.05);
        for (z, paper_cm) in [(1.0, 0.58), (3.0, 5.20), (5.0, 14.43)] {
            assert!(
                (first_order_cm(z) - paper_cm).abs() < 0.005,
                "{z}: {}",
                first_order_cm(z)
            );
        }
    }

    /// Sampled σZ reproduces the paper's 0.58 / 5.20 / 14.43 cm. Tolerance: with N = 2·10⁵ the
    /// sample standard deviation has relative s.e. 1/sqrt(2N) ≈ 0.16 %; quantization raises σ by
    /// sqrt(1 + q²/(12σd²)) - 1 ≈ 0.63 %; the second-order term of 1/(d + ε) adds ≈ 4(σd/d)², at most
    /// 0.34 % (Z = 5). We check the sample against the quantization-corrected first-order value to
    /// 1 % and against the paper's rounded figures to 1.5 %.
    #[test]
    fn d435_sigma_matches_the_paper() {
        let p = params(fx());
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let n = 200_000;
        let corrected = |z: f64| z * z * (0.08f64.powi(2) + (1.0f64 / 32.0).powi(2) / 12.0).sqrt() / p.fxb;
        // "near 5 m": the raw reconstruction at Z just below 5 (half the samples land above 5 m and
        // are zeroed by `measure`, which is checked separately).
        for (z, paper_cm) in [(1.0f32, 0.58), (3.0, 5.20), (4.999, 14.43)] {
            let xs: Vec<f64> = (0..n)
                .map(|_| p.reconstruct(z, rng.sample(StandardNormal)).unwrap())
                .collect();
            let s = std_dev(&xs);
            let want = corrected(z as f64);
            assert!((s / want - 1.0).abs() < 0.01, "Z={z}: sigma {s} vs corrected {want}");
            assert!(
                (100.0 * s / paper_cm - 1.0).abs() < 0.015,
                "Z={z}: sigma {s} m vs paper {paper_cm} cm"
            );
        }
        // Through the public API at 1 m and 3 m (no range losses there: 5 m is > 20 σ away).
        for (z, paper_cm) in [(1.0f32, 0.58), (3.0, 5.20)] {
            let mut d = vec![z; n];
            DepthNoise::d435().apply(&mut d, fx(), &mut rng).unwrap();
            assert!(d.iter().all(|&v| v > 0.0));
            let xs: Vec<f64> = d.iter().map(|&v| v as f64).collect();
            assert!((100.0 * std_dev(&xs) / paper_cm - 1.0).abs() < 0.015);
        }
    }

    #[test]
    fn outputs_are_quantized_disparities() {
        // Every output depth is fx·B / (k q) for an integer k.
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut d: Vec<f32> = (0..1000).map(|i| 0.2 + i as f32 * 0.0045).collect();
        DepthNoise::d435().apply(&mut d, fx(), &mut rng).unwrap();
        let fxb = fx() as f64 * 0.05;
        for &z in d.iter().filter(|&&z| z > 0.0) {
            let k = fxb / z as f64 * 32.0;
            assert!((k - k.round()).abs() < 1e-3 * k, "{z}: {k}");
        }
    }

    #[test]
    fn boundaries_and_invalid_inputs_become_zero() {
        let mut rng = Pcg64Mcg::seed_from_u64(11);
        let mut d = vec![
            0.17,
            5.0,
            0.0,
            f32::NAN,
            f32::INFINITY,
            -1.0,
            7.0,
            0.1,
            f32::NEG_INFINITY,
        ];
        DepthNoise::d435().apply(&mut d, fx(), &mut rng).unwrap();
        assert!(d.iter().all(|&v| v == 0.0), "{d:?}");
        // Z = 4.99: about half the samples land at or above 5 m; those must be 0, never >= 5.
        let mut d = vec![4.99f32; 20_000];
        DepthNoise::d435().apply(&mut d, fx(), &mut rng).unwrap();
        let zeros = d.iter().filter(|&&v| v == 0.0).count();
        assert!(d.iter().all(|&v| v == 0.0 || (v > 0.17 && v < 5.0)));
        assert!(zeros > 5_000 && zeros < 15_000, "{zeros}");
        // Just above the lower limit: samples below 0.17 m are zeroed too.
        let mut d = vec![0.1701f32; 20_000];
        DepthNoise::d435().apply(&mut d, fx(), &mut rng).unwrap();
        assert!(d.iter().all(|&v| v == 0.0 || v > 0.17));
        assert!(d.contains(&0.0) && d.iter().any(|&v| v > 0.0));
    }

    #[test]
    fn non_positive_disparity_is_zero() {
        // A huge σd makes d~ negative often; those must be 0, never negative or infinite depth.
        let p = StereoParams {
            sigma_px: 50.0,
            ..params(fx())
        };
        let mut rng = Pcg64Mcg::seed_from_u64(5);
        let mut n_zero = 0;
        for _ in 0..10_000 {
            let z = p.measure(2.0, rng.sample(StandardNormal));
            assert!(z == 0.0 || (z > 0.17 && z < 5.0));
            n_zero += (z == 0.0) as u32;
        }
        assert!(n_zero > 1000);
        assert_eq!(p.reconstruct(2.0, -1.0), None); // d = 6.93 px, d~ = -43 px
    }

    #[test]
    fn seeded_deterministic_and_none_is_identity() {
        let base: Vec<f32> = (0..500).map(|i| 0.1 + i as f32 * 0.012).collect();
        let run = |seed| {
            let mut d = base.clone();
            DepthNoise::d435()
                .apply(&mut d, fx(), &mut Pcg64Mcg::seed_from_u64(seed))
                .unwrap();
            d.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(run(1), run(1));
        assert_ne!(run(1), run(2));
        let mut d = base.clone();
        DepthNoise::None
            .apply(&mut d, fx(), &mut Pcg64Mcg::seed_from_u64(1))
            .unwrap();
        assert_eq!(d, base);
    }

    #[test]
    fn stitched_observation_uses_each_panels_fx() {
        use crate::render::CameraSpec;
        use crate::sensor::{CameraMount, MountedCamera};
        // Two panels with different fx (97 and 237 px): at Z = 2 m, σZ = Z²σd/(fx B) (7 and 3 cm,
        // far from the range limits) differs by the fx ratio.
        let mount = CameraMount {
            yaw_rad: 0.0,
            pitch_down_rad: 0.0,
            height_m: 1.0,
            forward_m: 0.0,
        };
        let wide = CameraSpec::from_hfov(200, 100, 1.6, 0.05, 10.0).unwrap();
        let narrow = CameraSpec::from_hfov(200, 100, 0.8, 0.05, 10.0).unwrap();
        let rig = CameraRig::new(vec![
            MountedCamera::new("a", mount, wide).unwrap(),
            MountedCamera::new("b", mount, narrow).unwrap(),
        ])
        .unwrap();
        let mut obs = Observation::for_rig(&rig);
        obs.depth_m.fill(2.0);
        DepthNoise::d435()
            .apply_to_observation(&rig, &mut obs, &mut Pcg64Mcg::seed_from_u64(2))
            .unwrap();
        let band = |x0: usize| -> Vec<f64> {
            obs.depth_m
                .chunks_exact(400)
                .flat_map(|r| r[x0..x0 + 200].iter().map(|&v| v as f64))
                .filter(|&v| v > 0.0)
                .collect()
        };
        let (sa, sb) = (std_dev(&band(0)), std_dev(&band(200)));
        let want = (narrow.fx_px / wide.fx_px) as f64;
        assert!((sa / sb / want - 1.0).abs() < 0.05, "{sa} {sb} {want}");
        let mut small = Observation::new(10, 10);
        assert!(DepthNoise::d435()
            .apply_to_observation(&rig, &mut small, &mut Pcg64Mcg::seed_from_u64(2))
            .is_err());
    }

    #[test]
    fn bare_depth_buffer_gets_the_observations_noise() {
        // The same draws in the same order as on an Observation, and a clear error on a buffer
        // of the wrong length (also for the no-noise preset, which must not hide a size bug).
        let rig = CameraRig::preset("groundingvln").unwrap();
        let mut obs = Observation::for_rig(&rig);
        for (i, z) in obs.depth_m.iter_mut().enumerate() {
            *z = 0.3 + (i % 97) as f32 * 0.05;
        }
        let mut bare = obs.depth_m.clone();
        DepthNoise::d435()
            .apply_to_observation(&rig, &mut obs, &mut Pcg64Mcg::seed_from_u64(9))
            .unwrap();
        DepthNoise::d435()
            .apply_to_depth(&rig, &mut bare, &mut Pcg64Mcg::seed_from_u64(9))
            .unwrap();
        assert!(bare.iter().zip(&obs.depth_m).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_ne!(bare, Observation::for_rig(&rig).depth_m);
        for noise in [DepthNoise::None, DepthNoise::d435()] {
            let e = noise
                .apply_to_depth(&rig, &mut bare[1..], &mut Pcg64Mcg::seed_from_u64(9))
                .unwrap_err()
                .to_string();
            assert!(e.contains("depth_m"), "{e}");
        }
    }

    #[test]
    fn presets_config_and_errors() {
        assert_eq!(DepthNoise::preset("none").unwrap(), DepthNoise::None);
        assert_eq!(DepthNoise::preset("d435").unwrap(), DepthNoise::d435());
        let e = DepthNoise::preset("kinect").unwrap_err().to_string();
        assert!(e.contains("kinect") && e.contains("none") && e.contains("d435"), "{e}");
        let json = serde_json::to_string(&DepthNoise::d435()).unwrap();
        assert!(json.contains("\"model\":\"d435\""), "{json}");
        assert_eq!(serde_json::from_str::<DepthNoise>(&json).unwrap(), DepthNoise::d435());
        assert_eq!(
            serde_json::from_str::<DepthNoise>(r#"{"model":"none"}"#).unwrap(),
            DepthNoise::None
        );
        let bad = DepthNoise::D435 {
            baseline_m: -0.05,
            sigma_disparity_px: 0.08,
            quantization_px: 1.0 / 32.0,
            min_depth_m: 0.17,
            max_depth_m: 5.0,
        };
        let mut d = vec![1.0f32; 4];
        let e = bad
            .apply(&mut d, fx(), &mut Pcg64Mcg::seed_from_u64(0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("baseline_m"), "{e}");
        let e = DepthNoise::d435()
            .apply(&mut d, f32::NAN, &mut Pcg64Mcg::seed_from_u64(0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("fx_px"), "{e}");
    }
}
