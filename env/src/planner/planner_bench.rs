//! [`PlannerBench`]: every planner on every case, driving the agent with the real physics and
//! building its map from depth rendered after every step.
//!
//! One run: the agent is placed at the case's start; each step the executor's map takes the new
//! depth frame (through the estimated pose: ground truth or noisy odometry), the map becomes an
//! [`OccupancyGrid`] (obstacles inflated by the agent radius plus the executor's margin; kept free
//! near the agent), the planner hears what changed ([`MapUpdate`]) and is asked for a path at the
//! start, when new depth blocks a segment of its path that was clear when planned, after a
//! collision, and when its path is used up short of the goal. A pure-pursuit follower (the
//! executor's: steer at the path point `lookahead_m` ahead, turn in place when off by more than
//! half a turn step) emits the primitive actions. Cases run in parallel (rayon); a run depends only
//! on its case and planner, so results (timings aside) are the same for any thread count.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use gvln_scenes::{HouseGenerator, Scene};
use gvln_sim::frames::wrap_angle;
use gvln_sim::nav::{NavGrid, NavGridConfig};
use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::{PlanarPose, PrimitiveAction};
use gvln_sim::sensor::{CameraRig, Observation};
use gvln_sim::world::World;

use crate::error::{EnvError, Result};
use crate::executor::{Executor, SimEnv};
use crate::planner::{
    sample_cases, BenchCase, BenchConfig, BenchReport, CaseInfo, MapUpdate, OccupancyGrid, PlanRequest, PlannerFactory,
    PlannerSummary, RunOutcome, RunRecord,
};
use crate::task::mix;

/// One house prepared for the bench: scene, true grid, renderer and its cases.
pub struct BenchHouse {
    /// The scene.
    pub scene: Scene,
    /// The true navigation grid of the agent.
    pub true_grid: Arc<NavGrid>,
    /// The renderer.
    pub renderer: Renderer,
    /// Its cases.
    pub cases: Vec<BenchCase>,
}

/// The planner bench (see the module docs).
#[derive(Clone, Debug)]
pub struct PlannerBench {
    cfg: BenchConfig,
    rig: CameraRig,
}

impl PlannerBench {
    /// A bench with a validated config.
    pub fn new(cfg: BenchConfig) -> Result<Self> {
        cfg.validate()?;
        let rig = CameraRig::preset(&cfg.rig)?;
        Ok(PlannerBench { cfg, rig })
    }

    /// The configuration.
    pub fn config(&self) -> &BenchConfig {
        &self.cfg
    }

    /// Generate house `index` of the configured split and sample its cases.
    pub fn house(&self, index: usize) -> Result<BenchHouse> {
        let cfg = &self.cfg;
        let seed = cfg.split.house_seed(index as u64, cfg.houses as u64);
        let scene = HouseGenerator::new(cfg.house.clone())?.generate(seed)?;
        let true_grid = NavGrid::build(&scene, &cfg.agent.nav_grid_config())?;
        // Pairs must be feasible for a planner on a perfectly observed map, goal cell included:
        // the map blocks cell centres within the inflation of an obstacle cell's centre, which is
        // up to half a cell diagonal off the surface, and the goal's cell centre is as far off the
        // goal: two cells of clearance beyond the inflation cover both.
        let clear = NavGridConfig {
            agent_radius_m: cfg.inflation_m() + 2.0 * cfg.executor.cell_m,
            ..cfg.agent.nav_grid_config()
        };
        let clear_grid = NavGrid::build(&scene, &clear)?;
        let cases = sample_cases(cfg, index, seed, &scene, &true_grid, &clear_grid)?;
        let renderer = Renderer::new(&scene);
        Ok(BenchHouse {
            scene,
            true_grid: Arc::new(true_grid),
            renderer,
            cases,
        })
    }

    /// Run every planner on every case. `progress` is called with the number of finished runs.
    pub fn run(
        &self,
        planners: &[&dyn PlannerFactory],
        progress: Option<&(dyn Fn(usize) + Sync)>,
    ) -> Result<BenchReport> {
        if planners.is_empty() {
            return Err(EnvError::Config {
                field: "planners".into(),
                reason: "at least one planner is needed".into(),
            });
        }
        let names: Vec<String> = planners.iter().map(|p| p.name()).collect();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(EnvError::Config {
                    field: "planners".into(),
                    reason: format!("planner name {n:?} given twice"),
                });
            }
        }
        let t0 = Instant::now();
        let done = AtomicUsize::new(0);
        let per_house: Vec<Result<(Vec<BenchCase>, Vec<RunRecord>)>> = (0..self.cfg.houses)
            .into_par_iter()
            .map(|h| {
                let house = self.house(h)?;
                let jobs: Vec<(usize, usize)> = (0..house.cases.len())
                    .flat_map(|c| (0..planners.len()).map(move |p| (c, p)))
                    .collect();
                let runs: Vec<Result<RunRecord>> = jobs
                    .par_iter()
                    .map(|&(c, p)| {
                        let r = self.run_case(&house, &house.cases[c], planners[p]);
                        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                        if let Some(f) = progress {
                            f(n);
                        }
                        r
                    })
                    .collect();
                let runs = runs.into_iter().collect::<Result<Vec<_>>>()?;
                Ok((house.cases, runs))
            })
            .collect();
        let mut cases = Vec::new();
        let mut runs = Vec::new();
        for r in per_house {
            let (c, r) = r?;
            cases.extend(c);
            runs.extend(r);
        }
        let summaries = names.iter().map(|n| PlannerSummary::of(n, &runs, &cases)).collect();
        Ok(BenchReport {
            config: self.cfg.clone(),
            cases,
            planners: summaries,
            runs,
            seconds: t0.elapsed().as_secs_f64(),
        })
    }

    /// One planner on one case of `house` (see the module docs).
    pub fn run_case(&self, house: &BenchHouse, case: &BenchCase, factory: &dyn PlannerFactory) -> Result<RunRecord> {
        let cfg = &self.cfg;
        let ex_cfg = &cfg.executor;
        let mut world = World::new(&house.scene, cfg.agent.clone())?;
        world.set_agent_pose(case.start_m[0], case.start_m[1], case.start_yaw_rad)?;
        let mut obs = Observation::for_rig(&self.rig);
        let mut scratch = RenderScratch::default();
        let mut env = SimEnv::new(
            &mut world,
            &house.renderer,
            &self.rig,
            &mut obs,
            &mut scratch,
            cfg.depth_noise,
            Pcg64Mcg::seed_from_u64(mix(&[case.seed, 1])),
            cfg.max_steps,
            0.0,
        )?;
        let start = PlanarPose::new(case.start_m[0], case.start_m[1], case.start_yaw_rad);
        let mut ex = Executor::new(ex_cfg.clone(), &cfg.agent, &self.rig, start, mix(&[case.seed, 2]))?;
        ex.sync(&env)?;
        let name = factory.name();
        let mut planner = factory.make(&CaseInfo {
            true_grid: house.true_grid.clone(),
            goal_m: case.goal_m,
            seed: case.seed,
        })?;
        let goal = case.goal_m;
        let inflate = cfg.inflation_m();
        // The executor's A* keeps this much around the agent free of inflation.
        let keep_free = cfg.inflation_m() + ex_cfg.cell_m;
        let tol = 0.5 * cfg.agent.turn_angle_rad + 1e-4;
        let mut grid: Option<OccupancyGrid> = None;
        let mut frame = None;
        // The path and, per segment, whether it was clear on the map it was planned on.
        let mut path: Vec<[f32; 2]> = Vec::new();
        let mut was_clear: Vec<bool> = Vec::new();
        let mut need_plan = true;
        let mut rec = RunRecord {
            case: case.index,
            planner: name.clone(),
            outcome: RunOutcome::StepLimit,
            steps: 0,
            collisions: 0,
            plan_calls: 0,
            replans: 0,
            plans_through_obstacles: 0,
            driven_m: 0.0,
            path_ratio: None,
            final_distance_m: 0.0,
            plan_times_s: Vec::new(),
            trajectory_m: Vec::new(),
            last_plan_m: Vec::new(),
        };
        let outcome = loop {
            let est = ex.estimated_pose();
            let here = [est.x_m, est.y_m];
            if dist(here, goal) <= ex_cfg.arrival_radius_m {
                let t = env.true_pose();
                break if dist([t.x_m, t.y_m], goal) <= cfg.success_radius_m {
                    RunOutcome::Success
                } else {
                    RunOutcome::OffGoal
                };
            }
            if env.steps_left() == 0 {
                break RunOutcome::StepLimit;
            }
            if rec.collisions >= cfg.max_collisions {
                break RunOutcome::CollisionStuck;
            }
            if frame != Some(env.frame) {
                frame = Some(env.frame);
                let g = OccupancyGrid::from_local_map(ex.map(), inflate, here, keep_free, &[here, goal], 1.0);
                if let Some(prev) = &grid {
                    match g.changed_cells(prev) {
                        Some(ch) if ch.is_empty() => {}
                        Some(ch) => planner.map_changed(MapUpdate::Changed(&ch)),
                        None => planner.map_changed(MapUpdate::Reset),
                    }
                }
                if !need_plan {
                    need_plan = path
                        .windows(2)
                        .zip(&was_clear)
                        .any(|(w, &c)| c && !g.segment_clear(w[0], w[1]));
                }
                grid = Some(g);
            }
            let g = grid.as_ref().expect("built above");
            let fresh = need_plan;
            if need_plan {
                let req = PlanRequest {
                    grid: g,
                    start: est,
                    goal_m: goal,
                    unknown_cost: ex_cfg.unknown_cost,
                };
                let t = Instant::now();
                let planned = planner.plan(&req)?;
                rec.plan_times_s.push(t.elapsed().as_secs_f64());
                rec.plan_calls += 1;
                let Some(p) = planned else {
                    break RunOutcome::NoPath;
                };
                check_path(&name, &p, g, factory.privileged())?;
                was_clear = p.windows(2).map(|w| g.segment_clear(w[0], w[1])).collect();
                rec.plans_through_obstacles += was_clear.iter().any(|c| !c) as u32;
                path = p;
                rec.last_plan_m = path.clone();
                need_plan = false;
            }
            // Drop the path points already reached, then steer at the lookahead point.
            while path.len() > 1 && dist(path[1], here) < ex_cfg.lookahead_m.min(0.15) {
                path.remove(0);
                if !was_clear.is_empty() {
                    was_clear.remove(0);
                }
            }
            if path.len() <= 1 {
                if fresh {
                    // A new plan that ends where the agent stands, short of the goal.
                    break RunOutcome::NoPath;
                }
                need_plan = true;
                continue;
            }
            path[0] = here;
            let target = lookahead(&path, ex_cfg.lookahead_m);
            let err = wrap_angle((target[1] - here[1]).atan2(target[0] - here[0]) - est.yaw_rad);
            let action = if err > tol {
                PrimitiveAction::TurnLeft
            } else if err < -tol {
                PrimitiveAction::TurnRight
            } else {
                PrimitiveAction::MoveForward
            };
            let out = env.step(action)?;
            ex.sync(&env)?;
            if out.collided {
                rec.collisions += 1;
                need_plan = true;
            }
        };
        rec.outcome = outcome;
        rec.steps = env.steps;
        rec.replans = rec.plan_calls.saturating_sub(1);
        rec.trajectory_m = env.positions_m.iter().map(|p| [p[0], p[1]]).collect();
        rec.driven_m = rec.trajectory_m.windows(2).map(|w| dist(w[0], w[1])).sum();
        let t = env.true_pose();
        rec.final_distance_m = dist([t.x_m, t.y_m], goal);
        if outcome == RunOutcome::Success {
            rec.path_ratio = Some(rec.driven_m / case.geodesic_m.max(1e-6));
        }
        Ok(rec)
    }
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// A planner's path must have a point, finite coordinates, and (unless the planner is privileged)
/// every point on the map.
fn check_path(name: &str, path: &[[f32; 2]], grid: &OccupancyGrid, privileged: bool) -> Result<()> {
    if path.is_empty() {
        return Err(EnvError::Invalid(format!("planner {name:?} returned an empty path")));
    }
    for (k, p) in path.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(EnvError::Invalid(format!(
                "planner {name:?} returned a non-finite point {k}: {p:?}"
            )));
        }
        if !privileged && !grid.contains(*p) {
            let o = grid.origin_m();
            let (w, h) = (
                grid.width() as f32 * grid.cell_m(),
                grid.height() as f32 * grid.cell_m(),
            );
            return Err(EnvError::Invalid(format!(
                "planner {name:?} returned point {k} {p:?} outside the map x in [{}, {}), y in [{}, {}) m",
                o[0],
                o[0] + w,
                o[1],
                o[1] + h
            )));
        }
    }
    Ok(())
}

/// The point `ahead_m` along the polyline from its first point (or its last point).
fn lookahead(path: &[[f32; 2]], ahead_m: f32) -> [f32; 2] {
    let mut left = ahead_m;
    for w in path.windows(2) {
        let seg = dist(w[0], w[1]);
        if seg >= left && seg > 0.0 {
            let t = left / seg;
            return [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
        }
        left -= seg;
    }
    *path.last().expect("a path has at least one point")
}
