//! [`LayeredDistanceField`]: geodesic distance to a goal over the nodes of a [`LayeredNavGrid`]
//! (floors, treads, landings of a multi-storey scene), by fast marching on the layered graph.

use std::collections::BinaryHeap;
use std::sync::Arc;

use super::layered_nav_grid::{LayeredNavGrid, LAYERED_DIRS};
use crate::error::{Result, SimError};
use crate::math::Vec2;

/// Nodes within this many cell sides of the goal (and walkable in a straight line from it) start
/// at their exact distance, as in [`crate::nav::DistanceField`].
const INIT_RADIUS_CELLS: f32 = 2.5;

/// How far (cells) [`LayeredDistanceField::path_from`] looks for a standable node when the
/// agent is pushed off them (sliding along a wall leaves its centre within its radius of one).
const SNAP_CELLS: usize = 6;

/// Geodesic distances (metres, along the walking line on stairs) from every node of a layered
/// grid to one goal point `(x, y, z)`.
///
/// Solved like [`crate::nav::DistanceField`]: Sethian's second-order upwind fast marching
/// (first order where the stencil is incomplete) of `|∇T| = s` over the horizontal plane of each
/// layer, with `s` the node's slope factor (`hypot(run, height) / run` on a flight, 1 elsewhere,
/// so a straight climb costs its walking-line length); the axis neighbours of a node are the
/// nodes the agent steps to ([`LayeredNavGrid::neighbour`]), so the march follows floors up and
/// down the stairs and never jumps between layers elsewhere.
#[derive(Clone, Debug)]
pub struct LayeredDistanceField {
    grid: Arc<LayeredNavGrid>,
    goal_m: [f32; 3],
    goal_node: usize,
    /// Distance per node, `f32::INFINITY` where unreachable.
    dist_m: Vec<f32>,
}

type Trial = std::cmp::Reverse<u64>;

fn trial(t: f32, k: usize) -> Trial {
    std::cmp::Reverse((t.to_bits() as u64) << 32 | k as u64)
}

impl LayeredDistanceField {
    /// The field of geodesic distances to the goal at `goal_xy` (world metres) with feet height
    /// `goal_z_m` over `grid`. The goal's height becomes its node's (the standable height within
    /// max climb of `goal_z_m`). Errors when the goal is not finite, off the grid, or not at a
    /// standable height there (snap it first with [`LayeredNavGrid::snap`]).
    pub fn from_goal(grid: Arc<LayeredNavGrid>, goal_xy: [f32; 2], goal_z_m: f32) -> Result<Self> {
        if !(goal_xy[0].is_finite() && goal_xy[1].is_finite() && goal_z_m.is_finite()) {
            return Err(SimError::OutOfRange(format!(
                "goal {goal_xy:?} at height {goal_z_m} is not finite"
            )));
        }
        let g = Vec2::from(goal_xy);
        if grid.cell_of(g).is_none() {
            return Err(SimError::OutOfRange(format!(
                "goal {goal_xy:?} is off the layered navigation grid"
            )));
        }
        let Some(goal_node) = grid.node_at(g, goal_z_m) else {
            return Err(SimError::OutOfRange(format!(
                "goal {goal_xy:?}: no standable height within max climb of {goal_z_m} m there; snap it with LayeredNavGrid::snap first"
            )));
        };
        let gz = grid.node_z_m[goal_node];
        let n = grid.num_nodes();
        let mut fm = Marcher {
            grid: &grid,
            known: vec![f32::INFINITY; n],
            trial: vec![f32::INFINITY; n],
            heap: BinaryHeap::new(),
        };
        // Exact start: nodes near the goal walkable in a straight line from it get their
        // horizontal distance times their slope factor (found by a search over steps, so only
        // the goal's own layer and the treads next to it are seeded).
        let reach = INIT_RADIUS_CELLS * grid.cell_m;
        let mut seeds = vec![goal_node];
        let mut seen = vec![goal_node];
        let mut k = 0;
        while k < seeds.len() {
            let m = seeds[k];
            k += 1;
            for d in 0..LAYERED_DIRS.len() {
                let Some(q) = grid.neighbour(m, d) else { continue };
                if seen.contains(&q) || (grid.node_xy(q) - g).length() > reach {
                    continue;
                }
                seen.push(q);
                if grid.segment_clear(g, gz, grid.node_xy(q)) == Some(grid.node_z_m[q]) {
                    seeds.push(q);
                }
            }
        }
        for &s in &seeds {
            fm.known[s] = (grid.node_xy(s) - g).length() * grid.node_slope[s];
        }
        for &s in &seeds {
            fm.relax_neighbours(s);
        }
        while let Some(std::cmp::Reverse(key)) = fm.heap.pop() {
            let k = (key & 0xffff_ffff) as usize;
            if fm.known[k].is_finite() || (key >> 32) as u32 != fm.trial[k].to_bits() {
                continue;
            }
            fm.known[k] = fm.trial[k];
            fm.relax_neighbours(k);
        }
        let dist_m = fm.known;
        Ok(LayeredDistanceField {
            grid,
            goal_m: [goal_xy[0], goal_xy[1], gz],
            goal_node,
            dist_m,
        })
    }

    /// The goal point, world metres; `z` is the goal node's feet height.
    pub fn goal_m(&self) -> [f32; 3] {
        self.goal_m
    }

    /// The goal's node.
    pub fn goal_node(&self) -> usize {
        self.goal_node
    }

    /// The grid the field was built on.
    pub fn grid(&self) -> &Arc<LayeredNavGrid> {
        &self.grid
    }

    /// Distance per node, metres (`f32::INFINITY` = unreachable).
    pub fn values_m(&self) -> &[f32] {
        &self.dist_m
    }

    /// Distance (metres) at node `n`'s cell centre, `None` if unreachable or no such node.
    pub fn node_distance_m(&self, n: usize) -> Option<f32> {
        self.dist_m.get(n).copied().filter(|d| d.is_finite())
    }

    /// Geodesic distance (metres) from the world point `xy` with feet at `z_m` to the goal.
    ///
    /// Interpolated as [`crate::nav::DistanceField::distance_m`] does (horizontal straight-line
    /// distance plus the bilinear interpolation of the detour over the four surrounding cell
    /// centres), where each centre's value is that of its node within max climb of `z_m`: a point
    /// on the ground floor right below an upstairs goal takes the ground floor's values (the
    /// walk round by the stairs), not the goal's. `None` off the grid, or when no surrounding
    /// centre with non-zero weight has a reachable node at that height.
    pub fn distance_m(&self, xy: [f32; 2], z_m: f32) -> Option<f32> {
        if !(xy[0].is_finite() && xy[1].is_finite() && z_m.is_finite()) {
            return None;
        }
        let grid = &*self.grid;
        let cell = grid.cell_m as f64;
        let u = (xy[0] as f64 - grid.origin.x as f64) / cell;
        let v = (xy[1] as f64 - grid.origin.y as f64) / cell;
        if !(u >= 0.0 && v >= 0.0 && u < grid.nx as f64 && v < grid.ny as f64) {
            return None;
        }
        let (fu, fv) = (u - 0.5, v - 0.5);
        let (i0, j0) = (fu.floor(), fv.floor());
        let (au, av) = (fu - i0, fv - j0);
        let (i0, j0) = (i0 as i64, j0 as i64);
        let (gx, gy) = (self.goal_m[0] as f64, self.goal_m[1] as f64);
        let climb = grid.max_climb_m() + 1e-4;
        let (mut wsum, mut acc) = (0.0, 0.0);
        for (di, dj, wt) in [
            (0, 0, (1.0 - au) * (1.0 - av)),
            (1, 0, au * (1.0 - av)),
            (0, 1, (1.0 - au) * av),
            (1, 1, au * av),
        ] {
            let (i, j) = (i0 + di, j0 + dj);
            if wt <= 0.0 || i < 0 || j < 0 || i >= grid.nx as i64 || j >= grid.ny as i64 {
                continue;
            }
            let c = i as usize + j as usize * grid.nx;
            // the node of that cell at this height: nearest within max climb and reachable
            let Some(d) = grid
                .cell_node_range(c)
                .filter(|&k| (grid.node_z_m[k] - z_m).abs() <= climb && self.dist_m[k].is_finite())
                .min_by(|&a, &b| {
                    (grid.node_z_m[a] - z_m)
                        .abs()
                        .total_cmp(&(grid.node_z_m[b] - z_m).abs())
                })
                .map(|k| self.dist_m[k] as f64)
            else {
                continue;
            };
            let cx = grid.origin.x as f64 + (i as f64 + 0.5) * cell;
            let cy = grid.origin.y as f64 + (j as f64 + 0.5) * cell;
            acc += wt * (d - (cx - gx).hypot(cy - gy));
            wsum += wt;
        }
        if wsum <= 0.0 {
            return None;
        }
        let straight = (xy[0] as f64 - gx).hypot(xy[1] as f64 - gy);
        Some((straight + acc / wsum).max(straight) as f32)
    }

    /// The shortest path from `start_xy` with feet at `start_z_m` to the goal, as 3-D points
    /// `[x, y, z]` (z = feet height on the floor, tread or landing there): steepest descent over
    /// the nodes, then pulled taut where the agent walks the straight segment
    /// ([`LayeredNavGrid::segment_clear`]). The first point is the start (snapped to a node
    /// at most `SNAP_CELLS` cells away when it is off the standable cells, the start itself kept
    /// first), the last the goal. `None` when the start has no reachable node near it.
    pub fn path_from(&self, start_xy: [f32; 2], start_z_m: f32) -> Option<Vec<[f32; 3]>> {
        let grid = &*self.grid;
        let s = Vec2::from(start_xy);
        let start_node = grid
            .node_at(s, start_z_m)
            .filter(|&n| self.dist_m[n].is_finite())
            .or_else(|| {
                grid.snap(s, start_z_m, SNAP_CELLS)
                    .filter(|&n| self.dist_m[n].is_finite())
            })?;
        let mut nodes = vec![start_node];
        let mut n = start_node;
        for _ in 0..grid.num_nodes() {
            if n == self.goal_node {
                break;
            }
            let mut best = (self.dist_m[n], None);
            for d in 0..LAYERED_DIRS.len() {
                if let Some(k) = grid.neighbour(n, d) {
                    if self.dist_m[k] < best.0 {
                        best = (self.dist_m[k], Some(k));
                    }
                }
            }
            let Some(k) = best.1 else { break };
            n = k;
            nodes.push(n);
        }
        // raw points with their heights; the start keeps the agent's own height when it is on
        // its node's surface
        let start_z = grid.node_z_m[start_node];
        let mut raw: Vec<(Vec2, f32)> = Vec::with_capacity(nodes.len() + 2);
        raw.push((s, start_z));
        raw.extend(nodes.iter().map(|&k| (grid.node_xy(k), grid.node_z_m[k])));
        raw.push((Vec2::from([self.goal_m[0], self.goal_m[1]]), self.goal_m[2]));
        Some(self.string_pull(&raw))
    }

    /// Greedy line-of-sight shortening on the layered grid: from each kept point jump to the
    /// farthest later point walkable in a straight line before the first that is not, arriving
    /// at that point's own height (so a pulled segment never ends on another layer) and over
    /// nodes of one slope past its first (so vertices stay at the foot and top of each flight
    /// and the 3-D polyline follows the stairs instead of cutting under them).
    fn string_pull(&self, pts: &[(Vec2, f32)]) -> Vec<[f32; 3]> {
        let grid = &*self.grid;
        let mut nodes = Vec::new();
        let mut walk = |a: usize, b: usize| {
            grid.segment_nodes(pts[a].0, pts[a].1, pts[b].0, &mut nodes)
                && (grid.node_z_m[*nodes.last().expect("walkable")] - pts[b].1).abs() < 1e-4
                && nodes[1.min(nodes.len() - 1)..]
                    .windows(2)
                    .all(|w| grid.node_slope[w[0]] == grid.node_slope[w[1]])
        };
        let mut out = vec![pts[0]];
        let mut a = 0;
        while a + 1 < pts.len() {
            let mut best = a + 1;
            for b in a + 2..pts.len() {
                if walk(a, b) {
                    best = b;
                } else {
                    break;
                }
            }
            out.push(pts[best]);
            a = best;
        }
        out.dedup_by(|x, y| x.0 == y.0 && x.1 == y.1);
        if out.len() == 1 {
            out.push(out[0]);
        }
        out.into_iter().map(|(p, z)| [p.x, p.y, z]).collect()
    }
}

/// Fast-marching state over the nodes of a layered grid; `known` is the accepted value.
struct Marcher<'g> {
    grid: &'g LayeredNavGrid,
    known: Vec<f32>,
    trial: Vec<f32>,
    heap: BinaryHeap<Trial>,
}

impl Marcher<'_> {
    fn relax_neighbours(&mut self, k: usize) {
        for d in 0..4 {
            let Some(nk) = self.grid.neighbour(k, d) else { continue };
            if self.known[nk].is_finite() {
                continue;
            }
            let v = self.solve(nk);
            if v < self.trial[nk] {
                self.trial[nk] = v;
                self.heap.push(trial(v, nk));
            }
        }
    }

    /// Upwind term along the axis whose directions are `LAYERED_DIRS[lo]` / `[lo + 1]`: (first
    /// order t1, second-order (alpha, beta) where usable, else (1, t1)); `None` if neither
    /// neighbour is accepted.
    fn axis(&self, k: usize, lo: usize) -> Option<(f32, (f32, f32))> {
        let val = |n: Option<usize>| n.map_or(f32::INFINITY, |n| self.known[n]);
        let (na, nb) = (self.grid.neighbour(k, lo), self.grid.neighbour(k, lo + 1));
        let (a, b) = (val(na), val(nb));
        let (t1, t2) = if a <= b {
            (a, val(na.and_then(|n| self.grid.neighbour(n, lo))))
        } else {
            (b, val(nb.and_then(|n| self.grid.neighbour(n, lo + 1))))
        };
        if !t1.is_finite() {
            return None;
        }
        let second = if t2 <= t1 {
            (2.25, (4.0 * t1 - t2) / 3.0)
        } else {
            (1.0, t1)
        };
        Some((t1, second))
    }

    /// Solve `|∇T| = s` at node `k` from its accepted axis neighbours.
    fn solve(&self, k: usize) -> f32 {
        let h = self.grid.cell_m * self.grid.node_slope[k];
        let h2 = h * h;
        let two = |(ax, bx): (f32, f32), (ay, by): (f32, f32), lo: f32| -> Option<f32> {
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
        match (self.axis(k, 0), self.axis(k, 2)) {
            (Some((tx, sx)), Some((ty, sy))) => {
                let lo = tx.max(ty);
                two(sx, sy, lo)
                    .or_else(|| two((1.0, tx), (1.0, ty), lo))
                    .unwrap_or_else(|| tx.min(ty) + h)
            }
            (Some((_, (a, b))), None) | (None, Some((_, (a, b)))) => b + h / a.sqrt(),
            (None, None) => f32::INFINITY,
        }
    }
}
