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

/// `--threads N`: at least 1 (omit the flag for all cores; rayon would read 0 as "all" silently).
pub fn parse_threads(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1 (omit --threads for all cores)".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}
