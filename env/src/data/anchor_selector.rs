//! [`AnchorSelector`]: where the anchors of an executed trajectory go (paper appendix "Replay and
//! anchor construction").
//!
//! * Arrival anchors at the step of closest approach to every resampled route point (the start is
//!   the arrival at point 0; the last point is the [`AnchorKind::Final`] anchor at the last step); a
//!   point never approached within `arrival_tolerance_m` gets none (`WaypointMissed`).
//! * Executed in-place rotations: every maximal run of consecutive turn actions whose measured net
//!   signed rotation is at least `turn_anchor_rad` gets a [`AnchorKind::PreTurn`] anchor at its first
//!   step and a [`AnchorKind::PostTurn`] anchor at its last.
//! * Mid-distance anchors whenever `anchor_stride_m` of executed path has accumulated since the
//!   previous anchor.
//! * Candidates on the same step merge (priority Final > PreTurn > PostTurn > Arrival > MidDistance >
//!   GapFill; the arrival's waypoint index is kept on the survivor).
//! * Near-static removal: a candidate immediately preceding an arrival, a pre-turn or the final
//!   anchor, from which the agent moved less than `near_static_m` and rotated less than
//!   `near_static_rad`, is removed (never the first anchor).
//! * Gap filling ([`AnchorSelector::gap_fill`], applied after labelling has dropped anchors): in every
//!   retained gap longer than `gap_insert_m` of executed path, a candidate each time the accumulated
//!   absolute rotation reaches `gap_fill_rotation_rad` or `gap_fill_steps` steps have passed since the
//!   previous anchor or candidate.

use gvln_sim::frames::wrap_angle;
use gvln_sim::robot::{PlanarPose, PrimitiveAction};

use super::{AnchorKind, DataEngineConfig, DropReason};

/// One anchor candidate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnchorCandidate {
    /// Low-level step (index into the replay's poses).
    pub step: usize,
    /// Why it is there.
    pub kind: AnchorKind,
    /// For an arrival (or a candidate an arrival merged into): the route point reached.
    pub waypoint: Option<usize>,
    /// For a pre-/post-turn anchor: the measured net signed rotation of its turn run, radians.
    pub turn_rad: Option<f32>,
    /// For a pre-/post-turn anchor: the step after the turn run's last action.
    pub turn_end_step: Option<usize>,
}

/// One executed in-place rotation: a maximal run of turn actions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurnRun {
    /// Step before the first turn action.
    pub start_step: usize,
    /// Step after the last turn action.
    pub end_step: usize,
    /// Measured net signed rotation (counter-clockwise positive), radians.
    pub rotation_rad: f32,
}

/// Anchor placement with the paper's thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnchorSelector {
    /// Turn runs of at least this get a pre/post pair, radians (60°).
    pub turn_anchor_rad: f32,
    /// Mid-distance stride, metres (3).
    pub anchor_stride_m: f32,
    /// Gaps longer than this are filled, metres (4).
    pub gap_insert_m: f32,
    /// Gap-fill rotation trigger, radians (45°).
    pub gap_fill_rotation_rad: f32,
    /// Gap-fill step trigger (15).
    pub gap_fill_steps: usize,
    /// Near-static distance, metres.
    pub near_static_m: f32,
    /// Near-static rotation, radians.
    pub near_static_rad: f32,
    /// Arrival tolerance, metres.
    pub arrival_tolerance_m: f32,
}

fn priority(k: AnchorKind) -> u8 {
    match k {
        AnchorKind::Final => 0,
        AnchorKind::PreTurn => 1,
        AnchorKind::PostTurn => 2,
        AnchorKind::Arrival => 3,
        AnchorKind::MidDistance => 4,
        AnchorKind::GapFill => 5,
    }
}

fn is_turn(a: PrimitiveAction) -> bool {
    matches!(a, PrimitiveAction::TurnLeft | PrimitiveAction::TurnRight)
}

/// Executed path length between steps `a <= b`, metres.
pub(crate) fn path_between(poses: &[PlanarPose], a: usize, b: usize) -> f32 {
    poses[a..=b]
        .windows(2)
        .map(|w| (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m))
        .sum()
}

/// Summed signed heading change between steps `a <= b`, radians (not wrapped).
pub(crate) fn rotation_between(poses: &[PlanarPose], a: usize, b: usize) -> f32 {
    poses[a..=b]
        .windows(2)
        .map(|w| wrap_angle(w[1].yaw_rad - w[0].yaw_rad))
        .sum()
}

impl AnchorSelector {
    /// The selector of `cfg`.
    pub fn from_config(cfg: &DataEngineConfig) -> Self {
        AnchorSelector {
            turn_anchor_rad: cfg.turn_anchor_rad,
            anchor_stride_m: cfg.anchor_stride_m,
            gap_insert_m: cfg.gap_insert_m,
            gap_fill_rotation_rad: cfg.gap_fill_rotation_rad,
            gap_fill_steps: cfg.gap_fill_steps,
            near_static_m: cfg.near_static_m,
            near_static_rad: cfg.near_static_rad,
            arrival_tolerance_m: cfg.arrival_tolerance_m,
        }
    }

    /// Every executed in-place rotation with its measured net rotation: maximal runs of consecutive
    /// turn actions, where runs of the same sense separated by a single non-turn step (the executor's
    /// follower interleaves a forward step while it swings round: still in place within 0.25 m) count
    /// as one.
    pub fn turn_runs(poses: &[PlanarPose], actions: &[PrimitiveAction]) -> Vec<TurnRun> {
        let raw = Self::strict_turn_runs(poses, actions);
        let mut out: Vec<TurnRun> = Vec::with_capacity(raw.len());
        for r in raw {
            match out.last_mut() {
                Some(p) if r.start_step <= p.end_step + 1 && (p.rotation_rad > 0.0) == (r.rotation_rad > 0.0) => {
                    p.end_step = r.end_step;
                    p.rotation_rad = rotation_between(poses, p.start_step, p.end_step);
                }
                _ => out.push(r),
            }
        }
        out
    }

    /// Maximal runs of consecutive turn actions only.
    fn strict_turn_runs(poses: &[PlanarPose], actions: &[PrimitiveAction]) -> Vec<TurnRun> {
        let mut out = Vec::new();
        let mut i = 0;
        while i < actions.len() {
            if !is_turn(actions[i]) {
                i += 1;
                continue;
            }
            let start = i;
            while i < actions.len() && is_turn(actions[i]) {
                i += 1;
            }
            out.push(TurnRun {
                start_step: start,
                end_step: i,
                rotation_rad: rotation_between(poses, start, i),
            });
        }
        out
    }

    /// The anchors of an executed trajectory (`poses` per step, `actions[i]` from `poses[i]` to
    /// `poses[i + 1]`) given each route point's closest approach `(step, distance_m)`. Returns the
    /// retained candidates in step order and the dropped ones `(step, reason)`.
    pub fn select(
        &self,
        poses: &[PlanarPose],
        actions: &[PrimitiveAction],
        approaches: &[(usize, f32)],
    ) -> (Vec<AnchorCandidate>, Vec<(usize, DropReason)>) {
        let last = poses.len() - 1;
        let mut dropped = Vec::new();
        let mut cands: Vec<AnchorCandidate> = vec![AnchorCandidate {
            step: 0,
            kind: AnchorKind::Arrival,
            waypoint: Some(0),
            turn_rad: None,
            turn_end_step: None,
        }];
        let n_wp = approaches.len();
        for (j, &(step, d)) in approaches.iter().enumerate().take(n_wp.saturating_sub(1)).skip(1) {
            if d > self.arrival_tolerance_m {
                dropped.push((step, DropReason::WaypointMissed));
                continue;
            }
            cands.push(AnchorCandidate {
                step,
                kind: AnchorKind::Arrival,
                waypoint: Some(j),
                turn_rad: None,
                turn_end_step: None,
            });
        }
        for run in Self::turn_runs(poses, actions) {
            if run.rotation_rad.abs() >= self.turn_anchor_rad {
                for (step, kind) in [
                    (run.start_step, AnchorKind::PreTurn),
                    (run.end_step, AnchorKind::PostTurn),
                ] {
                    cands.push(AnchorCandidate {
                        step,
                        kind,
                        waypoint: None,
                        turn_rad: Some(run.rotation_rad),
                        turn_end_step: Some(run.end_step),
                    });
                }
            }
        }
        if last > 0 {
            cands.push(AnchorCandidate {
                step: last,
                kind: AnchorKind::Final,
                waypoint: (n_wp > 1).then_some(n_wp - 1),
                turn_rad: None,
                turn_end_step: None,
            });
        }
        let mut cands = merge_same_step(cands, &mut dropped);
        // Mid-distance anchors between the fixed ones.
        let mut mids = Vec::new();
        for w in cands.windows(2) {
            let (a, b) = (w[0].step, w[1].step);
            let mut from = a;
            let mut acc = 0.0;
            for i in a..b {
                acc += (poses[i + 1].x_m - poses[i].x_m).hypot(poses[i + 1].y_m - poses[i].y_m);
                if acc >= self.anchor_stride_m && i + 1 < b && i + 1 > from {
                    mids.push(AnchorCandidate {
                        step: i + 1,
                        kind: AnchorKind::MidDistance,
                        waypoint: None,
                        turn_rad: None,
                        turn_end_step: None,
                    });
                    from = i + 1;
                    acc = 0.0;
                }
            }
        }
        cands.extend(mids);
        let cands = merge_same_step(cands, &mut dropped);
        let kept = self.remove_near_static(poses, cands, &mut dropped);
        dropped.sort_by_key(|d| d.0);
        (kept, dropped)
    }

    /// Remove near-static candidates immediately preceding an arrival, pre-turn or final anchor; the
    /// removed candidate's waypoint passes to its successor when that has none.
    fn remove_near_static(
        &self,
        poses: &[PlanarPose],
        cands: Vec<AnchorCandidate>,
        dropped: &mut Vec<(usize, DropReason)>,
    ) -> Vec<AnchorCandidate> {
        let mut keep = vec![true; cands.len()];
        let mut out = cands.clone();
        for i in (1..cands.len().saturating_sub(1)).rev() {
            let (a, b) = (cands[i], cands[i + 1]);
            if !matches!(b.kind, AnchorKind::Arrival | AnchorKind::PreTurn | AnchorKind::Final) {
                continue;
            }
            // A pre-turn directly followed by its own post-turn is not static: the turn is the motion.
            if a.kind == AnchorKind::PreTurn {
                continue;
            }
            let moved = path_between(poses, a.step, b.step);
            let rotated = rotation_between(poses, a.step, b.step).abs();
            if moved < self.near_static_m && rotated < self.near_static_rad {
                keep[i] = false;
                dropped.push((a.step, DropReason::NearStatic));
                if out[i + 1].waypoint.is_none() {
                    out[i + 1].waypoint = a.waypoint;
                }
            }
        }
        out.into_iter().zip(keep).filter(|(_, k)| *k).map(|(c, _)| c).collect()
    }

    /// Gap-fill candidates for the retained anchor steps `retained` (sorted): in each gap longer than
    /// `gap_insert_m` of executed path, a candidate whenever `gap_fill_rotation_rad` of absolute
    /// rotation or `gap_fill_steps` steps accumulate since the previous anchor or candidate (never on
    /// the gap's end step).
    pub fn gap_fill(&self, poses: &[PlanarPose], retained: &[usize]) -> Vec<AnchorCandidate> {
        let mut out = Vec::new();
        for w in retained.windows(2) {
            let (a, b) = (w[0], w[1]);
            if path_between(poses, a, b) <= self.gap_insert_m {
                continue;
            }
            let (mut rot, mut steps) = (0.0f32, 0usize);
            for i in a..b {
                rot += wrap_angle(poses[i + 1].yaw_rad - poses[i].yaw_rad).abs();
                steps += 1;
                if (rot >= self.gap_fill_rotation_rad - 1e-4 || steps >= self.gap_fill_steps) && i + 1 < b {
                    out.push(AnchorCandidate {
                        step: i + 1,
                        kind: AnchorKind::GapFill,
                        waypoint: None,
                        turn_rad: None,
                        turn_end_step: None,
                    });
                    rot = 0.0;
                    steps = 0;
                }
            }
        }
        out
    }
}

/// Sort by step and merge candidates on one step (highest priority survives, keeping a waypoint).
fn merge_same_step(mut cands: Vec<AnchorCandidate>, dropped: &mut Vec<(usize, DropReason)>) -> Vec<AnchorCandidate> {
    cands.sort_by_key(|c| (c.step, priority(c.kind)));
    let mut out: Vec<AnchorCandidate> = Vec::with_capacity(cands.len());
    for c in cands {
        match out.last_mut() {
            Some(p) if p.step == c.step => {
                if p.waypoint.is_none() {
                    p.waypoint = c.waypoint;
                }
                if p.turn_rad.is_none() {
                    p.turn_rad = c.turn_rad;
                    p.turn_end_step = c.turn_end_step;
                }
                dropped.push((c.step, DropReason::DuplicateStep));
            }
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sel() -> AnchorSelector {
        AnchorSelector::from_config(&DataEngineConfig::default())
    }

    /// Build poses from an action list with exact kinematics (0.25 m forward, 15° turns).
    fn drive(actions: &[PrimitiveAction]) -> Vec<PlanarPose> {
        let mut p = PlanarPose::new(0.0, 0.0, 0.0);
        let mut out = vec![p];
        for a in actions {
            match a {
                PrimitiveAction::MoveForward => {
                    p = PlanarPose::new(
                        p.x_m + 0.25 * p.yaw_rad.cos(),
                        p.y_m + 0.25 * p.yaw_rad.sin(),
                        p.yaw_rad,
                    )
                }
                PrimitiveAction::TurnLeft => {
                    p = PlanarPose::new(p.x_m, p.y_m, wrap_angle(p.yaw_rad + 15f32.to_radians()))
                }
                PrimitiveAction::TurnRight => {
                    p = PlanarPose::new(p.x_m, p.y_m, wrap_angle(p.yaw_rad - 15f32.to_radians()))
                }
                PrimitiveAction::Stop => {}
            }
            out.push(p);
        }
        out
    }

    use PrimitiveAction::{MoveForward as F, TurnLeft as L, TurnRight as R};

    /// A route with one 90° left turn after 2 m and 2 m after it: a pre-turn anchor at the turn's first
    /// step, a post-turn anchor at its last, signed +90°; no mid-distance anchor (no stretch reaches
    /// 3 m); the start and the final anchors.
    #[test]
    fn a_90_degree_turn_gets_a_pre_post_pair() {
        let mut acts = vec![F; 8];
        acts.extend([L; 6]);
        acts.extend([F; 8]);
        let poses = drive(&acts);
        let (c, _) = sel().select(&poses, &acts, &[(0, 0.0), (22, 0.0)]);
        let kinds: Vec<(usize, AnchorKind)> = c.iter().map(|c| (c.step, c.kind)).collect();
        assert_eq!(
            kinds,
            vec![
                (0, AnchorKind::Arrival),
                (8, AnchorKind::PreTurn),
                (14, AnchorKind::PostTurn),
                (22, AnchorKind::Final)
            ]
        );
        assert!((c[1].turn_rad.unwrap() - std::f32::consts::FRAC_PI_2).abs() < 1e-4);
        // A 45° turn (3 steps) is below the 60° threshold: no pair.
        let mut acts = vec![F; 8];
        acts.extend([R; 3]);
        acts.extend([F; 8]);
        let poses = drive(&acts);
        let (c, _) = sel().select(&poses, &acts, &[(0, 0.0), (19, 0.0)]);
        assert!(c
            .iter()
            .all(|c| !matches!(c.kind, AnchorKind::PreTurn | AnchorKind::PostTurn)));
    }

    /// Two 45° runs separated by one forward step are one 90° rotation (pre/post pair); separated by
    /// two steps they are two sub-threshold turns; opposite senses never merge.
    #[test]
    fn interleaved_turn_runs_merge() {
        let mut acts = vec![F; 8];
        acts.extend([L, L, L, F, L, L, L]);
        acts.extend([F; 8]);
        let poses = drive(&acts);
        let runs = AnchorSelector::turn_runs(&poses, &acts);
        assert_eq!(runs.len(), 1);
        assert_eq!((runs[0].start_step, runs[0].end_step), (8, 15));
        assert!((runs[0].rotation_rad - std::f32::consts::FRAC_PI_2).abs() < 1e-4);
        let mut acts = vec![F; 8];
        acts.extend([L, L, L, F, F, L, L, L]);
        acts.extend([F; 8]);
        assert_eq!(AnchorSelector::turn_runs(&drive(&acts), &acts).len(), 2);
        let mut acts = vec![F; 8];
        acts.extend([L, L, L, F, R, R, R]);
        assert_eq!(AnchorSelector::turn_runs(&drive(&acts), &acts).len(), 2);
    }

    /// 10 m straight: mid-distance anchors at every 3 m (steps 12, 24, 36), then the final at step 40.
    #[test]
    fn mid_distance_anchors_every_stride() {
        let acts = vec![F; 40];
        let poses = drive(&acts);
        let (c, _) = sel().select(&poses, &acts, &[(0, 0.0), (40, 0.0)]);
        let steps: Vec<usize> = c
            .iter()
            .filter(|c| c.kind == AnchorKind::MidDistance)
            .map(|c| c.step)
            .collect();
        assert_eq!(steps, vec![12, 24, 36]);
        for w in c.windows(2) {
            assert!(path_between(&poses, w[0].step, w[1].step) <= 3.0 + 1e-4);
        }
    }

    /// Why built corpora hold almost no mid-distance anchors (3 in 4,556 samples): the rule measures
    /// travel since the previous *candidate*, and resampled routes put a route point (an arrival) every
    /// `total / 9` m (≥ 1 m) or at most 3 m apart, so a 3 m stretch without a candidate needs a detour or
    /// missed route points. 10 m straight with arrivals every 1.25 m: none; the same with the middle
    /// route points missed (closest approach 1.5 m): mid-distance anchors 3 m after the last arrival.
    #[test]
    fn mid_distance_anchors_only_where_no_candidate_for_3_m() {
        let acts = vec![F; 40];
        let poses = drive(&acts);
        let dense: Vec<(usize, f32)> = (0..=8).map(|k| (5 * k, 0.0)).collect();
        let (c, _) = sel().select(&poses, &acts, &dense);
        assert!(c.iter().all(|c| c.kind != AnchorKind::MidDistance), "{c:?}");
        assert_eq!(c.iter().filter(|c| c.kind == AnchorKind::Arrival).count(), 8);
        // Route points 2-6 missed: arrivals at steps 0 and 5, the final at 40; mids 3 m (12 steps) apart from 5.
        let missed: Vec<(usize, f32)> = (0..=8)
            .map(|k| (5 * k, if (2..=6).contains(&k) { 1.5 } else { 0.0 }))
            .collect();
        let (c, _) = sel().select(&poses, &acts, &missed);
        let mids: Vec<usize> = c
            .iter()
            .filter(|c| c.kind == AnchorKind::MidDistance)
            .map(|c| c.step)
            .collect();
        assert_eq!(mids, vec![17, 29]);
    }

    /// An arrival 1 step (0.25 m) before a pre-turn is near-static and removed, handing its waypoint
    /// to the pre-turn anchor; a missed waypoint (closest approach 1.5 m) gets no arrival.
    #[test]
    fn near_static_arrival_before_a_turn_is_removed() {
        let mut acts = vec![F; 8];
        acts.extend([L; 6]);
        acts.extend([F; 8]);
        let poses = drive(&acts);
        let (c, d) = sel().select(&poses, &acts, &[(0, 0.0), (7, 0.1), (18, 1.5), (22, 0.0)]);
        assert!(c.iter().all(|c| c.step != 7), "{c:?}");
        let pre = c.iter().find(|c| c.kind == AnchorKind::PreTurn).unwrap();
        assert_eq!(pre.waypoint, Some(1));
        assert!(d.contains(&(7, DropReason::NearStatic)));
        assert!(d.contains(&(18, DropReason::WaypointMissed)));
    }

    /// A retained gap of 6 m (24 steps) containing a 60° turn: candidates at 15 steps and at each 45°
    /// of accumulated rotation; a 3 m gap gets none.
    #[test]
    fn gap_filling_by_rotation_or_steps() {
        let mut acts = vec![F; 12];
        acts.extend([L; 4]);
        acts.extend([F; 12]);
        let poses = drive(&acts);
        let s = sel();
        let c = s.gap_fill(&poses, &[0, 28]);
        let steps: Vec<usize> = c.iter().map(|c| c.step).collect();
        // 15 steps after 0 -> step 15 (3 turns = 45° reached at the same step); 15 more -> none before 28.
        assert_eq!(steps, vec![15]);
        let c = s.gap_fill(&poses, &[0, 12]);
        assert!(c.is_empty());
        // A pure rotation gap inside a long straight: 3 turns accumulate 45° before 15 steps.
        let mut acts = vec![F; 2];
        acts.extend([R; 6]);
        acts.extend([F; 20]);
        let poses = drive(&acts);
        let steps: Vec<usize> = s.gap_fill(&poses, &[0, 28]).iter().map(|c| c.step).collect();
        assert_eq!(steps, vec![5, 8, 23]);
    }
}
