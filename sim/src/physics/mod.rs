//! Collision: the scene's static rapier colliders and the agent's shape-cast queries.

mod band_clip;
mod footprint;
mod physics_world;
mod solid_slice;
mod storey_support;

pub use band_clip::band_footprints;
pub use footprint::Footprint;
pub use physics_world::{AgentHit, PhysicsWorld};
pub use solid_slice::{is_closed, SolidSlice};
pub use storey_support::StoreySupport;

#[cfg(test)]
pub(crate) mod test_support;
