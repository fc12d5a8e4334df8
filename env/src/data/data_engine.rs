//! [`DataEngine`]: replays episodes with the agent's executor and labels their anchors from the
//! executed geometry (paper §3.4 and appendix "GroundingCOTVLN-188K Data-Engine Details").
//!
//! Per episode: [`RouteResampler`] -> replay with [`crate::executor::Executor`] on a
//! [`crate::executor::SimEnv`] (never teleporting) -> [`AnchorSelector`] -> frames rendered at the
//! anchors -> [`EntityTracker`] and [`LabelAssembler`] -> [`ReplayedEpisode`]. Every random draw
//! (the stopping radius) comes from `mix(seed, episode id)`, so results do not depend on the
//! thread count or the order episodes are processed in.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::PlanarPose;
use gvln_sim::sensor::{CameraRig, Observation};

use super::anchor_selector::{path_between, rotation_between};
use super::entity_tracker::mentions;
use super::entity_tracker::segment_entities;
use super::replay::closest_approaches;
use super::{
    AnchorCandidate, AnchorFacts, AnchorKind, AnchorRecord, AnchorSelector, DataEngineConfig, DropReason,
    EntityTracker, LabelAssembler, ObservationPool, PixelTarget, Replay, ReplayCommand, ReplayedEpisode,
    RouteResampler, TrackerParams, TurnRun,
};
use crate::episode::{Episode, EpisodeSet, GroundTruth};
use crate::error::{EnvError, Result};
use crate::instruction::Turn;
use crate::protocol::{nu, Action, MotionSummary, Target};
use crate::task::{mix, EpisodeGenerator, HouseContext, Split};

/// The data engine (cheap to share across threads: it holds only its validated config).
///
/// ```no_run
/// use gvln_env::data::{DataEngine, DataEngineConfig};
/// use gvln_env::protocol::Action;
/// use gvln_env::task::Split;
///
/// let engine = DataEngine::new(DataEngineConfig::default()).unwrap();
/// // Replay two training episodes on the current rayon pool, keeping only a summary of each.
/// let summaries = engine
///     .map_split(Split::Train, 2, 7, |replay| {
///         let r = replay.unwrap();
///         let moves = r.anchors.iter().filter(|a| matches!(a.action, Action::Move { .. })).count();
///         (r.episode.episode_id.clone(), r.anchors.len(), moves, r.stop_survived)
///     })
///     .unwrap();
/// assert_eq!(summaries.len(), 2);
/// ```
#[derive(Clone, Debug)]
pub struct DataEngine {
    cfg: DataEngineConfig,
    /// Frames of finished episodes, rendered into again ([`DataEngine::recycle_frames`]).
    pub(crate) pool: ObservationPool,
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
        Ok(DataEngine {
            cfg,
            pool: ObservationPool::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DataEngineConfig {
        &self.cfg
    }

    /// Replay `episode` in `house` (the episode's house; its world's agent is moved) rendering with
    /// `renderer` (built from `house.scene`), and label its anchors. `gt` is validated only: the
    /// replay follows the (resampled) reference path with the executor, and the subtask alignment
    /// comes from the episode's subtasks (our ground-truth annotation). `seed` is the build seed; the
    /// episode's own stream is `mix(seed, hash(episode_id))`. Errors on an invalid episode, a start
    /// pose that is not free, or a failing component; an episode whose route cannot be followed or
    /// whose STOP does not survive is returned (see `completed`, `stop_survived`, `dropped`).
    pub fn replay(
        &self,
        house: &mut HouseContext,
        renderer: &Renderer,
        episode: &Episode,
        gt: &GroundTruth,
        seed: u64,
    ) -> Result<ReplayedEpisode> {
        let cfg = &self.cfg;
        episode.validate()?;
        gt.validate(&episode.episode_id)?;
        let rig = CameraRig::preset(&cfg.rig)?;
        let route = RouteResampler::from_config(cfg).resample(&episode.reference_path_m)?;
        let ep_seed = mix(&[seed, hash_str(&episode.episode_id)]);
        let raw = Replay::run(cfg, house, renderer, &rig, episode, &route, ep_seed)?;
        let mut rng = Pcg64Mcg::seed_from_u64(mix(&[ep_seed, 0x0000_7374_6f70]));
        let stopping_radius_m: f32 = rng.random_range(0.0..=cfg.max_stop_radius_m);
        let terminal_tolerance_m = stopping_radius_m.max(cfg.stop_tolerance_floor_m);
        let goal = episode.goal_position_m;
        let goal_d = |p: &PlanarPose| (p.x_m - goal[0]).hypot(p.y_m - goal[1]);
        let route_xy: Vec<[f32; 2]> = route.points.iter().map(|p| [p[0], p[1]]).collect();
        // Termination at the sampled radius: the first step within it once every route point but the
        // goal has been passed.
        let full = closest_approaches(&raw.poses, &route_xy);
        let passed = if full.len() >= 2 { full[full.len() - 2].0 } else { 0 };
        // Never within it: the closest approach after that is where the agent stops.
        let within = raw
            .poses
            .iter()
            .enumerate()
            .skip(passed)
            .find(|(_, p)| goal_d(p) <= stopping_radius_m);
        let cut = within
            .or_else(|| {
                if !raw.completed {
                    // An unfinished replay keeps its whole trajectory (its STOP fails anyway).
                    return None;
                }
                raw.poses
                    .iter()
                    .enumerate()
                    .skip(passed)
                    .min_by(|a, b| goal_d(a.1).total_cmp(&goal_d(b.1)).then(a.0.cmp(&b.0)))
            })
            .map(|(i, _)| i)
            .unwrap_or(raw.poses.len() - 1);
        let poses: Vec<PlanarPose> = raw.poses[..=cut].to_vec();
        let actions = raw.actions[..cut].to_vec();
        let collided = raw.collided[..cut].to_vec();
        let commands: Vec<ReplayCommand> = raw
            .commands
            .iter()
            .filter(|c| c.step_start < cut)
            .map(|c| ReplayCommand {
                step_end: c.step_end.min(cut),
                ..*c
            })
            .collect();
        let completed = raw.completed || within.is_some();
        let last = poses.len() - 1;
        let waypoint_steps = closest_approaches(&poses, &route_xy);
        let selector = AnchorSelector::from_config(cfg);
        let (cands, mut dropped) = selector.select(&poses, &actions, &waypoint_steps);
        if !completed {
            dropped.push((usize::MAX, DropReason::ReplayIncomplete));
        }
        let turns = AnchorSelector::turn_runs(&poses, &actions);
        let labels = LabelAssembler::new(
            cfg,
            episode,
            &house.scene,
            &house.grid,
            &rig,
            &poses,
            &turns,
            terminal_tolerance_m,
        );
        let mut frames = FrameCache::new(renderer, &rig, &poses, &self.pool);
        // Backward pass (each MOVE window ends at the next RETAINED anchor), gap filling of the retained
        // gaps, and a second pass over the union.
        let first = label_pass(&cands, &labels, &mut frames, &mut dropped)?;
        let steps: Vec<usize> = first.iter().map(|(c, _)| c.step).collect();
        let fill = selector.gap_fill(&poses, &steps);
        let labelled = if fill.is_empty() {
            first
        } else {
            let mut union: Vec<AnchorCandidate> = first.iter().map(|(c, _)| *c).collect();
            union.extend(fill);
            union.sort_by_key(|c| c.step);
            label_pass(&union, &labels, &mut frames, &mut dropped)?
        };
        // Entities, forward in time over the retained anchors.
        let instruction_nu = nu(&episode.instruction.text);
        let mut tracker = EntityTracker::new(TrackerParams::from_config(cfg));
        let mut tracked = Vec::with_capacity(labelled.len());
        for (c, _) in &labelled {
            let pose = poses[c.step];
            let ahead: Vec<[f32; 2]> = poses[c.step..].iter().step_by(4).map(|p| [p.x_m, p.y_m]).collect();
            let relevant = |o: &gvln_scenes::Object| {
                mentions(&instruction_nu, &o.category)
                    || ahead
                        .iter()
                        .any(|p| (p[0] - o.position_m[0]).hypot(p[1] - o.position_m[1]) <= cfg.landmark_range_m)
            };
            let obs = frames.get(c.step)?;
            let seen = segment_entities(
                obs,
                &rig,
                &pose,
                &house.scene,
                &relevant,
                cfg.min_mask_px,
                cfg.max_entities,
            )?;
            tracked.push(tracker.observe([pose.x_m, pose.y_m, 0.0], &seen));
        }
        // Actions (TURN targets need the anchor's entities: the visible cue).
        let mut anchor_actions: Vec<Action> = Vec::with_capacity(labelled.len());
        for (i, ((c, prov), tr)) in labelled.iter().zip(&tracked).enumerate() {
            anchor_actions.push(match prov {
                Provisional::Stop => Action::Stop,
                Provisional::Move(t) => Action::Move {
                    target: Target {
                        label: t.label.clone(),
                        point: [t.point.x(), t.point.y()],
                    },
                },
                Provisional::Turn { rotation_rad, post_end } => {
                    let post_to = labelled.get(i + 1).map(|n| n.0.step).unwrap_or(last).max(*post_end);
                    let obs = frames.get(c.step)?;
                    let (a, kept) = labels.turn_label(c.step, *rotation_rad, *post_end, post_to, obs, &tr.visible)?;
                    if !kept {
                        dropped.push((c.step, DropReason::NoTurnCue));
                    }
                    a
                }
            });
        }
        // Frames kept: every retained anchor's, and up to `context_frames` between consecutive ones.
        let anchor_steps: Vec<usize> = labelled.iter().map(|(c, _)| c.step).collect();
        let mut contexts: Vec<Vec<usize>> = Vec::with_capacity(anchor_steps.len());
        for (i, &s) in anchor_steps.iter().enumerate() {
            let prev = if i == 0 { 0 } else { anchor_steps[i - 1] };
            let mut ctx: Vec<usize> = (1..=cfg.context_frames)
                .map(|j| prev + (s - prev) * j / (cfg.context_frames + 1))
                .filter(|&t| t > prev && t < s)
                .collect();
            ctx.dedup();
            contexts.push(ctx);
        }
        let mut keep: Vec<usize> = anchor_steps.clone();
        keep.extend(contexts.iter().flatten().copied());
        keep.sort_unstable();
        keep.dedup();
        let mut kept_frames = Vec::with_capacity(keep.len());
        for &s in &keep {
            let mut o = frames.take(s)?;
            if anchor_steps.binary_search(&s).is_err() {
                // Context frames are images only: their depth and instance ids (about 1.5 MB) go
                // back to the pool for the next render.
                self.pool.give([Observation {
                    rgb: Vec::new(),
                    depth_m: std::mem::take(&mut o.depth_m),
                    instance: std::mem::take(&mut o.instance),
                    ..o
                }]);
            }
            kept_frames.push(o);
        }
        let frame_of = |s: usize| keep.binary_search(&s).expect("every kept step has a frame");
        // Records.
        let subtasks = &episode.instruction.subtasks;
        let subtask_text = |k: usize| match subtasks.get(k) {
            Some(s) => s.text.clone(),
            None if episode.instruction.text.trim().is_empty() => "reach the goal".to_string(),
            None => episode.instruction.text.clone(),
        };
        let room = |s: usize| {
            house
                .scene
                .room_at([poses[s].x_m, poses[s].y_m])
                .map(|r| r.kind.noun().to_string())
        };
        let mut anchors = Vec::with_capacity(labelled.len());
        for (i, ((c, prov), tr)) in labelled.iter().zip(&tracked).enumerate() {
            let k = labels.subtask_at(c.step);
            let prev = (i > 0).then(|| labelled[i - 1].0.step);
            let action = anchor_actions[i].clone();
            let seg_start = if k == 0 { 0 } else { labels.boundaries()[k - 1] };
            let seg_end = labels.segment_end(c.step);
            let motion = prev.map(|p| MotionSummary {
                distance_m: f64::from(path_between(&poses, p, c.step)),
                heading_change_rad: f64::from(rotation_between(&poses, p, c.step)),
                collisions: collided[p..c.step].iter().filter(|&&x| x).count() as u32,
            });
            let checklist = subtasks.get(k).map(|s| s.checklist.clone()).unwrap_or_default();
            let progress = if seg_end > seg_start {
                ((c.step.saturating_sub(seg_start)) as f32 / (seg_end - seg_start) as f32).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let checklist_done = if progress < 1.0 {
                executed_checklist_items(&checklist, &turns, (seg_start, seg_end), c.step)
            } else {
                checklist.len()
            };
            let landmark = |items: &[String]| items.iter().find(|t| !names_turn_word(t)).cloned();
            let next_landmark = landmark(&checklist[checklist_done..])
                .or_else(|| subtasks.get(k + 1).and_then(|s| landmark(&s.checklist)));
            let (target_distance_m, target_world_m) = match prov {
                Provisional::Move(t) => (Some(t.distance_m), Some(t.world_m)),
                _ => (None, None),
            };
            let facts = AnchorFacts {
                room_before: prev.and_then(room),
                room_now: room(c.step),
                distance_travelled_m: path_between(&poses, 0, c.step),
                distance_since_previous_m: prev.map(|p| path_between(&poses, p, c.step)).unwrap_or(0.0),
                heading_change_since_previous_rad: prev.map(|p| rotation_between(&poses, p, c.step)).unwrap_or(0.0),
                collisions_since_previous: motion.map(|m| m.collisions).unwrap_or(0),
                distance_to_goal_m: labels.goal_distance_m(c.step),
                remaining_path_m: path_between(&poses, c.step, last),
                subtask_count: labels.subtask_count(),
                completed_subtasks: (0..k).map(subtask_text).collect(),
                remaining_subtasks: (k + 1..labels.subtask_count()).map(subtask_text).collect(),
                checklist,
                checklist_done,
                next_landmark,
                subtask_progress: progress,
                turn_executed_rad: (c.kind == AnchorKind::PostTurn).then_some(c.turn_rad).flatten(),
                upcoming_turn_rad: (c.kind == AnchorKind::PreTurn).then_some(c.turn_rad).flatten(),
                arrived_waypoint: c.waypoint,
                is_final_subtask: k + 1 == labels.subtask_count(),
                at_goal: labels.goal_distance_m(c.step) <= terminal_tolerance_m,
                target_distance_m,
                target_world_m,
            };
            anchors.push(AnchorRecord {
                episode_id: episode.episode_id.clone(),
                index: i,
                kind: c.kind,
                step: c.step,
                pose: poses[c.step],
                frame: frame_of(c.step),
                context_frames: contexts[i].iter().map(|&s| frame_of(s)).collect(),
                subtask_index: k,
                subtask: subtask_text(k),
                action,
                motion_since_previous: motion,
                entities: tr.visible.clone(),
                historical_entities: tr.historical.clone(),
                facts,
            });
        }
        let stop_survived = anchors
            .last()
            .is_some_and(|a| a.kind == AnchorKind::Final && a.action == Action::Stop);
        // A candidate dropped in both labelling passes counts once.
        dropped.sort_by_key(|d| (d.0, d.1.as_str()));
        dropped.dedup();
        let frames_rendered = frames.rendered;
        // frames rendered for labelling only
        self.pool.give(std::mem::take(&mut frames.frames).into_values());
        Ok(ReplayedEpisode {
            episode: episode.clone(),
            route_m: route.points.clone(),
            waypoint_steps,
            rig,
            final_distance_m: goal_d(&poses[last]),
            poses,
            actions,
            collided,
            commands,
            frames: kept_frames,
            frame_steps: keep,
            frames_rendered,
            anchors,
            dropped,
            stop_survived,
            completed,
            stopping_radius_m,
            terminal_tolerance_m,
        })
    }

    /// Hands an exported episode's frames back (`ReplayedEpisode::frames`): later replays render into
    /// them instead of allocating zeroed frames (the same bits; [`ObservationPool`]). Optional; a
    /// caller that keeps its frames simply does not call this.
    pub fn recycle_frames(&self, frames: Vec<Observation>) {
        self.pool.give(frames);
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
    /// `Err`, as does any replay error. Houses are rebuilt from `cfg.episodes.house` and `cfg.agent`,
    /// so the set must have been generated with the same house spec and agent.
    pub fn map_episodes<R, F>(&self, set: &EpisodeSet, seed: u64, f: F) -> Result<Vec<R>>
    where
        R: Send,
        F: Fn(Result<ReplayedEpisode>) -> R + Sync,
    {
        let mut out = Vec::with_capacity(set.episodes.len());
        self.stream_episodes(set, seed, set.episodes.len().max(1), f, |_, r| {
            out.push(r);
            Ok(())
        })?;
        Ok(out)
    }

    /// [`DataEngine::map_episodes`] without collecting: `sink` receives `(index in the set, f(replay))`
    /// in the set's order on a thread of its own, while the pool's workers go on replaying, so
    /// serial work on the results (writing files) overlaps the replays instead of leaving workers
    /// idle. Episodes are scheduled in windows of `window` episodes (> 0): the houses of a window
    /// longest first, all of a window's houses before the next window's, so at most about two
    /// windows' results wait for an earlier one. The first error `sink` returns stops the workers
    /// (episodes already started finish) and is returned; `sink` is not called again after it. A
    /// panic in `sink` stops the workers the same way and is resumed on the caller. What `sink` sees
    /// does not depend on the thread count.
    pub fn stream_episodes<R, F, S>(&self, set: &EpisodeSet, seed: u64, window: usize, f: F, mut sink: S) -> Result<()>
    where
        R: Send,
        F: Fn(Result<ReplayedEpisode>) -> R + Sync,
        S: FnMut(usize, R) -> Result<()> + Send,
    {
        if window == 0 {
            return Err(EnvError::Config {
                field: "window".into(),
                reason: "must be > 0".into(),
            });
        }
        let groups = self.schedule(set, window);
        let next = AtomicUsize::new(0);
        let abort = AtomicBool::new(false);
        let run_group = |(house_seed, idx): &(Option<u64>, Vec<usize>), tx: &mpsc::Sender<(usize, R)>| {
            let house = house_seed
                .ok_or_else(|| EnvError::Invalid("episode without a house_seed".into()))
                .and_then(|s| HouseContext::build(&self.cfg.episodes.house, &self.cfg.agent, s));
            match house {
                Err(e) => {
                    let msg = e.to_string();
                    for &i in idx {
                        // a closed channel means the sink failed: nothing more is wanted
                        let _ = tx.send((i, f(Err(EnvError::Invalid(msg.clone())))));
                    }
                }
                Ok(mut house) => {
                    let renderer = Renderer::new(&house.scene);
                    for &i in idx {
                        if abort.load(Ordering::Relaxed) {
                            return;
                        }
                        let ep = &set.episodes[i];
                        let r = match set.ground_truth.get(&ep.episode_id) {
                            Some(gt) => self.replay(&mut house, &renderer, ep, gt, seed),
                            None => Err(EnvError::Invalid(format!(
                                "episode {}: no ground truth in the set",
                                ep.episode_id
                            ))),
                        };
                        let _ = tx.send((i, f(r)));
                    }
                }
            }
        };
        let workers = rayon::current_num_threads().min(groups.len()).max(1);
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel::<(usize, R)>();
            let abort = &abort;
            let writer = scope.spawn(move || -> Result<()> {
                // stops the workers however the writer ends early: an error or a panic in `sink`
                struct StopWorkers<'a>(&'a AtomicBool, bool);
                impl Drop for StopWorkers<'_> {
                    fn drop(&mut self) {
                        if !self.1 {
                            self.0.store(true, Ordering::Relaxed);
                        }
                    }
                }
                let mut guard = StopWorkers(abort, false);
                // results that arrived before an earlier episode's
                let mut pending: BTreeMap<usize, R> = BTreeMap::new();
                let mut want = 0usize;
                for (i, r) in rx {
                    pending.insert(i, r);
                    while let Some(r) = pending.remove(&want) {
                        sink(want, r)?;
                        want += 1;
                    }
                }
                guard.1 = true;
                Ok(())
            });
            (0..workers)
                .into_par_iter()
                .with_max_len(1)
                .for_each_with(tx, |tx, _| loop {
                    if abort.load(Ordering::Relaxed) {
                        break;
                    }
                    let g = next.fetch_add(1, Ordering::Relaxed);
                    let Some(group) = groups.get(g) else { break };
                    run_group(group, tx);
                });
            writer.join().unwrap_or_else(|p| std::panic::resume_unwind(p))
        })
    }

    /// The order houses are replayed in: window after window of `window` episodes; in a window each
    /// house's episodes (in set order) form one group, the groups longest first, pulled one at a
    /// time by every worker (LPT scheduling), so a window ends with the cheapest houses. Cost
    /// estimate: the episodes' oracle actions (one low-level step each); stable, so ties keep house
    /// order. Each house's output is the same whoever runs it.
    fn schedule(&self, set: &EpisodeSet, window: usize) -> Vec<(Option<u64>, Vec<usize>)> {
        let cost = |idx: &[usize]| -> usize {
            idx.iter()
                .map(|&i| {
                    set.ground_truth
                        .get(&set.episodes[i].episode_id)
                        .map_or(1, |g| g.actions.len().max(1))
                })
                .sum()
        };
        let mut all = Vec::new();
        for start in (0..set.episodes.len()).step_by(window) {
            let mut by_house: BTreeMap<Option<u64>, Vec<usize>> = BTreeMap::new();
            for i in start..(start + window).min(set.episodes.len()) {
                by_house.entry(set.episodes[i].house_seed).or_default().push(i);
            }
            let mut groups: Vec<(Option<u64>, Vec<usize>)> = by_house.into_iter().collect();
            groups.sort_by_cached_key(|(_, idx)| std::cmp::Reverse(cost(idx)));
            all.extend(groups);
        }
        all
    }
}

/// How many leading items of a subtask's `checklist` are done at `step`, from the executed turns:
/// the turn items, in order, are matched to the executed turn runs overlapping the subtask's
/// `segment` (steps) whose sense they name (left, right, around; a bare "turn" takes any), and
/// every item up to the last turn item whose run has ended by `step` is done (the checklist is in
/// route order, so the landmarks before an executed turn were passed). With no executed turn item
/// nothing is counted done: a pre-turn anchor does not report the turn it is about to make, and a
/// post-turn anchor reports the one it made (paper: turn boundaries from the measured rotations).
fn executed_checklist_items(checklist: &[String], turns: &[TurnRun], segment: (usize, usize), step: usize) -> usize {
    let runs: Vec<&TurnRun> = turns
        .iter()
        .filter(|r| r.end_step > segment.0 && r.start_step < segment.1)
        .filter(|r| Turn::from_heading_change(r.rotation_rad) != Turn::Straight)
        .collect();
    let (mut next, mut done) = (0, 0);
    for (j, item) in checklist.iter().enumerate() {
        if !names_turn_word(item) {
            continue;
        }
        let words: Vec<String> = nu(item)
            .split(|c: char| !c.is_alphanumeric())
            .map(str::to_owned)
            .collect();
        let has = |w: &str| words.iter().any(|x| x == w);
        let fits = |r: &TurnRun| {
            if has("around") {
                Turn::from_heading_change(r.rotation_rad) == Turn::Around
            } else if has("left") {
                r.rotation_rad > 0.0
            } else if has("right") {
                r.rotation_rad < 0.0
            } else {
                true
            }
        };
        while next < runs.len() && !fits(runs[next]) {
            next += 1;
        }
        let Some(run) = runs.get(next) else { break };
        if run.end_step <= step {
            done = j + 1;
        }
        next += 1;
    }
    done
}

/// Whether a checklist item names a turn rather than a landmark.
fn names_turn_word(t: &str) -> bool {
    nu(t)
        .split(|c: char| !c.is_alphanumeric())
        .any(|w| matches!(w, "left" | "right" | "turn" | "around"))
}

/// A candidate's provisional label from the backward pass.
enum Provisional {
    Move(PixelTarget),
    Turn { rotation_rad: f32, post_end: usize },
    Stop,
}

/// Label `cands` (step order) backwards, so each MOVE window ends at the next retained anchor; the
/// failures go to `dropped`.
fn label_pass(
    cands: &[AnchorCandidate],
    labels: &LabelAssembler,
    frames: &mut FrameCache,
    dropped: &mut Vec<(usize, DropReason)>,
) -> Result<Vec<(AnchorCandidate, Provisional)>> {
    let last = labels.last_step();
    let mut out = Vec::with_capacity(cands.len());
    let mut next: Option<usize> = None;
    for c in cands.iter().rev() {
        let prov = match c.kind {
            AnchorKind::Final => {
                if labels.stop_allowed(c.step) {
                    Some(Provisional::Stop)
                } else {
                    dropped.push((c.step, DropReason::StopOutsideTolerance));
                    None
                }
            }
            AnchorKind::PreTurn => Some(Provisional::Turn {
                rotation_rad: c.turn_rad.unwrap_or(0.0),
                post_end: c.turn_end_step.unwrap_or(c.step),
            }),
            _ => {
                let next_step = next.unwrap_or(last);
                // Most windows (short ones in the cameras' blind zone, or curving out of the front
                // panel) are ruled out by geometry alone: no frame rendered for them.
                let target = if labels.move_target_possible(c.step, next_step)? {
                    labels.move_target(c.step, next_step, frames.get(c.step)?)?
                } else {
                    None
                };
                match target {
                    Some(t) => Some(Provisional::Move(t)),
                    None => {
                        dropped.push((c.step, DropReason::NoVisibleMoveTarget));
                        None
                    }
                }
            }
        };
        if let Some(p) = prov {
            next = Some(c.step);
            out.push((*c, p));
        }
    }
    out.reverse();
    Ok(out)
}

/// Frames rendered at replay steps on demand (no depth noise), each once.
struct FrameCache<'r> {
    pool: &'r ObservationPool,
    renderer: &'r Renderer,
    rig: &'r CameraRig,
    poses: &'r [PlanarPose],
    frames: BTreeMap<usize, Observation>,
    scratch: RenderScratch,
    /// Frames rendered so far (each step at most once).
    rendered: usize,
}

impl<'r> FrameCache<'r> {
    fn new(renderer: &'r Renderer, rig: &'r CameraRig, poses: &'r [PlanarPose], pool: &'r ObservationPool) -> Self {
        FrameCache {
            pool,
            renderer,
            rig,
            poses,
            frames: BTreeMap::new(),
            scratch: RenderScratch::default(),
            rendered: 0,
        }
    }

    fn get(&mut self, step: usize) -> Result<&Observation> {
        if !self.frames.contains_key(&step) {
            let mut obs = self.pool.take(self.rig);
            self.rig.render(
                self.renderer,
                &self.poses[step].world_from_base(),
                &mut obs,
                &mut self.scratch,
            )?;
            self.frames.insert(step, obs);
            self.rendered += 1;
        }
        Ok(&self.frames[&step])
    }

    fn take(&mut self, step: usize) -> Result<Observation> {
        self.get(step)?;
        Ok(self.frames.remove(&step).expect("just rendered"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(start_step: usize, end_step: usize, deg: f32) -> TurnRun {
        TurnRun {
            start_step,
            end_step,
            rotation_rad: deg.to_radians(),
        }
    }

    fn items(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn checklist_items_are_done_once_their_turn_has_been_executed() {
        // "exit the bedroom, turn around, enter the kitchen": the about-turn runs over steps 10-22
        let c = items(&["exit the bedroom", "turn around", "enter the kitchen"]);
        let turns = [run(10, 22, 178.0)];
        let done = |step| executed_checklist_items(&c, &turns, (0, 50), step);
        assert_eq!((done(5), done(10), done(21)), (0, 0, 0), "not yet turned");
        assert_eq!((done(22), done(40)), (2, 2), "turned: the exit before it is passed too");
        // a 40° right swing matches "bear right", the 95° one "turn right"
        let c = items(&["bear right", "turn right", "enter the bathroom"]);
        let turns = [run(5, 7, -40.0), run(20, 26, -95.0)];
        let done = |step| executed_checklist_items(&c, &turns, (0, 50), step);
        assert_eq!((done(4), done(7), done(20), done(26)), (0, 1, 1, 2));
        // without the swing, "bear right" takes the big turn and "turn right" has none left
        let done = |step| executed_checklist_items(&c, &turns[1..], (0, 50), step);
        assert_eq!((done(20), done(26)), (0, 1));
        // a turn of the other sense, a turn outside the subtask, a 10° wobble: nothing done
        let c = items(&["turn left", "sofa"]);
        for (turns, seg) in [
            ([run(3, 6, -90.0)], (0, 50)),
            ([run(3, 6, 90.0)], (10, 50)),
            ([run(13, 14, 10.0)], (10, 50)),
        ] {
            assert_eq!(executed_checklist_items(&c, &turns, seg, 40), 0, "{turns:?} {seg:?}");
        }
        // an about-turn item wants at least 150°; a bare "turn" takes any sense
        let turns = [run(3, 6, 90.0)];
        assert_eq!(
            executed_checklist_items(&items(&["turn around"]), &turns, (0, 50), 40),
            0
        );
        assert_eq!(
            executed_checklist_items(&items(&["turn", "door"]), &turns, (0, 50), 40),
            1
        );
    }
}
