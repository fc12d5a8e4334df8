//! `gvln drive`: replay primitive actions in a house and draw what happened.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use gvln_scenes::{HouseGenerator, HouseSpec};
use gvln_sim::robot::{AgentConfig, PrimitiveAction};
use gvln_sim::viz::Marker;
use gvln_sim::world::World;

use super::house::map_of;
use super::util::{check_in_bounds, ensure_dir, parse_pose, write_file};

/// Arguments of `gvln drive`.
#[derive(Args, Debug)]
pub struct DriveArgs {
    /// House seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Primitive actions: F = forward, L = turn left, R = turn right, S = stop (ends the replay);
    /// either case, optionally separated by spaces or commas.
    #[arg(long, default_value = "FFFFFFFFLLLLLLFFFFFFFFRRRRRRFFFFFFFF")]
    pub actions: String,
    /// Start pose `x,y,yaw_deg` (default: a navigable point drawn from the seed).
    #[arg(long, allow_hyphen_values = true)]
    pub start: Option<String>,
    /// Agent preset (r2r_ce, rxr_ce).
    #[arg(long, default_value = "r2r_ce")]
    pub agent: String,
    /// Output directory (trajectory.png, trajectory.json).
    #[arg(long, default_value = "out/drive")]
    pub out: PathBuf,
}

/// Parse an action string.
pub fn parse_actions(s: &str) -> Result<Vec<PrimitiveAction>> {
    // errors give the character's position in the string as typed (separators count)
    s.chars()
        .enumerate()
        .filter(|(_, c)| !c.is_whitespace() && *c != ',')
        .map(|(i, c)| match c.to_ascii_uppercase() {
            'F' => Ok(PrimitiveAction::MoveForward),
            'L' => Ok(PrimitiveAction::TurnLeft),
            'R' => Ok(PrimitiveAction::TurnRight),
            'S' => Ok(PrimitiveAction::Stop),
            _ => bail!("--actions {s:?}: character {i} is {c:?}; use F (forward), L (left), R (right), S (stop)"),
        })
        .collect()
}

/// Run `gvln drive`.
pub fn run(args: DriveArgs) -> Result<()> {
    let actions = parse_actions(&args.actions)?;
    let agent = AgentConfig::preset(&args.agent)?;
    let scene = HouseGenerator::new(HouseSpec::default())?.generate(args.seed)?;
    let (mut map, grid) = map_of(&scene, &agent)?;
    let (x, y, yaw) = match &args.start {
        Some(s) => {
            let (x, y, yaw) = parse_pose(s)?;
            check_in_bounds(&scene, x, y)?;
            (x, y, yaw)
        }
        None => {
            let comp = grid.largest_component().context("the house has no navigable area")?;
            let p = grid
                .sample_navigable(&mut Pcg64Mcg::seed_from_u64(args.seed), Some(comp))
                .context("no navigable cell")?;
            (p[0], p[1], 0.0)
        }
    };
    let mut world = World::new(&scene, agent)?;
    world.set_agent_pose(x, y, yaw).context("start pose")?;
    let mut path = vec![[x, y]];
    let mut collisions = 0;
    let mut log = Vec::new();
    for a in &actions {
        if *a == PrimitiveAction::Stop {
            break;
        }
        let out = world.step_primitive(*a);
        collisions += out.collided as u32;
        let p = world.agent_pose();
        path.push([p.x_m, p.y_m]);
        log.push(serde_json::json!({"action": format!("{a:?}"), "x_m": p.x_m, "y_m": p.y_m, "yaw_rad": p.yaw_rad, "collided": out.collided}));
    }
    let end = world.agent_pose();
    map.draw_polyline(&path, [220, 40, 40], 3.0);
    map.draw_marker([x, y], Marker::Start, [40, 160, 40]);
    map.draw_marker([end.x_m, end.y_m], Marker::Stop, [200, 30, 30]);
    map.draw_pose([end.x_m, end.y_m], end.yaw_rad, 0.5, [200, 30, 30]);
    ensure_dir(&args.out)?;
    write_file(&args.out.join("trajectory.png"), &map.encode_png()?)?;
    write_file(
        &args.out.join("trajectory.json"),
        serde_json::to_string_pretty(&log)?.as_bytes(),
    )?;
    let travelled: f32 = path
        .windows(2)
        .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
        .sum();
    println!(
        "{} actions, {:.2} m travelled, {} collisions, end pose ({:.2}, {:.2}, {:.1} deg) -> {}",
        log.len(),
        travelled,
        collisions,
        end.x_m,
        end.y_m,
        end.yaw_rad.to_degrees(),
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_strings() {
        let a = parse_actions("FfL, R S").unwrap();
        assert_eq!(a.len(), 5);
        assert_eq!(a[2], PrimitiveAction::TurnLeft);
        let e = parse_actions("FFX").unwrap_err().to_string();
        assert!(e.contains("character 2 is 'X'"), "{e}");
        // the position is the one typed, separators included, and the character is shown as typed
        let e = parse_actions("F,F,x").unwrap_err().to_string();
        assert!(e.contains("character 4 is 'x'"), "{e}");
    }
}
