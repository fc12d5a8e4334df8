//! [`RouteProjector`]: s(p) and d⊥(p) of many points against one reference route.

/// The route's segments with their lengths and start arc lengths computed once, so projecting a point costs
/// one square root per segment that could be the nearest (the closest-so-far test runs on squared
/// distances) instead of two per segment. Results are bit-identical to [`super::project_on_route`]'s
/// definition: the same arithmetic in the same order, and a segment is skipped only when its squared
/// distance exceeds the best one's, where the square root could not be strictly smaller either.
#[derive(Debug, Clone)]
pub struct RouteProjector {
    /// Per segment: start point a, direction b − a, |b − a|², |b − a|, and s at a.
    segments: Vec<Segment>,
}

#[derive(Debug, Clone, Copy)]
struct Segment {
    a: [f64; 2],
    d: [f64; 2],
    len2: f64,
    len: f64,
    s0: f64,
}

impl RouteProjector {
    /// The projector of `route_xy_m` (world XY, m); `None` for fewer than two points.
    pub fn new(route_xy_m: &[[f64; 2]]) -> Option<RouteProjector> {
        if route_xy_m.len() < 2 {
            return None;
        }
        let mut s0 = 0.0;
        let segments = route_xy_m
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let d = [b[0] - a[0], b[1] - a[1]];
                let len2 = d[0] * d[0] + d[1] * d[1];
                let len = len2.sqrt();
                let seg = Segment { a, d, len2, len, s0 };
                s0 += len;
                seg
            })
            .collect();
        Some(RouteProjector { segments })
    }

    /// (s(p), d⊥(p)): the arc length along the route of the nearest route point to `p_xy_m` and the
    /// distance to it (the earliest of equally near points).
    pub fn project(&self, p_xy_m: [f64; 2]) -> (f64, f64) {
        let mut best: Option<(f64, f64)> = None;
        let mut best_d2 = f64::INFINITY;
        for g in &self.segments {
            let t = if g.len2 > 0.0 {
                (((p_xy_m[0] - g.a[0]) * g.d[0] + (p_xy_m[1] - g.a[1]) * g.d[1]) / g.len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (qx, qy) = (g.a[0] + t * g.d[0], g.a[1] + t * g.d[1]);
            let d2 = (p_xy_m[0] - qx).powi(2) + (p_xy_m[1] - qy).powi(2);
            if d2 > best_d2 {
                continue;
            }
            let d = d2.sqrt();
            // Strictly closer wins, so the earliest of equally near points is kept.
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((g.s0 + t * g.len, d));
                best_d2 = d2;
            }
        }
        best.expect("a projector has at least one segment")
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};

    use super::RouteProjector;

    /// The definition written out directly (two square roots per segment, running s).
    fn reference(route: &[[f64; 2]], p: [f64; 2]) -> (f64, f64) {
        let mut best: Option<(f64, f64)> = None;
        let mut s0 = 0.0;
        for w in route.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let len = len2.sqrt();
            let t = if len2 > 0.0 {
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (qx, qy) = (a[0] + t * dx, a[1] + t * dy);
            let d = ((p[0] - qx).powi(2) + (p[1] - qy).powi(2)).sqrt();
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((s0 + t * len, d));
            }
            s0 += len;
        }
        best.unwrap()
    }

    /// Same bits as the definition on random routes (with repeated points and exact ties: points on a grid
    /// equidistant from two segments) and random points.
    #[test]
    fn projector_matches_the_definition_bit_for_bit() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
        for case in 0..300 {
            let n = rng.random_range(2..40);
            let mut route: Vec<[f64; 2]> = (0..n)
                .map(|_| {
                    [
                        f64::from(rng.random_range(-20..20)) * 0.25,
                        f64::from(rng.random_range(-20..20)) * 0.25,
                    ]
                })
                .collect();
            if case % 5 == 0 {
                let r = route[0];
                route.insert(1, r); // a zero-length segment
            }
            let proj = RouteProjector::new(&route).unwrap();
            for k in 0..200 {
                let p = if k % 2 == 0 {
                    [rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0)]
                } else {
                    [
                        f64::from(rng.random_range(-24..24)) * 0.125,
                        f64::from(rng.random_range(-24..24)) * 0.125,
                    ]
                };
                let (s, d) = proj.project(p);
                let (rs, rd) = reference(&route, p);
                assert_eq!(
                    (s.to_bits(), d.to_bits()),
                    (rs.to_bits(), rd.to_bits()),
                    "route {route:?} p {p:?}"
                );
            }
        }
        assert!(RouteProjector::new(&[[0.0, 0.0]]).is_none());
    }
}
