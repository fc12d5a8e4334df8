//! [`LocalMap`]: the executor's 2-D occupancy grid, accumulated from every observed depth frame
//! through the ESTIMATED pose (the simulator's navigation grid is never read), and the A* planner
//! that runs on it.
//!
//! Cells hold two hit counts: floor support (back-projected points within `floor_band_m` of
//! z = 0) and obstacles (points between the agent's `max_climb_m` and `height_m`). A cell with an
//! obstacle hit is an obstacle (furniture over a seen floor stays an obstacle); a cell with only
//! floor hits is free; a cell with neither is unknown. Planning inflates obstacles by the agent
//! radius plus a margin and lets A* cross unknown cells at a higher cost (`unknown_cost`), since
//! the camera cannot see the floor right in front of the agent and a goal is often reached across
//! a stretch never observed as floor.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use gvln_sim::math::Vec3;

/// State of one map cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellState {
    /// Never observed.
    Unknown,
    /// Floor seen, no obstacle.
    Free,
    /// An obstacle point was seen in the cell.
    Obstacle,
}

/// A growing, world-aligned grid of `cell_m` cells (world frame, metres).
#[derive(Clone, Debug)]
pub struct LocalMap {
    cell_m: f32,
    /// World position of the lower-left corner of the ORIGINAL cell (0, 0), metres; growth only
    /// changes the integer `offset` (so a point's cell never changes by rounding when the map grows).
    origin_m: [f32; 2],
    /// Cell (0, 0) is original cell `offset`.
    offset: [i64; 2],
    width: usize,
    height: usize,
    floor_hits: Vec<u16>,
    obstacle_hits: Vec<u16>,
}

/// Largest side the map may grow to, metres (a house fits many times over; bounds memory).
const MAX_SIDE_M: f32 = 200.0;

/// `x.floor() as i64` without the libm call (`floorf` is not inlined on baseline x86-64 and the
/// executor bins every back-projected pixel): truncate, then step down when that rounded a negative
/// non-integer up. Equal for every f32: integers (every |x| ≥ 2^23 is one) convert exactly, NaN gives 0
/// and infinities saturate in both.
#[inline]
pub(crate) fn floor_i64(x: f32) -> i64 {
    let t = x as i64;
    if (t as f32) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

impl LocalMap {
    /// An empty map of `cell_m` cells centred on `center_m` (world xy, metres), initially
    /// `side_m` wide; it grows when points fall outside.
    pub fn new(cell_m: f32, center_m: [f32; 2], side_m: f32) -> Self {
        let n = ((side_m / cell_m).ceil() as usize).max(8);
        let half = 0.5 * n as f32 * cell_m;
        LocalMap {
            cell_m,
            origin_m: [center_m[0] - half, center_m[1] - half],
            offset: [0, 0],
            width: n,
            height: n,
            floor_hits: vec![0; n * n],
            obstacle_hits: vec![0; n * n],
        }
    }

    /// Cell size, metres.
    pub fn cell_m(&self) -> f32 {
        self.cell_m
    }

    /// Grid size in cells (width, height).
    pub fn dims(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The cell containing world `xy`, if inside the current extent.
    pub fn cell_of(&self, xy: [f32; 2]) -> Option<(usize, usize)> {
        let (i, j) = self.raw_cell(xy);
        if i >= 0 && j >= 0 && (i as usize) < self.width && (j as usize) < self.height {
            Some((i as usize, j as usize))
        } else {
            None
        }
    }

    /// Cell indices of `xy` relative to the current cell (0, 0), possibly outside the extent.
    fn raw_cell(&self, xy: [f32; 2]) -> (i64, i64) {
        let i = floor_i64((xy[0] - self.origin_m[0]) / self.cell_m) - self.offset[0];
        let j = floor_i64((xy[1] - self.origin_m[1]) / self.cell_m) - self.offset[1];
        (i, j)
    }

    /// World centre of cell `(i, j)`, metres.
    pub fn cell_center(&self, i: usize, j: usize) -> [f32; 2] {
        [
            self.origin_m[0] + ((i as i64 + self.offset[0]) as f32 + 0.5) * self.cell_m,
            self.origin_m[1] + ((j as i64 + self.offset[1]) as f32 + 0.5) * self.cell_m,
        ]
    }

    /// State of cell `(i, j)`.
    pub fn state(&self, i: usize, j: usize) -> CellState {
        let k = j * self.width + i;
        if self.obstacle_hits[k] > 0 {
            CellState::Obstacle
        } else if self.floor_hits[k] > 0 {
            CellState::Free
        } else {
            CellState::Unknown
        }
    }

    /// State at world `xy` (unknown outside the extent).
    pub fn state_at(&self, xy: [f32; 2]) -> CellState {
        self.cell_of(xy).map_or(CellState::Unknown, |(i, j)| self.state(i, j))
    }

    /// Grow the extent (by whole blocks, keeping the contents) until it contains `xy`. Returns
    /// false when that would exceed the maximum size (the point is then dropped by the caller).
    fn ensure_contains(&mut self, xy: [f32; 2]) -> bool {
        if self.cell_of(xy).is_some() {
            return true;
        }
        let block = self.width.max(self.height) / 2;
        let (mut lo_i, mut lo_j, mut hi_i, mut hi_j) = (0i64, 0i64, self.width as i64, self.height as i64);
        let (ci, cj) = self.raw_cell(xy);
        while ci < lo_i {
            lo_i -= block as i64;
        }
        while cj < lo_j {
            lo_j -= block as i64;
        }
        while ci >= hi_i {
            hi_i += block as i64;
        }
        while cj >= hi_j {
            hi_j += block as i64;
        }
        let (w, h) = ((hi_i - lo_i) as usize, (hi_j - lo_j) as usize);
        if (w.max(h) as f32) * self.cell_m > MAX_SIDE_M {
            return false;
        }
        let mut floor = vec![0u16; w * h];
        let mut obst = vec![0u16; w * h];
        let (di, dj) = ((-lo_i) as usize, (-lo_j) as usize);
        for j in 0..self.height {
            let src = j * self.width;
            let dst = (j + dj) * w + di;
            floor[dst..dst + self.width].copy_from_slice(&self.floor_hits[src..src + self.width]);
            obst[dst..dst + self.width].copy_from_slice(&self.obstacle_hits[src..src + self.width]);
        }
        self.offset = [self.offset[0] + lo_i, self.offset[1] + lo_j];
        self.width = w;
        self.height = h;
        self.floor_hits = floor;
        self.obstacle_hits = obst;
        true
    }

    /// Grow the extent to contain world `xy` (metres); false if that would exceed the size cap.
    pub fn reserve(&mut self, xy: [f32; 2]) -> bool {
        self.ensure_contains(xy)
    }

    /// Record a floor-support (`floor`) or obstacle hit at world `xy`, metres: the same as
    /// [`LocalMap::add_floor`] / [`LocalMap::add_obstacle`] with the cell computed once when `xy` is
    /// inside the extent (the executor's integration calls this for every back-projected pixel).
    #[inline]
    pub fn add_hit(&mut self, xy: [f32; 2], floor: bool) {
        let (i, j) = self.raw_cell(xy);
        let (i, j) = if i >= 0 && j >= 0 && (i as usize) < self.width && (j as usize) < self.height {
            (i as usize, j as usize)
        } else if self.ensure_contains(xy) {
            self.cell_of(xy).expect("just grown")
        } else {
            return;
        };
        let k = j * self.width + i;
        let cell = if floor {
            &mut self.floor_hits[k]
        } else {
            &mut self.obstacle_hits[k]
        };
        *cell = cell.saturating_add(1);
    }

    /// The binning geometry: origin of the original cell (0, 0), the current offset, the size in
    /// cells and the cell size (for the executor's batched integration, `RayBatch`).
    pub(crate) fn binning(&self) -> ([f32; 2], [i64; 2], (usize, usize), f32) {
        (self.origin_m, self.offset, (self.width, self.height), self.cell_m)
    }

    /// Count one floor-support (`floor`) or obstacle hit in cell `k` (`j * width + i`, in the extent):
    /// what [`LocalMap::add_hit`] does once it has found the cell.
    #[inline]
    pub(crate) fn count_hit(&mut self, k: usize, floor: bool) {
        let cell = if floor {
            &mut self.floor_hits[k]
        } else {
            &mut self.obstacle_hits[k]
        };
        *cell = cell.saturating_add(1);
    }

    /// Whether both maps hold the same hit counts (tests).
    #[cfg(test)]
    pub(crate) fn hits_equal(&self, other: &LocalMap) -> bool {
        self.floor_hits == other.floor_hits && self.obstacle_hits == other.obstacle_hits
    }

    /// Record a floor-support point (world frame, metres).
    pub fn add_floor(&mut self, p: Vec3) {
        if self.ensure_contains([p.x, p.y]) {
            let (i, j) = self.cell_of([p.x, p.y]).expect("just grown");
            let k = j * self.width + i;
            self.floor_hits[k] = self.floor_hits[k].saturating_add(1);
        }
    }

    /// Record an obstacle point (world frame, metres).
    pub fn add_obstacle(&mut self, p: Vec3) {
        if self.ensure_contains([p.x, p.y]) {
            let (i, j) = self.cell_of([p.x, p.y]).expect("just grown");
            let k = j * self.width + i;
            self.obstacle_hits[k] = self.obstacle_hits[k].saturating_add(1);
        }
    }

    /// Boolean mask (row-major, `j * width + i`) of cells closer than `radius_m` to an obstacle
    /// cell's centre (Euclidean disc inflation).
    pub fn inflated(&self, radius_m: f32) -> Vec<bool> {
        let r = (radius_m / self.cell_m).ceil() as i64;
        let r2 = (radius_m / self.cell_m) * (radius_m / self.cell_m);
        let mut offsets = Vec::new();
        for dj in -r..=r {
            for di in -r..=r {
                if ((di * di + dj * dj) as f32) <= r2 {
                    offsets.push((di, dj));
                }
            }
        }
        let (w, h) = (self.width as i64, self.height as i64);
        let mut out = vec![false; self.width * self.height];
        for j in 0..h {
            for i in 0..w {
                if self.obstacle_hits[(j * w + i) as usize] == 0 {
                    continue;
                }
                for &(di, dj) in &offsets {
                    let (a, b) = (i + di, j + dj);
                    if a >= 0 && b >= 0 && a < w && b < h {
                        out[(b * w + a) as usize] = true;
                    }
                }
            }
        }
        out
    }

    /// A* from world `start` to world `goal` over 8-connected cells: obstacle-inflated cells are
    /// impassable, free cells cost their length, unknown cells `unknown_cost` times it. Within
    /// `free_radius_m` of the start only obstacle cells themselves block (not their inflation: the
    /// agent stands there, and its own inflation must not wall it in). The goal is moved to
    /// the nearest passable cell within `goal_snap_m` if it is blocked. Returns the path as world
    /// cell centres from start to goal, or `None` if none exists.
    pub fn plan(
        &self,
        blocked: &[bool],
        start: [f32; 2],
        goal: [f32; 2],
        unknown_cost: f32,
        free_radius_m: f32,
        goal_snap_m: f32,
    ) -> Option<Vec<[f32; 2]>> {
        let (w, h) = (self.width, self.height);
        let s = self.cell_of(start)?;
        let g0 = self.cell_of(goal)?;
        let near_start = |i: usize, j: usize| {
            let c = self.cell_center(i, j);
            let (dx, dy) = (c[0] - start[0], c[1] - start[1]);
            // hypot(dx, dy) >= max(|dx|, |dy|): the cheap test decides most cells A* expands exactly.
            dx.abs() <= free_radius_m && dy.abs() <= free_radius_m && dx.hypot(dy) <= free_radius_m
        };
        // Near the start only the obstacle cells themselves block (the agent may stand closer to
        // a wall than the inflation radius and must be able to leave).
        let passable = |i: usize, j: usize| {
            !blocked[j * w + i] || (near_start(i, j) && (self.obstacle_hits[j * w + i] == 0 || (i, j) == s))
        };
        let g = if passable(g0.0, g0.1) {
            g0
        } else {
            let r = (goal_snap_m / self.cell_m).ceil() as i64;
            let mut best: Option<((usize, usize), i64)> = None;
            for dj in -r..=r {
                for di in -r..=r {
                    let (a, b) = (g0.0 as i64 + di, g0.1 as i64 + dj);
                    if a < 0 || b < 0 || a >= w as i64 || b >= h as i64 {
                        continue;
                    }
                    let d2 = di * di + dj * dj;
                    if d2 > r * r || !passable(a as usize, b as usize) {
                        continue;
                    }
                    if best.is_none_or(|(_, bd)| d2 < bd) {
                        best = Some(((a as usize, b as usize), d2));
                    }
                }
            }
            best?.0
        };
        let unknown_milli = (unknown_cost * 1000.0) as u32;
        let step_milli = |a: usize, b: usize| {
            if self.state(a, b) == CellState::Unknown && !near_start(a, b) {
                unknown_milli
            } else {
                1000
            }
        };
        let (cells, _) = grid_astar(w, h, s, g, passable, step_milli)?;
        let mut path: Vec<[f32; 2]> = cells.iter().map(|&(i, j)| self.cell_center(i, j)).collect();
        path[0] = start;
        Some(path)
    }
}

/// The executor's A* over an 8-connected `w x h` grid (row-major cells `(i, j)`), shared with the
/// planner bench ([`crate::planner`]). `passable(i, j)` says whether a cell may be entered (the
/// start cell itself is never checked); a diagonal step also needs both cells beside it passable
/// (no corner cutting). Entering cell `(a, b)` costs its step length (1000 milli-cells straight,
/// 1414 diagonal) times `unit_milli(a, b) / 1000`. Costs are integer milli-cells, so the heap order
/// is total and deterministic. Returns the cells from `start` to `goal` and the path's cost in
/// milli-cells, or `None` when the goal is unreachable (or itself not passable, unless it is the
/// start).
pub fn grid_astar(
    w: usize,
    h: usize,
    start: (usize, usize),
    goal: (usize, usize),
    passable: impl Fn(usize, usize) -> bool,
    unit_milli: impl Fn(usize, usize) -> u32,
) -> Option<(Vec<(usize, usize)>, u32)> {
    let (s, g) = (start, goal);
    if s.0 >= w || s.1 >= h || g.0 >= w || g.1 >= h || (s != g && !passable(g.0, g.1)) {
        return None;
    }
    let idx = |i: usize, j: usize| j * w + i;
    let octile = |i: usize, j: usize| {
        let dx = (i as i64 - g.0 as i64).unsigned_abs() as f32;
        let dy = (j as i64 - g.1 as i64).unsigned_abs() as f32;
        dx.max(dy) + (std::f32::consts::SQRT_2 - 1.0) * dx.min(dy)
    };
    // Costs in integer milli-cells keep the heap ordering total and deterministic.
    let mut cost = vec![u32::MAX; w * h];
    let mut parent = vec![u32::MAX; w * h];
    let mut heap = BinaryHeap::new();
    cost[idx(s.0, s.1)] = 0;
    heap.push(Reverse((
        (octile(s.0, s.1) * 1000.0) as u32,
        0u32,
        idx(s.0, s.1) as u32,
    )));
    while let Some(Reverse((_, c, k))) = heap.pop() {
        let k = k as usize;
        if c > cost[k] {
            continue;
        }
        let (i, j) = (k % w, k / w);
        if (i, j) == g {
            let mut path = vec![(i, j)];
            let mut cur = k;
            while parent[cur] != u32::MAX {
                cur = parent[cur] as usize;
                path.push((cur % w, cur / w));
            }
            path.reverse();
            return Some((path, c));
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
            let (a, b) = (i as i64 + di, j as i64 + dj);
            if a < 0 || b < 0 || a >= w as i64 || b >= h as i64 {
                continue;
            }
            let (a, b) = (a as usize, b as usize);
            if !passable(a, b) {
                continue;
            }
            // No corner cutting between two blocked cells.
            if di != 0 && dj != 0 && (!passable(a, j) || !passable(i, b)) {
                continue;
            }
            let step = if di != 0 && dj != 0 { 1414 } else { 1000 };
            let unit = unit_milli(a, b);
            let nc = c + step * unit / 1000;
            let nk = idx(a, b);
            if nc < cost[nk] {
                cost[nk] = nc;
                parent[nk] = k as u32;
                heap.push(Reverse((nc + (octile(a, b) * 1000.0) as u32, nc, nk as u32)));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The libm-free floor equals `floor() as i64` on edge cases and a dense sweep of the range the
    /// map bins (cells of 5 cm within ±200 m, and beyond).
    #[test]
    fn floor_i64_equals_libm_floor() {
        let mut xs = vec![
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            -1.0e-30,
            1.0e-30,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            -8_388_609.0,
            1.0e19,
            -1.0e19,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
        ];
        let mut v = -4100.0f32;
        while v < 4100.0 {
            xs.push(v);
            xs.push(f32::from_bits(v.to_bits() + 1));
            xs.push(f32::from_bits(v.to_bits().saturating_sub(1)));
            v += 0.013;
        }
        for x in xs {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x:e}");
        }
    }

    #[test]
    fn growth_keeps_contents_and_plans_around_a_wall() {
        let mut m = LocalMap::new(0.05, [0.0, 0.0], 1.0);
        m.add_obstacle(Vec3::new(0.2, 0.2, 0.5));
        m.add_floor(Vec3::new(-0.2, 0.1, 0.0));
        assert_eq!(m.state_at([-0.2, 0.1]), CellState::Free, "before growth");
        // far outside: the map grows and the earlier hits stay where they were
        m.add_floor(Vec3::new(4.0, -3.0, 0.0));
        assert_eq!(m.state_at([0.2, 0.2]), CellState::Obstacle);
        assert_eq!(m.state_at([-0.2, 0.1]), CellState::Free);
        assert_eq!(m.state_at([4.0, -3.0]), CellState::Free);
        assert_eq!(m.state_at([1.0, 1.0]), CellState::Unknown);
        // a wall x in [1.0, 1.05], y in [-1, 1]: the path from (0,0) to (2,0) goes round its end
        let mut m = LocalMap::new(0.05, [1.0, 0.0], 6.0);
        for k in 0..=40 {
            m.add_obstacle(Vec3::new(1.025, -1.0 + 0.05 * k as f32, 0.5));
        }
        let blocked = m.inflated(0.15);
        let path = m.plan(&blocked, [0.0, 0.0], [2.0, 0.0], 1.0, 0.0, 0.0).unwrap();
        for p in &path {
            // never within 0.15 m of the wall segment, analytically
            let dx = (p[0] - 1.025).abs() - 0.025;
            let dy = p[1].abs() - 1.0;
            let d = dx.max(0.0).hypot(dy.max(0.0));
            assert!(d >= 0.1, "{p:?} is {d} m from the wall");
        }
        let len: f32 = path
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        // round the end: at least the two legs to (1, ±1.15) and back
        assert!(len > 2.0 * 1.0f32.hypot(1.15) - 0.1, "{len}");
        // fully walled in: no path
        let mut m = LocalMap::new(0.05, [0.0, 0.0], 4.0);
        for k in 0..80 {
            let a = k as f32 / 80.0 * std::f32::consts::TAU;
            m.add_obstacle(Vec3::new(a.cos(), a.sin(), 0.5));
        }
        let blocked = m.inflated(0.15);
        assert!(m.plan(&blocked, [0.0, 0.0], [1.5, 0.0], 1.0, 0.0, 0.0).is_none());
    }
}
