//! [`GeodesicOracle`]: the privileged reference planner — the geodesic shortest path on the TRUE
//! navigation grid (steepest descent of a fast-marching [`DistanceField`] from the goal, pulled
//! taut by line of sight: [`DistanceField::path_from`]). It ignores the agent's map.

use std::sync::Arc;

use gvln_sim::nav::{DistanceField, NavGrid};

use crate::error::Result;
use crate::planner::{CaseInfo, PlanRequest, Planner};

/// How far a start off the true navigable cells (the agent slid along a wall) is snapped back,
/// metres.
const START_SNAP_M: f32 = 0.5;

/// The geodesic oracle of one case (its distance field is built once, from the goal).
#[derive(Clone, Debug)]
pub struct GeodesicOracle {
    grid: Arc<NavGrid>,
    field: Option<DistanceField>,
}

impl GeodesicOracle {
    /// The oracle for `goal_m` on `grid`; a goal off the navigable cells has no field (every plan
    /// then reports no path).
    pub fn new(grid: Arc<NavGrid>, goal_m: [f32; 2]) -> Self {
        let field = DistanceField::from_goal(&grid, goal_m).ok();
        GeodesicOracle { grid, field }
    }

    /// The oracle of a bench case.
    pub fn for_case(case: &CaseInfo) -> Self {
        GeodesicOracle::new(case.true_grid.clone(), case.goal_m)
    }

    /// The geodesic distance (metres) from `xy` to the goal, `None` if unreachable.
    pub fn distance_m(&self, xy: [f32; 2]) -> Option<f32> {
        self.field.as_ref()?.distance_m(xy)
    }

    /// The shortest path from `start_m` (world metres) to the goal, `None` when there is none.
    /// A start in a non-navigable cell is snapped to the nearest navigable cell of the goal's
    /// component within 0.5 m first (the path then starts at `start_m` and goes to it).
    pub fn path(&self, start_m: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        let field = self.field.as_ref()?;
        if self.grid.is_navigable(start_m) {
            return field.path_from(&self.grid, start_m);
        }
        let comp = self.grid.component_of(field.goal_m())?;
        let snapped = self.grid.snap(start_m, Some(comp))?;
        if (snapped[0] - start_m[0]).hypot(snapped[1] - start_m[1]) > START_SNAP_M {
            return None;
        }
        let mut path = field.path_from(&self.grid, snapped)?;
        path.insert(0, start_m);
        Some(path)
    }
}

impl Planner for GeodesicOracle {
    fn plan(&mut self, req: &PlanRequest<'_>) -> Result<Option<Vec<[f32; 2]>>> {
        Ok(self.path(req.start_m()))
    }
}
