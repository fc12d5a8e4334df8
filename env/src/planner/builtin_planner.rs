//! [`BuiltinPlanner`]: the bench's built-in planners by name, as a [`PlannerFactory`].

use serde::{Deserialize, Serialize};

use crate::error::{EnvError, Result};
use crate::planner::{CaseInfo, DStarLite, GeodesicOracle, GridAStar, Planner, PlannerFactory, ThetaStar};

/// A built-in planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BuiltinPlanner {
    /// The executor's 8-connected grid A* ([`GridAStar`]).
    Astar,
    /// Basic Theta*, any-angle ([`ThetaStar`]).
    ThetaStar,
    /// Incremental D* Lite ([`DStarLite`]).
    DstarLite,
    /// The privileged geodesic shortest path on the true grid ([`GeodesicOracle`]).
    Oracle,
}

impl BuiltinPlanner {
    /// Every built-in, in table order.
    pub const ALL: [BuiltinPlanner; 4] = [
        BuiltinPlanner::Astar,
        BuiltinPlanner::ThetaStar,
        BuiltinPlanner::DstarLite,
        BuiltinPlanner::Oracle,
    ];

    /// The planner's name: `astar`, `theta_star`, `dstar_lite`, `oracle`.
    pub fn name(self) -> &'static str {
        match self {
            BuiltinPlanner::Astar => "astar",
            BuiltinPlanner::ThetaStar => "theta_star",
            BuiltinPlanner::DstarLite => "dstar_lite",
            BuiltinPlanner::Oracle => "oracle",
        }
    }

    /// Parse a name; the error lists the valid ones.
    pub fn parse(name: &str) -> Result<Self> {
        BuiltinPlanner::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| EnvError::Config {
                field: "planner".into(),
                reason: format!("unknown planner {name:?}; expected one of astar, theta_star, dstar_lite, oracle"),
            })
    }
}

impl PlannerFactory for BuiltinPlanner {
    fn name(&self) -> String {
        BuiltinPlanner::name(*self).to_string()
    }

    fn make(&self, case: &CaseInfo) -> Result<Box<dyn Planner>> {
        Ok(match self {
            BuiltinPlanner::Astar => Box::new(GridAStar),
            BuiltinPlanner::ThetaStar => Box::new(ThetaStar),
            BuiltinPlanner::DstarLite => Box::new(DStarLite::new()),
            BuiltinPlanner::Oracle => Box::new(GeodesicOracle::for_case(case)),
        })
    }

    fn privileged(&self) -> bool {
        *self == BuiltinPlanner::Oracle
    }
}
