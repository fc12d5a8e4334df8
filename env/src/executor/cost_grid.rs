//! [`CostGrid`]: the executor's planar A* ([`super::grid_astar`]) over cell costs evaluated once.
//!
//! [`super::grid_astar`] asks its closures about every neighbour it looks at: about 25 passability
//! and cost questions per expanded cell, each a few lookups in the local map's hit counts. The
//! executor plans on maps of ~80,000 cells and expands ~18,000 of them per plan (unknown cells
//! cost twice the octile heuristic, so A* floods much of the map), so answering once per cell
//! into a padded array is cheaper. The border of impassable cells removes the bounds checks. The
//! search pushes and pops the same keys in the same order as [`super::grid_astar`] (the padded
//! index orders cells as the unpadded one does), so paths and costs are identical, ties included.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Entry cost of a cell that may not be entered.
const BLOCKED: u32 = u32::MAX;

/// Per-cell entry costs of a `w x h` grid inside a one-cell impassable border.
#[derive(Clone, Debug)]
pub struct CostGrid {
    w: usize,
    h: usize,
    /// Row-major `(w + 2) x (h + 2)`: `BLOCKED`, or the cost unit of entering the cell (milli,
    /// 1000 = a plain cell), as `unit_milli` of [`super::grid_astar`].
    unit_milli: Vec<u32>,
}

impl CostGrid {
    /// A grid with every cell blocked.
    pub fn blocked(w: usize, h: usize) -> Self {
        CostGrid {
            w,
            h,
            unit_milli: vec![BLOCKED; (w + 2) * (h + 2)],
        }
    }

    /// The grid [`super::grid_astar`] sees through `passable` and `unit_milli` (evaluated once per
    /// cell, `unit_milli` for passable cells only).
    pub fn from_fn(
        w: usize,
        h: usize,
        passable: impl Fn(usize, usize) -> bool,
        unit_milli: impl Fn(usize, usize) -> u32,
    ) -> Self {
        let mut g = Self::blocked(w, h);
        for j in 0..h {
            for i in 0..w {
                if passable(i, j) {
                    g.set(i, j, unit_milli(i, j));
                }
            }
        }
        g
    }

    /// Lets cell `(i, j)` be entered at `unit_milli` (1000 = a plain cell). `u32::MAX` blocks it.
    pub fn set(&mut self, i: usize, j: usize, unit_milli: u32) {
        let k = self.padded(i, j);
        self.unit_milli[k] = unit_milli;
    }

    /// Whether cell `(i, j)` may be entered.
    pub fn passable(&self, i: usize, j: usize) -> bool {
        self.unit_milli[self.padded(i, j)] != BLOCKED
    }

    fn padded(&self, i: usize, j: usize) -> usize {
        (j + 1) * (self.w + 2) + i + 1
    }

    /// A* from `start` to `goal` with the moves, costs and tie order of [`super::grid_astar`]:
    /// the cells from start to goal and the path's cost in milli-cells, or `None` when the goal is
    /// unreachable, outside the grid, or blocked (unless it is the start).
    pub fn search(&self, start: (usize, usize), goal: (usize, usize)) -> Option<(Vec<(usize, usize)>, u32)> {
        let (w, h) = (self.w, self.h);
        let (s, g) = (start, goal);
        if s.0 >= w || s.1 >= h || g.0 >= w || g.1 >= h || (s != g && !self.passable(g.0, g.1)) {
            return None;
        }
        let pw = w + 2;
        let octile = |k: usize| {
            let (i, j) = ((k % pw) as i64 - 1, (k / pw) as i64 - 1);
            let dx = (i - g.0 as i64).unsigned_abs() as f32;
            let dy = (j - g.1 as i64).unsigned_abs() as f32;
            ((dx.max(dy) + (std::f32::consts::SQRT_2 - 1.0) * dx.min(dy)) * 1000.0) as u32
        };
        // grid_astar's heap orders (f, cost, unpadded index); the padded index orders cells the same
        // way, and one u128 compares in two instructions.
        let key = |f: u32, c: u32, k: usize| (f as u128) << 64 | (c as u128) << 32 | k as u128;
        let pw_i = pw as isize;
        // grid_astar's neighbour order: W, E, S, N, SW, NW, SE, NE ((di, dj) with j the row).
        let moves: [(isize, isize, u32); 8] = [
            (-1, 0, 1000),
            (1, 0, 1000),
            (-pw_i, 0, 1000),
            (pw_i, 0, 1000),
            (-1, -pw_i, 1414),
            (-1, pw_i, 1414),
            (1, -pw_i, 1414),
            (1, pw_i, 1414),
        ];
        let n = self.unit_milli.len();
        let mut cost = vec![u32::MAX; n];
        let mut parent = vec![u32::MAX; n];
        let mut heap = BinaryHeap::new();
        let sk = self.padded(s.0, s.1);
        let gk = self.padded(g.0, g.1);
        cost[sk] = 0;
        heap.push(Reverse(key(octile(sk), 0, sk)));
        while let Some(Reverse(e)) = heap.pop() {
            let (c, k) = ((e >> 32) as u32, e as u32 as usize);
            if c > cost[k] {
                continue;
            }
            if k == gk {
                let mut path = vec![(k % pw - 1, k / pw - 1)];
                let mut cur = k;
                while parent[cur] != u32::MAX {
                    cur = parent[cur] as usize;
                    path.push((cur % pw - 1, cur / pw - 1));
                }
                path.reverse();
                return Some((path, c));
            }
            for &(di, dj, step) in &moves {
                // A straight move has its whole offset in `di`; a diagonal one also needs both
                // cells beside it passable (no corner cutting).
                let nk = (k as isize + di + dj) as usize;
                let unit = self.unit_milli[nk];
                if unit == BLOCKED {
                    continue;
                }
                if dj != 0
                    && (self.unit_milli[(k as isize + di) as usize] == BLOCKED
                        || self.unit_milli[(k as isize + dj) as usize] == BLOCKED)
                {
                    continue;
                }
                let nc = c + step * unit / 1000;
                if nc < cost[nk] {
                    cost[nk] = nc;
                    parent[nk] = k as u32;
                    heap.push(Reverse(key(nc + octile(nk), nc, nk)));
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::executor::grid_astar;

    /// splitmix64: a seeded stream for random grids.
    fn next(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// The cheapest cost from `s` to `g` by plain Dijkstra over 8-connected moves without corner
    /// cutting (straight 1000, diagonal 1414, times the entered cell's unit / 1000).
    fn dijkstra(w: usize, h: usize, units: &[u32], s: (usize, usize), g: (usize, usize)) -> Option<u32> {
        let open = |i: i64, j: i64| {
            i >= 0 && j >= 0 && i < w as i64 && j < h as i64 && units[j as usize * w + i as usize] != u32::MAX
        };
        if s != g && !open(g.0 as i64, g.1 as i64) {
            return None;
        }
        let mut best = vec![u32::MAX; w * h];
        let mut heap = BinaryHeap::new();
        best[s.1 * w + s.0] = 0;
        heap.push(Reverse((0u32, s.0 as i64, s.1 as i64)));
        while let Some(Reverse((c, i, j))) = heap.pop() {
            if c > best[j as usize * w + i as usize] {
                continue;
            }
            for (di, dj) in [
                (-1i64, 0i64),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (-1, 1),
                (1, -1),
                (1, 1),
            ] {
                let (a, b) = (i + di, j + dj);
                if !open(a, b) || (di != 0 && dj != 0 && !(open(a, j) && open(i, b))) {
                    continue;
                }
                let step = if di != 0 && dj != 0 { 1414 } else { 1000 };
                let k = b as usize * w + a as usize;
                let nc = c + step * units[k] / 1000;
                if nc < best[k] {
                    best[k] = nc;
                    heap.push(Reverse((nc, a, b)));
                }
            }
        }
        let c = best[g.1 * w + g.0];
        (c != u32::MAX).then_some(c)
    }

    /// On random grids with walls, unknown (dearer) cells and costs that make many ties, the search
    /// returns exactly grid_astar's path and cost, including `None`, a blocked goal and start == goal.
    #[test]
    fn search_equals_grid_astar_on_random_grids() {
        let mut rng = 7u64;
        let mut found = 0;
        for case in 0..400 {
            let w = 1 + (next(&mut rng) % 40) as usize;
            let h = 1 + (next(&mut rng) % 40) as usize;
            let wall_pct = next(&mut rng) % 45;
            let units: Vec<u32> = (0..w * h)
                .map(|_| {
                    let r = next(&mut rng) % 100;
                    if r < wall_pct {
                        u32::MAX
                    } else if r % 3 == 0 {
                        2000 + (case % 3) as u32 * 500
                    } else {
                        1000
                    }
                })
                .collect();
            let passable = |i: usize, j: usize| units[j * w + i] != u32::MAX;
            let unit = |i: usize, j: usize| units[j * w + i];
            let grid = CostGrid::from_fn(w, h, passable, unit);
            let s = (
                (next(&mut rng) % w as u64) as usize,
                (next(&mut rng) % h as u64) as usize,
            );
            let g = if case % 10 == 0 {
                s
            } else {
                (
                    (next(&mut rng) % w as u64) as usize,
                    (next(&mut rng) % h as u64) as usize,
                )
            };
            let want = grid_astar(w, h, s, g, passable, unit);
            let got = grid.search(s, g);
            assert_eq!(got, want, "case {case}: {w}x{h}, {s:?} -> {g:?}");
            // An independent truth for the cost: Dijkstra over the same moves. The octile heuristic in
            // milli-cells overestimates a diagonal by 0.2 milli (1414.2 against a step of 1414), so A*
            // may miss the optimum by that much per diagonal.
            match (got.as_ref().map(|x| x.1), dijkstra(w, h, &units, s, g)) {
                (None, None) => {}
                (Some(c), Some(d)) => assert!(d <= c && c as f64 <= d as f64 * 1.0002, "case {case}: {c} vs {d}"),
                (c, d) => panic!("case {case}: A* {c:?}, Dijkstra {d:?}"),
            }
            found += usize::from(want.is_some());
        }
        // Both outcomes are exercised.
        assert!(found > 100 && found < 400, "{found} of 400 reachable");
    }

    /// A hand-made case: a wall with one gap forces the detour, and no corner may be cut.
    #[test]
    fn search_goes_through_the_gap_without_cutting_corners() {
        let grid = CostGrid::from_fn(5, 5, |i, j| i != 2 || j == 4, |_, _| 1000);
        let (path, cost) = grid.search((0, 0), (4, 0)).expect("a path through the gap");
        assert!(path.contains(&(2, 4)), "{path:?}");
        // (0,0) → (1,4): one diagonal and three straight moves; (1,4) → (2,4) → (3,4) straight (a
        // diagonal through the gap would cut the corner of (2,3)); (3,4) → (4,0) like the first leg.
        assert_eq!(cost, 8 * 1000 + 2 * 1414, "{path:?}");
        for p in path.windows(2) {
            let (a, b) = (p[0], p[1]);
            if a.0 != b.0 && a.1 != b.1 {
                assert!(
                    grid.passable(a.0, b.1) && grid.passable(b.0, a.1),
                    "corner cut {a:?} -> {b:?}"
                );
            }
        }
        assert_eq!(grid.search((0, 0), (2, 0)), None, "a blocked goal");
        assert_eq!(grid.search((0, 0), (5, 0)), None, "a goal outside the grid");
    }
}
