//! Data-engine throughput (issue 7 target: ≥ 150 exported samples/s on two cores, i.e. the paper's 188K-sample
//! corpus in about 20 minutes on a laptop).
//!
//! Builds `EPISODES` train episodes on a 2-thread pool (SFT formats only, then with the GEAR RL set), and, as
//! the reference measured in the same run, renders as many stitched `groundingvln` frames as the build exported
//! samples (on the same 2-thread pool, poses along the episodes' reference paths): the ratio says how many
//! frames' worth of rendering one exported sample costs. Run: `cargo bench --bench data` (env `GVLN_BENCH_EPISODES`
//! overrides the episode count).
//!
//! First, the export's PNG writer against its peer: the panoramas of one house's reference paths encoded by
//! `encode_png` (`PngEncoder`) and by the `png` crate itself (`encode_png_with_png`, the files it reproduces),
//! one thread, alternating every round. `GVLN_BENCH_CASE=png` runs only this part.

use std::time::Instant;

use rayon::prelude::*;

use gvln_env::data::{encode_png, encode_png_with_png, BuildConfig, DatasetBuilder, ExportFormats};
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, HouseContext, Split};
use gvln_sim::math::{Pose, Rot3, Vec3};
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::sensor::{CameraRig, Observation};

fn build(episodes: usize, formats: &str, pool: &rayon::ThreadPool) -> (usize, f64) {
    let dir = std::env::temp_dir().join(format!("gvln-bench-data-{}-{formats}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut cfg = BuildConfig::new(Split::Train, episodes, 0);
    cfg.formats = ExportFormats::parse(formats).unwrap();
    let builder = DatasetBuilder::new(cfg).unwrap();
    let t = Instant::now();
    let stats = pool.install(|| builder.build(&dir, None, None)).unwrap();
    let s = t.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    (stats.samples, s)
}

/// Renders `frames` stitched frames spread over the episodes' reference paths (houses built outside the timer).
fn render_baseline(episodes: usize, frames: usize, pool: &rayon::ThreadPool) -> f64 {
    let gen_cfg = EpisodeGenConfig::default();
    let set = EpisodeGenerator::new(gen_cfg.clone())
        .unwrap()
        .generate(Split::Train, episodes, gvln_env::episode::InstructionStyle::R2r, 0)
        .unwrap();
    let mut seeds: Vec<u64> = set.episodes.iter().filter_map(|e| e.house_seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let houses: Vec<(Renderer, Vec<[f32; 3]>)> = seeds
        .par_iter()
        .map(|&s| {
            let h = HouseContext::build(&gen_cfg.house, &gen_cfg.agent, s).unwrap();
            let pts = set
                .episodes
                .iter()
                .filter(|e| e.house_seed == Some(s))
                .flat_map(|e| e.reference_path_m.clone())
                .collect();
            (Renderer::new(&h.scene), pts)
        })
        .collect();
    let rig = CameraRig::preset("groundingvln").unwrap();
    let per_house = frames.div_ceil(houses.len());
    let t = Instant::now();
    pool.install(|| {
        houses.par_iter().for_each(|(r, pts)| {
            let mut obs = Observation::for_rig(&rig);
            let mut scratch = RenderScratch::default();
            for i in 0..per_house {
                let p = pts[i % pts.len()];
                let yaw = i as f32 * 0.7;
                let pose = Pose::from_parts(Vec3::new(p[0], p[1], 0.0), Rot3::from_rotation_z(yaw));
                rig.render(r, &pose, &mut obs, &mut scratch).unwrap();
            }
        })
    });
    (per_house * houses.len()) as f64 / t.elapsed().as_secs_f64()
}

/// Seconds per round of both PNG writers over `frames` panoramas of the first episode's house, five rounds
/// alternating which goes first; checks the files are the same.
fn png_writers(frames: usize) {
    let gen_cfg = EpisodeGenConfig::default();
    let set = EpisodeGenerator::new(gen_cfg.clone())
        .unwrap()
        .generate(Split::Train, 5, gvln_env::episode::InstructionStyle::R2r, 0)
        .unwrap();
    let seed = set.episodes[0].house_seed.unwrap();
    let h = HouseContext::build(&gen_cfg.house, &gen_cfg.agent, seed).unwrap();
    let pts: Vec<[f32; 3]> = set
        .episodes
        .iter()
        .filter(|e| e.house_seed == Some(seed))
        .flat_map(|e| e.reference_path_m.clone())
        .collect();
    let (renderer, rig) = (Renderer::new(&h.scene), CameraRig::preset("groundingvln").unwrap());
    let mut scratch = RenderScratch::default();
    let images: Vec<Observation> = (0..frames)
        .map(|i| {
            let p = pts[i % pts.len()];
            let pose = Pose::from_parts(Vec3::new(p[0], p[1], 0.0), Rot3::from_rotation_z(i as f32 * 0.7));
            let mut obs = Observation::for_rig(&rig);
            rig.render(&renderer, &pose, &mut obs, &mut scratch).unwrap();
            obs
        })
        .collect();
    let time = |f: &dyn Fn(&Observation) -> Vec<u8>| {
        let t = Instant::now();
        for o in &images {
            std::hint::black_box(f(o));
        }
        t.elapsed().as_secs_f64()
    };
    let ours = |o: &Observation| encode_png(o.width_px, o.height_px, &o.rgb).unwrap();
    let peer = |o: &Observation| encode_png_with_png(o.width_px, o.height_px, &o.rgb).unwrap();
    assert!(images.iter().all(|o| ours(o) == peer(o)), "the writers' files differ");
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for round in 0..5 {
        if round % 2 == 0 {
            a.push(time(&ours));
            b.push(time(&peer));
        } else {
            b.push(time(&peer));
            a.push(time(&ours));
        }
    }
    let ratios: Vec<f64> = b.iter().zip(&a).map(|(p, o)| p / o).collect();
    let mb = images.len() as f64 * images[0].rgb.len() as f64 / 1e6;
    println!("PNG writers, {frames} panoramas of 960x256 ({mb:.0} MB of pixels), 1 thread, 5 rounds");
    println!(
        "  encode_png (PngEncoder): {:.1} ms per round; png crate (peer): {:.1} ms; png / PngEncoder per round {}",
        1e3 * a.iter().cloned().fold(f64::INFINITY, f64::min),
        1e3 * b.iter().cloned().fold(f64::INFINITY, f64::min),
        ratios.iter().map(|r| format!("{r:.2}")).collect::<Vec<_>>().join(", ")
    );
}

fn main() {
    png_writers(60);
    if std::env::var("GVLN_BENCH_CASE").as_deref() == Ok("png") {
        return;
    }
    let episodes: usize = std::env::var("GVLN_BENCH_EPISODES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(60);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    println!("data engine, {episodes} train episodes, 2 threads, groundingvln rig (960x256 stitched)");
    let (n_sft, s_sft) = build(episodes, "sharegpt,swift", &pool);
    let sft_rate = n_sft as f64 / s_sft;
    println!("  build sharegpt+swift:       {n_sft} samples in {s_sft:.2} s = {sft_rate:.1} samples/s");
    let (n_all, s_all) = build(episodes, "sharegpt,swift,gear", &pool);
    let all_rate = n_all as f64 / s_all;
    println!("  build sharegpt+swift+gear:  {n_all} samples in {s_all:.2} s = {all_rate:.1} samples/s");
    let fps = render_baseline(episodes, n_sft.max(1), &pool);
    println!("  renderer only, same frames: {fps:.1} stitched frames/s");
    println!(
        "  ratio exported samples/s : rendered frames/s = {:.3} (SFT), {:.3} (with GEAR); target >= 150 samples/s",
        sft_rate / fps,
        all_rate / fps
    );
}
