//! `gvln._core`: the native module of the `gvln` Python package. Thin by construction: every
//! method extracts its arguments, then runs the Rust core through [`engine::enter_engine`]
//! (GIL released, panics caught, errors mapped by [`errors::map_env_error`]).
#![warn(missing_docs)]

pub mod convert;
pub mod decision_env;
pub mod engine;
pub mod errors;
pub mod evaluate;
pub mod fork;
pub mod gear_anchors;
pub mod planners;
pub mod vec_env;

use pyo3::prelude::*;

/// The native module.
#[pymodule(gil_used = false)]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<vec_env::PyVecEnv>()?;
    m.add_class::<decision_env::PyDecisionVecEnv>()?;
    m.add_class::<gear_anchors::PyGearAnchorSet>()?;
    m.add_function(wrap_pyfunction!(gear_anchors::gear_advantages, m)?)?;
    m.add_function(wrap_pyfunction!(gear_anchors::read_png, m)?)?;
    m.add_function(wrap_pyfunction!(fork::_after_fork_in_child, m)?)?;
    m.add_function(wrap_pyfunction!(fork::_fork_generation, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(planners::bench_planners, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::summarize, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::episode_ids, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::pixel_oracle_replies, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_THREADS", gvln_env::MAX_THREADS)?;
    Ok(())
}
