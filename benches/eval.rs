//! Evaluator throughput: episodes/s and primitive steps/s of `gvln eval --policy shortest-path`
//! with the stitched `groundingvln` rig rendering every step, and the episode generation rate.
//! The reference is the paper's agent: 37 s of VLM time per episode on an RTX 4090, so the
//! simulator's share per episode is reported as a fraction of that.
//!
//! It also runs the full depth-noise robustness check of issue 5: the `pixel-oracle` grounded policy
//! (protocol text -> parser -> executor) on the same episodes with clean and D435-like depth, and
//! with noisy odometry, printing SR/SPL and the SR drop (the paper: 69.9 -> 65.5 for its VLM).
//!
//! Run: `cargo bench --bench eval` (`GVLN_BENCH_EPISODES` sets the count, default 100;
//! `GVLN_BENCH_ORACLE_EPISODES` the pixel-oracle count, default 200).

use std::time::Instant;

use gvln_env::episode::InstructionStyle;
use gvln_env::eval::{EvalConfig, Evaluator};
use gvln_env::executor::{ExecutorConfig, PoseSource};
use gvln_env::policy::{BuiltinPolicy, PixelOracleFactory};
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, Split};
use gvln_sim::sensor::DepthNoise;

/// Seconds of VLM inference per episode reported by the paper (appendix "Inference Efficiency").
const PAPER_SECONDS_PER_EPISODE: f64 = 37.0;

fn main() {
    let n: usize = std::env::var("GVLN_BENCH_EPISODES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let gen = EpisodeGenerator::new(EpisodeGenConfig::default()).unwrap();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let t0 = Instant::now();
        let set = pool.install(|| gen.generate(Split::ValUnseen, n, InstructionStyle::R2r, 0).unwrap());
        let gen_s = t0.elapsed().as_secs_f64();
        println!(
            "episode generation, {threads} thread(s): {n} episodes in {gen_s:.2} s = {:.1} episodes/s",
            n as f64 / gen_s
        );
        for render in [false, true] {
            let ev = Evaluator::new(EvalConfig {
                always_render: render,
                ..Default::default()
            })
            .unwrap();
            let report = pool.install(|| ev.run(&set, &BuiltinPolicy::ShortestPath, None).unwrap());
            let per_ep = report.seconds / n as f64;
            println!(
                "eval shortest-path, {threads} thread(s), rendering {}: {:.1} episodes/s, {:.0} steps/s, {:.1} ms/episode \
                 ({:.4}% of the paper's {PAPER_SECONDS_PER_EPISODE} s VLM time per episode), SR {:.3}",
                if render { "on (groundingvln 960x256 RGB-D-instance every step)" } else { "off" },
                n as f64 / report.seconds,
                report.total_steps as f64 / report.seconds,
                1e3 * per_ep * threads as f64,
                100.0 * per_ep * threads as f64 / PAPER_SECONDS_PER_EPISODE,
                report.summary.sr
            );
        }
    }
    let n_oracle: usize = std::env::var("GVLN_BENCH_ORACLE_EPISODES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let set = gen
        .generate(Split::ValUnseen, n_oracle, InstructionStyle::R2r, 0)
        .unwrap();
    let mut base_sr = None;
    for (name, noise, pose) in [
        ("clean depth, gt pose", DepthNoise::None, PoseSource::Gt),
        ("d435 depth, gt pose", DepthNoise::d435(), PoseSource::Gt),
        (
            "clean depth, noisy odometry",
            DepthNoise::None,
            PoseSource::NoisyOdometry,
        ),
    ] {
        let cfg = EvalConfig {
            depth_noise: noise,
            executor: ExecutorConfig {
                pose,
                ..Default::default()
            },
            ..Default::default()
        };
        let report = Evaluator::new(cfg)
            .unwrap()
            .run_decisions(&set, &PixelOracleFactory::default(), None)
            .unwrap();
        let s = &report.summary;
        let drop = base_sr
            .map(|b: f64| format!(", SR drop {:.1} points", 100.0 * (b - s.sr)))
            .unwrap_or_default();
        base_sr.get_or_insert(s.sr);
        println!(
            "pixel-oracle, {n_oracle} val_unseen episodes, {name}: SR {:.1} SPL {:.1} NE {:.2} m, {:.2} decisions/episode, \
             {:.1} s{drop}",
            100.0 * s.sr,
            100.0 * s.spl,
            s.ne_m,
            s.decisions,
            report.seconds
        );
    }
}
