//! [`Planner`]: the plug-in interface of the planner bench, and [`PlannerFactory`], which makes
//! one planner per bench case (planners keep per-case state: D* Lite's search tree).

use std::sync::Arc;

use gvln_sim::nav::NavGrid;
use gvln_sim::robot::PlanarPose;

use crate::error::Result;
use crate::planner::OccupancyGrid;

/// One planning query.
#[derive(Clone, Copy, Debug)]
pub struct PlanRequest<'a> {
    /// The agent's map so far, obstacles inflated (see [`OccupancyGrid::from_local_map`]).
    pub grid: &'a OccupancyGrid,
    /// The agent's (estimated) pose, world frame.
    pub start: PlanarPose,
    /// The goal point, world xy metres.
    pub goal_m: [f32; 2],
    /// Cost factor of crossing an unknown cell relative to a free one (>= 1).
    pub unknown_cost: f32,
}

impl PlanRequest<'_> {
    /// The start position, world xy metres.
    pub fn start_m(&self) -> [f32; 2] {
        [self.start.x_m, self.start.y_m]
    }
}

/// What changed in the map since the previous notification.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapUpdate<'a> {
    /// The grid kept its extent; these cell indices (`j * width + i`) changed value.
    Changed(&'a [usize]),
    /// The grid's extent changed (the map grew): start over.
    Reset,
}

/// A path planner. The bench calls [`Planner::map_changed`] after every map update and
/// [`Planner::plan`] whenever it needs a (new) path: at the start, when new depth puts a blocked
/// cell on the current path, after a collision, and when the path is used up short of the goal.
pub trait Planner: Send {
    /// A path from `req.start` to `req.goal_m` as world points (metres), first point the start,
    /// last point the goal (or the point the planner can get closest to); `Ok(None)` when there is
    /// no path. Errors only for a broken planner (a Python planner's exception or bad return).
    fn plan(&mut self, req: &PlanRequest<'_>) -> Result<Option<Vec<[f32; 2]>>>;

    /// The map changed (incremental planners update their state; the default ignores it).
    fn map_changed(&mut self, _update: MapUpdate<'_>) {}
}

/// What a factory knows about the case a planner is made for.
#[derive(Clone, Debug)]
pub struct CaseInfo {
    /// The true navigation grid of the house (privileged: only the oracle may read it).
    pub true_grid: Arc<NavGrid>,
    /// The goal point, world xy metres.
    pub goal_m: [f32; 2],
    /// The case's seed (for randomized planners).
    pub seed: u64,
}

/// Makes a fresh [`Planner`] per case; shared by the bench's worker threads.
pub trait PlannerFactory: Sync {
    /// The planner's name in tables and JSON.
    fn name(&self) -> String;
    /// A planner for one case.
    fn make(&self, case: &CaseInfo) -> Result<Box<dyn Planner>>;
    /// Whether the planner plans on the true grid rather than the agent's map (its path may then
    /// leave the map's extent; it is only checked for finite points). Default false.
    fn privileged(&self) -> bool {
        false
    }
}
