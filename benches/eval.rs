//! Evaluator throughput: episodes/s and primitive steps/s of `gvln eval --policy shortest-path`
//! with the stitched `groundingvln` rig rendering every step, and the episode generation rate.
//! The reference is the paper's agent: 37 s of VLM time per episode on an RTX 4090, so the
//! simulator's share per episode is reported as a fraction of that.
//!
//! Run: `cargo bench --bench eval` (set `GVLN_BENCH_EPISODES` to change the count, default 100).

use std::time::Instant;

use gvln_env::episode::InstructionStyle;
use gvln_env::eval::{EvalConfig, Evaluator};
use gvln_env::policy::BuiltinPolicy;
use gvln_env::task::{EpisodeGenConfig, EpisodeGenerator, Split};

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
}
