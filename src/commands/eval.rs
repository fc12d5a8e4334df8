//! `gvln eval`: closed-loop evaluation on generated houses (the project's main job).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use gvln_env::episode::EpisodeSet;
use gvln_env::eval::{EvalConfig, EvalReport, Evaluator};
use gvln_env::metrics::{MetricsConfig, NdtwMode};
use gvln_env::policy::BuiltinPolicy;
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, Split};
use gvln_sim::robot::AgentConfig;
use gvln_sim::sensor::DepthNoise;
use gvln_sim::viz::{Marker, TopDownMap, TopDownMapConfig};

use super::episodes::parse_style;
use super::util::{ensure_dir, write_file};

/// Arguments of `gvln eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Policy: shortest-path (oracle), random, forward.
    #[arg(long, default_value = "shortest-path")]
    pub policy: String,
    /// Split to generate episodes from: train, val_seen, val_unseen, test.
    #[arg(long, default_value = "val_unseen")]
    pub split: String,
    /// Number of episodes.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Evaluate an existing episode file (ours or VLN-CE's; `_gt.json.gz` is read beside it).
    #[arg(long)]
    pub episodes_file: Option<PathBuf>,
    /// Instruction style of generated episodes: r2r, rxr.
    #[arg(long, default_value = "r2r")]
    pub style: String,
    /// Seed for episode sampling and policy randomness.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Task preset: r2r_ce (15°, 0.1 m radius, sliding) or rxr_ce (30°, 0.18 m, no sliding).
    #[arg(long, default_value = "r2r_ce")]
    pub task: String,
    /// Camera rig preset: groundingvln, vlm_ce, r2r_ce.
    #[arg(long, default_value = "groundingvln")]
    pub rig: String,
    /// Depth noise model for the policy's observations: none, d435.
    #[arg(long, default_value = "none")]
    pub depth_noise: String,
    /// Use VLN-CE's FastDTW (radius 1) for nDTW instead of exact DTW.
    #[arg(long)]
    pub fastdtw: bool,
    /// Render observations even when the policy does not read them (full-loop timing).
    #[arg(long)]
    pub render: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the summary JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write one JSON line per episode here (metrics, positions, reference locations).
    #[arg(long)]
    pub episodes_out: Option<PathBuf>,
    /// Write one top-down PNG per episode into this directory.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Run `gvln eval`.
pub fn run(args: EvalArgs) -> Result<()> {
    let agent = AgentConfig::preset(&args.task)?;
    let policy = BuiltinPolicy::parse(&args.policy)?;
    let set = match &args.episodes_file {
        Some(path) => EpisodeSet::load(path, None)?,
        None => {
            let split = Split::parse(&args.split)?;
            let gen = EpisodeGenerator::new(EpisodeGenConfig { agent: agent.clone(), ..Default::default() })?;
            gen.generate(split, args.episodes, parse_style(&args.style)?, args.seed)?
        }
    };
    let cfg = EvalConfig {
        agent,
        rig: args.rig.clone(),
        depth_noise: DepthNoise::preset(&args.depth_noise)?,
        metrics: MetricsConfig {
            ndtw_mode: if args.fastdtw { NdtwMode::FastDtw } else { NdtwMode::Exact },
            ..Default::default()
        },
        seed: args.seed,
        always_render: args.render,
        ..Default::default()
    };
    let evaluator = Evaluator::new(cfg)?;
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(set.episodes.len() as u64) };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} episodes ({per_sec}, eta {eta})")
            .expect("valid template"),
    );
    let progress = |n: usize| bar.set_position(n as u64);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads.unwrap_or(0)).build()?;
    let report = pool.install(|| evaluator.run(&set, &policy, Some(&progress)))?;
    bar.finish_and_clear();
    let title = format!("{} on {}", report.policy, args.episodes_file.as_ref().map(|p| p.display().to_string()).unwrap_or(args.split.clone()));
    print!("{}", report.summary.table(&title));
    println!(
        "{:.2} s, {:.1} episodes/s, {:.0} primitive steps/s",
        report.seconds,
        report.records.len() as f64 / report.seconds.max(1e-9),
        report.total_steps as f64 / report.seconds.max(1e-9)
    );
    if let Some(path) = &args.json {
        write_file(path, serde_json::to_string_pretty(&report.summary_json()?)?.as_bytes())?;
    }
    if let Some(path) = &args.episodes_out {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?);
        for r in &report.records {
            serde_json::to_writer(&mut f, r)?;
            f.write_all(b"\n")?;
        }
        f.flush()?;
    }
    if let Some(dir) = &args.plots {
        plot_episodes(&report, &set, &evaluator, dir)?;
    }
    Ok(())
}

/// One top-down PNG per episode: map, reference path, agent path, goal circle, STOP point.
fn plot_episodes(report: &EvalReport, set: &EpisodeSet, evaluator: &Evaluator, dir: &std::path::Path) -> Result<()> {
    ensure_dir(dir)?;
    let cfg = evaluator.config();
    let mut cache: Option<(u64, gvln_env::task::HouseContext)> = None;
    for (rec, ep) in report.records.iter().zip(&set.episodes) {
        if cache.as_ref().map(|c| c.0) != Some(rec.house_seed) {
            cache = Some((rec.house_seed, gvln_env::task::HouseContext::build(&cfg.house, &cfg.agent, rec.house_seed)?));
        }
        let ctx = &cache.as_ref().expect("just filled").1;
        let mut map = TopDownMap::new(&ctx.scene, Some(&ctx.grid), &TopDownMapConfig::default())?;
        let xy = |p: &[f32; 3]| [p[0], p[1]];
        let goal = xy(&ep.goal_position_m);
        map.draw_goal_circle(goal, cfg.metrics.success_distance_m, [30, 150, 60]);
        let reference: Vec<[f32; 2]> = rec.reference_locations_m.iter().map(xy).collect();
        map.draw_polyline(&reference, [40, 90, 220], 3.0);
        for w in &ep.reference_path_m {
            map.draw_point(xy(w), 4.0, [40, 90, 220]);
        }
        let agent: Vec<[f32; 2]> = rec.positions_m.iter().map(xy).collect();
        map.draw_polyline(&agent, [220, 50, 40], 2.5);
        map.draw_marker(agent[0], Marker::Start, [40, 160, 40]);
        let end = *agent.last().expect("positions start with the reset position");
        map.draw_marker(end, if rec.metrics.stop_called { Marker::Stop } else { Marker::Cross }, [200, 30, 30]);
        let caption = format!(
            "ep {} {} NE {:.2}m SPL {:.2}",
            rec.episode_id,
            if rec.metrics.success { "success" } else { "failure" },
            rec.metrics.ne_m,
            rec.metrics.spl
        );
        let h = map.height_px() as i64;
        map.canvas_mut().draw_text_halo(100, h - 14, &caption, 1, [20, 20, 20], [255, 255, 255]);
        write_file(&dir.join(format!("episode_{}.png", rec.episode_id)), &map.encode_png()?)?;
    }
    Ok(())
}
