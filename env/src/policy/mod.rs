//! Policies that plug into the evaluator (primitive-level [`Policy`] and high-level
//! [`DecisionPolicy`]), the oracle follower and the pixel-goal oracle.
mod http_policy;
mod pixel_oracle;
#[allow(clippy::module_inception)]
mod policy;
mod route_grid;
mod shortest_path_follower;

pub use http_policy::HttpPolicyFactory;
pub(crate) use pixel_oracle::{best_visible_floor_in, floor_label, ground_point_visible};
pub use pixel_oracle::{PixelOracle, PixelOracleConfig, PixelOracleFactory, PixelOraclePolicy};
pub use policy::{
    BuiltinPolicy, DecisionInput, DecisionPolicy, DecisionPolicyFactory, DecisionReply, Oracle, Policy, PolicyFactory,
    StepInput,
};
pub use route_grid::RouteGrid;
pub use shortest_path_follower::ShortestPathFollower;
