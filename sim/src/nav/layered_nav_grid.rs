//! [`LayeredNavGrid`]: the 2.5-D navigable grid of a multi-storey scene.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use gvln_scenes::Scene;

use crate::error::{Result, SimError};
use crate::math::Vec2;
use crate::physics::StoreySupport;
use crate::robot::AgentConfig;

/// A navigable grid with one layer per support height: a node is a grid cell together with a
/// height the agent's feet can stand at there (a floor, a tread, a landing), free of obstacles
/// for the agent's band at that height ([`StoreySupport`], the rule the physics moves by). Two
/// nodes of 8-neighbouring cells are joined when the agent steps from one to the other
/// ([`StoreySupport::step_height`]: a riser within max climb, no drop deeper than it), so stair
/// cells connect the floors and geodesics cross storeys.
///
/// Edge cost is the horizontal cell distance, multiplied on a flight by its slope factor
/// `hypot(run, height) / run` (the length along the stairs' walking line); single-storey scenes
/// keep [`crate::nav::NavGrid`], which this type does not change.
#[derive(Clone, Debug)]
pub struct LayeredNavGrid {
    /// Cell size, metres.
    pub cell_m: f32,
    /// World xy of cell (0, 0)'s minimum corner, metres.
    pub origin: Vec2,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Node heights (feet), metres; nodes of cell `c` are `cell_nodes[c]..cell_nodes[c + 1]`.
    pub node_z_m: Vec<f32>,
    /// Cell of each node.
    pub node_cell: Vec<u32>,
    /// Prefix offsets of each cell's nodes in `node_z_m` (length `nx * ny + 1`).
    pub cell_nodes: Vec<u32>,
    /// Slope factor of each node's cell (1 off the stairs).
    pub node_slope: Vec<f32>,
    /// Neighbour node of each node in the 8 directions of [`LAYERED_DIRS`] ([`NO_NODE`] where
    /// the agent cannot step), computed once at build: every search reads it.
    edges: Vec<[u32; 8]>,
    support: StoreySupport,
}

/// The 8 neighbour directions `(di, dj)` of [`LayeredNavGrid::neighbour`], axis ones first
/// (`-x, +x, -y, +y`, then the diagonals).
pub const LAYERED_DIRS: [(isize, isize); 8] = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1)];

/// "No neighbour" in the edge table.
const NO_NODE: u32 = u32::MAX;

#[derive(Copy, Clone, PartialEq)]
struct Entry(f32, u32);
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        // min-heap on distance, ties by node index (deterministic)
        o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl LayeredNavGrid {
    /// Build the grid of a multi-storey `scene` for `agent` with square cells of `cell_m`
    /// metres over the scene bounds. Errors on a single-storey scene (use
    /// [`crate::nav::NavGrid`]), a bad config, or a non-positive cell size.
    pub fn build(scene: &Scene, agent: &AgentConfig, cell_m: f32) -> Result<Self> {
        agent.validate()?;
        scene.validate()?;
        if !scene.is_multi_storey() {
            return Err(SimError::config(
                "scene.storeys",
                "a layered grid needs a multi-storey scene; single-storey scenes use NavGrid",
            ));
        }
        if !(cell_m.is_finite() && cell_m > 0.0) {
            return Err(SimError::config(
                "cell_m",
                format!("must be finite and > 0, found {cell_m}"),
            ));
        }
        let support = StoreySupport::new(scene, agent)?;
        let b = scene.bounds_m;
        let origin = Vec2::new(b.min_m[0], b.min_m[1]);
        let nx = (b.width_m() / cell_m).ceil() as usize;
        let ny = (b.depth_m() / cell_m).ceil() as usize;
        let mut node_z_m = Vec::new();
        let mut node_cell = Vec::new();
        let mut node_slope = Vec::new();
        let mut cell_nodes = Vec::with_capacity(nx * ny + 1);
        let mut tops: Vec<f32> = Vec::new();
        for c in 0..nx * ny {
            cell_nodes.push(node_z_m.len() as u32);
            let p = origin + Vec2::new(((c % nx) as f32 + 0.5) * cell_m, ((c / nx) as f32 + 0.5) * cell_m);
            tops.clear();
            tops.extend(
                support
                    .supports
                    .iter()
                    .filter(|(f, _)| f.distance_and_normal(p).0 <= 0.0)
                    .map(|(_, t)| *t),
            );
            tops.sort_by(f32::total_cmp);
            tops.dedup();
            let slope = scene
                .stairs
                .iter()
                .flat_map(|s| s.flights.iter())
                .find(|f| f.surface_z_m([p.x, p.y]).is_some())
                .map_or(1.0, |f| f.slope_length_m() / f.run_m());
            for &h in &tops {
                // a standing height: the surface reached from itself, with the band free
                if support.support_z(p, h) == Some(h) && support.agent_overlapping(p, h).is_none() {
                    node_z_m.push(h);
                    node_cell.push(c as u32);
                    node_slope.push(slope);
                }
            }
        }
        cell_nodes.push(node_z_m.len() as u32);
        let mut grid = LayeredNavGrid {
            cell_m,
            origin,
            nx,
            ny,
            node_z_m,
            node_cell,
            cell_nodes,
            node_slope,
            edges: Vec::new(),
            support,
        };
        grid.edges = (0..grid.num_nodes()).map(|n| grid.compute_edges(n)).collect();
        Ok(grid)
    }

    /// The neighbour node of `n` in each of the [`LAYERED_DIRS`], by the physics' step rule.
    fn compute_edges(&self, n: usize) -> [u32; 8] {
        let mut out = [NO_NODE; 8];
        let c = self.node_cell[n] as usize;
        let (i, j) = ((c % self.nx) as isize, (c / self.nx) as isize);
        let z = self.node_z_m[n];
        for (d, (di, dj)) in LAYERED_DIRS.into_iter().enumerate() {
            let (a, b) = (i + di, j + dj);
            if a < 0 || b < 0 || a >= self.nx as isize || b >= self.ny as isize {
                continue;
            }
            let m = a as usize + b as usize * self.nx;
            let p = self.origin + Vec2::new((a as f32 + 0.5) * self.cell_m, (b as f32 + 0.5) * self.cell_m);
            let Some(h) = self.support.step_height(p, z) else {
                continue;
            };
            let found = (self.cell_nodes[m] as usize..self.cell_nodes[m + 1] as usize).find(|&k| self.node_z_m[k] == h);
            if let Some(k) = found {
                out[d] = k as u32;
            }
        }
        out
    }

    /// The neighbour of node `n` in direction `LAYERED_DIRS[dir]`, if the agent steps there.
    pub fn neighbour(&self, n: usize, dir: usize) -> Option<usize> {
        let k = self.edges[n][dir];
        (k != NO_NODE).then_some(k as usize)
    }

    /// Highest step the agent climbs (and deepest it steps down), metres.
    pub fn max_climb_m(&self) -> f32 {
        self.support.max_climb_m
    }

    /// Index `i + j * nx` of the cell holding world `xy`, `None` off the grid.
    pub fn cell_of(&self, xy: Vec2) -> Option<usize> {
        let q = (xy - self.origin) / self.cell_m;
        if !(q.x >= 0.0 && q.y >= 0.0 && (q.x as usize) < self.nx && (q.y as usize) < self.ny) {
            return None;
        }
        Some(q.x as usize + q.y as usize * self.nx)
    }

    /// The nodes of cell `c`.
    pub fn cell_node_range(&self, c: usize) -> std::ops::Range<usize> {
        self.cell_nodes[c] as usize..self.cell_nodes[c + 1] as usize
    }

    /// The node an agent with feet at `z` reaches by stepping into cell `c`: the highest node at
    /// most max climb above `z`, if it is not more than max climb below it (the step rule of
    /// [`StoreySupport::step_height`] over standable heights).
    pub fn step_node(&self, c: usize, z: f32) -> Option<usize> {
        let climb = self.support.max_climb_m + 1e-4;
        self.cell_node_range(c)
            .rev()
            .find(|&k| self.node_z_m[k] <= z + climb)
            .filter(|&k| self.node_z_m[k] >= z - climb)
    }

    /// Whether the agent walks the straight segment from `a` (feet at node height `za`) to `b`
    /// staying on standable nodes, stepping as the physics does: samples every quarter cell,
    /// each must be in a cell with a node reachable from the previous one's height. Returns the
    /// feet height at `b`, `None` when the segment is not walkable.
    pub fn segment_clear(&self, a: Vec2, za: f32, b: Vec2) -> Option<f32> {
        let mut nodes = Vec::new();
        self.segment_nodes(a, za, b, &mut nodes)
            .then(|| self.node_z_m[*nodes.last().expect("a walkable segment has its start node")])
    }

    /// The nodes the agent stands on walking the straight segment from `a` (feet at `za`) to
    /// `b`, in order, each once (see [`Self::segment_clear`]); returns whether it is walkable
    /// (`out` then ends with `b`'s node).
    pub fn segment_nodes(&self, a: Vec2, za: f32, b: Vec2, out: &mut Vec<usize>) -> bool {
        out.clear();
        let Some(mut c) = self.cell_of(a) else { return false };
        let Some(mut n) = self.step_node(c, za) else {
            return false;
        };
        out.push(n);
        let len = (b - a).length();
        let steps = (len / (0.25 * self.cell_m)).ceil().max(1.0) as usize;
        for k in 1..=steps {
            let p = a + (b - a) * (k as f32 / steps as f32);
            let Some(cp) = self.cell_of(p) else { return false };
            if cp != c {
                let Some(m) = self.step_node(cp, self.node_z_m[n]) else {
                    return false;
                };
                (c, n) = (cp, m);
                out.push(n);
            }
        }
        true
    }

    /// Feet heights along the polyline `path` (3-D points, z = feet height at each vertex, as
    /// [`crate::nav::LayeredDistanceField::path_from`] returns) at the points `at` of it, given
    /// as `(segment index, fraction along it in [0, 1])`: each segment is walked once as
    /// [`Self::segment_clear`] does and a point takes the height of the walk's sample nearest
    /// it. `None` when a segment is not walkable from its first vertex's height.
    pub fn heights_along(&self, path: &[[f32; 3]], at: &[(usize, f32)]) -> Option<Vec<f32>> {
        let mut profiles: Vec<Option<Vec<f32>>> = vec![None; path.len().saturating_sub(1)];
        let mut out = Vec::with_capacity(at.len());
        for &(k, t) in at {
            if k + 1 >= path.len() {
                // the last vertex itself
                out.push(path.last()?[2]);
                continue;
            }
            if profiles[k].is_none() {
                let (a, b) = (path[k], path[k + 1]);
                profiles[k] = Some(self.segment_profile(Vec2::new(a[0], a[1]), a[2], Vec2::new(b[0], b[1]))?);
            }
            let prof = profiles[k].as_ref().expect("just filled");
            let i = (t.clamp(0.0, 1.0) * (prof.len() - 1) as f32).round() as usize;
            out.push(prof[i]);
        }
        Some(out)
    }

    /// The feet height at every sample of the walk of [`Self::segment_clear`] (the start's
    /// first), `None` when the segment is not walkable.
    fn segment_profile(&self, a: Vec2, za: f32, b: Vec2) -> Option<Vec<f32>> {
        let mut c = self.cell_of(a)?;
        let mut z = self.node_z_m[self.step_node(c, za)?];
        let len = (b - a).length();
        let steps = (len / (0.25 * self.cell_m)).ceil().max(1.0) as usize;
        let mut out = Vec::with_capacity(steps + 1);
        out.push(z);
        for k in 1..=steps {
            let p = a + (b - a) * (k as f32 / steps as f32);
            let cp = self.cell_of(p)?;
            if cp != c {
                z = self.node_z_m[self.step_node(cp, z)?];
                c = cp;
            }
            out.push(z);
        }
        Some(out)
    }

    /// The node nearest `xy` (by cell-centre distance, within `max_cells` cells) whose height is
    /// within max climb of `z`: where an agent pushed off the standable cells (sliding along a
    /// wall) steers from. `None` when there is none that close.
    pub fn snap(&self, xy: Vec2, z: f32, max_cells: usize) -> Option<usize> {
        if let Some(n) = self.node_at(xy, z) {
            return Some(n);
        }
        let q = (xy - self.origin) / self.cell_m;
        let (ci, cj) = (q.x.floor() as isize, q.y.floor() as isize);
        let r = max_cells as isize;
        let mut best: Option<(f32, usize)> = None;
        for j in cj - r..=cj + r {
            for i in ci - r..=ci + r {
                if i < 0 || j < 0 || i >= self.nx as isize || j >= self.ny as isize {
                    continue;
                }
                let c = i as usize + j as usize * self.nx;
                for k in self.cell_node_range(c) {
                    if (self.node_z_m[k] - z).abs() > self.support.max_climb_m + 1e-4 {
                        continue;
                    }
                    let d = (self.node_xy(k) - xy).length();
                    if best.is_none_or(|(bd, bk)| d < bd || (d == bd && k < bk)) {
                        best = Some((d, k));
                    }
                }
            }
        }
        best.map(|(_, k)| k)
    }

    /// Connected component label of every node (labels `0..`, by increasing first node index)
    /// and the number of nodes of each component.
    pub fn components(&self) -> (Vec<u32>, Vec<usize>) {
        let mut label = vec![u32::MAX; self.num_nodes()];
        let mut sizes = Vec::new();
        let mut stack = Vec::new();
        for s in 0..self.num_nodes() {
            if label[s] != u32::MAX {
                continue;
            }
            let l = sizes.len() as u32;
            let mut size = 0;
            label[s] = l;
            stack.push(s);
            while let Some(n) = stack.pop() {
                size += 1;
                for &k in &self.edges[n] {
                    if k != NO_NODE && label[k as usize] == u32::MAX {
                        label[k as usize] = l;
                        stack.push(k as usize);
                    }
                }
            }
            sizes.push(size);
        }
        (label, sizes)
    }

    /// Number of nodes.
    pub fn num_nodes(&self) -> usize {
        self.node_z_m.len()
    }

    /// World xy of a node's cell centre.
    pub fn node_xy(&self, n: usize) -> Vec2 {
        let c = self.node_cell[n] as usize;
        self.origin
            + Vec2::new(
                ((c % self.nx) as f32 + 0.5) * self.cell_m,
                ((c / self.nx) as f32 + 0.5) * self.cell_m,
            )
    }

    /// The node at world `(xy, z)`: in the cell holding `xy`, the node whose height is nearest
    /// `z` and within max climb of it; `None` off the grid or where the agent cannot stand.
    pub fn node_at(&self, xy: Vec2, z: f32) -> Option<usize> {
        let c = self.cell_of(xy)?;
        (self.cell_nodes[c] as usize..self.cell_nodes[c + 1] as usize)
            .filter(|&n| (self.node_z_m[n] - z).abs() <= self.support.max_climb_m + 1e-4)
            .min_by(|&a, &b| (self.node_z_m[a] - z).abs().total_cmp(&(self.node_z_m[b] - z).abs()))
    }

    /// Neighbours of node `n` with their edge costs, metres.
    fn neighbours(&self, n: usize, out: &mut Vec<(usize, f32)>) {
        out.clear();
        for (d, (di, dj)) in LAYERED_DIRS.into_iter().enumerate() {
            let Some(k) = self.neighbour(n, d) else { continue };
            let d = if di != 0 && dj != 0 {
                std::f32::consts::SQRT_2
            } else {
                1.0
            } * self.cell_m;
            let slope = 0.5 * (self.node_slope[n] + self.node_slope[k]);
            out.push((k, d * slope));
        }
    }

    /// Geodesic distance from node `from` to every node (Dijkstra), metres; `f32::INFINITY`
    /// where unreachable.
    pub fn distances_from(&self, from: usize) -> Vec<f32> {
        let mut dist = vec![f32::INFINITY; self.num_nodes()];
        let mut heap = BinaryHeap::new();
        let mut nb = Vec::new();
        dist[from] = 0.0;
        heap.push(Entry(0.0, from as u32));
        while let Some(Entry(d, n)) = heap.pop() {
            let n = n as usize;
            if d > dist[n] {
                continue;
            }
            self.neighbours(n, &mut nb);
            for &(k, w) in &nb {
                let nd = d + w;
                if nd < dist[k] {
                    dist[k] = nd;
                    heap.push(Entry(nd, k as u32));
                }
            }
        }
        dist
    }

    /// Geodesic distance between world points `(a, za)` and `(b, zb)` (feet heights), metres,
    /// measured between their nodes; `None` when either is not on the grid or they are not
    /// connected.
    pub fn geodesic_m(&self, a: Vec2, za: f32, b: Vec2, zb: f32) -> Option<f32> {
        let (na, nb) = (self.node_at(a, za)?, self.node_at(b, zb)?);
        let d = self.distances_from(na)[nb];
        d.is_finite().then_some(d)
    }
}
