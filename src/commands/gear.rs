//! `gvln gear map`: the GEAR execution-aware pixel-goal reward map of one anchor, drawn over the
//! stitched RGB (like the paper's Figure 2C).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};

use gvln_env::episode::InstructionStyle;
use gvln_env::gear::{Anchor, GearConfig, SupportParams, MAP_H, MAP_W};
use gvln_env::policy::{PixelOracle, PixelOracleConfig};
use gvln_env::protocol::{Action, TurnDirection};
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, HouseContext, Split};
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::PrimitiveAction;
use gvln_sim::sensor::observation_images::{depth_colormap, write_png_rgb};
use gvln_sim::sensor::{CameraRig, Observation};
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
    /// Draw the reward map of the first MOVE anchor of a generated episode.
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

fn map(args: GearMapArgs) -> Result<()> {
    let split = Split::parse(&args.split)?;
    let gen_cfg = EpisodeGenConfig::default();
    let set =
        EpisodeGenerator::new(gen_cfg.clone())?.generate(split, args.episode + 1, InstructionStyle::R2r, args.seed)?;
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
    let start = ep.start_position_m;
    ctx.world.set_agent_pose(start[0], start[1], ep.start_heading_rad)?;
    let turns_90 = (std::f32::consts::FRAC_PI_2 / gen_cfg.agent.turn_angle_rad).round() as usize;
    // Turn in place as the oracle says until its decision is a MOVE (the map scores pixel goals).
    for _ in 0..8 {
        let pose = ctx.world.agent_pose();
        rig.render(&renderer, &pose.world_from_base(), &mut obs, &mut scratch)?;
        let gold = oracle.gold(pose, &obs, &rig, &ctx.scene, &ctx.grid, None)?;
        let (action, n) = match &gold.action {
            Action::Move { .. } => {
                let anchor =
                    Anchor::from_live(pose, obs.clone(), rig.clone(), &ep.reference_path_m, &gold, None, None)?;
                let cfg = GearConfig::default();
                let goal = anchor.goal_map(&cfg, &SupportParams::default())?;
                let target = gold.target().map(|t| t.point).context("a MOVE has a target")?;
                return draw(&args, &obs, &goal, target, goal.retains(target, &cfg));
            }
            Action::Turn {
                direction: TurnDirection::Left,
                ..
            } => (PrimitiveAction::TurnLeft, turns_90),
            Action::Turn {
                direction: TurnDirection::Right,
                ..
            } => (PrimitiveAction::TurnRight, turns_90),
            Action::Turn {
                direction: TurnDirection::Around,
                ..
            } => (PrimitiveAction::TurnLeft, 2 * turns_90),
            Action::Stop => bail!(
                "the oracle stops at the start of episode {}; pick another --episode",
                ep.episode_id
            ),
        };
        for _ in 0..n {
            ctx.world.step_primitive(action);
        }
    }
    bail!(
        "no MOVE decision within 8 turns at the start of episode {}",
        ep.episode_id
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
