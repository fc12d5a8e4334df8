//! `gvln gear map`: the GEAR execution-aware pixel-goal reward map of one anchor, drawn over the
//! stitched RGB (like the paper's Figure 2C).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use gvln_env::episode::InstructionStyle;
use gvln_env::executor::{ExecutedMotion, Executor, ExecutorCommand, ExecutorConfig, PoseSource, SimEnv};
use gvln_env::gear::{geodesic_route_m, Anchor, GearConfig, SupportParams, MAP_H, MAP_W};
use gvln_env::policy::{PixelOracle, PixelOracleConfig};
use gvln_env::protocol::{Action, MotionSummary};
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, HouseContext, Split};
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::sensor::observation_images::{depth_colormap, write_png_rgb};
use gvln_sim::sensor::{CameraRig, DepthNoise, Observation};
use gvln_sim::viz::Canvas;

use super::util::ensure_dir;

/// Arguments of `gvln gear`.
#[derive(Args, Debug)]
pub struct GearArgs {
    #[command(subcommand)]
    command: GearCommand,
}

#[derive(Subcommand, Debug)]
enum GearCommand {
    /// Draw the reward map of a front-panel gold-MOVE anchor of a generated episode's oracle closed loop.
    Map(GearMapArgs),
}

/// Arguments of `gvln gear map`.
#[derive(Args, Debug)]
pub struct GearMapArgs {
    /// Split to draw the episode from.
    #[arg(long, default_value = "val_unseen")]
    pub split: String,
    /// Index of the episode in the generated split.
    #[arg(long, default_value_t = 0)]
    pub episode: usize,
    /// Episode sampling seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Which anchor to draw: the N-th (from 0) gold MOVE of the closed loop whose target lies in the front
    /// panel (F_t of a gold MOVE).
    #[arg(long, default_value_t = 0)]
    pub anchor: usize,
    /// Decisions to run the oracle's closed loop for at most.
    #[arg(long, default_value_t = 30)]
    pub max_decisions: usize,
    /// Output directory (`rgb.png`, `gear_map.png`).
    #[arg(long, default_value = "out/gear")]
    pub out: PathBuf,
}

/// Run `gvln gear ...`.
pub fn run(args: GearArgs) -> Result<()> {
    match args.command {
        GearCommand::Map(a) => map(a),
    }
}

/// Runs the pixel oracle's gold decisions through the executor (ground-truth pose, clean depth) and draws
/// the map of the requested front-panel gold-MOVE anchor. The route is the grid geodesic through the
/// reference waypoints, as the oracle walks it.
fn map(args: GearMapArgs) -> Result<()> {
    let split = Split::parse(&args.split)?;
    let gen_cfg = EpisodeGenConfig::default();
    let most = gen_cfg
        .houses_in(split)
        .saturating_mul(gen_cfg.episodes_per_house as u64);
    if args.episode as u64 >= most {
        bail!(
            "--episode {} is out of range: split {split} holds at most {most} episodes (indices 0 to {})",
            args.episode,
            most - 1
        );
    }
    let count = args.episode + 1;
    ensure_dir(&args.out)?;
    let set = EpisodeGenerator::new(gen_cfg.clone())?.generate(split, count, InstructionStyle::R2r, args.seed)?;
    let ep = set.episodes.last().context("no episode")?;
    let mut ctx = HouseContext::build(
        &gen_cfg.house,
        &gen_cfg.agent,
        ep.house_seed.context("not a generated house")?,
    )?;
    let renderer = Renderer::new(&ctx.scene);
    let rig = CameraRig::preset("groundingvln")?;
    let mut obs = Observation::for_rig(&rig);
    let mut scratch = RenderScratch::default();
    let mut oracle = PixelOracle::new(ep, PixelOracleConfig::default())?;
    let route = geodesic_route_m(&ctx.grid, &ep.reference_path_m);
    let s = ep.start_position_m;
    ctx.world.set_agent_pose(s[0], s[1], ep.start_heading_rad)?;
    let start = ctx.world.agent_pose();
    let HouseContext { scene, grid, world, .. } = &mut ctx;
    let mut env = SimEnv::new(
        world,
        &renderer,
        &rig,
        &mut obs,
        &mut scratch,
        DepthNoise::None,
        Pcg64Mcg::seed_from_u64(args.seed),
        500,
        s[2],
    )?;
    let exec_cfg = ExecutorConfig {
        pose: PoseSource::Gt,
        ..Default::default()
    };
    let mut exec = Executor::new(exec_cfg, &gen_cfg.agent, &rig, start, args.seed)?;
    let (mut last, mut previous): (Option<ExecutedMotion>, Option<String>) = (None, None);
    let mut found = 0;
    let cfg = GearConfig::default();
    for k in 0..args.max_decisions {
        if env.steps_left() == 0 {
            break;
        }
        exec.sync(&env)?;
        let pose = env.true_pose();
        let gold = oracle.gold(pose, env.obs, &rig, scene, grid, last.as_ref())?;
        if let Action::Move { target } = &gold.action {
            let anchor = Anchor::from_live(
                pose,
                env.obs.clone(),
                rig.clone(),
                &route,
                &gold,
                previous.clone(),
                last.map(MotionSummary::from),
            )?;
            let [x0, x1] = anchor.front_x();
            if (x0..=x1).contains(&target.point[0]) {
                if found == args.anchor {
                    let goal = anchor.goal_map(&cfg, &SupportParams::default())?;
                    let retained = goal.retains(target.point, &cfg);
                    println!(
                        "episode {} decision {k}: gold MOVE to {:?}",
                        ep.episode_id, target.point
                    );
                    return draw(&args, env.obs, &goal, target.point, retained);
                }
                found += 1;
            }
        }
        let cmd = ExecutorCommand::from_action(&gold.action)?;
        if cmd == ExecutorCommand::Stop {
            break;
        }
        let m = exec.execute(cmd, &mut env)?;
        if m.steps == 0 && env.steps_left() > 0 {
            env.idle()?;
        }
        previous = Some(gold.think.clone());
        last = Some(m);
    }
    bail!(
        "episode {}: the closed loop has {found} front-panel gold MOVE anchors within {} decisions, --anchor {} asked",
        ep.episode_id,
        args.max_decisions,
        args.anchor
    )
}

fn draw(
    args: &GearMapArgs,
    obs: &Observation,
    goal: &gvln_env::gear::GoalMap,
    target: [u16; 2],
    retained: bool,
) -> Result<()> {
    let (w, h) = (obs.width_px, obs.height_px);
    // Q of every pixel's cell (0 where the cell is not valid), colour-mapped and blended over the RGB.
    let mut q = vec![0f32; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let p = [
                ((x as f64 + 0.5) * 1000.0 / w as f64) as u16,
                ((y as f64 + 0.5) * 1000.0 / h as f64) as u16,
            ];
            let c = goal.cell_at(p);
            if c.valid {
                q[(y * w + x) as usize] = c.q() as f32;
            }
        }
    }
    let heat = depth_colormap(&q, w, h, 1.0)?;
    let mut out = obs.rgb.clone();
    for (i, v) in q.iter().enumerate() {
        let a = if *v > 0.0 { 0.6 } else { 0.0 };
        for k in 0..3 {
            out[3 * i + k] = (out[3 * i + k] as f32 * (1.0 - a) + heat[3 * i + k] as f32 * a).round() as u8;
        }
    }
    let mut canvas = Canvas::from_rgb(w, h, out)?;
    let c = [
        target[0] as f32 * w as f32 / 1000.0,
        target[1] as f32 * h as f32 / 1000.0,
    ];
    canvas.ring(c, 8.0, 2.5, [255, 255, 255], 1.0);
    canvas.disc(c, 3.0, [255, 40, 40], 1.0);
    let valid = (0..MAP_H)
        .flat_map(|r| (0..MAP_W).map(move |col| (r, col)))
        .filter(|&(r, col)| goal.cell(r, col).is_some_and(|c| c.valid))
        .count();
    let caption = format!(
        "GEAR Q over {valid} valid cells of {MAP_W}x{MAP_H}; gold target {:?} {}",
        target,
        if retained { "retained" } else { "not retained" }
    );
    canvas.draw_text_halo(6, 6, &caption, 1, [255, 255, 255], [0, 0, 0]);
    ensure_dir(&args.out)?;
    write_png_rgb(args.out.join("rgb.png"), &obs.rgb, w, h)?;
    write_png_rgb(args.out.join("gear_map.png"), canvas.data(), w, h)?;
    println!("{caption} -> {}", args.out.display());
    Ok(())
}
