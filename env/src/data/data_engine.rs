//! [`DataEngine`]: replays episodes with the agent's executor and labels their anchors from the
//! executed geometry (paper §3.4 and appendix "GroundingCOTVLN-188K Data-Engine Details").
//!
//! Per episode: [`RouteResampler`] -> replay with [`crate::executor::Executor`] on a
//! [`crate::executor::SimEnv`] (never teleporting) -> [`AnchorSelector`] -> frames rendered at the
//! anchors -> [`EntityTracker`] and [`LabelAssembler`] -> [`ReplayedEpisode`]. Every random draw
//! (the stopping radius) comes from `mix(seed, episode id)`, so results do not depend on the
//! thread count or the order episodes are processed in.

use std::collections::BTreeMap;

use rayon::prelude::*;

use gvln_sim::render::Renderer;

use super::{DataEngineConfig, ReplayedEpisode};
use crate::episode::{Episode, EpisodeSet, GroundTruth};
use crate::error::{EnvError, Result};
use crate::task::{EpisodeGenerator, HouseContext, Split};

/// The data engine (cheap to share across threads: it holds only its validated config).
#[derive(Clone, Debug)]
pub struct DataEngine {
    cfg: DataEngineConfig,
}

/// FNV-1a of a string (stable across runs and platforms), for per-episode seeds.
pub(crate) fn hash_str(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

impl DataEngine {
    /// An engine with a validated config.
    pub fn new(cfg: DataEngineConfig) -> Result<Self> {
        cfg.validate()?;
        gvln_sim::sensor::CameraRig::preset(&cfg.rig)?;
        Ok(DataEngine { cfg })
    }

    /// The configuration.
    pub fn config(&self) -> &DataEngineConfig {
        &self.cfg
    }

    /// Replay `episode` (ground truth `gt`) in `house` (the episode's house; its world's agent is
    /// moved) rendering with `renderer` (built from `house.scene`), and label its anchors. `seed`
    /// is the build seed; the episode's own stream is `mix(seed, hash(episode_id))`.
    pub fn replay(
        &self,
        house: &mut HouseContext,
        renderer: &Renderer,
        episode: &Episode,
        gt: &GroundTruth,
        seed: u64,
    ) -> Result<ReplayedEpisode> {
        let _ = (house, renderer, gt, hash_str(&episode.episode_id) ^ seed);
        Err(EnvError::Invalid(format!(
            "episode {}: the data-engine replay is not implemented yet",
            episode.episode_id
        )))
    }

    /// Replay one episode, building its house first (slow per call; the batch functions build each
    /// house once). Errors when the episode has no `house_seed` (not one of our houses).
    pub fn replay_episode(&self, episode: &Episode, gt: &GroundTruth, seed: u64) -> Result<ReplayedEpisode> {
        let house_seed = episode.house_seed.ok_or_else(|| {
            EnvError::Invalid(format!(
                "episode {}: no house_seed (scene {} is not a generated house)",
                episode.episode_id, episode.scene_id
            ))
        })?;
        let mut house = HouseContext::build(&self.cfg.episodes.house, &self.cfg.agent, house_seed)?;
        let renderer = Renderer::new(&house.scene);
        self.replay(&mut house, &renderer, episode, gt, seed)
    }

    /// Generate `episodes` episodes of `split` (with `cfg.episodes`, `cfg.instruction_style` and
    /// `seed`) and [`DataEngine::map_episodes`] them.
    pub fn map_split<R, F>(&self, split: Split, episodes: usize, seed: u64, f: F) -> Result<Vec<R>>
    where
        R: Send,
        F: Fn(Result<ReplayedEpisode>) -> R + Sync,
    {
        let set = EpisodeGenerator::new(self.cfg.episodes.clone())?.generate(
            split,
            episodes,
            self.cfg.instruction_style,
            seed,
        )?;
        self.map_episodes(&set, seed, f)
    }

    /// Replay every episode of `set` in parallel on the current rayon pool (each house built once,
    /// its episodes replayed in order) and map each replay through `f` as soon as it is done, so the
    /// frames it holds are freed early. The output has one entry per episode, in the set's order,
    /// identical for any thread count. A missing ground truth or house seed arrives in `f` as an
    /// `Err`, as does any replay error.
    pub fn map_episodes<R, F>(&self, set: &EpisodeSet, seed: u64, f: F) -> Result<Vec<R>>
    where
        R: Send,
        F: Fn(Result<ReplayedEpisode>) -> R + Sync,
    {
        let mut by_house: BTreeMap<Option<u64>, Vec<usize>> = BTreeMap::new();
        for (i, ep) in set.episodes.iter().enumerate() {
            by_house.entry(ep.house_seed).or_default().push(i);
        }
        let groups: Vec<(Option<u64>, Vec<usize>)> = by_house.into_iter().collect();
        let mut done: Vec<(usize, R)> = groups
            .par_iter()
            .flat_map_iter(|(house_seed, idx)| {
                let mut out = Vec::with_capacity(idx.len());
                let house = house_seed
                    .ok_or_else(|| EnvError::Invalid("episode without a house_seed".into()))
                    .and_then(|s| HouseContext::build(&self.cfg.episodes.house, &self.cfg.agent, s));
                match house {
                    Err(e) => {
                        let msg = e.to_string();
                        for &i in idx {
                            out.push((i, f(Err(EnvError::Invalid(msg.clone())))));
                        }
                    }
                    Ok(mut house) => {
                        let renderer = Renderer::new(&house.scene);
                        for &i in idx {
                            let ep = &set.episodes[i];
                            let r = match set.ground_truth.get(&ep.episode_id) {
                                Some(gt) => self.replay(&mut house, &renderer, ep, gt, seed),
                                None => Err(EnvError::Invalid(format!(
                                    "episode {}: no ground truth in the set",
                                    ep.episode_id
                                ))),
                            };
                            out.push((i, f(r)));
                        }
                    }
                }
                out
            })
            .collect();
        done.sort_by_key(|(i, _)| *i);
        Ok(done.into_iter().map(|(_, r)| r).collect())
    }
}
