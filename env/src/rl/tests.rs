//! Tests of the RL environments against independent truths: the generator's own geodesic
//! distances and oracle actions, telescoping rewards, and single-env replays of batched runs.

use super::*;
use crate::error::EnvError;
use crate::metrics::EpisodeMetrics;

fn small_cfg() -> NavEnvConfig {
    NavEnvConfig {
        rig: "r2r_ce".into(),
        houses: Some(2),
        episodes_per_house: 2,
        vocab_houses: 2,
        ..Default::default()
    }
}

fn point_cfg() -> PointNavEnvConfig {
    PointNavEnvConfig {
        nav: small_cfg(),
        depth_width_px: 32,
        depth_height_px: 24,
        ..Default::default()
    }
}

/// Buffers for one observation of `spec`.
struct Bufs {
    rgb: Vec<u8>,
    depth: Vec<f32>,
    tokens: Vec<i64>,
    goal: Vec<f32>,
}

impl Bufs {
    fn new(spec: ObsSpec) -> Self {
        Bufs {
            rgb: vec![0; spec.rgb_len()],
            depth: vec![0.0; spec.depth_len()],
            tokens: vec![0; spec.tokens],
            goal: vec![0.0; spec.goal],
        }
    }
    fn slot(&mut self) -> ObsSlot<'_> {
        ObsSlot {
            rgb: &mut self.rgb,
            depth_m: &mut self.depth,
            tokens: &mut self.tokens,
            goal: &mut self.goal,
        }
    }
}

#[test]
fn config_errors_name_the_field() {
    let cases: [(NavEnvConfig, &str); 5] = [
        (
            NavEnvConfig {
                task: "r2r".into(),
                ..Default::default()
            },
            "task",
        ),
        (
            NavEnvConfig {
                rig: "fisheye".into(),
                ..Default::default()
            },
            "rig",
        ),
        (
            NavEnvConfig {
                split: "valunseen".into(),
                ..Default::default()
            },
            "split",
        ),
        (
            NavEnvConfig {
                houses: Some(0),
                ..Default::default()
            },
            "houses",
        ),
        (
            NavEnvConfig {
                max_episode_steps: 0,
                ..Default::default()
            },
            "max_episode_steps",
        ),
    ];
    for (cfg, field) in cases {
        match cfg.validate() {
            Err(EnvError::Config { field: f, .. }) => assert!(f.starts_with(field), "{f} vs {field}"),
            other => panic!("{field}: expected a config error, got {other:?}"),
        }
    }
    assert!(NavEnvConfig::default().validate().is_ok());
}

/// The return of a successful episode of `steps` steps: the progress terms telescope to
/// `d0 - d_T`, plus the slack per step and one success bonus.
fn telescoped_return(rw: &RewardConfig, m: &EpisodeMetrics, steps: usize) -> f64 {
    f64::from(rw.progress_weight) * (m.d0_m - m.ne_m)
        + f64::from(rw.slack_per_step) * steps as f64
        + f64::from(rw.success_bonus)
}

#[test]
fn oracle_actions_succeed_and_rewards_telescope() {
    let cfg = small_cfg();
    let mut env = NavEnv::new(cfg.clone(), 0).unwrap();
    let spec = env.obs_spec();
    assert_eq!(spec.image_hw, [256, 256]);
    let mut b = Bufs::new(spec);
    for ep in 0..2 {
        env.reset(if ep == 0 { Some(5) } else { None }, b.slot()).unwrap();
        let d0 = env.episode().unwrap().geodesic_distance_m.unwrap();
        // the env's start distance is the generator's (independent field computation, same grid)
        assert!(
            (env.geodesic_distance_m() - d0).abs() < 0.05,
            "{} vs {d0}",
            env.geodesic_distance_m()
        );
        let ids = env
            .vocabulary()
            .unwrap()
            .encode(&env.episode().unwrap().instruction.text);
        assert_eq!(
            &b.tokens[..ids.len()],
            ids.iter().map(|&i| i64::from(i)).collect::<Vec<_>>().as_slice()
        );
        assert!(b.tokens[ids.len()..].iter().all(|&t| t == 0));
        let actions = env.ground_truth().unwrap().actions.clone();
        let (mut total, mut last) = (0.0f64, None);
        for (k, &a) in actions.iter().enumerate() {
            let r = env.step(a, b.slot()).unwrap();
            total += f64::from(r.reward);
            assert_eq!(r.terminated, k + 1 == actions.len(), "STOP only at the end");
            assert!(!r.truncated);
            last = Some(r);
        }
        assert!(last.unwrap().terminated);
        let m = *env.metrics().unwrap();
        assert!(m.success, "the generator verified these actions reach the goal: {m:?}");
        let expect = telescoped_return(&cfg.reward, &m, actions.len());
        assert!((total - expect).abs() < 1e-3, "{total} vs {expect}");
        assert!(
            env.step(1, b.slot()).is_err(),
            "stepping a finished episode is an error"
        );
    }
}

#[test]
fn same_seed_same_bits_and_truncation() {
    let cfg = NavEnvConfig {
        max_episode_steps: 4,
        ..small_cfg()
    };
    let run = |seed| {
        let mut env = NavEnv::new(cfg.clone(), 3).unwrap();
        let mut b = Bufs::new(env.obs_spec());
        env.reset(Some(seed), b.slot()).unwrap();
        let mut out = vec![(
            b.rgb.clone(),
            b.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
            0f32.to_bits(),
            false,
        )];
        for a in [1u8, 2, 1, 3] {
            let r = env.step(a, b.slot()).unwrap();
            out.push((
                b.rgb.clone(),
                b.depth.iter().map(|d| d.to_bits()).collect(),
                r.reward.to_bits(),
                r.truncated,
            ));
        }
        (out, env.episode().unwrap().episode_id.clone())
    };
    let (a, b) = (run(11), run(11));
    assert_eq!(a, b);
    assert!(a.0.last().unwrap().3, "the 4th step truncates");
    assert!(a.0[1..4].iter().all(|s| !s.3));
}

#[test]
fn bad_calls_are_errors() {
    let mut env = PointNavEnv::new(point_cfg(), 0).unwrap();
    let mut b = Bufs::new(env.obs_spec());
    assert!(env.step(1, b.slot()).unwrap_err().to_string().contains("reset"));
    env.reset(Some(0), b.slot()).unwrap();
    assert!(env.step(4, b.slot()).unwrap_err().to_string().contains("4"));
    let mut small = vec![0.0f32; 3];
    let e = env
        .step(
            1,
            ObsSlot {
                rgb: &mut [],
                depth_m: &mut small,
                tokens: &mut [],
                goal: &mut b.goal,
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("depth_m"), "{e}");
}

#[test]
fn point_goal_vector_matches_geometry() {
    let mut env = PointNavEnv::new(point_cfg(), 1).unwrap();
    let mut b = Bufs::new(env.obs_spec());
    env.reset(Some(2), b.slot()).unwrap();
    let ep = env.nav().episode().unwrap().clone();
    let (dx, dy) = (
        ep.goal_position_m[0] - ep.start_position_m[0],
        ep.goal_position_m[1] - ep.start_position_m[1],
    );
    assert!((b.goal[0] - dx.hypot(dy)).abs() < 1e-4);
    // rotate the goal into the agent frame by hand: x forward, y left
    let (s, c) = ep.start_heading_rad.sin_cos();
    let (fx, fy) = (c * dx + s * dy, -s * dx + c * dy);
    assert!(
        (b.goal[1] - fy.atan2(fx)).abs() < 1e-4,
        "{} vs {}",
        b.goal[1],
        fy.atan2(fx)
    );
    // a LEFT turn (15° for r2r_ce) rotates the bearing clockwise by the turn angle
    let before = b.goal[1];
    env.step(2, b.slot()).unwrap();
    let turned = env.nav().resolved().agent.turn_angle_rad;
    let diff =
        (before - turned - b.goal[1] + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
    assert!(diff.abs() < 1e-3, "{diff}");
}

fn actions_for(step: usize, n: usize) -> Vec<u8> {
    // a fixed pseudo-random schedule with some STOPs
    (0..n).map(|i| ((step * 7 + i * 3 + step * i) % 11) as u8 % 4).collect()
}

fn hash_vec<E: RlEnv>(v: &VecEnv<E>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |b: u8| h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
    v.rgb().iter().for_each(|&b| eat(b));
    v.depth_m()
        .iter()
        .chain(v.goal())
        .chain(v.rewards())
        .for_each(|f| f.to_le_bytes().into_iter().for_each(&mut eat));
    v.terminated()
        .iter()
        .chain(v.truncated())
        .chain(v.was_reset())
        .for_each(|&b| eat(b as u8));
    h
}

#[test]
fn vec_env_is_independent_of_threads_and_equals_single_envs() {
    let cfg = PointNavEnvConfig {
        nav: NavEnvConfig {
            max_episode_steps: 6,
            ..small_cfg()
        },
        ..point_cfg()
    };
    let n = 3;
    let steps = 16;
    let run = |threads| {
        let mut v = VecEnv::point_nav(&cfg, n, threads, 0).unwrap();
        v.reset(None, Some(&[4, 5, 6])).unwrap();
        let mut hashes = vec![hash_vec(&v)];
        let mut frames = vec![(v.goal().to_vec(), v.rewards().to_vec(), v.was_reset().to_vec())];
        for s in 0..steps {
            v.step(&actions_for(s, n)).unwrap();
            hashes.push(hash_vec(&v));
            frames.push((v.goal().to_vec(), v.rewards().to_vec(), v.was_reset().to_vec()));
        }
        (hashes, frames)
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.0, two.0, "thread count changed the results");
    // replay env i alone with NEXT_STEP autoreset done by hand
    let frames = one.1;
    let mut any_reset = false;
    for i in 0..n {
        let mut env = PointNavEnv::new(cfg.clone(), i as u64).unwrap();
        let mut b = Bufs::new(env.obs_spec());
        env.reset(Some(4 + i as u64), b.slot()).unwrap();
        assert_eq!(b.goal, frames[0].0[2 * i..2 * i + 2]);
        let mut done = false;
        for s in 0..steps {
            let (reward, reset) = if done {
                env.reset(None, b.slot()).unwrap();
                done = false;
                (0.0, true)
            } else {
                let r = env.step(actions_for(s, n)[i], b.slot()).unwrap();
                done = r.terminated || r.truncated;
                (r.reward, false)
            };
            any_reset |= reset;
            let f = &frames[s + 1];
            assert_eq!(b.goal, f.0[2 * i..2 * i + 2], "env {i} step {s}");
            assert_eq!(reward.to_bits(), f.1[i].to_bits(), "env {i} step {s}");
            assert_eq!(reset, f.2[i]);
        }
    }
    assert!(any_reset, "the schedule should exercise autoreset");
}

#[test]
fn reset_mask_resets_only_masked_envs() {
    let mut v = VecEnv::point_nav(&point_cfg(), 2, 1, 0).unwrap();
    assert!(v.reset(Some(&[true, false]), None).is_err(), "first reset must be full");
    v.reset(None, Some(&[1, 2])).unwrap();
    v.step(&[1, 1]).unwrap();
    let g1 = v.goal()[2..4].to_vec();
    v.reset(Some(&[true, false]), None).unwrap();
    assert_eq!(v.was_reset(), &[true, false]);
    assert_eq!(&v.goal()[2..4], g1.as_slice(), "env 1 untouched");
    assert!(v.step(&[1]).is_err());
    assert!(v.step(&[1, 9]).unwrap_err().to_string().contains("actions[1]"));
}

/// Envs of a batch share one house cache: with many houses, a small cache and short episodes the
/// shared cache evicts often, yet every env still replays bit for bit as a lone env with its own
/// cache (a house is a pure function of its index), whatever the thread count.
#[test]
fn shared_house_cache_changes_nothing_but_speed() {
    let cfg = PointNavEnvConfig {
        nav: NavEnvConfig {
            max_episode_steps: 2,
            houses: Some(5),
            house_cache_size: 1,
            ..small_cfg()
        },
        ..point_cfg()
    };
    let n = 2;
    let steps = 14;
    let run = |threads| {
        let mut v = VecEnv::point_nav(&cfg, n, threads, 0).unwrap();
        let caches: Vec<_> = v.envs().iter().map(|e| e.nav().house_cache().clone()).collect();
        assert!(
            std::sync::Arc::ptr_eq(&caches[0], &caches[1]),
            "envs of a batch share one cache"
        );
        assert_eq!(caches[0].capacity(), n, "house_cache_size houses per env");
        v.reset(None, Some(&[9, 10])).unwrap();
        let mut frames = vec![(v.goal().to_vec(), v.rewards().to_vec(), v.was_reset().to_vec())];
        for s in 0..steps {
            v.step(&actions_for(s, n)).unwrap();
            frames.push((v.goal().to_vec(), v.rewards().to_vec(), v.was_reset().to_vec()));
            assert!(caches[0].len() <= n);
        }
        frames
    };
    let frames = run(2);
    assert_eq!(frames, run(1), "thread count changed the results");
    let mut houses_seen = std::collections::HashSet::new();
    for i in 0..n {
        let mut env = PointNavEnv::new(cfg.clone(), i as u64).unwrap();
        let mut b = Bufs::new(env.obs_spec());
        env.reset(Some(9 + i as u64), b.slot()).unwrap();
        assert_eq!(b.goal, frames[0].0[2 * i..2 * i + 2]);
        let mut done = false;
        for s in 0..steps {
            let (reward, reset) = if done {
                env.reset(None, b.slot()).unwrap();
                done = false;
                (0.0, true)
            } else {
                let r = env.step(actions_for(s, n)[i], b.slot()).unwrap();
                done = r.terminated || r.truncated;
                (r.reward, false)
            };
            houses_seen.insert(env.nav().episode().unwrap().scene_id.clone());
            let f = &frames[s + 1];
            assert_eq!(b.goal, f.0[2 * i..2 * i + 2], "env {i} step {s}");
            assert_eq!(reward.to_bits(), f.1[i].to_bits(), "env {i} step {s}");
            assert_eq!(reset, f.2[i]);
        }
    }
    assert!(
        houses_seen.len() > n,
        "the schedule should visit more houses than the cache holds"
    );
}

#[test]
fn nav_env_on_two_storey_houses_crosses_floors_with_layered_rewards() {
    // `storeys: 2` reaches the generator: episodes start on either floor (the reset puts the
    // feet at the start's height), the geodesic and the progress reward are the layered ones,
    // and the generator's verified ground-truth actions climb or descend to a success.
    let cfg = NavEnvConfig {
        storeys: 2,
        cross_floor_fraction: 1.0,
        ..small_cfg()
    };
    let mut env = NavEnv::new(cfg.clone(), 0).unwrap();
    let vocab = env.vocabulary().unwrap();
    assert_ne!(
        vocab.id("stairs"),
        vocab.unk_id(),
        "stair phrases are in the vocabulary"
    );
    let mut b = Bufs::new(env.obs_spec());
    let mut starts_up = 0;
    for ep in 0..3 {
        env.reset(if ep == 0 { Some(3) } else { None }, b.slot()).unwrap();
        let e = env.episode().unwrap().clone();
        assert!(
            (e.start_position_m[2] - e.goal_position_m[2]).abs() > 1.0,
            "a cross-floor episode"
        );
        let p = env.agent_position_m().unwrap();
        assert!(
            (p[2] - e.start_position_m[2]).abs() < 1e-4,
            "feet at the start's height: {p:?} vs {e:?}"
        );
        starts_up += (e.start_position_m[2] > 1.0) as u32;
        let d0 = e.geodesic_distance_m.unwrap();
        assert!(
            (env.geodesic_distance_m() - d0).abs() < 0.05,
            "{} vs {d0}",
            env.geodesic_distance_m()
        );
        let actions = env.ground_truth().unwrap().actions.clone();
        let mut total = 0.0f64;
        for &a in &actions {
            total += f64::from(env.step(a, b.slot()).unwrap().reward);
        }
        let m = *env.metrics().unwrap();
        assert!(m.success, "{m:?}");
        let end = env.agent_position_m().unwrap();
        assert!(
            (end[2] - e.goal_position_m[2]).abs() < 0.3,
            "ends on the goal's floor: {end:?}"
        );
        let expect = telescoped_return(&cfg.reward, &m, actions.len());
        assert!((total - expect).abs() < 1e-3, "{total} vs {expect}");
    }
    println!("{starts_up} of 3 episodes started upstairs");
    let bad = NavEnvConfig {
        storeys: 3,
        ..Default::default()
    };
    match bad.validate() {
        Err(EnvError::Config { field, reason }) => {
            assert!(field == "storeys" && reason.contains('3'), "{field}: {reason}")
        }
        other => panic!("expected a storeys error, got {other:?}"),
    }
    let bad = NavEnvConfig {
        storeys: 2,
        cross_floor_fraction: 1.5,
        ..Default::default()
    };
    assert!(matches!(bad.validate(), Err(EnvError::Config { field, .. }) if field == "cross_floor_fraction"));
}
