//! Polyline helpers for reference paths in the XY plane: length, uniform resampling, per-segment
//! subdivision, Douglas-Peucker simplification with forced keep-points, and signed heading changes.

/// Euclidean length of a polyline, metres.
pub fn length_m(path: &[[f32; 2]]) -> f32 {
    path.windows(2).map(|w| dist(w[0], w[1])).sum()
}

/// Distance between two points, metres.
pub fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Points along the polyline every `spacing_m` of arc length, starting at the first point and
/// always ending exactly at the last (the last gap may be shorter). A single-point path returns
/// itself. `spacing_m` must be > 0 (the caller's contract; non-positive values return the
/// endpoints only).
pub fn resample(path: &[[f32; 2]], spacing_m: f32) -> Vec<[f32; 2]> {
    if path.len() < 2 || spacing_m <= 0.0 || !spacing_m.is_finite() {
        return path
            .first()
            .into_iter()
            .chain(path.last().filter(|_| path.len() > 1))
            .copied()
            .collect();
    }
    let mut out = vec![path[0]];
    let mut next_s = spacing_m; // arc length of the next sample
    let mut s0 = 0.0f32; // arc length at the start of the current segment
    for w in path.windows(2) {
        let seg = dist(w[0], w[1]);
        while next_s <= s0 + seg + 1e-6 && seg > 0.0 {
            let t = ((next_s - s0) / seg).clamp(0.0, 1.0);
            out.push([w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])]);
            next_s += spacing_m;
        }
        s0 += seg;
    }
    let last = *path.last().expect("len >= 2");
    match out.last() {
        Some(p) if dist(*p, last) < 1e-4 => {
            *out.last_mut().expect("non-empty") = last;
        }
        _ => out.push(last),
    }
    out
}

/// Perpendicular distance from `p` to the segment `a`-`b`.
pub fn point_segment_dist(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    if l2 <= 0.0 {
        return dist(p, a);
    }
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0);
    dist(p, [a[0] + t * dx, a[1] + t * dy])
}

/// Douglas-Peucker simplification: indices of the points kept (always the first and last, and
/// every index in `keep`), such that no dropped point lies farther than `tolerance_m` from the
/// simplified polyline.
pub fn simplify_indices(path: &[[f32; 2]], tolerance_m: f32, keep: &[usize]) -> Vec<usize> {
    let n = path.len();
    if n <= 2 {
        return (0..n).collect();
    }
    let mut kept = vec![false; n];
    kept[0] = true;
    kept[n - 1] = true;
    for &k in keep {
        if k < n {
            kept[k] = true;
        }
    }
    // run DP between every pair of consecutive forced points
    let forced: Vec<usize> = (0..n).filter(|&i| kept[i]).collect();
    for w in forced.windows(2) {
        let mut stack = vec![(w[0], w[1])];
        while let Some((a, b)) = stack.pop() {
            if b <= a + 1 {
                continue;
            }
            let (mut worst, mut worst_d) = (a, -1.0f32);
            for i in a + 1..b {
                let d = point_segment_dist(path[i], path[a], path[b]);
                if d > worst_d {
                    worst_d = d;
                    worst = i;
                }
            }
            if worst_d > tolerance_m {
                kept[worst] = true;
                stack.push((a, worst));
                stack.push((worst, b));
            }
        }
    }
    (0..n).filter(|&i| kept[i]).collect()
}

/// Heading of the segment `a` -> `b`, radians counter-clockwise from +X.
pub fn heading(a: [f32; 2], b: [f32; 2]) -> f32 {
    (b[1] - a[1]).atan2(b[0] - a[0])
}

/// Signed heading change from heading `from` to heading `to`, wrapped to (-π, π].
pub fn heading_change(from_rad: f32, to_rad: f32) -> f32 {
    gvln_sim::frames::wrap_angle(to_rad - from_rad)
}

/// Where [`subdivide`] puts its points on `path`, as `(segment index, fraction along it)`: the
/// first vertex `(0, 0)`, then each segment cut into the fewest equal pieces no longer than
/// `spacing_m` horizontally (x, y; at least one), ending on its far vertex at fraction 1. Unlike
/// [`resample`] every vertex is kept.
pub fn subdivision<const N: usize>(path: &[[f32; N]], spacing_m: f32) -> Vec<(usize, f32)> {
    let mut at = vec![(0, 0.0)];
    for (k, s) in path.windows(2).enumerate() {
        let n = ((s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]) / spacing_m)
            .ceil()
            .max(1.0) as usize;
        at.extend((1..=n).map(|i| (k, i as f32 / n as f32)));
    }
    at
}

/// The point at `(segment k, fraction t)` of `path` (as from [`subdivision`]), every coordinate
/// interpolated linearly along the segment.
pub fn point_at<const N: usize>(path: &[[f32; N]], (k, t): (usize, f32)) -> [f32; N] {
    match path.get(k + 1) {
        Some(b) if t > 0.0 => std::array::from_fn(|i| path[k][i] + t * (b[i] - path[k][i])),
        _ => path[k],
    }
}

/// The points of [`subdivision`] ([`point_at`] each).
pub fn subdivide<const N: usize>(path: &[[f32; N]], spacing_m: f32) -> Vec<[f32; N]> {
    subdivision(path, spacing_m)
        .into_iter()
        .map(|at| point_at(path, at))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subdivide_keeps_vertices_and_cuts_segments_evenly() {
        // 1 m then 0.3 m (horizontal), z climbing 0.6 m on the second segment
        let path = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.3, 0.6]];
        let at = subdivision(&path, 0.25);
        assert_eq!(
            at,
            vec![(0, 0.0), (0, 0.25), (0, 0.5), (0, 0.75), (0, 1.0), (1, 0.5), (1, 1.0)]
        );
        let pts = subdivide(&path, 0.25);
        assert_eq!(pts.len(), 7);
        assert_eq!(pts[0], path[0]);
        assert!(
            (pts[4][0] - 1.0).abs() < 1e-6 && pts[4][1].abs() < 1e-6,
            "the corner is kept"
        );
        assert!(
            (pts[5][1] - 0.15).abs() < 1e-6 && (pts[5][2] - 0.3).abs() < 1e-6,
            "z interpolated"
        );
        assert!((pts[6][1] - 0.3).abs() < 1e-6 && (pts[6][2] - 0.6).abs() < 1e-6);
        assert_eq!(subdivide(&[[2.0f32, 3.0]], 0.25), vec![[2.0, 3.0]], "a single point");
    }

    #[test]
    fn resample_straight_line_is_uniform_and_keeps_endpoints() {
        let p = resample(&[[0.0, 0.0], [1.0, 0.0]], 0.25);
        assert_eq!(p.len(), 5);
        for (i, q) in p.iter().enumerate() {
            assert!((q[0] - 0.25 * i as f32).abs() < 1e-5 && q[1] == 0.0);
        }
        let p = resample(&[[0.0, 0.0], [1.1, 0.0]], 0.25);
        assert_eq!(p.len(), 6);
        assert_eq!(*p.last().unwrap(), [1.1, 0.0]);
    }

    #[test]
    fn resample_around_a_corner_keeps_arc_spacing() {
        let path = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        let p = resample(&path, 0.3);
        // consecutive samples are 0.3 m apart along the path: check cumulative arc length
        let s_of = |q: [f32; 2]| if q[1] == 0.0 { q[0] } else { 1.0 + q[1] };
        for (i, q) in p.iter().enumerate().take(p.len() - 1) {
            assert!((s_of(*q) - 0.3 * i as f32).abs() < 1e-4, "{i} {q:?}");
        }
        assert_eq!(*p.last().unwrap(), [1.0, 1.0]);
    }

    #[test]
    fn simplify_drops_collinear_points_and_keeps_corners_and_forced() {
        let mut path = Vec::new();
        for i in 0..=10 {
            path.push([i as f32, 0.0]);
        }
        for j in 1..=10 {
            path.push([10.0, j as f32]);
        }
        let idx = simplify_indices(&path, 0.05, &[]);
        assert_eq!(idx, vec![0, 10, 20]);
        let idx = simplify_indices(&path, 0.05, &[4]);
        assert_eq!(idx, vec![0, 4, 10, 20]);
        // a bumpy line: every dropped point lies within tolerance of the simplified polyline
        let bumpy: Vec<[f32; 2]> = (0..50)
            .map(|i| [i as f32 * 0.2, 0.3 * (i as f32 * 0.7).sin()])
            .collect();
        for tol in [0.05f32, 0.2, 0.5] {
            let idx = simplify_indices(&bumpy, tol, &[]);
            for w in idx.windows(2) {
                for i in w[0]..=w[1] {
                    let d = point_segment_dist(bumpy[i], bumpy[w[0]], bumpy[w[1]]);
                    assert!(d <= tol + 1e-5, "tol {tol}: point {i} is {d} off");
                }
            }
        }
    }

    #[test]
    fn heading_change_is_signed_and_wrapped() {
        let e = heading([0.0, 0.0], [1.0, 0.0]);
        let n = heading([0.0, 0.0], [0.0, 1.0]);
        assert!((heading_change(e, n) - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!((heading_change(n, e) + std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        let w = heading([0.0, 0.0], [-1.0, -0.001]);
        assert!(heading_change(e, w).abs() > 3.1);
    }
}
