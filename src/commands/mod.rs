//! One module per subcommand; each has an `Args` struct (clap) and a `run` function.
pub mod data;
pub mod drive;
pub mod episodes;
pub mod eval;
pub mod gear;
pub mod house;
pub mod planners;
pub mod render;
mod util;

pub use util::ExitCode;
