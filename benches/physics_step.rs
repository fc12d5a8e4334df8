//! Agent physics steps/s on the peer box house, against pybullet and MuJoCo measured in the same
//! run (`benches/peers/physics/run_peers.sh` runs the peers, then this bench).
//!
//! Same work as `shared/peers/bench_{pybullet,mujoco}_physics.py`: the cylinder robot of
//! `box_house.json` (r 0.18 m, h 1.2 m, 2 cm floor clearance), v = 0.5 m/s, yaw rate from
//! `robot.yaw_rates` switching every 2 s, dt = 1/60 s, STEPS steps per run from the start pose,
//! RUNS timed runs after a 600-step warm-up, the whole loop (command + step) timed. Our step is
//! `World::step_velocity` (diff-drive arc + collide-and-slide). The acceleration limits are the
//! peers' actuator limits over the robot's mass / inertia (500 N / 20 kg = 25 m/s²,
//! 50 N·m / (½·20·0.18²) ≈ 154 rad/s²), so our speeds ramp as theirs do.
//!
//! Env: RUNS (5), STEPS (36000), BOX_HOUSE (path), GVLN_PEER_RESULTS (dir with the peers'
//! `*_physics.json`; default `benches/peers/physics/results`). Writes `gvln_physics.json` there.

use std::time::Instant;

use gvln_scenes::BoxHouse;
use gvln_sim::robot::{AgentConfig, PrimitiveAction};
use gvln_sim::world::World;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

struct Validation {
    contact_steps: u64,
    path_length_m: f64,
    min_clearance_m: f32,
    final_pose: [f32; 3],
}

fn run(world: &mut World, bh: &BoxHouse, steps: usize) -> f64 {
    let rb = &bh.robot;
    world
        .set_agent_pose(rb.start.x, rb.start.y, rb.start.yaw)
        .expect("start pose is free");
    let (dt, v, period, rates) = (rb.dt, rb.v, rb.yaw_rate_period_s, &rb.yaw_rates);
    let t0 = Instant::now();
    for k in 0..steps {
        let w = rates[((k as f64 * dt / period) as usize) % rates.len()];
        world.step_velocity(v, w, dt as f32).expect("command within limits");
    }
    steps as f64 / t0.elapsed().as_secs_f64()
}

fn validate(world: &mut World, bh: &BoxHouse, steps: usize) -> Validation {
    let rb = &bh.robot;
    world.set_agent_pose(rb.start.x, rb.start.y, rb.start.yaw).unwrap();
    let boxes: Vec<_> = bh
        .boxes
        .iter()
        .filter(|b| b.kind != "floor" && b.kind != "ceiling")
        .collect();
    let mut val = Validation {
        contact_steps: 0,
        path_length_m: 0.0,
        min_clearance_m: f32::INFINITY,
        final_pose: [0.0; 3],
    };
    for k in 0..steps {
        let w = rb.yaw_rates[((k as f64 * rb.dt / rb.yaw_rate_period_s) as usize) % rb.yaw_rates.len()];
        let out = world.step_velocity(rb.v, w, rb.dt as f32).unwrap();
        val.contact_steps += out.collided as u64;
        val.path_length_m += out.moved_m as f64;
        let p = world.agent_pose();
        for b in &boxes {
            let dx = ((p.x_m - b.center[0]).abs() - b.half_extents[0]).max(0.0);
            let dy = ((p.y_m - b.center[1]).abs() - b.half_extents[1]).max(0.0);
            val.min_clearance_m = val.min_clearance_m.min(dx.hypot(dy) - rb.radius);
        }
    }
    let p = world.agent_pose();
    val.final_pose = [p.x_m, p.y_m, p.yaw_rad];
    val
}

fn median(xs: &[f64]) -> f64 {
    let mut s = xs.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn main() {
    // `cargo bench` passes `--bench`; ignore arguments.
    let root = env!("CARGO_MANIFEST_DIR");
    let house = std::env::var("BOX_HOUSE").unwrap_or_else(|_| format!("{root}/scenes/data/box_house.json"));
    let results =
        std::env::var("GVLN_PEER_RESULTS").unwrap_or_else(|_| format!("{root}/benches/peers/physics/results"));
    let (runs, steps) = (env_usize("RUNS", 5), env_usize("STEPS", 36000));

    let bh = BoxHouse::load(&house).unwrap_or_else(|e| panic!("{house}: {e}"));
    let rb = &bh.robot;
    // the peers' servo limits over the file's mass and the solid cylinder's inertia; the lift under the
    // peers' cylinder is what the agent may step over
    let inertia = 0.5 * rb.mass * rb.radius * rb.radius;
    let config = AgentConfig {
        radius_m: rb.radius,
        height_m: rb.height,
        max_climb_m: rb.z_clearance,
        allow_sliding: true,
        max_linear_accel_m_s2: rb.max_force_n / rb.mass,
        max_angular_accel_rad_s2: rb.max_yaw_torque_nm / inertia,
        physics_dt_s: rb.dt as f32,
        ..AgentConfig::rxr_ce()
    };
    let mut world = World::new(&bh.to_scene(), config).expect("box house builds");

    let val = validate(&mut world, &bh, steps);
    println!(
        "validation: contact_steps {} / {steps}, path_length_m {:.2}, min_clearance_m {:.2e} (cylinder vs AABB), \
         final_xy_yaw {:?}",
        val.contact_steps, val.path_length_m, val.min_clearance_m, val.final_pose
    );
    assert!(
        val.min_clearance_m >= -1e-3,
        "the agent overlapped a box by {} m",
        -val.min_clearance_m
    );

    run(&mut world, &bh, 600); // warm-up
    let sps: Vec<f64> = (0..runs).map(|_| run(&mut world, &bh, steps)).collect();
    let (min, med, max) = (
        sps.iter().cloned().fold(f64::INFINITY, f64::min),
        median(&sps),
        sps.iter().cloned().fold(0.0, f64::max),
    );
    println!("gvln physics_step: {runs} runs x {steps} steps: min {min:.0} / median {med:.0} / max {max:.0} steps/s");

    // VLN-CE primitive actions (no peer runs these): seeded random FORWARD / TURN mix.
    let actions: Vec<PrimitiveAction> = {
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        (0..steps)
            .map(|_| PrimitiveAction::from_index(rng.random_range(1..4)).unwrap())
            .collect()
    };
    let prim = |world: &mut World| {
        world.set_agent_pose(rb.start.x, rb.start.y, rb.start.yaw).unwrap();
        let t0 = Instant::now();
        let mut collided = 0u64;
        for &a in &actions {
            collided += world.step_primitive(a).collided as u64;
        }
        (actions.len() as f64 / t0.elapsed().as_secs_f64(), collided)
    };
    let prim_runs: Vec<(f64, u64)> = (0..runs).map(|_| prim(&mut world)).collect();
    let prim_med = median(&prim_runs.iter().map(|r| r.0).collect::<Vec<_>>());
    println!(
        "gvln primitive actions (1/3 each FORWARD 0.25 m in 5 sub-steps / TURN): median {prim_med:.0} actions/s \
         ({} collided of {steps})",
        prim_runs[0].1
    );

    for peer in ["pybullet", "mujoco"] {
        let path = format!("{results}/{peer}_physics.json");
        match std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        {
            Some(j) => {
                let pm = j["median"].as_f64().unwrap_or(f64::NAN);
                let ver = j["version"].as_str().unwrap_or("?");
                let contacts = &j["validation"]["contact_steps"];
                println!(
                    "  vs {peer} {ver}: median {pm:.0} steps/s (contact steps {contacts}) -> ratio {:.2}x",
                    med / pm
                );
            }
            None => println!("  vs {peer}: no results at {path} (run benches/peers/physics/run_peers.sh)"),
        }
    }

    let out = serde_json::json!({
        "tool": "gvln",
        "work": "World::step_velocity: diff-drive arc + collide-and-slide, 54 static boxes, dt=1/60",
        "unit": "steps/s",
        "steps_per_run": steps,
        "min": min, "median": med, "max": max, "runs": sps,
        "primitive_actions_per_s_median": prim_med,
        "validation": {
            "contact_steps": val.contact_steps,
            "steps": steps,
            "min_clearance_m": val.min_clearance_m,
            "path_length_m": val.path_length_m,
            "final_xy_yaw": val.final_pose,
        },
    });
    if std::fs::create_dir_all(&results).is_ok() {
        let _ = std::fs::write(
            format!("{results}/gvln_physics.json"),
            serde_json::to_string_pretty(&out).unwrap(),
        );
    }
}
