//! Procedural houses in the spirit of ProcTHOR (CONVENTIONS §5.1): a grid footprint with corner
//! cuts, rooms grown on it (seeds, rectangular then L-shaped growth), a door graph that is a
//! spanning tree over room adjacencies (private rooms prefer hallway / public rooms) plus a few
//! loops between public rooms, walls with door openings and lintels, open-plan kitchen / living /
//! dining connections, and furniture placed against walls and in free space with clearances.
//!
//! Conventions of generated scenes:
//! - Room `id` = index into `Scene::rooms`; door `id` = index into `Scene::doors`.
//! - Instance ids run 1.. in object order: per room a floor and a ceiling, then the walls (one
//!   object per straight wall run, room `None`, two half-thickness leaves painted per side), then
//!   furniture room by room.
//! - Furniture `position_m` is the footprint centre at its base (z = 0 on the floor, the support's
//!   top for things on top of others, the bottom edge for wall features); `yaw_rad` is the
//!   direction its front faces.
//! - Houses have no exterior door: every opening joins two rooms, so an agent cannot walk out.
//! - Door clearance zones (opening width + 0.1 m each side, 0.9 m deep beyond the wall faces on
//!   both sides) hold no furniture; the free floor (agent centres 0.25 m from obstacles, on a 10 cm
//!   raster) stays connected between all doors of each room.

mod floorplan;
mod furnisher;
mod house_generator;
mod house_spec;
mod room_program;
mod stair_hall;

pub use house_generator::HouseGenerator;
pub use house_spec::HouseSpec;
