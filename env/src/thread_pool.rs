//! The worker pools of every parallel entry point (CLI, vector envs, Python bindings), with one cap.

use crate::error::{EnvError, Result};

/// Most worker threads a pool takes. More is never useful on a machine this runs on, and a typo
/// such as `--threads 100000` would otherwise spend minutes creating threads.
pub const MAX_THREADS: usize = 1024;

/// A rayon pool of `num_threads` workers (`0` = one per core), or a config error naming
/// `num_threads` when it exceeds [`MAX_THREADS`] or the pool cannot be built.
pub fn thread_pool(num_threads: usize) -> Result<rayon::ThreadPool> {
    if num_threads > MAX_THREADS {
        return Err(EnvError::Config {
            field: "num_threads".into(),
            reason: format!("must be at most {MAX_THREADS} (0 = all cores), found {num_threads}"),
        });
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(num_threads)
        .build()
        .map_err(|e| EnvError::Config {
            field: "num_threads".into(),
            reason: format!("cannot build a pool of {num_threads} threads: {e}"),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pools_up_to_the_cap_and_refuses_beyond() {
        assert_eq!(thread_pool(3).unwrap().current_num_threads(), 3);
        let e = thread_pool(MAX_THREADS + 1).unwrap_err().to_string();
        assert!(e.contains("num_threads") && e.contains("1025"), "{e}");
    }
}
