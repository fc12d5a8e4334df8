//! `gvln house`: generate a house and write it in every format we speak.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use gvln_scenes::{HouseGenerator, HouseSpec, Scene};
use gvln_sim::nav::NavGrid;
use gvln_sim::robot::AgentConfig;
use gvln_sim::viz::{TopDownMap, TopDownMapConfig};

use super::util::{ensure_dir, write_file};

/// Arguments of `gvln house`.
#[derive(Args, Debug)]
pub struct HouseArgs {
    /// House seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory.
    #[arg(long, default_value = "out/house")]
    pub out: PathBuf,
    /// Agent preset whose navigable area the map shows (r2r_ce, rxr_ce).
    #[arg(long, default_value = "r2r_ce")]
    pub agent: String,
    /// Storeys (1 or 2); 2 adds a stair hall and an upper floor (docs/storeys.md). The map shows
    /// the ground floor.
    #[arg(long, default_value_t = 1)]
    pub storeys: u32,
}

/// Build the map picture of a scene with the navigable area of `agent`.
pub fn map_of(scene: &Scene, agent: &AgentConfig) -> Result<(TopDownMap, NavGrid)> {
    let grid = NavGrid::build(scene, &agent.nav_grid_config())?;
    let map = TopDownMap::new(scene, Some(&grid), &TopDownMapConfig::default())?;
    Ok((map, grid))
}

/// Run `gvln house`.
pub fn run(args: HouseArgs) -> Result<()> {
    let agent = AgentConfig::preset(&args.agent)?;
    let spec = HouseSpec {
        storeys: args.storeys,
        ..HouseSpec::default()
    };
    let scene = HouseGenerator::new(spec)?.generate(args.seed)?;
    ensure_dir(&args.out)?;
    scene.save(args.out.join("scene.json"))?;
    write_file(&args.out.join("scene.glb"), &gvln_scenes::export::to_glb(&scene))?;
    write_file(
        &args.out.join("scene.xml"),
        gvln_scenes::export::to_mjcf(&scene).as_bytes(),
    )?;
    let (map, grid) = map_of(&scene, &agent)?;
    write_file(&args.out.join("map.png"), &map.encode_png()?).context("map.png")?;
    let furniture = scene
        .objects
        .iter()
        .filter(|o| !gvln_scenes::category::STRUCTURE.contains(&o.category.as_str()))
        .count();
    println!(
        "house {}: {} rooms, {} doors, {} objects ({} furniture and wall features), {:.1} m2 navigable for {} -> {}",
        args.seed,
        scene.rooms.len(),
        scene.doors.len(),
        scene.objects.len(),
        furniture,
        grid.navigable_area_m2(),
        args.agent,
        args.out.display()
    );
    for r in &scene.rooms {
        if scene.is_multi_storey() {
            println!("  {:<18} {:>5.1} m2  storey {}", r.name, r.area_m2(), r.storey);
        } else {
            println!("  {:<14} {:>5.1} m2", r.name, r.area_m2());
        }
    }
    Ok(())
}
