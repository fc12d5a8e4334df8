//! Policies that plug into the evaluator, and the oracle follower they build on.
mod shortest_path_follower;

pub use shortest_path_follower::ShortestPathFollower;
