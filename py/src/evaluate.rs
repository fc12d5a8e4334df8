//! `gvln._core.evaluate`: the closed-loop evaluator of `gvln eval`, with a built-in policy or a
//! Python callable.

use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use gvln_env::episode::{Episode, InstructionStyle};
use gvln_env::eval::{EvalConfig, Evaluator};
use gvln_env::policy::{BuiltinPolicy, Policy, PolicyFactory, StepInput};
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, Split};
use gvln_env::EnvError;
use gvln_sim::robot::{AgentConfig, PrimitiveAction};
use gvln_sim::sensor::DepthNoise;

use crate::engine::enter_engine;

/// A policy calling back into Python; the GIL is taken only for the call.
struct PyPolicyFactory {
    callable: Py<PyAny>,
    /// The first exception the callable raised, re-raised after the run.
    error: Arc<Mutex<Option<PyErr>>>,
}

struct PyPolicy {
    callable: Py<PyAny>,
    error: Arc<Mutex<Option<PyErr>>>,
    decisions: u32,
}

impl PolicyFactory for PyPolicyFactory {
    fn name(&self) -> String {
        Python::attach(|py| {
            self.callable
                .bind(py)
                .getattr("__name__")
                .and_then(|n| n.extract::<String>())
                .unwrap_or_else(|_| "python".into())
        })
    }

    fn make(&self, _episode: &Episode, _agent: &AgentConfig, _seed: u64) -> gvln_env::Result<Box<dyn Policy>> {
        let callable = Python::attach(|py| self.callable.clone_ref(py));
        Ok(Box::new(PyPolicy {
            callable,
            error: self.error.clone(),
            decisions: 0,
        }))
    }
}

impl Policy for PyPolicy {
    fn act(&mut self, input: &StepInput) -> gvln_env::Result<PrimitiveAction> {
        self.decisions += 1;
        let obs = input
            .observation
            .ok_or_else(|| EnvError::Invalid("python policy needs observations".into()))?;
        let (h, w) = (obs.height_px as usize, obs.width_px as usize);
        let result = Python::attach(|py| -> PyResult<i64> {
            let d = PyDict::new(py);
            d.set_item("rgb", PyArray1::from_slice(py, &obs.rgb).reshape([h, w, 3])?)?;
            d.set_item("depth", PyArray1::from_slice(py, &obs.depth_m).reshape([h, w, 1])?)?;
            d.set_item("instruction", &input.episode.instruction.text)?;
            d.set_item("episode_id", &input.episode.episode_id)?;
            d.set_item("step", input.step)?;
            self.callable.bind(py).call1((d,))?.extract::<i64>()
        });
        match result {
            Ok(a) if (0..=3).contains(&a) => PrimitiveAction::from_index(a as u8).map_err(EnvError::from),
            Ok(a) => Err(EnvError::Invalid(format!(
                "policy returned {a}, expected an action in 0..=3"
            ))),
            Err(e) => {
                let msg = e.to_string();
                let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
                slot.get_or_insert(e);
                Err(EnvError::Invalid(format!("policy raised {msg}")))
            }
        }
    }
    fn decisions(&self) -> u32 {
        self.decisions
    }
}

/// Evaluate `policy` (a built-in name or a callable) on `episodes` generated episodes of `split`,
/// returning the summary dict of `gvln eval --json`.
#[pyfunction]
#[pyo3(signature = (policy = None, *, split = "val_unseen", episodes = 100, seed = 0, task = "r2r_ce", style = "r2r",
                    rig = "groundingvln", depth_noise = "none", num_threads = 0, policy_name = "shortest-path"))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<'py>(
    py: Python<'py>,
    policy: Option<&Bound<'py, PyAny>>,
    split: &str,
    episodes: usize,
    seed: u64,
    task: &str,
    style: &str,
    rig: &str,
    depth_noise: &str,
    num_threads: usize,
    policy_name: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let callable = match policy {
        Some(p) if p.is_callable() => Some(p.clone().unbind()),
        Some(p) => {
            return Err(crate::errors::err(
                py,
                crate::errors::Kind::Config,
                format!(
                    "policy must be a built-in name or a callable, got {}",
                    p.get_type().name()?
                ),
            ))
        }
        None => None,
    };
    let (split, task, style, rig, depth_noise, name) = (
        split.to_string(),
        task.to_string(),
        style.to_string(),
        rig.to_string(),
        depth_noise.to_string(),
        policy_name.to_string(),
    );
    let factory = callable.map(|c| PyPolicyFactory {
        callable: c,
        error: Arc::new(Mutex::new(None)),
    });
    let fref = factory.as_ref();
    let json = enter_engine(py, move || -> gvln_env::Result<String> {
        let agent = AgentConfig::preset(&task)?;
        let style = match style.as_str() {
            "r2r" => InstructionStyle::R2r,
            "rxr" => InstructionStyle::Rxr,
            s => {
                return Err(EnvError::Config {
                    field: "style".into(),
                    reason: format!("unknown style {s:?}; expected r2r or rxr"),
                })
            }
        };
        let split = Split::parse(&split)?;
        if episodes == 0 {
            return Err(EnvError::Config {
                field: "episodes".into(),
                reason: "must be >= 1".into(),
            });
        }
        let gen = EpisodeGenerator::new(EpisodeGenConfig {
            agent: agent.clone(),
            ..Default::default()
        })?;
        let set = gen.generate(split, episodes, style, seed)?;
        let cfg = EvalConfig {
            agent,
            rig,
            depth_noise: DepthNoise::preset(&depth_noise)?,
            seed,
            ..Default::default()
        };
        let evaluator = Evaluator::new(cfg)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(num_threads)
            .build()
            .map_err(|e| EnvError::Invalid(format!("cannot build the thread pool: {e}")))?;
        let report = match fref {
            Some(f) => pool.install(|| evaluator.run(&set, f, None))?,
            None => {
                let builtin = BuiltinPolicy::parse(&name)?;
                pool.install(|| evaluator.run(&set, &builtin, None))?
            }
        };
        serde_json::to_string(&report.summary_json()?).map_err(|e| EnvError::Invalid(e.to_string()))
    });
    if let Some(f) = &factory {
        if let Some(e) = f.error.lock().unwrap_or_else(|p| p.into_inner()).take() {
            return Err(e);
        }
    }
    let json = json?;
    py.import("json")?.call_method1("loads", (json,))
}
