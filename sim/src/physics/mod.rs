//! Collision: the scene's static rapier colliders and the agent's shape-cast queries.

mod footprint;
mod physics_world;

pub use footprint::Footprint;
pub use physics_world::{AgentHit, PhysicsWorld};

#[cfg(test)]
pub(crate) mod test_support;
