//! Evaluation and metrics on two-storey houses: geodesics across floors, success only on the
//! goal's floor, the shortest-path oracle climbing the stairs in the closed loop.

use gvln_scenes::HouseSpec;
use gvln_sim::nav::{DistanceField, GoalField};
use gvln_sim::robot::AgentConfig;

use super::*;
use crate::episode::{EpisodeSet, InstructionStyle};
use crate::metrics::{episode_metrics, EpisodeTrace, MetricsConfig};
use crate::policy::BuiltinPolicy;
use crate::task::{EpisodeGenConfig, EpisodeGenerator, HouseContext, Split};

fn two_storey() -> HouseSpec {
    HouseSpec {
        storeys: 2,
        ..HouseSpec::default()
    }
}

fn cross_floor_episodes(n: usize) -> EpisodeSet {
    let gen = EpisodeGenerator::new(EpisodeGenConfig {
        house: two_storey(),
        episodes_per_house: 4,
        cross_floor_fraction: 1.0,
        ..EpisodeGenConfig::default()
    })
    .unwrap();
    gen.generate(Split::ValUnseen, n, InstructionStyle::R2r, 5).unwrap()
}

#[test]
fn ending_right_below_an_upstairs_goal_is_not_a_success() {
    let set = cross_floor_episodes(8);
    let ep = set
        .episodes
        .iter()
        .find(|e| {
            // an upstairs goal with standable ground floor right below it
            let ctx = HouseContext::build(&two_storey(), &AgentConfig::r2r_ce(), e.house_seed.unwrap()).unwrap();
            let g = e.goal_position_m;
            g[2] > 1.0
                && ctx
                    .layered
                    .as_ref()
                    .unwrap()
                    .node_at([g[0], g[1]].into(), 0.0)
                    .is_some()
        })
        .expect("an upstairs goal above ground-floor floor among 8 episodes");
    let ctx = HouseContext::build(&two_storey(), &AgentConfig::r2r_ce(), ep.house_seed.unwrap()).unwrap();
    let field = ctx.goal_field(ep.goal_position_m).unwrap();
    assert!(matches!(field, GoalField::Layered(_)));
    let g = ep.goal_position_m;
    let below = [g[0], g[1], 0.0];
    let gt = set.ground_truth_of(&ep.episode_id).unwrap();
    let geodesic = |p: [f32; 3]| field.distance_snapped_m(p, &ctx.grid, None).unwrap();
    // by the stairs, not the 2.7 m straight up
    let d_below = geodesic(below);
    assert!(d_below > 3.0, "below the goal: {d_below} m");
    let cfg = MetricsConfig::default();
    let run = |end: [f32; 3]| {
        let mut pos = gt.locations_m.clone();
        pos.push(end);
        pos.push(end); // STOP repeats the position
        let trace = EpisodeTrace {
            positions_m: &pos,
            stop_called: true,
            collisions: 0,
            decisions: 0,
            reference_locations_m: &gt.locations_m,
        };
        episode_metrics(&trace, &geodesic, &cfg).unwrap()
    };
    let at_goal = run(g);
    assert!(at_goal.success && at_goal.ne_m < 0.01, "{at_goal:?}");
    assert!((at_goal.d0_m - f64::from(ep.geodesic_distance_m.unwrap())).abs() < 1e-6);
    assert!(at_goal.ndtw > 0.95, "the reference itself: {}", at_goal.ndtw);
    let under = run(below);
    assert!(!under.success && under.spl == 0.0 && under.sdtw == 0.0, "{under:?}");
    assert!((under.ne_m - f64::from(d_below)).abs() < 1e-6);
    // nDTW is 3-D: the jump straight down costs its 2.7 m in the DTW sum
    assert!(under.ndtw < at_goal.ndtw);
    // the planar field of the ground floor would call the same point a success
    let planar = DistanceField::from_goal(&ctx.grid, [g[0], g[1]]).unwrap();
    assert!(planar.distance_m([g[0], g[1]]).unwrap() < 0.01);
}

#[test]
fn shortest_path_oracle_crosses_floors_in_the_evaluator() {
    let set = cross_floor_episodes(8);
    let ev = Evaluator::new(EvalConfig {
        house: two_storey(),
        grounding_diagnostics: false,
        ..EvalConfig::default()
    })
    .unwrap();
    let report = ev.run(&set, &BuiltinPolicy::ShortestPath, None).unwrap();
    println!("{}", report.summary.table("shortest-path, cross-floor"));
    for (r, ep) in report.records.iter().zip(&set.episodes) {
        let end = *r.positions_m.last().unwrap();
        assert!(
            r.metrics.success,
            "episode {}: {:?} ends at {end:?}",
            ep.episode_id, r.metrics
        );
        assert!(
            (end[2] - ep.goal_position_m[2]).abs() < 1e-4,
            "episode {} ends at height {} (goal {})",
            ep.episode_id,
            end[2],
            ep.goal_position_m[2]
        );
        assert!((r.metrics.d0_m - f64::from(ep.geodesic_distance_m.unwrap())).abs() < 1e-4);
        // the feet went through the flight: heights strictly between the floors
        assert!(r.positions_m.iter().any(|p| p[2] > 0.5 && p[2] < 2.0));
        assert!(r.metrics.spl > 0.7, "SPL {}", r.metrics.spl);
    }
}

#[test]
fn two_storey_episodes_on_a_one_storey_evaluator_are_a_named_error() {
    let set = cross_floor_episodes(1);
    let ev = Evaluator::new(EvalConfig {
        grounding_diagnostics: false,
        ..EvalConfig::default()
    })
    .unwrap();
    let e = ev
        .run(&set, &BuiltinPolicy::ShortestPath, None)
        .unwrap_err()
        .to_string();
    // the file records 2 storeys; without that record, the start/goal heights give it away
    assert!(e.contains("has 2 storey(s)") && e.contains("--storeys 2"), "{e}");
    let mut old = set.clone();
    old.episodes.iter_mut().for_each(|ep| ep.house_storeys = None);
    let e = ev
        .run(&old, &BuiltinPolicy::ShortestPath, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("one storey") && e.contains("--storeys 2"), "{e}");
}

#[test]
fn pixel_oracle_climbs_to_the_upper_floor_through_the_executor() {
    // The full grounded loop on episodes that start and end on different floors: the pixel
    // oracle's protocol text is parsed, its pixel goals (on treads, landings, the upper floor)
    // are lifted by the executor's elevation map, and the physics climbs the stairs. Descending
    // is not asserted here (docs/storeys.md, "Limits"): the rig's 15° pitch never shows the
    // treads of a flight going down, so the oracle finds no floor pixel to aim at; see
    // `pixel_oracle_goes_both_ways_with_a_rig_that_sees_down`.
    let report = pixel_oracle_cross_floor(None);
    let set = cross_floor_episodes(8);
    let (mut up, mut up_ok) = (0, 0);
    for (r, ep) in report.records.iter().zip(&set.episodes) {
        if ep.goal_position_m[2] > ep.start_position_m[2] {
            up += 1;
            up_ok += r.metrics.success as u32;
        }
    }
    assert!(up >= 4, "only {up} upward episodes among 8");
    assert!(up_ok + 1 >= up, "{up_ok} of {up} upward cross-floor episodes succeeded");
}

/// The pixel oracle through `Evaluator::run_decisions` on 8 cross-floor episodes, the
/// groundingvln rig pitched `pitch_down_rad` (default 15°); every reply parses and every success
/// ends on the goal's floor after walking the flight.
fn pixel_oracle_cross_floor(pitch_down_rad: Option<f32>) -> EvalReport {
    let set = cross_floor_episodes(8);
    let ev = Evaluator::new(EvalConfig {
        house: two_storey(),
        rig_pitch_down_rad: pitch_down_rad,
        grounding_diagnostics: true,
        ..EvalConfig::default()
    })
    .unwrap();
    let report = ev
        .run_decisions(&set, &crate::policy::PixelOracleFactory::default(), None)
        .unwrap();
    println!(
        "{}",
        report
            .summary
            .table(&format!("pixel-oracle, cross-floor, pitch {pitch_down_rad:?}"))
    );
    for (r, ep) in report.records.iter().zip(&set.episodes) {
        let (start, goal) = (ep.start_position_m[2], ep.goal_position_m[2]);
        assert!(
            (start - goal).abs() > 1.0,
            "episode {} does not cross floors",
            ep.episode_id
        );
        let end = *r.positions_m.last().unwrap();
        println!(
            "episode {}: {start} m -> {goal} m, ends at {end:?}, success {}, {} decisions",
            ep.episode_id, r.metrics.success, r.metrics.decisions
        );
        assert_eq!(r.invalid_decisions, 0, "the oracle's text always parses");
        if r.metrics.success {
            assert!(
                (end[2] - goal).abs() < 0.3,
                "episode {}: success at height {}",
                ep.episode_id,
                end[2]
            );
            assert!(r.positions_m.iter().any(|p| p[2] > 0.5 && p[2] < 2.0));
        }
    }
    report
}

#[test]
fn pixel_oracle_goes_both_ways_with_a_rig_that_sees_down() {
    // Pitched 35° the view's lower edge is 60° down, steeper than the flight's 36°: the treads
    // of a flight going down are in view and the oracle walks down them as it walks up.
    let report = pixel_oracle_cross_floor(Some(35f32.to_radians()));
    let set = cross_floor_episodes(8);
    let (mut down, mut down_ok, mut ok) = (0, 0, 0);
    for (r, ep) in report.records.iter().zip(&set.episodes) {
        ok += r.metrics.success as u32;
        if ep.goal_position_m[2] < ep.start_position_m[2] {
            down += 1;
            down_ok += r.metrics.success as u32;
        }
    }
    assert!(down >= 2, "only {down} downward episodes among 8");
    assert_eq!(down_ok, down, "{down_ok} of {down} downward episodes succeeded");
    assert!(ok >= 7, "{ok} of 8 cross-floor episodes succeeded");
}

#[test]
fn a_pitch_for_a_rig_other_than_groundingvln_is_an_error() {
    let e = EvalConfig {
        rig: "r2r_ce".into(),
        rig_pitch_down_rad: Some(0.3),
        ..EvalConfig::default()
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("rig_pitch_down_rad") && e.contains("r2r_ce"), "{e}");
}
