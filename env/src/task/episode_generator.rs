//! [`EpisodeGenerator`]: R2R-CE-like episodes on generated houses, needing no downloaded data.
//!
//! Per house: start and goal sampled on the navigable grid of the agent preset with a geodesic
//! distance in `[min_geodesic_m, max_geodesic_m]`; the reference path is the geodesic path
//! simplified into 4-7 waypoints that keep room transitions and turns, plus its dense 0.25 m
//! resampling (the `locations` VLN-CE uses for nDTW); the ground-truth actions are the oracle
//! follower's primitive actions executed with the real physics. Instructions are written from
//! route facts ([`crate::task::route_analysis`]).
//!
//! On two-storey houses (`house.storeys == 2`) start and goal are nodes of the layered grid
//! ([`LayeredNavGrid`]) on the floors, a share `cross_floor_fraction` of the episodes with start
//! and goal on different floors; the geodesic, the reference path (3-D, z = feet height on
//! floors, treads and landings) and the follower use the layered field
//! ([`LayeredDistanceField`]), and the waypoints keep the foot and top of every flight so the
//! instruction can say "go up the stairs". Single-storey generation is unchanged.

use std::collections::BTreeMap;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use gvln_scenes::{HouseGenerator, HouseSpec, Scene};
use gvln_sim::nav::{DistanceField, GoalField, LayeredDistanceField, LayeredNavGrid, NavGrid};
use gvln_sim::robot::{AgentConfig, PrimitiveAction};
use gvln_sim::world::World;

use crate::episode::{Episode, EpisodeSet, GroundTruth, Instruction, InstructionStyle, Subtask, Vocabulary};
use crate::error::{EnvError, Result};
use crate::instruction::InstructionWriter;
use crate::policy::ShortestPathFollower;
use crate::route::polyline;
use crate::task::route_analysis::{room_at_height, route_facts, route_facts_3d};
use crate::task::Split;

/// Most episodes one house may hold ([`EpisodeGenConfig::episodes_per_house`]); R2R averages
/// about 230 per scan.
pub const MAX_EPISODES_PER_HOUSE: usize = 10_000;

/// How episodes are generated. Defaults follow R2R-CE where it has a number.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EpisodeGenConfig {
    /// Agent preset the navigable grid, physics and ground-truth actions use.
    pub agent: AgentConfig,
    /// Houses.
    pub house: HouseSpec,
    /// Houses in the train / val_seen range.
    pub train_houses: u64,
    /// Houses in the val_unseen range.
    pub val_unseen_houses: u64,
    /// Houses in the test range.
    pub test_houses: u64,
    /// Episodes drawn per house.
    pub episodes_per_house: usize,
    /// Minimum start-goal geodesic distance, metres (R2R-like: 5).
    pub min_geodesic_m: f32,
    /// Maximum start-goal geodesic distance, metres (R2R-like: 20).
    pub max_geodesic_m: f32,
    /// Fewest reference waypoints (start and goal included).
    pub min_waypoints: usize,
    /// Most reference waypoints.
    pub max_waypoints: usize,
    /// Spacing of the dense ground-truth locations, metres.
    pub dense_spacing_m: f32,
    /// `goals[0].radius` written into episodes (the VLN-CE success distance), metres.
    pub goal_radius_m: f32,
    /// Start/goal draws per episode before the house is given up on.
    pub max_tries: usize,
    /// Primitive-step budget of the ground-truth follower (the task's 500).
    pub max_steps: usize,
    /// Share of the episodes of a multi-storey house whose start and goal are on different
    /// floors (each episode draws it with this probability), in `[0, 1]`; unused on one storey.
    pub cross_floor_fraction: f64,
}

impl Default for EpisodeGenConfig {
    fn default() -> Self {
        EpisodeGenConfig {
            agent: AgentConfig::r2r_ce(),
            house: HouseSpec::default(),
            train_houses: 2000,
            val_unseen_houses: 200,
            test_houses: 200,
            episodes_per_house: 5,
            min_geodesic_m: 5.0,
            max_geodesic_m: 20.0,
            min_waypoints: 4,
            max_waypoints: 7,
            dense_spacing_m: 0.25,
            goal_radius_m: 3.0,
            max_tries: 400,
            max_steps: 500,
            cross_floor_fraction: 0.5,
        }
    }
}

impl EpisodeGenConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| {
            Err(EnvError::Config {
                field: field.into(),
                reason,
            })
        };
        self.agent.validate()?;
        self.house.validate()?;
        if self.train_houses == 0 || self.val_unseen_houses == 0 || self.test_houses == 0 {
            return bad("train_houses/val_unseen_houses/test_houses", "must all be > 0".into());
        }
        // a house's episodes are generated together when it is first visited: an absurd count
        // would stall the first reset for hours instead of failing here
        if !(1..=MAX_EPISODES_PER_HOUSE).contains(&self.episodes_per_house) {
            return bad(
                "episodes_per_house",
                format!(
                    "must be in 1..={MAX_EPISODES_PER_HOUSE}, found {}",
                    self.episodes_per_house
                ),
            );
        }
        if !(self.min_geodesic_m.is_finite() && self.min_geodesic_m > 0.0 && self.max_geodesic_m > self.min_geodesic_m)
        {
            return bad(
                "min_geodesic_m/max_geodesic_m",
                format!(
                    "need 0 < min < max, found {} and {}",
                    self.min_geodesic_m, self.max_geodesic_m
                ),
            );
        }
        if self.min_waypoints < 2 || self.max_waypoints < self.min_waypoints {
            return bad(
                "min_waypoints/max_waypoints",
                format!(
                    "need 2 <= min <= max, found {} and {}",
                    self.min_waypoints, self.max_waypoints
                ),
            );
        }
        if !(self.dense_spacing_m.is_finite() && self.dense_spacing_m > 0.0) {
            return bad(
                "dense_spacing_m",
                format!("must be > 0, found {}", self.dense_spacing_m),
            );
        }
        if !(self.goal_radius_m.is_finite() && self.goal_radius_m > 0.0) {
            return bad("goal_radius_m", format!("must be > 0, found {}", self.goal_radius_m));
        }
        if self.max_tries == 0 || self.max_steps == 0 {
            return bad("max_tries/max_steps", "must be > 0".into());
        }
        if !(0.0..=1.0).contains(&self.cross_floor_fraction) {
            return bad(
                "cross_floor_fraction",
                format!("must be in [0, 1], found {}", self.cross_floor_fraction),
            );
        }
        Ok(())
    }

    /// Houses in `split` (its seeds are the split's first this many).
    pub fn houses_in(&self, split: Split) -> u64 {
        match split {
            Split::Train | Split::ValSeen => self.train_houses,
            Split::ValUnseen => self.val_unseen_houses,
            Split::Test => self.test_houses,
        }
    }
}

/// One house built for episode work: scene, grid and collision world.
pub struct HouseContext {
    /// The house seed.
    pub seed: u64,
    /// The scene.
    pub scene: Scene,
    /// Navigable grid for the agent.
    pub grid: NavGrid,
    /// Collision world with the agent.
    pub world: World,
    /// The layered grid of a multi-storey scene (floors, treads, landings), `None` on one
    /// storey; geodesics there use it instead of `grid`, which sees the ground floor only.
    pub layered: Option<Arc<LayeredNavGrid>>,
}

impl HouseContext {
    /// Generate house `seed` and build its grid and world for `agent`.
    pub fn build(house: &HouseSpec, agent: &AgentConfig, seed: u64) -> Result<HouseContext> {
        let scene = HouseGenerator::new(house.clone())?.generate(seed)?;
        HouseContext::from_scene(scene, agent, seed)
    }

    /// Build grid and world for an existing scene.
    pub fn from_scene(scene: Scene, agent: &AgentConfig, seed: u64) -> Result<HouseContext> {
        let grid = NavGrid::build(&scene, &agent.nav_grid_config())?;
        let world = World::new(&scene, agent.clone())?;
        let layered = match scene.is_multi_storey() {
            true => Some(Arc::new(LayeredNavGrid::build(&scene, agent, grid.cell_m())?)),
            false => None,
        };
        Ok(HouseContext {
            seed,
            scene,
            grid,
            world,
            layered,
        })
    }

    /// The geodesic distance field to `goal_m` (world, z = feet height): layered on a
    /// multi-storey scene, planar (z ignored) otherwise. Errors when the goal is not on the
    /// grid (planar: a non-navigable cell; layered: no standable height within max climb).
    pub fn goal_field(&self, goal_m: [f32; 3]) -> Result<GoalField> {
        Ok(match &self.layered {
            Some(l) => GoalField::Layered(LayeredDistanceField::from_goal(
                l.clone(),
                [goal_m[0], goal_m[1]],
                goal_m[2],
            )?),
            None => GoalField::Planar(DistanceField::from_goal(&self.grid, [goal_m[0], goal_m[1]])?),
        })
    }

    /// Place the agent at `p` (z = feet height; ignored on one storey) with heading `yaw_rad`.
    pub fn place_agent(&mut self, p: [f32; 3], yaw_rad: f32) -> Result<()> {
        match self.layered {
            Some(_) => self.world.set_agent_pose_at_height(p[0], p[1], p[2], yaw_rad)?,
            None => self.world.set_agent_pose(p[0], p[1], yaw_rad)?,
        }
        Ok(())
    }
}

/// Generates episode sets.
#[derive(Clone, Debug)]
pub struct EpisodeGenerator {
    cfg: EpisodeGenConfig,
}

impl EpisodeGenerator {
    /// A generator with a validated config.
    pub fn new(cfg: EpisodeGenConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(EpisodeGenerator { cfg })
    }

    /// The configuration.
    pub fn config(&self) -> &EpisodeGenConfig {
        &self.cfg
    }

    /// `count` episodes of `split` in `style`, reproducible from `seed` whatever the thread count.
    /// Houses are visited in order, `episodes_per_house` episodes each; a house on which episodes
    /// cannot be drawn is skipped (deterministically). Episode ids are `house_index *
    /// episodes_per_house + k`, so a smaller set is a prefix of a larger one.
    pub fn generate(&self, split: Split, count: usize, style: InstructionStyle, seed: u64) -> Result<EpisodeSet> {
        let per = self.cfg.episodes_per_house;
        let houses_in_split = self.cfg.houses_in(split);
        // at most `per` episodes per house: a larger request can never be met (and must not be
        // allocated up front)
        let most = houses_in_split.saturating_mul(per as u64);
        if count as u64 > most {
            return Err(EnvError::Invalid(format!(
                "{count} episodes asked of split {split}, which has {houses_in_split} houses of at most {per} episodes each ({most})"
            )));
        }
        let mut out: Vec<(Episode, GroundTruth)> = Vec::with_capacity(count);
        let mut next_house = 0u64;
        let mut last_error: Option<EnvError> = None;
        while out.len() < count {
            if next_house >= houses_in_split {
                return Err(EnvError::Invalid(format!(
                    "split {split} has {houses_in_split} houses, which yielded only {} of {count} episodes{}",
                    out.len(),
                    last_error.map(|e| format!(" (last error: {e})")).unwrap_or_default()
                )));
            }
            let need_houses = (count - out.len()).div_ceil(per) as u64 + 1;
            let batch: Vec<u64> = (next_house..(next_house + need_houses).min(houses_in_split)).collect();
            next_house += batch.len() as u64;
            let results: Vec<Result<Vec<(Episode, GroundTruth)>>> = batch
                .par_iter()
                .map(|&h| self.house_episodes(split, h, style, seed))
                .collect();
            for r in results {
                match r {
                    Ok(eps) => out.extend(eps),
                    Err(e) => last_error = Some(e),
                }
            }
        }
        out.truncate(count);
        let texts: Vec<String> = out.iter().map(|(e, _)| e.instruction.text.clone()).collect();
        let vocab = Vocabulary::build(texts.iter().map(|s| s.as_str()));
        let mut set = EpisodeSet {
            episodes: Vec::with_capacity(out.len()),
            word_list: vocab.word_list().to_vec(),
            ground_truth: BTreeMap::new(),
        };
        for (ep, gt) in out {
            set.ground_truth.insert(ep.episode_id.clone(), gt);
            set.episodes.push(ep);
        }
        set.tokenize(&vocab);
        set.validate()?;
        Ok(set)
    }

    /// The episodes of one house of a split (house `index` within the split's range).
    pub fn house_episodes(
        &self,
        split: Split,
        index: u64,
        style: InstructionStyle,
        seed: u64,
    ) -> Result<Vec<(Episode, GroundTruth)>> {
        let house_seed = split.house_seed(index, self.cfg.houses_in(split));
        let mut ctx = HouseContext::build(&self.cfg.house, &self.cfg.agent, house_seed)?;
        if let Some(layered) = ctx.layered.clone() {
            return self.layered_house_episodes(&mut ctx, &layered, split, index, style, seed);
        }
        let comp = ctx
            .grid
            .largest_component()
            .ok_or_else(|| EnvError::Invalid(format!("house {house_seed} has no navigable area")))?;
        let mut rng = Pcg64Mcg::seed_from_u64(mix(&[seed, split.stream_tag(), house_seed, style as u64]));
        let writer = InstructionWriter::new(style);
        let mut out = Vec::new();
        for k in 0..self.cfg.episodes_per_house {
            let id = index * self.cfg.episodes_per_house as u64 + k as u64;
            let ep = self.sample_episode(&mut ctx, comp, &writer, &mut rng, split, id)?;
            out.push(ep);
        }
        Ok(out)
    }

    fn sample_episode(
        &self,
        ctx: &mut HouseContext,
        comp: u32,
        writer: &InstructionWriter,
        rng: &mut Pcg64Mcg,
        split: Split,
        id: u64,
    ) -> Result<(Episode, GroundTruth)> {
        let cfg = &self.cfg;
        for _ in 0..cfg.max_tries {
            let (Some(start), Some(goal)) = (
                ctx.grid.sample_navigable(rng, Some(comp)),
                ctx.grid.sample_navigable(rng, Some(comp)),
            ) else {
                break;
            };
            let straight = polyline::dist(start, goal);
            if straight > cfg.max_geodesic_m || straight < 0.5 * cfg.min_geodesic_m {
                continue;
            }
            let field = DistanceField::from_goal(&ctx.grid, goal)?;
            let Some(d0) = field.distance_m(start) else { continue };
            if d0 < cfg.min_geodesic_m || d0 > cfg.max_geodesic_m {
                continue;
            }
            let Some(path) = field.path_from(&ctx.grid, start) else {
                continue;
            };
            let heading: f32 = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            // The ground truth must be executable with the real physics; otherwise draw again.
            let Some(actions) = self.oracle_actions(ctx, &field, start, heading) else {
                continue;
            };
            let dense = polyline::resample(&path, cfg.dense_spacing_m);
            let wp_idx = self.waypoint_indices(&ctx.scene, &dense);
            let waypoints: Vec<[f32; 2]> = wp_idx.iter().map(|&i| dense[i]).collect();
            let facts = route_facts(&ctx.scene, &ctx.world.physics, &waypoints, heading);
            let written = writer.write(&facts, rng)?;
            let instruction = episode_instruction(&written, &facts, writer);
            let ep_id = id.to_string();
            let ep = Episode {
                episode_id: ep_id.clone(),
                trajectory_id: ep_id,
                scene_id: scene_id(ctx.seed),
                house_seed: Some(ctx.seed),
                house_storeys: Some(self.cfg.house.storeys),
                split: split.name().to_string(),
                start_position_m: [start[0], start[1], 0.0],
                start_heading_rad: heading,
                goal_position_m: [goal[0], goal[1], 0.0],
                goal_radius_m: cfg.goal_radius_m,
                reference_path_m: waypoints.iter().map(|p| [p[0], p[1], 0.0]).collect(),
                geodesic_distance_m: Some(d0),
                instruction,
            };
            let gt = GroundTruth {
                locations_m: dense.iter().map(|p| [p[0], p[1], 0.0]).collect(),
                actions,
            };
            return Ok((ep, gt));
        }
        Err(EnvError::Invalid(format!(
            "house {}: no start/goal pair with geodesic distance in [{}, {}] m after {} tries",
            ctx.seed, cfg.min_geodesic_m, cfg.max_geodesic_m, cfg.max_tries
        )))
    }

    /// The follower's actions from `start` with the real physics, ending with STOP within the
    /// success radius; `None` when it fails (the pair is then redrawn).
    fn oracle_actions(
        &self,
        ctx: &mut HouseContext,
        field: &DistanceField,
        start: [f32; 2],
        heading: f32,
    ) -> Option<Vec<u8>> {
        ctx.world.set_agent_pose(start[0], start[1], heading).ok()?;
        let follower = ShortestPathFollower::new(self.cfg.agent.turn_angle_rad, self.cfg.agent.forward_step_m);
        let mut actions = Vec::new();
        for _ in 0..self.cfg.max_steps {
            let a = follower.next_action(&ctx.grid, field, ctx.world.agent_pose());
            actions.push(a.index());
            if a == PrimitiveAction::Stop {
                let p = ctx.world.agent_pose();
                let d = field.distance_m([p.x_m, p.y_m])?;
                return (d < self.cfg.goal_radius_m).then_some(actions);
            }
            ctx.world.step_primitive(a);
        }
        None
    }

    /// The episodes of a multi-storey house: start and goal on floor nodes of the layered grid's
    /// largest component, on different floors with probability `cross_floor_fraction`.
    fn layered_house_episodes(
        &self,
        ctx: &mut HouseContext,
        lg: &Arc<LayeredNavGrid>,
        split: Split,
        index: u64,
        style: InstructionStyle,
        seed: u64,
    ) -> Result<Vec<(Episode, GroundTruth)>> {
        let (labels, sizes) = lg.components();
        let comp = (0..sizes.len())
            .max_by_key(|&c| (sizes[c], std::cmp::Reverse(c)))
            .ok_or_else(|| EnvError::Invalid(format!("house {}: no standable area", ctx.seed)))?
            as u32;
        let floors: Vec<Vec<usize>> = ctx
            .scene
            .storeys
            .iter()
            .map(|st| {
                (0..lg.num_nodes())
                    .filter(|&k| labels[k] == comp && (lg.node_z_m[k] - st.floor_z_m).abs() < 1e-4)
                    .collect()
            })
            .collect();
        if let Some(k) = floors.iter().position(|f| f.is_empty()) {
            return Err(EnvError::Invalid(format!(
                "house {}: storey {k} is not connected to the largest standable area",
                ctx.seed
            )));
        }
        // Every walk between floors crosses the middle of the first flight: the field from there
        // bounds a cross-floor pair's geodesic from both sides before its own field is built.
        let flight = ctx
            .scene
            .stairs
            .first()
            .and_then(|s| s.flights.first())
            .copied()
            .ok_or_else(|| EnvError::Invalid(format!("house {}: multi-storey but no staircase", ctx.seed)))?;
        let mid = [
            flight.foot_m[0] + 0.5 * flight.run_m() * flight.direction[0],
            flight.foot_m[1] + 0.5 * flight.run_m() * flight.direction[1],
        ];
        let mid_z = flight.surface_z_m(mid).unwrap_or(flight.foot_m[2]);
        let via_stairs = LayeredDistanceField::from_goal(lg.clone(), mid, mid_z)?;
        let mut rng = Pcg64Mcg::seed_from_u64(mix(&[seed, split.stream_tag(), ctx.seed, style as u64]));
        let writer = InstructionWriter::new(style);
        let mut out = Vec::new();
        for k in 0..self.cfg.episodes_per_house {
            let id = index * self.cfg.episodes_per_house as u64 + k as u64;
            let pick = LayeredPick {
                lg,
                floors: &floors,
                via_stairs: &via_stairs,
                stairs_width_m: flight.width_m,
            };
            out.push(self.sample_layered_episode(ctx, &pick, &writer, &mut rng, split, id)?);
        }
        Ok(out)
    }

    fn sample_layered_episode(
        &self,
        ctx: &mut HouseContext,
        pick: &LayeredPick,
        writer: &InstructionWriter,
        rng: &mut Pcg64Mcg,
        split: Split,
        id: u64,
    ) -> Result<(Episode, GroundTruth)> {
        let cfg = &self.cfg;
        let lg = pick.lg;
        let cross = rng.random_bool(cfg.cross_floor_fraction);
        let n_floors = pick.floors.len();
        for _ in 0..cfg.max_tries {
            let sf = rng.random_range(0..n_floors);
            let gf = if cross {
                (sf + rng.random_range(1..n_floors)) % n_floors
            } else {
                sf
            };
            let s = pick.floors[sf][rng.random_range(0..pick.floors[sf].len())];
            let g = pick.floors[gf][rng.random_range(0..pick.floors[gf].len())];
            let (sxy, gxy) = (<[f32; 2]>::from(lg.node_xy(s)), <[f32; 2]>::from(lg.node_xy(g)));
            let (sz, gz) = (lg.node_z_m[s], lg.node_z_m[g]);
            if cross {
                let v = pick.via_stairs.values_m();
                let est = v[s] + v[g];
                if !est.is_finite() || est < cfg.min_geodesic_m || est - pick.stairs_width_m > cfg.max_geodesic_m {
                    continue;
                }
            } else {
                let straight = polyline::dist(sxy, gxy);
                if straight > cfg.max_geodesic_m || straight < 0.5 * cfg.min_geodesic_m {
                    continue;
                }
            }
            let field = LayeredDistanceField::from_goal(lg.clone(), gxy, gz)?;
            let Some(d0) = field.distance_m(sxy, sz) else { continue };
            if d0 < cfg.min_geodesic_m || d0 > cfg.max_geodesic_m {
                continue;
            }
            let Some(path) = field.path_from(sxy, sz) else { continue };
            let heading: f32 = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let Some(actions) = self.oracle_actions_layered(ctx, &field, [sxy[0], sxy[1], sz], heading) else {
                continue;
            };
            let xy: Vec<[f32; 2]> = path.iter().map(|p| [p[0], p[1]]).collect();
            let dense = polyline::resample(&xy, cfg.dense_spacing_m);
            // the feet height along the dense path: the floor, tread or landing under each point
            let Some(zs) = lg.heights_along(&path, &segment_fractions(&xy, &dense)) else {
                continue;
            };
            if (zs[zs.len() - 1] - gz).abs() > 1e-4 {
                continue;
            }
            let dense3: Vec<[f32; 3]> = dense.iter().zip(&zs).map(|(p, &z)| [p[0], p[1], z]).collect();
            let rooms: Vec<Option<u32>> = dense3
                .iter()
                .map(|p| room_at_height(&ctx.scene, [p[0], p[1]], p[2]).map(|r| r.id))
                .collect();
            let forced = flight_ends(&ctx.scene, &zs);
            let wp_idx = self.waypoint_indices_with(&dense, &rooms, &forced);
            let waypoints: Vec<[f32; 3]> = wp_idx.iter().map(|&i| dense3[i]).collect();
            let facts = route_facts_3d(&ctx.scene, &ctx.world.physics, &waypoints, heading);
            let written = writer.write(&facts, rng)?;
            let ep_id = id.to_string();
            let ep = Episode {
                episode_id: ep_id.clone(),
                trajectory_id: ep_id,
                scene_id: scene_id(ctx.seed),
                house_seed: Some(ctx.seed),
                house_storeys: Some(self.cfg.house.storeys),
                split: split.name().to_string(),
                start_position_m: [sxy[0], sxy[1], sz],
                start_heading_rad: heading,
                goal_position_m: [gxy[0], gxy[1], gz],
                goal_radius_m: cfg.goal_radius_m,
                reference_path_m: waypoints,
                geodesic_distance_m: Some(d0),
                instruction: episode_instruction(&written, &facts, writer),
            };
            let gt = GroundTruth {
                locations_m: dense3,
                actions,
            };
            return Ok((ep, gt));
        }
        Err(EnvError::Invalid(format!(
            "house {}: no {} start/goal pair with geodesic distance in [{}, {}] m after {} tries",
            ctx.seed,
            if cross { "cross-floor" } else { "same-floor" },
            cfg.min_geodesic_m,
            cfg.max_geodesic_m,
            cfg.max_tries
        )))
    }

    /// [`Self::oracle_actions`] on a layered field: the follower steers, the physics climbs.
    fn oracle_actions_layered(
        &self,
        ctx: &mut HouseContext,
        field: &LayeredDistanceField,
        start: [f32; 3],
        heading: f32,
    ) -> Option<Vec<u8>> {
        ctx.world
            .set_agent_pose_at_height(start[0], start[1], start[2], heading)
            .ok()?;
        let follower = ShortestPathFollower::new(self.cfg.agent.turn_angle_rad, self.cfg.agent.forward_step_m);
        let mut actions = Vec::new();
        for _ in 0..self.cfg.max_steps {
            let z = ctx.world.agent_z_m();
            let a = follower.next_action_layered(field, ctx.world.agent_pose(), z);
            actions.push(a.index());
            if a == PrimitiveAction::Stop {
                let p = ctx.world.agent_pose();
                let d = field.distance_m([p.x_m, p.y_m], z)?;
                return (d < self.cfg.goal_radius_m).then_some(actions);
            }
            ctx.world.step_primitive(a);
        }
        None
    }

    /// Indices into the dense path of the reference waypoints: the endpoints, a point just inside
    /// each newly entered room, and Douglas-Peucker corners, between `min_waypoints` and
    /// `max_waypoints` in number.
    fn waypoint_indices(&self, scene: &Scene, dense: &[[f32; 2]]) -> Vec<usize> {
        let rooms: Vec<Option<u32>> = dense.iter().map(|p| scene.room_at(*p).map(|r| r.id)).collect();
        self.waypoint_indices_with(dense, &rooms, &[])
    }

    /// [`Self::waypoint_indices`] from the room of every dense point, always keeping the
    /// `forced` indices (the ends of stair flights), which take precedence over room changes
    /// in the waypoint budget.
    fn waypoint_indices_with(&self, dense: &[[f32; 2]], rooms: &[Option<u32>], forced: &[usize]) -> Vec<usize> {
        let n = dense.len();
        let (lo, hi) = (self.cfg.min_waypoints, self.cfg.max_waypoints);
        // a room change is recorded a little past the doorway, inside the new room
        let mut transitions = Vec::new();
        let mut current = rooms.first().copied().flatten();
        for (i, r) in rooms.iter().enumerate() {
            if let Some(r) = r {
                if Some(*r) != current {
                    current = Some(*r);
                    transitions.push((i + 2).min(n - 1));
                }
            }
        }
        transitions.retain(|&i| i > 0 && i < n - 1);
        transitions.dedup();
        while !transitions.is_empty() && transitions.len() + 2 + forced.len() > hi {
            // too many rooms for the budget: keep an even subset
            let drop = transitions.len() / 2;
            transitions.remove(drop);
        }
        if !forced.is_empty() {
            transitions.extend(forced.iter().copied().filter(|&i| i > 0 && i < n - 1));
            transitions.sort_unstable();
            transitions.dedup();
        }
        let mut tol = 0.3f32;
        let mut idx = polyline::simplify_indices(dense, tol, &transitions);
        while idx.len() > hi && tol < 50.0 {
            tol *= 1.5;
            idx = polyline::simplify_indices(dense, tol, &transitions);
        }
        while idx.len() < lo && n > idx.len() {
            // split the longest gap (in dense steps) at its middle
            let Some((k, _)) = idx.windows(2).enumerate().max_by_key(|(_, w)| w[1] - w[0]) else {
                break;
            };
            if idx[k + 1] - idx[k] < 2 {
                break;
            }
            let mid = (idx[k] + idx[k + 1]) / 2;
            idx.insert(k + 1, mid);
        }
        idx
    }
}

/// What [`EpisodeGenerator::layered_house_episodes`] draws from: the grid, the floor nodes of
/// each storey, and the field from the middle of the first flight.
struct LayeredPick<'a> {
    lg: &'a Arc<LayeredNavGrid>,
    floors: &'a [Vec<usize>],
    via_stairs: &'a LayeredDistanceField,
    stairs_width_m: f32,
}

/// The episode's instruction with its subtasks (text ranges and waypoint ranges).
fn episode_instruction(
    written: &crate::instruction::WrittenInstruction,
    facts: &crate::instruction::RouteFacts,
    writer: &InstructionWriter,
) -> Instruction {
    let subtasks = written
        .subtasks
        .iter()
        .map(|s| Subtask {
            text: written.text[s.char_start..s.char_end].to_string(),
            char_start: s.char_start,
            char_end: s.char_end,
            checklist: s.checklist.clone(),
            waypoint_start: facts.legs[s.leg_start].waypoint_start,
            waypoint_end: facts.legs[s.leg_end].waypoint_end,
        })
        .collect();
    let mut instruction = Instruction::new(written.text.clone(), writer.style);
    instruction.subtasks = subtasks;
    instruction
}

/// For every point of `dense` (a resampling of the polyline `path`, in order) the segment of
/// `path` it lies on and its fraction along it.
fn segment_fractions(path: &[[f32; 2]], dense: &[[f32; 2]]) -> Vec<(usize, f32)> {
    let mut out = Vec::with_capacity(dense.len());
    let mut k = 0;
    for &p in dense {
        // advance to the segment holding p (the first whose far end is not behind it)
        while k + 1 < path.len() {
            let (a, b) = (path[k], path[k + 1]);
            let len = polyline::dist(a, b);
            let t = if len > 0.0 { polyline::dist(a, p) / len } else { 1.0 };
            if t <= 1.0 + 1e-4 && polyline::point_segment_dist(p, a, b) < 1e-3 {
                out.push((k, t.min(1.0)));
                break;
            }
            k += 1;
        }
        if k + 1 >= path.len() {
            out.push((path.len() - 1, 0.0));
        }
    }
    out
}

/// Dense-path indices of the ends of every stair flight the path walks: the last point before
/// it leaves a floor or landing height and the first point back on one (`zs` = feet heights).
fn flight_ends(scene: &Scene, zs: &[f32]) -> Vec<usize> {
    let level = |z: f32| {
        scene.storeys.iter().any(|s| (s.floor_z_m - z).abs() < 1e-4)
            || scene
                .stairs
                .iter()
                .flat_map(|s| s.landings.iter())
                .any(|l| (l.z_m - z).abs() < 1e-4)
    };
    let mut out = Vec::new();
    for i in 1..zs.len() {
        match (level(zs[i - 1]), level(zs[i])) {
            (true, false) => out.push(i - 1),
            (false, true) => out.push(i),
            _ => {}
        }
    }
    out
}

/// The `scene_id` of a generated house.
pub fn scene_id(house_seed: u64) -> String {
    format!("gvln/house_{house_seed:07}")
}

/// Parse a generated house's `scene_id` back to its seed.
pub fn house_seed_of_scene_id(scene_id: &str) -> Option<u64> {
    scene_id.strip_prefix("gvln/house_")?.parse().ok()
}

/// SplitMix64-style mixing of several words into one seed.
pub fn mix(words: &[u64]) -> u64 {
    let mut h = 0x9E37_79B9_7F4A_7C15u64;
    for &w in words {
        h ^= w
            .wrapping_add(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(h << 6)
            .wrapping_add(h >> 2);
        h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        h ^= h >> 31;
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small_cfg() -> EpisodeGenConfig {
        EpisodeGenConfig {
            episodes_per_house: 3,
            ..EpisodeGenConfig::default()
        }
    }

    #[test]
    fn episodes_are_valid_and_within_spec() {
        let gen = EpisodeGenerator::new(small_cfg()).unwrap();
        let set = gen.generate(Split::ValUnseen, 9, InstructionStyle::R2r, 0).unwrap();
        assert_eq!(set.episodes.len(), 9);
        for ep in &set.episodes {
            println!(
                "{} {:.1}m {} wp: {}",
                ep.episode_id,
                ep.geodesic_distance_m.unwrap(),
                ep.reference_path_m.len(),
                ep.instruction.text
            );
            let d0 = ep.geodesic_distance_m.unwrap();
            assert!((5.0..=20.0).contains(&d0), "{d0}");
            assert!(
                (4..=7).contains(&ep.reference_path_m.len()),
                "{}",
                ep.reference_path_m.len()
            );
            let seed = ep.house_seed.unwrap();
            assert!(seed >= crate::task::VAL_UNSEEN_HOUSE_BASE);
            assert_eq!(house_seed_of_scene_id(&ep.scene_id), Some(seed));
            let gt = set.ground_truth_of(&ep.episode_id).unwrap();
            assert_eq!(*gt.actions.last().unwrap(), 0, "ground truth ends with STOP");
            // dense locations start at the start and end at the goal, 0.25 m apart
            assert_eq!(gt.locations_m[0], ep.start_position_m);
            assert_eq!(*gt.locations_m.last().unwrap(), ep.goal_position_m);
            for w in gt.locations_m.windows(2) {
                let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
                assert!(d <= 0.25 + 1e-3, "{d}");
            }
        }
    }

    fn two_storey_cfg() -> EpisodeGenConfig {
        EpisodeGenConfig {
            house: HouseSpec {
                storeys: 2,
                ..HouseSpec::default()
            },
            episodes_per_house: 4,
            ..EpisodeGenConfig::default()
        }
    }

    #[test]
    fn cross_floor_fraction_is_validated_and_defaults_in_old_configs() {
        let old: EpisodeGenConfig = serde_json::from_str(r#"{"episodes_per_house": 3}"#).unwrap();
        assert_eq!(old.cross_floor_fraction, 0.5);
        let bad = EpisodeGenConfig {
            cross_floor_fraction: 1.5,
            ..EpisodeGenConfig::default()
        };
        let e = EpisodeGenerator::new(bad).unwrap_err().to_string();
        assert!(e.contains("cross_floor_fraction"), "{e}");
    }

    #[test]
    fn two_storey_episodes_cross_floors_climb_and_are_deterministic() {
        let gen = EpisodeGenerator::new(two_storey_cfg()).unwrap();
        let t0 = std::time::Instant::now();
        let set = gen.generate(Split::ValUnseen, 16, InstructionStyle::R2r, 3).unwrap();
        eprintln!(
            "16 episodes on 4 two-storey houses in {:.2} s",
            t0.elapsed().as_secs_f64()
        );
        let again = gen.generate(Split::ValUnseen, 16, InstructionStyle::R2r, 3).unwrap();
        assert_eq!(set, again, "same seed, same episodes");
        let mut cross = 0;
        for ep in &set.episodes {
            let seed = ep.house_seed.unwrap();
            let mut ctx = HouseContext::build(&gen.config().house, &gen.config().agent, seed).unwrap();
            let floors: Vec<f32> = ctx.scene.storeys.iter().map(|s| s.floor_z_m).collect();
            let (sz, gz) = (ep.start_position_m[2], ep.goal_position_m[2]);
            assert!(
                floors.contains(&sz) && floors.contains(&gz),
                "start/goal on floors: {sz} {gz}"
            );
            let gt = set.ground_truth_of(&ep.episode_id).unwrap();
            assert_eq!(gt.locations_m[0], ep.start_position_m);
            assert_eq!(*gt.locations_m.last().unwrap(), ep.goal_position_m);
            assert_eq!(ep.reference_path_m[0][2], sz);
            assert_eq!(ep.reference_path_m.last().unwrap()[2], gz);
            assert!((4..=7).contains(&ep.reference_path_m.len()));
            let d0 = ep.geodesic_distance_m.unwrap();
            assert!((5.0..=20.0).contains(&d0), "{d0}");
            // every dense height is a floor, a landing or the analytic top of the tread below it
            for p in &gt.locations_m {
                // (the height is the cell centre's, so within one riser of the point's own tread)
                let on_tread = ctx.scene.stairs[0].flights.iter().any(|f| {
                    f.surface_z_m([p[0], p[1]])
                        .is_some_and(|z| (z - p[2]).abs() <= f.rise_m + 1e-4)
                });
                let on_landing = ctx.scene.stairs[0].landings.iter().any(|l| l.z_m == p[2]);
                assert!(floors.contains(&p[2]) || on_tread || on_landing, "{p:?}");
            }
            let text = &ep.instruction.text.to_lowercase();
            if sz != gz {
                cross += 1;
                let up = gz > sz;
                let phrases: &[&str] = if up {
                    &["up the stairs", "climb the stairs"]
                } else {
                    &["down the stairs", "stairs down"]
                };
                assert!(phrases.iter().any(|p| text.contains(p)), "{text}");
                let item = if up { "go up the stairs" } else { "go down the stairs" };
                let sub = ep
                    .instruction
                    .subtasks
                    .iter()
                    .find(|s| s.checklist.iter().any(|c| c == item))
                    .unwrap_or_else(|| panic!("no subtask covers the stairs: {:?}", ep.instruction.subtasks));
                assert!(sub.text.contains("stairs"), "{}", sub.text);
                // the reference path's heights go from one floor to the other through the flight
                let zs: Vec<f32> = gt.locations_m.iter().map(|p| p[2]).collect();
                assert!(zs.iter().any(|&z| z > floors[0] + 0.1 && z < floors[1] - 0.1), "{zs:?}");
                let rise = ctx.scene.stairs[0].flights[0].rise_m;
                for w in zs.windows(2) {
                    // 0.25 m apart over treads of 0.26-0.30 m: one riser, two where the cell
                    // quantisation of the heights puts a point on the next tread
                    assert!((w[1] - w[0]).abs() <= 2.0 * rise + 1e-4, "{zs:?}");
                    assert!(if up { w[1] >= w[0] } else { w[1] <= w[0] }, "{zs:?}");
                }
                println!("{} {:.1}m up={up}: {}", ep.episode_id, d0, ep.instruction.text);
            } else {
                assert!(!text.contains("stairs"), "same-floor episode mentions stairs: {text}");
            }
            // the ground truth, executed with the physics, ends near the goal on its floor
            ctx.place_agent(ep.start_position_m, ep.start_heading_rad).unwrap();
            for &a in &gt.actions {
                let a = PrimitiveAction::from_index(a).unwrap();
                if a == PrimitiveAction::Stop {
                    break;
                }
                ctx.world.step_primitive(a);
            }
            let field = ctx.goal_field(ep.goal_position_m).unwrap();
            let p = ctx.world.agent_pose();
            let z = ctx.world.agent_z_m();
            let d = field.distance_m([p.x_m, p.y_m, z]).unwrap();
            assert!(d < 0.5 && d < ep.goal_radius_m, "ends {d} m from the goal");
            assert!((z - gz).abs() < 1e-4, "ends at height {z}, goal at {gz}");
        }
        eprintln!("{cross} of {} episodes cross floors", set.episodes.len());
        assert!((3..=13).contains(&cross), "{cross} of 16 cross floors at fraction 0.5");
    }

    #[test]
    fn cross_floor_fraction_zero_and_one_are_honoured() {
        for (frac, want_cross) in [(0.0, false), (1.0, true)] {
            let gen = EpisodeGenerator::new(EpisodeGenConfig {
                cross_floor_fraction: frac,
                episodes_per_house: 2,
                ..two_storey_cfg()
            })
            .unwrap();
            let set = gen.generate(Split::Train, 4, InstructionStyle::Rxr, 1).unwrap();
            for ep in &set.episodes {
                assert_eq!(ep.start_position_m[2] != ep.goal_position_m[2], want_cross, "{frac}");
            }
        }
    }
}
