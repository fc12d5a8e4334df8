//! `gvln`: houses, physics, rendering and VLN evaluation from the command line.
use clap::{Parser, Subcommand};

use gvln::commands;

/// Grounded vision-and-language navigation in continuous environments, on a CPU.
#[derive(Parser)]
#[command(name = "gvln", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// Parsed once at start-up: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Grounded CoT data engine: `gvln data build` (SFT + GEAR export), `gvln data audit DIR`.
    Data(commands::data::DataArgs),
    /// Evaluate a policy closed-loop on generated houses and print VLN-CE metrics.
    Eval(commands::eval::EvalArgs),
    /// Generate an episode file (VLN-CE gzipped JSON + _gt.json.gz).
    Episodes(commands::episodes::EpisodesArgs),
    /// GEAR reward tools: `gvln gear map` draws an anchor's execution-aware reward map.
    Gear(commands::gear::GearArgs),
    /// Generate a house and write scene.json, scene.glb, scene.xml (MJCF) and map.png.
    House(commands::house::HouseArgs),
    /// Planner test bench: planners on generated houses with physics and depth; comparison table.
    Planners(commands::planners::PlannersArgs),
    /// Replay primitive actions in a house and draw the trajectory on its map.
    Drive(commands::drive::DriveArgs),
    /// Render the stitched RGB, depth and instance views from a pose.
    Render(commands::render::RenderArgs),
}

fn main() {
    // Rust ignores SIGPIPE, so `println!` to a closed pipe (`gvln house ... | head`) panics. Unix
    // tools die of the signal instead, quietly; so does gvln.
    #[cfg(unix)]
    // SAFETY: called before any other thread exists; SIG_DFL is a valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Data(a) => commands::data::run(a),
        Command::Eval(a) => commands::eval::run(a),
        Command::Episodes(a) => commands::episodes::run(a),
        Command::Gear(a) => commands::gear::run(a),
        Command::House(a) => commands::house::run(a),
        Command::Planners(a) => commands::planners::run(a),
        Command::Drive(a) => commands::drive::run(a),
        Command::Render(a) => commands::render::run(a),
    };
    if let Err(e) = result {
        // A requested exit status is not an error: the command has already said why.
        if let Some(code) = e.downcast_ref::<commands::ExitCode>() {
            std::process::exit(code.0);
        }
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
