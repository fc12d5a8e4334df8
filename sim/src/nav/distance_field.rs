//! [`DistanceField`]: geodesic distance to a goal over the navigable cells of a [`NavGrid`],
//! by second-order fast marching (Sethian's upwind scheme, falling back to first order next to
//! obstacles), with the cells around the goal initialised to their exact distance from the goal
//! point's sub-cell position.

use std::collections::BinaryHeap;

use super::nav_grid::{NavGrid, NEIGHBOURS_8};
use crate::error::{Result, SimError};

/// Cells within this many cell sides of the goal (and in straight view of it) start exact.
const INIT_RADIUS_CELLS: f64 = 2.5;
/// [`DistanceField::shortest_path`] tests whether it may stop once the march is this many cell
/// sides past the start's value (the front's lower bound trails the accepted values by about a
/// cell).
pub(super) const EARLY_STOP_MARGIN_CELLS: Real = 4.0;

/// Geodesic distances (metres) from every navigable cell centre to one goal point.
#[derive(Clone, Debug)]
pub struct DistanceField {
    width: usize,
    height: usize,
    cell_m: f32,
    origin_m: [f32; 2],
    goal_m: [f32; 2],
    /// Distance per cell, `f32::INFINITY` where unreachable; row-major like the grid.
    dist_m: Vec<f32>,
}

/// A heap entry: the tentative value's f32 bits (monotonic for values >= 0) above the cell
/// index, reversed for a min-heap. Integer keys keep the heap cheap; ties break by index, so
/// the order is deterministic.
type Trial = std::cmp::Reverse<u64>;

fn trial(t: f32, k: usize) -> Trial {
    std::cmp::Reverse((t.to_bits() as u64) << 32 | k as u64)
}

impl DistanceField {
    /// The field of geodesic distances to `goal_xy` (world metres) over `grid`'s navigable cells.
    ///
    /// Errors when the goal is not finite, off the grid, or in a non-navigable cell (snap it first
    /// with [`NavGrid::snap`]).
    pub fn from_goal(grid: &NavGrid, goal_xy: [f32; 2]) -> Result<DistanceField> {
        let mut fm = Marcher::seeded(grid, goal_xy)?;
        while fm.accept_next().is_some() {}
        Ok(fm.into_field(grid, goal_xy))
    }

    /// [`NavGrid::shortest_path`]: the same path as `from_goal(grid, goal_xy)?.path_from(grid,
    /// start_xy)`, bit for bit, with the march stopped once no cell left can change it.
    ///
    /// Every value the march will still accept is at least `lb`, the smallest accepted value
    /// next to a cell not yet accepted: each solve is at least the smaller of the accepted
    /// neighbours it uses ([`Marcher::solve`]), so by induction over the acceptance order no
    /// later cell goes below the frontier it grows from. The descent from the start only steps
    /// to neighbours strictly below the current cell, so once the start is accepted and `lb`
    /// exceeds its value, the cells not yet accepted (left infinite) can never be chosen, and the
    /// descent reads exactly the values of the full field. A leg of a few metres marches a few
    /// metres round its goal instead of the whole house.
    pub(crate) fn shortest_path(grid: &NavGrid, start_xy: [f32; 2], goal_xy: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        Self::shortest_path_with_margin(grid, start_xy, goal_xy, EARLY_STOP_MARGIN_CELLS).0
    }

    /// [`DistanceField::shortest_path`], first testing the stop `margin_cells` cell sides past the
    /// start's value (then twice as far each time the test fails); also whether the march
    /// stopped early.
    pub(super) fn shortest_path_with_margin(
        grid: &NavGrid,
        start_xy: [f32; 2],
        goal_xy: [f32; 2],
        margin_cells: Real,
    ) -> (Option<Vec<[f32; 2]>>, bool) {
        let Ok(mut fm) = Marcher::seeded(grid, goal_xy) else {
            return (None, false);
        };
        let Some((si, sj)) = grid.cell_of(start_xy) else {
            return (None, false);
        };
        let ks = fm.index(si, sj);
        let mut margin_m = margin_cells * fm.cell;
        let mut check_above = Real::INFINITY;
        let mut early = false;
        while let Some(v) = fm.accept_next() {
            if check_above.is_infinite() && fm.known[ks].is_finite() {
                check_above = fm.known[ks] + margin_m;
            }
            if v > check_above {
                if fm.frontier_min() > fm.known[ks] {
                    early = true;
                    break;
                }
                // a cell behind the front is still open: look again farther out
                margin_m *= 2.0;
                check_above = v + margin_m;
            }
        }
        (fm.into_field(grid, goal_xy).path_from(grid, start_xy), early)
    }

    /// The goal point, world metres.
    pub fn goal_m(&self) -> [f32; 2] {
        self.goal_m
    }
    /// Grid width in cells (equal to the grid's).
    pub fn width(&self) -> usize {
        self.width
    }
    /// Grid height in cells (equal to the grid's).
    pub fn height(&self) -> usize {
        self.height
    }
    /// Distance per cell centre, metres, row-major `j * width + i`; `f32::INFINITY` = unreachable.
    pub fn values_m(&self) -> &[f32] {
        &self.dist_m
    }
    /// Distance (metres) at the centre of cell `(i, j)`, `None` if unreachable or off the grid.
    pub fn cell_distance_m(&self, i: usize, j: usize) -> Option<f32> {
        if i >= self.width || j >= self.height {
            return None;
        }
        let d = self.dist_m[j * self.width + i];
        d.is_finite().then_some(d)
    }

    /// Geodesic distance (metres) from the world point `xy` to the goal.
    ///
    /// Interpolated so a moving agent sees a continuous field: the straight-line distance to the
    /// goal plus the bilinear interpolation of the "detour" (field minus straight-line distance)
    /// over the four surrounding cell centres that are reachable. Exact in open space, including
    /// next to the goal. Continuous in `xy`; cell-centre values are 1-Lipschitz like the true
    /// geodesic, but next to obstacles (where corners drop out of the interpolation) the
    /// interpolated slope can reach about 1.8. `None` when `xy` is off the grid or none of those four centres (with a
    /// non-zero weight) is reachable.
    pub fn distance_m(&self, xy: [f32; 2]) -> Option<f32> {
        if !(xy[0].is_finite() && xy[1].is_finite()) {
            return None;
        }
        let cell = self.cell_m as f64;
        let u = (xy[0] as f64 - self.origin_m[0] as f64) / cell;
        let v = (xy[1] as f64 - self.origin_m[1] as f64) / cell;
        if !(u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64) {
            return None;
        }
        let (fu, fv) = (u - 0.5, v - 0.5);
        let (i0, j0) = (fu.floor(), fv.floor());
        let (au, av) = (fu - i0, fv - j0);
        let (i0, j0) = (i0 as i64, j0 as i64);
        let (gx, gy) = (self.goal_m[0] as f64, self.goal_m[1] as f64);
        let mut wsum = 0.0;
        let mut acc = 0.0;
        for (di, dj, wt) in [
            (0, 0, (1.0 - au) * (1.0 - av)),
            (1, 0, au * (1.0 - av)),
            (0, 1, (1.0 - au) * av),
            (1, 1, au * av),
        ] {
            let (i, j) = (i0 + di, j0 + dj);
            if wt <= 0.0 || i < 0 || j < 0 || i >= self.width as i64 || j >= self.height as i64 {
                continue;
            }
            let d = self.dist_m[j as usize * self.width + i as usize] as f64;
            if !d.is_finite() {
                continue;
            }
            let cx = self.origin_m[0] as f64 + (i as f64 + 0.5) * cell;
            let cy = self.origin_m[1] as f64 + (j as f64 + 0.5) * cell;
            acc += wt * (d - (cx - gx).hypot(cy - gy));
            wsum += wt;
        }
        if wsum <= 0.0 {
            return None;
        }
        let straight = (xy[0] as f64 - gx).hypot(xy[1] as f64 - gy);
        // A geodesic is never shorter than the straight line.
        Some((straight + acc / wsum).max(straight) as f32)
    }

    /// The shortest path (world metres) from `start_xy` to this field's goal over `grid` (the
    /// grid the field was built on): steepest descent over the cells, then pulled taut by line
    /// of sight ([`NavGrid::segment_clear`]), so no segment touches a non-navigable cell. The
    /// first point is `start_xy`, the last the goal. `None` when `start_xy` is not in a reachable
    /// cell or `grid` has other dimensions than the field.
    pub fn path_from(&self, grid: &NavGrid, start_xy: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        if grid.width() != self.width || grid.height() != self.height || grid.cell_m() != self.cell_m {
            return None;
        }
        let (si, sj) = grid.cell_of(start_xy)?;
        let (gi, gj) = grid.cell_of(self.goal_m)?;
        let w = self.width;
        if !self.dist_m[sj * w + si].is_finite() {
            return None;
        }
        // Steepest descent over allowed 8-neighbour steps; the field strictly decreases towards
        // the goal, so this ends at the goal cell (the step cap only guards broken invariants).
        let mut cells = vec![(si, sj)];
        let (mut i, mut j) = (si, sj);
        for _ in 0..w * self.height {
            if (i, j) == (gi, gj) {
                break;
            }
            let here = self.dist_m[j * w + i];
            let mut best = (here, None);
            for (di, dj) in NEIGHBOURS_8 {
                if let Some(k) = grid.step_index(i as i32, j as i32, di, dj) {
                    if self.dist_m[k] < best.0 {
                        best = (self.dist_m[k], Some(k));
                    }
                }
            }
            let Some(k) = best.1 else { break };
            (i, j) = (k % w, k / w);
            cells.push((i, j));
        }
        let mut raw = Vec::with_capacity(cells.len() + 2);
        raw.push(start_xy);
        raw.extend(cells.iter().map(|&(i, j)| grid.cell_center(i, j)));
        raw.push(self.goal_m);
        Some(string_pull(grid, &raw))
    }
}

/// Greedy line-of-sight shortening: from each kept point, jump to the farthest later point that
/// is in view before the first one that is not. The endpoints are kept.
fn string_pull(grid: &NavGrid, pts: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let mut out = vec![pts[0]];
    let mut a = 0;
    while a + 1 < pts.len() {
        let mut best = a + 1;
        for b in a + 2..pts.len() {
            if grid.segment_clear(pts[a], pts[b]) {
                best = b;
            } else {
                break;
            }
        }
        out.push(pts[best]);
        a = best;
    }
    out.dedup();
    if out.len() == 1 {
        out.push(out[0]);
    }
    out
}

/// Arithmetic type of the marcher (f32 halves memory traffic; the scheme's own error dominates).
type Real = f32;

/// Fast-marching state on a copy of the grid padded by two blocked cells on every side, so the
/// stencils need no bounds checks. `known` is the accepted value (infinity until accepted).
struct Marcher {
    stride: usize,
    cell: Real,
    nav: Vec<bool>,
    known: Vec<Real>,
    trial: Vec<Real>,
    heap: BinaryHeap<Trial>,
}

const PAD: usize = 2;

impl Marcher {
    fn new(grid: &NavGrid) -> Marcher {
        let (w, h) = (grid.width(), grid.height());
        let stride = w + 2 * PAD;
        let n = stride * (h + 2 * PAD);
        let mut nav = vec![false; n];
        let src = grid.navigable_mask();
        for j in 0..h {
            let row = (j + PAD) * stride + PAD;
            nav[row..row + w].copy_from_slice(&src[j * w..(j + 1) * w]);
        }
        Marcher {
            stride,
            cell: grid.cell_m(),
            nav,
            known: vec![Real::INFINITY; n],
            trial: vec![Real::INFINITY; n],
            heap: BinaryHeap::new(),
        }
    }

    fn index(&self, i: usize, j: usize) -> usize {
        (j + PAD) * self.stride + i + PAD
    }

    /// A marcher with the cells near `goal_xy` in straight view of it accepted at their exact
    /// Euclidean distance and their neighbours' trials pushed. Errors when the goal is not
    /// finite, off the grid, or in a non-navigable cell.
    fn seeded(grid: &NavGrid, goal_xy: [f32; 2]) -> Result<Marcher> {
        if !(goal_xy[0].is_finite() && goal_xy[1].is_finite()) {
            return Err(SimError::OutOfRange(format!("goal {goal_xy:?} is not finite")));
        }
        let Some((gi, gj)) = grid.cell_of(goal_xy) else {
            return Err(SimError::OutOfRange(format!(
                "goal {goal_xy:?} is off the navigation grid"
            )));
        };
        if !grid.is_cell_navigable(gi, gj) {
            return Err(SimError::OutOfRange(format!(
                "goal {goal_xy:?} is in a non-navigable cell ({gi}, {gj}); snap it with NavGrid::snap first"
            )));
        }
        let (w, h) = (grid.width(), grid.height());
        let cell = grid.cell_m() as f64;
        let g = [goal_xy[0] as f64, goal_xy[1] as f64];
        let mut fm = Marcher::new(grid);
        let r = INIT_RADIUS_CELLS.ceil() as i64;
        let mut seeds = Vec::new();
        for dj in -r..=r {
            for di in -r..=r {
                let (i, j) = (gi as i64 + di, gj as i64 + dj);
                if i < 0 || j < 0 || i >= w as i64 || j >= h as i64 || !grid.is_cell_navigable(i as usize, j as usize) {
                    continue;
                }
                let c = grid.cell_center(i as usize, j as usize);
                let d = (c[0] as f64 - g[0]).hypot(c[1] as f64 - g[1]);
                let in_reach = d <= INIT_RADIUS_CELLS * cell || (di, dj) == (0, 0);
                if in_reach && grid.segment_clear(goal_xy, c) {
                    let k = fm.index(i as usize, j as usize);
                    fm.known[k] = d as Real;
                    seeds.push(k);
                }
            }
        }
        for &k in &seeds {
            fm.relax_neighbours(k);
        }
        Ok(fm)
    }

    /// Accept the next cell (the smallest trial; stale entries skipped) and relax its
    /// neighbours; its value, or `None` when the march is done.
    fn accept_next(&mut self) -> Option<Real> {
        while let Some(std::cmp::Reverse(key)) = self.heap.pop() {
            let k = (key & 0xffff_ffff) as usize;
            // Stale entries (the cell was accepted, or improved and pushed again) are skipped.
            if self.known[k].is_finite() || (key >> 32) as u32 != self.trial[k].to_bits() {
                continue;
            }
            self.known[k] = self.trial[k];
            self.relax_neighbours(k);
            return Some(self.known[k]);
        }
        None
    }

    /// The smallest accepted value with a navigable 4-neighbour not yet accepted (infinity when
    /// there is none): no cell accepted later gets a smaller value. One pass over the grid; the
    /// early stop asks once or a few times per path.
    fn frontier_min(&self) -> Real {
        let open = |n: usize| self.nav[n] && !self.known[n].is_finite();
        let mut lb = Real::INFINITY;
        // the padding (two blocked cells on every side) is never accepted and keeps k ± stride in bounds
        for k in PAD * self.stride..self.known.len() - PAD * self.stride {
            let v = self.known[k];
            if v < lb && (open(k + 1) || open(k - 1) || open(k + self.stride) || open(k - self.stride)) {
                lb = v;
            }
        }
        lb
    }

    /// The accepted values as a field (cells not accepted: infinity).
    fn into_field(self, grid: &NavGrid, goal_xy: [f32; 2]) -> DistanceField {
        let (w, h) = (grid.width(), grid.height());
        let mut dist_m = Vec::with_capacity(w * h);
        for j in 0..h {
            let row = self.index(0, j);
            dist_m.extend_from_slice(&self.known[row..row + w]);
        }
        DistanceField {
            width: w,
            height: h,
            cell_m: grid.cell_m(),
            origin_m: grid.origin_m(),
            goal_m: goal_xy,
            dist_m,
        }
    }

    fn relax_neighbours(&mut self, k: usize) {
        for nk in [k + 1, k - 1, k + self.stride, k - self.stride] {
            if !self.nav[nk] || self.known[nk].is_finite() {
                continue;
            }
            let v = self.solve(nk);
            if v < self.trial[nk] {
                self.trial[nk] = v;
                self.heap.push(trial(v, nk));
            }
        }
    }

    /// Upwind term along the axis with index step `d`: (first-order value t1, second-order
    /// (alpha, beta) where usable, else (1, t1)); `None` if neither neighbour is accepted.
    #[inline]
    fn axis(&self, k: usize, d: usize) -> Option<(Real, (Real, Real))> {
        let (a, b) = (self.known[k - d], self.known[k + d]);
        let (t1, t2) = if a <= b {
            (a, self.known[k - 2 * d])
        } else {
            (b, self.known[k + 2 * d])
        };
        if !t1.is_finite() {
            return None;
        }
        // (3T - 4 t1 + t2) / 2h: alpha (T - beta)^2 with alpha = 9/4, beta = (4 t1 - t2) / 3.
        let second = if t2 <= t1 {
            (2.25, (4.0 * t1 - t2) / 3.0)
        } else {
            (1.0, t1)
        };
        Some((t1, second))
    }

    /// Solve the discrete eikonal equation |∇T| = 1 at cell `k` from its accepted neighbours.
    ///
    /// Every branch returns at least the smaller of the axis values it uses (`t1 + h/√α` with
    /// `β >= t1`, a root `>= max(tx, ty)`, or `min(tx, ty) + h`): the early stop of
    /// [`DistanceField::shortest_path`] relies on it.
    fn solve(&self, k: usize) -> Real {
        let h2 = self.cell * self.cell;
        let two = |(ax, bx): (Real, Real), (ay, by): (Real, Real), lo: Real| -> Option<Real> {
            let a = ax + ay;
            let b = -2.0 * (ax * bx + ay * by);
            let c = ax * bx * bx + ay * by * by - h2;
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 {
                return None;
            }
            let v = (-b + disc.sqrt()) / (2.0 * a);
            (v >= lo).then_some(v)
        };
        match (self.axis(k, 1), self.axis(k, self.stride)) {
            (Some((tx, sx)), Some((ty, sy))) => {
                let lo = tx.max(ty);
                two(sx, sy, lo)
                    .or_else(|| two((1.0, tx), (1.0, ty), lo))
                    .unwrap_or_else(|| tx.min(ty) + self.cell)
            }
            (Some((_, (a, b))), None) | (None, Some((_, (a, b)))) => b + self.cell / a.sqrt(),
            (None, None) => Real::INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::NavGridConfig;

    /// The lower bound the early stop relies on holds: after any prefix of the march, no cell
    /// accepted later gets a value below `frontier_min`, on generated houses from many goals.
    #[test]
    fn no_later_cell_goes_below_the_frontier_min() {
        let gen = gvln_scenes::gen::HouseGenerator::new(gvln_scenes::gen::HouseSpec::default()).unwrap();
        let cfg = NavGridConfig {
            agent_radius_m: 0.15,
            ..NavGridConfig::default()
        };
        let mut checks = 0;
        for seed in 0..3u64 {
            let g = NavGrid::build(&gen.generate(seed).unwrap(), &cfg).unwrap();
            let nav: Vec<(usize, usize)> = (0..g.height())
                .flat_map(|j| (0..g.width()).map(move |i| (i, j)))
                .filter(|&(i, j)| g.is_cell_navigable(i, j))
                .collect();
            for n in 0..6 {
                let (gi, gj) = nav[(n * 7919 + seed as usize * 104_729) % nav.len()];
                let mut fm = Marcher::seeded(&g, g.cell_center(gi, gj)).unwrap();
                // (bound, acceptances when taken); every 500 acceptances
                let mut bounds = Vec::new();
                let mut values = Vec::new();
                while let Some(v) = fm.accept_next() {
                    values.push(v);
                    if values.len() % 500 == 0 {
                        bounds.push((fm.frontier_min(), values.len()));
                    }
                }
                for (lb, at) in bounds {
                    let later = values[at..].iter().copied().fold(Real::INFINITY, Real::min);
                    assert!(
                        later >= lb,
                        "seed {seed}: {later} accepted after a frontier min of {lb}"
                    );
                    // the bound is tight, not vacuous: the front's next value is within a cell or two
                    if let Some(&next) = values.get(at) {
                        assert!(lb.is_finite() && next - lb <= 3.0 * g.cell_m(), "{lb} vs next {next}");
                        checks += 1;
                    }
                }
            }
        }
        assert!(checks > 100, "{checks} checks");
    }
}
