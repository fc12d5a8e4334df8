//! [`RouteResampler`]: the reference route made replayable (paper appendix "Replay and anchor
//! construction"): a dense route (more than `route_budget_points` points, or an adjacent pair closer
//! than `route_min_spacing_m`) is resampled at approximately uniform arc length, keeping the endpoints
//! and the strongest turns above `turn_preservation_rad`; otherwise only segments longer than
//! `interpolate_segment_m` are interpolated, at most `interpolate_spacing_m` apart.
//!
//! Resampling details (ours, where the paper says "approximately"): the spacing is
//! `s = max(L / (budget - 1), min_spacing)` for route length `L`; kept points are the endpoints plus
//! turns taken strongest first while they stay at least `min_spacing` (arc length) from every kept
//! point and the budget allows; each span of length `l` between kept points is split into
//! `max(1, floor(l / s))` equal arc-length parts along the original polyline. Flooring keeps every
//! spacing `>= s >= min_spacing` and the count `<= budget`.

use crate::error::{EnvError, Result};

/// The resampled route.
#[derive(Clone, Debug, PartialEq)]
pub struct ResampledRoute {
    /// The route points, world frame, metres (all on the original polyline).
    pub points: Vec<[f32; 3]>,
    /// Arc length of every point along the ORIGINAL route, metres (so subtask boundaries given as
    /// original waypoint indices map onto it).
    pub arc_m: Vec<f32>,
    /// Arc length of every original waypoint along the original route, metres.
    pub original_arc_m: Vec<f32>,
    /// For every point, the original waypoint it is, if it is one.
    pub source_index: Vec<Option<usize>>,
    /// Whether the dense-route rule (uniform arc length) applied, rather than interpolation.
    pub resampled: bool,
}

/// Route resampling with the paper's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RouteResampler {
    /// Most points of a route left as it is (10).
    pub budget_points: usize,
    /// Minimum adjacent spacing, metres (1.0).
    pub min_spacing_m: f32,
    /// Turns sharper than this are kept, radians (45°).
    pub turn_keep_rad: f32,
    /// Segments longer than this are interpolated, metres (4.0).
    pub interpolate_segment_m: f32,
    /// ... at at most this spacing, metres (3.0).
    pub interpolate_spacing_m: f32,
}

fn d2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// The signed planar turn at `b` between `a -> b` and `b -> c`, radians in (-π, π].
pub(crate) fn turn_at(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> f32 {
    let h1 = (b[1] - a[1]).atan2(b[0] - a[0]);
    let h2 = (c[1] - b[1]).atan2(c[0] - b[0]);
    gvln_sim::frames::wrap_angle(h2 - h1)
}

impl RouteResampler {
    /// The resampler of `cfg`.
    pub fn from_config(cfg: &super::DataEngineConfig) -> Self {
        RouteResampler {
            budget_points: cfg.route_budget_points,
            min_spacing_m: cfg.route_min_spacing_m,
            turn_keep_rad: cfg.turn_preservation_rad,
            interpolate_segment_m: cfg.interpolate_segment_m,
            interpolate_spacing_m: cfg.interpolate_spacing_m,
        }
    }

    /// Resample `route` (world, metres; planar distances, z interpolated). Errors on an empty route
    /// or a non-finite coordinate.
    pub fn resample(&self, route: &[[f32; 3]]) -> Result<ResampledRoute> {
        if route.is_empty() {
            return Err(EnvError::Invalid("route resampling: empty route".into()));
        }
        if let Some(i) = route.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(EnvError::Invalid(format!(
                "route resampling: point {i} = {:?} is not finite",
                route[i]
            )));
        }
        let mut arc = vec![0.0f32];
        for w in route.windows(2) {
            arc.push(arc.last().expect("non-empty") + d2(w[0], w[1]));
        }
        let dense = route.len() > self.budget_points || route.windows(2).any(|w| d2(w[0], w[1]) < self.min_spacing_m);
        let (points, arc_m, source_index) = if dense {
            self.uniform(route, &arc)
        } else {
            self.interpolate(route, &arc)
        };
        Ok(ResampledRoute {
            points,
            arc_m,
            original_arc_m: arc,
            source_index,
            resampled: dense,
        })
    }

    /// The point at arc length `s` along `route`, and the original index if it is a vertex.
    fn at(route: &[[f32; 3]], arc: &[f32], s: f32) -> ([f32; 3], Option<usize>) {
        if let Some(i) = arc.iter().position(|&a| (a - s).abs() <= 1e-5) {
            return (route[i], Some(i));
        }
        let i = arc.partition_point(|&a| a <= s).clamp(1, route.len() - 1);
        let (a, b) = (route[i - 1], route[i]);
        let len = arc[i] - arc[i - 1];
        let t = if len > 0.0 {
            ((s - arc[i - 1]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let p = [
            a[0] + t * (b[0] - a[0]),
            a[1] + t * (b[1] - a[1]),
            a[2] + t * (b[2] - a[2]),
        ];
        (p, None)
    }

    #[allow(clippy::type_complexity)]
    fn uniform(&self, route: &[[f32; 3]], arc: &[f32]) -> (Vec<[f32; 3]>, Vec<f32>, Vec<Option<usize>>) {
        let n = route.len();
        let total = *arc.last().expect("non-empty");
        if n == 1 || total < self.min_spacing_m {
            // Nothing to space out: the endpoints only (one point when they coincide).
            let mut idx = vec![0];
            if n > 1 && total > 0.0 {
                idx.push(n - 1);
            }
            return (
                idx.iter().map(|&i| route[i]).collect(),
                idx.iter().map(|&i| arc[i]).collect(),
                idx.iter().map(|&i| Some(i)).collect(),
            );
        }
        let budget = self.budget_points.max(2);
        let spacing = (total / (budget - 1) as f32).max(self.min_spacing_m);
        // Turns, strongest first.
        let mut turns: Vec<(f32, usize)> = (1..n - 1)
            .map(|i| (turn_at(route[i - 1], route[i], route[i + 1]).abs(), i))
            .filter(|&(t, _)| t > self.turn_keep_rad)
            .collect();
        turns.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut kept: Vec<f32> = vec![0.0, total];
        for (_, i) in turns {
            if kept.len() >= budget {
                break;
            }
            // The whole budget must still fit: each kept span holds at least one segment of >= spacing.
            let s = arc[i];
            if kept.iter().all(|&k| (k - s).abs() >= self.min_spacing_m) {
                kept.push(s);
                kept.sort_by(f32::total_cmp);
            }
        }
        let mut out_s: Vec<f32> = vec![0.0];
        for w in kept.windows(2) {
            let l = w[1] - w[0];
            let m = ((l / spacing).floor() as usize).max(1);
            for k in 1..=m {
                out_s.push(if k == m { w[1] } else { w[0] + l * k as f32 / m as f32 });
            }
        }
        // Flooring per span bounds the count by the kept points plus L / s; turns can still push it over
        // the budget, in which case the sub-span points (never kept ones) of the longest spans go first.
        while out_s.len() > budget {
            let removable: Vec<usize> = (1..out_s.len() - 1)
                .filter(|&j| !kept.iter().any(|&k| (k - out_s[j]).abs() <= 1e-6))
                .collect();
            let Some(&j) = removable.first() else { break };
            out_s.remove(j);
        }
        let mut pts = Vec::with_capacity(out_s.len());
        let mut src = Vec::with_capacity(out_s.len());
        for &s in &out_s {
            let (p, i) = Self::at(route, arc, s);
            pts.push(p);
            src.push(i);
        }
        (pts, out_s, src)
    }

    #[allow(clippy::type_complexity)]
    fn interpolate(&self, route: &[[f32; 3]], arc: &[f32]) -> (Vec<[f32; 3]>, Vec<f32>, Vec<Option<usize>>) {
        let mut pts = vec![route[0]];
        let mut out_s = vec![0.0];
        let mut src = vec![Some(0)];
        for i in 1..route.len() {
            let (a, b) = (route[i - 1], route[i]);
            let len = d2(a, b);
            if len > self.interpolate_segment_m {
                let m = (len / self.interpolate_spacing_m).ceil() as usize;
                for k in 1..m {
                    let t = k as f32 / m as f32;
                    pts.push([
                        a[0] + t * (b[0] - a[0]),
                        a[1] + t * (b[1] - a[1]),
                        a[2] + t * (b[2] - a[2]),
                    ]);
                    out_s.push(arc[i - 1] + t * len);
                    src.push(None);
                }
            }
            pts.push(b);
            out_s.push(arc[i]);
            src.push(Some(i));
        }
        (pts, out_s, src)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::DataEngineConfig;

    fn rs() -> RouteResampler {
        RouteResampler::from_config(&DataEngineConfig::default())
    }

    fn planar(p: &[[f32; 2]]) -> Vec<[f32; 3]> {
        p.iter().map(|q| [q[0], q[1], 0.0]).collect()
    }

    /// Distance from `p` to the polyline `route` (planar).
    fn off_route(route: &[[f32; 3]], p: [f32; 3]) -> f32 {
        route
            .windows(2)
            .map(|w| crate::route::polyline::point_segment_dist([p[0], p[1]], [w[0][0], w[0][1]], [w[1][0], w[1][1]]))
            .fold(f32::INFINITY, f32::min)
    }

    /// A sparse route (4 points, all pairs >= 1 m) is only interpolated: every original point stays,
    /// the 10 m segment gets ceil(10 / 3) = 4 equal parts of 2.5 m, the 3.5 m one (< 4 m) none.
    #[test]
    fn sparse_route_interpolates_long_segments_only() {
        let route = planar(&[[0.0, 0.0], [10.0, 0.0], [10.0, 3.5], [12.0, 3.5]]);
        let r = rs().resample(&route).unwrap();
        assert!(!r.resampled);
        let expect = planar(&[
            [0.0, 0.0],
            [2.5, 0.0],
            [5.0, 0.0],
            [7.5, 0.0],
            [10.0, 0.0],
            [10.0, 3.5],
            [12.0, 3.5],
        ]);
        assert_eq!(r.points.len(), expect.len());
        for (p, e) in r.points.iter().zip(&expect) {
            assert!(d2(*p, *e) < 1e-5, "{p:?} vs {e:?}");
        }
        assert_eq!(
            r.source_index,
            vec![Some(0), None, None, None, Some(1), Some(2), Some(3)]
        );
        // Arc lengths along the original route.
        assert!((r.arc_m[4] - 10.0).abs() < 1e-5 && (r.arc_m[6] - 15.5).abs() < 1e-5);
    }

    /// An L-shaped dense route (0.25 m samples, 8 m east then 6 m north) is resampled: at most 10 points,
    /// both endpoints exactly, the 90° corner kept, every spacing >= 1 m, every point on the original
    /// polyline, and the spacing within each span uniform.
    #[test]
    fn dense_route_is_resampled_keeping_endpoints_and_turn() {
        let mut pts = Vec::new();
        for k in 0..=32 {
            pts.push([k as f32 * 0.25, 0.0]);
        }
        for k in 1..=24 {
            pts.push([8.0, k as f32 * 0.25]);
        }
        let route = planar(&pts);
        let r = rs().resample(&route).unwrap();
        assert!(r.resampled);
        assert!(r.points.len() <= 10, "{} points", r.points.len());
        assert_eq!(r.points[0], route[0]);
        assert_eq!(*r.points.last().unwrap(), *route.last().unwrap());
        assert!(
            r.points.iter().any(|p| d2(*p, [8.0, 0.0, 0.0]) < 1e-5),
            "corner lost: {:?}",
            r.points
        );
        for w in r.points.windows(2) {
            assert!(d2(w[0], w[1]) >= 1.0 - 1e-4, "spacing {}", d2(w[0], w[1]));
        }
        for p in &r.points {
            assert!(off_route(&route, *p) < 1e-4);
        }
        // Each leg is split evenly: the east leg (8 m) and north leg (6 m) at spacing >= 14/9 m.
        let corner = r.points.iter().position(|p| d2(*p, [8.0, 0.0, 0.0]) < 1e-5).unwrap();
        let east: Vec<f32> = r.points[..=corner].windows(2).map(|w| d2(w[0], w[1])).collect();
        let north: Vec<f32> = r.points[corner..].windows(2).map(|w| d2(w[0], w[1])).collect();
        for leg in [east, north] {
            let (lo, hi) = leg.iter().fold((f32::MAX, 0f32), |(a, b), &x| (a.min(x), b.max(x)));
            assert!(hi - lo < 1e-3, "uneven spacing {leg:?}");
            assert!(lo >= 14.0 / 9.0 - 1e-3);
        }
    }

    /// Eleven points 2 m apart (over the budget, no close pair): resampled to <= 10 points; the one
    /// 30° bend is not kept (not above 45°), the 120° one is.
    #[test]
    fn over_budget_route_keeps_only_strong_turns() {
        let mut pts = vec![[0.0f32, 0.0]];
        let mut h = 0.0f32;
        for k in 1..=10 {
            if k == 4 {
                h += 30f32.to_radians();
            }
            if k == 7 {
                h += 120f32.to_radians();
            }
            let last = *pts.last().unwrap();
            pts.push([last[0] + 2.0 * h.cos(), last[1] + 2.0 * h.sin()]);
        }
        let route = planar(&pts);
        let r = rs().resample(&route).unwrap();
        assert!(r.resampled && r.points.len() <= 10);
        // The 120° vertex is route[6] (the heading changes before the 7th segment).
        assert!(r.source_index.contains(&Some(6)), "{:?}", r.source_index);
        assert!(
            !r.source_index.contains(&Some(3)),
            "the 30° bend was kept: {:?}",
            r.source_index
        );
        assert_eq!(r.source_index[0], Some(0));
        assert_eq!(*r.source_index.last().unwrap(), Some(10));
    }

    /// Bad input is an error naming the problem, never a panic.
    #[test]
    fn bad_routes_are_errors() {
        assert!(rs().resample(&[]).is_err());
        let e = rs().resample(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0]]).unwrap_err();
        assert!(e.to_string().contains("point 1"), "{e}");
        // A single point or a route shorter than the spacing survives with its endpoints.
        assert_eq!(rs().resample(&[[1.0, 2.0, 0.0]]).unwrap().points.len(), 1);
        assert_eq!(
            rs().resample(&[[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]).unwrap().points.len(),
            2
        );
    }
}
