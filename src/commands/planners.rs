//! `gvln planners`: the planner test bench (issue 9) — built-in planners on generated houses with
//! physics and depth sensing, a comparison table, JSON, and top-down pictures of chosen cases.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use gvln_env::executor::{ExecutorConfig, PoseSource};
use gvln_env::planner::{BenchConfig, BenchReport, BuiltinPlanner, PlannerBench, PlannerFactory};
use gvln_env::task::Split;
use gvln_sim::robot::AgentConfig;
use gvln_sim::sensor::DepthNoise;
use gvln_sim::viz::{Marker, TopDownMap, TopDownMapConfig};

use super::util::{check_writable, ensure_dir, write_file};

/// Arguments of `gvln planners`.
#[derive(Args, Debug)]
pub struct PlannersArgs {
    /// Houses (from the split's range).
    #[arg(long, default_value_t = 50, value_parser = crate::commands::parse_count, allow_negative_numbers = true)]
    pub houses: usize,
    /// Start/goal pairs per house (pair k aims at easy / medium / hard for k mod 3).
    #[arg(long, default_value_t = 10, value_parser = crate::commands::parse_count, allow_negative_numbers = true)]
    pub pairs: usize,
    /// Planners, comma-separated: astar, theta_star, dstar_lite, oracle.
    #[arg(long, default_value = "astar,theta_star,dstar_lite,oracle")]
    pub planners: String,
    /// Seed of the pairs, headings, depth noise and odometry.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Split whose houses are used: train, val_seen, val_unseen, test.
    #[arg(long, default_value = "val_unseen")]
    pub split: String,
    /// Task preset (agent): r2r_ce or rxr_ce.
    #[arg(long, default_value = "r2r_ce")]
    pub task: String,
    /// Camera rig preset whose depth builds the map: groundingvln, vlm_ce, r2r_ce.
    #[arg(long, default_value = "groundingvln")]
    pub rig: String,
    /// Depth noise of every frame: none or d435.
    #[arg(long, default_value = "none")]
    pub depth_noise: String,
    /// Pose the map and the follower use: gt or noisy_odometry.
    #[arg(long, default_value = "gt")]
    pub pose: String,
    /// Primitive-step budget per run.
    #[arg(long, default_value_t = 500, value_parser = crate::commands::parse_count, allow_negative_numbers = true)]
    pub max_steps: usize,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = crate::commands::parse_threads)]
    pub threads: Option<usize>,
    /// Write the report JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Draw every planner's path of the chosen cases on the top-down map into this directory.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Cases to draw with --plots (indices, comma-separated; default the first four, or every
    /// case of a smaller run).
    #[arg(long, requires = "plots")]
    pub plot_cases: Option<String>,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Colours of the planners' paths, in order.
const COLOURS: [[u8; 3]; 6] = [
    [220, 50, 40],
    [40, 90, 220],
    [240, 150, 20],
    [30, 30, 30],
    [160, 60, 200],
    [20, 160, 160],
];

/// Run `gvln planners`.
pub fn run(args: PlannersArgs) -> Result<()> {
    let planners: Vec<BuiltinPlanner> = args
        .planners
        .split(',')
        .map(|s| match s.trim() {
            "" => bail!("--planners {:?} has an empty entry", args.planners),
            name => Ok(BuiltinPlanner::parse(name)?),
        })
        .collect::<Result<_>>()?;
    let n_cases = args.houses.saturating_mul(args.pairs);
    let default_cases = (0..n_cases.min(4)).map(|c| c.to_string()).collect::<Vec<_>>().join(",");
    let plot_cases: Vec<usize> = args
        .plot_cases
        .as_deref()
        .unwrap_or(&default_cases)
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| anyhow::anyhow!("--plot-cases: {s:?} is not a case index"))
        })
        .collect::<Result<_>>()?;
    let cfg = BenchConfig {
        houses: args.houses,
        pairs: args.pairs,
        seed: args.seed,
        split: Split::parse(&args.split)?,
        agent: AgentConfig::preset(&args.task)?,
        rig: args.rig.clone(),
        depth_noise: DepthNoise::preset(&args.depth_noise)?,
        executor: ExecutorConfig {
            pose: PoseSource::parse(&args.pose)?,
            ..Default::default()
        },
        max_steps: args.max_steps,
        ..Default::default()
    };
    if let Some((k, &dup)) = plot_cases
        .iter()
        .enumerate()
        .find(|(k, c)| plot_cases[..*k].contains(c))
    {
        bail!("--plot-cases lists case {dup} twice (entry {k})");
    }
    if let Some(&bad) = plot_cases.iter().find(|&&c| c >= n_cases && args.plots.is_some()) {
        bail!("--plot-cases {bad} is out of range: the run has {n_cases} cases (0..{n_cases})");
    }
    if let Some(path) = &args.json {
        check_writable(path)?;
    }
    if let Some(dir) = &args.plots {
        ensure_dir(dir)?;
    }
    let bench = PlannerBench::new(cfg)?;
    let pool = gvln_env::thread_pool(args.threads.unwrap_or(0))?;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((n_cases * planners.len()) as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs ({per_sec}, eta {eta})")
            .expect("valid template"),
    );
    let progress = |n: usize| bar.set_position(n as u64);
    let factories: Vec<&dyn PlannerFactory> = planners.iter().map(|p| p as &dyn PlannerFactory).collect();
    let report = pool.install(|| bench.run(&factories, Some(&progress)))?;
    bar.finish_and_clear();
    print!("{}", report.table());
    println!("{:.1} s", report.seconds);
    if let Some(path) = &args.json {
        write_file(path, serde_json::to_string_pretty(&report.to_json())?.as_bytes())?;
    }
    if let Some(dir) = &args.plots {
        plot_cases_to(&bench, &report, &plot_cases, dir)?;
    }
    Ok(())
}

/// One PNG per chosen case: every planner's driven path (and its last plan, thin) on the map.
pub fn plot_cases_to(bench: &PlannerBench, report: &BenchReport, cases: &[usize], dir: &std::path::Path) -> Result<()> {
    ensure_dir(dir)?;
    let names: Vec<&str> = report.planners.iter().map(|s| s.planner.as_str()).collect();
    for &c in cases {
        let case = &report.cases[c];
        let house = bench.house(case.house_index)?;
        // Twice the default resolution, so four paths and the legend fit.
        let view = TopDownMapConfig {
            m_per_px: 0.0125,
            ..Default::default()
        };
        let mut map = TopDownMap::new(&house.scene, Some(&house.true_grid), &view)?;
        map.draw_goal_circle(case.goal_m, bench.config().success_radius_m, [30, 150, 60]);
        let mut legend = Vec::new();
        let mut failed = Vec::new();
        for (k, name) in names.iter().enumerate() {
            let Some(run) = report.runs.iter().find(|r| r.case == c && r.planner == *name) else {
                continue;
            };
            let colour = COLOURS[k % COLOURS.len()];
            map.draw_polyline(&run.trajectory_m, colour, 3.0);
            if let Some(end) = run.trajectory_m.last() {
                map.draw_marker(*end, Marker::Cross, colour);
            }
            legend.push((name.to_string(), colour));
            if run.outcome != gvln_env::planner::RunOutcome::Success {
                failed.push(format!("{name} {}", run.outcome.name()));
            }
        }
        map.draw_marker(case.start_m, Marker::Start, [40, 160, 40]);
        let entries: Vec<(&str, [u8; 3])> = legend.iter().map(|(s, c)| (s.as_str(), *c)).collect();
        map.draw_legend(&entries);
        let caption = format!(
            "case {c} {} geodesic {:.1}m doors {}: {}",
            case.difficulty.name(),
            case.geodesic_m,
            case.doors,
            if failed.is_empty() {
                "all arrived".to_string()
            } else {
                failed.join(", ")
            }
        );
        let h = map.height_px() as i64;
        map.canvas_mut()
            .draw_text_halo(100, h - 14, &caption, 1, [20, 20, 20], [255, 255, 255]);
        write_file(&dir.join(format!("case_{c}.png")), &map.encode_png()?)?;
    }
    Ok(())
}
