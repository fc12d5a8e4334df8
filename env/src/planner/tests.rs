//! Planner tests against independent truths: the true grid's connected components (oracle), an
//! independent Dijkstra (the `pathfinding` crate) on the same 8-connected graph, A* from scratch
//! for D* Lite after map changes, dense sampling of every path segment against the inflated grid,
//! and hand-worked straight-line / octile lengths on an empty grid.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use gvln_scenes::{HouseGenerator, HouseSpec};
use gvln_sim::math::Vec3;
use gvln_sim::nav::NavGrid;
use gvln_sim::robot::{AgentConfig, PlanarPose};

use super::*;
use crate::executor::LocalMap;

fn house(seed: u64) -> NavGrid {
    let scene = HouseGenerator::new(HouseSpec::default())
        .unwrap()
        .generate(seed)
        .unwrap();
    NavGrid::build(&scene, &AgentConfig::r2r_ce().nav_grid_config()).unwrap()
}

/// A random point inside a random navigable cell (not only cell centres).
fn nav_point(grid: &NavGrid, rng: &mut Pcg64Mcg, component: Option<u32>) -> [f32; 2] {
    let c = grid.sample_navigable(rng, component).unwrap();
    let h = 0.45 * grid.cell_m();
    [c[0] + rng.random_range(-h..h), c[1] + rng.random_range(-h..h)]
}

/// Every segment sampled every 1/8 cell: no sample lies in a blocked cell (or off the grid).
fn assert_clear(occ: &OccupancyGrid, path: &[[f32; 2]], what: &str) {
    let step = occ.cell_m() / 8.0;
    for (k, w) in path.windows(2).enumerate() {
        let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        let n = (len / step).ceil().max(1.0) as usize;
        for s in 0..=n {
            let t = s as f32 / n as f32;
            let p = [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
            assert!(
                !occ.blocked_at(p),
                "{what}: segment {k} {w:?} crosses a blocked cell at {p:?}"
            );
        }
    }
}

fn request(occ: &OccupancyGrid, s: [f32; 2], g: [f32; 2], unknown_cost: f32) -> PlanRequest<'_> {
    PlanRequest {
        grid: occ,
        start: PlanarPose::new(s[0], s[1], 0.0),
        goal_m: g,
        unknown_cost,
    }
}

fn planners(grid: &Arc<NavGrid>, goal: [f32; 2]) -> Vec<(&'static str, Box<dyn Planner>)> {
    let case = CaseInfo {
        true_grid: grid.clone(),
        goal_m: goal,
        seed: 0,
    };
    BuiltinPlanner::ALL
        .iter()
        .map(|p| (BuiltinPlanner::name(*p), p.make(&case).unwrap()))
        .collect()
}

/// The independent optimum: Dijkstra (the `pathfinding` crate) on the 8-connected graph with the
/// A*'s step costs, written out here from the definition.
fn dijkstra_cost(occ: &OccupancyGrid, s: (usize, usize), g: (usize, usize), unknown_cost: f32) -> Option<u32> {
    let unknown = (unknown_cost * 1000.0) as u32;
    let succ = |&(i, j): &(usize, usize)| {
        let mut out = Vec::new();
        for di in -1i64..=1 {
            for dj in -1i64..=1 {
                if (di, dj) == (0, 0) {
                    continue;
                }
                let (a, b) = (i as i64 + di, j as i64 + dj);
                let ok = |x: i64, y: i64| occ.passable(x, y);
                if !ok(a, b) || (di != 0 && dj != 0 && !(ok(a, j as i64) && ok(i as i64, b))) {
                    continue;
                }
                let step = if di != 0 && dj != 0 { 1414 } else { 1000 };
                let unit = if occ.get(a as usize, b as usize) == UNKNOWN {
                    unknown
                } else {
                    1000
                };
                out.push(((a as usize, b as usize), step * unit / 1000));
            }
        }
        out
    };
    if s != g && !occ.passable(g.0 as i64, g.1 as i64) {
        return None;
    }
    pathfinding::prelude::dijkstra(&s, succ, |c| *c == g).map(|(_, c)| c)
}

/// Make a fraction of the free cells unknown (cost factor > 1), deterministically.
fn sprinkle_unknown(occ: &mut OccupancyGrid, rng: &mut Pcg64Mcg, fraction: f64) {
    for j in 0..occ.height() {
        for i in 0..occ.width() {
            if occ.get(i, j) == FREE && rng.random_bool(fraction) {
                occ.set(i, j, UNKNOWN);
            }
        }
    }
}

#[test]
fn on_a_fully_known_map_every_planner_finds_a_path_exactly_when_the_oracle_does() {
    let mut found = 0;
    let mut none = 0;
    for (h, seed) in [1_000_000u64, 1_000_001, 1_000_002].into_iter().enumerate() {
        let grid = Arc::new(house(seed));
        let occ = OccupancyGrid::from_nav_grid(&grid);
        let mut rng = Pcg64Mcg::seed_from_u64(h as u64);
        // Goals inside walls / furniture (floor under them, not navigable).
        let walls: Vec<usize> = (0..grid.width() * grid.height())
            .filter(|&k| grid.floor_mask()[k] && !grid.navigable_mask()[k])
            .collect();
        let big = grid.largest_component().unwrap();
        for k in 0..10 {
            let s = nav_point(&grid, &mut rng, Some(big));
            let g = match k % 5 {
                // inside a wall
                3 => {
                    let c = walls[rng.random_range(0..walls.len())];
                    grid.cell_center(c % grid.width(), c / grid.width())
                }
                // anywhere navigable, often another component when the house has several
                4 => {
                    let c = rng.random_range(0..grid.num_components() as u32);
                    nav_point(&grid, &mut rng, Some(c))
                }
                _ => nav_point(&grid, &mut rng, Some(big)),
            };
            let connected = grid.component_of(g).is_some() && grid.component_of(s) == grid.component_of(g);
            for (name, mut p) in planners(&grid, g) {
                let path = p.plan(&request(&occ, s, g, 2.0)).unwrap();
                assert_eq!(
                    path.is_some(),
                    connected,
                    "house {seed} {name}: {s:?} -> {g:?} connected = {connected}"
                );
                if let Some(path) = path {
                    assert_eq!(path[0], s, "{name} starts at the start");
                    assert_eq!(*path.last().unwrap(), g, "{name} ends at the goal");
                    assert_clear(&occ, &path, name);
                    found += 1;
                } else {
                    none += 1;
                }
            }
        }
    }
    assert!(
        found >= 60 && none >= 20,
        "both outcomes exercised: {found} paths, {none} no-paths"
    );
}

#[test]
fn astar_and_dstar_lite_costs_equal_an_independent_dijkstra() {
    for (h, seed) in [1_000_003u64, 1_000_004].into_iter().enumerate() {
        let grid = house(seed);
        let mut occ = OccupancyGrid::from_nav_grid(&grid);
        let mut rng = Pcg64Mcg::seed_from_u64(10 + h as u64);
        sprinkle_unknown(&mut occ, &mut rng, 0.3);
        let big = grid.largest_component().unwrap();
        for _ in 0..6 {
            let s = occ.cell_of(nav_point(&grid, &mut rng, Some(big))).unwrap();
            let g = occ.cell_of(nav_point(&grid, &mut rng, Some(big))).unwrap();
            for unknown_cost in [1.0f32, 2.0, 3.5] {
                let want = dijkstra_cost(&occ, s, g, unknown_cost);
                assert!(want.is_some());
                let (cells, got) = GridAStar::plan_cells(&occ, s, g, unknown_cost).unwrap();
                assert_eq!(Some(got), want, "A* {s:?} -> {g:?} at unknown cost {unknown_cost}");
                assert_eq!((cells[0], *cells.last().unwrap()), (s, g));
                let (_, d) = DStarLite::new().plan_cells(&occ, s, g, unknown_cost).unwrap();
                assert_eq!(Some(d as u32), want, "D* Lite {s:?} -> {g:?}");
            }
        }
    }
}

#[test]
fn dstar_lite_after_map_changes_costs_what_astar_from_scratch_does() {
    let grid = house(1_000_005);
    let mut occ = OccupancyGrid::from_nav_grid(&grid);
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    sprinkle_unknown(&mut occ, &mut rng, 0.5);
    let big = grid.largest_component().unwrap();
    let mut agreed_some = 0;
    for _episode in 0..3 {
        let mut s = occ.cell_of(nav_point(&grid, &mut rng, Some(big))).unwrap();
        let g = occ.cell_of(nav_point(&grid, &mut rng, Some(big))).unwrap();
        let mut work = occ.clone();
        let mut d = DStarLite::new();
        let mut fresh_expansions = 0;
        for round in 0..8 {
            let inc = d.plan_cells(&work, s, g, 2.0);
            let scratch = GridAStar::plan_cells(&work, s, g, 2.0);
            assert_eq!(
                inc.as_ref().map(|x| x.1),
                scratch.as_ref().map(|x| x.1 as u64),
                "round {round}: D* Lite vs A* from scratch"
            );
            let mut fresh = DStarLite::new();
            let _ = fresh.plan_cells(&work, s, g, 2.0);
            fresh_expansions += fresh.expansions();
            let Some((path, _)) = inc else { break };
            agreed_some += 1;
            // Block a disc on the path ahead (new depth saw an obstacle), reveal unknown cells as
            // free or blocked elsewhere, and move the start a few cells along the path.
            let c = path[path.len() / 2];
            for dj in -3i64..=3 {
                for di in -3i64..=3 {
                    let (a, b) = (c.0 as i64 + di, c.1 as i64 + dj);
                    if di * di + dj * dj <= 9 && work.passable(a, b) && (a as usize, b as usize) != g {
                        work.set(a as usize, b as usize, BLOCKED);
                    }
                }
            }
            // as depth does: reveal unknown cells within 1.5 m (30 cells) of the agent
            for _ in 0..400 {
                let (i, j) = (
                    (s.0 as i64 + rng.random_range(-30..=30)).clamp(0, work.width() as i64 - 1) as usize,
                    (s.1 as i64 + rng.random_range(-30..=30)).clamp(0, work.height() as i64 - 1) as usize,
                );
                if work.get(i, j) == UNKNOWN {
                    work.set(i, j, if rng.random_bool(0.8) { FREE } else { BLOCKED });
                }
            }
            s = path[(path.len() / 4).min(path.len() - 1)];
            if work.get(s.0, s.1) == BLOCKED {
                break;
            }
        }
        assert!(
            d.expansions() < fresh_expansions,
            "incremental: {} expansions vs {fresh_expansions} from scratch",
            d.expansions()
        );
    }
    assert!(agreed_some >= 10, "{agreed_some} rounds with a path");
}

#[test]
fn on_an_empty_grid_lengths_are_the_hand_worked_ones() {
    let occ = OccupancyGrid::new(40, 30, 0.1, [-2.0, -1.0], vec![FREE; 1200]).unwrap();
    let (s, g) = ([-1.95, -0.95], [1.85, 1.75]); // cells (0, 0) and (38, 27)
                                                 // A*: octile cost, 27 diagonal + 11 straight steps, exactly.
    let (_, c) = GridAStar::plan_cells(&occ, (0, 0), (38, 27), 1.0).unwrap();
    assert_eq!(c, 27 * 1414 + 11 * 1000);
    // Theta*: one straight segment between the centres, whose length it reports.
    let (cells, len) = ThetaStar::plan_cells(&occ, (0, 0), (38, 27), 1.0).unwrap();
    assert_eq!(cells, vec![(0, 0), (38, 27)]);
    assert!((len - 38f64.hypot(27.0)).abs() < 1e-4, "{len}");
    let path = ThetaStar.plan(&request(&occ, s, g, 2.0)).unwrap().unwrap();
    assert_eq!(path, vec![s, g]);
    // a wall x = 2.0 m .. 2.1 (cell 20) from y = -1 up to 1.5 m (row 24): Theta* bends at its end
    let mut walled = occ.clone();
    for j in 0..25 {
        walled.set(20, j, BLOCKED);
    }
    let path = ThetaStar
        .plan(&request(&walled, [-1.0, -0.5], [1.5, -0.5], 1.0))
        .unwrap()
        .unwrap();
    assert_clear(&walled, &path, "theta* round a wall");
    let len: f32 = path
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    // at least the two straight legs to the wall's top corner (0.0..0.1, 1.5) and down again
    let corner = [0.05f32, 1.5];
    let lower = (corner[0] + 1.0).hypot(corner[1] + 0.5) + (1.5 - corner[0]).hypot(corner[1] + 0.5);
    assert!(len >= lower - 0.1 && len <= lower + 0.3, "{len} vs {lower}");
    // unknown cells cost more: straight through an unknown band is dearer than around it?
    let mut band = occ.clone();
    for j in 0..30 {
        band.set(10, j, UNKNOWN);
    }
    let (_, c) = ThetaStar::plan_cells(&band, (0, 5), (20, 5), 3.0).unwrap();
    assert!((c - 22.0).abs() < 1e-4, "one cell of 20 at factor 3: {c}");
    assert!(OccupancyGrid::new(2, 2, 0.1, [0.0, 0.0], vec![0, 1, 2, 3]).is_err());
    assert!(OccupancyGrid::new(2, 2, 0.1, [0.0, 0.0], vec![0; 3]).is_err());
}

#[test]
fn segment_clear_is_conservative_against_dense_sampling() {
    let mut rng = Pcg64Mcg::seed_from_u64(9);
    let (w, h) = (30usize, 20usize);
    let mut cells = vec![FREE; w * h];
    for v in cells.iter_mut() {
        if rng.random_bool(0.08) {
            *v = BLOCKED;
        }
    }
    let occ = OccupancyGrid::new(w, h, 0.05, [1.0, 2.0], cells).unwrap();
    let mut clear = 0;
    for _ in 0..3000 {
        let p = |rng: &mut Pcg64Mcg| [1.0 + rng.random_range(0.0..1.5), 2.0 + rng.random_range(0.0..1.0)];
        let (a, b) = (p(&mut rng), p(&mut rng));
        let (a, b) = if rng.random_bool(0.2) {
            // exact cell corners and centres: the degenerate cases of the walk
            let snap = |q: [f32; 2], half: bool| {
                let o = if half { 0.025 } else { 0.0 };
                [
                    ((q[0] - 1.0) / 0.05).round() * 0.05 + 1.0 + o,
                    ((q[1] - 2.0) / 0.05).round() * 0.05 + 2.0 + o,
                ]
            };
            (snap(a, rng.random_bool(0.5)), snap(b, rng.random_bool(0.5)))
        } else {
            (a, b)
        };
        if !occ.contains(a) || !occ.contains(b) {
            continue;
        }
        if occ.segment_clear(a, b) {
            clear += 1;
            assert_clear(&occ, &[a, b], "segment_clear");
            let c = occ.segment_cost(a, b, 1.0).unwrap();
            let len = ((b[0] - a[0]) as f64).hypot((b[1] - a[1]) as f64) / 0.05;
            assert!((c - len).abs() < 1e-4 * len.max(1.0), "cost {c} vs length {len}");
        }
    }
    assert!(clear > 300, "{clear}");
}

#[test]
fn local_map_grid_inflates_keeps_the_start_free_and_pads_to_the_goal() {
    let mut m = LocalMap::new(0.05, [0.0, 0.0], 2.0);
    m.add_floor(Vec3::new(0.3, 0.0, 0.0));
    m.add_obstacle(Vec3::new(0.52, 0.52, 0.5));
    m.add_obstacle(Vec3::new(0.0, 0.12, 0.5));
    let occ = OccupancyGrid::from_local_map(&m, 0.15, [0.0, 0.0], 0.2, &[[3.0, -2.0]], 0.5);
    // cells keep their world positions; the goal plus 0.5 m is inside
    assert!(occ.contains([3.45, -2.45]) && occ.contains([-0.99, 0.99]));
    assert_eq!(occ.get_at([0.3, 0.0]), FREE);
    assert_eq!(occ.get_at([3.0, -2.0]), UNKNOWN);
    // within 0.15 m of the obstacle cell centre (0.525, 0.525): blocked; beyond: not
    assert_eq!(occ.get_at([0.525 + 0.1, 0.525 + 0.05]), BLOCKED);
    assert_eq!(occ.get_at([0.525 + 0.2, 0.525]), UNKNOWN);
    // near the start only the obstacle cell itself blocks, not its inflation
    assert_eq!(occ.get_at([0.0, 0.12]), BLOCKED);
    assert_eq!(occ.get_at([0.0, 0.02]), UNKNOWN);
    let far = OccupancyGrid::from_local_map(&m, 0.15, [2.0, 2.0], 0.2, &[], 0.0);
    assert_eq!(
        far.get_at([0.0, 0.02]),
        BLOCKED,
        "without the start nearby the inflation blocks"
    );
}
