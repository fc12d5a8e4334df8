//! Tests of the episode metrics and summaries against hand-worked cases.

use super::*;

const GOAL: [f32; 3] = [10.0, 0.0, 0.0];

/// Open floor: the geodesic distance is the euclidean one.
fn open_floor(p: [f32; 3]) -> f32 {
    ((p[0] - GOAL[0]).powi(2) + (p[1] - GOAL[1]).powi(2) + (p[2] - GOAL[2]).powi(2)).sqrt()
}

/// Dense straight reference from the origin to GOAL every 0.25 m.
fn straight_reference() -> Vec<[f32; 3]> {
    (0..=40).map(|i| [i as f32 * 0.25, 0.0, 0.0]).collect()
}

fn trace<'a>(positions: &'a [[f32; 3]], stop: bool, reference: &'a [[f32; 3]]) -> EpisodeTrace<'a> {
    EpisodeTrace {
        positions_m: positions,
        stop_called: stop,
        collisions: 0,
        decisions: 0,
        reference_locations_m: reference,
    }
}

fn run(positions: &[[f32; 3]], stop: bool, reference: &[[f32; 3]]) -> EpisodeMetrics {
    episode_metrics(
        &trace(positions, stop, reference),
        &open_floor,
        &MetricsConfig::default(),
    )
    .unwrap()
}

/// Primitive-action trace builder: position after reset, then one per action.
struct Walker {
    pos: Vec<[f32; 3]>,
}

impl Walker {
    fn new(start: [f32; 3]) -> Self {
        Self { pos: vec![start] }
    }
    fn forward(&mut self, n: usize, dir: [f32; 3]) -> &mut Self {
        for _ in 0..n {
            let p = *self.pos.last().unwrap();
            self.pos
                .push([p[0] + 0.25 * dir[0], p[1] + 0.25 * dir[1], p[2] + 0.25 * dir[2]]);
        }
        self
    }
    fn turn(&mut self, n: usize) -> &mut Self {
        for _ in 0..n {
            self.pos.push(*self.pos.last().unwrap());
        }
        self
    }
    fn stop(&mut self) -> Vec<[f32; 3]> {
        self.turn(1);
        self.pos.clone()
    }
}

#[test]
fn straight_path_spl_is_d0_over_path_length() {
    // 11 m forward (overshoot), turn around (12 x 15°), 1 m back, STOP: d0 = 10, p = 12, NE = 0
    let pos = Walker::new([0.0; 3])
        .forward(44, [1.0, 0.0, 0.0])
        .turn(12)
        .forward(4, [-1.0, 0.0, 0.0])
        .stop();
    let m = run(&pos, true, &straight_reference());
    assert!(m.success && m.os);
    assert!((m.d0_m - 10.0).abs() < 1e-9);
    assert!((m.tl_m - 12.0).abs() < 1e-5, "{}", m.tl_m);
    assert!((m.spl - 10.0 / 12.0).abs() < 1e-6, "{}", m.spl);
    assert!(m.ne_m.abs() < 1e-6);
    assert_eq!(m.steps, 44 + 12 + 4 + 1);
    // stopping 2 m short after 8 m: p < d0, so SPL = d0 / d0 = 1
    let pos = Walker::new([0.0; 3]).forward(32, [1.0, 0.0, 0.0]).stop();
    let m = run(&pos, true, &straight_reference());
    assert!(m.success && (m.spl - 1.0).abs() < 1e-12 && (m.ne_m - 2.0).abs() < 1e-6);
}

#[test]
fn spl_uses_geodesic_d0_and_euclidean_path() {
    // a grid world where the geodesic is the L1 distance: start (0,0) -> goal (3,4) has d0 = 7;
    // the agent (teleported in the trace) moves 5 m in a straight line: SPL = 7 / max(7, 5) = 1,
    // and TL = 5 (euclidean, not geodesic)
    let goal = [3.0f32, 4.0, 0.0];
    let l1 = move |p: [f32; 3]| (p[0] - goal[0]).abs() + (p[1] - goal[1]).abs();
    let pos = [[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 0.0]];
    let m = episode_metrics(&trace(&pos, true, &pos[1..]), &l1, &MetricsConfig::default()).unwrap();
    assert_eq!((m.d0_m, m.tl_m, m.spl), (7.0, 5.0, 1.0));
    // and a detour: 3 m right then 4 m up then 3 m back and 3 m forth (p = 13): SPL = 7/13
    let pos = [
        [0.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [3.0, 4.0, 0.0],
        [0.0, 4.0, 0.0],
        [3.0, 4.0, 0.0],
        [3.0, 4.0, 0.0],
    ];
    let m = episode_metrics(&trace(&pos, true, &pos[..1]), &l1, &MetricsConfig::default()).unwrap();
    assert!((m.spl - 7.0 / 13.0).abs() < 1e-12 && m.tl_m == 13.0);
}

#[test]
fn identical_path_ndtw_is_one_and_turns_do_not_count() {
    let reference = straight_reference();
    // follow the reference exactly, with turns (repeated positions) sprinkled in
    // (a first turn keeps the start in the path, as the position after it)
    let mut w = Walker::new([0.0; 3]);
    w.turn(1);
    for _ in 0..8 {
        w.forward(5, [1.0, 0.0, 0.0]).turn(2);
    }
    let pos = w.stop();
    let m = run(&pos, true, &reference);
    assert_eq!(m.ndtw, 1.0);
    assert_eq!(m.sdtw, 1.0);
    // dedup by hand: [a, a, b] vs [b] is DTW([a, b], [b]) = |a - b| = 1, not 2 (which counting
    // the repeat would give): nDTW = exp(-1 / (1 * 3))
    let m = run(
        &[[9.0, 0.0, 0.0], [9.0, 0.0, 0.0], [10.0, 0.0, 0.0]],
        false,
        &[[10.0, 0.0, 0.0]],
    );
    assert!((m.ndtw - (-1.0f64 / 3.0).exp()).abs() < 1e-12, "{}", m.ndtw);
    assert_eq!(m.sdtw, 0.0, "no STOP, no SDTW");
}

#[test]
fn ilharco_example_through_episode_metrics() {
    // r4r dtw.py doctest on unit-spaced points: DTW 3.0, nDTW = exp(-3 / (4 * 3.0)) = 0.7788
    // (reset at the origin, then a turn there: the origin is the path's first point)
    let pred = [
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
    ];
    let reference = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 1.0, 0.0], [3.0, 2.0, 0.0]];
    for mode in [NdtwMode::Exact, NdtwMode::FastDtw] {
        let cfg = MetricsConfig {
            ndtw_mode: mode,
            ..Default::default()
        };
        let m = episode_metrics(&trace(&pred, false, &reference), &open_floor, &cfg).unwrap();
        assert!((m.ndtw - 0.778_800_783_071_404_9).abs() < 1e-9, "{mode:?}: {}", m.ndtw);
    }
}

#[test]
fn the_reset_position_is_not_measured() {
    // VLN-CE measures after each action only. Reset at x = 0, 2.5 m from a goal at x = -2.5, then
    // FORWARD to x = 1 (3.5 m away) and STOP there: the path is [1] alone, so DTW against the
    // reference [0, 1] is |1 - 0| + |1 - 1| = 1 and nDTW = exp(-1 / (2 * 3)); the start's 2.5 m is
    // below the 3 m success distance, but no measured position is, so OS is false and the oracle
    // error is 3.5 m
    let goal_x = -2.5f32;
    let geo = move |p: [f32; 3]| (p[0] - goal_x).abs();
    let pos = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    let m = episode_metrics(
        &trace(&pos, true, &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
        &geo,
        &MetricsConfig::default(),
    )
    .unwrap();
    assert!((m.ndtw - (-1.0f64 / 6.0).exp()).abs() < 1e-12, "{}", m.ndtw);
    assert!(!m.os && !m.success);
    assert_eq!((m.oracle_ne_m, m.d0_m, m.ne_m), (3.5, 2.5, 3.5));
    // a turn first keeps the start as the position after it: OS, and the path [0, 1]
    let pos = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    let m = episode_metrics(
        &trace(&pos, true, &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
        &geo,
        &MetricsConfig::default(),
    )
    .unwrap();
    assert!(m.os && m.ndtw == 1.0 && m.oracle_ne_m == 2.5);
}

#[test]
fn timeout_inside_success_radius_is_a_failure() {
    // 9 m forward then the step budget runs out 1 m from the goal, no STOP
    let pos = Walker::new([0.0; 3]).forward(36, [1.0, 0.0, 0.0]).pos.clone();
    let m = run(&pos, false, &straight_reference());
    assert!(!m.success && m.os && !m.stop_called);
    assert_eq!((m.spl, m.sdtw), (0.0, 0.0));
    assert!((m.ne_m - 1.0).abs() < 1e-6);
    assert_eq!(m.steps, 36);
}

#[test]
fn success_threshold_is_strict() {
    let at = |x: f32| {
        let pos = [[0.0, 0.0, 0.0], [x, 0.0, 0.0], [x, 0.0, 0.0]];
        run(&pos, true, &straight_reference())
    };
    let m = at(7.0); // exactly 3.0 m away
    assert!(!m.success && !m.os);
    let m = at(7.25);
    assert!(m.success && m.os);
}

#[test]
fn oracle_success_when_passing_near_the_goal_then_leaving() {
    // go to (8, 0) (2 m from the goal), then walk 5 m away sideways to (8, 5) and STOP there
    let pos = Walker::new([0.0; 3])
        .forward(32, [1.0, 0.0, 0.0])
        .turn(6)
        .forward(20, [0.0, 1.0, 0.0])
        .stop();
    let m = run(&pos, true, &straight_reference());
    assert!(m.os && !m.success);
    assert!((m.oracle_ne_m - 2.0).abs() < 1e-6, "{}", m.oracle_ne_m);
    assert!((m.ne_m - 29f64.sqrt()).abs() < 1e-5);
    assert!((m.tl_m - 13.0).abs() < 1e-5);
    assert_eq!(m.spl, 0.0);
}

#[test]
fn counts_pass_through_and_fastdtw_is_never_better() {
    let reference = straight_reference();
    let pos = Walker::new([0.0; 3])
        .forward(6, [1.0, 0.0, 0.0])
        .forward(9, [0.6, 0.8, 0.0])
        .forward(30, [1.0, 0.0, 0.0])
        .forward(4, [0.0, -1.0, 0.0])
        .stop();
    let t = EpisodeTrace {
        collisions: 4,
        decisions: 7,
        ..trace(&pos, true, &reference)
    };
    let exact = episode_metrics(&t, &open_floor, &MetricsConfig::default()).unwrap();
    let fast = episode_metrics(
        &t,
        &open_floor,
        &MetricsConfig {
            ndtw_mode: NdtwMode::FastDtw,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!((exact.collisions, exact.decisions), (4, 7));
    assert!(fast.ndtw <= exact.ndtw + 1e-12 && exact.ndtw < 1.0);
    assert_eq!(
        (fast.ne_m, fast.spl, fast.tl_m, fast.success),
        (exact.ne_m, exact.spl, exact.tl_m, exact.success)
    );
    // short sequences (< 3 points after dedup): FastDTW falls back to exact DTW
    let short = [[5.0, 0.0, 0.0], [5.0, 0.0, 0.0], [5.5, 0.0, 0.0]];
    let a = episode_metrics(
        &trace(&short, false, &reference),
        &open_floor,
        &MetricsConfig::default(),
    )
    .unwrap();
    let cfg = MetricsConfig {
        ndtw_mode: NdtwMode::FastDtw,
        ..Default::default()
    };
    let b = episode_metrics(&trace(&short, false, &reference), &open_floor, &cfg).unwrap();
    assert_eq!(a.ndtw, b.ndtw);
}

fn err(t: &EpisodeTrace, geo: &dyn Fn([f32; 3]) -> f32, cfg: &MetricsConfig) -> String {
    episode_metrics(t, geo, cfg).unwrap_err().to_string()
}

#[test]
fn bad_traces_are_errors_naming_what_is_wrong() {
    let reference = straight_reference();
    let pos = Walker::new([0.0; 3]).forward(4, [1.0, 0.0, 0.0]).stop();
    let cfg = MetricsConfig::default();
    assert!(err(&trace(&[], false, &reference), &open_floor, &cfg).contains("positions_m"));
    assert!(err(&trace(&pos, true, &[]), &open_floor, &cfg).contains("reference_locations_m"));
    let mut nan = pos.clone();
    nan[2][1] = f32::NAN;
    assert!(err(&trace(&nan, true, &reference), &open_floor, &cfg).contains("positions_m[2]"));
    assert!(err(&trace(&pos[..1], true, &reference), &open_floor, &cfg).contains("STOP"));
    // an unreachable position (inf geodesic) at step 3
    let unreachable = |p: [f32; 3]| if p[0] == 0.75 { f32::INFINITY } else { open_floor(p) };
    let m = err(&trace(&pos, true, &reference), &unreachable, &cfg);
    assert!(m.contains("step 3") && m.contains("inf"), "{m}");
    let m = err(&trace(&pos, true, &reference), &|_| f32::NAN, &cfg);
    assert!(m.contains("step 0") && m.contains("NaN"), "{m}");
    assert!(err(&trace(&pos, true, &reference), &|_| -1.0, &cfg).contains("step 0"));
    let bad_cfg = MetricsConfig {
        success_distance_m: 0.0,
        ..cfg
    };
    assert!(err(&trace(&pos, true, &reference), &open_floor, &bad_cfg).contains("success_distance_m"));
}

#[allow(clippy::too_many_arguments)] // a table row of hand-made metrics
fn metrics(
    ne: f64,
    os: bool,
    success: bool,
    spl: f64,
    ndtw: f64,
    tl: f64,
    c: u32,
    steps: u32,
    d: u32,
) -> EpisodeMetrics {
    EpisodeMetrics {
        ne_m: ne,
        os,
        success,
        spl,
        ndtw,
        sdtw: if success { ndtw } else { 0.0 },
        tl_m: tl,
        collisions: c,
        steps,
        decisions: d,
        d0_m: 9.0,
        oracle_ne_m: ne.min(2.0),
        stop_called: success,
    }
}

fn three() -> Vec<EpisodeMetrics> {
    vec![
        metrics(1.0, true, true, 0.8, 0.9, 10.0, 0, 40, 5),
        metrics(5.5, true, false, 0.0, 0.5, 12.0, 3, 500, 20),
        metrics(2.5, false, true, 0.6, 0.6, 8.0, 1, 33, 4),
    ]
}

#[test]
fn summary_means_by_hand() {
    let s = summarize(&three()).unwrap();
    assert_eq!(s.episodes, 3);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(s.ne_m, 3.0)); // (1 + 5.5 + 2.5) / 3
    assert!(close(s.os, 2.0 / 3.0));
    assert!(close(s.sr, 2.0 / 3.0));
    assert!(close(s.spl, 1.4 / 3.0));
    assert!(close(s.ndtw, 2.0 / 3.0)); // (0.9 + 0.5 + 0.6) / 3
    assert!(close(s.sdtw, 0.5)); // (0.9 + 0 + 0.6) / 3
    assert!(close(s.tl_m, 10.0));
    assert!(close(s.collisions, 4.0 / 3.0));
    assert!(close(s.steps, 191.0));
    assert!(close(s.decisions, 29.0 / 3.0));
    let t = s.table("R2R-CE val_unseen");
    let lines: Vec<&str> = t.lines().collect();
    assert_eq!(lines[0], "R2R-CE val_unseen (3 episodes)");
    let header: Vec<&str> = lines[1].split('|').map(str::trim).filter(|c| !c.is_empty()).collect();
    assert_eq!(
        &header[..7],
        [
            "NE↓ (m)",
            "OS↑ (%)",
            "SR↑ (%)",
            "SPL↑ (%)",
            "nDTW↑ (%)",
            "SDTW↑ (%)",
            "TL (m)"
        ]
    );
    let row: Vec<&str> = lines[3].split('|').map(str::trim).filter(|c| !c.is_empty()).collect();
    assert_eq!(
        row,
        ["3.00", "66.7", "66.7", "46.7", "66.7", "50.0", "10.00", "191.0", "9.7", "1.33"]
    );
    // columns line up: every line has its '|' at the same character offsets
    let bars = |l: &str| {
        l.chars()
            .enumerate()
            .filter(|(_, c)| *c == '|')
            .map(|(i, _)| i)
            .collect::<Vec<_>>()
    };
    assert_eq!(bars(lines[1]), bars(lines[2]));
    assert_eq!(bars(lines[1]), bars(lines[3]));
}

#[test]
fn summary_json_keys_and_schema() {
    let s = summarize(&three()).unwrap();
    let v = s.to_json("oracle", 12.5).unwrap();
    let obj = v.as_object().unwrap();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort();
    let mut want = vec![
        "policy",
        "episodes",
        "NE",
        "OS",
        "SR",
        "SPL",
        "nDTW",
        "SDTW",
        "TL",
        "collisions",
        "steps",
        "decisions",
        "seconds",
    ];
    want.sort();
    assert_eq!(keys, want);
    assert_eq!(v["policy"], "oracle");
    assert_eq!(v["episodes"], 3);
    assert_eq!(v["seconds"], 12.5);
    assert_eq!(v["SDTW"], 0.5);
    // the record satisfies its own schema: required keys, no others, types and bounds
    let schema = Summary::json_schema();
    let props = schema["properties"].as_object().unwrap();
    let mut required: Vec<&str> = schema["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_str().unwrap())
        .collect();
    required.sort();
    assert_eq!(required, want);
    // the required keys plus the two optional ones decision policies add
    let mut optional: Vec<&str> = props.keys().map(String::as_str).filter(|k| !want.contains(k)).collect();
    optional.sort();
    assert_eq!(optional, vec!["grounding", "invalid_decisions"]);
    for (k, val) in obj {
        let p = &props[k.as_str()];
        match p["type"].as_str().unwrap() {
            "string" => assert!(val.is_string(), "{k}"),
            "integer" => assert!(val.is_u64(), "{k}"),
            "number" => assert!(val.is_number(), "{k}"),
            t => panic!("unexpected type {t}"),
        }
        if let Some(lo) = p.get("minimum").and_then(|m| m.as_f64()) {
            assert!(val.as_f64().unwrap() >= lo, "{k}");
        }
        if let Some(hi) = p.get("maximum").and_then(|m| m.as_f64()) {
            assert!(val.as_f64().unwrap() <= hi, "{k}");
        }
    }
    // serde round trip of the summary itself
    let back: Summary = serde_json::from_value(serde_json::to_value(s).unwrap()).unwrap();
    assert_eq!(back, s);
}

#[test]
fn summary_rejects_empty_and_non_finite() {
    assert!(summarize(&[]).is_err());
    let mut m = three();
    m[1].ndtw = f64::NAN;
    assert!(summarize(&m).unwrap_err().to_string().contains("episode 1"));
    let s = summarize(&three()).unwrap();
    assert!(s.to_json("p", f64::NAN).is_err());
    assert!(s.to_json("p", -1.0).is_err());
}

#[test]
fn config_serde_defaults() {
    let c: MetricsConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(c, MetricsConfig::default());
    assert_eq!(c.success_distance_m, 3.0);
    assert_eq!(c.ndtw_mode, NdtwMode::Exact);
    let c: MetricsConfig = serde_json::from_str(r#"{"ndtw_mode": "vlnce_fastdtw"}"#).unwrap();
    assert_eq!(c.ndtw_mode, NdtwMode::FastDtw);
    assert_eq!(serde_json::to_value(NdtwMode::FastDtw).unwrap(), "fast_dtw");
    assert!(serde_json::from_str::<MetricsConfig>(r#"{"succes_distance_m": 3}"#).is_err());
}
