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

pub use gvln_env::MAX_THREADS;

/// `--threads N`: 1..=[`MAX_THREADS`] (omit the flag for all cores; rayon would read 0 as "all"
/// silently).
pub fn parse_threads(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1 (omit --threads for all cores)".into()),
        Ok(n) if n > MAX_THREADS => Err(format!("must be at most {MAX_THREADS}, found {n}")),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

/// A count flag (`--episodes`, `--count`, `--houses`, `--pairs`): at least 1, since a run over
/// nothing has nothing to report.
pub fn parse_count(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("{e} (a whole number of at least 1)")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_start_at_one() {
        assert_eq!(parse_count("3"), Ok(3));
        assert!(parse_count("0").unwrap_err().contains("at least 1"));
        assert!(parse_count("-1").is_err());
    }

    #[test]
    fn thread_counts_outside_one_to_the_cap_are_refused() {
        assert_eq!(parse_threads("1"), Ok(1));
        assert_eq!(parse_threads(&MAX_THREADS.to_string()), Ok(MAX_THREADS));
        assert!(parse_threads("0").unwrap_err().contains("at least 1"));
        let m = parse_threads("100000").unwrap_err();
        assert!(m.contains("at most 1024") && m.contains("100000"), "{m}");
        assert!(parse_threads("two").is_err());
    }
}
