//! Multi-storey physics: the agent's feet follow floors, treads and landings, risers within
//! max climb are climbed, drops deeper than it block like walls.

use gvln_scenes::{
    category, Flight, HouseGenerator, HouseSpec, Material, Object, Part, Pattern, Rect, Scene, Shape, Storey,
};
use gvln_sim::math::Vec2;
use std::sync::Arc;

use gvln_sim::nav::{GoalField, LayeredDistanceField, LayeredNavGrid};
use gvln_sim::robot::{AgentConfig, PrimitiveAction};
use gvln_sim::world::World;

/// The first two-storey house (seeds from 0) whose staircase has `flights` flights.
fn house_with_flights(flights: usize) -> Scene {
    let gen = HouseGenerator::new(HouseSpec {
        storeys: 2,
        ..HouseSpec::default()
    })
    .unwrap();
    (0..64)
        .map(|s| gen.generate(s).unwrap())
        .find(|h| h.stairs[0].flights.len() == flights)
        .expect("a house with that staircase among 64 seeds")
}

/// The analytic feet height over a flight at distance `along` from its foot edge: the surface
/// below before it, tread `floor(along / tread) + 1` on it, the top after the last riser.
fn flight_height(f: &Flight, along: f32) -> f32 {
    let run = (f.risers - 1) as f32 * f.tread_m;
    if along < 0.0 {
        f.foot_m[2]
    } else if along < run {
        f.foot_m[2] + ((along / f.tread_m).floor() + 1.0) * f.rise_m
    } else {
        f.foot_m[2] + f.risers as f32 * f.rise_m
    }
}

fn yaw_of(d: [f32; 2]) -> f32 {
    d[1].atan2(d[0])
}

/// Walk `f` with FORWARD steps from 0.3 m before its foot edge (on its centre line) until past
/// its top, checking the feet height against the analytic tread heights after every step;
/// returns the number of steps.
fn climb(w: &mut World, f: &Flight) -> usize {
    let u = f.direction;
    let start = [f.foot_m[0] - 0.3 * u[0], f.foot_m[1] - 0.3 * u[1]];
    w.set_agent_pose_at_height(start[0], start[1], f.foot_m[2], yaw_of(u))
        .unwrap();
    assert!((w.agent_z_m() - f.foot_m[2]).abs() < 1e-5);
    let run = (f.risers - 1) as f32 * f.tread_m;
    let mut steps = 0;
    loop {
        let out = w.step_primitive(PrimitiveAction::MoveForward);
        steps += 1;
        assert!(!out.collided, "step {steps}: {out:?}");
        assert!((out.moved_m - 0.25).abs() < 1e-4, "step {steps}: moved {}", out.moved_m);
        let p = w.agent_pose();
        let along = (p.x_m - f.foot_m[0]) * u[0] + (p.y_m - f.foot_m[1]) * u[1];
        let want = flight_height(f, along);
        assert!(
            (w.agent_z_m() - want).abs() < 1e-4,
            "step {steps}: along {along}: z {} want {want}",
            w.agent_z_m()
        );
        if along > run + 0.3 {
            return steps;
        }
        assert!(steps < 40);
    }
}

#[test]
fn straight_staircase_is_climbed_and_descended_step_by_step() {
    let house = house_with_flights(1);
    let f = house.stairs[0].flights[0];
    assert!(f.rise_m <= 0.2 + 1e-6 && (0.25..=0.3).contains(&f.tread_m));
    let mut w = World::new(&house, AgentConfig::r2r_ce()).unwrap();
    let up = climb(&mut w, &f);
    let top = house.storeys[1].floor_z_m;
    assert!((w.agent_z_m() - top).abs() < 1e-4);
    // (the total climbed is the storey height: risers x rise)
    assert!((f.risers as f32 * f.rise_m - top).abs() < 1e-4);
    // descend: turn around, walk back down, z follows the same treads in reverse
    for _ in 0..12 {
        w.step_primitive(PrimitiveAction::TurnLeft);
    }
    let u = f.direction;
    for step in 0..up + 2 {
        let out = w.step_primitive(PrimitiveAction::MoveForward);
        let p = w.agent_pose();
        let along = (p.x_m - f.foot_m[0]) * u[0] + (p.y_m - f.foot_m[1]) * u[1];
        if along < -0.2 {
            break;
        }
        assert!(!out.collided, "down step {step}: {out:?}");
        let want = flight_height(&f, along);
        assert!(
            (w.agent_z_m() - want).abs() < 1e-4,
            "down step {step}: z {} want {want}",
            w.agent_z_m()
        );
    }
    assert!(w.agent_z_m().abs() < 1e-5, "back on the ground floor");
}

#[test]
fn l_shaped_staircase_is_climbed_through_its_landing() {
    let house = house_with_flights(2);
    let st = &house.stairs[0];
    let mut w = World::new(&house, AgentConfig::r2r_ce()).unwrap();
    climb(&mut w, &st.flights[0]);
    assert!((w.agent_z_m() - st.landings[0].z_m).abs() < 1e-4, "on the landing");
    climb(&mut w, &st.flights[1]);
    assert!((w.agent_z_m() - house.storeys[1].floor_z_m).abs() < 1e-4, "upstairs");
}

#[test]
fn upper_floor_holds_the_agent_and_railings_guard_the_stairwell() {
    for house in [house_with_flights(1), house_with_flights(2)] {
        let f = house.stairs[0].flights[0];
        let z1 = house.storeys[1].floor_z_m;
        let mut w = World::new(&house, AgentConfig::r2r_ce()).unwrap();
        // on the upper corridor (0.6 m from the house wall) above the middle of flight 1, facing it
        let mid = f.foot_m[0] + 0.5 * f.run_m();
        w.set_agent_pose_at_height(mid, -0.6, z1, -std::f32::consts::FRAC_PI_2)
            .unwrap();
        assert!((w.agent_z_m() - z1).abs() < 1e-5);
        let mut hit = None;
        for _ in 0..12 {
            let out = w.step_primitive(PrimitiveAction::MoveForward);
            hit = hit.or(out.hit);
            assert!((w.agent_z_m() - z1).abs() < 1e-5, "never falls through");
        }
        let id = hit.expect("blocked before the stairwell");
        let cat = &house.object(id).unwrap().category;
        assert!(cat == category::RAILING || cat == category::WALL, "{cat}");
        // walking along the corridor over ground-floor walls and rooms stays on the slab
        w.set_agent_pose_at_height(mid, -0.6, z1, 0.0).unwrap();
        for _ in 0..4 {
            w.step_primitive(PrimitiveAction::MoveForward);
            assert!((w.agent_z_m() - z1).abs() < 1e-5);
        }
    }
}

fn slab(id: u16, cat: &str, min: [f32; 2], max: [f32; 2], z0: f32, z1: f32) -> Object {
    let r = Rect::new(min, max);
    Object {
        id,
        category: cat.into(),
        room: None,
        position_m: [r.center_m()[0], r.center_m()[1], z0],
        yaw_rad: 0.0,
        collides: false,
        parts: vec![Part {
            shape: Shape::Box {
                half_extents_m: [0.5 * r.width_m(), 0.5 * r.depth_m(), 0.5 * (z1 - z0)],
            },
            center_m: [r.center_m()[0], r.center_m()[1], 0.5 * (z0 + z1)],
            yaw_rad: 0.0,
            material: Material::new([128, 128, 128], Pattern::Plain),
        }],
    }
}

/// A floor, two 0.2 m steps (0.3 m treads from x = 0) and a 0.6 m high, 2 m square platform
/// from x = 0.6 with unguarded edges: a two-"storey" scene whose upper level is the platform.
fn platform_scene(rise: f32) -> Scene {
    let mut s = Scene::empty("platform", Rect::new([-5.0, -5.0], [5.0, 5.0]), 2.6);
    s.objects
        .push(slab(1, category::FLOOR, [-5.0, -5.0], [5.0, 5.0], -0.05, 0.0));
    s.objects
        .push(slab(2, category::STAIRS, [0.0, -0.5], [0.3, 0.5], 0.0, rise));
    s.objects
        .push(slab(3, category::STAIRS, [0.3, -0.5], [0.6, 0.5], 0.0, 2.0 * rise));
    s.objects
        .push(slab(4, category::STAIRS, [0.6, -1.0], [2.6, 1.0], 0.0, 3.0 * rise));
    s.storeys = vec![Storey { floor_z_m: 0.0 }, Storey { floor_z_m: 3.0 * rise }];
    s.validate().unwrap();
    s
}

#[test]
fn walking_off_a_platform_edge_is_blocked_like_a_wall() {
    let cfg = AgentConfig::r2r_ce();
    let mut w = World::new(&platform_scene(0.2), cfg.clone()).unwrap();
    w.set_agent_pose(-0.5, 0.0, 0.0).unwrap();
    let mut zs = Vec::new();
    for _ in 0..16 {
        let out = w.step_primitive(PrimitiveAction::MoveForward);
        zs.push(w.agent_z_m());
        if out.collided {
            break;
        }
    }
    // centres after each 0.25 m step: -0.25, 0.0, 0.25, 0.5, 0.75, ...: floor, tread 1 (the
    // edge at x = 0 belongs to the step), tread 1, tread 2, platform ...
    let want = [0.0, 0.2, 0.2, 0.4, 0.6];
    for (k, z) in want.iter().enumerate() {
        assert!((zs[k] - z).abs() < 1e-5, "step {k}: {} want {z}", zs[k]);
    }
    assert!(w.agent.previous_step_collided, "stopped at the far edge");
    let x = w.agent_pose().x_m;
    assert!(
        (2.6 - x) >= 0.0 && (2.6 - x) < 2e-3,
        "stops at the edge x = 2.6, found {x}"
    );
    assert!((w.agent_z_m() - 0.6).abs() < 1e-6, "still on the platform");
    // the side edge too (no sliding: straight off the side)
    let cfg_ns = AgentConfig {
        allow_sliding: false,
        ..cfg.clone()
    };
    let mut w = World::new(&platform_scene(0.2), cfg_ns).unwrap();
    w.set_agent_pose_at_height(1.6, 0.0, 0.6, std::f32::consts::FRAC_PI_2)
        .unwrap();
    for _ in 0..8 {
        w.step_primitive(PrimitiveAction::MoveForward);
    }
    let y = w.agent_pose().y_m;
    assert!((1.0 - y) >= 0.0 && (1.0 - y) < 2e-3, "side edge y = 1.0, found {y}");
    assert!((w.agent_z_m() - 0.6).abs() < 1e-6);
    // from the ground, the platform's side is a wall (the agent's band overlaps it)
    let mut w = World::new(&platform_scene(0.2), cfg.clone()).unwrap();
    w.set_agent_pose(1.6, -2.0, std::f32::consts::FRAC_PI_2).unwrap();
    for _ in 0..8 {
        w.step_primitive(PrimitiveAction::MoveForward);
    }
    let y = w.agent_pose().y_m;
    assert!(y < -1.0 - cfg.radius_m + 1e-3 && w.agent_z_m() == 0.0, "y {y}");
    // risers higher than max climb are not climbed
    let mut w = World::new(&platform_scene(0.25), cfg).unwrap();
    w.set_agent_pose(-0.5, 0.0, 0.0).unwrap();
    for _ in 0..6 {
        w.step_primitive(PrimitiveAction::MoveForward);
    }
    assert_eq!(w.agent_z_m(), 0.0);
    assert!(w.agent_pose().x_m < 0.0 - 0.1 + 1e-3);
}

#[test]
fn bad_placements_are_errors() {
    let mut w = World::new(&platform_scene(0.2), AgentConfig::r2r_ce()).unwrap();
    assert!(w.set_agent_pose(20.0, 0.0, 0.0).is_err(), "no floor there");
    assert!(w.set_agent_pose_at_height(0.0, 0.0, f32::NAN, 0.0).is_err());
    let flat = Scene::empty("flat", Rect::new([-5.0, -5.0], [5.0, 5.0]), 2.6);
    let mut w = World::new(&flat, AgentConfig::r2r_ce()).unwrap();
    assert!(w.set_agent_pose_at_height(0.0, 0.0, 1.0, 0.0).is_err());
    w.set_agent_pose_at_height(0.0, 0.0, 0.0, 0.0).unwrap();
}

#[test]
fn geodesic_up_a_straight_staircase_is_the_analytic_walking_line() {
    let house = house_with_flights(1);
    let f = house.stairs[0].flights[0];
    let z1 = house.storeys[1].floor_z_m;
    let cell = 0.05;
    let g = LayeredNavGrid::build(&house, &AgentConfig::r2r_ce(), cell).unwrap();
    let u = Vec2::from(f.direction);
    let foot = Vec2::new(f.foot_m[0], f.foot_m[1]);
    let (before, after) = (0.6, 0.6);
    let a = foot - u * before;
    let b = foot + u * (f.run_m() + after);
    let d = g.geodesic_m(a, 0.0, b, z1).expect("the floors are connected");
    // flat approach + along the flight (hypotenuse of run and height) + flat top landing
    let want = before + f.run_m().hypot(f.height_m()) + after;
    eprintln!("straight: geodesic {d} m, analytic {want} m");
    assert!((d - want).abs() < 3.0 * cell, "geodesic {d} want {want}");
    // the same two xy points on one storey are only the horizontal distance apart (ground floor
    // under the top landing is open; it is reachable from a around the stairs or not at all)
    assert!(
        g.node_at(b, 0.0).is_some() && g.node_at(b, z1).is_some(),
        "two layers over one cell"
    );
    assert!(g.node_at(a, 1.0).is_none(), "no floor 1 m above the approach");
    // a point upstairs in a room: reachable only through the stairs (longer than the straight line)
    let room = house
        .rooms
        .iter()
        .find(|r| r.storey == 1 && r.name != "upstairs landing")
        .unwrap();
    let cells = g.distances_from(g.node_at(a, 0.0).unwrap());
    let reach = (0..g.num_nodes())
        .filter(|&n| g.node_z_m[n] == z1 && room.contains(g.node_xy(n).into()))
        .map(|n| cells[n])
        .fold(f32::INFINITY, f32::min);
    assert!(reach.is_finite(), "upper room {} reachable", room.name);
    assert!(reach > want - after - 3.0 * cell, "{reach}");
}

#[test]
fn geodesic_up_an_l_staircase_crosses_the_landing() {
    let house = house_with_flights(2);
    let st = &house.stairs[0];
    let (f1, f2) = (st.flights[0], st.flights[1]);
    let z1 = house.storeys[1].floor_z_m;
    let g = LayeredNavGrid::build(&house, &AgentConfig::r2r_ce(), 0.05).unwrap();
    let a = Vec2::new(f1.foot_m[0], f1.foot_m[1]) - Vec2::from(f1.direction) * 0.6;
    let b = Vec2::new(f2.foot_m[0], f2.foot_m[1]) + Vec2::from(f2.direction) * (f2.run_m() + 0.6);
    let d = g.geodesic_m(a, 0.0, b, z1).expect("connected through the landing");
    // lower bound: both flights' walking lines plus the approach and arrival; upper bound: plus
    // the walk along both centre lines across the landing (half its width each way)
    let lo = 1.2 + f1.slope_length_m() + f2.slope_length_m();
    let hi = lo + f1.width_m + 0.15;
    eprintln!("L: geodesic {d} m, bounds [{lo}, {hi}] m");
    assert!(d > lo - 0.15 && d < hi, "geodesic {d} not in [{lo}, {hi}]");
}

#[test]
fn layered_grid_refuses_single_storey_scenes() {
    let flat = Scene::empty("flat", Rect::new([-5.0, -5.0], [5.0, 5.0]), 2.6);
    assert!(LayeredNavGrid::build(&flat, &AgentConfig::r2r_ce(), 0.05).is_err());
    assert!(LayeredNavGrid::build(&platform_scene(0.2), &AgentConfig::r2r_ce(), 0.0).is_err());
}

fn path_length_3d(p: &[[f32; 3]]) -> f32 {
    p.windows(2)
        .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2) + (w[1][2] - w[0][2]).powi(2)).sqrt())
        .sum()
}

#[test]
fn layered_field_up_a_straight_staircase_is_the_walking_line() {
    let house = house_with_flights(1);
    let f = house.stairs[0].flights[0];
    let z1 = house.storeys[1].floor_z_m;
    let cell = 0.05;
    let g = Arc::new(LayeredNavGrid::build(&house, &AgentConfig::r2r_ce(), cell).unwrap());
    let u = Vec2::from(f.direction);
    let foot = Vec2::new(f.foot_m[0], f.foot_m[1]);
    let a = foot - u * 0.6;
    let b = foot + u * (f.run_m() + 0.6);
    let field = LayeredDistanceField::from_goal(g.clone(), b.into(), z1).unwrap();
    assert!((field.goal_m()[2] - z1).abs() < 1e-5, "goal on the upper floor");
    let want = 0.6 + f.run_m().hypot(f.height_m()) + 0.6;
    let d = field.distance_m(a.into(), 0.0).expect("the foot reaches the top");
    eprintln!("field: {d} m, analytic {want} m");
    assert!((d - want).abs() < 2.0 * cell, "field {d} want {want}");
    // halfway up the flight (feet on the tread there): the rest of the walking line
    let mid_along = 0.5 * f.run_m();
    let mid = foot + u * mid_along;
    let mid_z = f.foot_m[2] + ((mid_along / f.tread_m).floor() + 1.0) * f.rise_m;
    let dm = field.distance_m(mid.into(), mid_z).unwrap();
    let want_mid = 0.5 * f.run_m().hypot(f.height_m()) + 0.6;
    assert!((dm - want_mid).abs() < 2.0 * cell, "mid-flight {dm} want {want_mid}");
    // at the goal and right below it: 0 upstairs, the walk round by the stairs downstairs
    assert!(field.distance_m(b.into(), z1).unwrap() < 1e-3);
    if let Some(below) = field.distance_m(b.into(), 0.0) {
        assert!(below > want, "below the goal {below} must exceed the climb {want}");
    }
    // the same through the enum
    let gf = GoalField::Layered(field.clone());
    assert_eq!(gf.distance_m([a.x, a.y, 0.0]), Some(d));
    assert_eq!(gf.goal_m(), field.goal_m());
    // the path: from the foot at z 0 to the top at z1, never descending, as long as the field
    let path = field.path_from(a.into(), 0.0).unwrap();
    assert_eq!(path[0], [a.x, a.y, 0.0]);
    assert_eq!(*path.last().unwrap(), [b.x, b.y, z1]);
    for w in path.windows(2) {
        assert!(w[1][2] >= w[0][2] - 1e-5, "descends: {path:?}");
    }
    let len = path_length_3d(&path);
    assert!((len - want).abs() < 3.0 * cell, "path {len} want {want}: {path:?}");
    // heights along the path are the treads' (every tread top is within a riser of it)
    let at: Vec<(usize, f32)> = (0..path.len()).map(|k| (k, 0.0)).collect();
    let zs = g.heights_along(&path, &at).unwrap();
    for (p, z) in path.iter().zip(&zs) {
        assert!((p[2] - z).abs() < 1e-5, "{p:?} vs {z}");
    }
    // halfway along the flight segment: the tread there (within one riser of the analytic
    // height at the sample, which is the cell centre's)
    let k = path.iter().position(|p| p[2] > 0.0).unwrap() - 1;
    let zm = g.heights_along(&path, &[(k, 0.5)]).unwrap()[0];
    let (pa, pb) = (path[k], path[k + 1]);
    let pm = [(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0];
    let analytic = f.surface_z_m(pm).unwrap();
    assert!((zm - analytic).abs() <= f.rise_m + 1e-4, "{zm} vs {analytic}");
}

#[test]
fn layered_field_on_one_floor_is_euclidean_in_the_open() {
    // the hand-made platform scene: open floor round a 0.2 m platform
    let scene = platform_scene(0.2);
    let g = Arc::new(LayeredNavGrid::build(&scene, &AgentConfig::r2r_ce(), 0.05).unwrap());
    let goal = [-2.0f32, -1.0];
    let field = LayeredDistanceField::from_goal(g.clone(), goal, 0.0).unwrap();
    // in open floor the field is the straight line, including diagonals (fast marching, not
    // an 8-neighbour graph, whose diagonal error would be up to 8 %)
    for (x, y) in [
        (-2.0f32, 1.5f32),
        (0.0, -2.5),
        (-0.3, 0.6),
        (-3.5, -2.5),
        (-4.0, 3.0),
        (1.0, -4.0),
    ] {
        let want = (x - goal[0]).hypot(y - goal[1]);
        let d = field.distance_m([x, y], 0.0).unwrap();
        eprintln!("({x}, {y}): {d} vs {want}");
        assert!((d - want).abs() < 0.02 * want + 0.01, "({x}, {y}): {d} vs {want}");
    }
    assert!(LayeredDistanceField::from_goal(g.clone(), [f32::NAN, 0.0], 0.0).is_err());
    assert!(LayeredDistanceField::from_goal(g.clone(), [100.0, 0.0], 0.0).is_err());
    assert!(
        LayeredDistanceField::from_goal(g, goal, 1.5).is_err(),
        "nothing to stand on at 1.5 m"
    );
}

#[test]
fn layered_field_up_an_l_staircase_crosses_the_landing() {
    let house = house_with_flights(2);
    let st = &house.stairs[0];
    let (f1, f2) = (st.flights[0], st.flights[1]);
    let z1 = house.storeys[1].floor_z_m;
    let g = Arc::new(LayeredNavGrid::build(&house, &AgentConfig::r2r_ce(), 0.05).unwrap());
    let a = Vec2::new(f1.foot_m[0], f1.foot_m[1]) - Vec2::from(f1.direction) * 0.6;
    let b = Vec2::new(f2.foot_m[0], f2.foot_m[1]) + Vec2::from(f2.direction) * (f2.run_m() + 0.6);
    let field = LayeredDistanceField::from_goal(g, b.into(), z1).unwrap();
    let d = field.distance_m(a.into(), 0.0).unwrap();
    let lo = 1.2 + f1.slope_length_m() + f2.slope_length_m();
    let hi = lo + f1.width_m + 0.15;
    eprintln!("L field: {d} m, bounds [{lo}, {hi}] m");
    assert!(d > lo - 0.1 && d < hi, "field {d} not in [{lo}, {hi}]");
    let path = field.path_from(a.into(), 0.0).unwrap();
    let landing_z = st.landings[0].z_m;
    assert!(
        path.iter().any(|p| (p[2] - landing_z).abs() < 1e-4),
        "the path has a vertex on the landing at {landing_z}: {path:?}"
    );
    assert!((path_length_3d(&path) - d).abs() < 0.1, "{path:?}");
}
