//! Procedural houses in the spirit of ProcTHOR (CONVENTIONS §5.1): a grid footprint with corner
//! cuts, rooms grown on it, a connected door graph, walls with openings, and furniture placed
//! against walls and in free space with clearances.
//!
//! Houses have no exterior door: every opening joins two rooms, so an agent cannot leave.

mod floorplan;
mod furnisher;
mod house_generator;
mod house_spec;
mod room_program;

pub use house_generator::HouseGenerator;
pub use house_spec::HouseSpec;
