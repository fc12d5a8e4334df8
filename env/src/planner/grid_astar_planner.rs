//! [`GridAStar`]: the executor's 8-connected A* ([`crate::executor::grid_astar`]) as a bench planner.

use crate::error::Result;
use crate::executor::grid_astar;
use crate::planner::{OccupancyGrid, PlanRequest, Planner, UNKNOWN};

/// The executor's grid A*: 8-connected, no corner cutting, unknown cells `unknown_cost` times
/// dearer, integer milli-cell costs. The path is the cell centres, the first replaced by the start
/// and the last by the goal (both lie in their cells, so no segment leaves the passable cells).
#[derive(Clone, Copy, Debug, Default)]
pub struct GridAStar;

/// Milli-cell multiplier of entering a cell: 1000 free, `unknown_cost * 1000` unknown.
pub(crate) fn unit_milli(grid: &OccupancyGrid, unknown_cost: f32) -> impl Fn(usize, usize) -> u32 + '_ {
    let unknown = (unknown_cost * 1000.0) as u32;
    move |i, j| if grid.get(i, j) == UNKNOWN { unknown } else { 1000 }
}

impl GridAStar {
    /// The optimal 8-connected cell path from cell `start` to cell `goal` and its cost in
    /// milli-cells (1000 per straight free step, 1414 per diagonal one, times `unknown_cost` into
    /// unknown cells), or `None`.
    pub fn plan_cells(
        grid: &OccupancyGrid,
        start: (usize, usize),
        goal: (usize, usize),
        unknown_cost: f32,
    ) -> Option<(Vec<(usize, usize)>, u32)> {
        grid_astar(
            grid.width(),
            grid.height(),
            start,
            goal,
            |i, j| grid.passable(i as i64, j as i64),
            unit_milli(grid, unknown_cost),
        )
    }
}

/// Cell path -> world path with the exact start and goal points at the ends.
pub(crate) fn cells_to_path(
    grid: &OccupancyGrid,
    cells: &[(usize, usize)],
    start_m: [f32; 2],
    goal_m: [f32; 2],
) -> Vec<[f32; 2]> {
    let mut path: Vec<[f32; 2]> = cells.iter().map(|&(i, j)| grid.cell_center(i, j)).collect();
    path[0] = start_m;
    if path.len() == 1 {
        path.push(goal_m);
    } else {
        *path.last_mut().expect("non-empty") = goal_m;
    }
    path
}

impl Planner for GridAStar {
    fn plan(&mut self, req: &PlanRequest<'_>) -> Result<Option<Vec<[f32; 2]>>> {
        let g = req.grid;
        let (Some(s), Some(t)) = (g.cell_of(req.start_m()), g.cell_of(req.goal_m)) else {
            return Ok(None);
        };
        Ok(GridAStar::plan_cells(g, s, t, req.unknown_cost)
            .map(|(cells, _)| cells_to_path(g, &cells, req.start_m(), req.goal_m)))
    }
}
