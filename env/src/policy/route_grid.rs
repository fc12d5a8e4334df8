//! [`RouteGrid`]: the walkable grid an oracle follows its route on, planar or layered.

use std::sync::Arc;

use gvln_sim::nav::{GoalField, LayeredDistanceField, LayeredNavGrid, NavGrid};

use crate::route::polyline::{point_at, subdivision};

/// The grid the pixel oracle plans, checks and densifies on: the planar [`NavGrid`] of a
/// single-storey house (every point at z = 0) or the [`LayeredNavGrid`] of a multi-storey one
/// (points carry the feet height: floor, tread or landing). Points are world `[x, y, z]`.
#[derive(Clone, Copy, Debug)]
pub enum RouteGrid<'a> {
    /// One floor at z = 0.
    Planar(&'a NavGrid),
    /// Floors, treads and landings.
    Layered(&'a Arc<LayeredNavGrid>),
}

impl<'a> RouteGrid<'a> {
    /// The grid matching `field`: layered when the goal field is layered, else `grid`.
    pub fn for_field(grid: &'a NavGrid, field: &'a GoalField) -> RouteGrid<'a> {
        match field {
            GoalField::Planar(_) => RouteGrid::Planar(grid),
            GoalField::Layered(f) => RouteGrid::Layered(f.grid()),
        }
    }

    /// The feet height where the agent would stand at `xy` coming from height `z_m` (within max
    /// climb of it); `None` where it cannot stand. Planar: 0 on navigable cells.
    pub fn stand_z_m(&self, xy: [f32; 2], z_m: f32) -> Option<f32> {
        match self {
            RouteGrid::Planar(g) => g.is_navigable(xy).then_some(0.0),
            RouteGrid::Layered(g) => g.node_at(xy.into(), z_m).map(|n| g.node_z_m[n]),
        }
    }

    /// Whether the agent can stand at `p` (its z within 5 cm of a standable surface there).
    pub fn is_navigable(&self, p: [f32; 3]) -> bool {
        self.stand_z_m([p[0], p[1]], p[2])
            .is_some_and(|z| (z - p[2]).abs() <= 0.05)
    }

    /// Whether the agent walks the straight segment from `a` to `b` and ends at `b`'s height.
    pub fn segment_clear(&self, a: [f32; 3], b: [f32; 3]) -> bool {
        match self {
            RouteGrid::Planar(g) => g.segment_clear([a[0], a[1]], [b[0], b[1]]),
            RouteGrid::Layered(g) => g
                .segment_clear([a[0], a[1]].into(), a[2], [b[0], b[1]].into())
                .is_some_and(|z| (z - b[2]).abs() <= g.max_climb_m() + 1e-4),
        }
    }

    /// The shortest walkable polyline from `a` to `b` (3-D vertices); `None` when they are not
    /// connected or off the grid.
    pub fn shortest_path(&self, a: [f32; 3], b: [f32; 3]) -> Option<Vec<[f32; 3]>> {
        match self {
            RouteGrid::Planar(g) => g
                .shortest_path([a[0], a[1]], [b[0], b[1]])
                .map(|p| p.into_iter().map(|q| [q[0], q[1], 0.0]).collect()),
            RouteGrid::Layered(g) => LayeredDistanceField::from_goal(Arc::clone(g), [b[0], b[1]], b[2])
                .ok()?
                .path_from([a[0], a[1]], a[2]),
        }
    }

    /// Geodesic distance from `a` to `b`, metres.
    pub fn geodesic_m(&self, a: [f32; 3], b: [f32; 3]) -> Option<f32> {
        match self {
            RouteGrid::Planar(g) => g.geodesic_distance([a[0], a[1]], [b[0], b[1]]),
            RouteGrid::Layered(g) => g.geodesic_m([a[0], a[1]].into(), a[2], [b[0], b[1]].into(), b[2]),
        }
    }

    /// `path` resampled at ≤ `spacing_m` (horizontal) per segment, the heights of the points
    /// from walking each segment as the physics does (treads, not a ramp, on a flight); `None`
    /// when a segment of a layered path is not walkable.
    pub fn densify(&self, path: &[[f32; 3]], spacing_m: f32) -> Option<Vec<[f32; 3]>> {
        let at = subdivision(path, spacing_m);
        let zs = match self {
            RouteGrid::Planar(_) => vec![0.0; at.len()],
            RouteGrid::Layered(g) => g.heights_along(path, &at)?,
        };
        Some(
            at.into_iter()
                .zip(zs)
                .map(|(a, z)| {
                    let p = point_at(path, a);
                    [p[0], p[1], z]
                })
                .collect(),
        )
    }
}
