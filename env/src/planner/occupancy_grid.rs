//! [`OccupancyGrid`]: the map a planner plans on — a snapshot of the agent's [`LocalMap`] with the
//! obstacles inflated, as plain cells (`FREE` / `UNKNOWN` / `BLOCKED`), or a fully known map made
//! from the true [`NavGrid`] (tests, the reference).
//!
//! Cell `(i, j)` covers `x ∈ [ox + i·c, ox + (i+1)·c)`, `y ∈ [oy + j·c, oy + (j+1)·c)` (world frame,
//! metres) with `(ox, oy)` = [`OccupancyGrid::origin_m`]; cells are row-major, index `j * width + i`,
//! so row `j` runs along +x and row 0 is the lowest y (as a numpy array `[H, W]`: `cells[j, i]`).

use gvln_sim::nav::NavGrid;

use crate::error::{EnvError, Result};
use crate::executor::{CellState, LocalMap};

/// Cell value: floor seen, no obstacle within the inflation radius.
pub const FREE: u8 = 0;
/// Cell value: never observed (passable at a higher cost).
pub const UNKNOWN: u8 = 1;
/// Cell value: an obstacle, or within the inflation radius of one (impassable).
pub const BLOCKED: u8 = 2;

/// A planning grid in the world frame (see the module docs for the layout).
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    cell_m: f32,
    origin_m: [f32; 2],
    cells: Vec<u8>,
}

impl OccupancyGrid {
    /// A grid of `width x height` cells of `cell_m` metres whose cell (0, 0) has its minimum
    /// corner at `origin_m` (world metres). Errors on a size mismatch, an empty grid, a bad cell
    /// size or origin, or a value other than [`FREE`], [`UNKNOWN`], [`BLOCKED`].
    pub fn new(width: usize, height: usize, cell_m: f32, origin_m: [f32; 2], cells: Vec<u8>) -> Result<Self> {
        if width == 0 || height == 0 || cells.len() != width * height {
            return Err(EnvError::Invalid(format!(
                "occupancy grid of {width} x {height} cells needs {} values, got {}",
                width * height,
                cells.len()
            )));
        }
        if !(cell_m.is_finite() && cell_m > 0.0 && origin_m[0].is_finite() && origin_m[1].is_finite()) {
            return Err(EnvError::Invalid(format!(
                "occupancy grid cell_m {cell_m} must be finite and > 0 and origin_m {origin_m:?} finite"
            )));
        }
        if let Some(k) = cells.iter().position(|&v| v > BLOCKED) {
            return Err(EnvError::Invalid(format!(
                "occupancy grid cell {k} has value {}, expected 0 (free), 1 (unknown) or 2 (blocked)",
                cells[k]
            )));
        }
        Ok(OccupancyGrid {
            width,
            height,
            cell_m,
            origin_m,
            cells,
        })
    }

    /// The agent's map as a planning grid: cells within `inflate_m` of an obstacle cell's centre
    /// are [`BLOCKED`] ([`LocalMap::inflated`]), except within `keep_free_m` of `start_m` where only
    /// obstacle cells themselves block (the agent stands there and may be closer to a wall than
    /// the inflation: its own inflation must not wall it in, as in the executor's A*); seen floor
    /// is [`FREE`], the rest [`UNKNOWN`]. The extent is the map's, grown by whole cells (as
    /// [`UNKNOWN`]) to contain every point of `include_m` with `pad_m` to spare.
    pub fn from_local_map(
        map: &LocalMap,
        inflate_m: f32,
        start_m: [f32; 2],
        keep_free_m: f32,
        include_m: &[[f32; 2]],
        pad_m: f32,
    ) -> Self {
        let (mw, mh) = map.dims();
        let c = map.cell_m();
        let c00 = map.cell_center(0, 0);
        let map_origin = [c00[0] - 0.5 * c, c00[1] - 0.5 * c];
        // Padding in whole cells on each side, so the map's cells keep their positions.
        let (mut lo_i, mut lo_j, mut hi_i, mut hi_j) = (0i64, 0i64, mw as i64, mh as i64);
        for p in include_m {
            let u = ((p[0] - map_origin[0]) / c).floor() as i64;
            let v = ((p[1] - map_origin[1]) / c).floor() as i64;
            let pad = (pad_m / c).ceil() as i64;
            lo_i = lo_i.min(u - pad);
            lo_j = lo_j.min(v - pad);
            hi_i = hi_i.max(u + pad + 1);
            hi_j = hi_j.max(v + pad + 1);
        }
        let (w, h) = ((hi_i - lo_i) as usize, (hi_j - lo_j) as usize);
        let (di, dj) = ((-lo_i) as usize, (-lo_j) as usize);
        let blocked = map.inflated(inflate_m);
        let mut cells = vec![UNKNOWN; w * h];
        for j in 0..mh {
            for i in 0..mw {
                let st = map.state(i, j);
                let v = if blocked[j * mw + i] {
                    let cc = map.cell_center(i, j);
                    let near = (cc[0] - start_m[0]).hypot(cc[1] - start_m[1]) <= keep_free_m;
                    if near && st != CellState::Obstacle {
                        if st == CellState::Free {
                            FREE
                        } else {
                            UNKNOWN
                        }
                    } else {
                        BLOCKED
                    }
                } else if st == CellState::Free {
                    FREE
                } else {
                    UNKNOWN
                };
                cells[(j + dj) * w + i + di] = v;
            }
        }
        OccupancyGrid {
            width: w,
            height: h,
            cell_m: c,
            origin_m: [map_origin[0] + lo_i as f32 * c, map_origin[1] + lo_j as f32 * c],
            cells,
        }
    }

    /// The fully known map of a true navigation grid: navigable cells [`FREE`], all others
    /// [`BLOCKED`] (the grid already accounts for the agent radius).
    pub fn from_nav_grid(grid: &NavGrid) -> Self {
        OccupancyGrid {
            width: grid.width(),
            height: grid.height(),
            cell_m: grid.cell_m(),
            origin_m: grid.origin_m(),
            cells: grid
                .navigable_mask()
                .iter()
                .map(|&n| if n { FREE } else { BLOCKED })
                .collect(),
        }
    }

    /// Cells along world x.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Cells along world y.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Cell side, metres.
    pub fn cell_m(&self) -> f32 {
        self.cell_m
    }
    /// World xy (metres) of the minimum corner of cell (0, 0).
    pub fn origin_m(&self) -> [f32; 2] {
        self.origin_m
    }
    /// All cells, row-major `j * width + i`.
    pub fn cells(&self) -> &[u8] {
        &self.cells
    }
    /// Value of cell `(i, j)` (must be inside).
    pub fn get(&self, i: usize, j: usize) -> u8 {
        self.cells[j * self.width + i]
    }
    /// Value of the cell containing world `xy` (metres); [`BLOCKED`] off the grid.
    pub fn get_at(&self, xy: [f32; 2]) -> u8 {
        self.cell_of(xy).map_or(BLOCKED, |(i, j)| self.get(i, j))
    }
    /// Set cell `(i, j)` to `v` (must be inside; `v` one of the three values).
    pub fn set(&mut self, i: usize, j: usize, v: u8) {
        debug_assert!(v <= BLOCKED);
        self.cells[j * self.width + i] = v;
    }
    /// Whether integer cell `(i, j)` is inside and not [`BLOCKED`].
    pub fn passable(&self, i: i64, j: i64) -> bool {
        i >= 0
            && j >= 0
            && (i as usize) < self.width
            && (j as usize) < self.height
            && self.cells[j as usize * self.width + i as usize] != BLOCKED
    }

    /// The cell containing world `xy` (metres), `None` outside or for a non-finite point.
    pub fn cell_of(&self, xy: [f32; 2]) -> Option<(usize, usize)> {
        let (u, v) = self.continuous(xy);
        if !(u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64) {
            return None;
        }
        Some((u as usize, v as usize))
    }

    /// World centre (metres) of cell `(i, j)`.
    pub fn cell_center(&self, i: usize, j: usize) -> [f32; 2] {
        [
            self.origin_m[0] + (i as f32 + 0.5) * self.cell_m,
            self.origin_m[1] + (j as f32 + 0.5) * self.cell_m,
        ]
    }

    /// Whether world `xy` lies inside the grid's extent.
    pub fn contains(&self, xy: [f32; 2]) -> bool {
        self.cell_of(xy).is_some()
    }

    /// Whether the world point `xy` is in a [`BLOCKED`] cell (`true` outside the grid).
    pub fn blocked_at(&self, xy: [f32; 2]) -> bool {
        self.cell_of(xy).is_none_or(|(i, j)| self.get(i, j) == BLOCKED)
    }

    /// Whether both grids have the same extent and cell size (their cells correspond).
    pub fn same_geometry(&self, other: &OccupancyGrid) -> bool {
        self.width == other.width
            && self.height == other.height
            && self.cell_m == other.cell_m
            && self.origin_m == other.origin_m
    }

    /// Indices of the cells whose value differs from `previous` (same geometry), `None` when the
    /// geometries differ.
    pub fn changed_cells(&self, previous: &OccupancyGrid) -> Option<Vec<usize>> {
        if !self.same_geometry(previous) {
            return None;
        }
        Some(
            self.cells
                .iter()
                .zip(&previous.cells)
                .enumerate()
                .filter(|(_, (a, b))| a != b)
                .map(|(k, _)| k)
                .collect(),
        )
    }

    fn continuous(&self, p: [f32; 2]) -> (f64, f64) {
        (
            ((p[0] - self.origin_m[0]) / self.cell_m) as f64,
            ((p[1] - self.origin_m[1]) / self.cell_m) as f64,
        )
    }

    /// Walk every cell the segment `a -> b` (world metres) touches, in order, calling
    /// `visit(i, j, fraction)` with the fraction of the segment's length inside that cell; where
    /// the segment passes exactly through a cell corner both cells beside the corner are visited
    /// (with fraction 0), so the walk is conservative. Stops with `false` as soon as `visit`
    /// returns false or the segment leaves the grid (Amanatides & Woo's voxel traversal, 1987).
    fn walk(&self, a: [f32; 2], b: [f32; 2], mut visit: impl FnMut(i64, i64, f64) -> bool) -> bool {
        let ((ux, uy), (vx, vy)) = (self.continuous(a), self.continuous(b));
        let inside = |x: f64, y: f64| x >= 0.0 && y >= 0.0 && x < self.width as f64 && y < self.height as f64;
        if !(inside(ux, uy) && inside(vx, vy)) {
            return false;
        }
        let (mut i, mut j) = (ux.floor() as i64, uy.floor() as i64);
        let (ei, ej) = (vx.floor() as i64, vy.floor() as i64);
        let (dx, dy) = (vx - ux, vy - uy);
        let (si, sj) = (if dx > 0.0 { 1 } else { -1 }, if dy > 0.0 { 1 } else { -1 });
        let next_t = |u: f64, d: f64, c: i64| -> (f64, f64) {
            if d == 0.0 {
                (f64::INFINITY, f64::INFINITY)
            } else {
                let boundary = if d > 0.0 { c as f64 + 1.0 } else { c as f64 };
                ((boundary - u) / d, 1.0 / d.abs())
            }
        };
        let (mut tx, dtx) = next_t(ux, dx, i);
        let (mut ty, dty) = next_t(uy, dy, j);
        let mut t = 0.0f64;
        const EPS: f64 = 1e-9;
        for _ in 0..self.width + self.height + 4 {
            if (i, j) == (ei, ej) || tx.min(ty) >= 1.0 - EPS {
                // The last cell (rounding may end the walk one cell early: visit the end too).
                if !visit(i, j, (1.0 - t).max(0.0)) {
                    return false;
                }
                return (i, j) == (ei, ej) || visit(ei, ej, 0.0);
            }
            if (tx - ty).abs() <= EPS {
                if !(visit(i, j, tx - t) && visit(i + si, j, 0.0) && visit(i, j + sj, 0.0)) {
                    return false;
                }
                t = tx;
                i += si;
                j += sj;
                tx += dtx;
                ty += dty;
            } else if tx < ty {
                if !visit(i, j, tx - t) {
                    return false;
                }
                t = tx;
                i += si;
                tx += dtx;
            } else {
                if !visit(i, j, ty - t) {
                    return false;
                }
                t = ty;
                j += sj;
                ty += dty;
            }
        }
        false
    }

    /// Whether the segment `a -> b` (world metres) touches only non-[`BLOCKED`] cells inside the
    /// grid (conservative at cell corners: see [`Self::segment_cost`]).
    pub fn segment_clear(&self, a: [f32; 2], b: [f32; 2]) -> bool {
        self.walk(a, b, |i, j, _| self.passable(i, j))
    }

    /// Cost of driving the segment `a -> b` (world metres) in cell lengths: its length inside each
    /// free cell counts once, inside an unknown cell `unknown_cost` times; `None` when it touches a
    /// blocked cell (both cells beside a corner it passes through count as touched) or leaves the
    /// grid.
    pub fn segment_cost(&self, a: [f32; 2], b: [f32; 2], unknown_cost: f64) -> Option<f64> {
        let len_cells = ((b[0] - a[0]) as f64).hypot((b[1] - a[1]) as f64) / self.cell_m as f64;
        let mut cost = 0.0;
        let ok = self.walk(a, b, |i, j, f| {
            if !self.passable(i, j) {
                return false;
            }
            let unit = if self.get(i as usize, j as usize) == UNKNOWN {
                unknown_cost
            } else {
                1.0
            };
            cost += f * len_cells * unit;
            true
        });
        ok.then_some(cost)
    }
}
