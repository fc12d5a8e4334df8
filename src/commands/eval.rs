//! `gvln eval`: closed-loop evaluation on generated houses (the project's main job).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use gvln_env::episode::EpisodeSet;
use gvln_env::eval::{EvalConfig, EvalReport, Evaluator};
use gvln_env::executor::{ExecutorConfig, PoseSource};
use gvln_env::metrics::{MetricsConfig, NdtwMode};
use gvln_env::policy::{BuiltinPolicy, HttpPolicyFactory, PixelOracleFactory};
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, Split};
use gvln_env::vlm::{HttpVlmClient, MAX_RETRIES};
use gvln_sim::robot::AgentConfig;
use gvln_sim::sensor::DepthNoise;
use gvln_sim::viz::{Marker, TopDownMap, TopDownMapConfig};

use super::episodes::parse_style;
use super::util::{check_deg, check_writable, ensure_dir, write_file, ExitCode};

/// Arguments of `gvln eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Policy: shortest-path (oracle), random, forward (primitive-level), or pixel-oracle (the
    /// paper's gold grounded decisions as protocol text, run through the parser and the executor), or
    /// http (a VLM behind an OpenAI-compatible server: --endpoint, --model).
    #[arg(long, default_value = "shortest-path")]
    pub policy: String,
    /// Split to generate episodes from: train, val_seen, val_unseen, test.
    #[arg(long, default_value = "val_unseen")]
    pub split: String,
    /// Number of episodes.
    #[arg(long, default_value_t = 100, value_parser = crate::commands::parse_count, allow_negative_numbers = true)]
    pub episodes: usize,
    /// Evaluate an existing episode file (ours or VLN-CE's; `_gt.json.gz` is read beside it).
    #[arg(long, conflicts_with_all = ["split", "episodes", "style"])]
    pub episodes_file: Option<PathBuf>,
    /// Directory in which the `scene_id`s of a VLN-CE episode file (`mp3d/X/X.glb`) resolve to
    /// mesh files (.glb, .gltf, .obj; Y up), for episodes that are not on generated houses.
    #[arg(long)]
    pub scene_dir: Option<PathBuf>,
    /// Instruction style of generated episodes: r2r, rxr.
    #[arg(long, default_value = "r2r")]
    pub style: String,
    /// `--policy http`: base URL of an OpenAI-compatible server (`http://127.0.0.1:8000`).
    #[arg(long)]
    pub endpoint: Option<String>,
    /// `--policy http`: the served model's name.
    #[arg(long)]
    pub model: Option<String>,
    /// `--policy http`: per-request timeout, seconds, in [0.001, 86400] [default: 120].
    #[arg(long)]
    pub vlm_timeout_s: Option<f64>,
    /// `--policy http`: retries after a failed request (connection errors, 5xx, 429), at most 100
    /// [default: 3].
    #[arg(long)]
    pub vlm_retries: Option<u32>,
    /// Seed for episode sampling and policy randomness.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Task preset: r2r_ce (15°, 0.1 m radius, sliding) or rxr_ce (30°, 0.18 m, no sliding).
    #[arg(long, default_value = "r2r_ce")]
    pub task: String,
    /// Camera rig preset: groundingvln, vlm_ce, r2r_ce.
    #[arg(long, default_value = "groundingvln")]
    pub rig: String,
    /// Pitch of the groundingvln cameras, degrees down (default 15; going down stairs needs
    /// about 35, docs/storeys.md).
    #[arg(long, allow_negative_numbers = true)]
    pub rig_pitch_deg: Option<f32>,
    /// Depth noise model for the policy's observations and the executor's depth: none, d435. A
    /// comma-separated list (`none,d435`) runs every condition on the same episodes and prints a
    /// side-by-side table with the deltas against the first.
    #[arg(long, default_value = "none")]
    pub depth_noise: String,
    /// With several depth-noise conditions: exit with status 1 when the SR of a later condition
    /// is more than this below the first's (a fraction: 0.05 = 5 points).
    #[arg(long)]
    pub max_sr_drop: Option<f64>,
    /// Pose the executor uses (decision policies): gt, or noisy_odometry (≈1% drift of distance
    /// travelled plus heading noise, standing in for RTAB-Map).
    #[arg(long, default_value = "gt")]
    pub pose: String,
    /// Use VLN-CE's FastDTW (radius 1) for nDTW instead of exact DTW.
    #[arg(long)]
    pub fastdtw: bool,
    /// Render observations even when the policy does not read them (full-loop timing).
    #[arg(long)]
    pub render: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = crate::commands::parse_threads)]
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
    /// Decision policies: write one animated GIF per episode here (the stitched view with the
    /// groundings and pixel goal of each decision, beside the top-down map).
    #[arg(long)]
    pub video: Option<PathBuf>,
    /// Storeys of the generated houses (1 or 2), for generated episodes and for evaluating an
    /// episode file made with `gvln episodes --storeys 2`.
    #[arg(long, default_value_t = 1)]
    pub storeys: u32,
    /// Share of cross-floor episodes generated on two-storey houses, in [0, 1] (default 0.5;
    /// only with --storeys 2).
    #[arg(long)]
    pub cross_floor_fraction: Option<f64>,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The policy named by `--policy`.
enum ChosenPolicy {
    Builtin(BuiltinPolicy),
    PixelOracle(PixelOracleFactory),
    Http(HttpPolicyFactory),
}

fn parse_policy(args: &EvalArgs) -> Result<ChosenPolicy> {
    let name = args.policy.as_str();
    if name != "http"
        && (args.endpoint.is_some()
            || args.model.is_some()
            || args.vlm_timeout_s.is_some()
            || args.vlm_retries.is_some())
    {
        anyhow::bail!(
            "--endpoint, --model, --vlm-timeout-s and --vlm-retries are for --policy http, not --policy {name}"
        );
    }
    if name == "pixel-oracle" {
        return Ok(ChosenPolicy::PixelOracle(PixelOracleFactory::default()));
    }
    if name == "http" {
        let (Some(endpoint), Some(model)) = (&args.endpoint, &args.model) else {
            anyhow::bail!("--policy http needs --endpoint URL (an OpenAI-compatible server) and --model NAME");
        };
        let mut client = HttpVlmClient::new(endpoint.clone(), model.clone());
        if let Some(t) = args.vlm_timeout_s {
            client.timeout =
                HttpVlmClient::timeout_from_secs(t).map_err(|e| anyhow::anyhow!("--vlm-timeout-s: {e}"))?;
        }
        if let Some(n) = args.vlm_retries {
            if n > MAX_RETRIES {
                bail!("--vlm-retries {n} is more than {MAX_RETRIES}");
            }
            client.retries = n;
        }
        client.validate()?;
        return Ok(ChosenPolicy::Http(HttpPolicyFactory::new(
            std::sync::Arc::new(client),
            format!("http:{model}"),
        )));
    }
    BuiltinPolicy::parse(name).map(ChosenPolicy::Builtin).map_err(|_| {
        anyhow::anyhow!("unknown policy {name:?}; expected one of shortest-path, random, forward, pixel-oracle, http")
    })
}

/// Run `gvln eval`.
pub fn run(args: EvalArgs) -> Result<()> {
    let agent = AgentConfig::preset(&args.task)?;
    let policy = parse_policy(&args)?;
    let pose = PoseSource::parse(&args.pose)?;
    let mut conditions: Vec<(String, DepthNoise)> = Vec::new();
    for name in args.depth_noise.split(',').map(str::trim) {
        // the summary JSON keys its conditions by name, so a repeat would vanish from it
        if conditions.iter().any(|(n, _)| n == name) {
            bail!("--depth-noise lists {name:?} twice");
        }
        conditions.push((name.to_string(), DepthNoise::preset(name)?));
    }
    if args.video.is_some() && matches!(policy, ChosenPolicy::Builtin(_)) {
        bail!(
            "--video draws a decision policy's views and pixel goals: use it with --policy pixel-oracle or http, not {}",
            args.policy
        );
    }
    // outputs are checked now, not after the whole evaluation
    for path in [&args.json, &args.episodes_out].into_iter().flatten() {
        check_writable(path)?;
    }
    for dir in [&args.plots, &args.video].into_iter().flatten() {
        ensure_dir(dir)?;
    }
    if args.scene_dir.is_some() && args.episodes_file.is_none() {
        bail!("--scene-dir resolves the scene_ids of an --episodes-file; generated episodes are on generated houses");
    }
    if args.cross_floor_fraction.is_some() && (args.storeys != 2 || args.episodes_file.is_some()) {
        bail!("--cross-floor-fraction applies to episodes generated on two-storey houses (--storeys 2, no --episodes-file)");
    }
    if args.max_sr_drop.is_some() && conditions.len() < 2 {
        bail!("--max-sr-drop needs at least two --depth-noise conditions (e.g. --depth-noise none,d435)");
    }
    if let Some(d) = args.max_sr_drop {
        if !(d.is_finite() && (0.0..=1.0).contains(&d)) {
            bail!("--max-sr-drop {d} must be a fraction in [0, 1]");
        }
    }
    let house = gvln_scenes::HouseSpec {
        storeys: args.storeys,
        ..gvln_scenes::HouseSpec::default()
    };
    let set = match &args.episodes_file {
        Some(path) => {
            let (set, gt) = EpisodeSet::load_with_gt_beside(path)?;
            if set.episodes.is_empty() {
                bail!("{} has no episodes to evaluate", path.display());
            }
            if gt.is_none() {
                eprintln!(
                    "note: no ground truth beside {} (*_gt.json.gz): nDTW and SDTW use the episodes' reference paths",
                    path.display()
                );
            }
            set
        }
        None => {
            let split = Split::parse(&args.split)?;
            let gen = EpisodeGenerator::new(EpisodeGenConfig {
                agent: agent.clone(),
                house: house.clone(),
                cross_floor_fraction: args.cross_floor_fraction.unwrap_or(0.5),
                ..Default::default()
            })?;
            gen.generate(split, args.episodes, parse_style(&args.style)?, args.seed)?
        }
    };
    let rig_pitch_down_rad = args
        .rig_pitch_deg
        .map(|p| check_deg("--rig-pitch-deg", p, -90.0, 90.0).map(f32::to_radians))
        .transpose()?;
    let pool = gvln_env::thread_pool(args.threads.unwrap_or(0))?;
    let mut reports: Vec<(String, EvalReport, Evaluator)> = Vec::new();
    for (i, (name, noise)) in conditions.iter().enumerate() {
        let cfg = EvalConfig {
            agent: agent.clone(),
            house: house.clone(),
            rig: args.rig.clone(),
            rig_pitch_down_rad,
            depth_noise: *noise,
            metrics: MetricsConfig {
                ndtw_mode: if args.fastdtw {
                    NdtwMode::FastDtw
                } else {
                    NdtwMode::Exact
                },
                ..Default::default()
            },
            seed: args.seed,
            always_render: args.render,
            // videos of the first depth-noise condition only, like --plots
            video_dir: if i == 0 { args.video.clone() } else { None },
            scene_dir: args.scene_dir.clone(),
            executor: ExecutorConfig {
                pose,
                ..Default::default()
            },
            ..Default::default()
        };
        let evaluator = Evaluator::new(cfg)?;
        let bar = if args.quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(set.episodes.len() as u64)
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} episodes ({per_sec}, eta {eta})",
            )
            .expect("valid template"),
        );
        let progress = |n: usize| bar.set_position(n as u64);
        let report = pool.install(|| match &policy {
            ChosenPolicy::Builtin(p) => evaluator.run(&set, p, Some(&progress)),
            ChosenPolicy::PixelOracle(f) => evaluator.run_decisions(&set, f, Some(&progress)),
            ChosenPolicy::Http(f) => evaluator.run_decisions(&set, f, Some(&progress)),
        })?;
        bar.finish_and_clear();
        let mut title = format!(
            "{} on {}",
            report.policy,
            args.episodes_file
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or(args.split.clone())
        );
        if conditions.len() > 1 || name != "none" {
            title += &format!(", depth noise {name}");
        }
        if pose != PoseSource::Gt {
            title += &format!(", pose {}", args.pose);
        }
        print!("{}", report.summary.table(&title));
        println!(
            "{:.2} s, {:.1} episodes/s, {:.0} primitive steps/s; decisions per episode {:.2} ({:.1}% of steps), invalid {:.2}",
            report.seconds,
            report.records.len() as f64 / report.seconds.max(1e-9),
            report.total_steps as f64 / report.seconds.max(1e-9),
            report.summary.decisions,
            100.0 * report.summary.decisions / report.summary.steps.max(1e-9),
            report.invalid_decisions,
        );
        if let Some(g) = &report.grounding {
            let pct = |x: Option<f64>| x.map(|v| format!("{:.1}", 100.0 * v)).unwrap_or_else(|| "-".into());
            let num = |x: Option<f64>| x.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into());
            println!(
                "grounding over {} decisions: P {} R {} F1 {} (%), action acc {}% (grounded {}%, misgrounded {}%), \
                 pixel goal Hit@10% {}%, loc error mean {} / p90 {} (of 1000)",
                g.decisions,
                pct(g.precision),
                pct(g.recall),
                pct(g.f1),
                pct(g.action_accuracy),
                pct(g.action_accuracy_grounded),
                pct(g.action_accuracy_misgrounded),
                pct(g.hit_at_10),
                num(g.loc_error_mean),
                num(g.loc_error_p90)
            );
        }
        reports.push((name.clone(), report, evaluator));
    }
    let mut exceeded = None;
    if reports.len() > 1 {
        print!("{}", comparison_table(&reports));
        let base = reports[0].1.summary.sr;
        for (name, r, _) in &reports[1..] {
            let drop = base - r.summary.sr;
            if let Some(bound) = args.max_sr_drop {
                if drop > bound + 1e-12 {
                    exceeded = Some(format!(
                        "SR drop {:.1} points under depth noise {name} exceeds --max-sr-drop {:.1} points",
                        100.0 * drop,
                        100.0 * bound
                    ));
                }
            }
        }
    }
    let (_, report, evaluator) = &reports[0];
    if let Some(path) = &args.json {
        let value = if reports.len() == 1 {
            report.summary_json()?
        } else {
            let mut conds = serde_json::Map::new();
            for (name, r, _) in &reports {
                conds.insert(name.clone(), r.summary_json()?);
            }
            serde_json::json!({ "conditions": conds, "sr_drop": reports[0].1.summary.sr - reports[1..].iter().map(|r| r.1.summary.sr).fold(f64::INFINITY, f64::min) })
        };
        write_file(path, serde_json::to_string_pretty(&value)?.as_bytes())?;
    }
    if let Some(path) = &args.episodes_out {
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?,
        );
        for r in &report.records {
            serde_json::to_writer(&mut f, r)?;
            f.write_all(b"\n")?;
        }
        f.flush()?;
    }
    if let Some(dir) = &args.plots {
        plot_episodes(report, &set, evaluator, dir)?;
    }
    if let Some(msg) = exceeded {
        eprintln!("{msg}");
        return Err(ExitCode(1).into());
    }
    Ok(())
}

/// Side-by-side NE / OS / SR / SPL per condition, with deltas against the first.
fn comparison_table(reports: &[(String, EvalReport, Evaluator)]) -> String {
    let mut out =
        String::from("| depth noise | NE↓ (m) | OS↑ (%) | SR↑ (%) | SPL↑ (%) | ΔNE (m) | ΔOS | ΔSR | ΔSPL |\n");
    out += "| :-- | --: | --: | --: | --: | --: | --: | --: | --: |\n";
    let b = reports[0].1.summary;
    for (name, r, _) in reports {
        let s = r.summary;
        out += &format!(
            "| {name} | {:.2} | {:.1} | {:.1} | {:.1} | {:+.2} | {:+.1} | {:+.1} | {:+.1} |\n",
            s.ne_m,
            100.0 * s.os,
            100.0 * s.sr,
            100.0 * s.spl,
            s.ne_m - b.ne_m,
            100.0 * (s.os - b.os),
            100.0 * (s.sr - b.sr),
            100.0 * (s.spl - b.spl)
        );
    }
    out
}

/// One top-down PNG per episode: map, reference path, agent path, goal circle, STOP point.
fn plot_episodes(report: &EvalReport, set: &EpisodeSet, evaluator: &Evaluator, dir: &std::path::Path) -> Result<()> {
    ensure_dir(dir)?;
    let cfg = evaluator.config();
    let mut cache: Option<(u64, gvln_env::task::HouseContext)> = None;
    for (rec, ep) in report.records.iter().zip(&set.episodes) {
        if cache.as_ref().map(|c| c.0) != Some(rec.house_seed) {
            cache = Some((
                rec.house_seed,
                gvln_env::task::HouseContext::build(&cfg.house, &cfg.agent, rec.house_seed)?,
            ));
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
        map.draw_marker(
            end,
            if rec.metrics.stop_called {
                Marker::Stop
            } else {
                Marker::Cross
            },
            [200, 30, 30],
        );
        let caption = format!(
            "ep {} {} NE {:.2}m SPL {:.2}",
            rec.episode_id,
            if rec.metrics.success { "success" } else { "failure" },
            rec.metrics.ne_m,
            rec.metrics.spl
        );
        let h = map.height_px() as i64;
        map.canvas_mut()
            .draw_text_halo(100, h - 14, &caption, 1, [20, 20, 20], [255, 255, 255]);
        write_file(&dir.join(format!("episode_{}.png", rec.episode_id)), &map.encode_png()?)?;
    }
    Ok(())
}
