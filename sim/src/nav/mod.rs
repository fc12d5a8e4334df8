//! The navigation grid and geodesics: which cells an upright cylindrical agent can occupy
//! ([`NavGrid`], built from scene geometry alone), geodesic distance fields to a goal by fast
//! marching ([`DistanceField`]) and line-of-sight-smoothed shortest paths. World XY, metres.
//! Multi-storey scenes use the layered grid and field ([`LayeredNavGrid`],
//! [`LayeredDistanceField`]); [`GoalField`] is either kind behind one query.
//!
//! ```
//! use gvln_scenes::{Material, Object, Part, Pattern, Rect, Scene, Shape};
//! use gvln_sim::nav::{path_length_m, DistanceField, NavGrid, NavGridConfig};
//!
//! // A 6 m x 4 m floor with a 2 m wall stub across the middle.
//! let slab = |c: [f32; 3], h: [f32; 3]| Part {
//!     shape: Shape::Box { half_extents_m: h },
//!     center_m: c,
//!     yaw_rad: 0.0,
//!     material: Material::new([200, 200, 200], Pattern::Plain),
//! };
//! let mut scene = Scene::empty("demo", Rect::new([0.0, 0.0], [6.0, 4.0]), 2.5);
//! for (id, cat, collides, part) in [
//!     (1, "floor", false, slab([3.0, 2.0, -0.025], [3.0, 2.0, 0.025])),
//!     (2, "wall", true, slab([3.0, 3.0, 1.25], [0.05, 1.0, 1.25])),
//! ] {
//!     let position_m = part.center_m;
//!     scene.objects.push(Object {
//!         id, category: cat.into(), room: None, position_m, yaw_rad: 0.0, collides, parts: vec![part],
//!     });
//! }
//! let grid = NavGrid::build(&scene, &NavGridConfig::for_agent(0.1, 1.5))?;
//! let field = DistanceField::from_goal(&grid, [5.0, 3.5])?;
//! let d = field.distance_m([1.0, 3.5]).unwrap();
//! assert!(d > 4.0 + 0.1, "the wall forces a detour: {d}");
//! let path = grid.shortest_path([1.0, 3.5], [5.0, 3.5]).unwrap();
//! assert!((path_length_m(&path) - d).abs() < 0.05 * d);
//! # Ok::<(), gvln_sim::SimError>(())
//! ```

mod distance_field;
mod goal_field;
mod layered_distance_field;
mod layered_nav_grid;
mod nav_grid;
mod nav_grid_config;
#[cfg(test)]
mod tests;

pub use distance_field::DistanceField;
pub use goal_field::GoalField;
pub use layered_distance_field::LayeredDistanceField;
pub use layered_nav_grid::{LayeredNavGrid, LAYERED_DIRS};
pub use nav_grid::{path_length_m, NavGrid, NO_COMPONENT};
pub use nav_grid_config::NavGridConfig;
