//! Planning time per call of the bench's planners on a 50 m x 50 m grid at 5 cm (1000 x 1000 cells,
//! 300 seeded box obstacles, a third of the free cells unknown), corner to corner. The peer is the
//! executor's A* from scratch, measured in the same run: Theta* shows what any-angle costs, D* Lite
//! from scratch what its bookkeeping costs, and D* Lite re-planning after a local change near the
//! moving agent (the bench's common case) what incremental repair saves.

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use gvln_env::planner::{DStarLite, GridAStar, OccupancyGrid, ThetaStar, BLOCKED, FREE, UNKNOWN};

const N: usize = 1000;

fn b_grid_50m() -> OccupancyGrid {
    let mut rng = Pcg64Mcg::seed_from_u64(50);
    let mut cells = vec![FREE; N * N];
    for v in cells.iter_mut() {
        if rng.random_bool(0.33) {
            *v = UNKNOWN;
        }
    }
    for _ in 0..300 {
        let (x, y) = (rng.random_range(0..N), rng.random_range(0..N));
        let (w, h) = (rng.random_range(4..40), rng.random_range(4..40));
        for j in y..(y + h).min(N) {
            for i in x..(x + w).min(N) {
                cells[j * N + i] = BLOCKED;
            }
        }
    }
    // keep the corners free
    for j in 0..30 {
        for i in 0..30 {
            cells[j * N + i] = FREE;
            cells[(N - 1 - j) * N + (N - 1 - i)] = FREE;
        }
    }
    OccupancyGrid::new(N, N, 0.05, [0.0, 0.0], cells).expect("valid grid")
}

fn bench(c: &mut Criterion) {
    let grid = b_grid_50m();
    let (s, g) = ((10, 10), (N - 10, N - 10));
    let (path, _) = GridAStar::plan_cells(&grid, s, g, 2.0).expect("the corners are connected");
    // The re-planning case: the agent 5 cells along the path, a small obstacle seen just ahead.
    let s2 = path[5];
    let mut changed = grid.clone();
    let c0 = path[12];
    for j in c0.1 - 2..=c0.1 + 2 {
        for i in c0.0 - 2..=c0.0 + 2 {
            changed.set(i, j, BLOCKED);
        }
    }
    let mut primed = DStarLite::new();
    primed.plan_cells(&grid, s, g, 2.0).expect("path");

    let mut group = c.benchmark_group("plan_50m_grid");
    group.sample_size(10);
    group.bench_function("astar", |b| {
        b.iter(|| GridAStar::plan_cells(black_box(&grid), s, g, 2.0))
    });
    group.bench_function("astar_after_change", |b| {
        b.iter(|| GridAStar::plan_cells(black_box(&changed), s2, g, 2.0))
    });
    group.bench_function("theta_star", |b| {
        b.iter(|| ThetaStar::plan_cells(black_box(&grid), s, g, 2.0))
    });
    group.bench_function("dstar_lite_fresh", |b| {
        b.iter(|| DStarLite::new().plan_cells(black_box(&grid), s, g, 2.0))
    });
    group.bench_function("dstar_lite_replan", |b| {
        b.iter_batched(
            || primed.clone(),
            |mut d| d.plan_cells(black_box(&changed), s2, g, 2.0),
            BatchSize::LargeInput,
        )
    });
    group.finish();

    // Ratios against A* in the same run (one timed call each, after criterion's warm-up).
    let time = |f: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..3 {
            f();
        }
        t.elapsed().as_secs_f64() / 3.0
    };
    let astar = time(&mut || {
        black_box(GridAStar::plan_cells(&grid, s, g, 2.0));
    });
    let astar2 = time(&mut || {
        black_box(GridAStar::plan_cells(&changed, s2, g, 2.0));
    });
    let theta = time(&mut || {
        black_box(ThetaStar::plan_cells(&grid, s, g, 2.0));
    });
    let fresh = time(&mut || {
        black_box(DStarLite::new().plan_cells(&grid, s, g, 2.0));
    });
    let mut d = primed.clone();
    let t = Instant::now();
    black_box(d.plan_cells(&changed, s2, g, 2.0));
    let replan = t.elapsed().as_secs_f64();
    println!(
        "plan per call on 1000x1000 cells: A* {:.1} ms; Theta* {:.2}x A*; D* Lite fresh {:.2}x A*; \
         after a local change: A* from scratch {:.1} ms, D* Lite repair {:.2}x that",
        astar * 1e3,
        theta / astar,
        fresh / astar,
        astar2 * 1e3,
        replan / astar2
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
