//! [`EntityTracker`]: temporal identity of grounded entities in world space (paper appendix
//! "Cross-time grounding alignment"), with the renderer's instance buffer standing in for SAM 3
//! ([`segment_entities`]).
//!
//! Per anchor, each observation (a mask of an instruction-relevant object, its representative pixel
//! near the mask centroid with valid depth, back-projected to the world) is:
//! * discarded when its world point is farther than `range_m` from the agent;
//! * passed through untracked when its label is a broad region (`floor`, `room`, `hallway`, ...);
//! * otherwise associated: every live track takes the nearest observation of the same label (ν) whose
//!   point lies within `identity_m` of the track's last valid position (identity accepted); two tracks
//!   of the same label whose masks this anchor have IoU above `merge_iou` are merged into the older
//!   one (two tracks on one mask: IoU 1); an observation no track took starts a new track.
//! * A matched track refreshes its world position and is reported with `reappeared = true` (it was
//!   grounded at an earlier anchor: `<prev_obj>`); a new track with `false` (`<obj>`).
//! * A track that is not matched keeps its last position (a miss never overwrites it) for up to
//!   `retention` anchors, reported among the historical entities; one more miss removes it.

use gvln_scenes::{category, Scene};
use gvln_sim::robot::PlanarPose;
use gvln_sim::sensor::{CameraRig, Observation};

use super::{DataEngineConfig, GroundedEntity};
use crate::error::Result;
use crate::protocol::nu;

/// `track_id` of an entity passed through without tracking (a broad region).
pub const UNTRACKED: u32 = u32::MAX;

/// One segmented entity at one anchor (the segmenter's output, the tracker's input).
#[derive(Clone, Debug, PartialEq)]
pub struct EntityObservation {
    /// Label (the object's category).
    pub label: String,
    /// Instance id of the mask.
    pub instance_id: u16,
    /// Representative point, normalized `[0, 1000]²`.
    pub point: [u16; 2],
    /// Its back-projected world point, metres.
    pub world_m: [f32; 3],
    /// The mask: stitched pixel indices (`row * width + col`), ascending.
    pub mask: Vec<u32>,
}

/// Tracker thresholds (paper values by default).
#[derive(Clone, Debug, PartialEq)]
pub struct TrackerParams {
    /// World-point range, metres (5).
    pub range_m: f32,
    /// Identity distance, metres (2).
    pub identity_m: f32,
    /// Duplicate-mask IoU (0.5).
    pub merge_iou: f32,
    /// State retention, anchors (5).
    pub retention: usize,
    /// Broad-region labels, never tracked (compared after ν).
    pub broad_labels: Vec<String>,
}

impl TrackerParams {
    /// The thresholds of `cfg`.
    pub fn from_config(cfg: &DataEngineConfig) -> Self {
        TrackerParams {
            range_m: cfg.world_point_range_m,
            identity_m: cfg.identity_distance_m,
            merge_iou: cfg.duplicate_mask_iou,
            retention: cfg.state_retention_anchors,
            broad_labels: cfg.broad_labels.iter().map(|l| nu(l)).collect(),
        }
    }
}

#[derive(Clone, Debug)]
struct Track {
    id: u32,
    label: String,
    key: String,
    world_m: [f32; 3],
    point: [u16; 2],
    instance_id: u16,
    missed: usize,
}

/// What the tracker reports at one anchor.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackerOutput {
    /// Entities visible now, in stitched-x order.
    pub visible: Vec<GroundedEntity>,
    /// Live tracks not visible now (missed at most `retention` anchors), by track id.
    pub historical: Vec<GroundedEntity>,
    /// Observations discarded for being out of range.
    pub out_of_range: usize,
    /// Track merges performed.
    pub merged: usize,
}

/// Intersection over union of two ascending pixel-index lists.
pub fn mask_iou(a: &[u32], b: &[u32]) -> f32 {
    if a.is_empty() && b.is_empty() {
        return 0.0;
    }
    let (mut i, mut j, mut inter) = (0, 0, 0usize);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                inter += 1;
                i += 1;
                j += 1;
            }
        }
    }
    inter as f32 / (a.len() + b.len() - inter) as f32
}

fn dist3(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The temporal entity tracker of one episode.
#[derive(Clone, Debug)]
pub struct EntityTracker {
    params: TrackerParams,
    tracks: Vec<Track>,
    next_id: u32,
}

impl EntityTracker {
    /// An empty tracker.
    pub fn new(params: TrackerParams) -> Self {
        EntityTracker {
            params,
            tracks: Vec::new(),
            next_id: 0,
        }
    }

    /// Number of live tracks.
    pub fn live_tracks(&self) -> usize {
        self.tracks.len()
    }

    /// Process one anchor's observations, seen from an agent at `agent_m` (world, metres).
    pub fn observe(&mut self, agent_m: [f32; 3], observations: &[EntityObservation]) -> TrackerOutput {
        let mut out = TrackerOutput::default();
        let mut obs: Vec<(&EntityObservation, String)> = Vec::new();
        for o in observations {
            let planar = (o.world_m[0] - agent_m[0]).hypot(o.world_m[1] - agent_m[1]);
            if planar > self.params.range_m {
                out.out_of_range += 1;
                continue;
            }
            let key = nu(&o.label);
            if self.params.broad_labels.contains(&key) {
                out.visible.push(GroundedEntity {
                    label: o.label.clone(),
                    point: o.point,
                    track_id: UNTRACKED,
                    world_m: o.world_m,
                    reappeared: false,
                    instance_id: o.instance_id,
                });
                continue;
            }
            obs.push((o, key));
        }
        // Every track takes its nearest same-label observation within the identity distance.
        let mut taken: Vec<Option<usize>> = self
            .tracks
            .iter()
            .map(|t| {
                obs.iter()
                    .enumerate()
                    .filter(|(_, (o, k))| *k == t.key && dist3(o.world_m, t.world_m) <= self.params.identity_m)
                    .min_by(|a, b| {
                        dist3(a.1 .0.world_m, t.world_m)
                            .total_cmp(&dist3(b.1 .0.world_m, t.world_m))
                            .then(a.0.cmp(&b.0))
                    })
                    .map(|(i, _)| i)
            })
            .collect();
        // Same-label tracks whose masks overlap (IoU > threshold) merge into the older (lower id).
        let mut alive = vec![true; self.tracks.len()];
        // An observation whose track merged into another is a duplicate mask of that entity.
        let mut absorbed = vec![false; obs.len()];
        for a in 0..self.tracks.len() {
            for b in a + 1..self.tracks.len() {
                if !(alive[a] && alive[b]) || self.tracks[a].key != self.tracks[b].key {
                    continue;
                }
                let (Some(oa), Some(ob)) = (taken[a], taken[b]) else {
                    continue;
                };
                if oa == ob || mask_iou(&obs[oa].0.mask, &obs[ob].0.mask) > self.params.merge_iou {
                    absorbed[ob] = oa != ob;
                    alive[b] = false;
                    taken[b] = None;
                    out.merged += 1;
                }
            }
        }
        let mut owner: Vec<Option<usize>> = vec![None; obs.len()];
        for (t, o) in taken.iter().enumerate() {
            if let (true, Some(o)) = (alive[t], *o) {
                // Several tracks on distinct masks of one observation cannot happen (one track per
                // observation after merging); keep the oldest if it ever does.
                if owner[o].is_none() {
                    owner[o] = Some(t);
                }
            }
        }
        let mut visible_ids = Vec::new();
        for (i, (o, key)) in obs.iter().enumerate() {
            if absorbed[i] {
                continue;
            }
            let (id, reappeared) = match owner[i] {
                Some(t) => {
                    let tr = &mut self.tracks[t];
                    tr.world_m = o.world_m;
                    tr.point = o.point;
                    tr.instance_id = o.instance_id;
                    tr.missed = 0;
                    (tr.id, true)
                }
                None => {
                    let id = self.next_id;
                    self.next_id += 1;
                    self.tracks.push(Track {
                        id,
                        label: o.label.clone(),
                        key: key.clone(),
                        world_m: o.world_m,
                        point: o.point,
                        instance_id: o.instance_id,
                        missed: 0,
                    });
                    alive.push(true);
                    taken.push(Some(i));
                    (id, false)
                }
            };
            visible_ids.push(id);
            out.visible.push(GroundedEntity {
                label: o.label.clone(),
                point: o.point,
                track_id: id,
                world_m: o.world_m,
                reappeared,
                instance_id: o.instance_id,
            });
        }
        // Misses: keep the last position up to `retention` anchors.
        let mut kept = Vec::with_capacity(self.tracks.len());
        for (t, mut tr) in std::mem::take(&mut self.tracks).into_iter().enumerate() {
            if !alive[t] {
                continue;
            }
            if !visible_ids.contains(&tr.id) {
                tr.missed += 1;
                if tr.missed > self.params.retention {
                    continue;
                }
                out.historical.push(GroundedEntity {
                    label: tr.label.clone(),
                    point: tr.point,
                    track_id: tr.id,
                    world_m: tr.world_m,
                    reappeared: false,
                    instance_id: tr.instance_id,
                });
            }
            kept.push(tr);
        }
        self.tracks = kept;
        out.visible.sort_by_key(|e| (e.point[0], e.point[1], e.track_id));
        out.historical.sort_by_key(|e| e.track_id);
        out
    }
}

/// Whether `label` is mentioned in `text_nu` (already ν-normalized) as whole words.
pub(crate) fn mentions(text_nu: &str, label: &str) -> bool {
    let l = nu(&label.replace('_', " "));
    if l.is_empty() {
        return false;
    }
    text_nu.match_indices(&l).any(|(i, _)| {
        let before = text_nu[..i].chars().next_back();
        let after = text_nu[i + l.len()..].chars().next();
        before.is_none_or(|c| !c.is_alphanumeric()) && after.is_none_or(|c| !c.is_alphanumeric() || c == 's')
    })
}

/// The segmenter: instruction-relevant object masks of `obs` (the renderer's instance buffer), each
/// with its representative pixel (the mask pixel nearest the mask centroid with valid depth) and that
/// pixel back-projected through the true `pose`. Objects are relevant when `relevant(object)` says so;
/// structure (floor, ceiling, wall), unlabelled objects, masks under `min_mask_px` pixels and masks
/// without any valid depth are skipped. At most `max_entities`, largest masks first.
pub fn segment_entities(
    obs: &Observation,
    rig: &CameraRig,
    pose: &PlanarPose,
    scene: &Scene,
    relevant: &dyn Fn(&gvln_scenes::Object) -> bool,
    min_mask_px: u32,
    max_entities: usize,
) -> Result<Vec<EntityObservation>> {
    let lut = scene.instance_lookup();
    let w = obs.width_px as usize;
    // Structure covers most of a frame: decide per id first and collect only the pixels of the others.
    let object = |id: usize| &scene.objects[lut[id] as usize - 1];
    let wanted: Vec<bool> = (0..lut.len())
        .map(|id| {
            id != 0 && lut[id] != 0 && {
                let o = object(id);
                !(category::STRUCTURE.contains(&o.category.as_str())
                    || o.category.trim().is_empty()
                    || o.category.contains('|'))
            }
        })
        .collect();
    let mut masks: Vec<Vec<u32>> = vec![Vec::new(); lut.len()];
    for (i, &id) in obs.instance.iter().enumerate() {
        let id = id as usize;
        if wanted.get(id).copied().unwrap_or(false) {
            masks[id].push(i as u32);
        }
    }
    let mut cands: Vec<(usize, u16)> = Vec::new();
    for (id, m) in masks.iter().enumerate() {
        if m.len() >= min_mask_px as usize && wanted[id] && relevant(object(id)) {
            cands.push((m.len(), id as u16));
        }
    }
    cands.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    let world_from_base = pose.world_from_base();
    let layout = rig.layout();
    let mut out = Vec::new();
    for (_, id) in cands {
        if out.len() >= max_entities {
            break;
        }
        let m = std::mem::take(&mut masks[id as usize]);
        let (sx, sy) = m.iter().fold((0f64, 0f64), |(x, y), &i| {
            (x + (i as usize % w) as f64, y + (i as usize / w) as f64)
        });
        let (cx, cy) = (sx / m.len() as f64, sy / m.len() as f64);
        let best = m.iter().filter(|&&i| obs.depth_m[i as usize] > 0.0).min_by(|&&a, &&b| {
            let da = ((a as usize % w) as f64 - cx).powi(2) + ((a as usize / w) as f64 - cy).powi(2);
            let db = ((b as usize % w) as f64 - cx).powi(2) + ((b as usize / w) as f64 - cy).powi(2);
            da.total_cmp(&db).then(a.cmp(&b))
        });
        let Some(&best) = best else { continue };
        let px = layout.panel_pixel_from_stitched((best as usize % w) as u32, (best as usize / w) as u32)?;
        let Some(p) = rig.point_from_pixel_depth(&world_from_base, obs, px)? else {
            continue;
        };
        let n = layout.normalized_from_pixel(px)?;
        let o = &scene.objects[lut[id as usize] as usize - 1];
        out.push(EntityObservation {
            label: o.category.clone(),
            instance_id: id,
            point: [n.x(), n.y()],
            world_m: [p.x, p.y, p.z],
            mask: m,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> TrackerParams {
        TrackerParams::from_config(&DataEngineConfig::default())
    }

    fn ob(label: &str, id: u16, world: [f32; 3], mask: std::ops::Range<u32>) -> EntityObservation {
        EntityObservation {
            label: label.into(),
            instance_id: id,
            point: [500, 500],
            world_m: world,
            mask: mask.collect(),
        }
    }

    const HERE: [f32; 3] = [0.0, 0.0, 0.0];

    /// A re-observation within 2 m keeps the identity and is marked prev; one 2.5 m away is a new
    /// track; a different label at the same place is a new track too.
    #[test]
    fn identity_within_two_metres() {
        let mut t = EntityTracker::new(params());
        let a = t.observe(HERE, &[ob("sofa", 3, [2.0, 0.0, 0.4], 0..100)]);
        assert_eq!(a.visible.len(), 1);
        assert!(!a.visible[0].reappeared);
        let id = a.visible[0].track_id;
        let b = t.observe(HERE, &[ob("sofa", 3, [2.0, 1.9, 0.4], 0..100)]);
        assert_eq!(b.visible[0].track_id, id);
        assert!(b.visible[0].reappeared);
        let c = t.observe(HERE, &[ob("sofa", 3, [2.0, 4.4, 0.4], 0..100)]);
        assert_ne!(c.visible[0].track_id, id, "2.5 m jump accepted");
        assert!(!c.visible[0].reappeared);
        let d = t.observe(HERE, &[ob("chair", 4, [2.0, 4.4, 0.4], 0..100)]);
        assert!(d.visible.iter().all(|e| e.label == "chair" && !e.reappeared));
    }

    /// Two same-label tracks 1.5 m apart that both claim one later observation (IoU 1) merge into the
    /// older id; two overlapping masks (IoU 0.6) of the same label merge; IoU 0.4 does not.
    #[test]
    fn same_label_tracks_merge_by_mask_iou() {
        let mut t = EntityTracker::new(params());
        t.observe(
            HERE,
            &[
                ob("chair", 1, [1.0, 0.0, 0.4], 0..100),
                ob("chair", 2, [1.0, 1.5, 0.4], 200..300),
            ],
        );
        assert_eq!(t.live_tracks(), 2);
        let o = t.observe(HERE, &[ob("chair", 1, [1.0, 0.75, 0.4], 0..100)]);
        assert_eq!(o.merged, 1);
        assert_eq!(t.live_tracks(), 1);
        assert_eq!(o.visible[0].track_id, 0);
        // IoU of 0..100 and 25..125 = 75 / 125 = 0.6 > 0.5: merge.
        let mut t = EntityTracker::new(params());
        t.observe(
            HERE,
            &[
                ob("lamp", 1, [1.0, 0.0, 1.0], 0..10),
                ob("lamp", 2, [4.0, 0.0, 1.0], 20..30),
            ],
        );
        let o = t.observe(
            HERE,
            &[
                ob("lamp", 1, [2.0, 0.0, 1.0], 0..100),
                ob("lamp", 2, [3.0, 0.0, 1.0], 25..125),
            ],
        );
        assert_eq!((o.merged, t.live_tracks()), (1, 1));
        // IoU of 0..100 and 60..160 = 40 / 160 = 0.25: no merge.
        let mut t = EntityTracker::new(params());
        t.observe(
            HERE,
            &[
                ob("lamp", 1, [1.0, 0.0, 1.0], 0..10),
                ob("lamp", 2, [4.0, 0.0, 1.0], 20..30),
            ],
        );
        let o = t.observe(
            HERE,
            &[
                ob("lamp", 1, [2.0, 0.0, 1.0], 0..100),
                ob("lamp", 2, [3.0, 0.0, 1.0], 60..160),
            ],
        );
        assert_eq!((o.merged, t.live_tracks()), (0, 2));
        assert!((mask_iou(&(0..100).collect::<Vec<_>>(), &(25..125).collect::<Vec<_>>()) - 0.6).abs() < 1e-6);
    }

    /// A missed track stays (historical, position unchanged) for 5 anchors and is seen again as prev
    /// with its identity; after 6 misses it is gone and a re-observation is a new track.
    #[test]
    fn misses_keep_the_position_for_five_anchors() {
        let mut t = EntityTracker::new(params());
        let first = t.observe(HERE, &[ob("bed", 9, [3.0, 0.0, 0.5], 0..100)]);
        let id = first.visible[0].track_id;
        for k in 1..=5 {
            let o = t.observe(HERE, &[]);
            assert_eq!(o.historical.len(), 1, "miss {k}");
            assert_eq!(o.historical[0].world_m, [3.0, 0.0, 0.5]);
        }
        let back = t.observe(HERE, &[ob("bed", 9, [3.2, 0.0, 0.5], 0..100)]);
        assert_eq!(back.visible[0].track_id, id);
        assert!(back.visible[0].reappeared);
        for _ in 0..6 {
            t.observe(HERE, &[]);
        }
        assert_eq!(t.live_tracks(), 0);
        let again = t.observe(HERE, &[ob("bed", 9, [3.2, 0.0, 0.5], 0..100)]);
        assert_ne!(again.visible[0].track_id, id);
        assert!(!again.visible[0].reappeared);
    }

    /// Broad regions are passed through untracked (never prev); points beyond 5 m are discarded.
    #[test]
    fn broad_regions_untracked_and_far_points_discarded() {
        let mut t = EntityTracker::new(params());
        for _ in 0..2 {
            let o = t.observe(
                HERE,
                &[
                    ob("Hallway", 0, [1.0, 0.0, 0.0], 0..100),
                    ob("sofa", 3, [5.5, 0.0, 0.4], 0..100),
                ],
            );
            assert_eq!(o.visible.len(), 1);
            assert_eq!(o.visible[0].track_id, UNTRACKED);
            assert!(!o.visible[0].reappeared);
            assert_eq!(o.out_of_range, 1);
        }
        assert_eq!(t.live_tracks(), 0);
    }

    #[test]
    fn mentions_whole_words() {
        let t = nu("Walk past the sofas and stop at the coffee table.");
        assert!(mentions(&t, "sofa"));
        assert!(mentions(&t, "coffee_table"));
        assert!(!mentions(&t, "table lamp"));
        assert!(!mentions(&t, "so"));
    }
}
