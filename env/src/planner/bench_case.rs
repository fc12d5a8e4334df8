//! [`BenchCase`]: one seeded start/goal pair of the planner bench, with its [`Difficulty`].

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use gvln_scenes::Scene;
use gvln_sim::nav::{DistanceField, NavGrid};

use crate::error::{EnvError, Result};
use crate::planner::BenchConfig;
use crate::route::polyline;
use crate::task::mix;

/// How hard a pair is, from its geodesic length and the doors (room changes) on its shortest path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Difficulty {
    /// No door and a geodesic under 5 m.
    Easy,
    /// Neither easy nor hard.
    Medium,
    /// Two doors or more, or a geodesic of 10 m or more.
    Hard,
}

impl Difficulty {
    /// Every difficulty, easiest first.
    pub const ALL: [Difficulty; 3] = [Difficulty::Easy, Difficulty::Medium, Difficulty::Hard];

    /// The class of a pair with geodesic `geodesic_m` (metres) crossing `doors` doors.
    pub fn classify(geodesic_m: f32, doors: u32) -> Difficulty {
        if doors >= 2 || geodesic_m >= 10.0 {
            Difficulty::Hard
        } else if doors == 0 && geodesic_m < 5.0 {
            Difficulty::Easy
        } else {
            Difficulty::Medium
        }
    }

    /// `easy`, `medium` or `hard`.
    pub fn name(self) -> &'static str {
        match self {
            Difficulty::Easy => "easy",
            Difficulty::Medium => "medium",
            Difficulty::Hard => "hard",
        }
    }
}

/// One start/goal pair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchCase {
    /// Index over all cases of the run (`house_index * pairs + pair`).
    pub index: usize,
    /// House index within the split.
    pub house_index: usize,
    /// House seed.
    pub house_seed: u64,
    /// Pair index within the house.
    pub pair: usize,
    /// Its class.
    pub difficulty: Difficulty,
    /// Start, world xy metres.
    pub start_m: [f32; 2],
    /// Start heading, radians (counter-clockwise from +x).
    pub start_yaw_rad: f32,
    /// Goal, world xy metres.
    pub goal_m: [f32; 2],
    /// Geodesic distance start -> goal on the true grid, metres.
    pub geodesic_m: f32,
    /// Room changes along the geodesic path (doorways and open-plan openings crossed).
    pub doors: u32,
    /// Seed of the case's depth noise and odometry.
    pub seed: u64,
}

/// Room changes along `path` (densified to 0.1 m): each time the room under the path changes to
/// another room (points outside every room do not count).
pub fn doors_crossed(scene: &Scene, path: &[[f32; 2]]) -> u32 {
    let mut current: Option<u32> = None;
    let mut n = 0;
    for p in polyline::resample(path, 0.1) {
        if let Some(r) = scene.room_at(p).map(|r| r.id) {
            if current.is_some_and(|c| c != r) {
                n += 1;
            }
            current = Some(r);
        }
    }
    n
}

/// Goals tried per pair, and starts per goal (one distance field serves all starts of a goal).
const GOAL_TRIES: usize = 16;
const START_TRIES: usize = 16;

/// The `cfg.pairs` cases of one house. Starts and goals are drawn on `clear_grid` (the true
/// geometry with the planners' inflation and two cells to spare, so every pair is feasible on a
/// perfectly observed map) from its largest component; the geodesic is measured on `true_grid`.
/// Pair `k` aims at difficulty `k mod 3` (easy, medium, hard) and takes the first pair of that
/// class, else the first valid pair drawn. Reproducible from `cfg.seed` and the house seed.
pub fn sample_cases(
    cfg: &BenchConfig,
    house_index: usize,
    house_seed: u64,
    scene: &Scene,
    true_grid: &NavGrid,
    clear_grid: &NavGrid,
) -> Result<Vec<BenchCase>> {
    let comp = clear_grid
        .largest_component()
        .ok_or_else(|| EnvError::Invalid(format!("house {house_seed}: nothing is navigable with clearance")))?;
    let mut rng = Pcg64Mcg::seed_from_u64(mix(&[cfg.seed, house_seed, 0x706c_616e]));
    let mut out = Vec::with_capacity(cfg.pairs);
    for k in 0..cfg.pairs {
        let target = Difficulty::ALL[k % 3];
        let mut fallback: Option<([f32; 2], [f32; 2], f32, u32)> = None;
        let mut chosen = None;
        'goals: for _ in 0..GOAL_TRIES {
            let Some(goal) = clear_grid.sample_navigable(&mut rng, Some(comp)) else {
                break;
            };
            let Ok(field) = DistanceField::from_goal(true_grid, goal) else {
                continue;
            };
            for _ in 0..START_TRIES {
                let Some(start) = clear_grid.sample_navigable(&mut rng, Some(comp)) else {
                    break;
                };
                let Some(geo) = field.distance_m(start) else { continue };
                if geo < cfg.min_geodesic_m || geo > cfg.max_geodesic_m {
                    continue;
                }
                let Some(path) = field.path_from(true_grid, start) else {
                    continue;
                };
                let doors = doors_crossed(scene, &path);
                if Difficulty::classify(geo, doors) == target {
                    chosen = Some((start, goal, geo, doors));
                    break 'goals;
                }
                fallback.get_or_insert((start, goal, geo, doors));
            }
        }
        let Some((start, goal, geo, doors)) = chosen.or(fallback) else {
            return Err(EnvError::Invalid(format!(
                "house {house_seed}: no start/goal pair with a geodesic in [{}, {}] m",
                cfg.min_geodesic_m, cfg.max_geodesic_m
            )));
        };
        let yaw: f32 = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
        out.push(BenchCase {
            index: house_index * cfg.pairs + k,
            house_index,
            house_seed,
            pair: k,
            difficulty: Difficulty::classify(geo, doors),
            start_m: start,
            start_yaw_rad: yaw,
            goal_m: goal,
            geodesic_m: geo,
            doors,
            seed: mix(&[cfg.seed, house_seed, k as u64]),
        });
    }
    Ok(out)
}
