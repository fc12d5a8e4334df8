//! [`HouseCache`]: the few houses an environment has built lately (scene, grid, world, renderer and
//! episodes), least recently used evicted.

use gvln_sim::render::Renderer;

use crate::episode::{Episode, GroundTruth};
use crate::error::Result;
use crate::rl::ResolvedNavConfig;
use crate::task::{EpisodeGenerator, HouseContext};

/// One built house of a split.
pub struct CachedHouse {
    /// Index of the house within its split's range.
    pub index: u64,
    /// Scene, grid and collision world.
    pub ctx: HouseContext,
    /// Renderer of the scene.
    pub renderer: Renderer,
    /// The house's episodes with their ground truth (fixed by the config seed).
    pub episodes: Vec<(Episode, GroundTruth)>,
    last_used: u64,
}

/// An LRU of built houses.
pub struct HouseCache {
    houses: Vec<CachedHouse>,
    capacity: usize,
    clock: u64,
}

impl HouseCache {
    /// An empty cache holding at most `capacity` (>= 1) houses.
    pub fn new(capacity: usize) -> Self {
        HouseCache {
            houses: Vec::with_capacity(capacity.max(1)),
            capacity: capacity.max(1),
            clock: 0,
        }
    }

    /// Number of houses held.
    pub fn len(&self) -> usize {
        self.houses.len()
    }

    /// Whether no house is held.
    pub fn is_empty(&self) -> bool {
        self.houses.is_empty()
    }

    /// The slot of house `index`, building it (and its episodes) if absent.
    pub fn get_or_build(
        &mut self,
        index: u64,
        cfg: &ResolvedNavConfig,
        gen: &EpisodeGenerator,
        seed: u64,
    ) -> Result<usize> {
        self.clock += 1;
        if let Some(slot) = self.houses.iter().position(|h| h.index == index) {
            self.houses[slot].last_used = self.clock;
            return Ok(slot);
        }
        let episodes = gen.house_episodes(cfg.split, index, cfg.style, seed)?;
        let house_seed = cfg.split.house_seed(index, gen_houses(gen, cfg));
        let ctx = HouseContext::build(&cfg.gen.house, &cfg.agent, house_seed)?;
        let renderer = Renderer::new(&ctx.scene);
        let house = CachedHouse {
            index,
            ctx,
            renderer,
            episodes,
            last_used: self.clock,
        };
        if self.houses.len() < self.capacity {
            self.houses.push(house);
            Ok(self.houses.len() - 1)
        } else {
            let slot = (0..self.houses.len())
                .min_by_key(|&i| self.houses[i].last_used)
                .expect("capacity >= 1");
            self.houses[slot] = house;
            Ok(slot)
        }
    }

    /// The house in `slot`.
    pub fn get_mut(&mut self, slot: usize) -> &mut CachedHouse {
        &mut self.houses[slot]
    }

    /// The house in `slot`.
    pub fn get(&self, slot: usize) -> &CachedHouse {
        &self.houses[slot]
    }
}

fn gen_houses(gen: &EpisodeGenerator, cfg: &ResolvedNavConfig) -> u64 {
    let c = gen.config();
    match cfg.split {
        crate::task::Split::Train | crate::task::Split::ValSeen => c.train_houses,
        crate::task::Split::ValUnseen => c.val_unseen_houses,
        crate::task::Split::Test => c.test_houses,
    }
}
