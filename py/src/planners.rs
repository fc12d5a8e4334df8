//! `gvln._core.bench_planners`: the planner bench of `gvln planners` with built-in planners and
//! planners written in Python.
//!
//! A Python planner is a callable `fn(grid, info, start, goal) -> path | None`: `grid` is the
//! agent's inflated occupancy map as a `uint8` array `[H, W]` (`grid[j, i]` is the cell whose
//! centre is `origin_m + (i + 0.5, j + 0.5) * cell_m`; 0 free, 1 unknown, 2 blocked), `info` a dict
//! (`cell_m`, `origin_m`, `width`, `height`, `free`, `unknown`, `blocked`, `unknown_cost`,
//! `start_yaw_rad`), `start` and `goal` `float64` arrays `[2]` (world metres); it returns an
//! `[N, 2]` array of world points (or `None`: no path). The GIL is taken only for the call.

use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use gvln_env::executor::{ExecutorConfig, PoseSource};
use gvln_env::planner::{
    BenchConfig, BuiltinPlanner, CaseInfo, PlanRequest, Planner, PlannerBench, PlannerFactory, BLOCKED, FREE, UNKNOWN,
};
use gvln_env::task::Split;
use gvln_env::EnvError;
use gvln_sim::robot::AgentConfig;
use gvln_sim::sensor::DepthNoise;

use crate::engine::enter_engine;
use crate::errors::{err, Kind};

/// A planner calling back into Python.
struct PyPlannerFactory {
    name: String,
    callable: Py<PyAny>,
    /// The first exception the callable raised, re-raised after the run.
    error: Arc<Mutex<Option<PyErr>>>,
}

struct PyPlanner {
    name: String,
    callable: Py<PyAny>,
    error: Arc<Mutex<Option<PyErr>>>,
}

impl PlannerFactory for PyPlannerFactory {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn make(&self, _case: &CaseInfo) -> gvln_env::Result<Box<dyn Planner>> {
        let callable = Python::attach(|py| self.callable.clone_ref(py));
        Ok(Box::new(PyPlanner {
            name: self.name.clone(),
            callable,
            error: self.error.clone(),
        }))
    }
}

/// What the callable's return became.
enum Returned {
    NoPath,
    Path(Vec<[f32; 2]>),
    /// A return of the wrong shape or type: the message.
    Bad(String),
}

impl Planner for PyPlanner {
    fn plan(&mut self, req: &PlanRequest<'_>) -> gvln_env::Result<Option<Vec<[f32; 2]>>> {
        let g = req.grid;
        let result = Python::attach(|py| -> PyResult<Returned> {
            let grid = PyArray1::from_slice(py, g.cells()).reshape([g.height(), g.width()])?;
            let info = PyDict::new(py);
            info.set_item("cell_m", g.cell_m() as f64)?;
            info.set_item("origin_m", (g.origin_m()[0] as f64, g.origin_m()[1] as f64))?;
            info.set_item("width", g.width())?;
            info.set_item("height", g.height())?;
            info.set_item("free", FREE)?;
            info.set_item("unknown", UNKNOWN)?;
            info.set_item("blocked", BLOCKED)?;
            info.set_item("unknown_cost", req.unknown_cost as f64)?;
            info.set_item("start_yaw_rad", req.start.yaw_rad as f64)?;
            let s = req.start_m();
            let start = PyArray1::from_slice(py, &[s[0] as f64, s[1] as f64]);
            let goal = PyArray1::from_slice(py, &[req.goal_m[0] as f64, req.goal_m[1] as f64]);
            let out = self.callable.bind(py).call1((grid, info, start, goal))?;
            if out.is_none() {
                return Ok(Returned::NoPath);
            }
            let np = py.import("numpy")?;
            let arr = match np.call_method1("asarray", (&out, "float64")) {
                Ok(a) => a,
                Err(_) => {
                    return Ok(Returned::Bad(format!(
                        "a {} that is not convertible to a float array",
                        out.get_type().name()?
                    )))
                }
            };
            let Ok(arr) = arr.cast_into::<numpy::PyArrayDyn<f64>>() else {
                return Ok(Returned::Bad("an object numpy cannot turn into an array".into()));
            };
            let shape = arr.shape().to_vec();
            if shape.len() != 2 || shape[1] != 2 || shape[0] == 0 {
                return Ok(Returned::Bad(format!("an array of shape {shape:?}")));
            }
            let v = arr.to_vec()?;
            Ok(Returned::Path(
                v.chunks_exact(2).map(|c| [c[0] as f32, c[1] as f32]).collect(),
            ))
        });
        match result {
            Ok(Returned::NoPath) => Ok(None),
            Ok(Returned::Path(p)) => Ok(Some(p)),
            Ok(Returned::Bad(what)) => Err(EnvError::Invalid(format!(
                "planner {:?} returned {what}; expected None or an [N, 2] array of world points (metres), N >= 1",
                self.name
            ))),
            Err(e) => {
                let msg = e.to_string();
                let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
                slot.get_or_insert(e);
                Err(EnvError::Invalid(format!("planner {:?} raised {msg}", self.name)))
            }
        }
    }
}

/// Run the planner bench: `planners` maps a name to a built-in planner's name (`astar`,
/// `theta_star`, `dstar_lite`, `oracle`) or a Python callable (see the module docs). Returns the
/// report JSON of `gvln planners --json`.
#[pyfunction]
#[pyo3(signature = (planners, *, houses = 2, pairs = 3, seed = 0, split = "val_unseen", task = "r2r_ce",
                    rig = "groundingvln", depth_noise = "none", pose = "gt", max_steps = 500, num_threads = 0))]
#[allow(clippy::too_many_arguments)]
pub fn bench_planners(
    py: Python<'_>,
    planners: &Bound<'_, PyDict>,
    houses: usize,
    pairs: usize,
    seed: u64,
    split: &str,
    task: &str,
    rig: &str,
    depth_noise: &str,
    pose: &str,
    max_steps: usize,
    num_threads: usize,
) -> PyResult<String> {
    let error = Arc::new(Mutex::new(None));
    let mut factories: Vec<Box<dyn PlannerFactory + Send>> = Vec::new();
    for (k, v) in planners.iter() {
        let name: String = k
            .extract()
            .map_err(|_| err(py, Kind::Config, "planner names (dict keys) must be strings"))?;
        if let Ok(builtin) = v.extract::<String>() {
            let p = BuiltinPlanner::parse(&builtin).map_err(|e| crate::errors::map_env_error(py, e))?;
            factories.push(Box::new(Renamed { name, inner: p }));
        } else if v.is_callable() {
            factories.push(Box::new(PyPlannerFactory {
                name,
                callable: v.unbind(),
                error: error.clone(),
            }));
        } else {
            return Err(err(
                py,
                Kind::Config,
                format!(
                    "planner {name:?} must be a built-in name (astar, theta_star, dstar_lite, oracle) or a callable, got {}",
                    v.get_type().name()?
                ),
            ));
        }
    }
    let (split, task, rig, depth_noise, pose) = (
        split.to_string(),
        task.to_string(),
        rig.to_string(),
        depth_noise.to_string(),
        pose.to_string(),
    );
    let out = enter_engine(py, move || -> gvln_env::Result<String> {
        let cfg = BenchConfig {
            houses,
            pairs,
            seed,
            split: Split::parse(&split)?,
            agent: AgentConfig::preset(&task)?,
            rig,
            depth_noise: DepthNoise::preset(&depth_noise)?,
            executor: ExecutorConfig {
                pose: PoseSource::parse(&pose)?,
                ..Default::default()
            },
            max_steps,
            ..Default::default()
        };
        let bench = PlannerBench::new(cfg)?;
        let pool = gvln_env::thread_pool(num_threads)?;
        let refs: Vec<&dyn PlannerFactory> = factories.iter().map(|f| f.as_ref() as &dyn PlannerFactory).collect();
        let report = pool.install(|| bench.run(&refs, None))?;
        serde_json::to_string(&report.to_json()).map_err(|e| EnvError::Invalid(e.to_string()))
    });
    if let Some(e) = error.lock().unwrap_or_else(|p| p.into_inner()).take() {
        return Err(e);
    }
    out
}

/// A built-in planner under the caller's name.
struct Renamed {
    name: String,
    inner: BuiltinPlanner,
}

impl PlannerFactory for Renamed {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn make(&self, case: &CaseInfo) -> gvln_env::Result<Box<dyn Planner>> {
        self.inner.make(case)
    }
    fn privileged(&self) -> bool {
        self.inner.privileged()
    }
}
