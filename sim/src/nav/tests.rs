//! Tests of the grid and geodesics against analytic geometry and independent counts.

use gvln_scenes::{Material, Object, Part, Pattern, Rect, Scene, Shape};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use super::*;

fn part_box(center: [f32; 3], half: [f32; 3], yaw: f32) -> Part {
    Part {
        shape: Shape::Box { half_extents_m: half },
        center_m: center,
        yaw_rad: yaw,
        material: Material::new([128, 128, 128], Pattern::Plain),
    }
}

fn part_cyl(center: [f32; 3], radius: f32, half_h: f32) -> Part {
    Part {
        shape: Shape::Cylinder {
            radius_m: radius,
            half_height_m: half_h,
        },
        center_m: center,
        yaw_rad: 0.0,
        material: Material::new([128, 128, 128], Pattern::Plain),
    }
}

fn add(scene: &mut Scene, category: &str, collides: bool, parts: Vec<Part>) {
    let id = scene.objects.len() as u16 + 1;
    let c = parts[0].center_m;
    scene.objects.push(Object {
        id,
        category: category.into(),
        room: None,
        position_m: c,
        yaw_rad: 0.0,
        collides,
        parts,
    });
}

/// An empty room with a floor slab over `[0, w] x [0, d]` and no walls.
fn open_floor(w: f32, d: f32) -> Scene {
    let mut s = Scene::empty("open", Rect::new([0.0, 0.0], [w, d]), 2.6);
    add(
        &mut s,
        "floor",
        false,
        vec![part_box([w / 2.0, d / 2.0, -0.025], [w / 2.0, d / 2.0, 0.025], 0.0)],
    );
    s
}

/// A full-height wall of thickness 0.1 m from `(x0, y)` to `(x1, y)` (axis along x) or along y.
fn wall_x(s: &mut Scene, x0: f32, x1: f32, y: f32) {
    add(
        s,
        "wall",
        true,
        vec![part_box([(x0 + x1) / 2.0, y, 1.3], [(x1 - x0) / 2.0, 0.05, 1.3], 0.0)],
    );
}
fn wall_y(s: &mut Scene, y0: f32, y1: f32, x: f32) {
    add(
        s,
        "wall",
        true,
        vec![part_box([x, (y0 + y1) / 2.0, 1.3], [0.05, (y1 - y0) / 2.0, 1.3], 0.0)],
    );
}

fn cfg(r: f32) -> NavGridConfig {
    NavGridConfig {
        agent_radius_m: r,
        ..Default::default()
    }
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Every point along the path, sampled every 5 mm, lies in a navigable cell.
fn assert_path_navigable(grid: &NavGrid, path: &[[f32; 2]]) {
    for w in path.windows(2) {
        let n = (dist(w[0], w[1]) / 0.005).ceil().max(1.0) as usize;
        for s in 0..=n {
            let t = s as f32 / n as f32;
            let p = [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
            assert!(grid.is_navigable(p), "path point {p:?} of {w:?} is not navigable");
        }
    }
}

#[test]
fn cell_conversion_round_trips() {
    let mut s = open_floor(3.0, 2.0);
    s.bounds_m = Rect::new([-1.0, 0.5], [2.0, 2.5]);
    let g = NavGrid::build(&s, &cfg(0.1)).unwrap();
    assert_eq!((g.width(), g.height()), (60, 40));
    for (i, j) in [(0, 0), (59, 39), (17, 23)] {
        let c = g.cell_center(i, j);
        assert_eq!(g.cell_of(c), Some((i, j)));
        // The corners of a cell just inside it map to it too.
        let e = 0.49 * g.cell_m();
        assert_eq!(g.cell_of([c[0] - e, c[1] + e]), Some((i, j)));
    }
    assert_eq!(g.cell_of([-1.0, 0.5]), Some((0, 0)));
    assert_eq!(g.cell_of([-1.001, 1.0]), None);
    assert_eq!(g.cell_of([2.0, 1.0]), None);
    assert_eq!(g.cell_of([f32::NAN, 1.0]), None);
}

#[test]
fn open_room_geodesic_matches_euclid_within_2_percent() {
    let s = open_floor(20.0, 20.0);
    let g = NavGrid::build(&s, &cfg(0.1)).unwrap();
    assert_eq!(g.num_components(), 1);
    let mut worst: f32 = 0.0;
    for goal in [[10.0, 10.0], [10.013, 9.981], [6.27, 13.9]] {
        let f = DistanceField::from_goal(&g, goal).unwrap();
        // Next to the goal the interpolated field is the straight-line distance.
        for p in [goal, [goal[0] + 0.02, goal[1] - 0.013]] {
            let d = f.distance_m(p).unwrap();
            assert!((d - dist(p, goal)).abs() < 2e-3, "{p:?}: {d}");
        }
        for k in 0..48 {
            let a = k as f32 * std::f32::consts::TAU / 48.0 + 0.01;
            for r in [0.5, 1.3, 3.1, 5.7, 8.9] {
                let p = [goal[0] + r * a.cos(), goal[1] + r * a.sin()];
                if !g.is_navigable(p) {
                    continue;
                }
                let e = dist(p, goal);
                let d = f.distance_m(p).unwrap();
                let rel = (d - e).abs() / e;
                worst = worst.max(rel);
                assert!(rel <= 0.02, "goal {goal:?} p {p:?}: geodesic {d} vs euclid {e}");
            }
        }
        // Paths in open space are a straight segment.
        for p in [[1.0, 1.0], [19.0, 3.5], [4.4, 18.8]] {
            let path = f.path_from(&g, p).unwrap();
            assert_eq!(path.first(), Some(&p));
            assert_eq!(path.last(), Some(&goal));
            let l = path_length_m(&path);
            assert!((l - dist(p, goal)).abs() <= 0.02 * dist(p, goal), "{path:?}");
        }
    }
    eprintln!("open room: worst relative geodesic error {worst:.5}");
}

/// Length of the shortest path from `s` around the convex obstacle formed by two circles of
/// radius `r` centred at `c1` and `c2` (a wall end, inflated), to `t`, when the path wraps below
/// both (taut: tangent, arc, common tangent, arc, tangent). Computed from tangent geometry.
fn wrap_two_circles(s: [f64; 2], c1: [f64; 2], c2: [f64; 2], t: [f64; 2], r: f64) -> f64 {
    // Tangent from s to circle c1 touching on the side facing the path (clockwise wrap).
    let tangent = |p: [f64; 2], c: [f64; 2], sign: f64| -> (f64, f64) {
        let (vx, vy) = (p[0] - c[0], p[1] - c[1]);
        let d = vx.hypot(vy);
        let base = vy.atan2(vx);
        let ang = base + sign * (r / d).acos();
        ((d * d - r * r).sqrt(), ang)
    };
    let (ls, as_) = tangent(s, c1, 1.0);
    let (lt, at) = tangent(t, c2, -1.0);
    // The common tangent of equal circles is parallel to c1 -> c2, touching at angle -90° from it.
    let dir = (c2[1] - c1[1]).atan2(c2[0] - c1[0]);
    let low = dir - std::f64::consts::FRAC_PI_2;
    let wrap = |a: f64, b: f64| {
        let mut d = (a - b).abs() % std::f64::consts::TAU;
        if d > std::f64::consts::PI {
            d = std::f64::consts::TAU - d;
        }
        d
    };
    ls + r * wrap(as_, low) + (c2[0] - c1[0]).hypot(c2[1] - c1[1]) + r * wrap(low, at) + lt
}

#[test]
fn wall_with_one_gap_matches_analytic_detour() {
    // Room 10 x 6 split by a wall at x = 5 with a 0.9 m gap over y in [2.5, 3.4].
    let mut s = open_floor(10.0, 6.0);
    wall_y(&mut s, 0.0, 2.5, 5.0);
    wall_y(&mut s, 3.4, 6.0, 5.0);
    let r = 0.18;
    let g = NavGrid::build(&s, &cfg(r)).unwrap();
    assert_eq!(g.num_components(), 1);
    let goal = [8.0, 5.2];
    let f = DistanceField::from_goal(&g, goal).unwrap();
    for start in [[2.0, 5.0], [1.0, 4.0], [3.0, 5.5]] {
        // Wrap under the bottom end of the upper wall: corners (4.95, 3.4) and (5.05, 3.4).
        let truth = wrap_two_circles(
            [start[0] as f64, start[1] as f64],
            [4.95, 3.4],
            [5.05, 3.4],
            [goal[0] as f64, goal[1] as f64],
            r as f64,
        ) as f32;
        let d = f.distance_m(start).unwrap();
        assert!(
            (d - truth).abs() <= 0.02 * truth,
            "start {start:?}: field {d} vs analytic {truth}"
        );
        let path = f.path_from(&g, start).unwrap();
        let l = path_length_m(&path);
        assert!(
            (l - truth).abs() <= 0.02 * truth,
            "start {start:?}: path {l} vs analytic {truth}: {path:?}"
        );
        assert!(
            l >= truth - 0.03,
            "a path cannot beat the analytic shortest one: {l} < {truth}"
        );
        assert_path_navigable(&g, &path);
        assert!(NavGrid::geodesic_distance(&g, start, goal).is_some_and(|x| (x - d).abs() < 1e-4));
    }
    // Straight through the gap: the detour term vanishes.
    let (a, b) = ([2.0, 2.95], [8.0, 2.95]);
    let d = g.geodesic_distance(a, b).unwrap();
    assert!((d - 6.0).abs() < 0.02 * 6.0, "{d}");
}

#[test]
fn paths_around_many_obstacles_stay_on_navigable_cells() {
    let mut s = open_floor(8.0, 8.0);
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    use rand::Rng;
    for _ in 0..25 {
        let c = [rng.random_range(0.5..7.5), rng.random_range(0.5..7.5), 0.4];
        let yaw = rng.random_range(0.0..3.0);
        let half = [rng.random_range(0.1..0.6), rng.random_range(0.05..0.4), 0.4];
        if rng.random_bool(0.3) {
            add(&mut s, "stool", true, vec![part_cyl(c, half[0], 0.4)]);
        } else {
            add(&mut s, "box", true, vec![part_box(c, half, yaw)]);
        }
    }
    let g = NavGrid::build(&s, &cfg(0.15)).unwrap();
    let big = g.largest_component().unwrap();
    let mut found = 0;
    for _ in 0..20 {
        let a = g.sample_navigable(&mut rng, Some(big)).unwrap();
        let b = g.sample_navigable(&mut rng, Some(big)).unwrap();
        let path = g.shortest_path(a, b).expect("same component is reachable");
        assert_path_navigable(&g, &path);
        let l = path_length_m(&path);
        let d = g.geodesic_distance(a, b).unwrap();
        assert!(l >= dist(a, b) - 1e-3);
        // Path and field measure the same geodesic.
        assert!((l - d).abs() <= 0.03 * d + 0.05, "path {l} vs field {d}");
        found += 1;
    }
    assert_eq!(found, 20);
}

/// The early-stopped march gives the full field's path bit for bit, on generated houses and
/// cluttered rooms, for pairs in any component (unreachable goals included), with the default
/// margin and with none (the stop test then fails more often and looks again farther out).
#[test]
fn early_stopped_shortest_path_equals_the_full_fields() {
    use rand::Rng;
    let gen = gvln_scenes::gen::HouseGenerator::new(gvln_scenes::gen::HouseSpec::default()).unwrap();
    let mut scenes: Vec<Scene> = (0..3u64).map(|seed| gen.generate(seed).unwrap()).collect();
    scenes.push(cluttered(5));
    let mut rng = Pcg64Mcg::seed_from_u64(21);
    let (mut early, mut full, mut none) = (0, 0, 0);
    for s in &scenes {
        let g = NavGrid::build(s, &cfg(0.15)).unwrap();
        for k in 0..40 {
            let a = g.sample_navigable(&mut rng, None).unwrap();
            let b = if k % 4 == 0 {
                // a short leg, as the replay's dense route asks for
                let p = [a[0] + rng.random_range(-2.0..2.0), a[1] + rng.random_range(-2.0..2.0)];
                if !g.is_navigable(p) {
                    continue;
                }
                p
            } else {
                g.sample_navigable(&mut rng, None).unwrap()
            };
            let want = DistanceField::from_goal(&g, b).ok().and_then(|f| f.path_from(&g, a));
            let bits = |p: &Option<Vec<[f32; 2]>>| {
                p.as_ref()
                    .map(|v| v.iter().map(|q| q.map(f32::to_bits)).collect::<Vec<_>>())
            };
            for margin in [0.0, distance_field::EARLY_STOP_MARGIN_CELLS] {
                let (got, stopped) = DistanceField::shortest_path_with_margin(&g, a, b, margin);
                assert_eq!(bits(&got), bits(&want), "{a:?} -> {b:?}, margin {margin}");
                early += usize::from(stopped);
                full += usize::from(!stopped && want.is_some());
            }
            none += usize::from(want.is_none());
            assert_eq!(bits(&g.shortest_path(a, b)), bits(&want));
        }
    }
    eprintln!("{early} early stops, {full} full marches with a path, {none} unreachable");
    assert!(early > 100 && none > 0, "{early} early stops, {none} unreachable pairs");
}

#[test]
fn sealed_room_is_unreachable() {
    let mut s = open_floor(10.0, 10.0);
    wall_x(&mut s, 3.0, 7.0, 3.0);
    wall_x(&mut s, 3.0, 7.0, 7.0);
    wall_y(&mut s, 3.0, 7.0, 3.0);
    wall_y(&mut s, 3.0, 7.0, 7.0);
    let g = NavGrid::build(&s, &cfg(0.1)).unwrap();
    assert_eq!(g.num_components(), 2);
    let (inside, outside) = ([5.0, 5.0], [1.0, 1.0]);
    assert_ne!(g.component_of(inside), g.component_of(outside));
    let f = DistanceField::from_goal(&g, inside).unwrap();
    assert_eq!(f.distance_m(outside), None);
    assert!(f.distance_m([4.0, 6.0]).is_some());
    assert_eq!(g.geodesic_distance(outside, inside), None);
    assert_eq!(g.shortest_path(outside, inside), None);
    assert!(g.shortest_path([4.0, 4.0], inside).is_some());
    // The outer ring is larger than the 3.8 x 3.8 interior.
    assert_eq!(g.largest_component(), g.component_of(outside));
    // A goal in a wall is an error, not a panic; snapping fixes it.
    let err = DistanceField::from_goal(&g, [3.0, 5.0]).unwrap_err().to_string();
    assert!(err.contains("non-navigable"), "{err}");
    assert!(DistanceField::from_goal(&g, [11.0, 5.0]).is_err());
    assert!(DistanceField::from_goal(&g, [f32::NAN, 5.0]).is_err());
    let snapped = g.snap([3.0, 5.0], None).unwrap();
    assert!(g.is_navigable(snapped));
    // Into the inside component: just inside the wall's inflated band (0.05 + 0.1 from x = 3).
    let snapped_in = g.snap([3.0, 5.0], g.component_of(inside)).unwrap();
    assert_eq!(g.component_of(snapped_in), g.component_of(inside));
    assert!(
        snapped_in[0] > 3.15 && snapped_in[0] < 3.15 + g.cell_m() * 1.01,
        "{snapped_in:?}"
    );
}

/// Distance from `p` to a rectangle given by its four corners, by edge distances and a winding
/// test (independent of the grid's local-frame formula).
fn dist_to_polygon(p: [f64; 2], poly: &[[f64; 2]; 4]) -> f64 {
    let mut inside = true;
    let mut best = f64::INFINITY;
    for k in 0..4 {
        let (a, b) = (poly[k], poly[(k + 1) % 4]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let (px, py) = (p[0] - a[0], p[1] - a[1]);
        if ex * py - ey * px < 0.0 {
            inside = false;
        }
        let t = ((px * ex + py * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
        best = best.min((px - t * ex).hypot(py - t * ey));
    }
    if inside {
        0.0
    } else {
        best
    }
}

fn corners(c: [f32; 3], half: [f32; 3], yaw: f32) -> [[f64; 2]; 4] {
    let (s, co) = (yaw as f64).sin_cos();
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(sx, sy): (f64, f64)| {
        let (lx, ly) = (sx * half[0] as f64, sy * half[1] as f64);
        [c[0] as f64 + co * lx - s * ly, c[1] as f64 + s * lx + co * ly]
    })
}

#[test]
fn grid_matches_analytic_footprints() {
    let mut s = open_floor(6.0, 6.0);
    let (bc, bh, byaw) = ([2.0, 2.5, 0.5], [0.7, 0.3, 0.5], 0.6);
    add(&mut s, "table", true, vec![part_box(bc, bh, byaw)]);
    let (cc, cr) = ([4.5, 4.0, 0.4], 0.35);
    add(&mut s, "stool", true, vec![part_cyl(cc, cr, 0.4)]);
    // A rug does not collide; a lintel above the agent and a threshold below max_climb don't count.
    add(
        &mut s,
        "rug",
        false,
        vec![part_box([4.5, 1.5, 0.005], [1.0, 0.8, 0.005], 0.0)],
    );
    add(
        &mut s,
        "wall",
        true,
        vec![part_box([1.5, 5.0, 2.35], [1.0, 0.05, 0.25], 0.0)],
    );
    add(
        &mut s,
        "threshold",
        true,
        vec![part_box([4.0, 5.5, 0.05], [0.6, 0.05, 0.05], 0.0)],
    );
    let r = 0.2;
    let g = NavGrid::build(&s, &cfg(r)).unwrap();
    let poly = corners(bc, bh, byaw);
    let (mut blocked, mut free) = (0, 0);
    for j in 0..g.height() {
        for i in 0..g.width() {
            let p = g.cell_center(i, j);
            let p64 = [p[0] as f64, p[1] as f64];
            let d_box = dist_to_polygon(p64, &poly);
            let d_cyl = ((p64[0] - cc[0] as f64).hypot(p64[1] - cc[1] as f64) - cr as f64).max(0.0);
            let d = d_box.min(d_cyl);
            let nav = g.is_cell_navigable(i, j);
            if d < r as f64 - 1e-4 {
                assert!(!nav, "cell {p:?} at {d} m from an obstacle is navigable");
                blocked += 1;
            } else if d > r as f64 + 1e-4 {
                // (stricter than the `r + one cell diagonal` the grid is specified to)
                assert!(nav, "cell {p:?} at {d} m from the nearest obstacle is blocked");
                free += 1;
            }
        }
    }
    assert!(blocked > 300 && free > 10_000, "{blocked} {free}");
    assert!(g.is_navigable([4.5, 1.5]) && g.is_navigable([1.5, 5.0]) && g.is_navigable([4.0, 5.5]));
    // A taller agent hits the lintel; a lower max_climb hits the threshold.
    let tall = NavGrid::build(
        &s,
        &NavGridConfig {
            agent_height_m: 2.2,
            ..cfg(r)
        },
    )
    .unwrap();
    assert!(!tall.is_navigable([1.5, 5.0]));
    let low = NavGrid::build(
        &s,
        &NavGridConfig {
            max_climb_m: 0.05,
            ..cfg(r)
        },
    )
    .unwrap();
    assert!(!low.is_navigable([4.0, 5.5]));
}

#[test]
fn floor_support_is_required() {
    let mut s = Scene::empty("f", Rect::new([0.0, 0.0], [4.0, 2.0]), 2.6);
    // Left half: a floor at z = 0; right half: a slab 0.5 m down (a pit), not within max_climb.
    add(
        &mut s,
        "floor",
        false,
        vec![part_box([1.0, 1.0, -0.025], [1.0, 1.0, 0.025], 0.0)],
    );
    add(
        &mut s,
        "floor",
        false,
        vec![part_box([3.0, 1.0, -0.525], [1.0, 1.0, 0.025], 0.0)],
    );
    let g = NavGrid::build(&s, &cfg(0.1)).unwrap();
    assert!(g.is_navigable([0.5, 1.0]) && g.is_navigable([1.97, 1.0]));
    assert!(!g.is_navigable([2.03, 1.0]) && !g.is_navigable([3.0, 1.0]));
    assert!(
        (g.navigable_area_m2() - 2.0 * 2.0).abs() < 1e-3,
        "{}",
        g.navigable_area_m2()
    );
    // Huge grids are refused with the field named.
    let err = NavGrid::build(
        &s,
        &NavGridConfig {
            cell_m: 1e-4,
            ..cfg(0.1)
        },
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("`cell_m`"), "{err}");
}

#[test]
fn no_corner_cutting_between_diagonal_cells() {
    // Two boxes touching at a corner leave a diagonal pinch a point agent could only cut through.
    let mut s = open_floor(2.0, 2.0);
    add(
        &mut s,
        "box",
        true,
        vec![part_box([0.5, 0.5, 0.5], [0.5, 0.5, 0.5], 0.0)],
    );
    add(
        &mut s,
        "box",
        true,
        vec![part_box([1.5, 1.5, 0.5], [0.5, 0.5, 0.5], 0.0)],
    );
    let g = NavGrid::build(&s, &cfg(0.0)).unwrap();
    assert_eq!(
        g.num_components(),
        2,
        "the pinch must not connect the two free quadrants"
    );
}

#[test]
fn sampling_is_seeded_and_in_component() {
    let mut s = open_floor(10.0, 10.0);
    wall_y(&mut s, 0.0, 10.0, 4.0);
    let g = NavGrid::build(&s, &cfg(0.1)).unwrap();
    let c = g.component_of([2.0, 5.0]).unwrap();
    let draw = |seed| {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        (0..50)
            .map(|_| g.sample_navigable(&mut rng, Some(c)).unwrap())
            .collect::<Vec<_>>()
    };
    let a = draw(3);
    assert_eq!(a, draw(3));
    assert_ne!(a, draw(4));
    assert!(a.iter().all(|p| g.component_of(*p) == Some(c) && p[0] < 4.0));
    assert_eq!(g.largest_component(), g.component_of([7.0, 5.0]));
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    assert_eq!(g.sample_navigable(&mut rng, Some(99)), None);
}

fn peer_box_house() -> Scene {
    crate::physics::test_support::peer_box_house().to_scene()
}

#[test]
fn box_house_rooms_are_connected_and_area_is_plausible() {
    let s = peer_box_house();
    let r = 0.18;
    let g = NavGrid::build(&s, &cfg(r)).unwrap();
    let big = g.largest_component().unwrap();
    // Room centres of the peer layout (walls at x = 4, 8 south of y = 6 and x = 6 north of it).
    for (name, c) in [
        ("sw", [2.0, 3.0]),
        ("s", [6.0, 3.0]),
        ("se", [10.0, 3.0]),
        ("nw", [3.0, 8.0]),
        ("ne", [9.0, 8.0]),
    ] {
        let p = g.snap(c, Some(big)).unwrap();
        assert!(
            dist(p, c) < 1.0,
            "room {name}: the big component is {} m from its centre",
            dist(p, c)
        );
    }
    // Independent count: every cell centre against every part, brute force.
    let mut count = 0usize;
    for j in 0..g.height() {
        for i in 0..g.width() {
            let p = g.cell_center(i, j);
            let p64 = [p[0] as f64, p[1] as f64];
            let mut floor = false;
            let mut hit = false;
            for o in &s.objects {
                for part in &o.parts {
                    let Shape::Box { half_extents_m } = part.shape else {
                        continue;
                    };
                    let d = dist_to_polygon(p64, &corners(part.center_m, half_extents_m, part.yaw_rad));
                    let (bot, top) = (
                        part.center_m[2] - half_extents_m[2],
                        part.center_m[2] + half_extents_m[2],
                    );
                    if o.category == "floor" && top.abs() <= 0.2 && d == 0.0 {
                        floor = true;
                    }
                    if o.collides && bot < 1.5 && top > 0.2 && d < r as f64 {
                        hit = true;
                    }
                }
            }
            count += (floor && !hit) as usize;
        }
    }
    let area = g.navigable_area_m2();
    let brute = count as f32 * g.cell_m() * g.cell_m();
    assert!(
        (area - brute).abs() <= 0.002 * brute,
        "grid {area} m² vs brute force {brute} m²"
    );
    // Bounds: the floor minus the sum of every blocking footprint's Minkowski sum with the
    // agent disc (areas add up at most), and the floor minus the bare wall footprints.
    let floor_area = 12.0 * 10.0;
    let (mut inflated, mut walls) = (0.0, 0.0);
    for o in s.objects.iter().filter(|o| o.collides) {
        for part in &o.parts {
            let Shape::Box {
                half_extents_m: [hx, hy, _],
            } = part.shape
            else {
                continue;
            };
            inflated += 4.0 * hx * hy + 4.0 * (hx + hy) * r + std::f32::consts::PI * r * r;
            if o.category == "wall" {
                walls += 4.0 * hx * hy;
            }
        }
    }
    assert!(
        area >= floor_area - inflated && area < floor_area - walls,
        "{area}: {inflated} {walls}"
    );
    eprintln!(
        "box house: navigable {area} m², bounds [{}, {}]",
        floor_area - inflated,
        floor_area - walls
    );
    let total: usize = (0..g.num_components() as u32).map(|c| g.component_size(c)).sum();
    assert!(g.component_size(big) as f32 > 0.9 * total as f32);
}

/// Whether some cell of component `c` lies in the central half (by width and depth) of `r`.
fn central_region_in(g: &NavGrid, r: &Rect, c: u32) -> bool {
    let [cx, cy] = r.center_m();
    let (hw, hd) = (r.width_m() / 4.0, r.depth_m() / 4.0);
    let (Some((i0, j0)), Some((i1, j1))) = (g.cell_of([cx - hw, cy - hd]), g.cell_of([cx + hw, cy + hd])) else {
        return false;
    };
    (j0..=j1).any(|j| (i0..=i1).any(|i| g.component_labels()[j * g.width() + i] == c))
}

#[test]
fn generated_houses_have_every_room_in_the_largest_component() {
    let gen = gvln_scenes::gen::HouseGenerator::new(gvln_scenes::gen::HouseSpec::default()).unwrap();
    let mut checked = 0;
    for (radius, seeds) in [(0.1, 0..20u64), (0.18, 100..105)] {
        for seed in seeds {
            let s = gen.generate(seed).unwrap();
            let g = NavGrid::build(&s, &cfg(radius)).unwrap();
            let big = g.largest_component().unwrap();
            assert!(!s.rooms.is_empty(), "seed {seed}: a generated house has rooms");
            checked += s.rooms.len();
            for room in &s.rooms {
                let r = room
                    .rects
                    .iter()
                    .max_by(|a, b| a.area_m2().total_cmp(&b.area_m2()))
                    .unwrap();
                assert!(
                    central_region_in(&g, r, big),
                    "seed {seed}, radius {radius}: the centre of {} ({r:?}) is not in the largest component",
                    room.name
                );
            }
        }
    }
    eprintln!("{checked} rooms checked");
    assert!(checked >= 25 * 3);
}

fn cluttered(seed: u64) -> Scene {
    use rand::Rng;
    let mut s = open_floor(8.0, 8.0);
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    for _ in 0..30 {
        let c = [rng.random_range(0.5..7.5), rng.random_range(0.5..7.5), 0.4];
        let half = [rng.random_range(0.05..0.6), rng.random_range(0.05..0.4), 0.4];
        let yaw = rng.random_range(0.0..3.0);
        add(&mut s, "box", true, vec![part_box(c, half, yaw)]);
    }
    s
}

#[test]
fn clear_segments_only_touch_navigable_cells() {
    use rand::Rng;
    let g = NavGrid::build(&cluttered(11), &cfg(0.1)).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(12);
    let mut clear = 0;
    for _ in 0..400 {
        let a = [rng.random_range(0.0..8.0), rng.random_range(0.0..8.0)];
        let len = rng.random_range(0.01..3.0f32);
        let t = rng.random_range(0.0..std::f32::consts::TAU);
        let b = [a[0] + len * t.cos(), a[1] + len * t.sin()];
        if g.segment_clear(a, b) {
            clear += 1;
            assert_path_navigable(&g, &[a, b]);
        }
    }
    assert!(clear > 50, "{clear}");
    // Axis-aligned and exactly diagonal segments through cell corners.
    let c = g.cell_m();
    for k in 0..40 {
        let a = [1.0 + k as f32 * 0.1, 1.0];
        for b in [[a[0], 6.0], [a[0] + 3.0 * c * 10.0, 1.0 + 3.0 * c * 10.0]] {
            if g.segment_clear(a, b) {
                assert_path_navigable(&g, &[a, b]);
            }
        }
    }
    assert!(
        !g.segment_clear([1.0, 1.0], [9.0, 1.0]),
        "leaving the grid is not clear"
    );
}

#[test]
fn field_is_continuous_along_a_walk() {
    // The geodesic distance is 1-Lipschitz; the interpolated field may be steeper next to obstacles
    // (first-order fast marching there) but an agent stepping 1 cm never sees a jump.
    let g = NavGrid::build(&cluttered(5), &cfg(0.1)).unwrap();
    let big = g.largest_component();
    let goal = g.snap([4.0, 4.0], big).unwrap();
    let f = DistanceField::from_goal(&g, goal).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(6);
    let mut worst: f32 = 0.0;
    for _ in 0..10 {
        let a = g.sample_navigable(&mut rng, big).unwrap();
        let path = f.path_from(&g, a).unwrap();
        let mut prev: Option<f32> = None;
        let mut last = a;
        let step = 0.01;
        for w in path.windows(2) {
            let n = (dist(w[0], w[1]) / step).ceil().max(1.0) as usize;
            for s in 0..=n {
                let t = s as f32 / n as f32;
                let p = [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
                let d = f.distance_m(p).expect("points on the path are reachable");
                if let Some(q) = prev {
                    let dt = dist(p, last);
                    if dt > 1e-4 {
                        worst = worst.max((d - q).abs() / dt);
                    }
                    assert!((d - q).abs() <= 2.0 * dt + 1e-4, "jump {q} -> {d} over {dt} m at {p:?}");
                }
                last = p;
                prev = Some(d);
            }
        }
        // Walking the path ends at the goal with distance ~0.
        assert!(prev.unwrap() < 1e-3);
    }
    eprintln!("walk: steepest field slope {worst:.3} (true geodesic: <= 1)");
}
