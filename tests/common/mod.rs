//! Shared by the CLI integration tests: run the built `gvln` binary.

use std::process::{Command, Output};

/// Runs `gvln args`, asserting it succeeded (stderr in the failure message); its output.
pub fn run_gvln(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_gvln"))
        .args(args)
        .output()
        .expect("run gvln");
    assert!(
        out.status.success(),
        "gvln {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// [`run_gvln`]'s stdout as text.
#[allow(dead_code)] // not every test binary that includes this module prints
pub fn gvln_stdout(args: &[&str]) -> String {
    String::from_utf8_lossy(&run_gvln(args).stdout).into_owned()
}
