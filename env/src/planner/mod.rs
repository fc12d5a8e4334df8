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
//!
//! ```
//! use gvln_env::planner::{OccupancyGrid, PlanRequest, Planner, ThetaStar, BLOCKED, FREE};
//! use gvln_sim::robot::PlanarPose;
//!
//! // A 2 m x 1 m room of 0.1 m cells with a wall stub across x = 1.0 .. 1.1 m up to y = 0.7 m.
//! let mut cells = vec![FREE; 20 * 10];
//! for j in 0..7 {
//!     cells[j * 20 + 10] = BLOCKED;
//! }
//! let grid = OccupancyGrid::new(20, 10, 0.1, [0.0, 0.0], cells)?;
//! let req = PlanRequest {
//!     grid: &grid,
//!     start: PlanarPose::new(0.25, 0.25, 0.0),
//!     goal_m: [1.75, 0.25],
//!     unknown_cost: 2.0,
//! };
//! let path = ThetaStar.plan(&req)?.expect("round the stub");
//! assert_eq!((path[0], *path.last().unwrap()), ([0.25, 0.25], [1.75, 0.25]));
//! assert!(path.windows(2).all(|w| grid.segment_clear(w[0], w[1])));
//! assert!(path.iter().any(|p| p[1] >= 0.7), "over the stub's end");
//! # Ok::<(), gvln_env::EnvError>(())
//! ```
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
