//! Rasterizer throughput: frames/s of RGB + depth + instance ids (procedural textures on) on the
//! peer box house, single camera and the groundingvln stitched view, 1 and 2 threads, with ratios
//! against the pybullet / MuJoCo figures in `benches/peers/render/results/*.json` when present.
//!
//! Also: depth-only rendering (`RgbdTarget::depth_only`, PointNav's 128x128 observation), and the
//! two-thread scaling both by wall clock and from per-thread CPU time, with the load average.
//!
//! `cargo bench --bench render` (env: `RENDER_BENCH_SECS` = seconds per run, default 0.4;
//! `RENDER_BENCH_RUNS` = runs per case, default 5; the median run is reported;
//! `RENDER_BENCH_ONLY` = one resolution, e.g. `320x240`; `RENDER_BENCH_CASE` = only cases whose name
//! contains it; `RENDER_BENCH_ONE_THREAD=1` skips the two-thread runs, so that two builds can run
//! side by side on the two cores, under the same host conditions, for an A/B comparison).
//!
//! Last, the fill kernels against each other (`RENDER_BENCH_CASE=fill` runs only this): the AVX-512
//! kernel and its peer, the AVX2 kernel (the same bits), taking turns every window on the generated
//! houses, for the stitched view and for the data engine's 107x86 depth panels.

use std::time::Instant;

use gvln_sim::math::{Mat3, Pose, Rot3, Vec3};
use gvln_sim::render::{CameraSpec, RenderScratch, Renderer, RgbdTarget};

/// world_from_camera (optical frame) at `eye`, heading `yaw`, pitched `pitch_down` below the horizon.
fn optical_pose(eye: Vec3, yaw: f32, pitch_down: f32) -> Pose {
    let (sy, cy) = yaw.sin_cos();
    let (sp, cp) = pitch_down.sin_cos();
    let fwd = Vec3::new(cy, sy, 0.0);
    let left = Vec3::new(-sy, cy, 0.0);
    let z = fwd * cp - Vec3::Z * sp;
    let y = -(Vec3::Z * cp + fwd * sp);
    Pose::from_parts(eye, Rot3::from_mat3(&Mat3::from_cols(-left, y, z)))
}

/// One observation's cameras: (spec, x offset, yaw offset) and the image size.
struct Rig {
    cams: Vec<(CameraSpec, u32, f32)>,
    width: u32,
    height: u32,
    pitch_down: f32,
    /// Depth only (`RgbdTarget::depth_only`, no instance ids): PointNav's observation.
    depth_only: bool,
}

impl Rig {
    fn single(w: u32, h: u32) -> Rig {
        let c = CameraSpec::from_hfov(w, h, 90f32.to_radians(), 0.05, 20.0).unwrap();
        Rig {
            cams: vec![(c, 0, 0.0)],
            width: w,
            height: h,
            pitch_down: 0.0,
            depth_only: false,
        }
    }
    fn depth_only(w: u32, h: u32) -> Rig {
        Rig {
            depth_only: true,
            ..Rig::single(w, h)
        }
    }
    fn stitched(pitch_down_deg: f32) -> Rig {
        let c = CameraSpec::from_hfov(320, 256, 60f32.to_radians(), 0.05, 20.0).unwrap();
        let yaws = [60f32, 0.0, -60.0];
        Rig {
            cams: (0..3).map(|k| (c, 320 * k as u32, yaws[k].to_radians())).collect(),
            width: 960,
            height: 256,
            pitch_down: pitch_down_deg.to_radians(),
            depth_only: false,
        }
    }
}

struct Buffers {
    rgb: Vec<u8>,
    depth: Vec<f32>,
    id: Vec<u16>,
    scratch: RenderScratch,
}

impl Buffers {
    fn new(rig: &Rig) -> Buffers {
        let n = (rig.width * rig.height) as usize;
        Buffers {
            rgb: vec![0; 3 * n],
            depth: vec![0.0; n],
            id: vec![0; n],
            scratch: RenderScratch::default(),
        }
    }
    fn observe(&mut self, r: &Renderer, rig: &Rig, eye: Vec3, yaw: f32) {
        let mut t = if rig.depth_only {
            RgbdTarget::depth_only(&mut self.depth, None, rig.width, rig.height).unwrap()
        } else {
            RgbdTarget::new(&mut self.rgb, &mut self.depth, &mut self.id, rig.width, rig.height).unwrap()
        };
        for (c, x, dyaw) in &rig.cams {
            t.set_x_offset(*x);
            r.render(
                c,
                &optical_pose(eye, yaw + dyaw, rig.pitch_down),
                &mut t,
                &mut self.scratch,
            )
            .unwrap();
        }
    }
}

/// Nanoseconds this thread has spent on a CPU (Linux schedstat), if available. Rates per CPU
/// second stay meaningful when other processes share the cores; wall-clock rates are printed too.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// The 1/5/15-minute load averages (other processes sharing the cores).
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "n/a".to_string())
}

fn env_f(name: &str, default: f64) -> f64 {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// Median observations/s over runs, with `threads` independent renderers-in-use on a shared scene:
/// (per wall-clock second, all threads; per CPU-second of one thread, if measurable).
fn measure(rs: &[Renderer], rig: &Rig, poses: &[(usize, Vec3, f32)], threads: usize) -> (f64, Option<f64>) {
    let secs = env_f("RENDER_BENCH_SECS", 0.4);
    let runs = env_f("RENDER_BENCH_RUNS", 5.0) as usize;
    let mut bufs: Vec<Buffers> = (0..threads).map(|_| Buffers::new(rig)).collect();
    // warm-up and calibration: frames per run from a short single-thread timing
    let t0 = Instant::now();
    let mut n = 0usize;
    while t0.elapsed().as_secs_f64() < 0.1 {
        let (h, e, y) = poses[n % poses.len()];
        bufs[0].observe(&rs[h], rig, e, y);
        n += 1;
    }
    let per_run = ((n as f64 / t0.elapsed().as_secs_f64()) * secs).max(10.0) as usize;
    let mut rates = Vec::new();
    let mut cpu_rates = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let cpu: Vec<Option<u64>> = std::thread::scope(|s| {
            let hs: Vec<_> = bufs
                .iter_mut()
                .enumerate()
                .map(|(k, b)| {
                    s.spawn(move || {
                        let c0 = thread_cpu_ns();
                        for i in 0..per_run {
                            let (h, e, y) = poses[(i + 17 * k) % poses.len()];
                            b.observe(&rs[h], rig, e, y);
                        }
                        Some(thread_cpu_ns()? - c0?)
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        rates.push((per_run * threads) as f64 / t.elapsed().as_secs_f64());
        if let Some(ns) = cpu[0] {
            cpu_rates.push(per_run as f64 / (ns as f64 * 1e-9));
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v[v.len() / 2]
    };
    let cpu = (!cpu_rates.is_empty()).then(|| median(&mut cpu_rates));
    (median(&mut rates), cpu)
}

/// Peer medians from `benches/peers/render/results/*.json`: (label, res, unit, median).
fn peer_rows() -> Vec<(String, String, String, f64)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/peers/render/results");
    let mut out = Vec::new();
    for (file, tool) in [("pybullet_render.json", "pybullet"), ("mujoco_render.json", "mujoco")] {
        let Ok(text) = std::fs::read_to_string(format!("{dir}/{file}")) else {
            continue;
        };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
            continue;
        };
        for r in v["results"].as_array().into_iter().flatten() {
            let (Some(work), Some(res), Some(unit), Some(med)) = (
                r["work"].as_str(),
                r["res"].as_str(),
                r["unit"].as_str(),
                r["median"].as_f64(),
            ) else {
                continue;
            };
            out.push((format!("{tool}: {work}"), res.to_string(), unit.to_string(), med));
        }
    }
    out
}

/// The peer rows comparable with ours: all RGB + depth + seg in one observation.
fn comparable(work: &str) -> bool {
    work.contains("RGB+depth+seg (call)") || work.contains("lowlevel") || work.contains("stitched_gvln")
}

fn main() {
    let bh_path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/data/box_house.json");
    let bh = gvln_scenes::BoxHouse::load(bh_path).expect("peer box house");
    let scene = bh.to_scene();
    let r = Renderer::new(&scene);
    let poses: Vec<(usize, Vec3, f32)> = bh
        .camera_poses
        .iter()
        .map(|p| (0, Vec3::new(p.x, p.y, p.z), p.yaw_rad()))
        .collect();
    let box_house = [r];
    let r = &box_house[0];
    // generated houses: 20 seeds, an eye at each room's centre, 1.25 m high, facing 4 ways
    let gen = gvln_scenes::HouseGenerator::new(gvln_scenes::HouseSpec::default()).expect("default house spec");
    let houses: Vec<gvln_scenes::Scene> = (0..20).map(|s| gen.generate(s).expect("house")).collect();
    let house_rs: Vec<Renderer> = houses.iter().map(Renderer::new).collect();
    let house_rs_plain: Vec<Renderer> = houses
        .iter()
        .map(|h| Renderer::new(h).with_occlusion_culling(false))
        .collect();
    let house_poses: Vec<(usize, Vec3, f32)> = houses
        .iter()
        .enumerate()
        .flat_map(|(h, sc)| {
            sc.rooms.iter().flat_map(move |room| {
                let c = room.rects[0].center_m();
                (0..4).map(move |k| {
                    (
                        h,
                        Vec3::new(c[0], c[1], 1.25),
                        k as f32 * std::f32::consts::FRAC_PI_2 + 0.3,
                    )
                })
            })
        })
        .collect();
    let mean_tris = house_rs.iter().map(|r| r.triangle_count()).sum::<usize>() / house_rs.len();
    let peers = peer_rows();
    println!("load average at start: {}", load_average());
    println!(
        "render bench: box house ({} triangles), {} camera poses, RGB+depth+instance, textures on",
        r.triangle_count(),
        poses.len()
    );
    let case = |name: &str, res: &str, unit: &'static str, rig: Rig, generated: bool| {
        (name.to_string(), res.to_string(), unit, rig, generated, false)
    };
    // the third flag: occlusion culling off, the peer of the generated-house cases
    let cases = vec![
        case("single HFOV 90", "128x128", "frames/s", Rig::single(128, 128), false),
        case("single HFOV 90", "256x256", "frames/s", Rig::single(256, 256), false),
        case("single HFOV 90", "320x240", "frames/s", Rig::single(320, 240), false),
        case(
            "stitched groundingvln, pitch 15 deg",
            "3x320x256",
            "obs/s",
            Rig::stitched(15.0),
            false,
        ),
        case(
            "stitched groundingvln, pitch 0 deg",
            "3x320x256",
            "obs/s",
            Rig::stitched(0.0),
            false,
        ),
        case(
            "depth only (PointNav) HFOV 90",
            "128x128",
            "frames/s",
            Rig::depth_only(128, 128),
            false,
        ),
        case(
            "GENERATED houses: depth only (PointNav)",
            "128x128",
            "frames/s",
            Rig::depth_only(128, 128),
            true,
        ),
        case(
            "GENERATED houses: single HFOV 90",
            "320x240",
            "frames/s",
            Rig::single(320, 240),
            true,
        ),
        case(
            "GENERATED houses: stitched, pitch 15 deg",
            "3x320x256",
            "obs/s",
            Rig::stitched(15.0),
            true,
        ),
        (
            "GENERATED, no occlusion culling: single".to_string(),
            "320x240".to_string(),
            "frames/s",
            Rig::single(320, 240),
            true,
            true,
        ),
        (
            "GENERATED, no occlusion culling: stitched".to_string(),
            "3x320x256".to_string(),
            "obs/s",
            Rig::stitched(15.0),
            true,
            true,
        ),
    ];
    // RENDER_BENCH_ONLY=320x240 (a resolution) runs only the matching cases
    let only = std::env::var("RENDER_BENCH_ONLY").ok();
    let case = std::env::var("RENDER_BENCH_CASE").ok();
    let one_thread = std::env::var("RENDER_BENCH_ONE_THREAD").is_ok_and(|v| v == "1");
    println!(
        "generated houses: 20 (HouseSpec::default, seeds 0..20), mean {mean_tris} triangles, {} eye poses",
        house_poses.len()
    );
    for (name, res, unit, rig, generated, plain) in &cases {
        let (rs, ps) = if *plain {
            (&house_rs_plain[..], &house_poses[..])
        } else if *generated {
            (&house_rs[..], &house_poses[..])
        } else {
            (&box_house[..], &poses[..])
        };
        if only.as_ref().is_some_and(|o| o != res) || case.as_ref().is_some_and(|c| !name.contains(c.as_str())) {
            continue;
        }
        let (one, one_cpu) = measure(rs, rig, ps, 1);
        let cpu = |c: Option<f64>| c.map_or("n/a".to_string(), |c| format!("{c:.1}"));
        // Two builds side by side (one thread each) have no two-thread columns to print.
        let two_threads = if one_thread {
            "2 threads skipped (RENDER_BENCH_ONE_THREAD=1)".to_string()
        } else {
            let (two, two_cpu) = measure(rs, rig, ps, 2);
            // scaling on two cores: wall-clock (hurt by other load) and from CPU time (two
            // threads each at their per-CPU-second rate, relative to one thread's)
            let cpu_scaling = match (one_cpu, two_cpu) {
                (Some(a), Some(b)) => format!("{:.2}", 2.0 * b / a),
                _ => "n/a".to_string(),
            };
            format!(
                "2 threads {two:>8.1} {unit} ({} per CPU-s per thread)   scaling x{:.2} wall, x{cpu_scaling} CPU-time",
                cpu(two_cpu),
                two / one
            )
        };
        println!(
            "gvln  {name:<38} {res:<10} 1 thread {one:>8.1} {unit} ({} per CPU-s)   {two_threads}   load {}",
            cpu(one_cpu),
            load_average()
        );
        for (label, pres, punit, med) in &peers {
            if pres == res && punit == unit && comparable(label) && !generated && !rig.depth_only {
                println!("        vs {label:<90} {med:>8.1}  ratio x{:.1}", one / med);
            }
        }
    }
    if case.as_ref().is_none_or(|c| "fill kernels".contains(c.as_str())) {
        fill_kernels(&houses, &house_poses);
    }
}

/// The AVX-512 fill kernel against the AVX2 one in the same run: windows of every pose, the two
/// taking turns (order reversed every window), one thread; the median per-window time ratio.
fn fill_kernels(houses: &[gvln_scenes::Scene], poses: &[(usize, Vec3, f32)]) {
    let build = |wide: bool| -> Vec<Renderer> { houses.iter().map(|h| Renderer::new(h).with_avx512(wide)).collect() };
    let (avx2, avx512) = (build(false), build(true));
    if !avx512[0].avx512() {
        println!("fill kernels: no AVX-512F on this CPU, nothing to compare");
        return;
    }
    // the replay's strided depth panel: a stride-3 groundingvln camera, far plane just past 5 m
    let panel = Rig {
        cams: vec![(
            CameraSpec::from_hfov(107, 86, 60f32.to_radians(), 0.05, 5.05).unwrap(),
            0,
            0.0,
        )],
        width: 107,
        height: 86,
        pitch_down: 15f32.to_radians(),
        depth_only: true,
    };
    for (name, rig) in [("stitched 3x320x256", Rig::stitched(15.0)), ("107x86 depth", panel)] {
        let mut b = Buffers::new(&rig);
        let mut window = |rs: &[Renderer]| {
            let t = Instant::now();
            for &(h, e, y) in poses {
                b.observe(&rs[h], &rig, e, y);
            }
            t.elapsed().as_secs_f64()
        };
        window(&avx512);
        let mut ratios = Vec::new();
        for k in 0..12 {
            let (a, w) = if k % 2 == 0 {
                let a = window(&avx2);
                (a, window(&avx512))
            } else {
                let w = window(&avx512);
                (window(&avx2), w)
            };
            ratios.push(w / a);
        }
        ratios.sort_by(|a, b| a.partial_cmp(b).unwrap());
        println!(
            "fill kernels, {name}, {} poses x 12 windows: AVX-512 / AVX2 (peer) time per window, median {:.3} (range {:.3}-{:.3})",
            poses.len(),
            ratios[ratios.len() / 2],
            ratios[0],
            ratios[ratios.len() - 1]
        );
    }
}
