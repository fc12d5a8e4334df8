//! [`NavGrid`]: the 2-D grid of cells an upright cylindrical agent can stand on, built from the
//! scene geometry alone (no physics engine).
//!
//! Cell `(i, j)` covers `x ∈ [ox + i·c, ox + (i+1)·c)`, `y ∈ [oy + j·c, oy + (j+1)·c)` in the world
//! XY plane (metres), where `(ox, oy)` = [`NavGrid::origin_m`] is the minimum corner of the scene's
//! `bounds_m` and `c` = [`NavGrid::cell_m`]. Raw masks are row-major with index `j * width + i`
//! (row `j` runs along +x at constant y). A cell is navigable when its **centre** is.

use std::collections::VecDeque;

use gvln_scenes::{category, Part, Scene, Shape};
use rand::Rng;

use super::distance_field::DistanceField;
use super::nav_grid_config::NavGridConfig;
use crate::error::{Result, SimError};
use crate::math::Vec2;
use crate::physics::{band_footprints, is_closed, Footprint, SolidSlice};

/// Label of a cell that belongs to no component (not navigable).
pub const NO_COMPONENT: u32 = u32::MAX;

/// Smallest z component of a walkable mesh triangle's unit normal (slopes up to about 45°; the
/// agent moves in the plane z = 0, so steeper faces near the floor are skirting, not floor).
const MIN_WALKABLE_NORMAL_Z: f32 = 0.7;

/// Grids above this many cells are refused (a 50 m x 50 m house at 1 cm is 25 M cells).
const MAX_CELLS: usize = 64 << 20;

/// The navigable cells of a scene for one agent shape, with their connected components.
#[derive(Clone, Debug)]
pub struct NavGrid {
    cfg: NavGridConfig,
    origin_m: [f32; 2],
    width: usize,
    height: usize,
    floor: Vec<bool>,
    blocked: Vec<bool>,
    navigable: Vec<bool>,
    component: Vec<u32>,
    /// Navigable cell indices grouped by component; component `k` is
    /// `comp_cells[comp_start[k]..comp_start[k + 1]]`.
    comp_cells: Vec<u32>,
    comp_start: Vec<u32>,
}

/// The 8 neighbour offsets; the first four are the 4-neighbours.
pub(crate) const NEIGHBOURS_8: [(i32, i32); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

impl NavGrid {
    /// Build the grid of `scene` for the agent described by `cfg`.
    ///
    /// A cell centre is navigable when (a) it is covered by the footprint of a part of an object
    /// of category `"floor"` whose top face is within `cfg.max_climb_m` of z = 0, and (b) the
    /// agent's cylinder (radius `agent_radius_m`, extent `[max_climb_m, agent_height_m]`) placed
    /// there touches no part of a colliding object: a box blocks when the centre is closer than
    /// the radius to its (oriented) footprint rectangle, a cylinder when the centre distance is
    /// below the sum of radii. Only parts whose z-range overlaps the agent's extent count.
    ///
    /// Mesh parts ([`Shape::Mesh`]), of any category: (a) the floor is every upward-facing
    /// triangle (unit normal z >= 0.7) whose height at the cell centre is within `max_climb_m`
    /// of z = 0; (b) a triangle of a colliding object blocks the cells within the agent radius of
    /// the shadow of its piece inside the agent's band, the same footprint physics sweeps.
    ///
    /// Errors: invalid `cfg` (named field), or a grid of more than 64 Mi cells.
    pub fn build(scene: &Scene, cfg: &NavGridConfig) -> Result<NavGrid> {
        cfg.validate()?;
        let b = scene.bounds_m;
        let (w_m, h_m) = (b.width_m(), b.depth_m());
        if !(w_m.is_finite() && h_m.is_finite() && w_m > 0.0 && h_m > 0.0) {
            return Err(SimError::config(
                "scene.bounds_m",
                "must be a finite rectangle of positive size",
            ));
        }
        // A hair of slack so a bound that is an exact multiple of the cell does not add a column.
        let (wf, hf) = (
            ((w_m / cfg.cell_m) - 1e-4).ceil().max(1.0),
            ((h_m / cfg.cell_m) - 1e-4).ceil().max(1.0),
        );
        // counted in f64: the product of two saturated casts would print as 2^64 - 1
        if f64::from(wf) * f64::from(hf) > MAX_CELLS as f64 {
            return Err(SimError::config(
                "scene.bounds_m",
                format!(
                    "{w_m} x {h_m} m at `cell_m` {} m is a {wf} x {hf} grid, more than {MAX_CELLS} cells",
                    cfg.cell_m
                ),
            ));
        }
        let (width, height) = (wf as usize, hf as usize);
        let n = width * height;
        let mut grid = NavGrid {
            cfg: *cfg,
            origin_m: b.min_m,
            width,
            height,
            floor: vec![false; n],
            blocked: vec![false; n],
            navigable: vec![false; n],
            component: vec![NO_COMPONENT; n],
            comp_cells: Vec::new(),
            comp_start: vec![0],
        };
        let (lo, hi) = (cfg.max_climb_m, cfg.agent_height_m);
        let mut fps = Vec::new();
        for obj in &scene.objects {
            let is_floor = obj.category == category::FLOOR;
            for part in &obj.parts {
                if let Shape::Mesh { mesh, .. } = part.shape {
                    let Some(m) = scene.meshes.get(mesh as usize) else {
                        return Err(SimError::config(
                            "scene.meshes",
                            format!("a part refers to mesh {mesh}, the scene has {}", scene.meshes.len()),
                        ));
                    };
                    let n = m.positions_m.len();
                    if obj.collides && is_closed(m) {
                        if let Some(slice) = SolidSlice::new(m, 0.5 * (lo + hi), obj.id) {
                            grid.raster_solid_slice(&slice);
                        }
                    }
                    for t in &m.triangles {
                        if t.iter().any(|&v| v as usize >= n) {
                            continue;
                        }
                        let tri = t.map(|v| m.positions_m[v as usize]);
                        grid.raster_floor_triangle(tri);
                        if obj.collides {
                            fps.clear();
                            band_footprints(tri, lo, hi, &mut fps);
                            for fp in &fps {
                                grid.raster_blocking_footprint(fp);
                            }
                        }
                    }
                    continue;
                }
                let half_h = part.shape.half_height_m();
                let (bottom, top) = (part.center_m[2] - half_h, part.center_m[2] + half_h);
                if is_floor && top.abs() <= cfg.max_climb_m {
                    grid.raster_part(part, 0.0, true, |g, k| g.floor[k] = true);
                }
                if obj.collides && bottom < hi && top > lo {
                    grid.raster_part(part, cfg.agent_radius_m, false, |g, k| g.blocked[k] = true);
                }
            }
        }
        for k in 0..n {
            grid.navigable[k] = grid.floor[k] && !grid.blocked[k];
        }
        grid.label_components();
        Ok(grid)
    }

    /// Mark as floor the cells whose centre lies under (or on an edge of) an upward-facing mesh
    /// triangle whose height there is within `max_climb_m` of z = 0.
    fn raster_floor_triangle(&mut self, tri: [[f32; 3]; 3]) {
        let e1 = [tri[1][0] - tri[0][0], tri[1][1] - tri[0][1], tri[1][2] - tri[0][2]];
        let e2 = [tri[2][0] - tri[0][0], tri[2][1] - tri[0][1], tri[2][2] - tri[0][2]];
        let nz = e1[0] * e2[1] - e1[1] * e2[0];
        let nx = e1[1] * e2[2] - e1[2] * e2[1];
        let ny = e1[2] * e2[0] - e1[0] * e2[2];
        let len = (nx * nx + ny * ny + nz * nz).sqrt();
        // counter-clockwise seen from above = facing up; steeper than the limit is not walkable
        if !(len > 0.0 && nz >= MIN_WALKABLE_NORMAL_Z * len) {
            return;
        }
        let climb = self.cfg.max_climb_m;
        let zs = [tri[0][2], tri[1][2], tri[2][2]];
        if zs.iter().all(|z| *z > climb) || zs.iter().all(|z| *z < -climb) {
            return;
        }
        let cell = self.cfg.cell_m;
        let [ox, oy] = self.origin_m;
        let (x0, x1) = (
            tri[0][0].min(tri[1][0]).min(tri[2][0]),
            tri[0][0].max(tri[1][0]).max(tri[2][0]),
        );
        let (y0, y1) = (
            tri[0][1].min(tri[1][1]).min(tri[2][1]),
            tri[0][1].max(tri[1][1]).max(tri[2][1]),
        );
        let i0 = ((x0 - ox) / cell - 0.5).ceil().max(0.0);
        let i1 = ((x1 - ox) / cell - 0.5).floor().min(self.width as f32 - 1.0);
        let j0 = ((y0 - oy) / cell - 0.5).ceil().max(0.0);
        let j1 = ((y1 - oy) / cell - 0.5).floor().min(self.height as f32 - 1.0);
        if !(i0 <= i1 && j0 <= j1) {
            return;
        }
        // barycentric weights from the xy projection (area 2A = nz > 0)
        let [a, b, c] = tri;
        let edge = |p: [f32; 3], q: [f32; 3], x: f32, y: f32| (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0]);
        for j in j0 as usize..=j1 as usize {
            let y = oy + (j as f32 + 0.5) * cell;
            for i in i0 as usize..=i1 as usize {
                let x = ox + (i as f32 + 0.5) * cell;
                let (wa, wb, wc) = (edge(b, c, x, y), edge(c, a, x, y), edge(a, b, x, y));
                if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                    continue;
                }
                let z = (wa * a[2] + wb * b[2] + wc * c[2]) / nz;
                if z.abs() <= climb {
                    self.floor[j * self.width + i] = true;
                }
            }
        }
    }

    /// Mark as blocked the cells whose centre is closer than the agent radius to the footprint
    /// (or inside it): the test [`crate::physics::PhysicsWorld::agent_overlaps`] makes.
    fn raster_blocking_footprint(&mut self, fp: &Footprint) {
        let r = self.cfg.agent_radius_m;
        let (lo, hi) = fp.bounds(r);
        let cell = self.cfg.cell_m;
        let [ox, oy] = self.origin_m;
        let i0 = ((lo.x - ox) / cell - 0.5).ceil().max(0.0);
        let i1 = ((hi.x - ox) / cell - 0.5).floor().min(self.width as f32 - 1.0);
        let j0 = ((lo.y - oy) / cell - 0.5).ceil().max(0.0);
        let j1 = ((hi.y - oy) / cell - 0.5).floor().min(self.height as f32 - 1.0);
        if !(i0 <= i1 && j0 <= j1) {
            return;
        }
        for j in j0 as usize..=j1 as usize {
            let y = oy + (j as f32 + 0.5) * cell;
            for i in i0 as usize..=i1 as usize {
                let x = ox + (i as f32 + 0.5) * cell;
                let d = fp.distance_and_normal(Vec2::new(x, y)).0;
                if d < r || d == 0.0 {
                    self.blocked[j * self.width + i] = true;
                }
            }
        }
    }

    /// Mark as blocked the cells whose centre is inside a closed mesh's cross-section (the cells
    /// near its surface are marked from its band footprints).
    fn raster_solid_slice(&mut self, slice: &SolidSlice) {
        let cell = self.cfg.cell_m;
        let [ox, oy] = self.origin_m;
        let j0 = ((slice.min.y - oy) / cell - 0.5).ceil().max(0.0);
        let j1 = ((slice.max.y - oy) / cell - 0.5).floor().min(self.height as f32 - 1.0);
        if j0 > j1 {
            return;
        }
        let (mut scratch, mut spans) = (Vec::new(), Vec::new());
        for j in j0 as usize..=j1 as usize {
            let y = oy + (j as f32 + 0.5) * cell;
            slice.row_intervals(y, &mut scratch, &mut spans);
            for &(x0, x1) in &spans {
                // centres strictly inside (x0, x1)
                let i0 = ((x0 - ox) / cell - 0.5).floor() + 1.0;
                let i1 = ((x1 - ox) / cell - 0.5).ceil() - 1.0;
                let (i0, i1) = (i0.max(0.0), i1.min(self.width as f32 - 1.0));
                if i0 <= i1 {
                    for i in i0 as usize..=i1 as usize {
                        self.blocked[j * self.width + i] = true;
                    }
                }
            }
        }
    }

    /// Call `mark(self, index)` for every cell whose centre is within `inflate` of the part's
    /// footprint (strictly closer, or inside it, when `inclusive` is false; within or on it when
    /// true). Only the cells under the inflated bounding box are visited.
    fn raster_part(&mut self, part: &Part, inflate: f32, inclusive: bool, mut mark: impl FnMut(&mut Self, usize)) {
        let [cx, cy, _] = part.center_m;
        let (s, c) = part.yaw_rad.sin_cos();
        let (ex, ey) = match part.shape {
            Shape::Box {
                half_extents_m: [hx, hy, _],
            } => (c.abs() * hx + s.abs() * hy, s.abs() * hx + c.abs() * hy),
            Shape::Cylinder { radius_m, .. } => (radius_m, radius_m),
            // mesh parts are rasterized triangle by triangle in `build`
            Shape::Mesh { .. } => return,
        };
        let (ex, ey) = (ex + inflate, ey + inflate);
        let cell = self.cfg.cell_m;
        let [ox, oy] = self.origin_m;
        // Cell i has its centre at ox + (i + 0.5) c.
        let i0 = ((cx - ex - ox) / cell - 0.5).ceil().max(0.0);
        let i1 = ((cx + ex - ox) / cell - 0.5).floor().min(self.width as f32 - 1.0);
        let j0 = ((cy - ey - oy) / cell - 0.5).ceil().max(0.0);
        let j1 = ((cy + ey - oy) / cell - 0.5).floor().min(self.height as f32 - 1.0);
        if !(i0 <= i1 && j0 <= j1) {
            return;
        }
        let (i0, i1, j0, j1) = (i0 as usize, i1 as usize, j0 as usize, j1 as usize);
        let r2 = inflate * inflate;
        for j in j0..=j1 {
            let py = oy + (j as f32 + 0.5) * cell - cy;
            for i in i0..=i1 {
                let px = ox + (i as f32 + 0.5) * cell - cx;
                let d2 = match part.shape {
                    Shape::Box {
                        half_extents_m: [hx, hy, _],
                    } => {
                        // Into the box frame (rotate by -yaw), then distance to the rectangle.
                        let lx = c * px + s * py;
                        let ly = -s * px + c * py;
                        let dx = (lx.abs() - hx).max(0.0);
                        let dy = (ly.abs() - hy).max(0.0);
                        dx * dx + dy * dy
                    }
                    Shape::Cylinder { radius_m, .. } => {
                        let d = ((px * px + py * py).sqrt() - radius_m).max(0.0);
                        d * d
                    }
                    Shape::Mesh { .. } => f32::INFINITY,
                };
                // A centre inside the part is always hit, even for a zero radius.
                let hit = if inclusive { d2 <= r2 } else { d2 < r2 || d2 == 0.0 };
                if hit {
                    mark(self, j * self.width + i);
                }
            }
        }
    }

    /// 8-connected labelling with no corner cutting: a diagonal step needs both cells beside it.
    fn label_components(&mut self) {
        let mut queue = VecDeque::new();
        let mut next = 0u32;
        for start in 0..self.navigable.len() {
            if !self.navigable[start] || self.component[start] != NO_COMPONENT {
                continue;
            }
            self.component[start] = next;
            queue.push_back(start);
            while let Some(k) = queue.pop_front() {
                self.comp_cells.push(k as u32);
                let (i, j) = ((k % self.width) as i32, (k / self.width) as i32);
                for (di, dj) in NEIGHBOURS_8 {
                    if let Some(nk) = self.step_index(i, j, di, dj) {
                        if self.component[nk] == NO_COMPONENT {
                            self.component[nk] = next;
                            queue.push_back(nk);
                        }
                    }
                }
            }
            next += 1;
            self.comp_start.push(self.comp_cells.len() as u32);
        }
    }

    /// Index of the navigable cell reached from `(i, j)` by the step `(di, dj)`, if the step is
    /// allowed (8-connected, a diagonal step needs both side cells navigable).
    pub(crate) fn step_index(&self, i: i32, j: i32, di: i32, dj: i32) -> Option<usize> {
        let ok = |a: i32, b: i32| self.nav_at(a, b);
        if !ok(i + di, j + dj) {
            return None;
        }
        if di != 0 && dj != 0 && !(ok(i + di, j) && ok(i, j + dj)) {
            return None;
        }
        Some((j + dj) as usize * self.width + (i + di) as usize)
    }

    /// Whether integer cell `(i, j)` is inside the grid and navigable.
    pub(crate) fn nav_at(&self, i: i32, j: i32) -> bool {
        i >= 0
            && j >= 0
            && (i as usize) < self.width
            && (j as usize) < self.height
            && self.navigable[j as usize * self.width + i as usize]
    }

    /// The configuration the grid was built with.
    pub fn config(&self) -> &NavGridConfig {
        &self.cfg
    }
    /// Number of cells along world x.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Number of cells along world y.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Cell side, metres.
    pub fn cell_m(&self) -> f32 {
        self.cfg.cell_m
    }
    /// World XY (metres) of the minimum corner of cell (0, 0).
    pub fn origin_m(&self) -> [f32; 2] {
        self.origin_m
    }
    /// Agent radius the grid was built for, metres.
    pub fn agent_radius_m(&self) -> f32 {
        self.cfg.agent_radius_m
    }

    /// The cell `(i, j)` containing the world point `xy` (metres), `None` off the grid or for a
    /// non-finite point.
    pub fn cell_of(&self, xy: [f32; 2]) -> Option<(usize, usize)> {
        let u = (xy[0] - self.origin_m[0]) / self.cfg.cell_m;
        let v = (xy[1] - self.origin_m[1]) / self.cfg.cell_m;
        if !(u >= 0.0 && v >= 0.0 && u < self.width as f32 && v < self.height as f32) {
            return None;
        }
        Some((u as usize, v as usize))
    }

    /// World XY (metres) of the centre of cell `(i, j)`. Indices beyond the grid extrapolate.
    pub fn cell_center(&self, i: usize, j: usize) -> [f32; 2] {
        [
            self.origin_m[0] + (i as f32 + 0.5) * self.cfg.cell_m,
            self.origin_m[1] + (j as f32 + 0.5) * self.cfg.cell_m,
        ]
    }

    /// Whether the cell containing `xy` (world metres) is navigable; `false` off the grid.
    pub fn is_navigable(&self, xy: [f32; 2]) -> bool {
        self.cell_of(xy)
            .is_some_and(|(i, j)| self.navigable[j * self.width + i])
    }

    /// Whether cell `(i, j)` is navigable; `false` off the grid.
    pub fn is_cell_navigable(&self, i: usize, j: usize) -> bool {
        i < self.width && j < self.height && self.navigable[j * self.width + i]
    }

    /// Navigable mask, row-major `[height][width]` (index `j * width + i`).
    pub fn navigable_mask(&self) -> &[bool] {
        &self.navigable
    }
    /// Cells whose centre is supported by a floor slab, same layout as [`Self::navigable_mask`].
    pub fn floor_mask(&self) -> &[bool] {
        &self.floor
    }
    /// Cells whose centre is too close to a colliding part, same layout as [`Self::navigable_mask`].
    pub fn blocked_mask(&self) -> &[bool] {
        &self.blocked
    }
    /// Component label of every cell ([`NO_COMPONENT`] where not navigable), same layout.
    pub fn component_labels(&self) -> &[u32] {
        &self.component
    }

    /// Number of connected components of navigable cells.
    pub fn num_components(&self) -> usize {
        self.comp_start.len() - 1
    }
    /// Number of cells in component `c` (0 for an unknown id).
    pub fn component_size(&self, c: u32) -> usize {
        let c = c as usize;
        if c + 1 >= self.comp_start.len() {
            return 0;
        }
        (self.comp_start[c + 1] - self.comp_start[c]) as usize
    }
    /// The component with the most cells (the lowest id on a tie); `None` if nothing is navigable.
    pub fn largest_component(&self) -> Option<u32> {
        (0..self.num_components() as u32).max_by_key(|&c| (self.component_size(c), std::cmp::Reverse(c)))
    }
    /// The component of the cell containing `xy` (world metres), `None` if it is not navigable.
    pub fn component_of(&self, xy: [f32; 2]) -> Option<u32> {
        let (i, j) = self.cell_of(xy)?;
        let c = self.component[j * self.width + i];
        (c != NO_COMPONENT).then_some(c)
    }
    /// Total navigable area, square metres.
    pub fn navigable_area_m2(&self) -> f32 {
        self.comp_cells.len() as f32 * self.cfg.cell_m * self.cfg.cell_m
    }

    /// The nearest navigable point to `xy` (world metres): `xy` itself when its cell is navigable
    /// (and in `component`, if given), else the nearest navigable cell centre (in `component`).
    /// Points off the grid snap onto it. `None` when no such cell exists.
    pub fn snap(&self, xy: [f32; 2], component: Option<u32>) -> Option<[f32; 2]> {
        if !(xy[0].is_finite() && xy[1].is_finite()) {
            return None;
        }
        let wanted = |k: usize| match component {
            Some(c) => self.component[k] == c,
            None => self.navigable[k],
        };
        if let Some((i, j)) = self.cell_of(xy) {
            if wanted(j * self.width + i) {
                return Some(xy);
            }
        }
        if let Some(c) = component {
            if self.component_size(c) == 0 {
                return None;
            }
        } else if self.comp_cells.is_empty() {
            return None;
        }
        let cell = self.cfg.cell_m;
        let u = ((xy[0] - self.origin_m[0]) / cell).clamp(0.0, self.width as f32 - 1.0) as i64;
        let v = ((xy[1] - self.origin_m[1]) / cell).clamp(0.0, self.height as f32 - 1.0) as i64;
        let mut best: Option<(f32, [f32; 2])> = None;
        // Rings of growing Chebyshev radius around the (clamped) cell of xy: a cell on ring k is at
        // least (k - 0.5) cells from xy along some axis, which bounds the search.
        let max_ring = self.width.max(self.height) as i64;
        for k in 0..=max_ring {
            if let Some((d2, _)) = best {
                let lower = (k as f32 - 0.5) * cell;
                if lower > 0.0 && lower * lower > d2 {
                    break;
                }
            }
            let mut visit = |i: i64, j: i64| {
                if i < 0 || j < 0 || i >= self.width as i64 || j >= self.height as i64 {
                    return;
                }
                let idx = j as usize * self.width + i as usize;
                if !wanted(idx) {
                    return;
                }
                let p = self.cell_center(i as usize, j as usize);
                let d2 = (p[0] - xy[0]).powi(2) + (p[1] - xy[1]).powi(2);
                if best.is_none_or(|(b, _)| d2 < b) {
                    best = Some((d2, p));
                }
            };
            if k == 0 {
                visit(u, v);
                continue;
            }
            for t in -k..=k {
                visit(u + t, v - k);
                visit(u + t, v + k);
            }
            for t in -k + 1..k {
                visit(u - k, v + t);
                visit(u + k, v + t);
            }
        }
        best.map(|(_, p)| p)
    }

    /// A navigable cell centre drawn uniformly (over cells) from `component`, or from all
    /// navigable cells when `None`. `None` when there is no such cell.
    pub fn sample_navigable<R: Rng + ?Sized>(&self, rng: &mut R, component: Option<u32>) -> Option<[f32; 2]> {
        let cells: &[u32] = match component {
            Some(c) => {
                if self.component_size(c) == 0 {
                    return None;
                }
                let c = c as usize;
                &self.comp_cells[self.comp_start[c] as usize..self.comp_start[c + 1] as usize]
            }
            None => &self.comp_cells,
        };
        if cells.is_empty() {
            return None;
        }
        let k = cells[rng.random_range(0..cells.len())] as usize;
        Some(self.cell_center(k % self.width, k / self.width))
    }

    /// Whether the straight segment from `a` to `b` (world metres) crosses only navigable cells
    /// (every cell the segment touches, including both cells beside a corner it passes through).
    pub fn segment_clear(&self, a: [f32; 2], b: [f32; 2]) -> bool {
        // Continuous cell coordinates computed in f32 exactly as `cell_of` does, so the end cells
        // agree with `is_navigable` to the last bit; the walk itself runs in f64.
        let cont = |p: [f32; 2]| {
            (
                ((p[0] - self.origin_m[0]) / self.cfg.cell_m) as f64,
                ((p[1] - self.origin_m[1]) / self.cfg.cell_m) as f64,
            )
        };
        let ((ux, uy), (vx, vy)) = (cont(a), cont(b));
        let inside = |x: f64, y: f64| x >= 0.0 && y >= 0.0 && x < self.width as f64 && y < self.height as f64;
        if !(inside(ux, uy) && inside(vx, vy)) {
            return false;
        }
        let (mut i, mut j) = (ux.floor() as i32, uy.floor() as i32);
        let (ei, ej) = (vx.floor() as i32, vy.floor() as i32);
        let (dx, dy) = (vx - ux, vy - uy);
        let (si, sj) = (if dx > 0.0 { 1 } else { -1 }, if dy > 0.0 { 1 } else { -1 });
        // Parameter t in [0, 1] along the segment at which the next x / y cell boundary is crossed.
        let next_t = |u: f64, d: f64, cell_i: i32| -> (f64, f64) {
            if d == 0.0 {
                (f64::INFINITY, f64::INFINITY)
            } else {
                let boundary = if d > 0.0 { cell_i as f64 + 1.0 } else { cell_i as f64 };
                ((boundary - u) / d, 1.0 / d.abs())
            }
        };
        let (mut tx, dtx) = next_t(ux, dx, i);
        let (mut ty, dty) = next_t(uy, dy, j);
        let limit = self.width + self.height + 4;
        for _ in 0..limit {
            if !self.nav_at(i, j) {
                return false;
            }
            if i == ei && j == ej {
                return true;
            }
            const EPS: f64 = 1e-9;
            if (tx - ty).abs() <= EPS {
                // Through a corner: both side cells are touched (conservatively).
                if !(self.nav_at(i + si, j) && self.nav_at(i, j + sj)) {
                    return false;
                }
                i += si;
                j += sj;
                tx += dtx;
                ty += dty;
            } else if tx < ty {
                i += si;
                tx += dtx;
            } else {
                j += sj;
                ty += dty;
            }
            if tx.min(ty) > 1.0 + 1e-9 && !(i == ei && j == ej) {
                // Rounding walked past the end cell: check the end cell and stop.
                return self.nav_at(i, j) && self.nav_at(ei, ej);
            }
        }
        false
    }

    /// Geodesic distance (metres) from `a` to `b` over navigable cells, `None` when `b` is not
    /// navigable or `a` cannot reach it. Builds one [`DistanceField`] from `b`; reuse a field when
    /// querying many starts against one goal.
    pub fn geodesic_distance(&self, a: [f32; 2], b: [f32; 2]) -> Option<f32> {
        DistanceField::from_goal(self, b).ok()?.distance_m(a)
    }

    /// A near-taut polyline (world metres) from `a` to `b` through navigable cells only, its first
    /// point `a` and last point `b`; `None` when either end is not navigable or they are not
    /// connected. See [`DistanceField::path_from`].
    pub fn shortest_path(&self, a: [f32; 2], b: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        DistanceField::shortest_path(self, a, b)
    }
}

/// Length of a polyline (world metres), metres.
pub fn path_length_m(path: &[[f32; 2]]) -> f32 {
    path.windows(2)
        .map(|w| ((w[1][0] - w[0][0]) as f64).hypot((w[1][1] - w[0][1]) as f64))
        .sum::<f64>() as f32
}
