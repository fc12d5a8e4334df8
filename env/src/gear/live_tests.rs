//! GEAR on real rendered anchors: generated val_unseen houses, the groundingvln rig, the pixel oracle's gold.

use gvln_sim::render::{RenderScratch, Renderer};
use gvln_sim::robot::PlanarPose;
use gvln_sim::sensor::{CameraRig, Observation};

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use super::*;
use crate::episode::InstructionStyle;
use crate::executor::{ExecutedMotion, Executor, ExecutorCommand, ExecutorConfig, PoseSource, SimEnv};
use crate::policy::{PixelOracle, PixelOracleConfig};
use crate::protocol::Action;
use crate::protocol::MotionSummary;
use crate::task::{EpisodeGenConfig, EpisodeGenerator, HouseContext, Split};
use gvln_sim::math::Vec3;
use gvln_sim::sensor::DepthNoise;

/// One live anchor and what it was taken from.
pub(super) struct Live {
    /// The anchor (true pose, clean render, oracle gold, geodesic route, recent motion filled from the
    /// executor).
    pub anchor: Anchor,
    /// Index into the returned house contexts.
    pub ctx_index: usize,
    /// The anchor's goal map at the default config and support parameters.
    pub map: GoalMap,
    /// The executed motion since the previous decision (`None` at the first).
    pub motion: Option<ExecutedMotion>,
    /// The true path length and net true yaw change since the previous decision.
    pub true_motion: Option<(f32, f32)>,
}

/// Closed-loop anchors of the first `episodes` val_unseen episodes (seed 0): the pixel oracle's gold is
/// executed by the low-level executor (ground-truth pose, clean depth) for up to `decisions` decisions per
/// episode; every decision whose gold is a MOVE is an anchor. Returns the house contexts too.
pub(super) fn live_anchors(episodes: usize, decisions: usize) -> (Vec<HouseContext>, Vec<Live>) {
    let gen_cfg = EpisodeGenConfig::default();
    let set = EpisodeGenerator::new(gen_cfg.clone())
        .unwrap()
        .generate(Split::ValUnseen, episodes, InstructionStyle::R2r, 0)
        .unwrap();
    let rig = CameraRig::preset("groundingvln").unwrap();
    let mut obs = Observation::for_rig(&rig);
    let mut scratch = RenderScratch::default();
    let (mut side_obs, mut side_scratch) = (Observation::for_rig(&rig), RenderScratch::default());
    let mut ctxs: Vec<HouseContext> = Vec::new();
    let mut out = Vec::new();
    for ep in &set.episodes {
        let seed = ep.house_seed.unwrap();
        let ci = match ctxs.iter().position(|c| c.seed == seed) {
            Some(i) => i,
            None => {
                ctxs.push(HouseContext::build(&gen_cfg.house, &gen_cfg.agent, seed).unwrap());
                ctxs.len() - 1
            }
        };
        let ctx = &mut ctxs[ci];
        let route = geodesic_route_m(&ctx.grid, &ep.reference_path_m);
        let renderer = Renderer::new(&ctx.scene);
        let mut oracle = PixelOracle::new(ep, PixelOracleConfig::default()).unwrap();
        let s = ep.start_position_m;
        ctx.world.set_agent_pose(s[0], s[1], ep.start_heading_rad).unwrap();
        let start = ctx.world.agent_pose();
        let HouseContext { scene, grid, world, .. } = ctx;
        let mut env = SimEnv::new(
            world,
            &renderer,
            &rig,
            &mut obs,
            &mut scratch,
            DepthNoise::None,
            Pcg64Mcg::seed_from_u64(0),
            200,
            s[2],
        )
        .unwrap();
        let exec_cfg = ExecutorConfig {
            pose: PoseSource::Gt,
            ..Default::default()
        };
        let mut exec = Executor::new(exec_cfg, &gen_cfg.agent, &rig, start, 0).unwrap();
        let mut last: Option<ExecutedMotion> = None;
        let mut true_motion = None;
        let mut previous: Option<String> = None;
        for _ in 0..decisions {
            if env.steps_left() == 0 {
                break;
            }
            exec.sync(&env).unwrap();
            let pose = env.true_pose();
            let gold = oracle.gold(pose, env.obs, &rig, scene, grid, last.as_ref()).unwrap();
            if let Action::Move { target } = &gold.action {
                let motion = last.map(MotionSummary::from);
                let anchor = Anchor::from_live(
                    pose,
                    env.obs.clone(),
                    rig.clone(),
                    &route,
                    &gold,
                    previous.clone(),
                    motion,
                )
                .unwrap();
                if !in_front(&anchor, target.point) {
                    // A side-panel gold: also the anchor of the agent turned in place to face it (the oracle
                    // asked again there), which is where the paper's engine would put a MOVE label.
                    let e = anchor.endpoint(target.point).unwrap().unwrap();
                    let yaw = (e.y - pose.y_m).atan2(e.x - pose.x_m);
                    let turned = PlanarPose::new(pose.x_m, pose.y_m, yaw);
                    rig.render(&renderer, &turned.world_from_base(), &mut side_obs, &mut side_scratch)
                        .unwrap();
                    let g2 = oracle.gold(turned, &side_obs, &rig, scene, grid, None).unwrap();
                    if matches!(&g2.action, Action::Move { target } if in_front(&anchor, target.point)) {
                        let a2 =
                            Anchor::from_live(turned, side_obs.clone(), rig.clone(), &route, &g2, None, None).unwrap();
                        out.push(Live {
                            map: a2.goal_map(&GearConfig::default(), &SupportParams::default()).unwrap(),
                            anchor: a2,
                            ctx_index: ci,
                            motion: None,
                            true_motion: None,
                        });
                    }
                }
                out.push(Live {
                    map: anchor
                        .goal_map(&GearConfig::default(), &SupportParams::default())
                        .unwrap(),
                    anchor,
                    ctx_index: ci,
                    motion: last,
                    true_motion,
                });
            }
            let cmd = ExecutorCommand::from_action(&gold.action).unwrap();
            if cmd == ExecutorCommand::Stop {
                break;
            }
            let n0 = env.positions_m.len();
            let m = exec.execute(cmd, &mut env).unwrap();
            let path: f32 = env.positions_m[n0 - 1..]
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum();
            let yaw: f32 = match (m.steps, env.step_log.last()) {
                (0, _) | (_, None) => 0.0,
                (_, Some(s)) => gvln_sim::frames::wrap_angle(s.1.yaw_rad - pose.yaw_rad),
            };
            true_motion = Some((path, yaw));
            if m.steps == 0 && env.steps_left() > 0 {
                env.idle().unwrap();
            }
            previous = Some(gold.think.clone());
            last = Some(m);
        }
    }
    (ctxs, out)
}

#[test]
#[ignore = "diagnostic print-out"]
fn diagnose_live_maps() {
    let cfg = GearConfig::default();
    let sp = SupportParams::default();
    let (_ctxs, lives) = live_anchors(8, 3);
    for (i, l) in lives.iter().enumerate() {
        let a = &l.anchor;
        let gold = a.gold_action.target().unwrap().point;
        let frame = a.frame(&cfg, &sp).unwrap();
        let map = a.goal_map(&cfg, &sp).unwrap();
        let g = a.point_geometry(&frame, gold).unwrap();
        let c = map.cell_at(gold);
        let nav = map.nav_mask().iter().filter(|&&v| v == 1).count();
        println!(
            "#{i} agent {:?} target {:?} gold {gold:?} support {} nav {nav} valid {} gold cell {c:?}",
            frame.agent_m,
            frame.target_m,
            frame.support.len(),
            map.valid_count()
        );
        println!(
            "   geom {g:?} kappa {:.2} s_a {:.2} s* {:.2}",
            frame.kappa, frame.s_agent_m, frame.s_star_m
        );
    }
}

/// The map command's anchor: at the start pose, turning in place as the oracle says until it decides MOVE.
pub(super) fn start_anchor(ep: &crate::episode::Episode, ctx: &mut HouseContext, rig: &CameraRig) -> Option<Anchor> {
    let renderer = Renderer::new(&ctx.scene);
    let mut obs = Observation::for_rig(rig);
    let mut scratch = RenderScratch::default();
    let mut oracle = PixelOracle::new(ep, PixelOracleConfig::default()).unwrap();
    let mut yaw = ep.start_heading_rad;
    for _ in 0..8 {
        let pose = PlanarPose::new(ep.start_position_m[0], ep.start_position_m[1], yaw);
        rig.render(&renderer, &pose.world_from_base(), &mut obs, &mut scratch)
            .unwrap();
        let gold = oracle.gold(pose, &obs, rig, &ctx.scene, &ctx.grid, None).unwrap();
        match &gold.action {
            Action::Move { .. } => {
                return Some(
                    Anchor::from_live(pose, obs.clone(), rig.clone(), &ep.reference_path_m, &gold, None, None).unwrap(),
                )
            }
            Action::Turn { direction, .. } => {
                yaw += match direction {
                    crate::protocol::TurnDirection::Left => std::f32::consts::FRAC_PI_2,
                    crate::protocol::TurnDirection::Right => -std::f32::consts::FRAC_PI_2,
                    crate::protocol::TurnDirection::Around => std::f32::consts::PI,
                }
            }
            Action::Stop => return None,
        }
    }
    None
}

fn print_anchor(i: usize, a: &Anchor) {
    let cfg = GearConfig::default();
    let sp = SupportParams::default();
    let gold = a.gold_action.target().unwrap().point;
    let frame = a.frame(&cfg, &sp).unwrap();
    let map = a.goal_map(&cfg, &sp).unwrap();
    let g = a.point_geometry(&frame, gold).unwrap();
    let c = map.cell_at(gold);
    let nav = map.nav_mask().iter().filter(|&&v| v == 1).count();
    // gate failures over front-panel pixels with depth
    let mut fails = [0usize; 6];
    let mut n = 0;
    for y in (0..=1000u16).step_by(10) {
        for x in (a.front_x()[0]..=a.front_x()[1]).step_by(10) {
            if let Some(g) = a.point_geometry(&frame, [x, y]).unwrap() {
                n += 1;
                fails[0] += usize::from(!g.v_nav);
                fails[1] += usize::from(g.d_a_m < cfg.eta_d_m);
                fails[2] += usize::from(g.s_m - g.s_agent_m < cfg.eta_s_m);
                fails[3] += usize::from(g.d_perp_m > frame.kappa * cfg.eta_perp_m);
                fails[4] += usize::from(g.dh_m.abs() > cfg.eta_h_m);
                fails[5] += usize::from(!g.v_nav && g.dh_m.abs() < 0.05);
            }
        }
    }
    println!(
        "#{i} agent {:?} target {:?} gold {gold:?} support {} nav {nav} valid {} gold cell {c:?}",
        frame.agent_m,
        frame.target_m,
        frame.support.len(),
        map.valid_count()
    );
    println!(
        "   geom {g:?} kappa {:.2} s_a {:.2} s* {:.2}",
        frame.kappa, frame.s_agent_m, frame.s_star_m
    );
    println!("   front samples {n}: fails nav/d_a/ds/dperp/dh/nav-but-flat {fails:?}");
}

#[test]
#[ignore = "diagnostic print-out"]
fn diagnose_start_maps() {
    let gen_cfg = EpisodeGenConfig::default();
    let set = EpisodeGenerator::new(gen_cfg.clone())
        .unwrap()
        .generate(Split::ValUnseen, 8, InstructionStyle::R2r, 0)
        .unwrap();
    let rig = CameraRig::preset("groundingvln").unwrap();
    for (i, ep) in set.episodes.iter().enumerate() {
        let mut ctx = HouseContext::build(&gen_cfg.house, &gen_cfg.agent, ep.house_seed.unwrap()).unwrap();
        match start_anchor(ep, &mut ctx, &rig) {
            Some(a) => print_anchor(i, &a),
            None => println!("#{i}: no MOVE"),
        }
    }
}

#[test]
#[ignore = "diagnostic print-out"]
fn diagnose_gold_cell() {
    let gen_cfg = EpisodeGenConfig::default();
    let set = EpisodeGenerator::new(gen_cfg.clone())
        .unwrap()
        .generate(Split::ValUnseen, 8, InstructionStyle::R2r, 0)
        .unwrap();
    let rig = CameraRig::preset("groundingvln").unwrap();
    let cfg = GearConfig::default();
    let sp = SupportParams::default();
    for i in [5usize, 7] {
        let ep = &set.episodes[i];
        let mut ctx = HouseContext::build(&gen_cfg.house, &gen_cfg.agent, ep.house_seed.unwrap()).unwrap();
        let a = start_anchor(ep, &mut ctx, &rig).unwrap();
        let gold = a.gold_action.target().unwrap().point;
        let frame = a.frame(&cfg, &sp).unwrap();
        let (row, col) = GoalMap::cell_index(gold);
        let ([x0, x1], [y0, y1]) = GoalMap::cell_bounds(row, col);
        println!("#{i} gold {gold:?} cell ({row},{col}) x {x0}..{x1} y {y0}..{y1}");
        for y in (y0.saturating_sub(30)..=y1 + 30).step_by(5) {
            let mut line = format!("y{y:4}:");
            for x in (x0.saturating_sub(12)..=x1 + 12).step_by(2) {
                let ch = match a.point_geometry(&frame, [x, y]).unwrap() {
                    None => '_',
                    Some(g) => {
                        let s = score_point(&g, frame.kappa, &cfg);
                        if s.v_score {
                            if s.q >= 0.8 {
                                '#'
                            } else {
                                '+'
                            }
                        } else if g.v_nav {
                            'n'
                        } else if g.dh_m.abs() < 0.05 {
                            'f'
                        } else {
                            '.'
                        }
                    }
                };
                line.push(ch);
            }
            println!("{line}");
        }
        let e = a.endpoint(gold).unwrap().unwrap();
        println!("gold endpoint {e:?} support {:?}", frame.support.height_at(e));
        for (dx, dy) in [
            (-0.1f32, 0.0f32),
            (0.1, 0.0),
            (0.0, -0.1),
            (0.0, 0.1),
            (0.2, 0.0),
            (0.0, 0.2),
            (-0.2, 0.0),
            (0.0, -0.2),
        ] {
            let p = e + gvln_sim::math::Vec3::new(dx, dy, 0.0);
            println!("  {dx:+.1},{dy:+.1}: {:?}", frame.support.height_at(p));
        }
    }
}

#[test]
#[ignore = "diagnostic print-out"]
fn diagnose_floor_coverage() {
    let cfg = GearConfig::default();
    let (_ctxs, lives) = live_anchors(8, 3);
    for flat in [0.08f32, 0.15, 0.30] {
        let sp = SupportParams {
            flat_tol_m: flat,
            ..Default::default()
        };
        let mut bins = [(0usize, 0usize); 10];
        let (mut valid, mut retained) = (0, 0);
        for l in &lives {
            let a = &l.anchor;
            let frame = a.frame(&cfg, &sp).unwrap();
            for e in frame.endpoints_m.iter().flatten() {
                if e.z.abs() < 0.02 {
                    let d = ((e.x - frame.agent_m.x).hypot(e.y - frame.agent_m.y)) as usize;
                    let b = &mut bins[d.min(9)];
                    b.0 += 1;
                    b.1 += usize::from(frame.support.height_at(*e).is_some());
                }
            }
            let map = a.goal_map(&cfg, &sp).unwrap();
            valid += map.valid_count();
            retained += usize::from(map.retains(a.gold_action.target().unwrap().point, &cfg));
        }
        println!("flat {flat}: valid cells {valid} retained {retained}/{}", lives.len());
        for (d, (n, s)) in bins.iter().enumerate() {
            println!(
                "{d} m: floor px {n}, in support {s} ({:.1}%)",
                100.0 * *s as f64 / (*n).max(1) as f64
            );
        }
    }
}

/// Live anchors shared by the tests below (built once: rendering and closed-loop execution are the cost).
fn shared() -> &'static (Vec<HouseContext>, Vec<Live>) {
    static CELL: std::sync::OnceLock<(Vec<HouseContext>, Vec<Live>)> = std::sync::OnceLock::new();
    CELL.get_or_init(|| live_anchors(12, 4))
}

fn in_front(a: &Anchor, p: [u16; 2]) -> bool {
    let np = gvln_sim::sensor::NormalizedPoint::new(i64::from(p[0]), i64::from(p[1])).unwrap();
    a.rig.layout().pixel_from_normalized(np).panel == FRONT_PANEL
}

/// Over closed-loop gold-MOVE anchors of generated val_unseen houses: every anchor whose gold lies in the
/// front panel (F_t of a gold MOVE, where the paper's data engine puts MOVE targets) has a map with valid
/// cells, and at least two thirds of them are retained (gold cell V = 1, Q ≥ 0.80); a gold outside the front panel
/// is never retained (F_t excludes it).
#[test]
fn live_maps_have_valid_cells_and_retain_front_golds() {
    let (_, lives) = shared();
    let cfg = GearConfig::default();
    let sp = SupportParams::default();
    let (mut front, mut with_valid, mut retained) = (0, 0, 0);
    for (i, l) in lives.iter().enumerate() {
        let a = &l.anchor;
        let gold = a.gold_action.target().unwrap().point;
        let map = &l.map;
        if in_front(a, gold) {
            front += 1;
            with_valid += usize::from(map.valid_count() > 0);
            retained += usize::from(map.retains(gold, &cfg));
            if !map.retains(gold, &cfg) {
                let frame = a.frame(&cfg, &sp).unwrap();
                let g = a.point_geometry(&frame, gold).unwrap();
                let q = g.map(|g| score_point(&g, frame.kappa, &cfg));
                eprintln!(
                    "anchor {i}: gold {gold:?} not retained: cell {:?}, point {q:?}, {g:?}",
                    map.cell_at(gold)
                );
            }
        } else {
            assert!(
                !map.cell_at(gold).valid,
                "anchor {i}: a side-panel gold {gold:?} cannot be valid"
            );
        }
    }
    assert!(front >= 20, "only {front} front-panel gold anchors of {}", lives.len());
    assert_eq!(with_valid, front, "front-panel anchors with valid cells");
    // The rest are label-side (seen at seed 0: 19 of 27 retained): oracle targets 0.5-1 m off the route
    // (Q < 0.80 by the formula itself), a target pixel just past an occlusion edge (the conservative cell
    // minimum catches the occluder), a target pixel 13 cm up on an object.
    assert!(
        retained * 3 >= front * 2,
        "retained {retained} of {front} front-panel golds"
    );
}

/// Independent physical truths from the scene and the nav grid: (1) the centre pixel of every valid cell is
/// seen on the floor (instance category floor, or a non-colliding object such as a rug, at |z| < 5 cm by the
/// rig's own per-pixel unprojection) and nearly always on the agent's navigation grid; (2) a pixel on a wall
/// or on colliding furniture more than 20 cm up is never navigable support and never in a valid cell.
#[test]
fn live_valid_cells_are_floor_and_walls_or_furniture_are_not() {
    let (ctxs, lives) = shared();
    let cfg = GearConfig::default();
    let sp = SupportParams::default();
    let (mut centres, mut on_grid, mut solid) = (0usize, 0usize, 0usize);
    for (i, l) in lives.iter().enumerate() {
        let a = &l.anchor;
        let ctx = &ctxs[l.ctx_index];
        let layout = a.rig.layout();
        let frame = a.frame(&cfg, &sp).unwrap();
        let map = &l.map;
        let pixel_of = |p: [u16; 2]| {
            let np = gvln_sim::sensor::NormalizedPoint::new(i64::from(p[0]), i64::from(p[1])).unwrap();
            layout.pixel_from_normalized(np)
        };
        for row in 0..MAP_H {
            for col in 0..MAP_W {
                if !map.cell(row, col).unwrap().valid {
                    continue;
                }
                let ([x0, x1], [y0, y1]) = GoalMap::cell_bounds(row, col);
                let c = [(x0 + x1) / 2, (y0 + y1) / 2];
                let px = pixel_of(c);
                let (sc, sr) = layout.stitched_from_panel_pixel(px).unwrap();
                let id = a.obs.instance[a.obs.index(sc, sr)];
                let obj = ctx
                    .scene
                    .object(id)
                    .unwrap_or_else(|| panic!("anchor {i}: valid cell on background"));
                assert!(
                    obj.category == gvln_scenes::category::FLOOR || !obj.collides,
                    "anchor {i}: valid cell ({row}, {col}) on a {}",
                    obj.category
                );
                let e = a
                    .rig
                    .point_from_pixel_depth(&a.world_from_base, &a.obs, px)
                    .unwrap()
                    .unwrap();
                assert!(e.z.abs() < 0.05, "anchor {i}: valid cell ({row}, {col}) at z = {}", e.z);
                centres += 1;
                on_grid += usize::from(ctx.grid.is_navigable([e.x, e.y]));
            }
        }
        for sr in (0..layout.height_px()).step_by(6) {
            for sc in (0..layout.width_px()).step_by(6) {
                let id = a.obs.instance[a.obs.index(sc, sr)];
                let Some(obj) = ctx.scene.object(id) else { continue };
                let is_solid = obj.category == gvln_scenes::category::WALL
                    || (obj.collides && !gvln_scenes::category::STRUCTURE.contains(&obj.category.as_str()));
                let Some(e) = frame.endpoints_m[(sr * layout.width_px() + sc) as usize] else {
                    continue;
                };
                if !is_solid || e.z < 0.20 {
                    continue;
                }
                assert!(
                    frame.support.height_at(e).is_none(),
                    "anchor {i}: {} at {e:?} is support",
                    obj.category
                );
                let px = layout.panel_pixel_from_stitched(sc, sr).unwrap();
                let n = layout.normalized_from_pixel(px).unwrap();
                assert!(
                    !map.cell_at([n.x(), n.y()]).valid,
                    "anchor {i}: {} pixel in a valid cell",
                    obj.category
                );
                solid += 1;
            }
        }
    }
    assert!(
        centres > 1000 && solid > 1000,
        "{centres} valid centres, {solid} solid pixels checked"
    );
    assert!(
        on_grid * 10 >= centres * 9,
        "{on_grid} of {centres} valid-cell centres on the nav grid"
    );
}

/// Along the route beyond the gold (by 1 m to 2 m, where visible in the front panel), the score is lower:
/// both the progress and endpoint terms of Q fall off with the distance from P*, the lateral one stays.
#[test]
fn live_points_beyond_the_gold_score_lower() {
    let (_, lives) = shared();
    let cfg = GearConfig::default();
    let sp = SupportParams::default();
    let mut compared = 0;
    for (i, l) in lives.iter().enumerate() {
        let a = &l.anchor;
        let gold = a.gold_action.target().unwrap().point;
        if !in_front(a, gold) {
            continue;
        }
        let frame = a.frame(&cfg, &sp).unwrap();
        let gq = score_point(&a.point_geometry(&frame, gold).unwrap().unwrap(), frame.kappa, &cfg);
        if !gq.v_score {
            continue;
        }
        // Walk the route polyline from s* + 1 m to s* + 2 m.
        let route = &a.route_xy_m;
        let mut s0 = 0.0;
        for w in route.windows(2) {
            let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            for k in 0..=20 {
                let s = s0 + len * f64::from(k) / 20.0;
                if s < frame.s_star_m + 1.0 || s > frame.s_star_m + 2.0 {
                    continue;
                }
                let t = (s - s0) / len;
                let p = Vec3::new(
                    (w[0][0] + t * (w[1][0] - w[0][0])) as f32,
                    (w[0][1] + t * (w[1][1] - w[0][1])) as f32,
                    0.0,
                );
                let Some(proj) = a.rig.project_world_point(&a.world_from_base, p).unwrap() else {
                    continue;
                };
                let (c, r) = a.rig.layout().stitched_from_panel_pixel(proj.pixel).unwrap();
                let d = a.obs.depth_m[a.obs.index(c, r)];
                if proj.pixel.panel != FRONT_PANEL || (d - proj.depth_m).abs() > 0.05 {
                    continue; // hidden or outside F_t
                }
                let n = proj.normalized;
                let Some(g) = a.point_geometry(&frame, [n.x(), n.y()]).unwrap() else {
                    continue;
                };
                let q = score_point(&g, frame.kappa, &cfg);
                assert!(
                    q.q < gq.q,
                    "anchor {i}: route point {p:?} (s = {s:.2}, s* = {:.2}) has Q {} ≥ gold {}",
                    frame.s_star_m,
                    q.q,
                    gq.q
                );
                compared += 1;
            }
            s0 += len;
        }
    }
    assert!(compared >= 10, "only {compared} points beyond a gold were visible");
}

/// A closed loop fills the anchor's recent motion from the executor ([`MotionSummary`] from
/// [`ExecutedMotion`]): with ground-truth pose it equals the true path length and yaw change, the protocol's
/// own motion sentence for it is not penalized, and claiming no motion after a real move is.
#[test]
fn live_recent_motion_comes_from_the_executor() {
    let (_, lives) = shared();
    let cfg = GearConfig::default();
    let tol = crate::protocol::MotionTolerances::default();
    let mut checked = 0;
    for (i, l) in lives.iter().enumerate() {
        let a = &l.anchor;
        let (Some(m), Some((path_m, yaw_rad))) = (l.motion, l.true_motion) else {
            assert!(
                a.recent_motion.is_none(),
                "anchor {i}: motion without an executed decision"
            );
            continue;
        };
        let s = a.recent_motion.expect("filled");
        assert_eq!(s, MotionSummary::from(&m));
        assert_eq!(s.collisions, m.collisions);
        assert!(
            (s.distance_m - f64::from(path_m)).abs() < 1e-3,
            "anchor {i}: {s:?} vs path {path_m}"
        );
        let dyaw = gvln_sim::frames::wrap_angle(s.heading_change_rad as f32 - yaw_rad);
        assert!(dyaw.abs() < 1e-3, "anchor {i}: {s:?} vs yaw {yaw_rad}");
        let map = &l.map;
        let ra = a.reward_anchor();
        let target = a.gold_action.target().unwrap().clone();
        let say = |first: &str| {
            let think = format!("{first} I go to the {}.", target.tag());
            let d = crate::protocol::Decision::new(a.gold_subtask.clone(), a.gold_action.clone(), think).unwrap();
            score_decision(&d, &ra, map, &|_, _| false, &tol, &cfg).p_motion
        };
        assert_eq!(
            say(&crate::protocol::motion_sentence(&s).unwrap()),
            0.0,
            "anchor {i}: {s:?}"
        );
        if s.distance_m >= 1.0 {
            assert_eq!(say("I have not moved yet."), cfg.motion_penalty, "anchor {i}: {s:?}");
        }
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} anchors with a recent motion");
}
