//! `gvln._core.DecisionVecEnv`: batches of high-level envs (`pixel_goal`: MOVE / TURN / STOP
//! commands; `grounded`: raw model text scored by GEAR) with numpy views on their buffers.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use gvln_env::executor::ExecutorCommand;
use gvln_env::rl::{
    command_from_parts, GroundedEnv, GroundedEnvConfig, ObsSpec, PixelGoalEnv, PixelGoalEnvConfig, VecEnv,
};
use gvln_env::EnvError;

use crate::convert::{read_i64_array, read_i64s, read_mask, to_py};
use crate::engine::enter_engine;
use crate::errors::{err, Kind};
use crate::fork::PoolGuard;
use crate::vec_env::{parse_config, view};

enum Engine {
    Pixel(VecEnv<PixelGoalEnv>),
    Grounded(VecEnv<GroundedEnv>),
}

macro_rules! with_engine {
    ($e:expr, $v:ident => $body:expr) => {
        match $e {
            Engine::Pixel($v) => $body,
            Engine::Grounded($v) => $body,
        }
    };
}

impl Engine {
    fn pixel(&self, i: usize) -> &PixelGoalEnv {
        match self {
            Engine::Pixel(v) => &v.envs()[i],
            Engine::Grounded(v) => v.envs()[i].inner(),
        }
    }
}

/// A batch of `num_envs` high-level environments of `kind` (`"pixel_goal"` or `"grounded"`)
/// stepped in parallel in Rust; see `gvln/_core.pyi`.
#[pyclass(module = "gvln._core", name = "DecisionVecEnv")]
pub struct PyDecisionVecEnv {
    engine: Engine,
    spec: ObsSpec,
    num_envs: usize,
    num_threads: usize,
    kind: String,
    config_json: String,
    pool: PoolGuard,
}

fn dict_of_motion<'py>(py: Python<'py>, env: &PixelGoalEnv) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    if let Some(o) = env.last_outcome() {
        d.set_item("primitive_steps", o.primitive_steps)?;
        d.set_item("idle", o.idle)?;
        match &o.motion {
            Some(m) => {
                d.set_item("distance_m", m.distance_m)?;
                d.set_item("heading_change_rad", m.heading_change_rad)?;
                d.set_item("motion_collisions", m.collisions)?;
                d.set_item("stop_reason", to_py(py, &m.reason)?)?;
                d.set_item("goal_m", m.goal_m.map(|g| g.to_vec()))?;
            }
            None => {
                d.set_item("distance_m", 0.0)?;
                d.set_item("heading_change_rad", 0.0)?;
                d.set_item("motion_collisions", 0)?;
                d.set_item("stop_reason", "invalid")?;
                d.set_item("goal_m", py.None())?;
            }
        }
    }
    Ok(d)
}

#[pymethods]
impl PyDecisionVecEnv {
    #[new]
    #[pyo3(signature = (kind, num_envs = 1, num_threads = 0, env_id_offset = 0, config_json = "{}"))]
    fn new(
        py: Python<'_>,
        kind: &str,
        num_envs: usize,
        num_threads: usize,
        env_id_offset: u64,
        config_json: &str,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(err(py, Kind::Config, "num_envs must be >= 1"));
        }
        let kind_s = kind.to_string();
        let json = config_json.to_string();
        let engine = enter_engine(py, move || -> Result<Engine, EnvError> {
            Ok(match kind_s.as_str() {
                "pixel_goal" => {
                    let cfg: PixelGoalEnvConfig = parse_config(&json)?;
                    Engine::Pixel(VecEnv::pixel_goal(&cfg, num_envs, num_threads, env_id_offset)?)
                }
                "grounded" => {
                    let cfg: GroundedEnvConfig = parse_config(&json)?;
                    Engine::Grounded(VecEnv::grounded(&cfg, num_envs, num_threads, env_id_offset)?)
                }
                k => {
                    return Err(EnvError::Config {
                        field: "kind".into(),
                        reason: format!("unknown env kind {k:?}; expected pixel_goal or grounded"),
                    })
                }
            })
        })?;
        let spec = with_engine!(&engine, v => v.obs_spec());
        Ok(PyDecisionVecEnv {
            engine,
            spec,
            num_envs,
            num_threads,
            kind: kind.to_string(),
            config_json: config_json.to_string(),
            pool: PoolGuard::new(),
        })
    }

    /// Reset the envs where `reset_mask` is true (all when None); `seeds` restarts their episode
    /// sequences.
    #[pyo3(signature = (reset_mask = None, seeds = None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        reset_mask: Option<&Bound<'_, PyAny>>,
        seeds: Option<Vec<u64>>,
    ) -> PyResult<()> {
        let mask = reset_mask.map(|m| read_mask(m, self.num_envs)).transpose()?;
        if let Some(s) = &seeds {
            if s.len() != self.num_envs {
                return Err(err(
                    py,
                    Kind::Shape,
                    format!("seeds has {} elements, expected {}", s.len(), self.num_envs),
                ));
            }
        }
        self.after_fork(py)?;
        let engine = &mut self.engine;
        enter_engine(
            py,
            move || with_engine!(engine, v => v.reset(mask.as_deref(), seeds.as_deref())),
        )
    }

    /// Step a `pixel_goal` batch: `kind` (N,) 0 MOVE / 1 TURN / 2 STOP, `direction` (N,) 0 left /
    /// 1 right, `point` (N, 2) normalized [0, 1000] (integer arrays).
    fn step_pixel(
        &mut self,
        py: Python<'_>,
        kind: &Bound<'_, PyAny>,
        direction: &Bound<'_, PyAny>,
        point: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let n = self.num_envs;
        let k = read_i64s(kind, n, "kind")?;
        let d = read_i64s(direction, n, "direction")?;
        let p = read_i64_array(point, &[n, 2], "point")?;
        let mut cmds: Vec<ExecutorCommand> = Vec::with_capacity(n);
        for i in 0..n {
            let c = command_from_parts(k[i], d[i], [p[2 * i], p[2 * i + 1]])
                .map_err(|e| err(py, Kind::Invalid, format!("action {i}: {e}")))?;
            cmds.push(c);
        }
        self.after_fork(py)?;
        let Engine::Pixel(v) = &mut self.engine else {
            return Err(err(
                py,
                Kind::Invalid,
                "step_pixel needs a pixel_goal batch; use step_text",
            ));
        };
        enter_engine(py, move || v.step(&cmds))
    }

    /// Step a `grounded` batch with one model output (str) per env.
    fn step_text(&mut self, py: Python<'_>, texts: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.num_envs;
        let texts: Vec<String> = texts
            .extract()
            .map_err(|_| err(py, Kind::Shape, format!("texts must be a sequence of {n} str")))?;
        if texts.len() != n {
            return Err(err(
                py,
                Kind::Shape,
                format!("texts has {} elements, expected num_envs = {n}", texts.len()),
            ));
        }
        self.after_fork(py)?;
        let Engine::Grounded(v) = &mut self.engine else {
            return Err(err(
                py,
                Kind::Invalid,
                "step_text needs a grounded batch; use step_pixel",
            ));
        };
        enter_engine(py, move || v.step(&texts))
    }

    /// Views on every batch buffer (valid for the env's lifetime, rewritten by each call).
    fn views<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let py = slf.py();
        let this = slf.borrow();
        let (n, s) = (this.num_envs, this.spec);
        let [h, w] = s.image_hw;
        let d = PyDict::new(py);
        with_engine!(&this.engine, v => {
            d.set_item("rgb", view(slf, v.rgb(), &[n, h, w, 3])?)?;
            d.set_item("depth", view(slf, v.depth_m(), &[n, h, w, 1])?)?;
            d.set_item("instruction", view(slf, v.tokens(), &[n, s.tokens])?)?;
            d.set_item("rewards", view(slf, v.rewards(), &[n])?)?;
            d.set_item("terminated", view(slf, v.terminated(), &[n])?)?;
            d.set_item("truncated", view(slf, v.truncated(), &[n])?)?;
            d.set_item("was_reset", view(slf, v.was_reset(), &[n])?)?;
            d.set_item("env_id", view(slf, v.env_ids(), &[n])?)?;
            d.set_item("geodesic_distance", view(slf, v.geodesic_m(), &[n])?)?;
            d.set_item("collisions", view(slf, v.collisions(), &[n])?)?;
            d.set_item("success", view(slf, v.success(), &[n])?)?;
            d.set_item("spl", view(slf, v.spl(), &[n])?)?;
        });
        Ok(d)
    }

    /// Text info of env `i`'s current episode (as `VecEnv.episode_info`).
    fn episode_info<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        self.check_index(py, i)?;
        let env = self.engine.pixel(i);
        let d = PyDict::new(py);
        if let Some(ep) = env.episode() {
            d.set_item("episode_id", &ep.episode_id)?;
            d.set_item("scene_id", &ep.scene_id)?;
            d.set_item("instruction", &ep.instruction.text)?;
            d.set_item("start_geodesic_distance", ep.geodesic_distance_m)?;
            d.set_item("episode_index", env.episodes_started().saturating_sub(1))?;
        }
        Ok(d)
    }

    /// VLN-CE metrics of env `i`'s finished episode (None while it runs).
    fn episode_metrics<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.check_index(py, i)?;
        self.engine.pixel(i).metrics().map(|m| to_py(py, m)).transpose()
    }

    /// What env `i`'s last decision did: `primitive_steps`, `idle`, `distance_m`,
    /// `heading_change_rad`, `motion_collisions`, `stop_reason`, `goal_m` (empty after a reset).
    fn decision_info<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        self.check_index(py, i)?;
        dict_of_motion(py, self.engine.pixel(i))
    }

    /// GEAR score of env `i`'s last output (grounded only; None after a reset): the reward
    /// breakdown's terms, `invalid_reason` (None, or a dict with `code` and `message`),
    /// `anchor_retained` (whether GEAR's retention rule keeps the state; None for malformed text).
    fn gear_info<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.check_index(py, i)?;
        let Engine::Grounded(v) = &self.engine else {
            return Err(err(py, Kind::Invalid, "gear_info needs a grounded batch"));
        };
        v.envs()[i].last_score().map(|s| gear_score_dict(py, s)).transpose()
    }

    /// The pixel oracle's gold output (protocol text) at env `i`'s current state (grounded only;
    /// builds the state's GEAR anchor if not built yet).
    fn gold_text(&mut self, py: Python<'_>, i: usize) -> PyResult<String> {
        self.check_index(py, i)?;
        self.after_fork(py)?;
        let Engine::Grounded(v) = &mut self.engine else {
            return Err(err(py, Kind::Invalid, "gold_text needs a grounded batch"));
        };
        let env = &mut v.envs_mut()[i];
        enter_engine(py, move || {
            env.anchor_here()
                .map(|a| a.gold.as_ref().map(|g| g.to_text()).unwrap_or_default())
        })
    }

    /// The chat messages (JSON, OpenAI format; the stitched image as a PNG data URL) of env `i`'s
    /// current decision (grounded only).
    fn prompt_json(&mut self, py: Python<'_>, i: usize) -> PyResult<String> {
        self.check_index(py, i)?;
        self.after_fork(py)?;
        let Engine::Grounded(v) = &mut self.engine else {
            return Err(err(py, Kind::Invalid, "prompt_json needs a grounded batch"));
        };
        let env = &mut v.envs_mut()[i];
        enter_engine(py, move || {
            let m = env.anchor_here()?.messages()?;
            serde_json::to_string(&m).map_err(|e| EnvError::Invalid(e.to_string()))
        })
    }

    /// The oracle's gold decisions are not exposed for pixel_goal; the episode's dense reference
    /// locations (world, metres) are.
    fn reference_path(&self, py: Python<'_>, i: usize) -> PyResult<Vec<[f32; 3]>> {
        self.check_index(py, i)?;
        Ok(self
            .engine
            .pixel(i)
            .episode()
            .map(|e| e.reference_path_m.clone())
            .unwrap_or_default())
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// `"pixel_goal"` or `"grounded"`.
    #[getter]
    fn kind(&self) -> &str {
        &self.kind
    }

    /// The JSON config the batch was built from.
    #[getter]
    fn config_json(&self) -> &str {
        &self.config_json
    }

    /// `(H, W)` of the stitched images.
    #[getter]
    fn image_shape(&self) -> (usize, usize) {
        (self.spec.image_hw[0], self.spec.image_hw[1])
    }

    /// Length of the instruction token observation.
    #[getter]
    fn num_tokens(&self) -> usize {
        self.spec.tokens
    }

    /// Largest depth value, metres.
    #[getter]
    fn max_depth_m(&self) -> f32 {
        self.spec.max_depth_m
    }

    /// The instruction vocabulary's word list (token id = index).
    #[getter]
    fn vocabulary(&self) -> Vec<String> {
        self.engine.pixel(0).vocabulary().word_list().to_vec()
    }

    /// Primitive step budget of an episode.
    #[getter]
    fn max_episode_steps(&self) -> usize {
        self.engine.pixel(0).config().nav.max_episode_steps
    }
}

/// The Python dict of one GEAR score: every breakdown term plus `invalid_reason`.
pub(crate) fn gear_score_dict<'py>(py: Python<'py>, s: &gvln_env::rl::GearScore) -> PyResult<Bound<'py, PyAny>> {
    let d = to_py(py, &s.breakdown)?;
    d.set_item("invalid_reason", to_py(py, &s.invalid_reason)?)?;
    d.set_item("anchor_retained", s.anchor_retained)?;
    Ok(d)
}

/// A list of GEAR score dicts.
pub(crate) fn gear_score_list<'py>(
    py: Python<'py>,
    scores: &[gvln_env::rl::GearScore],
) -> PyResult<Bound<'py, PyList>> {
    let l = PyList::empty(py);
    for s in scores {
        l.append(gear_score_dict(py, s)?)?;
    }
    Ok(l)
}

impl PyDecisionVecEnv {
    fn check_index(&self, py: Python<'_>, i: usize) -> PyResult<()> {
        if i >= self.num_envs {
            return Err(err(
                py,
                Kind::Invalid,
                format!("env index {i} out of range (num_envs = {})", self.num_envs),
            ));
        }
        Ok(())
    }

    /// Rebuild the thread pool in a forked child (the parent's worker threads do not exist there).
    fn after_fork(&mut self, py: Python<'_>) -> PyResult<()> {
        let threads = self.num_threads;
        let engine = &mut self.engine;
        self.pool
            .check(py, || with_engine!(engine, v => v.rebuild_pool_after_fork(threads)))
    }
}
