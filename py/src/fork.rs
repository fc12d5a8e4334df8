//! Fork safety. A rayon pool's worker threads do not survive `fork()`: a child that inherited a
//! batch would wait forever on threads that do not exist. `gvln/__init__.py` registers
//! [`_after_fork_in_child`] with `os.register_at_fork(after_in_child=...)`; it bumps a process-wide
//! generation, and every batch compares its [`PoolGuard`] with it before using its pool, rebuilding
//! the pool (and leaking the dead one, whose locks may be held by threads that vanished) when it
//! changed.

use std::sync::atomic::{AtomicU64, Ordering};

use pyo3::prelude::*;

use gvln_env::EnvError;

use crate::errors::map_env_error;

static FORK_GENERATION: AtomicU64 = AtomicU64::new(0);

/// Called in a forked child (registered by the package with `os.register_at_fork`): every
/// inherited batch rebuilds its thread pool before its next call.
#[pyfunction]
pub fn _after_fork_in_child() {
    FORK_GENERATION.fetch_add(1, Ordering::SeqCst);
}

/// How many forks this process descends from since the module was loaded (for tests).
#[pyfunction]
pub fn _fork_generation() -> u64 {
    FORK_GENERATION.load(Ordering::SeqCst)
}

/// The fork generation a batch's pool was built in.
#[derive(Debug)]
pub struct PoolGuard {
    generation: u64,
}

impl Default for PoolGuard {
    fn default() -> Self {
        Self::new()
    }
}

impl PoolGuard {
    /// A guard for a pool built now.
    pub fn new() -> Self {
        PoolGuard {
            generation: FORK_GENERATION.load(Ordering::SeqCst),
        }
    }

    /// Run `rebuild` if the process forked since the pool was built.
    pub fn check(&mut self, py: Python<'_>, rebuild: impl FnOnce() -> Result<(), EnvError>) -> PyResult<()> {
        let now = FORK_GENERATION.load(Ordering::SeqCst);
        if now != self.generation {
            rebuild().map_err(|e| map_env_error(py, e))?;
            self.generation = now;
        }
        Ok(())
    }
}
