//! [`ThetaStar`]: any-angle planning by Basic Theta* (A. Nash, K. Daniel, S. Koenig, A. Felner,
//! "Theta*: Any-Angle Path Planning on Grids", AAAI 2007, Fig. 2), on cell centres of the inflated
//! grid. A node's parent may be any node in line of sight, so paths are not bound to the 8 grid
//! directions.
//!
//! Line of sight is [`OccupancyGrid::segment_cost`]: a segment is visible when every cell it
//! touches (both cells beside a corner it passes through) is not blocked; its cost is its length,
//! each unknown cell's share counted `unknown_cost` times. The heuristic is the straight-line
//! length in cells (admissible: every cost factor is >= 1).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::error::Result;
use crate::planner::{OccupancyGrid, PlanRequest, Planner};

/// Basic Theta* (see the module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct ThetaStar;

const NEIGHBOURS: [(i64, i64); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

impl ThetaStar {
    /// Theta* from cell `start` to cell `goal`: the vertex cells (start first, goal last) and the
    /// path's cost in cell lengths, or `None` when the goal cannot be reached.
    pub fn plan_cells(
        grid: &OccupancyGrid,
        start: (usize, usize),
        goal: (usize, usize),
        unknown_cost: f32,
    ) -> Option<(Vec<(usize, usize)>, f64)> {
        let (w, h) = (grid.width(), grid.height());
        if start.0 >= w || start.1 >= h || goal.0 >= w || goal.1 >= h {
            return None;
        }
        if start != goal && !grid.passable(goal.0 as i64, goal.1 as i64) {
            return None;
        }
        let uc = unknown_cost as f64;
        let idx = |c: (usize, usize)| c.1 * w + c.0;
        let centre = |k: usize| grid.cell_center(k % w, k / w);
        let heur = |k: usize| {
            let (i, j) = ((k % w) as f64, (k / w) as f64);
            (i - goal.0 as f64).hypot(j - goal.1 as f64)
        };
        let n = w * h;
        let mut g = vec![f64::INFINITY; n];
        let mut parent = vec![usize::MAX; n];
        let mut closed = vec![false; n];
        // Keys: f's bits (monotone for f >= 0) then the cell index: total, deterministic order.
        let mut open: BinaryHeap<Reverse<(u64, usize)>> = BinaryHeap::new();
        let s = idx(start);
        let t = idx(goal);
        g[s] = 0.0;
        parent[s] = s;
        open.push(Reverse((heur(s).to_bits(), s)));
        while let Some(Reverse((fbits, k))) = open.pop() {
            if closed[k] || fbits != (g[k] + heur(k)).to_bits() {
                continue;
            }
            if k == t {
                let mut cells = vec![(k % w, k / w)];
                let mut cur = k;
                while parent[cur] != cur {
                    cur = parent[cur];
                    cells.push((cur % w, cur / w));
                }
                cells.reverse();
                return Some((cells, g[k]));
            }
            closed[k] = true;
            let (i, j) = ((k % w) as i64, (k / w) as i64);
            for (di, dj) in NEIGHBOURS {
                let (a, b) = (i + di, j + dj);
                if !grid.passable(a, b) {
                    continue;
                }
                if di != 0 && dj != 0 && !(grid.passable(a, j) && grid.passable(i, b)) {
                    continue;
                }
                let nk = b as usize * w + a as usize;
                if closed[nk] {
                    continue;
                }
                // Path 2: straight from the parent when in sight; else path 1 along the grid edge.
                let p = parent[k];
                let via_parent = grid.segment_cost(centre(p), centre(nk), uc).map(|c| (g[p] + c, p));
                let cand = via_parent.or_else(|| grid.segment_cost(centre(k), centre(nk), uc).map(|c| (g[k] + c, k)));
                if let Some((gc, par)) = cand {
                    if gc < g[nk] {
                        g[nk] = gc;
                        parent[nk] = par;
                        open.push(Reverse(((gc + heur(nk)).to_bits(), nk)));
                    }
                }
            }
        }
        None
    }
}

impl Planner for ThetaStar {
    fn plan(&mut self, req: &PlanRequest<'_>) -> Result<Option<Vec<[f32; 2]>>> {
        let grid = req.grid;
        let (Some(s), Some(t)) = (grid.cell_of(req.start_m()), grid.cell_of(req.goal_m)) else {
            return Ok(None);
        };
        let Some((cells, _)) = ThetaStar::plan_cells(grid, s, t, req.unknown_cost) else {
            return Ok(None);
        };
        let mut path = vec![req.start_m()];
        let verts: Vec<[f32; 2]> = cells.iter().map(|&(i, j)| grid.cell_center(i, j)).collect();
        // The exact start and goal replace their cells' centres where the first / last segment
        // stays clear; otherwise the centre is kept (the segment to it stays inside the cell).
        let interior = &verts[1..verts.len().saturating_sub(1).max(1)];
        match interior.first().or(verts.last()) {
            Some(&next) if verts.len() > 1 && grid.segment_clear(req.start_m(), next) => {}
            _ => path.push(verts[0]),
        }
        path.extend_from_slice(if verts.len() > 1 { interior } else { &[] });
        let last = *path.last().expect("non-empty");
        if !grid.segment_clear(last, req.goal_m) {
            path.push(*verts.last().expect("non-empty"));
        }
        path.push(req.goal_m);
        path.dedup();
        if path.len() == 1 {
            path.push(req.goal_m);
        }
        Ok(Some(path))
    }
}
