//! The exception tree rooted at `gvln.GvlnError`, and the one mapping from core errors to it.
//!
//! ```text
//! GvlnError(Exception)
//! ├── ConfigError(GvlnError, ValueError)        bad config value, unknown preset/split/policy
//! ├── ShapeError(GvlnError, ValueError)         wrong array shape, dtype or length
//! ├── InvalidInputError(GvlnError, ValueError)  malformed input, out-of-range value, wrong call order
//! ├── SimulationError(GvlnError)                the simulator failed (unreachable goal, ...)
//! ├── GvlnIOError(GvlnError, OSError)           reading or writing a file failed
//! └── PanicError(GvlnError)                     a Rust panic (a bug: please report it)
//! ```

use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

use gvln_env::EnvError;
use gvln_scenes::SceneError;
use gvln_sim::SimError;

pyo3::create_exception!(gvln, GvlnError, PyException, "Root of every error raised by gvln.");

/// The classes below `GvlnError`, built once with `type(name, bases, dict)` because two of them
/// need two bases (`GvlnError` and a builtin), which `create_exception!` cannot express.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Bad configuration.
    Config,
    /// Wrong array shape or dtype.
    Shape,
    /// Malformed input or wrong call order.
    Invalid,
    /// Simulator failure.
    Simulation,
    /// File IO.
    Io,
    /// A caught Rust panic.
    Panic,
}

impl Kind {
    /// Every kind with its class name, extra builtin base and docstring.
    pub const ALL: [(Kind, &'static str, &'static str); 6] = [
        (
            Kind::Config,
            "ConfigError",
            "A configuration value is invalid (unknown preset, split, out-of-range field).",
        ),
        (
            Kind::Shape,
            "ShapeError",
            "An array has the wrong shape, dtype or length.",
        ),
        (
            Kind::Invalid,
            "InvalidInputError",
            "An input is malformed, out of range, or a call came in the wrong order.",
        ),
        (Kind::Simulation, "SimulationError", "The simulator failed."),
        (Kind::Io, "GvlnIOError", "Reading or writing a file failed."),
        (Kind::Panic, "PanicError", "A Rust panic was caught (a bug in gvln)."),
    ];

    fn index(self) -> usize {
        Kind::ALL.iter().position(|(k, _, _)| *k == self).expect("listed")
    }
}

static CLASSES: [PyOnceLock<Py<PyType>>; 6] = [const { PyOnceLock::new() }; 6];

/// The Python class of `kind`.
pub fn class(py: Python<'_>, kind: Kind) -> PyResult<&Bound<'_, PyType>> {
    let i = kind.index();
    let cell = CLASSES[i].get_or_try_init(py, || -> PyResult<Py<PyType>> {
        let (_, name, doc) = Kind::ALL[i];
        let root = py.get_type::<GvlnError>();
        let bases = match kind {
            Kind::Config | Kind::Shape | Kind::Invalid => {
                PyTuple::new(py, [root.into_any(), py.get_type::<PyValueError>().into_any()])?
            }
            Kind::Io => PyTuple::new(py, [root.into_any(), py.get_type::<PyOSError>().into_any()])?,
            Kind::Simulation | Kind::Panic => PyTuple::new(py, [root.into_any()])?,
        };
        let dict = PyDict::new(py);
        dict.set_item("__module__", "gvln")?;
        dict.set_item("__doc__", doc)?;
        let cls = py.get_type::<PyType>().call1((name, bases, dict))?;
        Ok(cls.cast_into::<PyType>()?.unbind())
    })?;
    Ok(cell.bind(py))
}

/// A `PyErr` of `kind` carrying `msg`.
pub fn err(py: Python<'_>, kind: Kind, msg: impl Into<String>) -> PyErr {
    match class(py, kind) {
        Ok(cls) => PyErr::from_type(cls.clone(), msg.into()),
        Err(e) => e,
    }
}

fn sim_kind(e: &SimError) -> Kind {
    match e {
        SimError::Config { .. } => Kind::Config,
        SimError::BufferSize { .. } => Kind::Shape,
        SimError::OutOfRange(_) => Kind::Invalid,
        SimError::Unreachable(_) => Kind::Simulation,
        SimError::Scene(s) => scene_kind(s),
        SimError::Io { .. } => Kind::Io,
    }
}

fn scene_kind(e: &SceneError) -> Kind {
    match e {
        SceneError::Invalid { .. } | SceneError::Spec { .. } => Kind::Config,
        SceneError::Io { .. } => Kind::Io,
        _ => Kind::Simulation,
    }
}

/// The single mapping of core errors into the exception tree.
pub fn map_env_error(py: Python<'_>, e: EnvError) -> PyErr {
    let kind = match &e {
        EnvError::Config { .. } => Kind::Config,
        EnvError::Invalid(_) => Kind::Invalid,
        EnvError::Sim(s) => sim_kind(s),
        EnvError::Scene(s) => scene_kind(s),
        EnvError::Io { .. } => Kind::Io,
    };
    err(py, kind, e.to_string())
}

/// Add `GvlnError` and its subclasses to module `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("GvlnError", py.get_type::<GvlnError>())?;
    for (kind, name, _) in Kind::ALL {
        m.add(name, class(py, kind)?)?;
    }
    Ok(())
}
