//! [`HouseCache`]: the houses a batch of environments has built lately (scene, grid, collision
//! world, renderer and episodes), shared read-only by its envs, least recently used evicted.

use std::sync::{Arc, Mutex, OnceLock};

use gvln_sim::nav::GoalField;
use gvln_sim::render::Renderer;

use crate::episode::{Episode, GroundTruth};
use crate::error::Result;
use crate::rl::ResolvedNavConfig;
use crate::task::{EpisodeGenerator, HouseContext};

/// One built house of a split. Read-only once built: envs hold it by `Arc` and keep their own
/// agent state (the `ctx.world.agent` is never moved; only `ctx.world.physics` is queried).
pub struct CachedHouse {
    /// Index of the house within its split's range.
    pub index: u64,
    /// Scene, grid and collision world.
    pub ctx: HouseContext,
    /// Renderer of the scene.
    pub renderer: Renderer,
    /// The house's episodes with their ground truth (fixed by the config seed).
    pub episodes: Vec<(Episode, GroundTruth)>,
    /// Geodesic distance fields to each episode's goal (layered on a multi-storey house),
    /// computed on first use (a few ms each, which would otherwise be paid on every reset).
    goal_fields: Vec<OnceLock<Arc<GoalField>>>,
}

impl CachedHouse {
    /// The distance field to the goal of episode `k` (index into `episodes`), computed once.
    pub fn goal_field(&self, k: usize) -> Result<Arc<GoalField>> {
        let cell = &self.goal_fields[k];
        if let Some(f) = cell.get() {
            return Ok(f.clone());
        }
        let f = Arc::new(self.ctx.goal_field(self.episodes[k].0.goal_position_m)?);
        // Another env may have set it meanwhile: both are the same pure function of the grid.
        Ok(cell.get_or_init(|| f).clone())
    }
}

/// A house being built or built: envs wanting the same absent house wait on its lock instead of
/// building it twice.
type Slot = Arc<Mutex<Option<Arc<CachedHouse>>>>;

struct Lru {
    entries: Vec<(u64, Slot, u64)>,
    clock: u64,
}

/// A thread-safe LRU of built houses, shared by the envs of a [`crate::rl::VecEnv`] (or owned by
/// one env). What an env observes does not depend on what is cached: a house is a pure function
/// of its index and the config, so sharing changes speed only.
pub struct HouseCache {
    lru: Mutex<Lru>,
    capacity: usize,
}

impl HouseCache {
    /// An empty cache holding at most `capacity` (>= 1) houses.
    pub fn new(capacity: usize) -> Self {
        HouseCache {
            lru: Mutex::new(Lru {
                entries: Vec::with_capacity(capacity.max(1)),
                clock: 0,
            }),
            capacity: capacity.max(1),
        }
    }

    /// Most houses held.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Number of houses held (built or being built).
    pub fn len(&self) -> usize {
        self.lock().entries.len()
    }

    /// Whether no house is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Lru> {
        self.lru.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// House `index`, building it (and its episodes) if absent. The cache lock is not held while
    /// building, so other envs proceed with other houses.
    pub fn get_or_build(
        &self,
        index: u64,
        cfg: &ResolvedNavConfig,
        gen: &EpisodeGenerator,
        seed: u64,
    ) -> Result<Arc<CachedHouse>> {
        let slot = {
            let mut lru = self.lock();
            lru.clock += 1;
            let now = lru.clock;
            if let Some(e) = lru.entries.iter_mut().find(|e| e.0 == index) {
                e.2 = now;
                e.1.clone()
            } else {
                let slot: Slot = Arc::new(Mutex::new(None));
                if lru.entries.len() < self.capacity {
                    lru.entries.push((index, slot.clone(), now));
                } else {
                    let oldest = (0..lru.entries.len())
                        .min_by_key(|&i| lru.entries[i].2)
                        .expect("capacity >= 1");
                    lru.entries[oldest] = (index, slot.clone(), now);
                }
                slot
            }
        };
        let mut built = slot.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(h) = built.as_ref() {
            return Ok(h.clone());
        }
        match build_house(index, cfg, gen, seed) {
            Ok(h) => {
                let h = Arc::new(h);
                *built = Some(h.clone());
                Ok(h)
            }
            Err(e) => {
                drop(built);
                // Forget the failed slot so it does not take a place in the cache.
                self.lock().entries.retain(|x| !Arc::ptr_eq(&x.1, &slot));
                Err(e)
            }
        }
    }
}

fn build_house(index: u64, cfg: &ResolvedNavConfig, gen: &EpisodeGenerator, seed: u64) -> Result<CachedHouse> {
    let episodes = gen.house_episodes(cfg.split, index, cfg.style, seed)?;
    let house_seed = cfg.split.house_seed(index, gen_houses(gen, cfg));
    let ctx = HouseContext::build(&cfg.gen.house, &cfg.agent, house_seed)?;
    let renderer = Renderer::new(&ctx.scene);
    let goal_fields = episodes.iter().map(|_| OnceLock::new()).collect();
    Ok(CachedHouse {
        index,
        ctx,
        renderer,
        episodes,
        goal_fields,
    })
}

fn gen_houses(gen: &EpisodeGenerator, cfg: &ResolvedNavConfig) -> u64 {
    let c = gen.config();
    match cfg.split {
        crate::task::Split::Train | crate::task::Split::ValSeen => c.train_houses,
        crate::task::Split::ValUnseen => c.val_unseen_houses,
        crate::task::Split::Test => c.test_houses,
    }
}
