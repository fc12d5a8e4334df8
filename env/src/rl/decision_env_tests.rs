//! Tests of the high-level envs against independent truths: in-place turn geometry, telescoping
//! rewards, the pixel oracle's success, the R_invalid rule, hand-worked advantages, and
//! single-env replays of batched runs.

use super::*;
use crate::executor::ExecutorCommand;
use crate::protocol::parse_decision;

fn nav_cfg(max_steps: usize) -> NavEnvConfig {
    NavEnvConfig {
        houses: Some(2),
        episodes_per_house: 2,
        vocab_houses: 2,
        max_episode_steps: max_steps,
        ..Default::default()
    }
}

fn pixel_cfg(max_steps: usize) -> PixelGoalEnvConfig {
    PixelGoalEnvConfig {
        nav: nav_cfg(max_steps),
        ..Default::default()
    }
}

fn grounded_cfg(max_steps: usize) -> GroundedEnvConfig {
    GroundedEnvConfig {
        nav: nav_cfg(max_steps),
        ..Default::default()
    }
}

struct Bufs {
    rgb: Vec<u8>,
    depth: Vec<f32>,
    tokens: Vec<i64>,
}

impl Bufs {
    fn new(spec: ObsSpec) -> Self {
        Bufs {
            rgb: vec![0; spec.rgb_len()],
            depth: vec![0.0; spec.depth_len()],
            tokens: vec![0; spec.tokens],
        }
    }
    fn slot(&mut self) -> ObsSlot<'_> {
        ObsSlot {
            rgb: &mut self.rgb,
            depth_m: &mut self.depth,
            tokens: &mut self.tokens,
            goal: &mut [],
        }
    }
}

#[test]
fn turns_rotate_in_place_and_stop_terminates() {
    let cfg = pixel_cfg(500);
    let mut env = PixelGoalEnv::new(cfg.clone(), 0).unwrap();
    let spec = env.batch_obs_spec();
    assert_eq!(spec.image_hw, [256, 960], "the stitched groundingvln view");
    let mut b = Bufs::new(spec);
    env.reset(Some(3), b.slot()).unwrap();
    let p0 = env.true_pose().unwrap();
    let d0 = env.geodesic_distance_m();
    let r = env.step(ExecutorCommand::TurnLeft, b.slot()).unwrap();
    let p1 = env.true_pose().unwrap();
    // r2r_ce turns 15° per primitive step: a 90° TURN is 6 steps, in place
    let o = *env.last_outcome().unwrap();
    assert_eq!(o.primitive_steps, 6);
    assert_eq!((p1.x_m, p1.y_m), (p0.x_m, p0.y_m));
    let dyaw = gvln_sim::frames::wrap_angle(p1.yaw_rad - p0.yaw_rad);
    assert!((dyaw - std::f32::consts::FRAC_PI_2).abs() < 1e-4, "{dyaw}");
    assert!((o.motion.unwrap().heading_change_rad - std::f32::consts::FRAC_PI_2).abs() < 1e-4);
    // no progress, six slack steps
    assert_eq!(env.geodesic_distance_m(), d0);
    assert!(
        (r.reward - 6.0 * cfg.nav.reward.slack_per_step).abs() < 1e-6,
        "{}",
        r.reward
    );
    assert!(!r.terminated && !r.truncated);
    let r = env.step(ExecutorCommand::Stop, b.slot()).unwrap();
    assert!(r.terminated && env.is_done() && env.steps() == 7);
    let m = env.metrics().unwrap();
    assert_eq!((m.steps, m.decisions), (7, 2));
    assert!(env.step(ExecutorCommand::Stop, b.slot()).is_err(), "a finished episode");
    assert!(command_from_parts(0, 0, [1001, 5])
        .unwrap_err()
        .to_string()
        .contains("1001"));
    assert!(command_from_parts(1, 2, [0, 0])
        .unwrap_err()
        .to_string()
        .contains("direction 2"));
    assert!(command_from_parts(3, 0, [0, 0])
        .unwrap_err()
        .to_string()
        .contains("kind 3"));
}

/// The grounded env fed the pixel oracle's gold text walks exactly the trajectory of the
/// evaluator's `run_decisions` with the pixel-oracle policy (an independent driver of the same
/// executor), and every reward is the GEAR total of the gold decision at its own anchor.
#[test]
fn grounded_oracle_run_equals_the_evaluator_and_rewards_are_gear_totals() {
    let cfg = grounded_cfg(500);
    let mut env = GroundedEnv::new(cfg.clone(), 0).unwrap();
    let mut b = Bufs::new(env.batch_obs_spec());
    let mut successes = 0;
    for seed in [5u64, 0] {
        env.reset(Some(seed), b.slot()).unwrap();
        let ep = env.inner().episode().unwrap().clone();
        let mut set = crate::episode::EpisodeSet {
            episodes: vec![ep.clone()],
            word_list: vec![],
            ground_truth: Default::default(),
        };
        set.ground_truth
            .insert(ep.episode_id.clone(), env.inner().ground_truth().unwrap().clone());
        let ev = crate::eval::Evaluator::new(crate::eval::EvalConfig {
            grounding_diagnostics: false,
            ..Default::default()
        })
        .unwrap();
        let rec = ev
            .run_decisions(
                &set,
                &crate::policy::PixelOracleFactory {
                    config: cfg.oracle.clone(),
                },
                None,
            )
            .unwrap()
            .records
            .remove(0);
        loop {
            let a = env.anchor_here().unwrap().clone();
            let text = a.gold.as_ref().unwrap().to_text();
            let r = env.step(&text, b.slot()).unwrap();
            let s = env.last_score().unwrap();
            // the gold decision at its own anchor: the right action and subtask
            assert!(s.invalid_reason.is_none());
            assert_eq!((s.breakdown.r_act, s.breakdown.r_task), (1.0, 1.0), "{:?}", s.breakdown);
            assert_eq!(r.reward, s.breakdown.total as f32);
            // the same output scored through the anchor set gives the same breakdown
            let one = AnchorSet::new(vec![a], cfg.gear.clone(), cfg.motion_tolerances).unwrap();
            assert_eq!(one.score(0, &text).unwrap().breakdown, s.breakdown);
            if r.terminated || r.truncated {
                break;
            }
        }
        let m = *env.inner().metrics().unwrap();
        assert_eq!(env.inner().positions_m(), rec.positions_m.as_slice(), "seed {seed}");
        assert_eq!(m, rec.metrics, "seed {seed}");
        successes += m.success as u32;
    }
    assert!(successes >= 1, "the oracle succeeds on some episode");
}

#[test]
fn malformed_text_is_r_invalid_idle_and_never_an_error() {
    let mut env = GroundedEnv::new(grounded_cfg(4), 0).unwrap();
    let mut b = Bufs::new(env.batch_obs_spec());
    env.reset(Some(2), b.slot()).unwrap();
    let p0 = env.inner().true_pose().unwrap();
    for (k, text) in [
        "MOVE to the sofa",
        "",
        "<think>x</think>",
        "<think>ok</think>\n{\"action\": \"FLY\"}",
    ]
    .iter()
    .enumerate()
    {
        let r = env.step(text, b.slot()).unwrap();
        assert_eq!(r.reward, -1.0);
        let s = env.last_score().unwrap();
        assert!(s.breakdown.invalid);
        let why = s.invalid_reason.as_ref().unwrap();
        assert_eq!(why.code, parse_decision(text).unwrap_err().code());
        assert_eq!(env.inner().true_pose().unwrap(), p0, "nothing moves");
        assert_eq!(env.inner().steps(), k + 1, "one idle step each");
        assert_eq!(r.truncated, k == 3, "the budget of 4 steps ends the episode");
    }
    assert!(env.step("x", b.slot()).is_err(), "after the end: call reset");
}

#[test]
fn pixel_goal_env_executes_what_the_grounded_env_executes_and_rewards_telescope() {
    // Drive the pixel-goal env with the oracle's decisions (the grounded env supplies them).
    let cfg = grounded_cfg(500);
    let mut g = GroundedEnv::new(cfg.clone(), 0).unwrap();
    let mut p = PixelGoalEnv::new(cfg.pixel_goal(), 0).unwrap();
    let (mut bg, mut bp) = (Bufs::new(g.batch_obs_spec()), Bufs::new(p.batch_obs_spec()));
    g.reset(Some(5), bg.slot()).unwrap();
    p.reset(Some(5), bp.slot()).unwrap();
    assert_eq!(bg.rgb, bp.rgb, "same episode, same first frame");
    let d0 = p.geodesic_distance_m();
    let mut total = 0.0f64;
    loop {
        let gold = g.anchor_here().unwrap().gold.clone().unwrap();
        let cmd = ExecutorCommand::from_action(&gold.action).unwrap();
        g.step(&gold.to_text(), bg.slot()).unwrap();
        let r = p.step(cmd, bp.slot()).unwrap();
        total += f64::from(r.reward);
        assert_eq!(
            bg.depth, bp.depth,
            "the grounded env executes exactly the pixel-goal env's motion"
        );
        if r.terminated || r.truncated {
            break;
        }
    }
    let m = *p.metrics().unwrap();
    let rw = cfg.nav.reward;
    let expect = f64::from(rw.progress_weight) * (f64::from(d0) - m.ne_m)
        + f64::from(rw.slack_per_step) * f64::from(m.steps)
        + f64::from(rw.success_bonus) * f64::from(u8::from(m.success));
    assert!((total - expect).abs() < 1e-3, "{total} vs {expect}");
}

fn cmd_for(t: usize, i: usize) -> ExecutorCommand {
    match (t * 7 + i * 3) % 5 {
        0 => ExecutorCommand::TurnLeft,
        1 => ExecutorCommand::TurnRight,
        4 if t > 3 => ExecutorCommand::Stop,
        k => ExecutorCommand::Move {
            point: gvln_sim::sensor::NormalizedPoint::new(400 + 40 * k as i64, 850).unwrap(),
        },
    }
}

#[test]
fn pixel_goal_vec_env_equals_single_envs_on_any_thread_count() {
    let (n, steps) = (3usize, 8usize);
    let cfg = pixel_cfg(60);
    let run = |threads: usize| {
        let mut v = VecEnv::pixel_goal(&cfg, n, threads, 0).unwrap();
        v.reset(None, Some(&[10, 11, 12])).unwrap();
        let mut frames = vec![(v.depth_m().to_vec(), v.rewards().to_vec(), v.terminated().to_vec())];
        for t in 0..steps {
            let acts: Vec<ExecutorCommand> = (0..n).map(|i| cmd_for(t, i)).collect();
            v.step(&acts).unwrap();
            frames.push((v.depth_m().to_vec(), v.rewards().to_vec(), v.terminated().to_vec()));
        }
        frames
    };
    let a = run(1);
    assert_eq!(a, run(2));
    let hw = 256 * 960;
    for i in 0..n {
        let mut env = PixelGoalEnv::new(cfg.clone(), i as u64).unwrap();
        let mut b = Bufs::new(env.batch_obs_spec());
        env.reset(Some(10 + i as u64), b.slot()).unwrap();
        assert_eq!(b.depth, a[0].0[i * hw..(i + 1) * hw]);
        let mut done = false;
        for t in 0..steps {
            let (rew, term) = if done {
                env.reset(None, b.slot()).unwrap();
                done = false;
                (0.0, false)
            } else {
                let r = env.step(cmd_for(t, i), b.slot()).unwrap();
                done = r.terminated || r.truncated;
                (r.reward, r.terminated)
            };
            let f = &a[t + 1];
            assert_eq!(b.depth, f.0[i * hw..(i + 1) * hw], "env {i} step {t}");
            assert_eq!((rew, term), (f.1[i], f.2[i]), "env {i} step {t}");
        }
    }
}

#[test]
fn group_advantages_match_hand_worked_values() {
    let cfg = grounded_cfg(500);
    let set = AnchorSet::from_live(&cfg, 2, 1, 5).unwrap();
    assert_eq!(set.len(), 2);
    let gold = set.anchors()[0].gold.as_ref().unwrap().to_text();
    // {gold, garbage}: mean m = (r + (−1))/2, σ = |r + 1|/2, w = 1 (a correct decision) → A = ±1.
    // {gold, gold}: σ = 0 < τ_var → w = 0 → A = 0. {garbage, garbage}: all invalid → 0.
    let groups = vec![
        vec![gold.clone(), "nonsense".to_string()],
        vec![gold.clone(), gold.clone()],
        vec!["a".to_string(), "b".to_string()],
    ];
    let s = set.score_groups(&[0, 0, 1], &groups).unwrap();
    assert_eq!(s.group_size, 2);
    let r = s.rewards[0];
    assert!(r > -1.0 + 2.0 * 0.05, "gold beats garbage by more than ε_A: {r}");
    assert_eq!(s.rewards[1], -1.0);
    assert!((s.advantages[0] - 1.0).abs() < 1e-12 && (s.advantages[1] + 1.0).abs() < 1e-12);
    assert_eq!(&s.advantages[2..], &[0.0, 0.0, 0.0, 0.0]);
    assert_eq!(s.scores[1].invalid_reason.as_ref().unwrap().code, "missing_think");
    assert!(set.score_groups(&[0], &[vec!["a".into()], vec!["b".into()]]).is_err());
    assert!(set.score_groups(&[0, 1], &[vec!["a".into()], vec![]]).is_err());
    let m = set
        .score_groups(&[0, 1], &[vec!["a".into()], vec!["b".into()]])
        .unwrap_err()
        .to_string();
    assert!(m.contains("at least 2 completions"), "{m}");
    assert!(set
        .score_groups(&[7], &[vec!["a".into(), "b".into()]])
        .unwrap_err()
        .to_string()
        .contains("7"));
}

/// Live anchors follow GEAR's retention rule (paper: a target-bearing anchor only when its gold cell
/// has V = 1 and Q ≥ 0.80), so an exact copy of a gold MOVE earns R_goal = 2Q − 1 ≥ 0.6 there.
#[test]
fn live_anchors_are_retained_ones() {
    let cfg = grounded_cfg(500);
    let set = AnchorSet::from_live(&cfg, 12, 1, 5).unwrap();
    assert_eq!(set.len(), 12);
    let mut moves = 0;
    for (i, a) in set.anchors().iter().enumerate() {
        assert!(a.retained(&cfg.gear), "{}", a.id);
        if let Some(crate::protocol::Action::Move { target }) = a.gold.as_ref().map(|g| &g.action) {
            moves += 1;
            let cell = a.map.cell_at(target.point);
            assert!(cell.valid && cell.q() >= 0.80, "{}: {cell:?}", a.id);
            let gold = a.gold.as_ref().unwrap().to_text();
            let s = set.score_groups(&[i], &[vec![gold.clone(), gold]]).unwrap();
            assert!(
                s.scores[0].breakdown.r_goal >= 0.6 - 1e-9,
                "{}: {:?}",
                a.id,
                s.scores[0]
            );
        }
    }
    assert!(moves >= 1, "no gold MOVE among the live anchors");
}

#[test]
fn anchor_set_survives_a_gear_set_round_trip() {
    let cfg = grounded_cfg(500);
    let set = AnchorSet::from_live(&cfg, 3, 1, 5).unwrap();
    assert_eq!(set.len(), 3);
    let dir = std::env::temp_dir().join(format!("gvln_rl_gear_set_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(set.save(&dir).unwrap().anchors, 3);
    let back = AnchorSet::open(&dir, cfg.gear.clone(), cfg.motion_tolerances).unwrap();
    assert_eq!(back.len(), 3);
    // Decisions of one episode (ids end in `.d{k}`): decision k's prompt shows the min(k, 3)
    // earlier views, the last of them decision k − 1's own image (paired with the history turns;
    // compared where the set holds that decision too: unretained states are skipped); a new
    // episode starts with none.
    let split = |id: &str| {
        let (ep, k) = id.rsplit_once(".d").unwrap();
        (ep.to_string(), k.parse::<usize>().unwrap())
    };
    let mut with_context = 0;
    for (i, a) in set.anchors().iter().enumerate() {
        let (ep, k) = split(&a.id);
        let n = k.min(3);
        assert_eq!(a.context_images().len(), n, "{}", a.id);
        assert_eq!(a.history.len(), n);
        if k > 0 {
            with_context += 1;
            if i > 0 && split(&set.anchors()[i - 1].id) == (ep, k - 1) {
                assert_eq!(*a.context_images()[n - 1], set.anchors()[i - 1].anchor.obs.rgb);
            }
        }
        let images = a
            .messages()
            .unwrap()
            .iter()
            .map(|m| {
                serde_json::to_string(m)
                    .unwrap()
                    .matches("data:image/png;base64,")
                    .count()
            })
            .sum::<usize>();
        assert_eq!(images, n + 1, "context images + the current view");
    }
    assert!(with_context > 0, "the set has an anchor with context");
    for (a, b) in set.anchors().iter().zip(back.anchors()) {
        assert_eq!(a.id, b.id);
        assert_eq!(a.map, b.map);
        assert_eq!(a.instruction, b.instruction);
        assert_eq!(a.gold, b.gold, "the gold text is kept in meta");
        let gold = a.gold.as_ref().unwrap().to_text();
        for text in [gold.as_str(), "junk", ""] {
            let (i, j) = (set.find(&a.id).unwrap(), back.find(&b.id).unwrap());
            assert_eq!(set.score(i, text).unwrap(), back.score(j, text).unwrap());
        }
        assert_eq!(a.context_images(), b.context_images());
        assert_eq!(a.messages().unwrap(), b.messages().unwrap());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The grounded env's own gold answer is never scored as a hallucination, a copy or a false motion
/// claim by GEAR: its MOVE targets lie in the front panel (F_t of a gold MOVE) on navigable support,
/// in a cell GEAR's retention rule keeps when the view has one (R_goal ≥ 2·0.80 − 1), consecutive
/// reasonings share fewer than `cross_copy_threshold` of their 4-grams, and the recall sentence
/// reads back the executed motion. At most a fifth of the gold MOVEs score R_goal = −1, and none
/// where the view has a retained cell (no valid cell, or none the oracle can take as a target). (Before the grounded env re-decided a gold MOVE outside the retained cells, 8
/// of 19 gold MOVEs on these episodes scored R_goal = −1: on the front panel's edge, or in a cell
/// that also held a wall's foot. With `front_panel_moves` off, 9 of 53 gold decisions were
/// penalised; before the motion sentence and the varied prose, one episode turned in place until
/// its step budget ran out, every third reasoning a copy.)
#[test]
fn grounded_gold_is_never_a_hallucination_a_copy_or_a_false_motion() {
    let mut cfg = grounded_cfg(300);
    cfg.nav.houses = Some(4);
    let mut env = GroundedEnv::new(cfg.clone(), 0).unwrap();
    let mut b = Bufs::new(env.batch_obs_spec());
    let (mut decisions, mut moves, mut turns, mut successes) = (0, 0, 0, 0);
    let (mut no_valid_cell, mut unscored_moves, mut missed_retained) = (0, 0, 0);
    let mut seen = std::collections::BTreeSet::new();
    let mut bad = Vec::new();
    for seed in 0..40u64 {
        env.reset(Some(seed), b.slot()).unwrap();
        if !seen.insert(env.inner().episode().unwrap().episode_id.clone()) {
            continue;
        }
        loop {
            let gold = env.anchor_here().unwrap().gold.clone().unwrap();
            match gold.action {
                crate::protocol::Action::Move { .. } => moves += 1,
                crate::protocol::Action::Turn { .. } => turns += 1,
                crate::protocol::Action::Stop => {}
            }
            // the best R_goal any MOVE could get here: a retained cell, a valid one, or none
            let map = &env.anchor_here().unwrap().map;
            let cells = (0..crate::gear::MAP_H).flat_map(|r| (0..crate::gear::MAP_W).map(move |c| (r, c)));
            let (mut any_valid, mut any_retained) = (false, false);
            for (r, c) in cells {
                let k = map.cell(r, c).unwrap();
                any_valid |= k.valid;
                any_retained |= k.valid && k.q() >= cfg.gear.retain_q_min;
            }
            let r = env.step(&gold.to_text(), b.slot()).unwrap();
            let s = &env.last_score().unwrap().breakdown;
            decisions += 1;
            // a gold MOVE GEAR scores lies in a cell it retains when the view has one (R_goal =
            // 2Q − 1 ≥ 2·retain_q_min − 1); R_goal = −1 is counted
            let is_move = matches!(gold.action, crate::protocol::Action::Move { .. });
            let unscored = is_move && s.r_goal == -1.0;
            let goal_ok = !is_move || unscored || !any_retained || s.r_goal >= 2.0 * cfg.gear.retain_q_min - 1.0;
            unscored_moves += usize::from(unscored);
            no_valid_cell += usize::from(is_move && !any_valid);
            missed_retained += usize::from(unscored && any_retained);
            if s.h_t || s.rho_cross >= cfg.gear.cross_copy_threshold || s.p_motion != 0.0 || !goal_ok {
                bad.push((seed, s.clone(), gold.to_text()));
            }
            if r.terminated || r.truncated {
                break;
            }
        }
        successes += env.inner().metrics().unwrap().success as u32;
        if seen.len() == 6 {
            break;
        }
    }
    assert_eq!(seen.len(), 6, "distinct episodes drawn");
    assert!(
        moves >= 12 && turns >= 2,
        "{moves} moves, {turns} turns in {decisions} decisions"
    );
    assert!(
        bad.is_empty(),
        "{} of {decisions} gold decisions penalised: {bad:#?}",
        bad.len()
    );
    // GEAR can score no MOVE at all where every visible floor point projects behind the agent's
    // route position (a route that doubles back) or too far from the route, and not the step back
    // from a corner after a full sweep in place; those stay rare
    assert!(
        unscored_moves * 5 <= moves,
        "{unscored_moves} of {moves} gold MOVEs scored R_goal = -1 ({no_valid_cell} with no valid cell)"
    );
    assert_eq!(
        missed_retained, 0,
        "a gold MOVE scored R_goal = -1 with a retained cell in view"
    );
    assert!(successes >= 5, "{successes} of 6 episodes succeed");
}

/// The grounded config's oracle keeps `front_panel_moves` on unless a config sets it, also when an
/// `oracle` object sets other fields only; unknown oracle fields are still errors.
#[test]
fn grounded_oracle_config_defaults_to_front_panel_moves() {
    let read = |j: &str| serde_json::from_str::<GroundedEnvConfig>(j);
    assert!(read("{}").unwrap().oracle.front_panel_moves);
    let partial = read(r#"{"oracle": {"reach_m": 1.2}}"#).unwrap().oracle;
    assert!(partial.front_panel_moves && partial.reach_m == 1.2);
    assert!(
        !read(r#"{"oracle": {"front_panel_moves": false}}"#)
            .unwrap()
            .oracle
            .front_panel_moves
    );
    assert!(read(r#"{"oracle": {"reach": 1}}"#)
        .unwrap_err()
        .to_string()
        .contains("reach"));
    let cfg = GroundedEnvConfig::default();
    assert_eq!(read(&serde_json::to_string(&cfg).unwrap()).unwrap(), cfg);
    // the evaluation policy's oracle stays whole-view
    assert!(!crate::policy::PixelOracleConfig::default().front_panel_moves);
}
