//! `gvln-env`: the VLN task on top of `gvln-sim` — episodes and instructions, VLN-CE metrics, the
//! grounded output protocol, the low-level executor, GEAR rewards, the data engine and the
//! closed-loop evaluator.
#![warn(missing_docs)]

pub mod data;
pub mod episode;
pub mod error;
pub mod eval;
pub mod executor;
pub mod gear;
pub mod instruction;
pub mod metrics;
pub mod planner;
pub mod policy;
pub mod protocol;
pub mod rl;
pub mod route;
pub mod task;
pub mod thread_pool;
pub mod vlm;

pub use error::{EnvError, Result};
pub use thread_pool::{thread_pool, MAX_THREADS};
