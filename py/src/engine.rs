//! [`enter_engine`]: the one way binding code runs the Rust core (polars' `enter_polars`): the GIL is
//! released, panics are caught, and errors are mapped into the exception tree.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::prelude::*;

use gvln_env::EnvError;

use crate::errors::{err, map_env_error, Kind};

/// Run `f` without the GIL; map its error with [`map_env_error`] and a panic to `PanicError`.
/// Arguments must already be extracted into Rust values (the closure cannot touch Python objects).
pub fn enter_engine<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> Result<T, EnvError> + Send,
{
    match py.detach(|| catch_unwind(AssertUnwindSafe(f))) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(map_env_error(py, e)),
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic payload".into());
            Err(err(
                py,
                Kind::Panic,
                format!("gvln panicked (a bug, please report it): {msg}"),
            ))
        }
    }
}
