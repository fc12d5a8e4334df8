//! [`World`]: one house's collision world and its agent.

use gvln_scenes::Scene;

use crate::error::{Result, SimError};
use crate::physics::PhysicsWorld;
use crate::robot::{Agent, AgentConfig, PlanarPose, PrimitiveAction, StepOutcome};

/// A scene's static collision world plus the agent moving in it. Fields are public (like rapier's
/// `PhysicsWorld`) so other layers can borrow the parts they need.
///
/// ```
/// use gvln_scenes::{Rect, Scene};
/// use gvln_sim::robot::{AgentConfig, PrimitiveAction};
/// use gvln_sim::world::World;
///
/// let scene = Scene::empty("empty", Rect::new([-5.0, -5.0], [5.0, 5.0]), 2.6);
/// let mut world = World::new(&scene, AgentConfig::r2r_ce()).unwrap();
/// world.set_agent_pose(0.0, 0.0, 0.0).unwrap();
/// let out = world.step_primitive(PrimitiveAction::MoveForward);
/// assert!(!out.collided && (world.agent_pose().x_m - 0.25).abs() < 1e-6);
/// ```
pub struct World {
    /// Static colliders and queries.
    pub physics: PhysicsWorld,
    /// The agent.
    pub agent: Agent,
    /// Simulated time of velocity control so far, seconds.
    pub time_s: f64,
    /// Steps taken so far (primitive actions and velocity commands alike).
    pub steps: u64,
}

impl World {
    /// Build the collision world of `scene` for an agent with `config` (validated). The agent
    /// starts at the origin heading +X, unchecked: place it with [`World::set_agent_pose`].
    pub fn new(scene: &Scene, config: AgentConfig) -> Result<World> {
        let physics = PhysicsWorld::from_scene(scene, &config)?;
        let agent = Agent::new(config)?;
        Ok(World {
            physics,
            agent,
            time_s: 0.0,
            steps: 0,
        })
    }

    /// Place the agent at rest at `(x_m, y_m)` (world, metres) with heading `yaw_rad`. Errors,
    /// leaving the pose unchanged, if a component is not finite or the agent would overlap an
    /// obstacle there.
    ///
    /// In a multi-storey scene the agent stays on its current storey: its feet go to the support
    /// under `(x_m, y_m)` reachable from its current height ([`Self::set_agent_pose_at_height`]).
    pub fn set_agent_pose(&mut self, x_m: f32, y_m: f32, yaw_rad: f32) -> Result<()> {
        if self.physics.storeys.is_some() {
            return self.set_agent_pose_at_height(x_m, y_m, self.agent.z_m, yaw_rad);
        }
        let pose = PlanarPose::new(x_m, y_m, yaw_rad);
        let mut probe = self.agent.clone();
        probe.set_pose_unchecked(pose)?;
        self.physics.check_agent_free(pose.xy())?;
        self.agent = probe;
        Ok(())
    }

    /// Place the agent at rest at `(x_m, y_m)` with its feet on the highest support surface at
    /// most `max_climb_m` above `z_m` (floor, tread, landing). Errors, leaving the pose
    /// unchanged, on a non-finite component, no support there, or an obstacle in the way. In a
    /// single-storey scene only `z_m == 0` is valid (the agent lives on z = 0).
    pub fn set_agent_pose_at_height(&mut self, x_m: f32, y_m: f32, z_m: f32, yaw_rad: f32) -> Result<()> {
        let pose = PlanarPose::new(x_m, y_m, yaw_rad);
        let Some(st) = &self.physics.storeys else {
            if z_m != 0.0 {
                return Err(SimError::OutOfRange(format!(
                    "agent height {z_m} m in a single-storey scene (only 0 is valid)"
                )));
            }
            return self.set_agent_pose(x_m, y_m, yaw_rad);
        };
        if !z_m.is_finite() {
            return Err(SimError::OutOfRange(format!("agent height {z_m} is not finite")));
        }
        let mut probe = self.agent.clone();
        probe.set_pose_unchecked(pose)?;
        let Some(z) = st.support_z(pose.xy(), z_m) else {
            return Err(SimError::OutOfRange(format!(
                "no floor or stair under ({x_m}, {y_m}) at most {} m above {z_m} m",
                st.max_climb_m
            )));
        };
        if let Some(id) = st.agent_overlapping(pose.xy(), z) {
            return Err(SimError::OutOfRange(format!(
                "agent at ({x_m}, {y_m}, {z}) overlaps obstacle instance {id}"
            )));
        }
        probe.z_m = z;
        self.agent = probe;
        Ok(())
    }

    /// `world_from_base` of the agent with its feet at [`Self::agent_z_m`] (what a camera rig
    /// mounted on the agent renders from; equal to the planar pose's in a single-storey scene).
    pub fn agent_world_from_base(&self) -> crate::math::Pose {
        let mut p = self.agent.pose().world_from_base();
        p.translation.z = self.agent.z_m;
        p
    }

    /// Height of the agent's feet, metres (0 in a single-storey scene).
    pub fn agent_z_m(&self) -> f32 {
        self.agent.z_m
    }

    /// The agent's pose.
    pub fn agent_pose(&self) -> PlanarPose {
        self.agent.pose()
    }

    /// Execute one VLN-CE primitive action (see [`Agent::apply`]).
    pub fn step_primitive(&mut self, action: PrimitiveAction) -> StepOutcome {
        self.steps += 1;
        self.agent.apply(&self.physics, action)
    }

    /// Drive with forward speed `v_m_s` and yaw rate `omega_rad_s` for `dt_s` seconds (see
    /// [`Agent::step_velocity`]).
    pub fn step_velocity(&mut self, v_m_s: f32, omega_rad_s: f32, dt_s: f32) -> Result<StepOutcome> {
        let out = self.agent.step_velocity(&self.physics, v_m_s, omega_rad_s, dt_s)?;
        self.steps += 1;
        self.time_s += dt_s as f64;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec2;
    use crate::physics::test_support::{box_scene, peer_box_house, TestBox};
    use rand::{Rng, SeedableRng};

    fn rxr() -> AgentConfig {
        AgentConfig::rxr_ce()
    }

    /// A wall whose near face is the plane x = 2.0.
    fn wall_at_x2(thickness: f32) -> TestBox {
        TestBox::standing(2.0 + 0.5 * thickness, 0.0, 0.5 * thickness, 20.0, 2.5)
    }

    #[test]
    fn driving_into_a_wall_for_10_s_stays_outside() {
        let wall = wall_at_x2(0.2);
        for sliding in [true, false] {
            for yaw_deg in [0.0f32, 20.0, -45.0, 70.0] {
                for omega in [0.0f32, 0.4] {
                    let cfg = AgentConfig {
                        allow_sliding: sliding,
                        ..rxr()
                    };
                    let r = cfg.radius_m;
                    let mut w = World::new(&box_scene(&[wall]), cfg).unwrap();
                    w.set_agent_pose(1.0, 0.0, yaw_deg.to_radians()).unwrap();
                    let mut collided = 0;
                    for tick in 0..600 {
                        // keep heading roughly into the wall: oscillate the yaw rate
                        let om = if (tick / 60) % 2 == 0 { omega } else { -omega };
                        let out = w.step_velocity(0.9, om, 1.0 / 60.0).unwrap();
                        collided += out.collided as u32;
                        let p = w.agent_pose();
                        let gap = 2.0 - p.x_m; // distance from the centre to the wall plane
                        assert!(
                            gap >= r - 1e-3,
                            "sliding {sliding} yaw {yaw_deg} tick {tick}: gap {gap}"
                        );
                    }
                    assert!(collided > 100, "the test must actually push into the wall ({collided})");
                    assert_eq!(w.agent.collision_count, collided as u64);
                }
            }
        }
    }

    #[test]
    fn sliding_at_45_degrees_keeps_the_tangential_component() {
        let wall = wall_at_x2(0.2);
        let cfg = AgentConfig::r2r_ce();
        let (r, d) = (cfg.radius_m, cfg.forward_step_m);
        let mut w = World::new(&box_scene(&[wall]), cfg).unwrap();
        let x0 = 2.0 - r - 0.003;
        w.set_agent_pose(x0, 0.0, std::f32::consts::FRAC_PI_4).unwrap();
        let out = w.step_primitive(PrimitiveAction::MoveForward);
        let p = w.agent_pose();
        assert!(out.collided && out.hit == Some(1), "{out:?}");
        let along = p.y_m;
        let expected = d * std::f32::consts::FRAC_1_SQRT_2;
        assert!((along - expected).abs() < 0.01, "along-wall {along} vs {expected}");
        assert!(p.x_m - x0 < 0.003 && 2.0 - p.x_m >= r, "into-wall {}", p.x_m - x0);

        // Without sliding it stops at the contact.
        let mut w = World::new(&box_scene(&[wall]), rxr()).unwrap();
        let x0 = 2.0 - rxr().radius_m - 0.003;
        w.set_agent_pose(x0, 0.0, std::f32::consts::FRAC_PI_4).unwrap();
        let out = w.step_primitive(PrimitiveAction::MoveForward);
        assert!(out.collided && out.moved_m < 0.005, "{out:?}");
        assert!((w.agent_pose().xy() - Vec2::new(x0, 0.0)).length() < 0.005);
    }

    #[test]
    fn a_thin_wall_is_never_tunnelled() {
        let wall = TestBox::standing(1.02, 0.0, 0.02, 8.0, 2.5); // x in [1.0, 1.04]
        for cfg in [AgentConfig::r2r_ce(), rxr()] {
            let r = cfg.radius_m;
            let mut w = World::new(&box_scene(&[wall]), cfg).unwrap();
            for k in 0..72 {
                let yaw = (k as f32 * 5.0 + 0.37).to_radians();
                w.set_agent_pose(0.5, 0.3 * ((k % 5) as f32 - 2.0), yaw).unwrap();
                for step in 0..16 {
                    w.step_primitive(PrimitiveAction::MoveForward);
                    let p = w.agent_pose();
                    assert!(p.x_m < 1.0, "k {k} step {step}: through the wall at {p:?}");
                    let d = wall.footprint_distance(p.x_m, p.y_m);
                    assert!(d >= r - 1e-3, "k {k} step {step}: overlap d {d}");
                }
            }
        }
    }

    #[test]
    fn turning_in_place_never_collides() {
        let wall = wall_at_x2(0.2);
        let mut w = World::new(&box_scene(&[wall]), AgentConfig::r2r_ce()).unwrap();
        w.set_agent_pose(2.0 - 0.1 - 0.002, 0.0, 0.0).unwrap();
        let start = w.agent_pose();
        for a in [
            PrimitiveAction::TurnLeft,
            PrimitiveAction::TurnRight,
            PrimitiveAction::Stop,
        ] {
            for _ in 0..30 {
                let out = w.step_primitive(a);
                assert!(!out.collided && out.moved_m == 0.0);
            }
        }
        let p = w.agent_pose();
        assert_eq!((p.x_m, p.y_m), (start.x_m, start.y_m));
        let mut expected = start.yaw_rad;
        for _ in 0..5 {
            w.step_primitive(PrimitiveAction::TurnLeft);
            expected += 15f32.to_radians();
        }
        assert!((w.agent_pose().yaw_rad - expected).abs() < 1e-5);
    }

    #[test]
    fn free_space_forward_and_velocity_follow_the_kinematics() {
        let mut w = World::new(&box_scene(&[]), AgentConfig::r2r_ce()).unwrap();
        w.set_agent_pose(1.0, 1.0, std::f32::consts::FRAC_PI_2).unwrap();
        let out = w.step_primitive(PrimitiveAction::MoveForward);
        assert!(!out.collided && (out.moved_m - 0.25).abs() < 1e-5);
        assert!((w.agent_pose().xy() - Vec2::new(1.0, 1.25)).length() < 1e-5);
        // one tick of a twist from rest: speed ramps by accel * dt first
        let cfg = AgentConfig::r2r_ce();
        let dt = 0.05;
        w.set_agent_pose(0.0, 0.0, 0.0).unwrap();
        w.step_velocity(0.5, 0.0, dt).unwrap();
        let v1 = cfg.max_linear_accel_m_s2 * (dt / 3.0);
        // 0.05 s = 3 ticks of 1/60 s: speeds v1, 2 v1, 3 v1
        let expected = v1 * (dt / 3.0) * 6.0;
        assert!(
            (w.agent_pose().x_m - expected).abs() < 1e-6,
            "{} vs {expected}",
            w.agent_pose().x_m
        );
    }

    #[test]
    fn same_seed_same_trajectory_bits() {
        let run = |seed: u64| -> Vec<[u32; 3]> {
            let bh = peer_box_house();
            let cfg = AgentConfig {
                max_climb_m: 0.02,
                ..rxr()
            };
            let mut w = World::new(&bh.to_scene(), cfg).unwrap();
            w.set_agent_pose(bh.robot.start.x, bh.robot.start.y, bh.robot.start.yaw)
                .unwrap();
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
            let mut out = Vec::new();
            for _ in 0..1500 {
                if rng.random_bool(0.3) {
                    let a = PrimitiveAction::from_index(rng.random_range(1..4)).unwrap();
                    w.step_primitive(a);
                } else {
                    let v = rng.random_range(-0.5..1.0);
                    let om = rng.random_range(-2.0..2.0);
                    w.step_velocity(v, om, 1.0 / 30.0).unwrap();
                }
                let p = w.agent_pose();
                out.push([p.x_m.to_bits(), p.y_m.to_bits(), p.yaw_rad.to_bits()]);
            }
            out
        };
        let a = run(7);
        assert_eq!(a, run(7));
        assert_ne!(a, run(8));
    }

    #[test]
    fn invalid_poses_and_commands_are_errors_naming_the_problem() {
        let wall = wall_at_x2(0.2);
        let mut w = World::new(&box_scene(&[wall]), AgentConfig::r2r_ce()).unwrap();
        w.set_agent_pose(0.0, 0.0, 0.0).unwrap();
        for (x, y, yaw, name) in [
            (f32::NAN, 0.0, 0.0, "x_m"),
            (0.0, f32::INFINITY, 0.0, "y_m"),
            (0.0, 0.0, f32::NAN, "yaw_rad"),
        ] {
            let e = w.set_agent_pose(x, y, yaw).unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        }
        let e = w.set_agent_pose(2.05, 0.0, 0.0).unwrap_err().to_string();
        assert!(e.contains("overlaps") && e.contains("instance 1"), "{e}");
        // touching within the radius from outside also overlaps
        assert!(w.set_agent_pose(2.0 - 0.09, 0.0, 0.0).is_err());
        assert_eq!(
            w.agent_pose(),
            PlanarPose::new(0.0, 0.0, 0.0),
            "a rejected pose changes nothing"
        );
        let e = w.step_velocity(5.0, 0.0, 0.1).unwrap_err().to_string();
        assert!(e.contains("v_m_s"), "{e}");
        let e = w.step_velocity(0.1, 0.0, -0.1).unwrap_err().to_string();
        assert!(e.contains("dt_s"), "{e}");
        assert_eq!(w.agent_pose(), PlanarPose::new(0.0, 0.0, 0.0));
        let bad = AgentConfig {
            forward_step_m: 0.0,
            ..AgentConfig::r2r_ce()
        };
        let e = World::new(&box_scene(&[]), bad).err().unwrap().to_string();
        assert!(e.contains("agent.forward_step_m"), "{e}");
    }

    /// The peer robot and schedule for 60 s: the agent never overlaps a box (cylinder vs AABB).
    #[test]
    fn peer_box_house_drive_60_s_never_overlaps() {
        let bh = peer_box_house();
        let rb = &bh.robot;
        let cfg = AgentConfig {
            radius_m: rb.radius,
            height_m: rb.height,
            max_climb_m: 0.02,
            max_linear_accel_m_s2: 25.0,
            max_angular_accel_rad_s2: 150.0,
            ..AgentConfig::rxr_ce()
        };
        let (lo, hi) = (cfg.max_climb_m, cfg.height_m);
        let scene = bh.to_scene();
        let mut w = World::new(&scene, cfg).unwrap();
        assert_eq!(w.physics.num_colliders(), 54, "56 boxes less floor and ceiling");
        w.set_agent_pose(rb.start.x, rb.start.y, rb.start.yaw).unwrap();
        let boxes: Vec<TestBox> = bh
            .boxes
            .iter()
            .filter(|b| b.kind != "floor" && b.kind != "ceiling")
            .map(|b| TestBox {
                center: b.center,
                half: b.half_extents,
            })
            .filter(|b| b.overlaps_band(lo, hi))
            .collect();
        assert!(boxes.len() > 40);
        let dt = rb.dt as f32;
        let (mut collided, mut path, mut clearance) = (0, 0.0, f32::INFINITY);
        for k in 0..3600 {
            let rate = rb.yaw_rates[((k as f64 * rb.dt / rb.yaw_rate_period_s) as usize) % rb.yaw_rates.len()];
            let out = w.step_velocity(rb.v, rate, dt).unwrap();
            collided += out.collided as u32;
            path += out.moved_m;
            let p = w.agent_pose();
            for (i, b) in boxes.iter().enumerate() {
                let d = b.footprint_distance(p.x_m, p.y_m);
                assert!(d >= rb.radius - 1e-3, "tick {k}: overlaps box {i} (d = {d}) at {p:?}");
                clearance = clearance.min(d - rb.radius);
            }
        }
        assert!(collided > 0 && path > 10.0, "collided {collided}, path {path}");
        // stronger than the 1 mm tolerance: no penetration beyond f32 rounding, ever
        assert!(clearance > -1e-5, "min clearance {clearance} m");
    }

    #[test]
    fn collisions_are_counted_per_step_like_habitat() {
        let wall = wall_at_x2(0.2);
        let mut w = World::new(&box_scene(&[wall]), AgentConfig::r2r_ce()).unwrap();
        w.set_agent_pose(0.95, 0.0, 0.0).unwrap();
        // 0.95 m of free space to the contact position x = 1.9: three free FORWARD steps (to
        // 1.7), then every further step collides
        let collided: Vec<bool> = (0..8)
            .map(|_| w.step_primitive(PrimitiveAction::MoveForward).collided)
            .collect();
        assert_eq!(collided, [false, false, false, true, true, true, true, true]);
        assert!(w.agent.previous_step_collided && w.agent.collision_count == 5);
        assert!(
            (w.agent_pose().x_m - (1.9 - 0.002)).abs() < 1e-4,
            "{:?}",
            w.agent_pose()
        );
        w.step_primitive(PrimitiveAction::TurnLeft);
        assert!(!w.agent.previous_step_collided && w.agent.collision_count == 5);
        // wheel speeds: turned away from the wall (12 x 15° = 180°), equal wheels drive
        // straight along the heading
        for _ in 0..11 {
            w.step_primitive(PrimitiveAction::TurnLeft);
        }
        let before = w.agent_pose();
        w.agent.step_wheels(&w.physics, 0.3, 0.3, 1.0).unwrap();
        let p = w.agent_pose();
        assert!((p.yaw_rad - before.yaw_rad).abs() < 1e-6);
        let moved = p.xy() - before.xy();
        assert!(
            moved.perp_dot(before.forward()).abs() < 1e-4 && moved.x < -0.1,
            "{moved:?}"
        );
    }
}
