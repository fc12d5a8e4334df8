//! Geodesic distance fields: `DistanceField::from_goal` (second-order fast marching) on a 15 m x
//! 15 m floor at 5 cm (90 000 cells) and on generated houses. The peer measured in the same run
//! is a plain 8-connected Dijkstra over the same navigable cells (the ~8 %-off baseline the field
//! replaces), so the printed ratio says what the accuracy costs. Grid building and
//! `shortest_path` (field + descent + line-of-sight smoothing) are timed too.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use gvln_scenes::{HouseGenerator, HouseSpec, Material, Object, Part, Pattern, Rect, Scene, Shape};
use gvln_sim::nav::{DistanceField, NavGrid, NavGridConfig};

fn open_floor(side_m: f32) -> Scene {
    let mut s = Scene::empty("b_open_floor", Rect::new([0.0, 0.0], [side_m, side_m]), 2.6);
    let h = side_m / 2.0;
    s.objects.push(Object {
        id: 1,
        category: "floor".into(),
        room: None,
        position_m: [h, h, 0.0],
        yaw_rad: 0.0,
        collides: false,
        parts: vec![Part {
            shape: Shape::Box {
                half_extents_m: [h, h, 0.025],
            },
            center_m: [h, h, -0.025],
            yaw_rad: 0.0,
            material: Material::new([200, 200, 200], Pattern::Plain),
        }],
    });
    s
}

/// Peer: 8-connected Dijkstra (no corner cutting) from the goal's cell, steps 1 and √2 cells.
fn dijkstra8(grid: &NavGrid, goal: [f32; 2]) -> Vec<f32> {
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let nav = grid.navigable_mask();
    let ok = |i: i64, j: i64| i >= 0 && j >= 0 && i < w && j < h && nav[(j * w + i) as usize];
    let mut d = vec![f32::INFINITY; (w * h) as usize];
    let (gi, gj) = grid.cell_of(goal).expect("goal on grid");
    let g = gj * w as usize + gi;
    d[g] = 0.0;
    let mut heap = BinaryHeap::new();
    heap.push(Reverse(((0.0f32).to_bits() as u64) << 32 | g as u64));
    let c = grid.cell_m();
    while let Some(Reverse(key)) = heap.pop() {
        let k = (key & 0xffff_ffff) as usize;
        if (key >> 32) as u32 != d[k].to_bits() {
            continue;
        }
        let (i, j) = (k as i64 % w, k as i64 / w);
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
            let diag = di != 0 && dj != 0;
            if !ok(i + di, j + dj) || (diag && !(ok(i + di, j) && ok(i, j + dj))) {
                continue;
            }
            let nk = ((j + dj) * w + i + di) as usize;
            let nd = d[k] + if diag { c * std::f32::consts::SQRT_2 } else { c };
            if nd < d[nk] {
                d[nk] = nd;
                heap.push(Reverse((nd.to_bits() as u64) << 32 | nk as u64));
            }
        }
    }
    d
}

fn per_call_ms(mut f: impl FnMut(), secs: f64) -> f64 {
    let t = std::time::Instant::now();
    let mut n = 0u32;
    while t.elapsed().as_secs_f64() < secs {
        f();
        n += 1;
    }
    t.elapsed().as_secs_f64() * 1e3 / n as f64
}

fn nav(c: &mut Criterion) {
    let cfg = NavGridConfig::default();
    let open = NavGrid::build(&open_floor(15.0), &cfg).expect("grid");
    let gen = HouseGenerator::new(HouseSpec::default()).expect("default spec is valid");
    let houses: Vec<Scene> = (0..8).map(|s| gen.generate(s).expect("house")).collect();
    let grids: Vec<NavGrid> = houses.iter().map(|h| NavGrid::build(h, &cfg).expect("grid")).collect();
    let goals: Vec<[f32; 2]> = grids
        .iter()
        .map(|g| {
            let mut rng = <rand_pcg::Pcg64Mcg as rand::SeedableRng>::seed_from_u64(1);
            g.sample_navigable(&mut rng, g.largest_component()).expect("navigable")
        })
        .collect();
    let goal = [7.013, 7.491];

    let mut grp = c.benchmark_group("nav");
    grp.bench_function("fmm_field_open_15m", |b| {
        b.iter(|| black_box(DistanceField::from_goal(&open, black_box(goal)).expect("field")))
    });
    grp.bench_function("peer_dijkstra8_open_15m", |b| {
        b.iter(|| black_box(dijkstra8(&open, black_box(goal))))
    });
    grp.bench_function("fmm_field_houses", |b| {
        b.iter(|| {
            for (g, &q) in grids.iter().zip(&goals) {
                black_box(DistanceField::from_goal(g, q).expect("field"));
            }
        })
    });
    grp.bench_function("peer_dijkstra8_houses", |b| {
        b.iter(|| {
            for (g, &q) in grids.iter().zip(&goals) {
                black_box(dijkstra8(g, q));
            }
        })
    });
    grp.finish();

    // Plain wall-clock figures, independent of criterion's output format.
    let fmm = per_call_ms(|| drop(black_box(DistanceField::from_goal(&open, goal))), 1.5);
    let peer = per_call_ms(|| drop(black_box(dijkstra8(&open, goal))), 1.5);
    println!(
        "nav: field over {} cells: fast marching {fmm:.2} ms, 8-connected Dijkstra {peer:.2} ms; ratio {:.2}",
        open.width() * open.height(),
        fmm / peer
    );
    let build = per_call_ms(|| drop(black_box(NavGrid::build(&houses[0], &cfg))), 1.0);
    let path = per_call_ms(
        || {
            let g = &grids[0];
            let mut rng = <rand_pcg::Pcg64Mcg as rand::SeedableRng>::seed_from_u64(2);
            let a = g.sample_navigable(&mut rng, g.largest_component()).expect("navigable");
            black_box(g.shortest_path(a, goals[0]));
        },
        1.0,
    );
    println!(
        "nav: house 0 ({}x{} cells): grid build {build:.2} ms, shortest_path {path:.2} ms",
        grids[0].width(),
        grids[0].height()
    );
}

criterion_group!(benches, nav);
criterion_main!(benches);
