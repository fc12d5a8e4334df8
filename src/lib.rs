//! The `gvln` command-line tool's library half: subcommands, kept out of `main.rs` so integration
//! tests can call them.
#![warn(missing_docs)]

pub mod commands;

pub use gvln_env as env;
pub use gvln_scenes as scenes;
pub use gvln_sim as sim;
