//! Policies that plug into the evaluator, and the oracle follower they build on.
#[allow(clippy::module_inception)]
mod policy;
mod shortest_path_follower;

pub use policy::{BuiltinPolicy, Oracle, Policy, PolicyFactory, StepInput};
pub use shortest_path_follower::ShortestPathFollower;
