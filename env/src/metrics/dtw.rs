//! Dynamic time warping: the exact dynamic program and a port of FastDTW, plus [`NdtwMode`].
//!
//! Both follow the r4r / VLN-CE recurrence `D[i][j] = d(a_i, b_j) + min(D[i-1][j], D[i][j-1],
//! D[i-1][j-1])` with `D[0][0] = 0` (1-based), and return `D[|a|][|b|]`.

use std::collections::{HashMap, HashSet};

use serde::{Deserialize, Serialize};

/// Which DTW nDTW uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NdtwMode {
    /// The exact O(|a|·|b|) dynamic program (Ilharco et al. 2019; r4r `dtw.py`; InternNav).
    #[default]
    Exact,
    /// FastDTW with radius 1 as VLN-CE computes it (`TASK.NDTW.FDTW = True`, slaypni/fastdtw). It
    /// only ever overestimates DTW, so its nDTW is at most the exact one; equal on short paths.
    #[serde(alias = "vlnce_fastdtw")]
    FastDtw,
}

/// Euclidean distance between two 3-D points (metres).
pub fn euclidean(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Exact DTW distance between `a` and `b` under `dist`; `f64::INFINITY` if either is empty.
/// O(|a|·|b|) time, O(|b|) memory.
pub fn dtw<P>(a: &[P], b: &[P], dist: impl Fn(&P, &P) -> f64) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    let m = b.len();
    let mut prev = vec![f64::INFINITY; m + 1];
    let mut cur = vec![f64::INFINITY; m + 1];
    prev[0] = 0.0;
    for ai in a {
        cur[0] = f64::INFINITY;
        for j in 1..=m {
            let best = prev[j].min(cur[j - 1]).min(prev[j - 1]);
            cur[j] = dist(ai, &b[j - 1]) + best;
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[m]
}

/// FastDTW (Salvador & Chan 2007) as implemented by slaypni/fastdtw's pure-Python `fastdtw`, the
/// version VLN-CE calls: below `radius + 2` points fall back to full DTW; otherwise halve both
/// series by averaging pairs (an odd last point is dropped), recurse, project the coarse path to
/// the finer grid expanded by `radius`, and run DTW inside that window. Ties break as Python's
/// `min` does (up, left, diagonal), so the windows — and the value — match the reference.
/// `f64::INFINITY` if either series is empty.
pub fn fast_dtw<const N: usize>(
    a: &[[f64; N]],
    b: &[[f64; N]],
    radius: usize,
    dist: impl Fn(&[f64; N], &[f64; N]) -> f64 + Copy,
) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    fast_dtw_rec(a, b, radius, dist).0
}

type Path = Vec<(usize, usize)>;

fn fast_dtw_rec<const N: usize>(
    x: &[[f64; N]],
    y: &[[f64; N]],
    radius: usize,
    dist: impl Fn(&[f64; N], &[f64; N]) -> f64 + Copy,
) -> (f64, Path) {
    let min_time_size = radius + 2;
    if x.len() < min_time_size || y.len() < min_time_size {
        return windowed_dtw(x, y, None, dist);
    }
    let (xs, ys) = (reduce_by_half(x), reduce_by_half(y));
    let (_, path) = fast_dtw_rec(&xs, &ys, radius, dist);
    let window = expand_window(&path, x.len(), y.len(), radius);
    windowed_dtw(x, y, Some(&window), dist)
}

fn reduce_by_half<const N: usize>(x: &[[f64; N]]) -> Vec<[f64; N]> {
    x.chunks_exact(2)
        .map(|p| std::array::from_fn(|k| (p[0][k] + p[1][k]) / 2.0))
        .collect()
}

/// The coarse path, dilated by `radius`, each cell split into its 2x2 fine cells; then per row the
/// first contiguous run starting at or after the previous row's start (as the reference does).
fn expand_window(path: &[(usize, usize)], len_x: usize, len_y: usize, radius: usize) -> Path {
    let r = radius as i64;
    let mut dilated: HashSet<(i64, i64)> = HashSet::new();
    for &(i, j) in path {
        for a in -r..=r {
            for b in -r..=r {
                dilated.insert((i as i64 + a, j as i64 + b));
            }
        }
    }
    let mut fine: HashSet<(i64, i64)> = HashSet::with_capacity(dilated.len() * 4);
    for &(i, j) in &dilated {
        for (a, b) in [
            (2 * i, 2 * j),
            (2 * i, 2 * j + 1),
            (2 * i + 1, 2 * j),
            (2 * i + 1, 2 * j + 1),
        ] {
            fine.insert((a, b));
        }
    }
    let mut window = Vec::new();
    let mut start_j = 0usize;
    for i in 0..len_x {
        let mut new_start_j = None;
        for j in start_j..len_y {
            if fine.contains(&(i as i64, j as i64)) {
                window.push((i, j));
                new_start_j.get_or_insert(j);
            } else if new_start_j.is_some() {
                break;
            }
        }
        // a row with no cell cannot occur for radius >= 0 (the coarse path covers every row);
        // keeping the previous start is the conservative choice
        start_j = new_start_j.unwrap_or(start_j);
    }
    window
}

/// DTW restricted to `window` (0-based cells in row-major order; `None` = all cells). Returns the
/// distance and the warping path (0-based), or infinity and an empty path if the end is outside.
fn windowed_dtw<P>(x: &[P], y: &[P], window: Option<&[(usize, usize)]>, dist: impl Fn(&P, &P) -> f64) -> (f64, Path) {
    let (n, m) = (x.len(), y.len());
    let full: Vec<(usize, usize)>;
    let window = match window {
        Some(w) => w,
        None => {
            full = (0..n).flat_map(|i| (0..m).map(move |j| (i, j))).collect();
            &full
        }
    };
    // 1-based cells: cost and predecessor
    let mut d: HashMap<(usize, usize), (f64, usize, usize)> = HashMap::with_capacity(window.len() + 1);
    d.insert((0, 0), (0.0, 0, 0));
    let get = |d: &HashMap<(usize, usize), (f64, usize, usize)>, i: usize, j: usize| {
        d.get(&(i, j)).map_or(f64::INFINITY, |c| c.0)
    };
    for &(i0, j0) in window {
        let (i, j) = (i0 + 1, j0 + 1);
        let dt = dist(&x[i0], &y[j0]);
        let mut best = (get(&d, i - 1, j) + dt, i - 1, j);
        let left = get(&d, i, j - 1) + dt;
        if left < best.0 {
            best = (left, i, j - 1);
        }
        let diag = get(&d, i - 1, j - 1) + dt;
        if diag < best.0 {
            best = (diag, i - 1, j - 1);
        }
        d.insert((i, j), best);
    }
    let Some(&(total, ..)) = d.get(&(n, m)) else {
        return (f64::INFINITY, Vec::new());
    };
    let mut path = Vec::with_capacity(n + m);
    let (mut i, mut j) = (n, m);
    while !(i == 0 && j == 0) {
        path.push((i - 1, j - 1));
        let &(_, pi, pj) = d.get(&(i, j)).expect("backtracked cells are in the table");
        (i, j) = (pi, pj);
    }
    path.reverse();
    (total, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    fn manhattan(a: &[f64; 3], b: &[f64; 3]) -> f64 {
        (0..3).map(|k| (a[k] - b[k]).abs()).sum()
    }

    fn grid(p: &[(i32, i32)]) -> Vec<[f64; 3]> {
        p.iter().map(|&(x, y)| [x as f64, y as f64, 0.0]).collect()
    }

    #[test]
    fn ilharco_grid_example() {
        // r4r dtw.py doctest: nx.grid_graph([3, 4]); shortest-path distance on a unit grid is the
        // Manhattan distance. Aligning i<->i costs 0 + 0 + 1 + 2 = 3 and nothing is cheaper.
        let pred = grid(&[(0, 0), (1, 0), (2, 0), (3, 0)]);
        let reference = grid(&[(0, 0), (1, 0), (2, 1), (3, 2)]);
        let d = dtw(&pred, &reference, manhattan);
        assert!((d - 3.0).abs() < 1e-12, "{d}");
        let ndtw = (-d / (3.0 * reference.len() as f64)).exp();
        assert!((ndtw - 0.778_800_783_071_404_9).abs() < 1e-12, "{ndtw}");
        // with euclidean points the same alignment is optimal: (2,1)/(3,2) need >= 1 and exactly 2
        assert!((dtw(&pred, &reference, euclidean) - 3.0).abs() < 1e-12);
        assert!((fast_dtw(&pred, &reference, 1, euclidean) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn hand_worked_dtw_values() {
        let a = [[0.0], [1.0], [2.0]];
        let b = [[0.0], [2.0]];
        // best: 0-0 (0), 1-0 or 1-2 (1), 2-2 (0) -> 1
        let d1 = |p: &[f64; 1], q: &[f64; 1]| (p[0] - q[0]).abs();
        assert_eq!(dtw(&a, &b, d1), 1.0);
        assert_eq!(dtw(&a, &a, d1), 0.0);
        assert_eq!(dtw::<[f64; 1]>(&[], &b, d1), f64::INFINITY);
        assert_eq!(fast_dtw::<1>(&a, &[], 1, d1), f64::INFINITY);
        // one point against many: the sum of distances to it
        assert_eq!(dtw(&[[1.0]], &a, d1), 2.0);
    }

    fn random_walk(rng: &mut Pcg64Mcg, n: usize) -> Vec<[f64; 3]> {
        let mut p = [rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0), 0.0];
        (0..n)
            .map(|_| {
                p[0] += rng.random_range(-0.5..0.5);
                p[1] += rng.random_range(-0.5..0.5);
                p[2] = rng.random_range(0.0..0.1);
                p
            })
            .collect()
    }

    #[test]
    fn fastdtw_never_underestimates_and_matches_on_short_or_wide() {
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let mut strictly_over = 0;
        for _ in 0..300 {
            let (n, m) = (rng.random_range(1..70), rng.random_range(1..70));
            let (a, b) = (random_walk(&mut rng, n), random_walk(&mut rng, m));
            let exact = dtw(&a, &b, euclidean);
            let fast = fast_dtw(&a, &b, 1, euclidean);
            assert!(
                fast.is_finite() && fast >= exact - 1e-9,
                "{n}x{m}: fast {fast} < exact {exact}"
            );
            if fast > exact + 1e-9 {
                strictly_over += 1;
            }
            if n < 3 || m < 3 {
                assert!((fast - exact).abs() < 1e-9, "short series must fall back to exact DTW");
            }
            // a radius covering the whole coarse grid (< 35 cells) makes the window complete, so
            // the recursion (taken when both have >= 32 points) must reproduce exact DTW
            let wide = fast_dtw(&a, &b, 30, euclidean);
            assert!((wide - exact).abs() < 1e-9, "{n}x{m}: {wide} vs {exact}");
        }
        // the approximation is real (otherwise this test could not tell the two apart)
        assert!(strictly_over > 0);
    }

    /// Points from a 64-bit LCG, uniform on [0, 10] m per axis (bit-identical to the Python side).
    fn lcg_iid(seed: u64, n: usize) -> Vec<[f64; 3]> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                std::array::from_fn(|_| {
                    s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    ((s >> 33) % 1001) as f64 / 100.0
                })
            })
            .collect()
    }

    #[test]
    fn matches_reference_fastdtw_implementation() {
        // (seed, n, m, fastdtw, exact dtw) computed by running slaypni/fastdtw's pure-Python
        // `fastdtw` / `dtw` (radius 1, euclidean) on lcg_iid(seed, n) vs lcg_iid(seed + 100, m).
        let cases = [
            (1, 30, 25, 163.40655587990392, 163.40655587990392),
            (3, 80, 61, 405.67077140644864, 392.66452274149964),
            (4, 13, 90, 463.4525974591672, 455.02900954656207),
            (5, 33, 33, 180.69237518561508, 179.405446253155),
            (6, 7, 5, 41.014946297625166, 41.014946297625166),
        ];
        for (seed, n, m, want_fast, want_exact) in cases {
            let (a, b) = (lcg_iid(seed, n), lcg_iid(seed + 100, m));
            let fast = fast_dtw(&a, &b, 1, euclidean);
            let exact = dtw(&a, &b, euclidean);
            assert!(
                (fast - want_fast).abs() < 1e-9 * want_fast,
                "seed {seed}: fast {fast} vs {want_fast}"
            );
            assert!(
                (exact - want_exact).abs() < 1e-9 * want_exact,
                "seed {seed}: exact {exact} vs {want_exact}"
            );
        }
    }

    #[test]
    fn expand_window_projects_and_dilates() {
        // coarse path of a 2x2 coarse grid along the diagonal; radius 0 -> 2x2 blocks on the diagonal
        let w = expand_window(&[(0, 0), (1, 1)], 4, 4, 0);
        assert_eq!(w, [(0, 0), (0, 1), (1, 0), (1, 1), (2, 2), (2, 3), (3, 2), (3, 3)]);
        // radius 1 on a single coarse cell covers fine cells 0..=3 in both axes (clipped at 0)
        let w = expand_window(&[(0, 0)], 3, 5, 1);
        assert_eq!(w.len(), 3 * 4);
        assert!(w.iter().all(|&(i, j)| i < 3 && j < 4));
    }
}
