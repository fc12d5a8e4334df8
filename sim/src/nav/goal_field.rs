//! [`GoalField`]: the geodesic distance to a goal on a single- or multi-storey scene.

use super::distance_field::DistanceField;
use super::layered_distance_field::LayeredDistanceField;
use super::nav_grid::NavGrid;

/// A goal's distance field: planar ([`DistanceField`] over a [`NavGrid`], single-storey scenes,
/// z ignored) or layered ([`LayeredDistanceField`], multi-storey scenes, z chooses the layer).
/// Metrics and oracles query it through [`GoalField::distance_m`] without caring which.
#[derive(Clone, Debug)]
pub enum GoalField {
    /// One floor at z = 0.
    Planar(DistanceField),
    /// Floors, treads and landings.
    Layered(LayeredDistanceField),
}

impl GoalField {
    /// The goal, world metres (`z` = 0 for a planar field, the goal node's feet height for a
    /// layered one).
    pub fn goal_m(&self) -> [f32; 3] {
        match self {
            GoalField::Planar(f) => {
                let g = f.goal_m();
                [g[0], g[1], 0.0]
            }
            GoalField::Layered(f) => f.goal_m(),
        }
    }

    /// Geodesic distance (metres) from the world point `p = [x, y, feet z]` to the goal; `None`
    /// where the field does not reach `p` (see the two fields' `distance_m`).
    pub fn distance_m(&self, p: [f32; 3]) -> Option<f32> {
        match self {
            GoalField::Planar(f) => f.distance_m([p[0], p[1]]),
            GoalField::Layered(f) => f.distance_m([p[0], p[1]], p[2]),
        }
    }

    /// [`Self::distance_m`], or where that is `None` (a position pushed off the standable cells
    /// by sliding or noise) the distance from the nearest reachable cell: on `grid`'s
    /// component `component` for a planar field, within a few cells at the same height for a
    /// layered one. `None` when nothing reachable is near.
    pub fn distance_snapped_m(&self, p: [f32; 3], grid: &NavGrid, component: Option<u32>) -> Option<f32> {
        self.distance_m(p).or_else(|| match self {
            GoalField::Planar(f) => grid.snap([p[0], p[1]], component).and_then(|s| f.distance_m(s)),
            GoalField::Layered(f) => {
                let g = f.grid();
                let n = g.snap([p[0], p[1]].into(), p[2], 6)?;
                f.node_distance_m(n)
            }
        })
    }
}
