//! `gvln._core.GearAnchorSet`: GEAR anchors (live closed-loop states, or a GEAR set on disk)
//! scored in Rust, and `gvln._core.gear_advantages`.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyList;

use gvln_env::gear::{advantages, GearConfig, GroupSample};
use gvln_env::rl::{AnchorSet, GroundedEnvConfig};
use gvln_env::EnvError;

use crate::decision_env::{gear_score_dict, gear_score_list};
use crate::engine::enter_engine;
use crate::errors::{err, Kind};
use crate::fork::PoolGuard;
use crate::vec_env::parse_config;

/// A set of GEAR anchors scored in Rust; see `gvln/_core.pyi`.
#[pyclass(module = "gvln._core", name = "GearAnchorSet")]
pub struct PyGearAnchorSet {
    set: Arc<AnchorSet>,
    pool: rayon::ThreadPool,
    num_threads: usize,
    guard: PoolGuard,
}

impl PyGearAnchorSet {
    fn pool(&mut self, py: Python<'_>) -> PyResult<&rayon::ThreadPool> {
        let (threads, pool) = (self.num_threads, &mut self.pool);
        self.guard.check(py, || {
            std::mem::forget(std::mem::replace(pool, gvln_env::thread_pool(threads)?));
            Ok(())
        })?;
        Ok(&self.pool)
    }

    /// Anchor index of `anchor` (an int index or a str id).
    fn resolve(&self, anchor: &Bound<'_, PyAny>) -> PyResult<usize> {
        let py = anchor.py();
        if let Ok(id) = anchor.extract::<String>() {
            return self.set.find(&id).ok_or_else(|| {
                err(
                    py,
                    Kind::Invalid,
                    format!("no anchor with id {id:?} in this set ({} anchors)", self.set.len()),
                )
            });
        }
        let i: i64 = anchor.extract().map_err(|_| {
            err(
                py,
                Kind::Invalid,
                format!("an anchor is an int index or a str id, got {}", anchor.get_type()),
            )
        })?;
        if i < 0 || i as usize >= self.set.len() {
            return Err(err(
                py,
                Kind::Invalid,
                format!("anchor index {i} out of range (the set has {})", self.set.len()),
            ));
        }
        Ok(i as usize)
    }

    fn resolve_all(&self, anchors: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
        let py = anchors.py();
        let list: Vec<Bound<'_, PyAny>> = anchors
            .try_iter()
            .map_err(|_| err(py, Kind::Shape, "anchors must be a sequence of int indices or str ids"))?
            .collect::<PyResult<_>>()?;
        list.iter().map(|a| self.resolve(a)).collect()
    }
}

#[pymethods]
impl PyGearAnchorSet {
    /// `count` anchors at live closed-loop states: `num_envs` grounded envs follow the pixel
    /// oracle from seed `seed`, every decision state is an anchor. `config_json` is a
    /// `GroundedEnvConfig` (`nav`, `executor`, `gear`, `motion_tolerances`, `oracle`).
    #[staticmethod]
    #[pyo3(signature = (config_json = "{}", count = 8, num_envs = 2, seed = 0, num_threads = 0))]
    fn from_live(
        py: Python<'_>,
        config_json: &str,
        count: usize,
        num_envs: usize,
        seed: u64,
        num_threads: usize,
    ) -> PyResult<Self> {
        let json = config_json.to_string();
        let (set, pool) = enter_engine(py, move || -> Result<_, EnvError> {
            let cfg: GroundedEnvConfig = parse_config(&json)?;
            let pool = gvln_env::thread_pool(num_threads)?;
            let set = pool.install(|| AnchorSet::from_live(&cfg, count, num_envs, seed))?;
            Ok((set, pool))
        })?;
        Ok(PyGearAnchorSet {
            set: Arc::new(set),
            pool,
            num_threads,
            guard: PoolGuard::new(),
        })
    }

    /// Every anchor of the GEAR set at `path` (a directory with `manifest.json`, or a data-engine
    /// export whose `gear/` holds one); `gear_config_json` overrides GEAR constants.
    #[staticmethod]
    #[pyo3(signature = (path, gear_config_json = "{}", num_threads = 0))]
    fn open(py: Python<'_>, path: std::path::PathBuf, gear_config_json: &str, num_threads: usize) -> PyResult<Self> {
        let json = gear_config_json.to_string();
        let (set, pool) = enter_engine(py, move || -> Result<_, EnvError> {
            let gear: GearConfig = parse_config(&json)?;
            let pool = gvln_env::thread_pool(num_threads)?;
            let set = pool.install(|| AnchorSet::open(&path, gear, Default::default()))?;
            Ok((set, pool))
        })?;
        Ok(PyGearAnchorSet {
            set: Arc::new(set),
            pool,
            num_threads,
            guard: PoolGuard::new(),
        })
    }

    /// Write the set as a GEAR set at `path` (`docs/gear_set.md`; prompt parts kept in each
    /// anchor's `meta`), reopenable with `GearAnchorSet.open`. Returns the number of anchors.
    fn save(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<usize> {
        let set = self.set.clone();
        enter_engine(py, move || set.save(&path).map(|s| s.anchors))
    }

    /// Number of anchors.
    fn __len__(&self) -> usize {
        self.set.len()
    }

    /// Anchor ids, in order.
    #[getter]
    fn ids(&self) -> Vec<String> {
        self.set.anchors().iter().map(|a| a.id.clone()).collect()
    }

    /// The index of anchor `anchor` (an int index or a str id).
    fn index(&self, anchor: &Bound<'_, PyAny>) -> PyResult<usize> {
        self.resolve(anchor)
    }

    /// Score one output at `anchor`: a dict of every reward term (`total` is R_t) plus
    /// `invalid_reason` (None, or `{"code", "message"}`).
    fn score<'py>(&self, py: Python<'py>, anchor: &Bound<'py, PyAny>, text: &str) -> PyResult<Bound<'py, PyAny>> {
        let i = self.resolve(anchor)?;
        let set = self.set.clone();
        let t = text.to_string();
        let s = enter_engine(py, move || set.score(i, &t))?;
        gear_score_dict(py, &s)
    }

    /// R_t of `texts[k]` at `anchors[k]` (same lengths), scored in parallel: a float64 array.
    fn rewards<'py>(
        &mut self,
        py: Python<'py>,
        anchors: &Bound<'py, PyAny>,
        texts: Vec<String>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let idx = self.resolve_all(anchors)?;
        if idx.len() != texts.len() {
            return Err(err(
                py,
                Kind::Shape,
                format!("{} anchors but {} texts", idx.len(), texts.len()),
            ));
        }
        let set = self.set.clone();
        let pool = self.pool(py)?;
        let r = enter_engine(py, move || -> Result<Vec<f64>, EnvError> {
            use rayon::prelude::*;
            pool.install(|| {
                idx.par_iter()
                    .zip(texts.par_iter())
                    .map(|(&i, t)| set.score(i, t).map(|s| s.breakdown.total))
                    .collect()
            })
        })?;
        Ok(PyArray1::from_vec(py, r))
    }

    /// Score `completions[k]` (G outputs each) at `anchors[k]`: `(rewards [N, G] float64,
    /// breakdowns (N lists of G dicts), advantages [N, G] float64)` with the set's GEAR config.
    #[allow(clippy::type_complexity)]
    fn score_groups<'py>(
        &mut self,
        py: Python<'py>,
        anchors: &Bound<'py, PyAny>,
        completions: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyList>, Bound<'py, PyArray2<f64>>)> {
        let idx = self.resolve_all(anchors)?;
        let groups: Vec<Vec<String>> = completions.extract().map_err(|_| {
            err(
                py,
                Kind::Shape,
                "completions must be a list (one per anchor) of lists of str",
            )
        })?;
        let set = self.set.clone();
        let pool = self.pool(py)?;
        let s = enter_engine(py, move || pool.install(|| set.score_groups(&idx, &groups)))?;
        let (n, g) = (s.rewards.len() / s.group_size, s.group_size);
        let rewards = PyArray1::from_vec(py, s.rewards).reshape([n, g])?;
        let adv = PyArray1::from_vec(py, s.advantages).reshape([n, g])?;
        let breakdowns = PyList::empty(py);
        for row in s.scores.chunks(g) {
            breakdowns.append(gear_score_list(py, row)?)?;
        }
        Ok((rewards, breakdowns, adv))
    }

    /// The chat messages of `anchor`'s prompt as JSON (OpenAI format; the stitched image as a PNG
    /// data URL).
    fn prompt_json(&self, py: Python<'_>, anchor: &Bound<'_, PyAny>) -> PyResult<String> {
        let i = self.resolve(anchor)?;
        let set = self.set.clone();
        enter_engine(py, move || {
            let m = set.get(i)?.messages()?;
            serde_json::to_string(&m).map_err(|e| EnvError::Invalid(e.to_string()))
        })
    }

    /// `anchor`'s stitched RGB image, `[H, W, 3]` uint8 (a copy).
    fn image<'py>(&self, py: Python<'py>, anchor: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let i = self.resolve(anchor)?;
        let o = &self.set.anchors()[i].anchor.obs;
        let (h, w) = (o.height_px as usize, o.width_px as usize);
        Ok(PyArray1::from_slice(py, &o.rgb).reshape([h, w, 3])?.into_any())
    }

    /// `anchor`'s prompt context images (earlier decision steps, oldest first), `[K, H, W, 3]`
    /// uint8 with `K <= 3` (a copy; `K = 0` for an anchor without context).
    fn context_images<'py>(&self, py: Python<'py>, anchor: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let i = self.resolve(anchor)?;
        let a = &self.set.anchors()[i];
        let (h, w) = (a.anchor.obs.height_px as usize, a.anchor.obs.width_px as usize);
        let c = a.context_images();
        let flat: Vec<u8> = c.iter().flat_map(|x| x.iter().copied()).collect();
        Ok(PyArray1::from_vec(py, flat).reshape([c.len(), h, w, 3])?.into_any())
    }

    /// The pixel oracle's gold output (protocol text) at `anchor` (None for GEAR-set anchors,
    /// which store only the gold action).
    fn gold_text(&self, anchor: &Bound<'_, PyAny>) -> PyResult<Option<String>> {
        let i = self.resolve(anchor)?;
        Ok(self.set.anchors()[i].gold.as_ref().map(|g| g.to_text()))
    }

    /// `anchor`'s `id`, `instruction`, `subtasks`, `history`, `gold_action`, `valid_cells`
    /// (of its goal map) and `map_note`.
    fn anchor_info<'py>(&self, py: Python<'py>, anchor: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let i = self.resolve(anchor)?;
        let a = &self.set.anchors()[i];
        let d = pyo3::types::PyDict::new(py);
        d.set_item("id", &a.id)?;
        d.set_item("instruction", &a.instruction)?;
        d.set_item("subtasks", a.subtasks.clone())?;
        d.set_item("history", a.history.clone())?;
        d.set_item("gold_action", a.anchor.gold_action.name())?;
        d.set_item("valid_cells", a.map.valid_count())?;
        d.set_item("map_note", a.map_note.clone())?;
        Ok(d.into_any())
    }

    /// The GEAR constants the set scores with, as JSON.
    #[getter]
    fn gear_config_json(&self) -> PyResult<String> {
        serde_json::to_string(self.set.gear_config())
            .map_err(|e| PyErr::new::<pyo3::exceptions::PyValueError, _>(e.to_string()))
    }
}

/// An 8-bit RGB PNG (what the data engine exports) as a `[H, W, 3]` uint8 array; `IoError` naming
/// the file when it cannot be read or is not such a PNG.
#[pyfunction]
pub fn read_png<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let p = path.clone();
    let (w, h, px) = enter_engine(py, move || {
        gvln_env::data::decode_png_rgb(&p).map_err(|reason| EnvError::Io {
            path: p.display().to_string(),
            message: reason,
        })
    })?;
    Ok(PyArray1::from_vec(py, px)
        .reshape([h as usize, w as usize, 3])?
        .into_any())
}

/// Group-relative advantages A_i = w·(r_i − r̄)/max(σ, ε_A) over consecutive groups of
/// `group_size` (σ the population standard deviation; w = 0 when every output of the group is
/// invalid or σ < τ_var, `w_wrong` when no decision is correct, else 1).
#[pyfunction]
#[pyo3(signature = (rewards, valid, correct, group_size, *, eps_a = 0.05, tau_var = 0.02, w_wrong = 0.40))]
#[allow(clippy::too_many_arguments)]
pub fn gear_advantages<'py>(
    py: Python<'py>,
    rewards: PyReadonlyArray1<'py, f64>,
    valid: Vec<bool>,
    correct: Vec<bool>,
    group_size: usize,
    eps_a: f64,
    tau_var: f64,
    w_wrong: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let r = rewards.as_slice()?.to_vec();
    if valid.len() != r.len() || correct.len() != r.len() {
        return Err(err(
            py,
            Kind::Shape,
            format!(
                "rewards has {} elements, valid {} and correct {}: they must match",
                r.len(),
                valid.len(),
                correct.len()
            ),
        ));
    }
    let a = enter_engine(py, move || {
        let cfg = GearConfig {
            group_size,
            eps_a,
            tau_var,
            w_wrong,
            ..Default::default()
        };
        cfg.validate().map_err(|e| match e {
            EnvError::Invalid(reason) => EnvError::Config {
                field: "gear".into(),
                reason,
            },
            e => e,
        })?;
        let samples: Vec<GroupSample> = r
            .iter()
            .zip(valid.iter().zip(&correct))
            .map(|(&reward, (&valid, &correct))| GroupSample { reward, valid, correct })
            .collect();
        advantages(&samples, &cfg)
    })?;
    Ok(PyArray1::from_vec(py, a))
}
