//! `gvln render`: render the stitched RGB, depth and instance views from one pose.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use gvln_scenes::{BoxHouse, HouseGenerator, HouseSpec, ImportOptions, Scene, UpAxis};
use gvln_sim::render::{CameraSpec, RenderScratch, Renderer};
use gvln_sim::robot::{AgentConfig, PlanarPose};
use gvln_sim::sensor::npy::write_npy;
use gvln_sim::sensor::observation_images::{depth_colormap, instance_colors, observation_strip, write_png_rgb};
use gvln_sim::sensor::{CameraMount, CameraRig, DepthNoise, MountedCamera, Observation};

use super::house::map_of;
use super::util::{check_deg, check_in_bounds, ensure_dir, parse_pose};

/// Depth shown as the far end of the colour map, metres.
const DEPTH_VIS_MAX_M: f32 = 8.0;

/// Arguments of `gvln render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// House seed (ignored with --scene).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Render a saved scene instead: our scene.json, the peers' box-house JSON, or a mesh file
    /// (.glb, .gltf, .obj; a map.png of its navigable area is written too).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Up axis of a mesh file: y (glTF, Habitat/HM3D scans; the default) or z.
    #[arg(long)]
    pub mesh_up: Option<String>,
    /// Shift a mesh file's world z by this many metres (the agent walks on z = 0; default 0).
    #[arg(long, allow_negative_numbers = true)]
    pub mesh_offset_z_m: Option<f32>,
    /// Agent pose `x,y,yaw_deg` (default: a navigable point drawn from the seed, or the box
    /// house's first camera pose).
    #[arg(long, allow_hyphen_values = true)]
    pub pose: Option<String>,
    /// Height of the agent's feet, metres (a multi-storey house's upper floor or a stair tread;
    /// the rig's mount height is added to it). Default 0, or for the box house's first camera
    /// pose its eye height `z` less the rig's first camera's mount height.
    #[arg(long, allow_hyphen_values = true)]
    pub z_m: Option<f32>,
    /// Camera rig preset: groundingvln, vlm_ce, r2r_ce (not with --width: a single camera).
    #[arg(long, default_value = "groundingvln", conflicts_with = "width")]
    pub rig: String,
    /// Camera pitch, degrees down (groundingvln default 15; single-camera default 0).
    #[arg(long, allow_negative_numbers = true)]
    pub pitch_deg: Option<f32>,
    /// A single camera of this width instead of a rig (with --height and --hfov-deg).
    #[arg(long, requires_all = ["height", "hfov_deg"])]
    pub width: Option<u32>,
    /// Single-camera height, pixels.
    #[arg(long, requires = "width")]
    pub height: Option<u32>,
    /// Single-camera horizontal field of view, degrees.
    #[arg(long, requires = "width")]
    pub hfov_deg: Option<f32>,
    /// Depth noise model: none, d435.
    #[arg(long, default_value = "none")]
    pub depth_noise: String,
    /// Also write depth (float32 metres) and instance ids (uint16) as .npy.
    #[arg(long)]
    pub npy: bool,
    /// Output directory.
    #[arg(long, default_value = "out/render")]
    pub out: PathBuf,
}

fn rig_of(args: &RenderArgs) -> Result<CameraRig> {
    if let Some(p) = args.pitch_deg {
        check_deg("--pitch-deg", p, -90.0, 90.0)?;
    }
    if let Some(h) = args.hfov_deg {
        check_deg("--hfov-deg", h, 0.0, 180.0)?;
    }
    if let (Some(w), Some(h), Some(hfov)) = (args.width, args.height, args.hfov_deg) {
        let spec = CameraSpec::from_hfov(w, h, hfov.to_radians(), 0.05, 20.0)?;
        let mount = CameraMount {
            yaw_rad: 0.0,
            pitch_down_rad: args.pitch_deg.unwrap_or(0.0).to_radians(),
            height_m: 1.25,
            forward_m: 0.0,
        };
        return Ok(CameraRig::new(vec![MountedCamera::new("front", mount, spec)?])?);
    }
    Ok(match (args.rig.as_str(), args.pitch_deg) {
        ("groundingvln", Some(p)) => CameraRig::groundingvln(p.to_radians())?,
        (name, Some(_)) => {
            CameraRig::preset(name)?;
            anyhow::bail!(
                "--pitch-deg applies to the groundingvln rig or a single camera (--width), not the {name} preset"
            )
        }
        (name, None) => CameraRig::preset(name)?,
    })
}

fn default_pose(scene: &Scene, seed: u64) -> Result<PlanarPose> {
    let (_, grid) = map_of(scene, &AgentConfig::r2r_ce())?;
    let comp = grid.largest_component().context("the scene has no navigable area")?;
    let p = grid
        .sample_navigable(&mut Pcg64Mcg::seed_from_u64(seed), Some(comp))
        .context("no navigable cell")?;
    // face the centre of the room we stand in, which usually shows the most of it
    let yaw = scene
        .room_at(p)
        .map(|r| {
            let big = r
                .rects
                .iter()
                .max_by(|a, b| a.area_m2().total_cmp(&b.area_m2()))
                .expect("rooms have rects");
            let c = big.center_m();
            (c[1] - p[1]).atan2(c[0] - p[0])
        })
        .unwrap_or(0.0);
    Ok(PlanarPose::new(p[0], p[1], yaw))
}

/// Run `gvln render`.
pub fn run(args: RenderArgs) -> Result<()> {
    let rig = rig_of(&args)?;
    let noise = DepthNoise::preset(&args.depth_noise)?;
    let mesh_file = args.scene.as_ref().filter(|p| gvln_scenes::import::is_mesh_file(p));
    if mesh_file.is_none() && (args.mesh_up.is_some() || args.mesh_offset_z_m.is_some()) {
        anyhow::bail!("--mesh-up and --mesh-offset-z-m apply to a mesh file (--scene X.glb, .gltf, .obj) only");
    }
    let (scene, box_pose) = match &args.scene {
        Some(path) if mesh_file.is_some() => {
            let up_axis = match args.mesh_up.as_deref().unwrap_or("y").to_ascii_lowercase().as_str() {
                "y" => UpAxis::Y,
                "z" => UpAxis::Z,
                other => anyhow::bail!("--mesh-up must be y or z, found {other:?}"),
            };
            let offset_z_m = args.mesh_offset_z_m.unwrap_or(0.0);
            anyhow::ensure!(
                offset_z_m.is_finite(),
                "--mesh-offset-z-m must be finite, found {offset_z_m}"
            );
            let options = ImportOptions {
                up_axis,
                offset_m: [0.0, 0.0, offset_z_m],
                ..Default::default()
            };
            (gvln_scenes::import_scene_file(path, &options)?, None)
        }
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
            if BoxHouse::looks_like(&text) {
                let bh = BoxHouse::from_json(&text)?;
                let pose = bh.camera_poses.first().copied();
                (bh.to_scene(), pose)
            } else {
                (Scene::from_json(&text)?, None)
            }
        }
        None => (HouseGenerator::new(HouseSpec::default())?.generate(args.seed)?, None),
    };
    let (pose, z_m) = match (&args.pose, box_pose) {
        (Some(s), _) => {
            let (x, y, yaw) = parse_pose(s)?;
            check_in_bounds(&scene, x, y)?;
            (PlanarPose::new(x, y, yaw), args.z_m.unwrap_or(0.0))
        }
        (None, Some(p)) => {
            check_in_bounds(&scene, p.x, p.y).context("the box house's camera_poses[0]")?;
            // the file gives the eye height; the rig adds its own mount height to the feet
            let eye_m = rig.cameras()[0].mount().height_m;
            (PlanarPose::new(p.x, p.y, p.yaw_rad()), args.z_m.unwrap_or(p.z - eye_m))
        }
        (None, None) => (default_pose(&scene, args.seed)?, args.z_m.unwrap_or(0.0)),
    };
    let renderer = Renderer::new(&scene);
    let mut obs = Observation::for_rig(&rig);
    anyhow::ensure!(z_m.is_finite(), "--z-m must be finite, found {z_m}");
    let mut world_from_base = pose.world_from_base();
    world_from_base.translation.z += z_m;
    rig.render(&renderer, &world_from_base, &mut obs, &mut RenderScratch::default())?;
    // Every camera seeing nothing at all (no surface before the far plane) means the eye is
    // outside the scene: above its roof or below its floor (--z-m), not a view anyone wants.
    anyhow::ensure!(
        obs.depth_m.iter().any(|d| *d > 0.0),
        "no surface is visible from ({}, {}) m at feet height {z_m} m: the eye is outside the scene",
        pose.x_m,
        pose.y_m
    );
    noise.apply_to_observation(&rig, &mut obs, &mut Pcg64Mcg::seed_from_u64(args.seed))?;
    let (w, h) = (obs.width_px, obs.height_px);
    ensure_dir(&args.out)?;
    write_png_rgb(args.out.join("rgb.png"), &obs.rgb, w, h)?;
    write_png_rgb(
        args.out.join("depth.png"),
        &depth_colormap(&obs.depth_m, w, h, DEPTH_VIS_MAX_M)?,
        w,
        h,
    )?;
    write_png_rgb(args.out.join("instance.png"), &instance_colors(&obs.instance), w, h)?;
    if mesh_file.is_some() {
        let (map, _) = map_of(&scene, &AgentConfig::r2r_ce())?;
        super::util::write_file(&args.out.join("map.png"), &map.encode_png()?)?;
    }
    let (strip, sw, sh) = observation_strip(&obs, DEPTH_VIS_MAX_M)?;
    write_png_rgb(args.out.join("strip.png"), &strip, sw, sh)?;
    if args.npy {
        write_npy(args.out.join("depth_m.npy"), &obs.depth_m, &[h as usize, w as usize])?;
        write_npy(args.out.join("instance.npy"), &obs.instance, &[h as usize, w as usize])?;
    }
    let valid = obs.depth_m.iter().filter(|d| **d > 0.0).count();
    let mut ids: Vec<u16> = obs.instance.clone();
    ids.sort_unstable();
    ids.dedup();
    println!(
        "{}x{} view from ({:.2}, {:.2}, {:.0} deg): {:.1}% valid depth, {} instances visible -> {}",
        w,
        h,
        pose.x_m,
        pose.y_m,
        pose.yaw_rad.to_degrees(),
        100.0 * valid as f64 / obs.depth_m.len() as f64,
        ids.iter().filter(|i| **i != 0).count(),
        args.out.display()
    );
    Ok(())
}
