//! [`BenchReport`]: the planner bench's per-run records, per-planner summaries and the comparison
//! table. Everything but the `timing` blocks and `seconds` is deterministic for a seed.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::planner::{BenchCase, BenchConfig, Difficulty};

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunOutcome {
    /// Arrived (estimated pose within `arrival_radius_m`) with the true position within
    /// `success_radius_m` of the goal.
    Success,
    /// The planner reported no path (or a path ending short of the goal it could not extend).
    NoPath,
    /// The step budget ran out.
    StepLimit,
    /// `max_collisions` colliding steps.
    CollisionStuck,
    /// Arrived by the estimate, but the true position is farther than `success_radius_m` from
    /// the goal (odometry drift).
    OffGoal,
}

impl RunOutcome {
    /// The snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            RunOutcome::Success => "success",
            RunOutcome::NoPath => "no_path",
            RunOutcome::StepLimit => "step_limit",
            RunOutcome::CollisionStuck => "collision_stuck",
            RunOutcome::OffGoal => "off_goal",
        }
    }
}

/// One planner on one case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// [`BenchCase::index`].
    pub case: usize,
    /// Planner name.
    pub planner: String,
    /// How it ended.
    pub outcome: RunOutcome,
    /// Primitive steps taken.
    pub steps: usize,
    /// Steps that collided.
    pub collisions: u32,
    /// Calls of [`crate::planner::Planner::plan`].
    pub plan_calls: u32,
    /// Plan calls after the first.
    pub replans: u32,
    /// Plans with a segment through a blocked cell of the map they were planned on.
    pub plans_through_obstacles: u32,
    /// Length driven (true positions), metres.
    pub driven_m: f32,
    /// `driven_m / geodesic_m` on success.
    pub path_ratio: Option<f32>,
    /// True distance to the goal at the end, metres.
    pub final_distance_m: f32,
    /// Wall-clock time of every plan call, seconds (not serialized: not deterministic).
    #[serde(skip)]
    pub plan_times_s: Vec<f64>,
    /// True positions after reset and after every step, world xy metres (not serialized).
    #[serde(skip)]
    pub trajectory_m: Vec<[f32; 2]>,
    /// The last plan, world xy metres (not serialized).
    #[serde(skip)]
    pub last_plan_m: Vec<[f32; 2]>,
}

/// Planning time per call, milliseconds (wall clock: varies run to run).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanTiming {
    /// Plan calls measured.
    pub calls: usize,
    /// Median, ms.
    pub median_ms: f64,
    /// 95th percentile (nearest rank), ms.
    pub p95_ms: f64,
    /// Mean, ms.
    pub mean_ms: f64,
}

/// One planner over all cases.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerSummary {
    /// Planner name.
    pub planner: String,
    /// Runs (cases).
    pub runs: usize,
    /// Fraction of runs that succeeded.
    pub success_rate: f64,
    /// Success rate per difficulty (only classes with cases).
    pub success_by_difficulty: BTreeMap<String, f64>,
    /// Mean `driven / geodesic` over successes.
    pub path_ratio_mean: Option<f64>,
    /// Median `driven / geodesic` over successes.
    pub path_ratio_median: Option<f64>,
    /// Mean colliding steps per run.
    pub collisions_mean: f64,
    /// Mean re-plans per run.
    pub replans_mean: f64,
    /// Mean steps per run.
    pub steps_mean: f64,
    /// Runs per outcome other than success.
    pub failures: BTreeMap<String, usize>,
    /// Planning time per call.
    pub timing: PlanTiming,
}

/// Everything a bench run produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// The configuration.
    pub config: BenchConfig,
    /// Every case, in index order.
    pub cases: Vec<BenchCase>,
    /// One summary per planner, in the order given.
    pub planners: Vec<PlannerSummary>,
    /// Every run, case-major then planner order.
    pub runs: Vec<RunRecord>,
    /// Wall-clock seconds of the run.
    pub seconds: f64,
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x;
        n += 1;
    }
    (n > 0).then(|| s / n as f64)
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(|a, b| a.total_cmp(b));
    v
}

/// Nearest-rank percentile `q` in [0, 1] of sorted values.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = (q * sorted.len() as f64).ceil().max(1.0) as usize;
    sorted[rank.min(sorted.len()) - 1]
}

fn median(sorted: &[f64]) -> Option<f64> {
    let n = sorted.len();
    (n > 0).then(|| {
        if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        }
    })
}

impl PlannerSummary {
    /// The summary of `planner`'s runs over `cases`.
    pub fn of(planner: &str, runs: &[RunRecord], cases: &[BenchCase]) -> PlannerSummary {
        let mine: Vec<&RunRecord> = runs.iter().filter(|r| r.planner == planner).collect();
        let n = mine.len();
        let ok = |r: &&RunRecord| r.outcome == RunOutcome::Success;
        let mut by_diff = BTreeMap::new();
        for d in Difficulty::ALL {
            let of_d: Vec<&&RunRecord> = mine.iter().filter(|r| cases[r.case].difficulty == d).collect();
            if !of_d.is_empty() {
                let s = of_d.iter().filter(|r| ok(r)).count();
                by_diff.insert(d.name().to_string(), s as f64 / of_d.len() as f64);
            }
        }
        let ratios = sorted(mine.iter().filter_map(|r| r.path_ratio.map(f64::from)).collect());
        let mut failures = BTreeMap::new();
        for r in mine.iter().filter(|r| !ok(r)) {
            *failures.entry(r.outcome.name().to_string()).or_insert(0) += 1;
        }
        let times = sorted(
            mine.iter()
                .flat_map(|r| r.plan_times_s.iter().map(|t| t * 1e3))
                .collect(),
        );
        PlannerSummary {
            planner: planner.to_string(),
            runs: n,
            success_rate: if n == 0 {
                0.0
            } else {
                mine.iter().filter(|r| ok(r)).count() as f64 / n as f64
            },
            success_by_difficulty: by_diff,
            path_ratio_mean: mean(ratios.iter().copied()),
            path_ratio_median: median(&ratios),
            collisions_mean: mean(mine.iter().map(|r| r.collisions as f64)).unwrap_or(0.0),
            replans_mean: mean(mine.iter().map(|r| r.replans as f64)).unwrap_or(0.0),
            steps_mean: mean(mine.iter().map(|r| r.steps as f64)).unwrap_or(0.0),
            failures,
            timing: PlanTiming {
                calls: times.len(),
                median_ms: median(&times).unwrap_or(0.0),
                p95_ms: percentile(&times, 0.95),
                mean_ms: mean(times.iter().copied()).unwrap_or(0.0),
            },
        }
    }
}

impl BenchReport {
    /// The report as JSON (what `gvln planners --json` writes and `gvln.planners.bench` returns).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("plain data serializes")
    }

    /// The markdown comparison table.
    pub fn table(&self) -> String {
        let mut counts = BTreeMap::new();
        for c in &self.cases {
            *counts.entry(c.difficulty).or_insert(0usize) += 1;
        }
        let mix: Vec<String> = counts.iter().map(|(d, n)| format!("{n} {}", d.name())).collect();
        let mut out = format!(
            "planner bench: {} houses x {} pairs = {} cases ({}), depth noise {}, pose {}\n\n",
            self.config.houses,
            self.config.pairs,
            self.cases.len(),
            mix.join(", "),
            match self.config.depth_noise {
                gvln_sim::sensor::DepthNoise::None => "none",
                _ => "d435",
            },
            match self.config.executor.pose {
                crate::executor::PoseSource::Gt => "gt",
                crate::executor::PoseSource::NoisyOdometry => "noisy_odometry",
            }
        );
        out += "| planner | SR↑ (%) | easy / med / hard (%) | path / geodesic↓ | collisions↓ | re-plans | plan ms (median) | plan ms (p95) | failures |\n";
        out += "| :-- | --: | :-: | --: | --: | --: | --: | --: | :-- |\n";
        for s in &self.planners {
            let pct = |d: &str| {
                s.success_by_difficulty
                    .get(d)
                    .map(|v| format!("{:.0}", 100.0 * v))
                    .unwrap_or_else(|| "-".into())
            };
            let fails: Vec<String> = s.failures.iter().map(|(k, v)| format!("{k} {v}")).collect();
            out += &format!(
                "| {} | {:.1} | {} / {} / {} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {} |\n",
                s.planner,
                100.0 * s.success_rate,
                pct("easy"),
                pct("medium"),
                pct("hard"),
                s.path_ratio_mean
                    .map(|v| format!("{v:.3}"))
                    .unwrap_or_else(|| "-".into()),
                s.collisions_mean,
                s.replans_mean,
                s.timing.median_ms,
                s.timing.p95_ms,
                if fails.is_empty() { "-".into() } else { fails.join(", ") }
            );
        }
        out
    }
}
