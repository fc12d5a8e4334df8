//! Mesh scenes in the navigation grid and physics, against independent truths: our own glb
//! export of generated houses imported back as triangles must give the primitive scene's grid
//! and collisions, and a hand-made mesh room the analytic navigable area.

use gvln_scenes::import::import_gltf_slice;
use gvln_scenes::{HouseGenerator, HouseSpec, ImportOptions, Material, Object, Pattern, Rect, Scene, SceneMesh};
use gvln_sim::math::{Vec2, Vec3};
use gvln_sim::nav::NavGrid;
use gvln_sim::physics::PhysicsWorld;
use gvln_sim::robot::AgentConfig;
use rand::{Rng, SeedableRng};

fn houses() -> Vec<(Scene, Scene)> {
    let gen = HouseGenerator::new(HouseSpec::default()).unwrap();
    [3u64, 8, 12]
        .iter()
        .map(|&seed| {
            let scene = gen.generate(seed).unwrap();
            let imported = import_gltf_slice(&gvln_scenes::to_glb(&scene), &ImportOptions::default()).unwrap();
            (scene, imported)
        })
        .collect()
}

#[test]
fn imported_houses_give_the_same_navigable_grid() {
    let agent = AgentConfig::r2r_ce();
    let cfg = agent.nav_grid_config();
    for (scene, imported) in houses() {
        let (a, b) = (
            NavGrid::build(&scene, &cfg).unwrap(),
            NavGrid::build(&imported, &cfg).unwrap(),
        );
        assert_eq!(
            (a.width(), a.height(), a.origin_m()),
            (b.width(), b.height(), b.origin_m())
        );
        let n = a.navigable_mask().len();
        let diff = |x: &[bool], y: &[bool]| x.iter().zip(y).filter(|(p, q)| p != q).count();
        let (df, db, dn) = (
            diff(a.floor_mask(), b.floor_mask()),
            diff(a.blocked_mask(), b.blocked_mask()),
            diff(a.navigable_mask(), b.navigable_mask()),
        );
        eprintln!(
            "{}: {n} cells, differ: floor {df}, blocked {db}, navigable {dn}",
            scene.name
        );
        // cell centres exactly on a boundary may go either way in f32; nothing more
        assert!(
            dn as f64 <= 0.002 * n as f64,
            "{}: {dn} of {n} cells differ",
            scene.name
        );
        assert!(df as f64 <= 0.002 * n as f64 && db as f64 <= 0.002 * n as f64);
        assert!(a.navigable_area_m2() > 10.0);
        assert_eq!(a.num_components(), b.num_components(), "{}", scene.name);
    }
}

#[test]
fn imported_houses_collide_the_same() {
    let agent = AgentConfig::r2r_ce();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(17);
    let (mut overlap_same, mut overlaps, mut cast_same, mut casts, mut rays_same, mut rays) = (0, 0, 0, 0, 0, 0);
    let mut ids_same = 0;
    for (scene, imported) in houses() {
        let (a, b) = (
            PhysicsWorld::from_scene(&scene, &agent).unwrap(),
            PhysicsWorld::from_scene(&imported, &agent).unwrap(),
        );
        let r = scene.bounds_m;
        for _ in 0..2000 {
            let p = Vec2::new(
                rng.random_range(r.min_m[0]..r.max_m[0]),
                rng.random_range(r.min_m[1]..r.max_m[1]),
            );
            overlaps += 1;
            overlap_same += (a.agent_overlapping(p).is_some() == b.agent_overlapping(p).is_some()) as usize;
            if a.agent_overlaps(p) {
                continue;
            }
            let motion = Vec2::from_angle(rng.random_range(0.0..std::f32::consts::TAU)) * rng.random_range(0.1..3.0);
            casts += 1;
            // Contacts agree to 3 mm: the glb holds cylinders as polygons within 2 mm of the
            // analytic shape (`CYLINDER_MAX_SAGITTA_M`); where two walls meet, equal-time ties may
            // name either wall, so ids are counted apart.
            match (a.cast_agent(p, motion), b.cast_agent(p, motion)) {
                (None, None) => {
                    cast_same += 1;
                    ids_same += 1;
                }
                (Some(x), Some(y)) => {
                    cast_same += ((x.toi - y.toi).abs() * motion.length() < 3e-3) as usize;
                    ids_same += (x.instance == y.instance) as usize;
                }
                (x, y) => {
                    if std::env::var("MESH_DEBUG").is_ok() {
                        eprintln!("{p:?} {motion:?}: {x:?} vs {y:?}");
                    }
                }
            }
            let origin = Vec3::new(p.x, p.y, 1.0);
            let dir = Vec3::new(motion.x, motion.y, rng.random_range(-0.5..0.5));
            rays += 1;
            match (a.cast_ray(origin, dir, 10.0), b.cast_ray(origin, dir, 10.0)) {
                (None, None) => rays_same += 1,
                (Some(x), Some(y)) => rays_same += ((x.0 - y.0).abs() < 3e-3) as usize,
                (x, y) => {
                    if std::env::var("MESH_DEBUG").is_ok() {
                        eprintln!("ray {origin:?} {dir:?}: {x:?} vs {y:?}");
                    }
                }
            }
        }
    }
    eprintln!(
        "same: overlaps {overlap_same}/{overlaps}, sweeps {cast_same}/{casts} (ids {ids_same}), rays {rays_same}/{rays}"
    );
    assert!(overlap_same as f64 >= 0.998 * overlaps as f64);
    assert!(casts > 1000 && cast_same as f64 >= 0.995 * casts as f64);
    assert!(ids_same as f64 >= 0.99 * casts as f64);
    assert!(rays_same as f64 >= 0.995 * rays as f64);
}

/// Axis-aligned box as 12 outward-wound triangles.
fn box_mesh(lo: [f32; 3], hi: [f32; 3]) -> SceneMesh {
    SceneMesh::cuboid(lo, hi)
}

/// A 4 m x 4 m floor mesh (any category: it faces up at z = 0) with a 1 m cube in the middle. Navigable area = floor minus the cube grown by the
/// agent radius (a rounded square: (1 + 2r)² - (4 - π) r²), within the cells' discretisation.
#[test]
fn hand_made_mesh_room_has_the_analytic_navigable_area() {
    let mut scene = Scene::empty("room", Rect::new([0.0, 0.0], [4.0, 4.0]), 2.5);
    let floor = SceneMesh {
        positions_m: vec![[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [4.0, 4.0, 0.0], [0.0, 4.0, 0.0]],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        colors_rgb: Vec::new(),
        double_sided: false,
        ..Default::default()
    };
    // a cube, and a shelf board hovering above the agent (2 m): not an obstacle
    let meshes = [
        ("ground", floor, false),
        ("cube", box_mesh([1.5, 1.5, 0.0], [2.5, 2.5, 1.0]), true),
        ("board", box_mesh([0.2, 0.2, 2.0], [1.0, 1.0, 2.05]), true),
    ];
    for (k, (cat, m, collides)) in meshes.into_iter().enumerate() {
        let part = m
            .part(k as u32, Material::new([128, 128, 128], Pattern::Plain))
            .unwrap();
        scene.meshes.push(m);
        scene.objects.push(Object {
            id: k as u16 + 1,
            category: cat.into(),
            room: None,
            position_m: part.center_m,
            yaw_rad: 0.0,
            collides,
            parts: vec![part],
        });
    }
    scene.validate().unwrap();
    let agent = AgentConfig::r2r_ce();
    let mut cfg = agent.nav_grid_config();
    cfg.cell_m = 0.02;
    let grid = NavGrid::build(&scene, &cfg).unwrap();
    let r = cfg.agent_radius_m;
    let want = 16.0 - ((1.0 + 2.0 * r).powi(2) - (4.0 - std::f32::consts::PI) * r * r);
    let got = grid.navigable_area_m2();
    assert!((got - want).abs() < 0.02, "navigable {got} m² vs {want} m²");
    assert!(grid.is_navigable([0.5, 0.5]), "under the board");
    assert!(!grid.is_navigable([2.0, 2.0]) && !grid.is_navigable([1.45, 2.0]));
    assert!(grid.is_navigable([1.35, 2.0]));
    // physics: the agent sweeping +x at y = 2 touches the cube's face x = 1.5 at centre x = 1.4
    let world = PhysicsWorld::from_scene(&scene, &agent).unwrap();
    let hit = world.cast_agent(Vec2::new(0.4, 2.0), Vec2::new(2.0, 0.0)).unwrap();
    assert_eq!(hit.instance, 2);
    assert!((0.4 + 2.0 * hit.toi - 1.4).abs() < 1e-4, "{hit:?}");
    assert!((hit.normal - Vec2::NEG_X).length() < 1e-4);
    // at a corner the contact is the rounded one: diagonal toward (1.5, 1.5)
    let d = Vec2::new(1.0, 1.0).normalize();
    let hit = world.cast_agent(Vec2::new(0.5, 0.5), d * 2.0).unwrap();
    assert!((hit.toi * 2.0 - (std::f32::consts::SQRT_2 - r)).abs() < 1e-3, "{hit:?}");
    assert!(
        world.cast_agent(Vec2::new(0.5, 0.5), Vec2::new(0.4, 0.4)).is_none(),
        "under the board"
    );
    // rays see the board from below and the cube's top from above
    let (dist, id, _) = world.cast_ray(Vec3::new(0.5, 0.5, 1.0), Vec3::Z, 5.0).unwrap();
    assert!((dist - 1.0).abs() < 1e-4 && id == 3);
    let (dist, id, _) = world.cast_ray(Vec3::new(2.0, 2.0, 3.0), Vec3::NEG_Z, 5.0).unwrap();
    assert!((dist - 2.0).abs() < 1e-4 && id == 2);
}

/// A scan-like room: an inward-facing 8 m x 8 m x 2.6 m shell tessellated into `n` x `n` quads on
/// floor and ceiling and `n` x `n/3` on each wall, with random vertex colours.
fn tessellated_room(n: usize, seed: u64) -> Scene {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let (w, h) = (8.0f32, 2.6f32);
    let mut m = SceneMesh::default();
    // (origin, u edge, v edge, divisions across) with u x v pointing into the room
    type Face = ([f32; 3], [f32; 3], [f32; 3], usize);
    let faces: [Face; 6] = [
        ([0.0, 0.0, 0.0], [w, 0.0, 0.0], [0.0, w, 0.0], n),
        ([0.0, 0.0, h], [0.0, w, 0.0], [w, 0.0, 0.0], n),
        ([0.0, 0.0, 0.0], [0.0, 0.0, h], [w, 0.0, 0.0], n / 3),
        ([0.0, w, 0.0], [w, 0.0, 0.0], [0.0, 0.0, h], n / 3),
        ([0.0, 0.0, 0.0], [0.0, w, 0.0], [0.0, 0.0, h], n / 3),
        ([w, 0.0, 0.0], [0.0, 0.0, h], [0.0, w, 0.0], n / 3),
    ];
    for (o, u, v, nv) in faces {
        let (nu, nv) = if u[2] != 0.0 {
            (nv, n)
        } else if v[2] != 0.0 {
            (n, nv)
        } else {
            (n, n)
        };
        let base = m.positions_m.len() as u32;
        for j in 0..=nv {
            for i in 0..=nu {
                let (a, b) = (i as f32 / nu as f32, j as f32 / nv as f32);
                m.positions_m.push(std::array::from_fn(|k| o[k] + a * u[k] + b * v[k]));
                m.colors_rgb.push([rng.random(), rng.random(), rng.random()]);
            }
        }
        let at = |i: usize, j: usize| base + (j * (nu + 1) + i) as u32;
        for j in 0..nv {
            for i in 0..nu {
                m.triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                m.triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
    }
    let mut scene = Scene::empty("tessellated", Rect::new([0.0, 0.0], [w, w]), h);
    let part = m.part(0, Material::new([200, 200, 200], Pattern::Plain)).unwrap();
    scene.meshes.push(m);
    scene.objects.push(Object {
        id: 1,
        category: "room".into(),
        room: None,
        position_m: [4.0, 4.0, 0.0],
        yaw_rad: 0.0,
        collides: true,
        parts: vec![part],
    });
    scene.validate().unwrap();
    scene
}

/// An open shell wound inwards: its inside is free space (not a solid), its floor is walkable,
/// and the walls block the agent near them.
#[test]
fn an_inward_room_shell_is_walkable_inside() {
    let scene = tessellated_room(24, 1);
    let agent = AgentConfig::r2r_ce();
    let grid = NavGrid::build(&scene, &agent.nav_grid_config()).unwrap();
    let r = agent.radius_m;
    let want = (8.0 - 2.0 * r) * (8.0 - 2.0 * r);
    assert!(
        (grid.navigable_area_m2() - want).abs() < 0.2,
        "{} vs {want}",
        grid.navigable_area_m2()
    );
    let world = PhysicsWorld::from_scene(&scene, &agent).unwrap();
    assert!(!world.agent_overlaps(Vec2::new(4.0, 4.0)));
    assert!(world.agent_overlaps(Vec2::new(0.05, 4.0)));
    let hit = world.cast_agent(Vec2::new(4.0, 4.0), Vec2::new(5.0, 0.0)).unwrap();
    assert!((4.0 + 5.0 * hit.toi - (8.0 - r)).abs() < 1e-3, "{hit:?}");
}

/// CPU time of this thread, seconds (Linux `/proc/thread-self/schedstat`), for benchmarks on a
/// shared machine; `None` elsewhere.
fn thread_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    Some(s.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
}

/// FNV-1a over the frames of `renderer` from 36 poses in the tessellated room (RGB, depth bits,
/// ids), at `w` x `h`.
fn room_frames_hash(renderer: &gvln_sim::render::Renderer, w: u32, h: u32) -> u64 {
    use gvln_sim::render::{CameraSpec, RenderScratch, RgbdTarget};
    let cam = CameraSpec::from_hfov(w, h, 90f32.to_radians(), 0.05, 20.0).unwrap();
    let n = (w * h) as usize;
    let (mut rgb, mut depth, mut id) = (vec![0u8; 3 * n], vec![0f32; n], vec![0u16; n]);
    let mut scratch = RenderScratch::default();
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |b: u8| hash = (hash ^ b as u64).wrapping_mul(0x0100_0000_01b3);
    for p in room_bench_poses() {
        let mut target = RgbdTarget::new(&mut rgb, &mut depth, &mut id, w, h).unwrap();
        renderer.render(&cam, &p, &mut target, &mut scratch).unwrap();
        rgb.iter().for_each(|&b| eat(b));
        depth.iter().flat_map(|d| d.to_bits().to_le_bytes()).for_each(&mut eat);
        id.iter().flat_map(|i| i.to_le_bytes()).for_each(&mut eat);
    }
    hash
}

/// The benchmark's camera poses: optical frames 1.25 m up on a 1.5 m circle, every 10 degrees.
fn room_bench_poses() -> Vec<gvln_sim::math::Pose> {
    // optical (x right, y down, z forward) from base (x fwd, z up)
    let optical = gvln_sim::math::Pose::from_parts(
        Vec3::new(0.0, 0.0, 1.25),
        gvln_sim::math::Rot3::from_mat3(&gvln_sim::math::Mat3::from_cols(-Vec3::Y, -Vec3::Z, Vec3::X)),
    );
    (0..36)
        .map(|k| {
            let yaw = k as f32 * 10f32.to_radians();
            gvln_sim::robot::PlanarPose::new(4.0 + 1.5 * yaw.cos(), 4.0 + 1.5 * yaw.sin(), yaw).world_from_base()
                * optical
        })
        .collect()
}

/// The culling shortcuts for large meshes (group and triangle occlusion tests, the tiny-triangle
/// path) change no bit: the tessellated room renders the same as with occlusion culling off and
/// the scalar kernels (the plain reference loop).
#[test]
fn large_mesh_culling_changes_no_bit() {
    use gvln_sim::render::Renderer;
    let scene = tessellated_room(90, 3);
    let fast = Renderer::new(&scene);
    let plain = Renderer::new(&scene).with_occlusion_culling(false).with_simd(false);
    assert_eq!(room_frames_hash(&fast, 96, 72), room_frames_hash(&plain, 96, 72));
}

/// Frames per second on a ~10⁵-triangle mesh at 320x240 (run with
/// `cargo test --release -p gvln-sim --test mesh_scene -- --ignored --nocapture`;
/// `GVLN_MESH_BENCH_N=380` tessellates ~10⁶ triangles).
#[test]
#[ignore]
fn bench_frames_per_second_on_a_1e5_triangle_mesh() {
    use gvln_sim::render::{CameraSpec, RenderScratch, Renderer, RgbdTarget};
    let n = std::env::var("GVLN_MESH_BENCH_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(120);
    let scene = tessellated_room(n, 2);
    if let Ok(path) = std::env::var("GVLN_MESH_BENCH_MJCF") {
        // the same triangles for the MuJoCo peer (benches/peers/bench_mujoco_mesh.py)
        std::fs::write(&path, gvln_scenes::to_mjcf(&scene)).unwrap();
        println!("wrote {path}");
    }
    let t0 = std::time::Instant::now();
    let renderer = Renderer::new(&scene);
    let build = t0.elapsed().as_secs_f64();
    let cam = CameraSpec::from_hfov(320, 240, 90f32.to_radians(), 0.05, 20.0).unwrap();
    let (mut rgb, mut depth, mut id) = (vec![0u8; 320 * 240 * 3], vec![0f32; 320 * 240], vec![0u16; 320 * 240]);
    let mut scratch = RenderScratch::default();
    let poses = room_bench_poses();
    // the same-run reference: the plain loop (no occlusion culling), same kernels
    let plain = renderer.clone().with_occlusion_culling(false);
    let mut fps = Vec::new();
    let mut cpu_fps = Vec::new();
    for r in [&renderer, &plain] {
        let mut frames = 0;
        let t = std::time::Instant::now();
        let c0 = thread_cpu_s();
        while t.elapsed().as_secs_f64() < 3.0 {
            for p in &poses {
                let mut target = RgbdTarget::new(&mut rgb, &mut depth, &mut id, 320, 240).unwrap();
                r.render(&cam, p, &mut target, &mut scratch).unwrap();
                frames += 1;
            }
        }
        fps.push(frames as f64 / t.elapsed().as_secs_f64());
        cpu_fps.push(c0.zip(thread_cpu_s()).map(|(a, b)| frames as f64 / (b - a)));
        assert!(depth.iter().all(|d| *d > 0.0), "the shell surrounds the camera");
    }
    let (h_fast, h_plain) = (
        room_frames_hash(&renderer, 320, 240),
        room_frames_hash(&plain, 320, 240),
    );
    assert_eq!(h_fast, h_plain);
    if let [Some(a), Some(b)] = cpu_fps[..] {
        println!(
            "per CPU second of this thread: {a:.1} frames (plain loop {b:.1}, ratio {:.2})",
            a / b
        );
    }
    println!(
        "{} triangles, renderer build {:.3} s: {:.1} frames/s wall at 320x240 (plain loop without occlusion culling: {:.1}, ratio {:.2}); frames hash {h_fast:016x}",
        renderer.triangle_count(),
        build,
        fps[0],
        fps[1],
        fps[0] / fps[1]
    );
}
