//! `gvln data build` / `gvln data audit`: the grounded chain-of-thought data engine (paper §3.4) — build an SFT
//! corpus (LLaMA-Factory, ms-swift) and a GEAR RL set from generated episodes, and re-validate an export.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use gvln_env::data::{audit_dir, BuildConfig, DatasetBuilder, ExportFormats, HttpTeacher, Teacher};
use gvln_env::task::Split;
use gvln_env::vlm::HttpVlmClient;

use super::util::ExitCode;

/// Arguments of `gvln data`.
#[derive(Args, Debug)]
pub struct DataArgs {
    #[command(subcommand)]
    command: DataCommand,
}

#[derive(Subcommand, Debug)]
enum DataCommand {
    /// Replay generated episodes, label anchors from geometry, and export SFT / GEAR data.
    Build(BuildArgs),
    /// Re-validate every sample of an export (protocol, turns, images, coordinates, leakage).
    Audit(AuditArgs),
}

/// Arguments of `gvln data build`.
#[derive(Args, Debug)]
pub struct BuildArgs {
    /// Split to generate episodes from: train, val_seen, val_unseen, test.
    #[arg(long, default_value = "train")]
    pub split: String,
    /// Number of episodes.
    #[arg(long, default_value_t = 100, value_parser = crate::commands::parse_count, allow_negative_numbers = true)]
    pub episodes: usize,
    /// Output directory (must be new or empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Build seed (episodes, stopping radii, phrasing, GEAR sampling).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores). The output is identical for any value.
    #[arg(long, value_parser = crate::commands::parse_threads)]
    pub threads: Option<usize>,
    /// Formats: a comma-separated list of sharegpt, swift, gear.
    #[arg(long, default_value = "sharegpt,swift,gear")]
    pub format: String,
    /// Approximate size of the GEAR RL set in anchors (default: one per episode).
    #[arg(long)]
    pub gear_anchors: Option<usize>,
    /// Teacher: base URL of an OpenAI-compatible server that rewrites the reasoning prose (labels stay
    /// geometry-owned). Without it the verbalizer's template text is exported.
    #[arg(long)]
    pub teacher_endpoint: Option<String>,
    /// Teacher: the served model's name.
    #[arg(long)]
    pub teacher_model: Option<String>,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `gvln data audit`.
#[derive(Args, Debug)]
pub struct AuditArgs {
    /// The export directory.
    pub dir: PathBuf,
    /// Most failures to list.
    #[arg(long, default_value_t = 50)]
    pub max_listed: usize,
}

/// Run `gvln data ...`.
pub fn run(args: DataArgs) -> Result<()> {
    match args.command {
        DataCommand::Build(a) => build(a),
        DataCommand::Audit(a) => audit(a),
    }
}

fn build(args: BuildArgs) -> Result<()> {
    let split = Split::parse(&args.split)?;
    let mut cfg = BuildConfig::new(split, args.episodes, args.seed);
    cfg.formats = ExportFormats::parse(&args.format)?;
    if let Some(n) = args.gear_anchors {
        if !cfg.formats.gear {
            bail!(
                "--gear-anchors sizes the GEAR RL set, which --format {} does not export (add gear)",
                args.format
            );
        }
        if n == 0 {
            bail!("--gear-anchors 0 asks for an empty GEAR RL set: leave gear out of --format instead");
        }
        cfg.gear_rows = n;
    }
    let teacher: Option<Arc<dyn Teacher>> = match (&args.teacher_endpoint, &args.teacher_model) {
        (None, None) => None,
        (Some(endpoint), Some(model)) => {
            let client = HttpVlmClient::new(endpoint.clone(), model.clone());
            client.validate()?;
            Some(Arc::new(HttpTeacher::new(Arc::new(client), format!("http:{model}"))))
        }
        _ => bail!("a teacher needs both --teacher-endpoint URL and --teacher-model NAME"),
    };
    let builder = DatasetBuilder::new(cfg)?;
    let pool = gvln_env::thread_pool(args.threads.unwrap_or(0))?;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(args.episodes as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} episodes ({per_sec}, eta {eta})",
        )
        .expect("valid template"),
    );
    let progress = |n: usize| bar.set_position(n as u64);
    let stats = pool.install(|| builder.build(&args.out, teacher.as_deref(), Some(&progress)))?;
    bar.finish_and_clear();
    print!("{}", stats.table());
    println!("wrote {} (statistics in stats.json)", args.out.display());
    // An empty export is a failed build (e.g. every teacher call failed): scripts must not go on
    // to train on it. The directory stays, with stats.json saying why.
    if stats.samples == 0 {
        eprintln!(
            "data build exported no samples from {} episodes (see the drop reasons and teacher errors above)",
            stats.episodes
        );
        return Err(ExitCode(1).into());
    }
    Ok(())
}

fn audit(args: AuditArgs) -> Result<()> {
    let report = audit_dir(&args.dir)?;
    println!(
        "audit {}: {} rows, {} images, {} episodes, {} GEAR rows: {}",
        args.dir.display(),
        report.rows,
        report.images,
        report.episodes,
        report.gear_rows,
        if report.passed() {
            "passed".to_owned()
        } else {
            let n = report.failures.len();
            format!("{n} failure{}", if n == 1 { "" } else { "s" })
        }
    );
    for f in report.failures.iter().take(args.max_listed) {
        match f.row {
            Some(r) => println!("  {} row {r}: {}", f.file, f.reason),
            None => println!("  {}: {}", f.file, f.reason),
        }
    }
    if report.failures.len() > args.max_listed {
        println!("  ... {} more", report.failures.len() - args.max_listed);
    }
    if report.passed() {
        Ok(())
    } else {
        Err(ExitCode(1).into())
    }
}
