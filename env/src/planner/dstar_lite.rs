//! [`DStarLite`]: incremental re-planning by D* Lite (S. Koenig, M. Likhachev, "D* Lite", AAAI
//! 2002, Fig. 3 — the basic version with a lazily-updated priority queue), on the same graph and
//! integer costs as the executor's A* ([`crate::executor::grid_astar`]): 8-connected cells, no
//! corner cutting, entering a cell costs 1000 (straight) or 1414 (diagonal) milli-cells times its
//! factor (`unknown_cost` for unknown cells). The search runs backwards from the goal, so when the
//! map changes only the vertices whose outgoing edges changed are repaired, and the start may
//! move (the key modifier `k_m`).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::error::Result;
use crate::planner::grid_astar_planner::cells_to_path;
use crate::planner::{MapUpdate, OccupancyGrid, PlanRequest, Planner, UNKNOWN};

const INF: u64 = u64::MAX / 4;
const NEIGHBOURS: [(i64, i64); 8] = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)];

/// D* Lite with its search state kept between calls (one instance per case).
#[derive(Clone, Debug, Default)]
pub struct DStarLite {
    state: Option<Search>,
    /// The map's extent changed since the last plan: start a new search.
    reset: bool,
    /// Cells reported changed over the instance's life.
    notified_cells: u64,
    /// Expanded vertices over the instance's life (for tests and curiosity).
    expansions: u64,
}

#[derive(Clone, Debug)]
struct Search {
    grid: OccupancyGrid,
    unknown_milli: u32,
    goal: usize,
    last_start: usize,
    km: u64,
    g: Vec<u64>,
    rhs: Vec<u64>,
    /// The key a vertex is queued with (`None`: not in the queue); heap entries that disagree are stale.
    queued: Vec<Option<(u64, u64)>>,
    heap: BinaryHeap<Reverse<(u64, u64, usize)>>,
}

impl Search {
    fn new(grid: OccupancyGrid, unknown_milli: u32, start: usize, goal: usize) -> Search {
        let n = grid.width() * grid.height();
        let mut s = Search {
            grid,
            unknown_milli,
            goal,
            last_start: start,
            km: 0,
            g: vec![INF; n],
            rhs: vec![INF; n],
            queued: vec![None; n],
            heap: BinaryHeap::new(),
        };
        s.rhs[goal] = 0;
        let k = s.key(goal, start);
        s.push(goal, k);
        s
    }

    fn w(&self) -> usize {
        self.grid.width()
    }

    /// Octile distance in milli-cells (1000 / 414 per axis step): consistent for these costs.
    fn h(&self, a: usize, b: usize) -> u64 {
        let w = self.w();
        let dx = (a % w).abs_diff(b % w) as u64;
        let dy = (a / w).abs_diff(b / w) as u64;
        1000 * dx.max(dy) + 414 * dx.min(dy)
    }

    fn key(&self, s: usize, start: usize) -> (u64, u64) {
        let m = self.g[s].min(self.rhs[s]);
        ((m + self.h(start, s) + self.km).min(INF), m)
    }

    fn push(&mut self, s: usize, k: (u64, u64)) {
        self.queued[s] = Some(k);
        self.heap.push(Reverse((k.0, k.1, s)));
    }

    /// Cost of the edge `u -> v` (v an 8-neighbour of u), `INF` if it is not traversable: v must
    /// be passable and, for a diagonal, both cells beside it too (the same rule as the A*).
    fn cost(&self, u: usize, v: usize) -> u64 {
        let w = self.w() as i64;
        let (ui, uj, vi, vj) = ((u as i64) % w, (u as i64) / w, (v as i64) % w, (v as i64) / w);
        let gr = &self.grid;
        if !gr.passable(vi, vj) {
            return INF;
        }
        let diag = ui != vi && uj != vj;
        if diag && !(gr.passable(vi, uj) && gr.passable(ui, vj)) {
            return INF;
        }
        let step: u64 = if diag { 1414 } else { 1000 };
        let unit = if gr.get(vi as usize, vj as usize) == UNKNOWN {
            self.unknown_milli as u64
        } else {
            1000
        };
        step * unit / 1000
    }

    /// The in-grid 8-neighbours of `u` (a fixed array and its length: no allocation).
    fn neighbours(&self, u: usize) -> ([usize; 8], usize) {
        let (w, h) = (self.w() as i64, self.grid.height() as i64);
        let (i, j) = ((u as i64) % w, (u as i64) / w);
        let mut out = [0usize; 8];
        let mut n = 0;
        for (di, dj) in NEIGHBOURS {
            let (a, b) = (i + di, j + dj);
            if a >= 0 && b >= 0 && a < w && b < h {
                out[n] = (b * w + a) as usize;
                n += 1;
            }
        }
        (out, n)
    }

    fn update_vertex(&mut self, u: usize, start: usize) {
        if u != self.goal {
            let mut best = INF;
            let (nb, n) = self.neighbours(u);
            for &v in &nb[..n] {
                let c = self.cost(u, v);
                if c < INF {
                    best = best.min(c + self.g[v]);
                }
            }
            self.rhs[u] = best.min(INF);
        }
        if self.g[u] != self.rhs[u] {
            let k = self.key(u, start);
            self.push(u, k);
        } else {
            self.queued[u] = None;
        }
    }

    /// Pop stale heap entries; the valid top entry's key and vertex.
    fn top(&mut self) -> Option<((u64, u64), usize)> {
        while let Some(&Reverse((k1, k2, s))) = self.heap.peek() {
            if self.queued[s] == Some((k1, k2)) {
                return Some(((k1, k2), s));
            }
            self.heap.pop();
        }
        None
    }

    fn compute(&mut self, start: usize, expansions: &mut u64) {
        while let Some((k_old, u)) = self.top() {
            if !(k_old < self.key(start, start) || self.rhs[start] != self.g[start]) {
                break;
            }
            *expansions += 1;
            let k_new = self.key(u, start);
            if k_old < k_new {
                self.push(u, k_new);
            } else if self.g[u] > self.rhs[u] {
                self.g[u] = self.rhs[u];
                self.queued[u] = None;
                let (nb, n) = self.neighbours(u);
                for &p in &nb[..n] {
                    self.update_vertex(p, start);
                }
            } else {
                self.g[u] = INF;
                self.update_vertex(u, start);
                let (nb, n) = self.neighbours(u);
                for &p in &nb[..n] {
                    self.update_vertex(p, start);
                }
            }
        }
    }

    /// Greedy descent of `c + g` from the start: the optimal path once `compute` has run.
    fn extract(&self, start: usize) -> Option<(Vec<usize>, u64)> {
        if self.g[start] >= INF && start != self.goal {
            return None;
        }
        let mut path = vec![start];
        let mut cur = start;
        let mut total = 0u64;
        for _ in 0..self.g.len() {
            if cur == self.goal {
                return Some((path, total));
            }
            let mut best: Option<(u64, u64, usize)> = None;
            let (nb, n) = self.neighbours(cur);
            for &v in &nb[..n] {
                let c = self.cost(cur, v);
                if c >= INF || self.g[v] >= INF {
                    continue;
                }
                if best.is_none_or(|(b, _, _)| c + self.g[v] < b) {
                    best = Some((c + self.g[v], c, v));
                }
            }
            let (_, c, v) = best?;
            total += c;
            cur = v;
            path.push(v);
        }
        None
    }
}

impl DStarLite {
    /// A planner with no state yet.
    pub fn new() -> Self {
        DStarLite::default()
    }

    /// Vertices expanded so far.
    pub fn expansions(&self) -> u64 {
        self.expansions
    }

    /// Plan on `grid` from cell `start` to cell `goal`, reusing the previous search when the
    /// goal, the cost factor and the grid's geometry are unchanged (only the cells that differ
    /// from the previous grid are repaired). Returns the cell path and its cost in milli-cells
    /// (the executor A*'s units), or `None`.
    pub fn plan_cells(
        &mut self,
        grid: &OccupancyGrid,
        start: (usize, usize),
        goal: (usize, usize),
        unknown_cost: f32,
    ) -> Option<(Vec<(usize, usize)>, u64)> {
        let (w, h) = (grid.width(), grid.height());
        if start.0 >= w || start.1 >= h || goal.0 >= w || goal.1 >= h {
            return None;
        }
        let (s, t) = (start.1 * w + start.0, goal.1 * w + goal.0);
        let unknown_milli = (unknown_cost * 1000.0) as u32;
        let reusable = self
            .state
            .as_ref()
            .is_some_and(|st| st.goal == t && st.unknown_milli == unknown_milli && st.grid.same_geometry(grid));
        if !reusable || self.reset {
            self.state = Some(Search::new(grid.clone(), unknown_milli, s, t));
        } else {
            let st = self.state.as_mut().expect("reusable");
            // The changed cells are recomputed by comparing grids (O(cells), cheaper than any
            // search, and exact even if a caller skipped a notification).
            let changed = grid.changed_cells(&st.grid).expect("same geometry");
            st.km += st.h(st.last_start, s);
            st.last_start = s;
            st.grid = grid.clone();
            let mut touched: Vec<usize> = Vec::new();
            for &x in &changed {
                touched.push(x);
                let (nb, n) = st.neighbours(x);
                touched.extend_from_slice(&nb[..n]);
            }
            touched.sort_unstable();
            touched.dedup();
            for u in touched {
                st.update_vertex(u, s);
            }
        }
        self.reset = false;
        let st = self.state.as_mut().expect("set above");
        st.compute(s, &mut self.expansions);
        let (cells, cost) = st.extract(s)?;
        Some((cells.into_iter().map(|k| (k % w, k / w)).collect(), cost))
    }
}

impl Planner for DStarLite {
    fn plan(&mut self, req: &PlanRequest<'_>) -> Result<Option<Vec<[f32; 2]>>> {
        let g = req.grid;
        let (Some(s), Some(t)) = (g.cell_of(req.start_m()), g.cell_of(req.goal_m)) else {
            return Ok(None);
        };
        Ok(self
            .plan_cells(g, s, t, req.unknown_cost)
            .map(|(cells, _)| cells_to_path(g, &cells, req.start_m(), req.goal_m)))
    }

    fn map_changed(&mut self, update: MapUpdate<'_>) {
        match update {
            MapUpdate::Changed(cells) => self.notified_cells += cells.len() as u64,
            MapUpdate::Reset => self.reset = true,
        }
    }
}
