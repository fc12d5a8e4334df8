//! The navigation grid (pure geometry, `sim::nav`) and the collision world (rapier/parry,
//! `sim::physics`) are built independently from the same scene; they must agree on where the
//! agent fits (issue 2).

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use gvln_scenes::{HouseGenerator, HouseSpec};
use gvln_sim::math::Vec2;
use gvln_sim::nav::NavGrid;
use gvln_sim::physics::PhysicsWorld;
use gvln_sim::robot::AgentConfig;

#[test]
fn navigable_cells_are_free_and_blocked_cells_collide_on_50_houses() {
    let gen = HouseGenerator::new(HouseSpec::default()).unwrap();
    for agent in [AgentConfig::r2r_ce(), AgentConfig::rxr_ce()] {
        let cfg = agent.nav_grid_config();
        let (mut free_checked, mut blocked_checked) = (0, 0);
        for seed in 0..50u64 {
            let scene = gen.generate(seed).unwrap();
            let grid = NavGrid::build(&scene, &cfg).unwrap();
            let physics = PhysicsWorld::from_scene(&scene, &agent).unwrap();
            let mut rng = Pcg64Mcg::seed_from_u64(seed);
            let (w, h) = (grid.width(), grid.height());
            let mut tries = 0;
            let (mut free, mut blocked) = (0, 0);
            while (free < 40 || blocked < 40) && tries < 200_000 {
                tries += 1;
                let (i, j) = (rng.random_range(1..w - 1), rng.random_range(1..h - 1));
                let c = grid.cell_center(i, j);
                let xy = Vec2::new(c[0], c[1]);
                if grid.is_cell_navigable(i, j) && free < 40 {
                    assert!(
                        !physics.agent_overlaps(xy),
                        "house {seed} ({} m agent): navigable cell ({i}, {j}) at {c:?} overlaps {:?}",
                        agent.radius_m,
                        physics.agent_overlapping(xy)
                    );
                    free += 1;
                } else if blocked < 40 {
                    // an interior blocked cell on the floor: it and all 8 neighbours are blocked
                    let k = |i: usize, j: usize| j * w + i;
                    let interior = (0..3).all(|di| {
                        (0..3).all(|dj| {
                            let (a, b) = (i + di - 1, j + dj - 1);
                            grid.floor_mask()[k(a, b)] && grid.blocked_mask()[k(a, b)]
                        })
                    });
                    if interior {
                        assert!(
                            physics.agent_overlaps(xy),
                            "house {seed}: blocked cell ({i}, {j}) at {c:?} is collision-free for the agent"
                        );
                        blocked += 1;
                    }
                }
            }
            free_checked += free;
            blocked_checked += blocked;
        }
        assert!(
            free_checked >= 50 * 40 && blocked_checked >= 50 * 30,
            "{free_checked} free, {blocked_checked} blocked"
        );
    }
}
