//! [`OdometryNoise`]: a small, seeded model of the pose estimate an executor would get from
//! wheel/visual odometry (DESIGN §3 `noisy_odometry`, standing in for RTAB-Map).
//!
//! Drift in real odometry is dominated by systematic errors (wheel-radius and wheel-base
//! calibration), not by white noise per step, which is why it is quoted as "≈1 % of distance".
//! So the model draws, once per episode ([`OdometryNoise::start`]), three biases
//!
//! * a distance scale error `s ~ N(0, drift_fraction²)`,
//! * a heading drift rate `b ~ N(0, heading_noise_rad_per_m²)` (rad per metre travelled; unequal
//!   wheel radii turn a straight drive into an arc),
//! * a turn scale error `r ~ N(0, turn_noise_fraction²)`,
//!
//! and then maps every true planar motion `(forward, left, yaw)` to the estimate
//! `((1+s)·forward, (1+s)·left, (1+r)·yaw + b·dist)` with `dist = |(forward, left)|`.
//! Consequences (tested): after a straight drive of `L` metres the along-track error has standard
//! deviation `drift_fraction·L`, the heading error `heading_noise_rad_per_m·L`, and the lateral error
//! `≈ heading_noise_rad_per_m·L²/2`, independent of how the drive is cut into steps; an in-place
//! turn of `θ` is misestimated by `turn_noise_fraction·|θ|`.

use rand::Rng;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// A rigid planar motion expressed in the agent base frame at its start (x forward, y left),
/// metres and radians (counter-clockwise about +Z).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanarDelta {
    /// Translation along the base's forward axis, metres.
    pub forward_m: f32,
    /// Translation along the base's left axis, metres.
    pub left_m: f32,
    /// Change of heading, radians (counter-clockwise positive).
    pub yaw_rad: f32,
}

/// Odometry noise configuration: standard deviations of per-episode biases (see module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OdometryNoise {
    /// Std of the distance scale error, as a fraction of distance travelled (default 0.01).
    pub drift_fraction: f32,
    /// Std of the heading drift rate, radians per metre travelled (default 0.002).
    pub heading_noise_rad_per_m: f32,
    /// Std of the turn scale error, as a fraction of the turn angle (default 0.01).
    pub turn_noise_fraction: f32,
}

impl Default for OdometryNoise {
    fn default() -> Self {
        OdometryNoise {
            drift_fraction: 0.01,
            heading_noise_rad_per_m: 0.002,
            turn_noise_fraction: 0.01,
        }
    }
}

impl OdometryNoise {
    /// No noise: the estimate equals the truth.
    pub const NONE: OdometryNoise = OdometryNoise {
        drift_fraction: 0.0,
        heading_noise_rad_per_m: 0.0,
        turn_noise_fraction: 0.0,
    };

    /// Check the parameters (finite and `>= 0`); the error names the offending field.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("drift_fraction", self.drift_fraction),
            ("heading_noise_rad_per_m", self.heading_noise_rad_per_m),
            ("turn_noise_fraction", self.turn_noise_fraction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SimError::config(
                    format!("odometry_noise.{name}"),
                    format!("must be finite and >= 0, found {v}"),
                ));
            }
        }
        Ok(())
    }

    /// Begin an episode: draw its biases from `rng` (exactly three standard normals).
    pub fn start(&self, rng: &mut Pcg64Mcg) -> Result<NoisyOdometry> {
        self.validate()?;
        let mut draw = |sigma: f32| sigma * rng.sample::<f32, _>(StandardNormal);
        Ok(NoisyOdometry {
            scale_error: draw(self.drift_fraction),
            heading_drift_rad_per_m: draw(self.heading_noise_rad_per_m),
            turn_scale_error: draw(self.turn_noise_fraction),
        })
    }
}

/// One episode's odometry error: the biases drawn by [`OdometryNoise::start`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoisyOdometry {
    /// Distance scale error `s` (estimate = `(1+s)` × true translation).
    pub scale_error: f32,
    /// Heading drift `b`, radians added per metre travelled.
    pub heading_drift_rad_per_m: f32,
    /// Turn scale error `r` (estimated yaw = `(1+r)` × true yaw + drift).
    pub turn_scale_error: f32,
}

impl NoisyOdometry {
    /// The estimated motion for a true motion `true_delta` (base frame at the step start).
    /// Deterministic given the episode's biases. Errors on a non-finite input.
    pub fn step(&self, true_delta: PlanarDelta) -> Result<PlanarDelta> {
        let PlanarDelta {
            forward_m,
            left_m,
            yaw_rad,
        } = true_delta;
        if !(forward_m.is_finite() && left_m.is_finite() && yaw_rad.is_finite()) {
            return Err(SimError::OutOfRange(format!(
                "odometry step {true_delta:?} is not finite"
            )));
        }
        let dist_m = forward_m.hypot(left_m);
        let k = 1.0 + self.scale_error;
        Ok(PlanarDelta {
            forward_m: k * forward_m,
            left_m: k * left_m,
            yaw_rad: (1.0 + self.turn_scale_error) * yaw_rad + self.heading_drift_rad_per_m * dist_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Compose a planar pose (x, y, heading) with a base-frame delta (f64 to keep the test exact).
    fn compose(p: [f64; 3], d: PlanarDelta) -> [f64; 3] {
        let (s, c) = p[2].sin_cos();
        let (f, l) = (d.forward_m as f64, d.left_m as f64);
        [p[0] + c * f - s * l, p[1] + s * f + c * l, p[2] + d.yaw_rad as f64]
    }

    fn std_dev(xs: &[f64]) -> f64 {
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        (xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)).sqrt()
    }

    /// Over 4000 episodes of a 10 m straight drive in 0.25 m steps, the endpoint errors have the
    /// analytic standard deviations of the module docs: along = 0.01·10 = 0.1 m, heading =
    /// 0.002·10 = 0.02 rad, lateral ≈ 0.002·100/2 = 0.1 m (the exact lateral mean over 40 steps of
    /// the drifting heading is b·Σ(k·0.25)·0.25 = b·48.75 for k = 0..39). Relative s.e. of a sample std
    /// with N = 4000 is 1/sqrt(2N) ≈ 1.1 %; tolerance 5 %.
    #[test]
    fn straight_drive_drift_statistics() {
        let noise = OdometryNoise::default();
        let mut rng = Pcg64Mcg::seed_from_u64(42);
        let (mut along, mut lateral, mut heading) = (vec![], vec![], vec![]);
        for _ in 0..4000 {
            let odo = noise.start(&mut rng).unwrap();
            let mut est = [0.0f64; 3];
            let step = PlanarDelta {
                forward_m: 0.25,
                left_m: 0.0,
                yaw_rad: 0.0,
            };
            for _ in 0..40 {
                est = compose(est, odo.step(step).unwrap());
            }
            along.push(est[0] - 10.0);
            lateral.push(est[1]);
            heading.push(est[2]);
        }
        let check = |name: &str, xs: &[f64], want: f64| {
            let s = std_dev(xs);
            assert!((s / want - 1.0).abs() < 0.05, "{name}: {s} vs {want}");
        };
        check("along", &along, 0.1);
        check("heading", &heading, 0.02);
        // lateral: heading before step k is b·0.25·k, so y = Σ 0.25·sin(b·0.25·k)·(1+s) ≈ b·48.75
        check("lateral", &lateral, 0.002 * 48.75);
    }

    #[test]
    fn step_size_does_not_change_drift() {
        // Same episode biases, 10 m in 40 steps or in 1000 steps: same along-track estimate.
        let odo = OdometryNoise::default().start(&mut Pcg64Mcg::seed_from_u64(9)).unwrap();
        let total = |n: usize| {
            let d = PlanarDelta {
                forward_m: 10.0 / n as f32,
                ..Default::default()
            };
            (0..n)
                .map(|_| odo.step(d).unwrap())
                .fold((0.0f64, 0.0f64), |(f, y), e| {
                    (f + e.forward_m as f64, y + e.yaw_rad as f64)
                })
        };
        let (a, b) = (total(40), total(1000));
        assert!((a.0 - b.0).abs() < 1e-4 && (a.1 - b.1).abs() < 1e-5, "{a:?} {b:?}");
    }

    #[test]
    fn turns_and_none_and_errors() {
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        let turn = PlanarDelta {
            yaw_rad: std::f32::consts::FRAC_PI_2,
            ..Default::default()
        };
        let errs: Vec<f64> = (0..4000)
            .map(|_| {
                let odo = OdometryNoise::default().start(&mut rng).unwrap();
                (odo.step(turn).unwrap().yaw_rad - turn.yaw_rad) as f64
            })
            .collect();
        let want = 0.01 * std::f64::consts::FRAC_PI_2;
        assert!((std_dev(&errs) / want - 1.0).abs() < 0.05);
        let exact = OdometryNoise::NONE.start(&mut rng).unwrap();
        let d = PlanarDelta {
            forward_m: 0.3,
            left_m: -0.1,
            yaw_rad: 0.2,
        };
        assert_eq!(exact.step(d).unwrap(), d);
        assert!(exact
            .step(PlanarDelta {
                forward_m: f32::NAN,
                ..d
            })
            .is_err());
        let bad = OdometryNoise {
            heading_noise_rad_per_m: -1.0,
            ..Default::default()
        };
        assert!(bad
            .start(&mut rng)
            .unwrap_err()
            .to_string()
            .contains("heading_noise_rad_per_m"));
        // seeded: same seed, same biases
        let a = OdometryNoise::default().start(&mut Pcg64Mcg::seed_from_u64(5)).unwrap();
        let b = OdometryNoise::default().start(&mut Pcg64Mcg::seed_from_u64(5)).unwrap();
        assert_eq!(a, b);
    }
}
