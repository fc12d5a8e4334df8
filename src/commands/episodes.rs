//! `gvln episodes`: write an episode file in VLN-CE's format.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;

use gvln_env::episode::InstructionStyle;
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, Split};
use gvln_scenes::HouseSpec;
use gvln_sim::robot::AgentConfig;

/// Arguments of `gvln episodes`.
#[derive(Args, Debug)]
pub struct EpisodesArgs {
    /// Split: train, val_seen, val_unseen, test.
    #[arg(long, default_value = "val_unseen")]
    pub split: String,
    /// Instruction style: r2r (~20-40 words) or rxr (longer, more landmarks).
    #[arg(long, default_value = "r2r")]
    pub style: String,
    /// Number of episodes.
    #[arg(long, default_value_t = 100, value_parser = crate::commands::parse_count, allow_negative_numbers = true)]
    pub count: usize,
    /// Sampling seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Agent preset (r2r_ce, rxr_ce).
    #[arg(long, default_value = "r2r_ce")]
    pub agent: String,
    /// Storeys of the houses (1 or 2); on 2 a share `--cross-floor-fraction` of the episodes
    /// start and end on different floors (docs/storeys.md).
    #[arg(long, default_value_t = 1)]
    pub storeys: u32,
    /// Share of cross-floor episodes on two-storey houses, in [0, 1] (default 0.5; only with
    /// --storeys 2).
    #[arg(long)]
    pub cross_floor_fraction: Option<f64>,
    /// Output file `DIR/{split}.json.gz`; the ground truth goes beside it as `{split}_gt.json.gz`.
    #[arg(long, default_value = "out/episodes/val_unseen.json.gz")]
    pub out: PathBuf,
}

/// Parse an instruction style name.
pub fn parse_style(s: &str) -> Result<InstructionStyle> {
    match s {
        "r2r" => Ok(InstructionStyle::R2r),
        "rxr" => Ok(InstructionStyle::Rxr),
        other => bail!("unknown instruction style {other:?}; expected r2r or rxr"),
    }
}

/// Run `gvln episodes`.
pub fn run(args: EpisodesArgs) -> Result<()> {
    let split = Split::parse(&args.split)?;
    let style = parse_style(&args.style)?;
    if args.cross_floor_fraction.is_some() && args.storeys != 2 {
        bail!("--cross-floor-fraction applies to two-storey houses (--storeys 2)");
    }
    let cfg = EpisodeGenConfig {
        agent: AgentConfig::preset(&args.agent)?,
        house: HouseSpec {
            storeys: args.storeys,
            ..HouseSpec::default()
        },
        cross_floor_fraction: args.cross_floor_fraction.unwrap_or(0.5),
        ..Default::default()
    };
    let name = args
        .out
        .file_name()
        .and_then(|n| n.to_str())
        .context("--out needs a file name")?;
    let Some(stem) = name.strip_suffix(".json.gz") else {
        bail!("--out {} must end in .json.gz (VLN-CE's format)", args.out.display());
    };
    // VLN-CE finds a split's file by name ({split}/{split}.json.gz), and the file's episodes carry it
    if stem != split.to_string() {
        bail!(
            "--out {} must be named {split}.json.gz for --split {split} (VLN-CE reads the split from the file name)",
            args.out.display()
        );
    }
    let dir = args
        .out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let t0 = std::time::Instant::now();
    let set = EpisodeGenerator::new(cfg)?.generate(split, args.count, style, args.seed)?;
    let secs = t0.elapsed().as_secs_f64();
    let (ep_path, gt_path) = set.save(dir, stem)?;
    let gt_path = gt_path.context("generated episodes always have ground truth")?;
    let words: usize = set
        .episodes
        .iter()
        .map(|e| e.instruction.text.split_whitespace().count())
        .sum();
    println!(
        "{} {} episodes ({} style, {:.1} words/instruction) in {:.2} s -> {} and {}",
        set.episodes.len(),
        split,
        args.style,
        words as f64 / set.episodes.len().max(1) as f64,
        secs,
        ep_path.display(),
        gt_path.display()
    );
    Ok(())
}
