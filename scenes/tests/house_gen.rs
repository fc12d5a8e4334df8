//! Generated houses checked against independent geometry: part overlaps by the separating-axis
//! test, door clearance zones, and reachability by flood fill on a 5 cm floor raster.

use std::collections::{HashMap, HashSet};

use gvln_scenes::scene::category;
use gvln_scenes::{catalog, HouseGenerator, HouseSpec, Part, Scene, SceneError, Shape};

fn gen() -> HouseGenerator {
    HouseGenerator::new(HouseSpec::default()).unwrap()
}

fn is_structure(cat: &str) -> bool {
    category::STRUCTURE.contains(&cat)
}

/// 2D footprint of a part: an oriented rectangle or a circle.
#[derive(Clone, Copy, Debug)]
enum Foot {
    Rect { c: [f32; 2], h: [f32; 2], yaw: f32 },
    Circle { c: [f32; 2], r: f32 },
}

fn foot(p: &Part) -> (Foot, f32, f32) {
    let c = [p.center_m[0], p.center_m[1]];
    match p.shape {
        Shape::Box { half_extents_m: h } | Shape::Mesh { half_extents_m: h, .. } => (
            Foot::Rect {
                c,
                h: [h[0], h[1]],
                yaw: p.yaw_rad,
            },
            p.center_m[2] - h[2],
            p.center_m[2] + h[2],
        ),
        Shape::Cylinder {
            radius_m,
            half_height_m,
        } => (
            Foot::Circle { c, r: radius_m },
            p.center_m[2] - half_height_m,
            p.center_m[2] + half_height_m,
        ),
    }
}

fn corners(c: [f32; 2], h: [f32; 2], yaw: f32) -> [[f32; 2]; 4] {
    let (s, co) = yaw.sin_cos();
    let mut out = [[0.0; 2]; 4];
    for (k, (sx, sy)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].iter().enumerate() {
        let (x, y) = (sx * h[0], sy * h[1]);
        out[k] = [c[0] + co * x - s * y, c[1] + s * x + co * y];
    }
    out
}

/// Distance from a point to an oriented rectangle (0 inside).
fn point_rect_dist(p: [f32; 2], c: [f32; 2], h: [f32; 2], yaw: f32) -> f32 {
    let (s, co) = yaw.sin_cos();
    let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
    let (lx, ly) = (co * dx + s * dy, -s * dx + co * dy);
    let ex = (lx.abs() - h[0]).max(0.0);
    let ey = (ly.abs() - h[1]).max(0.0);
    (ex * ex + ey * ey).sqrt()
}

/// Whether two footprints overlap by more than `tol` metres (SAT for rectangles).
fn overlap(a: Foot, b: Foot, tol: f32) -> bool {
    match (a, b) {
        (Foot::Circle { c: c1, r: r1 }, Foot::Circle { c: c2, r: r2 }) => {
            ((c1[0] - c2[0]).powi(2) + (c1[1] - c2[1]).powi(2)).sqrt() < r1 + r2 - tol
        }
        (Foot::Rect { c, h, yaw }, Foot::Circle { c: cc, r })
        | (Foot::Circle { c: cc, r }, Foot::Rect { c, h, yaw }) => point_rect_dist(cc, c, h, yaw) < r - tol,
        (Foot::Rect { c: c1, h: h1, yaw: y1 }, Foot::Rect { c: c2, h: h2, yaw: y2 }) => {
            let (p, q) = (corners(c1, h1, y1), corners(c2, h2, y2));
            for yaw in [y1, y2] {
                for axis in [[yaw.cos(), yaw.sin()], [-yaw.sin(), yaw.cos()]] {
                    let proj = |pts: &[[f32; 2]; 4]| {
                        let v: Vec<f32> = pts.iter().map(|p| p[0] * axis[0] + p[1] * axis[1]).collect();
                        (
                            v.iter().cloned().fold(f32::MAX, f32::min),
                            v.iter().cloned().fold(f32::MIN, f32::max),
                        )
                    };
                    let (a0, a1) = proj(&p);
                    let (b0, b1) = proj(&q);
                    if a1 - b0 <= tol || b1 - a0 <= tol {
                        return false;
                    }
                }
            }
            true
        }
    }
}

#[test]
fn same_seed_same_bits_and_seeds_differ() {
    let g = gen();
    for seed in [0u64, 1, 17, 12345, u64::MAX] {
        let a = g.generate(seed).unwrap().to_json();
        let b = g.generate(seed).unwrap().to_json();
        assert_eq!(a, b, "seed {seed}");
    }
    assert_ne!(g.generate(1).unwrap().to_json(), g.generate(2).unwrap().to_json());
}

#[test]
fn two_hundred_seeds_are_valid_houses() {
    let g = gen();
    let spec = g.spec().clone();
    for seed in 0..200u64 {
        let s = g.generate(seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        // a full round trip through the file format re-runs validation
        let back = Scene::from_json(&s.to_json()).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert_eq!(back, s);
        assert!(
            (spec.min_rooms..=spec.max_rooms).contains(&s.rooms.len()),
            "seed {seed}: {}",
            s.rooms.len()
        );
        let names: HashSet<_> = s.rooms.iter().map(|r| r.name.clone()).collect();
        assert_eq!(names.len(), s.rooms.len(), "seed {seed}: duplicate room names");
        for (i, o) in s.objects.iter().enumerate() {
            assert_eq!(o.id as usize, i + 1, "ids are 1.. upward");
        }
        for d in &s.doors {
            assert!(d.rooms.iter().all(|r| r.is_some()), "no exterior door");
            if !d.open_plan {
                assert!(d.width_m >= spec.door_width_m.0 - 1e-4 && d.width_m <= spec.door_width_m.1 + 1e-4);
            }
        }
        // every room has a floor slab whose top is at z = 0
        for r in &s.rooms {
            let f = s
                .objects
                .iter()
                .find(|o| o.category == category::FLOOR && o.room == Some(r.id))
                .unwrap();
            for p in &f.parts {
                let (_, _, z1) = foot(p);
                assert!(z1.abs() < 1e-5);
            }
        }
    }
}

#[test]
fn no_part_overlaps_another_object_or_a_wall() {
    let g = gen();
    for seed in 0..40u64 {
        let s = g.generate(seed).unwrap();
        let parts: Vec<(usize, Foot, f32, f32, [f32; 4])> = s
            .objects
            .iter()
            .enumerate()
            .flat_map(|(i, o)| {
                o.parts.iter().map(move |p| {
                    let (f, z0, z1) = foot(p);
                    let r = match f {
                        Foot::Rect { h, .. } => (h[0] * h[0] + h[1] * h[1]).sqrt(),
                        Foot::Circle { r, .. } => r,
                    };
                    (
                        i,
                        f,
                        z0,
                        z1,
                        [
                            p.center_m[0] - r,
                            p.center_m[1] - r,
                            p.center_m[0] + r,
                            p.center_m[1] + r,
                        ],
                    )
                })
            })
            .collect();
        let tol = 1e-3;
        for a in 0..parts.len() {
            for b in a + 1..parts.len() {
                let (pa, pb) = (&parts[a], &parts[b]);
                if pa.0 == pb.0 {
                    continue;
                }
                let (ca, cb) = (&s.objects[pa.0].category, &s.objects[pb.0].category);
                if is_structure(ca) && is_structure(cb) {
                    continue;
                }
                if pa.3 - pb.2 <= tol || pb.3 - pa.2 <= tol {
                    continue;
                }
                let (ba, bb) = (pa.4, pb.4);
                if ba[2] < bb[0] || bb[2] < ba[0] || ba[3] < bb[1] || bb[3] < ba[1] {
                    continue;
                }
                assert!(
                    !overlap(pa.1, pb.1, tol),
                    "seed {seed}: {} {} overlaps {} {}",
                    ca,
                    s.objects[pa.0].id,
                    cb,
                    s.objects[pb.0].id
                );
            }
        }
    }
}

#[test]
fn door_clearance_zones_are_free() {
    let g = gen();
    let t = g.spec().wall_thickness_m;
    for seed in 0..60u64 {
        let s = g.generate(seed).unwrap();
        for d in &s.doors {
            let (along, across) = (0.5 * d.width_m, 0.5 * t + 0.9);
            let h = if d.axis == gvln_scenes::WallAxis::X {
                [along, across]
            } else {
                [across, along]
            };
            let zone = Foot::Rect {
                c: d.center_m,
                h,
                yaw: 0.0,
            };
            for o in s.objects.iter().filter(|o| !is_structure(&o.category)) {
                for p in &o.parts {
                    assert!(
                        !overlap(zone, foot(p).0, 1e-3),
                        "seed {seed}: {} {} in front of door {}",
                        o.category,
                        o.id,
                        d.id
                    );
                }
            }
        }
    }
}

/// Flood fill over a 5 cm raster of agent centres: a cell is free when it is on a floor slab and
/// farther than 0.15 m from every colliding part below 1.5 m.
fn reachable_rooms(s: &Scene) -> (usize, Vec<usize>) {
    let r = flood(s);
    (r.0, r.1)
}

/// (percent of free cells in the largest component, its cells per room, whether a point is in it)
fn flood(s: &Scene) -> (usize, Vec<usize>, impl Fn([f32; 2]) -> bool) {
    let res = 0.05f32;
    let b = s.bounds_m;
    let nx = (b.width_m() / res).ceil() as usize;
    let ny = (b.depth_m() / res).ceil() as usize;
    let centre = |x: usize, y: usize| [b.min_m[0] + (x as f32 + 0.5) * res, b.min_m[1] + (y as f32 + 0.5) * res];
    let mut room = vec![u32::MAX; nx * ny];
    for y in 0..ny {
        for x in 0..nx {
            let p = centre(x, y);
            if let Some(r) = s.rooms.iter().find(|r| r.rects.iter().any(|q| q.contains(p))) {
                room[x + y * nx] = r.id;
            }
        }
    }
    let mut free: Vec<bool> = room.iter().map(|r| *r != u32::MAX).collect();
    let inflate = 0.15;
    for o in s.objects.iter().filter(|o| o.collides) {
        for p in &o.parts {
            let (f, z0, z1) = foot(p);
            if z1 <= 0.02 || z0 >= 1.5 {
                continue;
            }
            let r = match f {
                Foot::Rect { h, .. } => (h[0] * h[0] + h[1] * h[1]).sqrt(),
                Foot::Circle { r, .. } => r,
            } + inflate;
            let (cx, cy) = (p.center_m[0], p.center_m[1]);
            let x0 = (((cx - r - b.min_m[0]) / res).floor().max(0.0)) as usize;
            let y0 = (((cy - r - b.min_m[1]) / res).floor().max(0.0)) as usize;
            let x1 = (((cx + r - b.min_m[0]) / res).ceil() as usize).min(nx - 1);
            let y1 = (((cy + r - b.min_m[1]) / res).ceil() as usize).min(ny - 1);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let q = centre(x, y);
                    let d = match f {
                        Foot::Rect { c, h, yaw } => point_rect_dist(q, c, h, yaw),
                        Foot::Circle { c, r } => (((q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2)).sqrt() - r).max(0.0),
                    };
                    if d <= inflate {
                        free[x + y * nx] = false;
                    }
                }
            }
        }
    }
    // flood every component; keep the largest (the house's walkable floor)
    let mut comp = vec![u32::MAX; nx * ny];
    let mut sizes: Vec<usize> = Vec::new();
    for start in 0..nx * ny {
        if !free[start] || comp[start] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        let mut n = 0;
        let mut stack = vec![start];
        comp[start] = id;
        while let Some(k) = stack.pop() {
            n += 1;
            let (x, y) = (k % nx, k / nx);
            let mut nb = Vec::with_capacity(4);
            if x > 0 {
                nb.push(k - 1);
            }
            if x + 1 < nx {
                nb.push(k + 1);
            }
            if y > 0 {
                nb.push(k - nx);
            }
            if y + 1 < ny {
                nb.push(k + nx);
            }
            for m in nb {
                if free[m] && comp[m] == u32::MAX {
                    comp[m] = id;
                    stack.push(m);
                }
            }
        }
        sizes.push(n);
    }
    let main = (0..sizes.len()).max_by_key(|k| sizes[*k]).expect("some free floor") as u32;
    let total_free = free.iter().filter(|f| **f).count();
    let mut per_room = vec![0usize; s.rooms.len()];
    let mut reached = 0;
    for k in 0..nx * ny {
        if comp[k] == main {
            reached += 1;
            per_room[room[k] as usize] += 1;
        }
    }
    let in_main = move |p: [f32; 2]| {
        let x = ((p[0] - b.min_m[0]) / res).floor();
        let y = ((p[1] - b.min_m[1]) / res).floor();
        x >= 0.0 && y >= 0.0 && (x as usize) < nx && (y as usize) < ny && comp[x as usize + y as usize * nx] == main
    };
    (reached * 100 / total_free.max(1), per_room, in_main)
}

#[test]
fn every_room_is_reachable_on_foot() {
    let g = gen();
    let t = g.spec().wall_thickness_m;
    for seed in 0..40u64 {
        let s = g.generate(seed).unwrap();
        let (pct, per_room, in_main) = flood(&s);
        // both sides of every door opening are on the one walkable component
        for d in &s.doors {
            for side in [-1.0f32, 1.0] {
                let off = side * (0.5 * t + 0.3);
                let p = if d.axis == gvln_scenes::WallAxis::X {
                    [d.center_m[0], d.center_m[1] + off]
                } else {
                    [d.center_m[0] + off, d.center_m[1]]
                };
                assert!(in_main(p), "seed {seed}: door {} side {side} is cut off", d.id);
            }
        }
        for (r, n) in per_room.iter().enumerate() {
            assert!(*n > 0, "seed {seed}: room {} ({}) unreachable", r, s.rooms[r].name);
        }
        assert!(pct >= 70, "seed {seed}: only {pct}% of the free floor is reachable");
    }
}

#[test]
fn reachability_check_can_fail() {
    // wall off every doorway: the check must then find rooms cut off
    let g = gen();
    let mut s = g.generate(3).unwrap();
    assert!(s.rooms.len() >= 2);
    let template = s.objects.iter().find(|o| o.category == category::WALL).unwrap().clone();
    for d in s.doors.clone() {
        let mut wall = template.clone();
        let (hx, hy) = if d.axis == gvln_scenes::WallAxis::X {
            (0.5 * d.width_m + 0.05, 0.05)
        } else {
            (0.05, 0.5 * d.width_m + 0.05)
        };
        wall.parts = vec![Part {
            shape: Shape::Box {
                half_extents_m: [hx, hy, 1.0],
            },
            center_m: [d.center_m[0], d.center_m[1], 1.0],
            yaw_rad: 0.0,
            material: wall.parts[0].material,
        }];
        wall.id = s.objects.len() as u16 + 1;
        s.objects.push(wall);
    }
    let after = reachable_rooms(&s).1;
    assert!(after.contains(&0), "walled-off doors changed nothing: {after:?}");
}

#[test]
fn every_category_appears_in_three_hundred_houses() {
    let cats = catalog::categories();
    assert!(cats.len() >= 40);
    let g = gen();
    let mut seen: HashMap<String, usize> = HashMap::new();
    for seed in 0..300u64 {
        for o in g.generate(seed).unwrap().objects {
            *seen.entry(o.category).or_default() += 1;
        }
    }
    let missing: Vec<_> = cats.iter().filter(|c| !seen.contains_key(**c)).collect();
    assert!(missing.is_empty(), "never placed: {missing:?}");
    for c in seen.keys() {
        assert!(
            is_structure(c) || cats.contains(&c.as_str()),
            "{c} not in the catalogue"
        );
    }
}

#[test]
fn invalid_spec_is_rejected_with_its_field() {
    let bad = HouseSpec {
        min_rooms: 6,
        max_rooms: 4,
        ..HouseSpec::default()
    };
    match HouseGenerator::new(bad) {
        Err(SceneError::Spec { field, .. }) => assert_eq!(field, "max_rooms"),
        other => panic!("{other:?}"),
    }
    let nan = HouseSpec {
        door_width_m: (f32::NAN, 1.0),
        ..HouseSpec::default()
    };
    assert!(matches!(HouseGenerator::new(nan), Err(SceneError::Spec { field, .. }) if field == "door_width_m.0"));
}

#[test]
fn room_count_follows_the_spec() {
    for (lo, hi) in [(1, 1), (2, 4), (6, 9), (9, 9), (12, 12)] {
        let g = HouseGenerator::new(HouseSpec {
            min_rooms: lo,
            max_rooms: hi,
            ..HouseSpec::default()
        })
        .unwrap();
        for seed in 0..15u64 {
            let n = g.generate(seed).unwrap().rooms.len();
            assert!((lo..=hi).contains(&n), "{lo}..={hi}: {n}");
        }
    }
}

/// Debug aid: `cargo test -p gvln-scenes --test house_gen top_down -- --ignored` writes
/// `/tmp/house_{seed}.ppm` top-down views (highest part below the ceiling wins) and prints stats.
#[test]
#[ignore]
fn top_down_views_and_stats() {
    let g = gen();
    let mut per_kind: HashMap<String, (usize, HashMap<String, usize>)> = HashMap::new();
    for seed in 0..200u64 {
        let s = g.generate(seed).unwrap();
        for r in &s.rooms {
            let e = per_kind.entry(r.kind.noun().to_string()).or_default();
            e.0 += 1;
            let mut cats: HashSet<&str> = HashSet::new();
            for o in s
                .objects
                .iter()
                .filter(|o| o.room == Some(r.id) && !is_structure(&o.category))
            {
                cats.insert(&o.category);
            }
            for c in cats {
                *e.1.entry(c.to_string()).or_default() += 1;
            }
        }
        if seed < 6 {
            let res = 0.025f32;
            let b = s.bounds_m;
            let (nx, ny) = ((b.width_m() / res) as usize, (b.depth_m() / res) as usize);
            let mut img = vec![[0u8; 3]; nx * ny];
            let mut zbuf = vec![f32::MIN; nx * ny];
            for o in s.objects.iter().filter(|o| o.category != category::CEILING) {
                for p in &o.parts {
                    let (f, _, z1) = foot(p);
                    for y in 0..ny {
                        for x in 0..nx {
                            let q = [b.min_m[0] + (x as f32 + 0.5) * res, b.min_m[1] + (y as f32 + 0.5) * res];
                            let inside = match f {
                                Foot::Rect { c, h, yaw } => point_rect_dist(q, c, h, yaw) == 0.0,
                                Foot::Circle { c, r } => (q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2) <= r * r,
                            };
                            let k = x + (ny - 1 - y) * nx;
                            if inside && z1 > zbuf[k] {
                                zbuf[k] = z1;
                                img[k] = p.material.rgb;
                            }
                        }
                    }
                }
            }
            let mut out = format!("P6 {nx} {ny} 255\n").into_bytes();
            out.extend(img.iter().flatten());
            std::fs::write(format!("/tmp/house_{seed}.ppm"), out).unwrap();
        }
    }
    let (mut doors, mut open, mut rooms, mut objs) = (0, 0, 0, 0);
    for seed in 0..200u64 {
        let s = g.generate(seed).unwrap();
        doors += s.doors.len();
        open += s.doors.iter().filter(|d| d.open_plan).count();
        rooms += s.rooms.len();
        objs += s.objects.iter().filter(|o| !is_structure(&o.category)).count();
    }
    println!(
        "per house: {:.1} rooms, {:.1} doors ({:.1} open plan), {:.1} furniture objects",
        rooms as f32 / 200.0,
        doors as f32 / 200.0,
        open as f32 / 200.0,
        objs as f32 / 200.0
    );
    let mut kinds: Vec<_> = per_kind.into_iter().collect();
    kinds.sort_by(|a, b| a.0.cmp(&b.0));
    for (k, (n, cats)) in kinds {
        let mut c: Vec<_> = cats.into_iter().collect();
        c.sort_by_key(|x| std::cmp::Reverse(x.1));
        let line: Vec<String> = c
            .iter()
            .map(|(c, m)| format!("{c} {:.0}%", 100.0 * *m as f32 / n as f32))
            .collect();
        println!("{k} ({n}): {}", line.join(", "));
    }
}

#[test]
fn furniture_stands_in_its_room_and_wall_features_hang_on_walls() {
    let g = gen();
    let t = g.spec().wall_thickness_m;
    for seed in 0..40u64 {
        let s = g.generate(seed).unwrap();
        for o in s.objects.iter().filter(|o| !is_structure(&o.category)) {
            let room = s.room(o.room.expect("furniture has a room")).unwrap();
            assert!(
                room.contains([o.position_m[0], o.position_m[1]]),
                "seed {seed}: {} {} outside {}",
                o.category,
                o.id,
                room.name
            );
            let spec = catalog::spec(&o.category).expect("catalogue category");
            assert_eq!(o.collides, spec.collides);
            if spec.mount == catalog::Mount::WallFeature {
                // thin, and its back within a centimetre of a wall face of its room
                let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
                for p in &o.parts {
                    if let Shape::Box { half_extents_m: h } = p.shape {
                        let (sn, c) = p.yaw_rad.sin_cos();
                        let e = [c.abs() * h[0] + sn.abs() * h[1], sn.abs() * h[0] + c.abs() * h[1]];
                        for k in 0..2 {
                            lo[k] = lo[k].min(p.center_m[k] - e[k]);
                            hi[k] = hi[k].max(p.center_m[k] + e[k]);
                        }
                    }
                }
                let thin = (hi[0] - lo[0]).min(hi[1] - lo[1]);
                assert!(thin <= 0.06, "seed {seed}: {} is {thin} m thick", o.category);
                let faces = room.rects.iter().flat_map(|r| {
                    [
                        r.min_m[0] + 0.5 * t,
                        r.max_m[0] - 0.5 * t,
                        r.min_m[1] + 0.5 * t,
                        r.max_m[1] - 0.5 * t,
                    ]
                    .into_iter()
                    .enumerate()
                });
                let on_wall = faces.into_iter().any(|(k, f)| {
                    let v = if k < 2 {
                        if k == 0 {
                            lo[0]
                        } else {
                            hi[0]
                        }
                    } else if k == 2 {
                        lo[1]
                    } else {
                        hi[1]
                    };
                    (v - f).abs() < 0.01
                });
                assert!(on_wall, "seed {seed}: {} {} not on a wall", o.category, o.id);
                assert!(
                    o.parts.iter().all(|p| p.center_m[2] > 0.5),
                    "wall features hang above the floor"
                );
            }
            if o.category == "rug" {
                let top = o
                    .parts
                    .iter()
                    .map(|p| p.center_m[2] + p.shape.half_height_m())
                    .fold(0.0, f32::max);
                assert!((top - 0.01).abs() < 1e-4 && !o.collides);
            }
        }
    }
}

#[test]
fn density_and_window_switches_are_obeyed() {
    let bare = HouseGenerator::new(HouseSpec {
        furniture_density: 0.0,
        ..HouseSpec::default()
    })
    .unwrap();
    let no_windows = HouseGenerator::new(HouseSpec {
        windows: false,
        ..HouseSpec::default()
    })
    .unwrap();
    for seed in 0..10u64 {
        assert!(bare
            .generate(seed)
            .unwrap()
            .objects
            .iter()
            .all(|o| is_structure(&o.category)));
        assert!(no_windows
            .generate(seed)
            .unwrap()
            .objects
            .iter()
            .all(|o| o.category != category::WINDOW));
    }
}

#[test]
fn open_plan_connections_have_no_wall() {
    let g = HouseGenerator::new(HouseSpec {
        open_plan_prob: 1.0,
        ..HouseSpec::default()
    })
    .unwrap();
    let mut seen = 0;
    for seed in 0..40u64 {
        let s = g.generate(seed).unwrap();
        for d in s.doors.iter().filter(|d| d.open_plan) {
            seen += 1;
            let (along, across) = (0.5 * d.width_m - 0.06, 0.01);
            let h = if d.axis == gvln_scenes::WallAxis::X {
                [along, across]
            } else {
                [across, along]
            };
            let span = Foot::Rect {
                c: d.center_m,
                h,
                yaw: 0.0,
            };
            for o in s.objects.iter().filter(|o| o.category == category::WALL) {
                for p in &o.parts {
                    assert!(
                        !overlap(span, foot(p).0, 1e-3),
                        "seed {seed}: wall {} across open plan door {}",
                        o.id,
                        d.id
                    );
                }
            }
        }
    }
    assert!(seen > 5, "only {seen} open-plan connections in 40 houses");
}

#[test]
fn door_openings_are_clear_below_a_lintel() {
    let g = gen();
    let sp = g.spec().clone();
    for seed in 0..40u64 {
        let s = g.generate(seed).unwrap();
        for d in s.doors.iter().filter(|d| !d.open_plan) {
            let along = 0.5 * d.width_m - 0.01;
            let h = if d.axis == gvln_scenes::WallAxis::X {
                [along, 0.01]
            } else {
                [0.01, along]
            };
            let opening = Foot::Rect {
                c: d.center_m,
                h,
                yaw: 0.0,
            };
            let mut lintel = false;
            for o in s.objects.iter().filter(|o| o.category == category::WALL) {
                for p in &o.parts {
                    let (f, z0, z1) = foot(p);
                    if overlap(opening, f, 1e-3) {
                        assert!(
                            z0 >= sp.door_height_m - 1e-4,
                            "seed {seed}: wall below the lintel of door {}",
                            d.id
                        );
                        lintel |= (z1 - sp.wall_height_m).abs() < 1e-4;
                    }
                }
            }
            assert!(lintel, "seed {seed}: door {} has no lintel", d.id);
        }
    }
}

#[test]
fn living_rooms_are_large_and_bathrooms_small() {
    let g = gen();
    let mut area: HashMap<gvln_scenes::RoomKind, (f32, usize)> = HashMap::new();
    for seed in 0..100u64 {
        for r in g.generate(seed).unwrap().rooms {
            let e = area.entry(r.kind).or_default();
            e.0 += r.area_m2();
            e.1 += 1;
        }
    }
    let mean = |k| area.get(&k).map(|(a, n)| a / *n as f32).unwrap();
    use gvln_scenes::RoomKind::*;
    assert!(mean(LivingRoom) > 1.5 * mean(Bathroom), "{area:?}");
    assert!(
        mean(Bedroom) > mean(Bathroom) && mean(Kitchen) > mean(Laundry),
        "{area:?}"
    );
}
