//! `gvln._core.VecEnv`: a batch of Rust environments with numpy views on its buffers.

use numpy::ndarray::{ArrayViewD, IxDyn};
use numpy::{Element, PyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3::PyClass;

use gvln_env::rl::{NavEnv, NavEnvConfig, ObsSpec, PointNavEnv, PointNavEnvConfig, RlEnv, VecEnv};
use gvln_env::EnvError;

use crate::convert::{read_actions, read_mask};
use crate::engine::enter_engine;
use crate::errors::{err, Kind};

enum Engine {
    Nav(VecEnv<NavEnv>),
    Point(VecEnv<PointNavEnv>),
}

macro_rules! with_engine {
    ($e:expr, $v:ident => $body:expr) => {
        match $e {
            Engine::Nav($v) => $body,
            Engine::Point($v) => $body,
        }
    };
}

impl Engine {
    fn nav(&self, i: usize) -> &NavEnv {
        with_engine!(self, v => v.envs()[i].nav())
    }
}

/// Parse a JSON config; the error names the field path.
pub(crate) fn parse_config<T: serde::de::DeserializeOwned>(json: &str) -> Result<T, EnvError> {
    let de = &mut serde_json::Deserializer::from_str(json);
    serde_path_to_error::deserialize(de).map_err(|e| EnvError::Config {
        field: e.path().to_string(),
        reason: e.inner().to_string(),
    })
}

/// A batch of `num_envs` environments of `kind` (`"nav"` or `"point_nav"`) stepped in parallel in
/// Rust; see `gvln/_core.pyi`.
#[pyclass(module = "gvln._core", name = "VecEnv")]
pub struct PyVecEnv {
    engine: Engine,
    spec: ObsSpec,
    num_envs: usize,
    actions: Vec<u8>,
    kind: String,
    config_json: String,
    num_threads: usize,
    pool: crate::fork::PoolGuard,
}

/// A numpy view of `data[..prod(shape)]` whose base object is `owner` (the pyclass holding the
/// buffer).
pub(crate) fn view<'py, T: Element, O: PyClass>(
    owner: &Bound<'py, O>,
    data: &[T],
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let len: usize = shape.iter().product();
    let v = ArrayViewD::from_shape(IxDyn(shape), &data[..len])
        .map_err(|e| err(owner.py(), Kind::Shape, format!("view of shape {shape:?}: {e}")))?;
    // SAFETY: the buffers are allocated once in `VecEnv::new` and never reallocated, and the
    // array's base object is `owner`, which keeps them alive as long as the array exists.
    Ok(unsafe { PyArrayDyn::borrow_from_array(&v, owner.clone().into_any()) })
}

#[pymethods]
impl PyVecEnv {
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
                "nav" => {
                    let cfg: NavEnvConfig = parse_config(&json)?;
                    Engine::Nav(VecEnv::nav(&cfg, num_envs, num_threads, env_id_offset)?)
                }
                "point_nav" => {
                    let cfg: PointNavEnvConfig = parse_config(&json)?;
                    Engine::Point(VecEnv::point_nav(&cfg, num_envs, num_threads, env_id_offset)?)
                }
                k => {
                    return Err(EnvError::Config {
                        field: "kind".into(),
                        reason: format!("unknown env kind {k:?}; expected nav or point_nav"),
                    })
                }
            })
        })?;
        let spec = with_engine!(&engine, v => v.obs_spec());
        Ok(PyVecEnv {
            engine,
            spec,
            num_envs,
            actions: vec![0; num_envs],
            kind: kind.to_string(),
            config_json: config_json.to_string(),
            num_threads,
            pool: crate::fork::PoolGuard::new(),
        })
    }

    /// Reset the envs where `reset_mask` is true (all when None); `seeds` (one int per env)
    /// restarts their episode sequences. Returns `(any_done, any_reset)` as `step` does.
    #[pyo3(signature = (reset_mask = None, seeds = None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        reset_mask: Option<&Bound<'_, PyAny>>,
        seeds: Option<Vec<u64>>,
    ) -> PyResult<(bool, bool)> {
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
            move || with_engine!(engine, v => v.reset(mask.as_deref(), seeds.as_deref()).map(|_| (v.any_done(), v.any_reset()))),
        )
    }

    /// Step every env; `actions` is an integer array of shape `(num_envs,)`. Returns `(any_done,
    /// any_reset)`: whether some episode ended, whether some env was (auto)reset.
    fn step(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<(bool, bool)> {
        read_actions(actions, &mut self.actions, "actions")?;
        self.after_fork(py)?;
        let (engine, acts) = (&mut self.engine, &self.actions);
        enter_engine(
            py,
            move || with_engine!(engine, v => v.step(acts).map(|_| (v.any_done(), v.any_reset()))),
        )
    }

    /// Views on every batch buffer (valid for the env's lifetime, rewritten by each call).
    fn views<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let py = slf.py();
        let this = slf.borrow();
        let (n, s) = (this.num_envs, this.spec);
        let [h, w] = s.image_hw;
        let d = PyDict::new(py);
        with_engine!(&this.engine, v => {
            d.set_item("rgb", view(slf, v.rgb(), &if s.rgb { vec![n, h, w, 3] } else { vec![n, 0] })?)?;
            d.set_item("depth", view(slf, v.depth_m(), &[n, h, w, 1])?)?;
            d.set_item("instruction", view(slf, v.tokens(), &[n, s.tokens])?)?;
            d.set_item("goal", view(slf, v.goal(), &[n, s.goal])?)?;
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

    /// Text info of env `i`'s current episode: `episode_id`, `scene_id`, `instruction`,
    /// `geodesic_distance` (at the start, metres), `episode_index`.
    fn episode_info<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        self.check_index(py, i)?;
        let nav = self.engine.nav(i);
        let d = PyDict::new(py);
        if let Some(ep) = nav.episode() {
            d.set_item("episode_id", &ep.episode_id)?;
            d.set_item("scene_id", &ep.scene_id)?;
            d.set_item("instruction", &ep.instruction.text)?;
            d.set_item("start_geodesic_distance", ep.geodesic_distance_m)?;
            d.set_item("episode_index", nav.episodes_started().saturating_sub(1))?;
        }
        Ok(d)
    }

    /// VLN-CE metrics of env `i`'s finished episode (None while it runs): `success`, `spl`,
    /// `ne`, `ndtw`, `sdtw`, `tl`, `os`, `collisions`, `steps`.
    fn episode_metrics<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.check_index(py, i)?;
        let Some(m) = self.engine.nav(i).metrics() else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("success", m.success)?;
        d.set_item("spl", m.spl)?;
        d.set_item("ne", m.ne_m)?;
        d.set_item("os", m.os)?;
        d.set_item("ndtw", m.ndtw)?;
        d.set_item("sdtw", m.sdtw)?;
        d.set_item("tl", m.tl_m)?;
        d.set_item("collisions", m.collisions)?;
        d.set_item("steps", m.steps)?;
        Ok(Some(d))
    }

    /// The oracle's primitive actions for env `i`'s current episode (ends with STOP).
    fn ground_truth_actions(&self, py: Python<'_>, i: usize) -> PyResult<Vec<u32>> {
        self.check_index(py, i)?;
        // u32, not u8: pyo3 turns a Vec<u8> into bytes, and the stub promises a list of ints
        Ok(self
            .engine
            .nav(i)
            .ground_truth()
            .map(|g| g.actions.iter().map(|&a| u32::from(a)).collect())
            .unwrap_or_default())
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// `"nav"` or `"point_nav"`.
    #[getter]
    fn kind(&self) -> &str {
        &self.kind
    }

    /// The JSON config the batch was built from.
    #[getter]
    fn config_json(&self) -> &str {
        &self.config_json
    }

    /// `(H, W)` of the images.
    #[getter]
    fn image_shape(&self) -> (usize, usize) {
        (self.spec.image_hw[0], self.spec.image_hw[1])
    }

    /// Whether observations hold RGB.
    #[getter]
    fn has_rgb(&self) -> bool {
        self.spec.rgb
    }

    /// Length of the instruction token observation (0 for point_nav).
    #[getter]
    fn num_tokens(&self) -> usize {
        self.spec.tokens
    }

    /// Length of the goal vector (2 for point_nav, else 0).
    #[getter]
    fn goal_size(&self) -> usize {
        self.spec.goal
    }

    /// Largest depth value, metres.
    #[getter]
    fn max_depth_m(&self) -> f32 {
        self.spec.max_depth_m
    }

    /// The instruction vocabulary's word list (token id = index), None for point_nav.
    #[getter]
    fn vocabulary(&self) -> Option<Vec<String>> {
        self.engine.nav(0).vocabulary().map(|v| v.word_list().to_vec())
    }

    /// Step limit of an episode.
    #[getter]
    fn max_episode_steps(&self) -> usize {
        self.engine.nav(0).config().max_episode_steps
    }
}

impl PyVecEnv {
    /// Rebuild the thread pool in a forked child (see `crate::fork`).
    fn after_fork(&mut self, py: Python<'_>) -> PyResult<()> {
        let threads = self.num_threads;
        let engine = &mut self.engine;
        self.pool
            .check(py, || with_engine!(engine, v => v.rebuild_pool_after_fork(threads)))
    }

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
}
