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
//!
//! Elevation mode ([`LocalMap::enable_elevation`], the executor turns it on in multi-storey
//! worlds only, so single-storey maps and plans are bit for bit the planar ones): a cell holds the
//! height span `[lo, hi]` of the points seen in it below the agent's head (feet + `height_m` at
//! the time of the frame). A span taller than `max_climb_m` is an obstacle (a wall, a railing, a
//! table over its floor); a flatter one is support at height `hi` (floor, tread, landing, or a
//! riser cell holding two treads). A* carries the last support height along the path and enters
//! a support cell only within `max_climb_m` of it, plus a stair slope (`max_climb_m` per
//! `MIN_TREAD_M`) over the unknown cells crossed since, counted inside the cameras' blind disc
//! round the start only (the treads right ahead are never seen; unknown cells farther out are
//! shadows behind an edge): risers within the climb are walkable, seen drops and drops behind a
//! landing edge are not (see [`LocalMap::plan`]). A point
//! more than `height_m` outside a cell's span starts the cell over (another storey's surface,
//! visible only now that the agent is on its side: a floor under a slab once the agent stands on
//! the slab), so a map keeps the layer the agent last saw.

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
    /// Per-cell height spans (elevation mode only, module docs).
    elevation: Option<Elevation>,
}

/// The per-cell height spans of elevation mode (metres; `lo > hi`: nothing seen).
#[derive(Clone, Debug, PartialEq)]
struct Elevation {
    max_climb_m: f32,
    layer_gap_m: f32,
    blind_radius_m: f32,
    lo_m: Vec<f32>,
    hi_m: Vec<f32>,
}

impl Elevation {
    #[inline]
    fn add(&mut self, k: usize, z: f32) {
        let (lo, hi) = (self.lo_m[k], self.hi_m[k]);
        if lo > hi || z > hi + self.layer_gap_m || z < lo - self.layer_gap_m {
            self.lo_m[k] = z;
            self.hi_m[k] = z;
        } else {
            self.lo_m[k] = lo.min(z);
            self.hi_m[k] = hi.max(z);
        }
    }

    /// Whether cell `k`'s span is taller than the climb.
    #[inline]
    fn too_tall(&self, k: usize) -> bool {
        self.hi_m[k] - self.lo_m[k] > self.max_climb_m
    }

    /// Support height of cell `k`: the top of a span within the climb.
    #[inline]
    fn support(&self, k: usize) -> Option<f32> {
        let (lo, hi) = (self.lo_m[k], self.hi_m[k]);
        (lo <= hi && hi - lo <= self.max_climb_m).then_some(hi)
    }
}

/// Shortest stair tread assumed across unseen cells (the elevation planner here, GEAR's staircase
/// support surface), metres: building codes ask for about 0.25 m and more; the generator draws 0.26
/// to 0.30.
pub(crate) const MIN_TREAD_M: f32 = 0.25;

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
            elevation: None,
        }
    }

    /// Switch to elevation mode (module docs) for an agent climbing at most `max_climb_m` and
    /// `height_m` tall whose cameras first see the floor `blind_radius_m` away, metres; the height
    /// spans start empty. Errors name a bad value.
    pub fn enable_elevation(
        &mut self,
        max_climb_m: f32,
        height_m: f32,
        blind_radius_m: f32,
    ) -> crate::error::Result<()> {
        if !(max_climb_m.is_finite() && max_climb_m >= 0.0 && height_m.is_finite() && height_m > max_climb_m) {
            return Err(crate::error::EnvError::Invalid(format!(
                "local map elevation: need finite 0 <= max_climb_m < height_m, found {max_climb_m} and {height_m}"
            )));
        }
        if !(blind_radius_m.is_finite() && blind_radius_m >= 0.0) {
            return Err(crate::error::EnvError::Invalid(format!(
                "local map elevation: blind_radius_m must be finite and >= 0, found {blind_radius_m}"
            )));
        }
        let n = self.width * self.height;
        self.elevation = Some(Elevation {
            max_climb_m,
            layer_gap_m: height_m,
            blind_radius_m,
            lo_m: vec![f32::INFINITY; n],
            hi_m: vec![f32::NEG_INFINITY; n],
        });
        Ok(())
    }

    /// Whether the map is in elevation mode.
    pub fn has_elevation(&self) -> bool {
        self.elevation.is_some()
    }

    /// Record a point at world `p` (metres) in elevation mode: its height joins its cell's span
    /// (module docs). Does nothing in planar mode.
    pub fn add_height(&mut self, p: Vec3) {
        if self.elevation.is_none() || !self.ensure_contains([p.x, p.y]) {
            return;
        }
        let (i, j) = self.cell_of([p.x, p.y]).expect("just grown");
        let k = j * self.width + i;
        if let Some(e) = self.elevation.as_mut() {
            e.add(k, p.z);
        }
    }

    /// Support height at world `xy` in elevation mode (metres): `None` in planar mode, outside the
    /// extent, for unseen cells and for obstacles.
    pub fn support_z_at(&self, xy: [f32; 2]) -> Option<f32> {
        let (i, j) = self.cell_of(xy)?;
        let k = j * self.width + i;
        if self.obstacle_hits[k] > 0 {
            return None;
        }
        self.support_of(self.elevation.as_ref()?, k)
    }

    /// Whether cell `k` blocks: an obstacle hit, or (elevation mode) a span taller than the climb.
    #[inline]
    fn is_obstacle(&self, k: usize) -> bool {
        self.obstacle_hits[k] > 0
            || self
                .elevation
                .as_ref()
                .is_some_and(|e| e.too_tall(k) && !self.bridged(e, k))
    }

    /// Support height of cell `k` in elevation mode: its span's top when within the climb, or
    /// when the span is taller but [`Self::bridged`].
    fn support_of(&self, e: &Elevation, k: usize) -> Option<f32> {
        e.support(k)
            .or_else(|| (e.too_tall(k) && self.bridged(e, k)).then(|| e.hi_m[k]))
    }

    /// Whether tall cell `k`'s top continues a level surface: on both sides along an axis, within
    /// two cells, a support within the climb of its top. That is a floor over what was seen
    /// below it (the lintel over a ground-floor door under an upstairs doorway, seen from the
    /// stairs): the agent stands on it. A wall's top (the highest point seen on its face) has no
    /// such neighbours, nor has a landing edge over a drop (floor on one side only).
    fn bridged(&self, e: &Elevation, k: usize) -> bool {
        let (w, h) = (self.width as i64, self.height as i64);
        let (i, j) = ((k as i64) % w, (k as i64) / w);
        let top = e.hi_m[k];
        let level = |a: i64, b: i64| {
            if a < 0 || b < 0 || a >= w || b >= h {
                return false;
            }
            let n = (b * w + a) as usize;
            self.obstacle_hits[n] == 0 && e.support(n).is_some_and(|z| (z - top).abs() <= e.max_climb_m)
        };
        let side = |di: i64, dj: i64| (1..=2).any(|s| level(i + s * di, j + s * dj));
        (side(-1, 0) && side(1, 0)) || (side(0, -1) && side(0, 1))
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
        if self.is_obstacle(k) {
            CellState::Obstacle
        } else if self.floor_hits[k] > 0 || self.elevation.as_ref().is_some_and(|e| self.support_of(e, k).is_some()) {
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
        if let Some(e) = self.elevation.as_mut() {
            let mut lo = vec![f32::INFINITY; w * h];
            let mut hi = vec![f32::NEG_INFINITY; w * h];
            for j in 0..self.height {
                let src = j * self.width;
                let dst = (j + dj) * w + di;
                lo[dst..dst + self.width].copy_from_slice(&e.lo_m[src..src + self.width]);
                hi[dst..dst + self.width].copy_from_slice(&e.hi_m[src..src + self.width]);
            }
            e.lo_m = lo;
            e.hi_m = hi;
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
        self.floor_hits == other.floor_hits
            && self.obstacle_hits == other.obstacle_hits
            && self.elevation == other.elevation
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
                if !self.is_obstacle((j * w + i) as usize) {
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
    /// the nearest passable cell within `goal_snap_m` if it is blocked. In elevation mode the
    /// search starts at feet height `start_z_m` and steps between support heights of at most the
    /// climb (module docs); planar mode ignores it. Returns the path as world cell centres from
    /// start to goal, or `None` if none exists.
    #[allow(clippy::too_many_arguments)]
    pub fn plan(
        &self,
        blocked: &[bool],
        start: [f32; 2],
        goal: [f32; 2],
        unknown_cost: f32,
        free_radius_m: f32,
        goal_snap_m: f32,
        start_z_m: f32,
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
            !blocked[j * w + i] || (near_start(i, j) && (!self.is_obstacle(j * w + i) || (i, j) == s))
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
        let (cells, _) = match &self.elevation {
            None => grid_astar(w, h, s, g, passable, step_milli)?,
            Some(e) => {
                // The state: the last support height on the path and the unknown run since it
                // inside the cameras' blind disc round the start. A support cell is entered
                // within the climb of that height, plus the stair slope over that run (the
                // cameras never see the treads right in front of the agent). Unknown cells
                // farther out are shadows behind what was seen (or never looked at): no credit,
                // so a drop hidden behind a landing edge is refused, while looking down a flight
                // every tread shows between the nosings (one riser per shadow).
                let (climb, cell) = (e.max_climb_m, self.cell_m);
                let slope = climb / MIN_TREAD_M;
                let blind2 = e.blind_radius_m * e.blind_radius_m;
                let enter = |(z, unknown_m): (f32, f32), [i, j, a, b]: [usize; 4]| match self.support_of(e, b * w + a) {
                    Some(zs) if (zs - z).abs() <= climb + slope * unknown_m => Some((zs, 0.0)),
                    Some(_) => None,
                    None => {
                        let c = self.cell_center(a, b);
                        let (dx, dy) = (c[0] - start[0], c[1] - start[1]);
                        if dx * dx + dy * dy > blind2 {
                            return Some((z, unknown_m));
                        }
                        let step = if i != a && j != b {
                            std::f32::consts::SQRT_2 * cell
                        } else {
                            cell
                        };
                        Some((z, unknown_m + step))
                    }
                };
                astar_core(
                    w,
                    h,
                    s,
                    g,
                    passable,
                    step_milli,
                    Some(((start_z_m, 0.0), enter)),
                    FLOOD_AFTER_POPS,
                )?
            }
        };
        let mut path: Vec<[f32; 2]> = cells.iter().map(|&(i, j)| self.cell_center(i, j)).collect();
        path[0] = start;
        Some(path)
    }
}

/// Pops after which [`astar_core`] starts the [`GoalFlood`] that finds an unreachable goal early.
const FLOOD_AFTER_POPS: usize = 2048;
/// Pops per cell the [`GoalFlood`] expands.
const FLOOD_EVERY_POPS: usize = 4;

/// A*'s moves `(di, dj)`: the four straight ones, then the diagonals.
const MOVES_8: [(i64, i64); 8] = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)];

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
    astar_core(
        w,
        h,
        start,
        goal,
        passable,
        unit_milli,
        None::<((), fn((), [usize; 4]) -> Option<()>)>,
        FLOOD_AFTER_POPS,
    )
}

/// A breadth-first flood over passable cells from the goal of a search, deciding whether the
/// search can reach the goal at all: it meets a cell the search has reached (connected), or runs
/// out of cells (not), so an unreachable goal costs the goal's region instead of the whole
/// region round the start. A 4-connected flood decides 8-connected reachability exactly, because
/// a diagonal move needs both cells beside it passable (no corner cutting), and those two
/// straight moves reach the same cell. The start cell itself is never checked, as in
/// [`astar_core`]; the goal is passable (checked by the caller). A search carrying a state only
/// removes moves, so "not connected" means it fails too. Resumable: [`astar_core`] advances it a
/// cell every [`FLOOD_EVERY_POPS`] pops.
struct GoalFlood {
    w: usize,
    h: usize,
    reached: Vec<bool>,
    /// The cells reached in order, and the next one to expand.
    queue: Vec<u32>,
    head: usize,
}

impl GoalFlood {
    fn new(w: usize, h: usize, goal: (usize, usize)) -> GoalFlood {
        let kg = goal.1 * w + goal.0;
        let mut reached = vec![false; w * h];
        reached[kg] = true;
        GoalFlood {
            w,
            h,
            reached,
            queue: vec![kg as u32],
            head: 0,
        }
    }

    /// Expand one cell: `Some(true)` when it touches a cell `searched` says the search has
    /// reached, `Some(false)` when nothing is left to expand, `None` while undecided.
    fn step(&mut self, passable: impl Fn(usize, usize) -> bool, searched: impl Fn(usize) -> bool) -> Option<bool> {
        let (w, h) = (self.w, self.h);
        let Some(&k) = self.queue.get(self.head) else {
            // the goal's whole region explored without meeting the search: not connected
            return Some(false);
        };
        self.head += 1;
        let k = k as usize;
        let (i, j) = (k % w, k / w);
        let (reached, queue) = (&mut self.reached, &mut self.queue);
        let mut visit = |a: usize, b: usize| {
            let n = b * w + a;
            if searched(n) {
                return true;
            }
            if !reached[n] && passable(a, b) {
                reached[n] = true;
                queue.push(n as u32);
            }
            false
        };
        if (i > 0 && visit(i - 1, j))
            || (i + 1 < w && visit(i + 1, j))
            || (j > 0 && visit(i, j - 1))
            || (j + 1 < h && visit(i, j + 1))
        {
            return Some(true);
        }
        None
    }
}

/// Whether `goal` can be reached from `start` by A*'s moves over passable cells ([`GoalFlood`]
/// run to its verdict against a search that has reached only the start).
#[cfg(test)]
fn connected(
    w: usize,
    h: usize,
    start: (usize, usize),
    goal: (usize, usize),
    passable: impl Fn(usize, usize) -> bool,
) -> bool {
    if start == goal {
        return true;
    }
    let ks = start.1 * w + start.0;
    let mut flood = GoalFlood::new(w, h, goal);
    loop {
        if let Some(verdict) = flood.step(&passable, |n| n == ks) {
            return verdict;
        }
    }
}

/// [`grid_astar`], optionally carrying a state along the search (starting the [`GoalFlood`] after
/// `flood_after_pops` pops): with `Some((s0, enter))` the start
/// holds `s0` and a move from cell `(i, j)` holding `s` into cell `(a, b)` is allowed only when
/// `enter(s, [i, j, a, b])` is `Some(s')`, the state the new cell then holds (the cheapest arrival
/// fixes a cell's state: a greedy approximation of a search over (cell, state) pairs).
#[allow(clippy::too_many_arguments)]
fn astar_core<S: Copy + Default, E: Fn(S, [usize; 4]) -> Option<S>>(
    w: usize,
    h: usize,
    start: (usize, usize),
    goal: (usize, usize),
    passable: impl Fn(usize, usize) -> bool,
    unit_milli: impl Fn(usize, usize) -> u32,
    heights: Option<(S, E)>,
    flood_after_pops: usize,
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
    let mut carried = if heights.is_some() {
        vec![S::default(); w * h]
    } else {
        Vec::new()
    };
    let mut heap = BinaryHeap::new();
    cost[idx(s.0, s.1)] = 0;
    if let Some((z0, _)) = &heights {
        carried[idx(s.0, s.1)] = *z0;
    }
    // (f, cost, index) packed in one u128: the same order as the tuple, compared in two instructions.
    let key = |f: u32, c: u32, k: usize| (f as u128) << 64 | (c as u128) << 32 | k as u128;
    heap.push(Reverse(key((octile(s.0, s.1) * 1000.0) as u32, 0, idx(s.0, s.1))));
    // A failing search pops every cell it can reach (95% of the data engine's A* pops went to
    // the 16% of searches that fail, mostly towards a goal boxed into a small region). Past
    // `flood_after_pops`, every FLOOD_EVERY_POPS pops also advance a flood from the goal by a
    // cell, which ends such failures long before; short searches, most of them, never pay for
    // it, and long reachable ones pay a cell per FLOOD_EVERY_POPS pops until it meets the
    // search. The flood never changes the search.
    let mut pops = 0usize;
    let mut flood: Option<GoalFlood> = None;
    let mut decided = s == g;
    while let Some(Reverse(e)) = heap.pop() {
        let (c, k) = ((e >> 32) as u32, e as u32 as usize);
        if c > cost[k] {
            continue;
        }
        pops += 1;
        if !decided && pops > flood_after_pops && pops.is_multiple_of(FLOOD_EVERY_POPS) {
            let searched = |n: usize| cost[n] != u32::MAX;
            match flood
                .get_or_insert_with(|| GoalFlood::new(w, h, g))
                .step(&passable, searched)
            {
                Some(false) => return None,
                Some(true) => decided = true,
                None => {}
            }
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
        for (di, dj) in MOVES_8 {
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
            let entered = match &heights {
                None => S::default(),
                Some((_, enter)) => match enter(carried[k], [i, j, a, b]) {
                    Some(z) => z,
                    None => continue,
                },
            };
            let step = if di != 0 && dj != 0 { 1414 } else { 1000 };
            let unit = unit_milli(a, b);
            let nc = c + step * unit / 1000;
            let nk = idx(a, b);
            if nc < cost[nk] {
                cost[nk] = nc;
                parent[nk] = k as u32;
                if heights.is_some() {
                    carried[nk] = entered;
                }
                heap.push(Reverse(key(nc + (octile(a, b) * 1000.0) as u32, nc, nk)));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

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
            for (di, dj) in MOVES_8 {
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

    /// On random grids with walls and dearer (unknown) cells, grid_astar finds a path exactly when
    /// Dijkstra does (a blocked goal and start == goal included), at Dijkstra's cost up to the
    /// heuristic's rounding, and its path is connected, legal and costs what it reports.
    #[test]
    fn grid_astar_agrees_with_dijkstra_on_random_grids() {
        let found = check_astar_against_dijkstra(7, 400, 40, FLOOD_AFTER_POPS);
        // the goal flood from the first pop as well, so it decides many searches both ways
        assert_eq!(check_astar_against_dijkstra(7, 400, 40, 0), found);
        // Both outcomes are exercised.
        assert!(found > 100 && found < 400, "{found} of 400 reachable");
    }

    /// The same on grids large enough that failing searches run past [`FLOOD_AFTER_POPS`] and
    /// end by the goal flood's verdict.
    #[test]
    fn grid_astar_agrees_with_dijkstra_on_large_grids() {
        let found = check_astar_against_dijkstra(8, 40, 150, FLOOD_AFTER_POPS);
        assert!(found > 8 && found < 32, "{found} of 40 reachable");
    }

    /// A serpentine corridor makes a reachable search pop far more than [`FLOOD_AFTER_POPS`]
    /// cells: the goal flood runs beside it and it goes on to Dijkstra's cost; with the last gap
    /// closed the goal is sealed off and the search fails.
    #[test]
    fn long_searches_run_beside_the_goal_flood_and_sealed_goals_fail() {
        let (w, h) = (101usize, 101usize);
        // walls on every 4th row with one gap, alternately at the right and the left end
        let mut units = vec![1000u32; w * h];
        for j in (2..h).step_by(4) {
            let gap = if (j / 4) % 2 == 0 { w - 2 } else { 1 };
            for i in (0..w).filter(|&i| i != gap) {
                units[j * w + i] = u32::MAX;
            }
        }
        let (s, g) = ((0, 0), (0, h - 1));
        let run =
            |units: &Vec<u32>| grid_astar(w, h, s, g, |i, j| units[j * w + i] != u32::MAX, |i, j| units[j * w + i]);
        let (path, c) = run(&units).expect("the corridor connects the ends");
        assert!(path.len() > FLOOD_AFTER_POPS, "{} cells on the path", path.len());
        let d = dijkstra(w, h, &units, s, g).unwrap();
        assert!(d <= c && c as f64 <= d as f64 * 1.0002, "{c} vs {d}");
        // close the last row's gap: the goal's corridor is cut off
        let last = (2..h).step_by(4).next_back().unwrap();
        for i in 0..w {
            units[last * w + i] = u32::MAX;
        }
        assert_eq!(run(&units), None);
        assert_eq!(dijkstra(w, h, &units, s, g), None);
    }

    /// [`grid_astar`] (the goal flood after `flood_after` pops) on `cases` random grids of sides up to
    /// `max_side` against Dijkstra; the number of reachable cases.
    fn check_astar_against_dijkstra(seed: u64, cases: usize, max_side: u64, flood_after: usize) -> usize {
        let mut rng = seed;
        let mut found = 0;
        for case in 0..cases {
            let w = 1 + (next(&mut rng) % max_side) as usize;
            let h = 1 + (next(&mut rng) % max_side) as usize;
            let wall_pct = next(&mut rng) % 45;
            let units: Vec<u32> = (0..w * h)
                .map(|_| {
                    let r = next(&mut rng) % 100;
                    if r < wall_pct {
                        u32::MAX
                    } else if r.is_multiple_of(3) {
                        2000 + (case % 3) as u32 * 500
                    } else {
                        1000
                    }
                })
                .collect();
            let passable = |i: usize, j: usize| units[j * w + i] != u32::MAX;
            let unit = |i: usize, j: usize| units[j * w + i];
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
            let none = None::<((), fn((), [usize; 4]) -> Option<()>)>;
            let got = astar_core(w, h, s, g, passable, unit, none, flood_after);
            if let Some((path, c)) = &got {
                assert_eq!((path[0], *path.last().unwrap()), (s, g), "case {case}");
                let mut sum = 0;
                for p in path.windows(2) {
                    let (a, b) = (p[0], p[1]);
                    let (di, dj) = (a.0.abs_diff(b.0), a.1.abs_diff(b.1));
                    assert!(
                        di <= 1 && dj <= 1 && di + dj > 0 && passable(b.0, b.1),
                        "case {case}: {a:?} -> {b:?}"
                    );
                    let diagonal = di == 1 && dj == 1;
                    assert!(
                        !diagonal || (passable(a.0, b.1) && passable(b.0, a.1)),
                        "case {case}: corner cut"
                    );
                    sum += if diagonal { 1414 } else { 1000 } * unit(b.0, b.1) / 1000;
                }
                assert_eq!(sum, *c, "case {case}: reported cost");
            }
            // An independent truth for the cost: Dijkstra over the same moves. The octile heuristic in
            // milli-cells overestimates a diagonal by 0.2 milli (1414.2 against a step of 1414), so A*
            // may miss the optimum by that much per diagonal.
            match (got.as_ref().map(|x| x.1), dijkstra(w, h, &units, s, g)) {
                (None, None) => {}
                (Some(c), Some(d)) => assert!(d <= c && c as f64 <= d as f64 * 1.0002, "case {case}: {c} vs {d}"),
                (c, d) => panic!("case {case}: A* {c:?}, Dijkstra {d:?}"),
            }
            found += usize::from(got.is_some());
        }
        found
    }

    /// The goal flood agrees with Dijkstra's 8-connected, no-corner-cutting reachability on
    /// random grids (both outcomes, regions of every size), and an impassable start still
    /// leaves by its passable neighbours.
    #[test]
    fn connected_equals_dijkstra_reachability() {
        let mut rng = 11u64;
        let (mut yes, mut no) = (0, 0);
        for case in 0..600 {
            let w = 1 + (next(&mut rng) % 30) as usize;
            let h = 1 + (next(&mut rng) % 30) as usize;
            let wall_pct = 20 + next(&mut rng) % 40;
            let units: Vec<u32> = (0..w * h)
                .map(|_| {
                    if next(&mut rng) % 100 < wall_pct {
                        u32::MAX
                    } else {
                        1000
                    }
                })
                .collect();
            let passable = |i: usize, j: usize| units[j * w + i] != u32::MAX;
            let cell = |rng: &mut u64| ((next(rng) % w as u64) as usize, (next(rng) % h as u64) as usize);
            let (s, g) = (cell(&mut rng), cell(&mut rng));
            if s != g && !passable(g.0, g.1) {
                continue;
            }
            let want = dijkstra(w, h, &units, s, g).is_some();
            assert_eq!(
                connected(w, h, s, g, passable),
                want,
                "case {case}: {w}x{h} {s:?} -> {g:?}"
            );
            if want {
                yes += 1;
            } else {
                no += 1;
            }
        }
        assert!(yes > 50 && no > 50, "{yes} connected, {no} not");
    }

    /// Two regions touching only at a corner are not connected (A* may not cut the corner
    /// between two blocked cells), while an open cell beside the corner joins them.
    #[test]
    fn connected_refuses_a_corner_gap() {
        // 0 = open, 1 = wall; the left-top and right-bottom open blocks meet only diagonally
        let rows = ["0011", "0011", "1100", "1100"];
        let mut open: Vec<bool> = rows.iter().flat_map(|r| r.bytes().map(|b| b == b'0')).collect();
        let (w, h) = (4, 4);
        fn at(o: &[bool]) -> impl Fn(usize, usize) -> bool + '_ {
            move |i, j| o[j * 4 + i]
        }
        assert!(!connected(w, h, (0, 0), (3, 3), at(&open)));
        assert!(grid_astar(w, h, (0, 0), (3, 3), at(&open), |_, _| 1000).is_none());
        open[2 * w + 1] = true; // (1, 2)
        assert!(connected(w, h, (0, 0), (3, 3), at(&open)));
        assert!(grid_astar(w, h, (0, 0), (3, 3), at(&open), |_, _| 1000).is_some());
        // the start itself is never checked, as in the search
        let walled_start = |i: usize, j: usize| (i, j) != (0, 0);
        assert!(connected(3, 3, (0, 0), (2, 2), walled_start));
    }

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
        let path = m.plan(&blocked, [0.0, 0.0], [2.0, 0.0], 1.0, 0.0, 0.0, 0.0).unwrap();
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
        assert!(m.plan(&blocked, [0.0, 0.0], [1.5, 0.0], 1.0, 0.0, 0.0, 0.0).is_none());
    }

    /// An upstairs doorway over a ground-floor door, seen from the stairs below: the doorway's
    /// cells hold the lintel's face (2.1–2.6 m) under the upper floor's 2.7 m, a span taller than
    /// the climb. With the upper floor level on both sides the agent walks through at 2.7; a wall
    /// (its highest point far above both neighbours) and a landing edge over a drop (floor on one
    /// side only) still block.
    #[test]
    fn a_floor_over_a_lintel_is_walked_but_walls_and_edges_block() {
        let build = |edge: bool| {
            let mut m = LocalMap::new(0.1, [0.0, 0.0], 8.0);
            m.enable_elevation(0.26, 1.5, 0.0).unwrap();
            let mut x = -1.0;
            while x <= 1.0 {
                let mut y = -1.0;
                while y <= 1.0 {
                    // the doorway row y in [0, 0.1): lintel face under the floor
                    if (0.0..0.1).contains(&y) {
                        for k in 0..6 {
                            m.add_height(Vec3::new(x, y, 2.1 + 0.1 * k as f32));
                        }
                    }
                    // the floor beyond is missing (a drop) when testing the edge
                    if !(edge && y >= 0.1) {
                        m.add_height(Vec3::new(x, y, 2.7));
                    }
                    y += 0.02;
                }
                // a wall along x = 0.55, from the floor to head height
                for k in 0..15 {
                    m.add_height(Vec3::new(0.55, x, 2.7 + 0.1 * k as f32));
                }
                x += 0.02;
            }
            m
        };
        let m = build(false);
        assert_eq!(m.state_at([0.0, 0.05]), CellState::Free, "the doorway over the lintel");
        assert_eq!(m.state_at([0.55, -0.5]), CellState::Obstacle, "the wall");
        let blocked = m.inflated(0.15);
        let path = m
            .plan(&blocked, [0.0, -0.6], [0.0, 0.6], 2.0, 0.2, 0.0, 2.7)
            .expect("through the doorway");
        assert!(path.iter().all(|p| p[0].abs() < 0.4), "{path:?}");
        let m = build(true);
        assert_eq!(m.state_at([0.0, 0.05]), CellState::Obstacle, "the edge over the drop");
    }

    /// A synthetic flight (0.19 m risers, 0.28 m treads from x = 0, walls at y = ±0.55) seen
    /// everywhere: its treads are support at their heights, the walls obstacles, and A* climbs it;
    /// a 0.6 m drop is refused whether its far side is seen next to the edge or behind a shadow
    /// outside the blind disc, and crossed when the shadow lies inside it (stairs may hide there).
    #[test]
    fn elevation_mode_climbs_risers_and_refuses_drops() {
        let flight = |x: f32| {
            if x < 0.0 {
                0.0
            } else {
                ((x / 0.28).floor() + 1.0).min(6.0) * 0.19
            }
        };
        let mut m = LocalMap::new(0.05, [1.0, 0.0], 6.0);
        m.enable_elevation(0.2, 1.5, 0.0).unwrap();
        let mut x = -1.0;
        while x < 2.5 {
            let mut y = -0.5;
            while y <= 0.5 {
                m.add_height(Vec3::new(x, y, flight(x)));
                y += 0.02;
            }
            // the riser faces
            if x >= 0.0 && (x / 0.28).fract() < 0.07 {
                m.add_height(Vec3::new(x, 0.0, flight(x) - 0.1));
            }
            for wy in [-0.56f32, 0.56] {
                for k in 0..10 {
                    m.add_height(Vec3::new(x, wy, flight(x) + 0.15 * k as f32));
                }
            }
            x += 0.02;
        }
        for k in 1..=5 {
            let xc = (k as f32 - 0.5) * 0.28;
            assert_eq!(m.state_at([xc, 0.0]), CellState::Free);
            assert!((m.support_z_at([xc, 0.0]).unwrap() - 0.19 * k as f32).abs() < 1e-5);
            assert_eq!(m.state_at([xc, 0.56]), CellState::Obstacle);
        }
        let blocked = m.inflated(0.15);
        let path = m
            .plan(&blocked, [-0.8, 0.0], [1.5, 0.0], 2.0, 0.2, 0.0, 0.0)
            .expect("up the flight");
        assert!(path.iter().all(|p| p[1].abs() < 0.3), "{path:?}");
        // a platform at 0.6 from x = 0 to 1, the floor at 0 beyond, both seen right to the edge
        let platform = |gap_m: f32, blind_m: f32| {
            let mut m = LocalMap::new(0.05, [1.0, 0.0], 6.0);
            m.enable_elevation(0.2, 1.5, blind_m).unwrap();
            let mut x = -0.5;
            while x < 3.0 {
                let z = if x < 1.0 { 0.6 } else { 0.0 };
                if !(1.0..1.0 + gap_m).contains(&x) {
                    let mut y = -1.0;
                    while y <= 1.0 {
                        m.add_height(Vec3::new(x, y, z));
                        y += 0.02;
                    }
                }
                x += 0.02;
            }
            let blocked = m.inflated(0.15);
            m.plan(&blocked, [0.0, 0.0], [2.5, 0.0], 2.0, 0.2, 0.0, 0.6)
        };
        assert!(platform(0.0, 0.0).is_none(), "a seen drop");
        assert!(platform(0.8, 0.0).is_none(), "a drop behind a shadow, no blind disc");
        assert!(platform(0.8, 0.5).is_none(), "a shadow beyond the 0.5 m blind disc");
        assert!(
            platform(0.8, 2.0).is_some(),
            "a shadow inside the blind disc may hide stairs"
        );
        // two storeys in one cell: the floor under a slab, then the slab's top seen from above
        let mut m = LocalMap::new(0.05, [0.0, 0.0], 1.0);
        m.enable_elevation(0.2, 1.5, 0.0).unwrap();
        m.add_height(Vec3::new(0.1, 0.1, 0.0));
        assert_eq!(m.support_z_at([0.1, 0.1]), Some(0.0));
        m.add_height(Vec3::new(0.1, 0.1, 2.7));
        assert_eq!(
            m.support_z_at([0.1, 0.1]),
            Some(2.7),
            "the upper layer replaces the lower"
        );
        m.add_height(Vec3::new(0.1, 0.1, 3.0));
        assert_eq!(
            m.state_at([0.1, 0.1]),
            CellState::Obstacle,
            "0.3 m above the slab: a wall"
        );
        assert!(m.enable_elevation(0.2, 0.1, 0.0).is_err());
        assert!(m.enable_elevation(0.2, 1.5, f32::NAN).is_err());
    }
}
