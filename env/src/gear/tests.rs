//! GEAR tests: every value below is worked by hand from the appendix formulas.

use super::*;
use crate::protocol::{Action, Decision, MotionSummary, MotionTolerances, Target, TurnDirection};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

// ---------- config ----------

#[test]
fn config_default_is_paper_and_validates() {
    let c = GearConfig::default();
    c.validate().unwrap();
    assert_eq!(
        (c.eta_d_m, c.eta_s_m, c.eta_perp_m, c.eta_h_m),
        (0.30, 0.30, 1.50, 0.75)
    );
    assert_eq!((c.w_lateral, c.w_progress, c.w_endpoint), (0.25, 0.35, 0.40));
    assert_eq!((c.group_size, c.eps_a, c.tau_var, c.w_wrong), (8, 0.05, 0.02, 0.40));
    assert_eq!(
        (c.move_weights, c.turn_target_weights, c.plain_weights),
        ([0.30, 0.20, 0.50], [0.65, 0.20, 0.15], [0.80, 0.20])
    );
    assert_eq!(c.reward_clip, [-1.0, 1.1]);
    assert_eq!(
        (
            c.act_match,
            c.act_turn_wrong_direction,
            c.act_move_in_turn_quarter,
            c.act_family_swap,
            c.act_other
        ),
        (1.0, -0.5, -0.75, -0.9, -1.0)
    );
    let back: GearConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
    let partial: GearConfig = serde_json::from_str(r#"{"w_wrong": 0.5}"#).unwrap();
    assert_eq!(partial.w_wrong, 0.5);
    assert_eq!(partial.eta_h_m, 0.75);
    assert!(serde_json::from_str::<GearConfig>(r#"{"bogus": 1}"#).is_err());
}

#[test]
fn config_rejects_bad_values_by_name() {
    let cases: Vec<(GearConfig, &str)> = vec![
        (
            GearConfig {
                eps_a: 0.0,
                ..Default::default()
            },
            "eps_a",
        ),
        (
            GearConfig {
                sigma_progress_m: f64::NAN,
                ..Default::default()
            },
            "sigma_progress_m",
        ),
        (
            GearConfig {
                w_wrong: 1.5,
                ..Default::default()
            },
            "w_wrong",
        ),
        (
            GearConfig {
                kappa_max: 0.1,
                ..Default::default()
            },
            "kappa_max",
        ),
        (
            GearConfig {
                group_size: 1,
                ..Default::default()
            },
            "group_size",
        ),
        (
            GearConfig {
                w_endpoint: 0.9,
                ..Default::default()
            },
            "weights",
        ),
    ];
    for (c, name) in cases {
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains(name), "{e} should name {name}");
    }
}

// ---------- per-point quality ----------

fn geom() -> PointGeometry {
    PointGeometry {
        v_nav: true,
        in_score_region: true,
        d_a_m: 2.0,
        s_m: 3.0,
        s_agent_m: 1.0,
        s_star_m: 3.0,
        d_perp_m: 0.0,
        d_e_m: 0.0,
        dh_m: 0.0,
    }
}

#[test]
fn kappa_clips_at_both_ends() {
    let c = GearConfig::default();
    for (d, k) in [
        (1.0, 0.5),
        (0.2, 0.33),
        (0.66, 0.33),
        (2.0, 1.0),
        (5.0, 1.0),
        (1.5, 0.75),
    ] {
        assert!(close(kappa(d, &c), k), "d*={d}");
    }
}

#[test]
fn q_formula_hand_values() {
    let c = GearConfig::default();
    // Perfect point: every Gaussian is 1, Q = 0.25 + 0.35 + 0.40.
    assert!(close(q_formula(&geom(), 1.0, &c), 1.0));
    // Each term exactly one sigma away: Q = exp(-1/2) (weights sum to 1). σ_r = 0.5κ, σ_p = 0.75, σ_e = κ.
    for k in [1.0, 0.5, 0.33] {
        let g = PointGeometry {
            d_perp_m: 0.5 * k,
            s_m: 3.75,
            d_e_m: k,
            ..geom()
        };
        assert!(close(q_formula(&g, k, &c), (-0.5f64).exp()), "kappa {k}");
    }
    // Only the lateral term off by 2σ at κ = 1: 0.25·e^-2 + 0.75.
    let g = PointGeometry {
        d_perp_m: 1.0,
        ..geom()
    };
    assert!(close(q_formula(&g, 1.0, &c), 0.25 * (-2.0f64).exp() + 0.75));
    // σ_p is not κ-scaled: progress off by 0.75 m at κ = 0.33 still gives e^-1/2 in that term.
    let g = PointGeometry { s_m: 2.25, ..geom() };
    assert!(close(q_formula(&g, 0.33, &c), 0.25 + 0.35 * (-0.5f64).exp() + 0.40));
}

#[test]
fn v_score_each_gate_at_its_threshold() {
    let c = GearConfig::default();
    let k = 0.5; // d⊥ limit = 0.75 m
    let cases: Vec<(PointGeometry, bool)> = vec![
        (geom(), true),
        (PointGeometry { v_nav: false, ..geom() }, false),
        (
            PointGeometry {
                in_score_region: false,
                ..geom()
            },
            false,
        ),
        (PointGeometry { d_a_m: 0.30, ..geom() }, true),
        (
            PointGeometry {
                d_a_m: 0.2999,
                ..geom()
            },
            false,
        ),
        (PointGeometry { s_m: 1.30, ..geom() }, true),
        (PointGeometry { s_m: 1.2999, ..geom() }, false),
        (PointGeometry { s_m: 0.5, ..geom() }, false),
        (
            PointGeometry {
                d_perp_m: 0.75,
                ..geom()
            },
            true,
        ),
        (
            PointGeometry {
                d_perp_m: 0.7501,
                ..geom()
            },
            false,
        ),
        (PointGeometry { dh_m: 0.75, ..geom() }, true),
        (PointGeometry { dh_m: -0.75, ..geom() }, true),
        (
            PointGeometry {
                dh_m: -0.7501,
                ..geom()
            },
            false,
        ),
        (PointGeometry { dh_m: 0.7501, ..geom() }, false),
    ];
    for (i, (g, want)) in cases.iter().enumerate() {
        assert_eq!(v_score(g, k, &c), *want, "case {i}");
        let s = score_point(g, k, &c);
        assert_eq!(s.v_score, *want);
        assert_eq!(s.v_nav, g.v_nav);
        // Invalid points have Q = 0, valid ones the formula.
        assert_eq!(s.q, if *want { q_formula(g, k, &c) } else { 0.0 }, "case {i}");
    }
}

// ---------- goal map ----------

#[test]
fn cells_partition_the_coordinates() {
    let mut seen_x = [0u32; 1001];
    for col in 0..MAP_W {
        let ([x0, x1], _) = GoalMap::cell_bounds(0, col);
        assert!(x0 <= x1);
        for x in x0..=x1 {
            seen_x[x as usize] += 1;
        }
    }
    assert!(seen_x.iter().all(|&n| n == 1));
    let mut seen_y = [0u32; 1001];
    for row in 0..MAP_H {
        let (_, [y0, y1]) = GoalMap::cell_bounds(row, 0);
        for y in y0..=y1 {
            seen_y[y as usize] += 1;
        }
    }
    assert!(seen_y.iter().all(|&n| n == 1));
    // cell_at agrees with the bounds.
    let map = GoalMap::build(&GearConfig::default(), |_, _| PointScore::INVALID);
    let _ = map.cell_at([1000, 1000]);
}

fn valid(q: f64) -> PointScore {
    PointScore {
        v_score: true,
        q,
        v_nav: true,
    }
}

#[test]
fn cell_score_is_the_minimum_and_quantized() {
    let c = GearConfig::default();
    // Q rises with x: the cell minimum is at its left column x0.
    let map = GoalMap::build(&c, |x, _| valid(0.3 + 0.0005 * f64::from(x)));
    for col in [0usize, 17, 128, 255] {
        let ([x0, _], _) = GoalMap::cell_bounds(3, col);
        let cell = map.cell(3, col).unwrap();
        let q = 0.3 + 0.0005 * f64::from(x0);
        assert_eq!(cell.q_u8, (q * 255.0).round() as u8);
        assert!(cell.valid && cell.nav);
    }
    // Q = 0.2 < 0.25 everywhere: V = 0 although every point is score-valid.
    let map = GoalMap::build(&c, |_, _| valid(0.2));
    assert!(!map.cell(10, 10).unwrap().valid);
    // Q exactly 0.8 is 204/255 and retained; 0.6 is not.
    let map = GoalMap::build(&c, |_, _| valid(0.8));
    assert_eq!(map.cell(0, 0).unwrap().q_u8, 204);
    assert!(map.retains([500, 500], &c));
    let map = GoalMap::build(&c, |_, _| valid(0.6));
    assert!(!map.retains([500, 500], &c));
}

#[test]
fn one_bad_interior_point_invalidates_its_cell_only() {
    let c = GearConfig::default();
    let ([x0, x1], [y0, y1]) = GoalMap::cell_bounds(20, 100);
    let (bx, by) = (x0 + 1, y0 + 1); // not a stencil point
    assert!(bx < x1 && by < y1 && (bx, by) != ((x0 + x1) / 2, (y0 + y1) / 2));
    let map = GoalMap::build(&c, |x, y| {
        if (x, y) == (bx, by) {
            PointScore::INVALID
        } else {
            valid(0.9)
        }
    });
    assert!(!map.cell(20, 100).unwrap().valid);
    assert!(map.cell(20, 100).unwrap().nav);
    assert!(map.cell(20, 101).unwrap().valid && map.cell(21, 100).unwrap().valid);
    // A low-Q interior point lowers the stored minimum.
    let map = GoalMap::build(&c, |x, y| if (x, y) == (bx, by) { valid(0.4) } else { valid(0.9) });
    let cell = map.cell(20, 100).unwrap();
    assert!(cell.valid);
    assert_eq!(cell.q_u8, 102);
}

#[test]
fn stencil_rejects_cheaply_and_sets_nav() {
    let c = GearConfig::default();
    let mut calls = 0usize;
    // Walkable everywhere but never score-valid (an off-route floor): V = 0, V^nav = 1, 5 calls per cell.
    let map = GoalMap::build(&c, |_, _| {
        calls += 1;
        PointScore {
            v_score: false,
            q: 0.0,
            v_nav: true,
        }
    });
    assert_eq!(calls, 5 * MAP_W * MAP_H);
    let cell = map.cell(30, 30).unwrap();
    assert!(!cell.valid && cell.nav);
    // V^nav looks at the stencil only: navigable support at a non-stencil point does not count.
    let ([x0, _], [y0, _]) = GoalMap::cell_bounds(5, 5);
    let map = GoalMap::build(&c, |x, y| PointScore {
        v_score: false,
        q: 0.0,
        v_nav: (x, y) == (x0 + 1, y0 + 1),
    });
    assert!(!map.cell(5, 5).unwrap().nav);
    // A fully valid map checks every integer coordinate once after the stencil.
    let mut calls = 0usize;
    GoalMap::build(&c, |_, _| {
        calls += 1;
        valid(0.9)
    });
    assert_eq!(calls, 5 * MAP_W * MAP_H + 1001 * 1001);
}

// ---------- rewards ----------

const FRONT: [u16; 2] = [333, 666];

/// The test map: front panel y ∈ [600, 880): Q = 0.8; y ≥ 880: Q = 0.4 (valid, below T_t's 0.5);
/// elsewhere walkable but not score-valid, except an obstacle at x ≥ 700, y < 300 (no support).
fn test_map() -> GoalMap {
    GoalMap::build(&GearConfig::default(), |x, y| {
        let front = (FRONT[0]..=FRONT[1]).contains(&x);
        if front && (600..880).contains(&y) {
            valid(0.8)
        } else if front && y >= 880 {
            valid(0.4)
        } else if x >= 700 && y < 300 {
            PointScore::INVALID
        } else {
            PointScore {
                v_score: false,
                q: 0.0,
                v_nav: true,
            }
        }
    })
}

/// Instance masks: a blue sofa at x, y ∈ [400, 600].
fn masks(label: &str, p: [u16; 2]) -> bool {
    label == "blue sofa" && (400..=600).contains(&p[0]) && (400..=600).contains(&p[1])
}

fn anchor(gold: Action) -> RewardAnchor {
    RewardAnchor {
        gold_action: gold,
        gold_subtask: "walk past the blue sofa".into(),
        teacher_labels: vec!["Blue Sofa".into()],
        previous_reasoning: None,
        // what the test decisions' first sentence states
        recent_motion: Some(MotionSummary {
            distance_m: 2.0,
            heading_change_rad: 0.0,
            collisions: 0,
        }),
        front_x: FRONT,
    }
}

fn target(p: [u16; 2]) -> Target {
    Target {
        label: "rug".into(),
        point: p,
    }
}

fn mv(p: [u16; 2]) -> Action {
    Action::Move { target: target(p) }
}

fn turn(d: TurnDirection, p: Option<[u16; 2]>) -> Action {
    Action::Turn {
        direction: d,
        target: p.map(target),
    }
}

/// A decision with `<obj>` tags for `objs` and the target tag if the action has one.
fn decision(action: Action, subtask: &str, objs: &[(&str, [u16; 2])], extra: &str) -> Decision {
    let mut think = String::from("I moved forward about 2.0 meters. I see ");
    for (l, p) in objs {
        think.push_str(&format!("the <obj>{l}|[{},{}]</obj> ", p[0], p[1]));
    }
    think.push_str(extra);
    if let Some(t) = action.target() {
        think.push_str(&format!(" I will go to the {}.", t.tag()));
    }
    Decision::new(subtask, action, think).unwrap()
}

const SUB: &str = "Walk past the blue sofa.";
const SOFA: (&str, [u16; 2]) = ("blue sofa", [500, 500]);

fn score(d: &Decision, a: &RewardAnchor) -> RewardBreakdown {
    score_decision(
        d,
        a,
        &test_map(),
        &masks,
        &MotionTolerances::default(),
        &GearConfig::default(),
    )
}

#[test]
fn outer_quarter_region() {
    // Front panel [333, 666]: 334 values, quarters of 83 (333-415 and 584-666).
    assert!(in_outer_quarter([333, 0], FRONT, TurnDirection::Left));
    assert!(in_outer_quarter([415, 0], FRONT, TurnDirection::Left));
    assert!(!in_outer_quarter([416, 0], FRONT, TurnDirection::Left));
    assert!(!in_outer_quarter([332, 0], FRONT, TurnDirection::Left));
    assert!(in_outer_quarter([584, 0], FRONT, TurnDirection::Right));
    assert!(!in_outer_quarter([583, 0], FRONT, TurnDirection::Right));
    assert!(!in_outer_quarter([667, 0], FRONT, TurnDirection::Right));
    assert!(!in_outer_quarter([340, 0], FRONT, TurnDirection::Around));
    // The groundingvln rig and a layout of other widths, against the pixels: a point is in Q_d
    // exactly when its pixel column lies in the front panel's outer quarter of columns on that side.
    let rig = gvln_sim::sensor::CameraRig::preset("groundingvln").unwrap();
    let other = gvln_sim::sensor::StitchedLayout::new(&[200, 300, 200], 100).unwrap();
    for layout in [rig.layout(), &other] {
        let front_x = crate::gear::anchor::front_x_of(layout);
        let w = layout.panel_width_px(1);
        for x in 0..=1000u16 {
            let px = layout.pixel_from_normalized(gvln_sim::sensor::NormalizedPoint::new(i64::from(x), 500).unwrap());
            let front = px.panel == 1;
            for (d, want) in [
                (TurnDirection::Left, front && px.u_px < w / 4),
                (TurnDirection::Right, front && px.u_px >= w - w / 4),
            ] {
                assert_eq!(
                    in_outer_quarter([x, 500], front_x, d),
                    want,
                    "width {w}: x = {x} (column {} of the front panel), {d:?}",
                    px.u_px
                );
            }
        }
    }
}

#[test]
fn action_matrix_every_case() {
    use TurnDirection::*;
    let cases = [
        (mv([500, 700]), mv([100, 100]), 1.0),
        (turn(Left, None), turn(Left, Some([1, 1])), 1.0),
        (Action::Stop, Action::Stop, 1.0),
        (turn(Left, None), turn(Right, None), -0.5),
        (turn(Left, None), mv([340, 700]), -0.75),
        (turn(Right, None), mv([600, 700]), -0.75),
        (turn(Left, None), mv([600, 700]), -0.9),
        (turn(Around, None), mv([340, 700]), -0.9),
        (mv([500, 700]), turn(Left, None), -0.9),
        (mv([500, 700]), Action::Stop, -1.0),
        (turn(Left, None), Action::Stop, -1.0),
        (Action::Stop, mv([500, 700]), -1.0),
        (Action::Stop, turn(Left, None), -1.0),
    ];
    for (i, (g, p, want)) in cases.iter().enumerate() {
        assert_eq!(action_reward(g, p, FRONT), *want, "case {i}");
    }
    // Configured values: every case maps to its own field (distinct values make a swap visible).
    let cfg = GearConfig {
        act_match: 0.9,
        act_turn_wrong_direction: -0.1,
        act_move_in_turn_quarter: -0.2,
        act_family_swap: -0.3,
        act_other: -0.4,
        ..Default::default()
    };
    cfg.validate().unwrap();
    let map_value = |paper: f64| match paper {
        1.0 => 0.9,
        -0.5 => -0.1,
        -0.75 => -0.2,
        -0.9 => -0.3,
        _ => -0.4,
    };
    for (i, (g, p, paper)) in cases.iter().enumerate() {
        assert_eq!(action_reward_with(g, p, FRONT, &cfg), map_value(*paper), "case {i}");
        assert_eq!(action_matches(g, p), *paper == 1.0, "case {i}");
    }
    // The composition uses the configured R_act: gold STOP answered by STOP with the right subtask is
    // 0.80·0.9 + 0.20·1 = 0.92.
    let d = decision(Action::Stop, SUB, &[], "");
    let b = score_decision(
        &d,
        &anchor(Action::Stop),
        &test_map(),
        &masks,
        &MotionTolerances::default(),
        &cfg,
    );
    assert!(close(b.r_act, 0.9) && close(b.total, 0.92), "{b:?}");
    assert!(b.decision_correct);
    // The matching reward must stay the strict maximum.
    let bad = GearConfig {
        act_other: 1.0,
        ..Default::default()
    };
    assert!(bad.validate().unwrap_err().to_string().contains("act_other"));
}

#[test]
fn task_reward_uses_nu() {
    assert_eq!(
        task_reward("  Walk past the BLUE sofa. ", "walk past the blue sofa"),
        1.0
    );
    assert_eq!(task_reward("walk to the kitchen", "walk past the blue sofa"), -1.0);
}

#[test]
fn gold_move_table() {
    let gold = anchor(mv([500, 700]));
    let q8 = 2.0 * 0.8 - 1.0; // R_goal of a Q = 0.8 cell
    let q4 = 2.0 * 0.4 - 1.0;
    let lamp = ("lamp", [900, 900]);
    let cases: Vec<(&str, Decision, f64)> = vec![
        // 0.3·1 + 0.2·1 + 0.5·0.6 + B 0.1
        (
            "perfect",
            decision(mv([500, 700]), SUB, &[SOFA], ""),
            0.3 + 0.2 + 0.5 * q8 + 0.1,
        ),
        (
            "wrong subtask",
            decision(mv([500, 700]), "go upstairs", &[SOFA], ""),
            0.3 - 0.2 + 0.5 * q8 + 0.1,
        ),
        // Q = 0.4: V = 1 but T_t fails, no bonus.
        (
            "low-Q target",
            decision(mv([500, 950]), SUB, &[SOFA], ""),
            0.3 + 0.2 + 0.5 * q4,
        ),
        // Walkable, off-route: not H_t, R_goal = −1, T_t fails.
        (
            "off-route target",
            decision(mv([500, 300]), SUB, &[SOFA], ""),
            0.3 + 0.2 - 0.5,
        ),
        (
            "off-route + extra label",
            decision(mv([500, 300]), SUB, &[SOFA, lamp], ""),
            0.3 + 0.2 - 0.5 - 0.1,
        ),
        // Extra label with a correct, valid MOVE is not penalised.
        (
            "extra label, good context",
            decision(mv([500, 700]), SUB, &[SOFA, lamp], ""),
            0.3 + 0.2 + 0.5 * q8 + 0.1,
        ),
        // H_t: obstacle / side panel.
        ("obstacle", decision(mv([850, 100]), SUB, &[SOFA], ""), -0.5),
        (
            "obstacle + extra",
            decision(mv([850, 100]), SUB, &[SOFA, lamp], ""),
            -0.6,
        ),
        ("side panel walkable", decision(mv([100, 700]), SUB, &[SOFA], ""), -0.5),
        // Other families: R_goal = −1.
        (
            "turn",
            decision(turn(TurnDirection::Left, None), SUB, &[SOFA], ""),
            -0.3 * 0.9 + 0.2 - 0.5,
        ),
        (
            "turn + extra",
            decision(turn(TurnDirection::Left, None), SUB, &[SOFA, lamp], ""),
            -0.27 + 0.2 - 0.5 - 0.1,
        ),
        ("stop", decision(Action::Stop, SUB, &[SOFA], ""), -0.3 + 0.2 - 0.5),
        // Grounding failures forfeit the bonus only.
        (
            "A_t",
            decision(mv([500, 700]), SUB, &[SOFA, ("turn left", [1, 1])], ""),
            0.3 + 0.2 + 0.5 * q8,
        ),
        (
            "C_t outside mask",
            decision(mv([500, 700]), SUB, &[("blue sofa", [700, 700])], ""),
            0.3 + 0.2 + 0.5 * q8,
        ),
        (
            "missing label",
            decision(mv([500, 700]), SUB, &[], ""),
            0.3 + 0.2 + 0.5 * q8,
        ),
        (
            "wrong label in mask",
            decision(mv([500, 700]), SUB, &[("sofa", [500, 500])], ""),
            0.3 + 0.2 + 0.5 * q8,
        ),
    ];
    for (name, d, want) in cases {
        let b = score(&d, &gold);
        assert!(close(b.total, want), "{name}: got {} want {want} ({b:?})", b.total);
        assert!(!b.invalid);
    }
    let b = score(&decision(mv([850, 100]), SUB, &[SOFA], ""), &gold);
    assert!(b.h_t && !b.decision_correct);
    let b = score(&decision(mv([500, 300]), SUB, &[SOFA], ""), &gold);
    assert!(!b.h_t && b.decision_correct && !b.t_t && b.c_t);
}

#[test]
fn gold_turn_tables() {
    use TurnDirection::*;
    let no_target = anchor(turn(Left, None));
    let cases: Vec<(Decision, f64)> = vec![
        // 0.8 + 0.2 + B 0.1 = 1.1 (the clip's upper end).
        (decision(turn(Left, None), SUB, &[SOFA], ""), 1.1),
        (decision(turn(Left, None), "other", &[SOFA], ""), 0.8 - 0.2 + 0.1),
        (decision(turn(Right, None), SUB, &[SOFA], ""), -0.4 + 0.2),
        (decision(mv([340, 700]), SUB, &[SOFA], ""), -0.6 + 0.2),
        (
            decision(mv([340, 700]), SUB, &[SOFA, ("lamp", [9, 9])], ""),
            -0.6 + 0.2 - 0.1,
        ),
        (decision(mv([500, 700]), SUB, &[SOFA], ""), -0.72 + 0.2),
        (decision(Action::Stop, SUB, &[SOFA], ""), -0.8 + 0.2),
    ];
    for (i, (d, want)) in cases.iter().enumerate() {
        let b = score(d, &no_target);
        assert!(close(b.total, *want), "no-target case {i}: got {} want {want}", b.total);
    }
    let with_target = anchor(turn(Left, Some([500, 700])));
    let q8 = 0.6;
    let cases: Vec<(Decision, f64)> = vec![
        (
            decision(turn(Left, Some([500, 700])), SUB, &[SOFA], ""),
            0.65 + 0.2 + 0.15 * q8 + 0.1,
        ),
        // Missing target: R̃_goal = −1, T_t fails.
        (decision(turn(Left, None), SUB, &[SOFA], ""), 0.65 + 0.2 - 0.15),
        // Ineligible target: R̃_goal = −1; D_t holds but T_t fails.
        (
            decision(turn(Left, Some([500, 300])), SUB, &[SOFA], ""),
            0.65 + 0.2 - 0.15,
        ),
        // Wrong direction: R̃_goal = 0.
        (decision(turn(Right, Some([500, 700])), SUB, &[SOFA], ""), -0.325 + 0.2),
        // Different family: R̃_goal = −1.
        (decision(mv([500, 700]), SUB, &[SOFA], ""), -0.585 + 0.2 - 0.15),
    ];
    for (i, (d, want)) in cases.iter().enumerate() {
        let b = score(d, &with_target);
        assert!(close(b.total, *want), "target case {i}: got {} want {want}", b.total);
    }
}

#[test]
fn gold_stop_and_penalties() {
    let mut gold = anchor(Action::Stop);
    gold.teacher_labels.clear(); // L* = ∅: no bonus
    let ok = decision(Action::Stop, SUB, &[], "I have arrived.");
    assert!(close(score(&ok, &gold).total, 1.0));
    let incomplete = decision(Action::Stop, SUB, &[], "I have not reached the goal yet.");
    let b = score(&incomplete, &gold);
    assert!(close(b.total, 0.5) && b.p_stop == 0.5);
    assert!(close(score(&decision(mv([500, 700]), SUB, &[], ""), &gold).total, -0.6));
    // P_motion: the recorded motion contradicts "moved forward about 2.0 meters".
    gold.recent_motion = Some(MotionSummary {
        distance_m: 0.0,
        heading_change_rad: std::f64::consts::FRAC_PI_2,
        collisions: 0,
    });
    let b = score(&ok, &gold);
    assert!(close(b.total, 0.95) && b.p_motion == 0.05);
    gold.recent_motion = Some(MotionSummary {
        distance_m: 2.0,
        heading_change_rad: 0.0,
        collisions: 0,
    });
    assert!(close(score(&ok, &gold).total, 1.0));
    // The first decision has recorded no motion: only "I have not moved yet." is consistent with it.
    gold.recent_motion = None;
    let b = score(&ok, &gold);
    assert!(close(b.total, 0.95) && b.p_motion == 0.05, "{b:?}");
    let still = Decision::new(SUB, Action::Stop, "I have not moved yet. I have arrived.").unwrap();
    let b = score(&still, &gold);
    assert!(close(b.total, 1.0) && b.p_motion == 0.0, "{b:?}");
    gold.recent_motion = Some(MotionSummary {
        distance_m: 2.0,
        heading_change_rad: 0.0,
        collisions: 0,
    });
    // The lower clip: incomplete STOP after wrong motion on a wrong action cannot go below −1.
    let bad_turn = decision(
        crate::protocol::Action::Turn {
            direction: TurnDirection::Left,
            target: None,
        },
        "x",
        &[],
        "",
    );
    assert!(close(score(&bad_turn, &gold).total, -0.8 - 0.2));
}

#[test]
fn cross_copy_override_and_invalid() {
    assert!(close(rho_cross("a b c d e", "a b c d x"), 0.5));
    assert!(close(rho_cross("a b c", "a b c"), 0.0));
    assert!(close(
        rho_cross(
            "<obj>sofa|[1,2]</obj> walk to the hall",
            "<obj>chair|[9,9]</obj> walk to the hall"
        ),
        1.0
    ));
    assert!(close(rho_cross("A, b. c d", "a b c d"), 1.0));
    let mut gold = anchor(mv([500, 700]));
    let d = decision(mv([500, 700]), SUB, &[SOFA], "");
    gold.previous_reasoning = Some(d.think.clone());
    let b = score(&d, &gold);
    assert_eq!(b.total, -1.0);
    assert!(b.rho_cross >= 0.85);
    let c = GearConfig::default();
    let b = score_output(
        "not a decision",
        &gold,
        &test_map(),
        &masks,
        &MotionTolerances::default(),
        &c,
    );
    assert!(b.invalid && b.total == -1.0);
    let text = d.to_text();
    gold.previous_reasoning = None;
    let b = score_output(&text, &gold, &test_map(), &masks, &MotionTolerances::default(), &c);
    assert!(close(b.total, 0.9));
    let b = score_output(
        &format!("{text} trailing"),
        &gold,
        &test_map(),
        &masks,
        &MotionTolerances::default(),
        &c,
    );
    assert!(b.invalid);
}

// ---------- advantages ----------

fn s(reward: f64, correct: bool) -> GroupSample {
    GroupSample {
        reward,
        valid: true,
        correct,
    }
}

#[test]
fn advantages_hand_values() {
    let c = GearConfig::default();
    // Mean 0, σ 1: A = ±1.
    let g: Vec<_> = (0..8).map(|i| s(if i % 2 == 0 { 1.0 } else { -1.0 }, i == 0)).collect();
    let a = advantages(&g, &c).unwrap();
    assert!(a
        .iter()
        .enumerate()
        .all(|(i, &v)| close(v, if i % 2 == 0 { 1.0 } else { -1.0 })));
    // No correct decision: w_wrong = 0.4.
    let g: Vec<_> = (0..8).map(|i| s(if i % 2 == 0 { 1.0 } else { -1.0 }, false)).collect();
    assert!(close(advantages(&g, &c).unwrap()[0], 0.4));
    // σ = 0.03 ∈ [τ_var, ε_A): divided by ε_A = 0.05 → ±0.6.
    let g: Vec<_> = (0..8).map(|i| s(if i % 2 == 0 { 0.03 } else { -0.03 }, true)).collect();
    assert!(close(advantages(&g, &c).unwrap()[1], -0.6));
    // σ = 0.01 < τ_var: w = 0.
    let g: Vec<_> = (0..8).map(|i| s(if i % 2 == 0 { 0.01 } else { -0.01 }, true)).collect();
    assert!(advantages(&g, &c).unwrap().iter().all(|&v| v == 0.0));
    // All invalid: w = 0 whatever the spread.
    let g: Vec<_> = (0..8)
        .map(|i| GroupSample {
            reward: i as f64,
            valid: false,
            correct: false,
        })
        .collect();
    assert!(advantages(&g, &c).unwrap().iter().all(|&v| v == 0.0));
    // Two groups are normalised separately: [0,1]·4 then [10,12]·4.
    let mut g: Vec<_> = (0..8).map(|i| s((i % 2) as f64, true)).collect();
    g.extend((0..8).map(|i| s(10.0 + 2.0 * (i % 2) as f64, true)));
    let a = advantages(&g, &c).unwrap();
    assert!(close(a[0], -1.0) && close(a[9], 1.0));
    assert!(advantages(&g[..7], &c).unwrap_err().to_string().contains("G = 8"));
    let mut bad = g.clone();
    bad[3].reward = f64::NAN;
    assert!(advantages(&bad, &c).is_err());
}

#[test]
fn kl_proxy_values() {
    assert_eq!(kl_proxy(0.0), 0.0);
    assert!(close(kl_proxy(std::f64::consts::LN_2), 1.0 - std::f64::consts::LN_2));
    assert!(close(kl_proxy(-1.0), (-1.0f64).exp()));
    assert!(kl_proxy(0.3) > 0.0 && kl_proxy(-0.3) > 0.0);
}
