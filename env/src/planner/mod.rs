//! The planner test bench (issue 9): a [`Planner`] plugs in, the houses, sensing and scoring are
//! ours. A planner plans from the agent's (estimated) pose to a goal point on the
//! [`OccupancyGrid`] the agent has built from its own depth so far (the executor's
//! [`crate::executor::LocalMap`], obstacles inflated by the agent radius plus a margin), and is
//! asked again when new depth blocks its path; incremental planners hear about every map change
//! ([`MapUpdate`]).
//!
//! [`PlannerBench`] runs planners on N generated houses x M seeded start/goal pairs
//! ([`BenchCase`], [`Difficulty`]) with the real physics and depth rendered every step (optionally
//! D435 depth noise and odometry drift: [`BenchConfig`]) and scores them ([`BenchReport`]).
//!
//! Built-ins ([`BuiltinPlanner`]): the executor's grid A* ([`GridAStar`]), any-angle Basic Theta*
//! ([`ThetaStar`]), incremental D* Lite ([`DStarLite`]) and the privileged geodesic oracle on the
//! true grid ([`GeodesicOracle`], the reference).
mod bench_case;
mod bench_config;
mod bench_report;
mod builtin_planner;
mod dstar_lite;
mod geodesic_oracle;
mod grid_astar_planner;
mod occupancy_grid;
#[allow(clippy::module_inception)]
mod planner;
mod planner_bench;
#[cfg(test)]
mod tests;
mod theta_star;

pub use bench_case::{doors_crossed, sample_cases, BenchCase, Difficulty};
pub use bench_config::BenchConfig;
pub use bench_report::{BenchReport, PlanTiming, PlannerSummary, RunOutcome, RunRecord};
pub use builtin_planner::BuiltinPlanner;
pub use dstar_lite::DStarLite;
pub use geodesic_oracle::GeodesicOracle;
pub use grid_astar_planner::GridAStar;
pub use occupancy_grid::{OccupancyGrid, BLOCKED, FREE, UNKNOWN};
pub use planner::{CaseInfo, MapUpdate, PlanRequest, Planner, PlannerFactory};
pub use planner_bench::{BenchHouse, PlannerBench};
pub use theta_star::ThetaStar;
