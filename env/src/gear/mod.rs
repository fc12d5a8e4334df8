//! GEAR (paper §3.5 and appendix): execution-aware goal reward maps, multi-level rewards and
//! group-relative advantages, so sampled outputs can be scored at an anchor without a simulator loop.
mod advantages;
mod anchor;
mod executed_motion;
mod gear_config;
mod gear_set;
mod goal_map;
mod npy_array;
mod point_quality;
mod reward;
mod route_projection;
mod route_projector;
#[cfg(test)]
mod storey_tests;
mod support_surface;

#[cfg(test)]
mod anchor_tests;
#[cfg(test)]
mod gear_set_tests;
#[cfg(test)]
mod live_tests;
#[cfg(test)]
mod tests;

pub use advantages::{advantages, group_weight, kl_proxy, GroupSample};
pub use anchor::{Anchor, AnchorFrame, FRONT_PANEL};
pub use gear_config::GearConfig;
pub use gear_set::{
    GearSet, GearSetFiles, GearSetRecord, GearSetSummary, GearSetWriter, GoldCellRecord, PoseRecord, GEAR_SET_FORMAT,
    GEAR_SET_VERSION,
};
pub use goal_map::{GoalCell, GoalMap, MAP_H, MAP_W};
pub use point_quality::{kappa, q_formula, score_point, v_score, PointGeometry, PointScore};
pub use reward::{
    action_matches, action_reward, action_reward_with, in_outer_quarter, rho_cross, score_decision, score_output,
    states_incomplete, task_reward, RewardAnchor, RewardBreakdown,
};
pub use route_projection::{geodesic_route_m, project_on_route};
pub use route_projector::RouteProjector;
pub use support_surface::{SupportParams, SupportSurface};
