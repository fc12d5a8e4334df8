//! `gvln._core.evaluate`: the closed-loop evaluator of `gvln eval`, with a built-in policy
//! (`shortest-path`, `random`, `forward`, `pixel-oracle`), an HTTP VLM spec, or a Python callable
//! acting in primitive actions or in high-level decisions (protocol text or a structured dict).
//! Also `summarize` (the Rust summary of a record list, for merging shards), `episode_ids` and
//! `pixel_oracle_replies` (the oracle's text per decision, for replay tests).

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use rayon::prelude::*;
use serde::Deserialize;

use gvln_env::episode::{Episode, EpisodeSet, InstructionStyle};
use gvln_env::eval::{episode_house_seed, EpisodeRecord, EvalConfig, EvalReport, Evaluator};
use gvln_env::executor::{ExecutorConfig, PoseSource};
use gvln_env::metrics::{MetricsConfig, NdtwMode};
use gvln_env::policy::{
    BuiltinPolicy, DecisionInput, DecisionPolicy, DecisionPolicyFactory, DecisionReply, HttpPolicyFactory,
    PixelOracleFactory, Policy, PolicyFactory, StepInput,
};
use gvln_env::protocol::{
    build_messages, Action, Decision, PromptInput, RgbImage, Target, TurnDirection, COORD_MAX, MAX_CONTEXT_IMAGES,
    MAX_HISTORY_TURNS,
};
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, Split};
use gvln_env::vlm::HttpVlmClient;
use gvln_env::EnvError;
use gvln_sim::robot::{AgentConfig, PrimitiveAction};
use gvln_sim::sensor::DepthNoise;

use crate::engine::enter_engine;
use crate::errors::{err, Kind};

/// The first Python exception raised by a callable (policy or `on_episode`), re-raised after the
/// run as it was; once set, the remaining episodes fail fast instead of calling Python again.
type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

fn store(slot: &ErrorSlot, e: PyErr) -> String {
    let msg = e.to_string();
    slot.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(e);
    msg
}

fn failed(slot: &ErrorSlot) -> bool {
    slot.lock().unwrap_or_else(|p| p.into_inner()).is_some()
}

fn callable_name(callable: &Py<PyAny>) -> String {
    Python::attach(|py| {
        callable
            .bind(py)
            .getattr("__name__")
            .and_then(|n| n.extract::<String>())
            .unwrap_or_else(|_| "python".into())
    })
}

/// A primitive-action policy calling back into Python; the GIL is taken only for the call.
struct PyPolicyFactory {
    callable: Py<PyAny>,
    error: ErrorSlot,
}

struct PyPolicy {
    callable: Py<PyAny>,
    error: ErrorSlot,
    decisions: u32,
}

impl PolicyFactory for PyPolicyFactory {
    fn name(&self) -> String {
        callable_name(&self.callable)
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
        if failed(&self.error) {
            return Err(EnvError::Invalid("policy raised in another episode".into()));
        }
        self.decisions += 1;
        let obs = input
            .observation
            .ok_or_else(|| EnvError::Invalid("python policy needs observations".into()))?;
        let (h, w) = (obs.height_px as usize, obs.width_px as usize);
        // Ok(Err(what)): the policy returned something that is not an int (described)
        let result = Python::attach(|py| -> PyResult<Result<i64, String>> {
            let d = PyDict::new(py);
            d.set_item("rgb", PyArray1::from_slice(py, &obs.rgb).reshape([h, w, 3])?)?;
            d.set_item("depth", PyArray1::from_slice(py, &obs.depth_m).reshape([h, w, 1])?)?;
            d.set_item("instruction", &input.episode.instruction.text)?;
            d.set_item("episode_id", &input.episode.episode_id)?;
            d.set_item("step", input.step)?;
            let r = self.callable.bind(py).call1((d,))?;
            Ok(r.extract::<i64>().map_err(|_| {
                let repr = r.repr().map(|s| s.to_string()).unwrap_or_else(|_| "?".into());
                let ty = r
                    .get_type()
                    .name()
                    .map(|s| s.to_string())
                    .unwrap_or_else(|_| "?".into());
                format!("{repr} ({ty})")
            }))
        });
        const WANT: &str = "an int action in 0..=3 (0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT)";
        match result {
            Ok(Ok(a)) if (0..=3).contains(&a) => PrimitiveAction::from_index(a as u8).map_err(EnvError::from),
            Ok(Ok(a)) => Err(EnvError::Invalid(format!("the policy returned {a}, expected {WANT}"))),
            Ok(Err(what)) => Err(EnvError::Invalid(format!(
                "the policy returned {what}, expected {WANT}"
            ))),
            Err(e) => Err(EnvError::Invalid(format!("policy raised {}", store(&self.error, e)))),
        }
    }
    fn decisions(&self) -> u32 {
        self.decisions
    }
}

/// A high-level decision policy calling back into Python: per decision the callable gets the
/// prompt `gvln eval --policy http` would send (OpenAI chat messages) with the stitched RGB, and
/// returns the model's text or a structured decision dict.
struct PyDecisionFactory {
    callable: Py<PyAny>,
    error: ErrorSlot,
    with_messages: bool,
}

struct PyDecisionPolicy {
    callable: Py<PyAny>,
    error: ErrorSlot,
    with_messages: bool,
    instruction: String,
    subtasks: Vec<String>,
    /// Stitched RGB of the previous decisions, oldest first (width, height, pixels), as
    /// `HttpPolicy` keeps them.
    context: VecDeque<(u32, u32, Vec<u8>)>,
}

impl DecisionPolicyFactory for PyDecisionFactory {
    fn name(&self) -> String {
        callable_name(&self.callable)
    }

    fn make(&self, episode: &Episode, _agent: &AgentConfig, _seed: u64) -> gvln_env::Result<Box<dyn DecisionPolicy>> {
        let mut subtasks: Vec<String> = episode.instruction.subtasks.iter().map(|s| s.text.clone()).collect();
        if subtasks.is_empty() {
            // As HttpPolicy: real VLN-CE episodes carry no decomposition.
            subtasks.push(episode.instruction.text.clone());
        }
        Ok(Box::new(PyDecisionPolicy {
            callable: Python::attach(|py| self.callable.clone_ref(py)),
            error: self.error.clone(),
            with_messages: self.with_messages,
            instruction: episode.instruction.text.clone(),
            subtasks,
            context: VecDeque::with_capacity(MAX_CONTEXT_IMAGES),
        }))
    }
}

impl PyDecisionPolicy {
    /// The chat messages as JSON (built without the GIL: PNG encoding is the expensive part).
    fn messages_json(&self, input: &DecisionInput, history: &[String]) -> gvln_env::Result<String> {
        let obs = input.observation;
        let bad = |e: gvln_env::protocol::PromptError| EnvError::Invalid(format!("building the prompt: {e}"));
        let current = RgbImage::new(obs.width_px, obs.height_px, &obs.rgb).map_err(bad)?;
        let context: Vec<RgbImage> = self
            .context
            .iter()
            .map(|(w, h, px)| RgbImage::new(*w, *h, px))
            .collect::<Result<_, _>>()
            .map_err(bad)?;
        let messages = build_messages(&PromptInput {
            instruction: &self.instruction,
            subtasks: &self.subtasks,
            history,
            context_images: &context,
            current,
        })
        .map_err(bad)?;
        serde_json::to_string(&messages).map_err(|e| EnvError::Invalid(e.to_string()))
    }
}

impl DecisionPolicy for PyDecisionPolicy {
    fn decide(&mut self, input: &DecisionInput) -> gvln_env::Result<DecisionReply> {
        if failed(&self.error) {
            return Err(EnvError::Invalid("policy raised in another episode".into()));
        }
        // Structured decisions may carry no reasoning; an empty turn is not a prompt turn.
        let history: Vec<String> = input.history.iter().filter(|t| !t.trim().is_empty()).cloned().collect();
        let history = &history[history.len().saturating_sub(MAX_HISTORY_TURNS)..];
        let messages = if self.with_messages {
            Some(self.messages_json(input, history)?)
        } else {
            None
        };
        let obs = input.observation;
        let (h, w) = (obs.height_px as usize, obs.width_px as usize);
        let result = Python::attach(|py| -> PyResult<DecisionReply> {
            let d = PyDict::new(py);
            match &messages {
                Some(m) => d.set_item("messages", py.import("json")?.call_method1("loads", (m,))?)?,
                None => d.set_item("messages", py.None())?,
            }
            d.set_item("rgb", PyArray1::from_slice(py, &obs.rgb).reshape([h, w, 3])?)?;
            d.set_item("instruction", &self.instruction)?;
            d.set_item("subtasks", PyList::new(py, &self.subtasks)?)?;
            d.set_item("history", PyList::new(py, history)?)?;
            d.set_item("episode_id", &input.episode.episode_id)?;
            d.set_item("decision_index", input.decision_index)?;
            d.set_item("step", input.step)?;
            let out = self.callable.bind(py).call1((d,))?;
            if let Ok(s) = out.cast::<PyString>() {
                return Ok(DecisionReply::Text(s.to_str()?.to_owned()));
            }
            if let Ok(dict) = out.cast::<PyDict>() {
                return decision_from_dict(dict, &self.instruction)
                    .map(DecisionReply::Structured)
                    .map_err(|m| err(py, Kind::Invalid, m));
            }
            Err(err(
                py,
                Kind::Invalid,
                format!(
                    "decision policy returned {}; expected the model's text (str) or a decision dict \
                     such as {{\"kind\": \"MOVE\", \"point\": [x, y]}}",
                    out.get_type().name()?
                ),
            ))
        });
        let reply = result.map_err(|e| EnvError::Invalid(format!("policy raised {}", store(&self.error, e))))?;
        // The current image joins the context only after its own prompt was built.
        if self.context.len() == MAX_CONTEXT_IMAGES {
            self.context.pop_front();
        }
        self.context.push_back((obs.width_px, obs.height_px, obs.rgb.clone()));
        Ok(reply)
    }
}

/// A structured decision from `{"kind": "MOVE", "point": [x, y]}`, `{"kind": "TURN", "direction":
/// "left" | "right" | "around"[, "point": [x, y]]}` or `{"kind": "STOP"}`, with optional `label`
/// (of the target, default "target"), `subtask` (default the instruction) and `think` (default
/// empty). Points are normalized integers in [0, 1000]. Anything else is an error naming the key.
fn decision_from_dict(d: &Bound<'_, PyDict>, instruction: &str) -> Result<Decision, String> {
    const KEYS: [&str; 6] = ["kind", "point", "direction", "label", "subtask", "think"];
    let mut get = BTreeMap::new();
    for (k, v) in d.iter() {
        let k: String = k
            .extract()
            .map_err(|_| "decision dict keys must be strings".to_string())?;
        if !KEYS.contains(&k.as_str()) {
            return Err(format!(
                "decision dict has unknown key {k:?}; expected keys among {KEYS:?}"
            ));
        }
        get.insert(k, v);
    }
    let text = |key: &str| -> Result<Option<String>, String> {
        get.get(key)
            .map(|v| {
                v.extract::<String>()
                    .map_err(|_| format!("decision {key:?} must be a str"))
            })
            .transpose()
    };
    let kind = text("kind")?.ok_or("decision dict needs \"kind\": \"MOVE\", \"TURN\" or \"STOP\"")?;
    let point = match get.get("point") {
        None => None,
        Some(v) => {
            let xy: Vec<i64> = v
                .extract()
                .map_err(|_| format!("decision \"point\" must be [x, y] integers, got {v}"))?;
            let [x, y] = xy[..] else {
                return Err(format!("decision \"point\" must have 2 integers, got {}", xy.len()));
            };
            let max = i64::from(COORD_MAX);
            if !(0..=max).contains(&x) || !(0..=max).contains(&y) {
                return Err(format!("decision \"point\" {xy:?} is outside [0, {COORD_MAX}]^2"));
            }
            Some([x as u16, y as u16])
        }
    };
    let label = text("label")?.unwrap_or_else(|| "target".into());
    if label.trim().is_empty() {
        return Err("decision \"label\" is empty".into());
    }
    let target = point.map(|point| Target {
        label: label.clone(),
        point,
    });
    let direction = text("direction")?;
    let action = match kind.as_str() {
        "MOVE" => {
            if direction.is_some() {
                return Err("a MOVE decision takes no \"direction\"".into());
            }
            Action::Move {
                target: target.ok_or("a MOVE decision needs \"point\": [x, y]")?,
            }
        }
        "TURN" => {
            let direction = match direction.as_deref() {
                Some("left") => TurnDirection::Left,
                Some("right") => TurnDirection::Right,
                Some("around") => TurnDirection::Around,
                Some(o) => return Err(format!("TURN \"direction\" {o:?} must be left, right or around")),
                None => return Err("a TURN decision needs \"direction\": left, right or around".into()),
            };
            Action::Turn { direction, target }
        }
        "STOP" => {
            if target.is_some() || direction.is_some() {
                return Err("a STOP decision takes no \"point\" or \"direction\"".into());
            }
            Action::Stop
        }
        o => return Err(format!("decision \"kind\" {o:?} must be MOVE, TURN or STOP")),
    };
    Ok(Decision {
        subtask: text("subtask")?.unwrap_or_else(|| instruction.to_string()),
        action,
        think: text("think")?.unwrap_or_default(),
        groundings: Vec::new(),
    })
}

/// `{"http": {...}}`: an OpenAI-compatible server, each process building its own client.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct HttpSpec {
    base_url: String,
    model: String,
    #[serde(default)]
    timeout_s: Option<f64>,
    #[serde(default)]
    retries: Option<u32>,
    #[serde(default)]
    temperature: Option<f32>,
    #[serde(default)]
    max_tokens: Option<u32>,
    #[serde(default)]
    seed: Option<u64>,
}

impl HttpSpec {
    fn factory(&self) -> gvln_env::Result<HttpPolicyFactory> {
        let mut client = HttpVlmClient::new(self.base_url.clone(), self.model.clone());
        if let Some(t) = self.timeout_s {
            client.timeout = HttpVlmClient::timeout_from_secs(t).map_err(|reason| EnvError::Config {
                field: "http.timeout_s".into(),
                reason,
            })?;
        }
        client.retries = self.retries.unwrap_or(client.retries);
        client.temperature = self.temperature.unwrap_or(client.temperature);
        client.max_tokens = self.max_tokens.unwrap_or(client.max_tokens);
        client.seed = self.seed.or(client.seed);
        client.validate().map_err(|e| EnvError::Config {
            field: "http".into(),
            reason: e.to_string(),
        })?;
        Ok(HttpPolicyFactory::new(Arc::new(client), format!("http:{}", self.model)))
    }
}

/// The policy an evaluation runs.
enum Chosen {
    Builtin(BuiltinPolicy),
    PixelOracle(PixelOracleFactory),
    Http(HttpPolicyFactory),
    PyPrimitive(PyPolicyFactory),
    PyDecision(PyDecisionFactory),
}

impl Chosen {
    fn name(&self) -> String {
        match self {
            Chosen::Builtin(p) => p.name(),
            Chosen::PixelOracle(f) => f.name(),
            Chosen::Http(f) => f.name(),
            Chosen::PyPrimitive(f) => f.name(),
            Chosen::PyDecision(f) => f.name(),
        }
    }

    fn error_slot(&self) -> Option<&ErrorSlot> {
        match self {
            Chosen::PyPrimitive(f) => Some(&f.error),
            Chosen::PyDecision(f) => Some(&f.error),
            _ => None,
        }
    }

    fn run(&self, evaluator: &Evaluator, set: &EpisodeSet) -> gvln_env::Result<EvalReport> {
        match self {
            Chosen::Builtin(p) => evaluator.run(set, p, None),
            Chosen::PyPrimitive(f) => evaluator.run(set, f, None),
            Chosen::PixelOracle(f) => evaluator.run_decisions(set, f, None),
            Chosen::Http(f) => evaluator.run_decisions(set, f, None),
            Chosen::PyDecision(f) => evaluator.run_decisions(set, f, None),
        }
    }
}

/// Which episodes, and how they run (the keyword arguments shared by every binding here).
#[derive(Clone, Debug)]
struct EvalArgs {
    split: String,
    episodes: usize,
    seed: u64,
    task: String,
    style: String,
    rig: String,
    depth_noise: String,
    pose: String,
    episode_ids: Option<Vec<String>>,
    /// Exact DTW (the default) or VLN-CE's FastDTW (`gvln eval --fastdtw`).
    ndtw: NdtwMode,
}

impl EvalArgs {
    /// The generated episodes of `split` (`episodes` of them from `seed`, as `gvln eval`), then the
    /// `episode_ids` among them, in generation order.
    fn episode_set(&self) -> gvln_env::Result<EpisodeSet> {
        let agent = AgentConfig::preset(&self.task)?;
        let style = match self.style.as_str() {
            "r2r" => InstructionStyle::R2r,
            "rxr" => InstructionStyle::Rxr,
            s => {
                return Err(EnvError::Config {
                    field: "style".into(),
                    reason: format!("unknown style {s:?}; expected r2r or rxr"),
                })
            }
        };
        let split = Split::parse(&self.split)?;
        if self.episodes == 0 {
            return Err(EnvError::Config {
                field: "episodes".into(),
                reason: "must be >= 1".into(),
            });
        }
        let key = (
            self.split.clone(),
            self.episodes,
            self.seed,
            self.task.clone(),
            self.style.clone(),
        );
        let set = match generated_set_cache(&key) {
            Some(set) => set,
            None => {
                let gen = EpisodeGenerator::new(EpisodeGenConfig {
                    agent,
                    ..Default::default()
                })?;
                let set = Arc::new(gen.generate(split, self.episodes, style, self.seed)?);
                remember_generated_set(key, set.clone());
                set
            }
        };
        match &self.episode_ids {
            None => Ok(EpisodeSet::clone(&set)),
            Some(ids) => select(&set, ids, &self.split),
        }
    }

    fn evaluator(&self) -> gvln_env::Result<Evaluator> {
        Evaluator::new(EvalConfig {
            metrics: MetricsConfig {
                ndtw_mode: self.ndtw,
                ..Default::default()
            },
            agent: AgentConfig::preset(&self.task)?,
            rig: self.rig.clone(),
            depth_noise: DepthNoise::preset(&self.depth_noise)?,
            seed: self.seed,
            executor: ExecutorConfig {
                pose: PoseSource::parse(&self.pose)?,
                ..Default::default()
            },
            ..Default::default()
        })
    }
}

/// (split, episodes, seed, task, style) of a generated set.
type SetKey = (String, usize, u64, String, String);

/// The last few generated sets: generation is deterministic, and a process evaluating shard after
/// shard of one set (a Ray actor) would otherwise regenerate it for every shard.
static GENERATED_SETS: Mutex<Vec<(SetKey, Arc<EpisodeSet>)>> = Mutex::new(Vec::new());
const GENERATED_SETS_KEPT: usize = 4;

fn generated_set_cache(key: &SetKey) -> Option<Arc<EpisodeSet>> {
    let cache = GENERATED_SETS.lock().unwrap_or_else(|p| p.into_inner());
    cache.iter().find(|(k, _)| k == key).map(|(_, s)| s.clone())
}

fn remember_generated_set(key: SetKey, set: Arc<EpisodeSet>) {
    let mut cache = GENERATED_SETS.lock().unwrap_or_else(|p| p.into_inner());
    cache.retain(|(k, _)| *k != key);
    if cache.len() == GENERATED_SETS_KEPT {
        cache.remove(0);
    }
    cache.push((key, set));
}

/// The episodes of `set` whose ids are in `ids` (set order kept); unknown or repeated ids are errors.
fn select(set: &EpisodeSet, ids: &[String], split: &str) -> gvln_env::Result<EpisodeSet> {
    let bad = |reason: String| EnvError::Config {
        field: "episode_ids".into(),
        reason,
    };
    if ids.is_empty() {
        return Err(bad("is empty; give at least one id (or None for every episode)".into()));
    }
    let mut wanted = BTreeSet::new();
    for id in ids {
        if !wanted.insert(id.as_str()) {
            return Err(bad(format!("id {id:?} is given twice")));
        }
    }
    let known: BTreeSet<&str> = set.episodes.iter().map(|e| e.episode_id.as_str()).collect();
    if let Some(id) = wanted.iter().find(|id| !known.contains(**id)) {
        return Err(bad(format!(
            "id {id:?} is not among the {} generated episodes of split {split} (raise `episodes`?)",
            set.episodes.len()
        )));
    }
    let episodes: Vec<Episode> = set
        .episodes
        .iter()
        .filter(|e| wanted.contains(e.episode_id.as_str()))
        .cloned()
        .collect();
    let ground_truth = set
        .ground_truth
        .iter()
        .filter(|(id, _)| wanted.contains(id.as_str()))
        .map(|(id, g)| (id.clone(), g.clone()))
        .collect();
    Ok(EpisodeSet {
        episodes,
        word_list: set.word_list.clone(),
        ground_truth,
    })
}

/// Called with each house's records as they finish (the `on_episode` bridge).
type GroupHook<'a> = dyn Fn(&[EpisodeRecord]) -> gvln_env::Result<()> + Sync + 'a;

/// Run `chosen` on `set`. Without `on_group` this is exactly `gvln eval`'s call. With it, the
/// houses run as separate evaluations in parallel (each house context is built once either way,
/// and every episode is seeded from the evaluation seed and its id alone), `on_group` gets each
/// house's records as soon as they exist, and the report is assembled from the records in set
/// order — the same numbers.
fn run_streaming(
    chosen: &Chosen,
    evaluator: &Evaluator,
    set: &EpisodeSet,
    on_group: Option<&GroupHook>,
) -> gvln_env::Result<EvalReport> {
    let Some(on_group) = on_group else {
        return chosen.run(evaluator, set);
    };
    let t0 = std::time::Instant::now();
    let mut by_house: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (i, ep) in set.episodes.iter().enumerate() {
        by_house.entry(episode_house_seed(ep)?).or_default().push(i);
    }
    let groups: Vec<Vec<usize>> = by_house.into_values().collect();
    let done: Vec<Vec<(usize, EpisodeRecord)>> = groups
        .par_iter()
        .map(|idx| -> gvln_env::Result<Vec<(usize, EpisodeRecord)>> {
            let episodes: Vec<Episode> = idx.iter().map(|&i| set.episodes[i].clone()).collect();
            let ground_truth = episodes
                .iter()
                .filter_map(|e| {
                    set.ground_truth
                        .get(&e.episode_id)
                        .map(|g| (e.episode_id.clone(), g.clone()))
                })
                .collect();
            let sub = EpisodeSet {
                episodes,
                word_list: set.word_list.clone(),
                ground_truth,
            };
            let report = chosen.run(evaluator, &sub)?;
            on_group(&report.records)?;
            Ok(idx.iter().copied().zip(report.records).collect())
        })
        .collect::<gvln_env::Result<_>>()?;
    let mut records: Vec<Option<EpisodeRecord>> = vec![None; set.episodes.len()];
    for (i, r) in done.into_iter().flatten() {
        records[i] = Some(r);
    }
    let records = records.into_iter().map(|r| r.expect("every episode ran")).collect();
    EvalReport::from_records(chosen.name(), records, t0.elapsed().as_secs_f64())
}

fn records_to_py<'py>(py: Python<'py>, records: &[EpisodeRecord]) -> PyResult<Bound<'py, PyList>> {
    let json = serde_json::to_string(records).map_err(|e| err(py, Kind::Invalid, e.to_string()))?;
    Ok(py
        .import("json")?
        .call_method1("loads", (json,))?
        .cast_into::<PyList>()?)
}

/// The `ndtw` keyword: `"exact"` or `"fastdtw"`.
fn parse_ndtw(ndtw: &str) -> gvln_env::Result<NdtwMode> {
    match ndtw {
        "exact" => Ok(NdtwMode::Exact),
        "fastdtw" => Ok(NdtwMode::FastDtw),
        other => Err(EnvError::Config {
            field: "ndtw".into(),
            reason: format!("unknown DTW {other:?}; expected \"exact\" or \"fastdtw\""),
        }),
    }
}

/// Evaluate `policy` on the generated episodes of `split` and return the summary dict of
/// `gvln eval --json` (plus the per-episode records when `return_episodes`).
#[pyfunction]
#[pyo3(signature = (policy = None, *, split = "val_unseen", episodes = 100, seed = 0, task = "r2r_ce", style = "r2r",
                    rig = "groundingvln", depth_noise = "none", num_threads = 0, policy_name = "shortest-path",
                    policy_kind = "primitive", pose = "gt", episode_ids = None, return_episodes = false,
                    on_episode = None, with_messages = true, ndtw = "exact"))]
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
    policy_kind: &str,
    pose: &str,
    episode_ids: Option<Vec<String>>,
    return_episodes: bool,
    on_episode: Option<Py<PyAny>>,
    with_messages: bool,
    ndtw: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let config = |msg: String| err(py, Kind::Config, msg);
    let chosen = match policy {
        Some(p) if p.is_callable() => {
            let (callable, error) = (p.clone().unbind(), Arc::new(Mutex::new(None)));
            match policy_kind {
                "primitive" => Chosen::PyPrimitive(PyPolicyFactory { callable, error }),
                "decision" => Chosen::PyDecision(PyDecisionFactory {
                    callable,
                    error,
                    with_messages,
                }),
                k => {
                    return Err(config(format!(
                        "policy_kind {k:?} must be \"primitive\" or \"decision\""
                    )))
                }
            }
        }
        Some(p) => {
            let spec = p.cast::<PyDict>().ok().and_then(|d| d.get_item("http").ok().flatten());
            match (spec, p.len().ok()) {
                (Some(spec), Some(1)) => {
                    let json: String = py.import("json")?.call_method1("dumps", (spec,))?.extract()?;
                    let spec: HttpSpec = serde_json::from_str(&json).map_err(|e| {
                        config(format!(
                            "http policy spec: {e}; expected {{\"http\": {{\"base_url\": \"http://host:port\", \
                             \"model\": NAME}}}} with optional timeout_s, retries, temperature, max_tokens, seed"
                        ))
                    })?;
                    Chosen::Http(spec.factory().map_err(|e| crate::errors::map_env_error(py, e))?)
                }
                _ => {
                    return Err(config(format!(
                        "policy must be a built-in name, an {{\"http\": {{...}}}} spec or a callable, got {}",
                        p.get_type().name()?
                    )))
                }
            }
        }
        None if policy_name == "pixel-oracle" => Chosen::PixelOracle(PixelOracleFactory::default()),
        None => Chosen::Builtin(BuiltinPolicy::parse(policy_name).map_err(|_| {
            config(format!(
                "unknown policy {policy_name:?}; expected one of shortest-path, random, forward, pixel-oracle"
            ))
        })?),
    };
    let args = EvalArgs {
        split: split.into(),
        episodes,
        seed,
        task: task.into(),
        style: style.into(),
        rig: rig.into(),
        depth_noise: depth_noise.into(),
        pose: pose.into(),
        episode_ids,
        ndtw: parse_ndtw(ndtw).map_err(|e| config(e.to_string()))?,
    };
    let callback_error: ErrorSlot = Arc::new(Mutex::new(None));
    let on_group = |records: &[EpisodeRecord]| -> gvln_env::Result<()> {
        let Some(cb) = &on_episode else { return Ok(()) };
        Python::attach(|py| -> PyResult<()> {
            for r in records_to_py(py, records)?.iter() {
                cb.bind(py).call1((r,))?;
            }
            Ok(())
        })
        .map_err(|e| EnvError::Invalid(format!("on_episode raised {}", store(&callback_error, e))))
    };
    let streaming = on_episode.is_some();
    let chosen_ref = &chosen;
    let report = enter_engine(py, move || -> gvln_env::Result<EvalReport> {
        let set = args.episode_set()?;
        let evaluator = args.evaluator()?;
        let pool = gvln_env::thread_pool(num_threads)?;
        let hook: Option<&GroupHook> = if streaming { Some(&on_group) } else { None };
        pool.install(|| run_streaming(chosen_ref, &evaluator, &set, hook))
    });
    for slot in chosen.error_slot().into_iter().chain([&callback_error]) {
        if let Some(e) = slot.lock().unwrap_or_else(|p| p.into_inner()).take() {
            return Err(e);
        }
    }
    let report = report?;
    let summary = report
        .summary_json()
        .and_then(|v| serde_json::to_string(&v).map_err(|e| EnvError::Invalid(e.to_string())))
        .map_err(|e| crate::errors::map_env_error(py, e))?;
    let summary = py.import("json")?.call_method1("loads", (summary,))?;
    if return_episodes {
        let records = records_to_py(py, &report.records)?;
        return Ok((summary, records).into_pyobject(py)?.into_any());
    }
    Ok(summary)
}

/// The summary dict of `records` (episode dicts as `evaluate(..., return_episodes=True)` gives
/// them, in episode-set order), computed by the same Rust code as an evaluation's summary.
#[pyfunction]
#[pyo3(signature = (records, *, policy = "python", seconds = 0.0))]
pub fn summarize<'py>(
    py: Python<'py>,
    records: &Bound<'py, PyAny>,
    policy: &str,
    seconds: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let json: String = py.import("json")?.call_method1("dumps", (records,))?.extract()?;
    let mut de = serde_json::Deserializer::from_str(&json);
    let records: Vec<EpisodeRecord> = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        err(
            py,
            Kind::Invalid,
            format!("episode records: at {}: {}", e.path(), e.inner()),
        )
    })?;
    let policy = policy.to_string();
    let summary = enter_engine(py, move || {
        let v = EvalReport::from_records(policy, records, seconds)?.summary_json()?;
        serde_json::to_string(&v).map_err(|e| EnvError::Invalid(e.to_string()))
    })?;
    py.import("json")?.call_method1("loads", (summary,))
}

/// The ids of the `episodes` generated episodes of `split` from `seed`, in set order (what
/// `episode_ids` selects from).
#[pyfunction]
#[pyo3(signature = (*, split = "val_unseen", episodes = 100, seed = 0, task = "r2r_ce", style = "r2r"))]
pub fn episode_ids(
    py: Python<'_>,
    split: &str,
    episodes: usize,
    seed: u64,
    task: &str,
    style: &str,
) -> PyResult<Vec<String>> {
    let args = EvalArgs {
        split: split.into(),
        episodes,
        seed,
        task: task.into(),
        style: style.into(),
        rig: String::new(),
        depth_noise: String::new(),
        pose: String::new(),
        episode_ids: None,
        ndtw: NdtwMode::Exact,
    };
    enter_engine(py, move || {
        Ok(args.episode_set()?.episodes.into_iter().map(|e| e.episode_id).collect())
    })
}

/// Wraps a decision factory and records every text reply per episode.
struct Recording {
    inner: PixelOracleFactory,
    log: Arc<Mutex<BTreeMap<String, Vec<String>>>>,
}

struct RecordingPolicy {
    inner: Box<dyn DecisionPolicy>,
    episode_id: String,
    log: Arc<Mutex<BTreeMap<String, Vec<String>>>>,
}

impl DecisionPolicyFactory for Recording {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn make(&self, episode: &Episode, agent: &AgentConfig, seed: u64) -> gvln_env::Result<Box<dyn DecisionPolicy>> {
        Ok(Box::new(RecordingPolicy {
            inner: self.inner.make(episode, agent, seed)?,
            episode_id: episode.episode_id.clone(),
            log: self.log.clone(),
        }))
    }
}

impl DecisionPolicy for RecordingPolicy {
    fn decide(&mut self, input: &DecisionInput) -> gvln_env::Result<DecisionReply> {
        let reply = self.inner.decide(input)?;
        if let DecisionReply::Text(t) = &reply {
            let mut log = self.log.lock().unwrap_or_else(|p| p.into_inner());
            log.entry(self.episode_id.clone()).or_default().push(t.clone());
        }
        Ok(reply)
    }
}

/// The text of every decision the `pixel-oracle` policy makes, per episode id in decision order,
/// under the same arguments as [`evaluate`] (a replay of these texts is the same evaluation).
#[pyfunction]
#[pyo3(signature = (*, split = "val_unseen", episodes = 100, seed = 0, task = "r2r_ce", style = "r2r",
                    rig = "groundingvln", depth_noise = "none", pose = "gt", episode_ids = None, num_threads = 0))]
#[allow(clippy::too_many_arguments)]
pub fn pixel_oracle_replies(
    py: Python<'_>,
    split: &str,
    episodes: usize,
    seed: u64,
    task: &str,
    style: &str,
    rig: &str,
    depth_noise: &str,
    pose: &str,
    episode_ids: Option<Vec<String>>,
    num_threads: usize,
) -> PyResult<BTreeMap<String, Vec<String>>> {
    let args = EvalArgs {
        split: split.into(),
        episodes,
        seed,
        task: task.into(),
        style: style.into(),
        rig: rig.into(),
        depth_noise: depth_noise.into(),
        pose: pose.into(),
        episode_ids,
        ndtw: NdtwMode::Exact,
    };
    enter_engine(py, move || {
        let set = args.episode_set()?;
        let evaluator = args.evaluator()?;
        let factory = Recording {
            inner: PixelOracleFactory::default(),
            log: Arc::new(Mutex::new(BTreeMap::new())),
        };
        gvln_env::thread_pool(num_threads)?.install(|| evaluator.run_decisions(&set, &factory, None))?;
        let log = factory.log.lock().unwrap_or_else(|p| p.into_inner()).clone();
        Ok(log)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ndtw_keyword_reaches_the_evaluators_metrics() {
        let args = |ndtw| EvalArgs {
            split: "val_unseen".into(),
            episodes: 1,
            seed: 0,
            task: "r2r_ce".into(),
            style: "r2r".into(),
            rig: "r2r_ce".into(),
            depth_noise: "none".into(),
            pose: "gt".into(),
            episode_ids: None,
            ndtw,
        };
        for (name, mode) in [("exact", NdtwMode::Exact), ("fastdtw", NdtwMode::FastDtw)] {
            let e = args(parse_ndtw(name).unwrap()).evaluator().unwrap();
            assert_eq!(e.config().metrics.ndtw_mode, mode, "{name}");
        }
        assert!(parse_ndtw("dtw").unwrap_err().to_string().contains("ndtw"));
    }
}
