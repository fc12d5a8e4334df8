//! [`Agent`]: the cylinder agent moved by collide-and-slide, under velocity control or VLN-CE
//! primitive actions.

use gvln_scenes::InstanceId;

use crate::error::{Result, SimError};
use crate::frames::wrap_angle;
use crate::math::Vec2;
use crate::physics::PhysicsWorld;
use crate::robot::{AgentConfig, DiffDrive, PlanarPose, PrimitiveAction};

/// Spacing of the support probes along a motion in a multi-storey scene, metres.
const SUPPORT_PROBE_M: f32 = 0.01;

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepOutcome {
    /// Whether any motion of the step was clipped by an obstacle (Habitat's
    /// `previous_step_collided`).
    pub collided: bool,
    /// Path length actually travelled, metres.
    pub moved_m: f32,
    /// Heading change, radians (counter-clockwise positive).
    pub rotated_rad: f32,
    /// Number of shape casts that met an obstacle during the step.
    pub contacts: u32,
    /// The first obstacle touched, if any.
    pub hit: Option<InstanceId>,
}

/// The result of one collide-and-slide motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slide {
    /// Where the agent ends, world xy, metres.
    pub end: Vec2,
    /// Length of the polyline travelled, metres.
    pub travelled_m: f32,
    /// Casts that met an obstacle.
    pub contacts: u32,
    /// First obstacle met.
    pub hit: Option<InstanceId>,
}

/// The agent: config, drive state and collision counters.
///
/// Motion is kinematic in the floor plane. A desired displacement is executed by
/// collide-and-slide: the agent cylinder is shape-cast along it (plus one skin); at a contact the
/// agent stops a skin (`skin_m`) short of the obstacle (backing off along the motion, so it stays on the swept,
/// collision-free path), and with `allow_sliding` the rest of the motion is projected onto the
/// contact plane (its tangential component kept) and cast again, up to `slide_iterations` times.
/// Without sliding it stops at the contact. Turning in place never collides (the body is round).
#[derive(Clone, Debug, PartialEq)]
pub struct Agent {
    /// The config (validated at construction, never rewritten).
    pub config: AgentConfig,
    /// Drive state: pose and current speeds.
    pub drive: DiffDrive,
    /// Number of steps so far whose motion was clipped.
    pub collision_count: u64,
    /// Whether the last step was clipped.
    pub previous_step_collided: bool,
    /// Height of the agent's feet (its support surface), metres: always 0 in a single-storey
    /// scene; in a multi-storey one it follows floors, treads and landings
    /// ([`crate::physics::StoreySupport`]).
    pub z_m: f32,
}

impl Agent {
    /// An agent at rest at the origin, heading +X. Errors if the config is invalid.
    pub fn new(config: AgentConfig) -> Result<Self> {
        config.validate()?;
        let drive = DiffDrive::new(&config, PlanarPose::default());
        Ok(Agent {
            config,
            drive,
            collision_count: 0,
            previous_step_collided: false,
            z_m: 0.0,
        })
    }

    /// Current pose.
    pub fn pose(&self) -> PlanarPose {
        self.drive.pose
    }

    /// Place the agent (at rest) without checking obstacles; [`crate::world::World::set_agent_pose`]
    /// checks. Errors on a non-finite component, naming it.
    pub fn set_pose_unchecked(&mut self, pose: PlanarPose) -> Result<()> {
        for (name, v) in [("x_m", pose.x_m), ("y_m", pose.y_m), ("yaw_rad", pose.yaw_rad)] {
            if !v.is_finite() {
                return Err(SimError::OutOfRange(format!("agent pose `{name}` = {v} is not finite")));
            }
        }
        self.drive.pose = PlanarPose::new(pose.x_m, pose.y_m, wrap_angle(pose.yaw_rad));
        self.drive.halt();
        self.previous_step_collided = false;
        Ok(())
    }

    /// Collide-and-slide the agent from `from` along `motion` (world, metres) without changing
    /// its state (at its current feet height [`Self::z_m`]).
    pub fn slide(&self, physics: &PhysicsWorld, from: Vec2, motion: Vec2) -> Slide {
        self.slide_at(physics, from, self.z_m, motion)
    }

    /// [`Self::slide`] with the feet at height `z_m` (ignored in a single-storey scene).
    pub fn slide_at(&self, physics: &PhysicsWorld, from: Vec2, z_m: f32, motion: Vec2) -> Slide {
        let skin = self.config.skin_m;
        let mut pos = from;
        let mut rem = motion;
        let mut prev_normal: Option<Vec2> = None;
        let mut out = Slide {
            end: from,
            travelled_m: 0.0,
            contacts: 0,
            hit: None,
        };
        for _ in 0..self.config.slide_iterations {
            let len = rem.length();
            if len <= 1e-7 {
                break;
            }
            // Cast a skin further than the motion, so a motion ending closer than the skin to an
            // obstacle is clipped too and the agent never comes to rest touching it.
            let Some(hit) = physics.cast_agent_at(pos, z_m, rem * (1.0 + skin / len)) else {
                pos += rem;
                out.travelled_m += len;
                break;
            };
            let toi = hit.toi * (1.0 + skin / len);
            // Back off along the motion so the gap along the normal is `skin` (or stay put when
            // already closer): the agent only ever stops on the swept, collision-free path. A
            // grazing approach backs off to the start, and the slide below keeps the motion.
            let cos_in = (-rem.dot(hit.normal) / len).max(1e-6);
            let t = (toi - skin / (cos_in * len)).max(0.0);
            if t >= 1.0 {
                pos += rem;
                out.travelled_m += len;
                break;
            }
            out.contacts += 1;
            out.hit.get_or_insert(hit.instance);
            pos += rem * t;
            out.travelled_m += len * t;
            if !self.config.allow_sliding {
                break;
            }
            let left = rem * (1.0 - t);
            // Keep the tangential part: remove only the component going into the obstacle.
            let mut next = left - hit.normal * left.dot(hit.normal).min(0.0);
            if let Some(pn) = prev_normal {
                // In the plane, a motion blocked by two contacts (an inside corner) has nowhere
                // left to go.
                if next.dot(pn) < 0.0 {
                    next = Vec2::ZERO;
                }
            }
            prev_normal = Some(hit.normal);
            rem = next;
        }
        out.end = pos;
        out
    }

    /// Move by `motion` (world, metres) with collide-and-slide and update the pose.
    fn translate(&mut self, physics: &PhysicsWorld, motion: Vec2, outcome: &mut StepOutcome) -> bool {
        let mut s = self.slide(physics, self.drive.pose.xy(), motion);
        if let Some(st) = &physics.storeys {
            // follow the support along the chord of the slide (sub-steps are short); a missing
            // support or a drop deeper than max climb stops the agent like a wall, 1 mm short
            let from = self.drive.pose.xy();
            let chord = s.end - from;
            let n = (chord.length() / SUPPORT_PROBE_M).ceil().max(1.0) as u32;
            let mut z = self.z_m;
            let mut end = s.end;
            let mut blocked = false;
            for i in 1..=n {
                let p = from + chord * (i as f32 / n as f32);
                match st.step_height(p, z) {
                    Some(h) => z = h,
                    None => {
                        // bisect the edge between the last supported sample and this one
                        let (mut a, mut b) = ((i - 1) as f32 / n as f32, i as f32 / n as f32);
                        for _ in 0..12 {
                            let m = 0.5 * (a + b);
                            match st.step_height(from + chord * m, z) {
                                Some(h) => {
                                    a = m;
                                    z = h;
                                }
                                None => b = m,
                            }
                        }
                        end = from + chord * a;
                        blocked = true;
                        break;
                    }
                }
            }
            if blocked {
                s.travelled_m = (end - from).length();
                s.end = end;
                s.contacts += 1;
            }
            self.z_m = z;
        }
        self.drive.pose.x_m = s.end.x;
        self.drive.pose.y_m = s.end.y;
        outcome.moved_m += s.travelled_m;
        outcome.contacts += s.contacts;
        if outcome.hit.is_none() {
            outcome.hit = s.hit;
        }
        outcome.collided |= s.contacts > 0;
        s.contacts > 0
    }

    fn finish(&mut self, outcome: StepOutcome) -> StepOutcome {
        self.previous_step_collided = outcome.collided;
        self.collision_count += outcome.collided as u64;
        outcome
    }

    /// Execute one VLN-CE primitive action. `MoveForward` moves `forward_step_m` along the
    /// heading in sub-steps of at most `max_substep_m` (each a continuous shape cast, so no
    /// obstacle can be tunnelled, and sliding follows walls); without sliding it stops at the
    /// first contact. Turns rotate in place. The drive is left at rest.
    pub fn apply(&mut self, physics: &PhysicsWorld, action: PrimitiveAction) -> StepOutcome {
        let mut out = StepOutcome::default();
        self.drive.halt();
        match action {
            PrimitiveAction::Stop => {}
            PrimitiveAction::MoveForward => {
                let n = (self.config.forward_step_m / self.config.max_substep_m).ceil().max(1.0) as u32;
                let sub = self.drive.pose.forward() * (self.config.forward_step_m / n as f32);
                for _ in 0..n {
                    if self.translate(physics, sub, &mut out) && !self.config.allow_sliding {
                        break;
                    }
                }
            }
            PrimitiveAction::TurnLeft | PrimitiveAction::TurnRight => {
                let sign = if action == PrimitiveAction::TurnLeft { 1.0 } else { -1.0 };
                out.rotated_rad = sign * self.config.turn_angle_rad;
                self.drive.pose.yaw_rad = wrap_angle(self.drive.pose.yaw_rad + out.rotated_rad);
            }
        }
        self.finish(out)
    }

    /// Drive with the twist command `(v_m_s, omega_rad_s)` for `dt_s` seconds, in equal ticks of
    /// at most `physics_dt_s`. Each tick ramps the speeds (acceleration limits), integrates the
    /// exact arc, then collide-and-slides along its chord (the arc's sagitta, `≤ |d| |ω dt| / 8`,
    /// is far below the skin at control rates). Errors (before moving) on commands beyond the
    /// speed limits or a non-positive / non-finite `dt_s`.
    pub fn step_velocity(
        &mut self,
        physics: &PhysicsWorld,
        v_m_s: f32,
        omega_rad_s: f32,
        dt_s: f32,
    ) -> Result<StepOutcome> {
        self.drive.check_command(v_m_s, omega_rad_s, dt_s)?;
        // The 1e-4 slack keeps dt_s == physics_dt_s (up to rounding) a single tick.
        let ticks = ((dt_s / self.config.physics_dt_s) - 1e-4).ceil().max(1.0) as u32;
        let h = dt_s / ticks as f32;
        let mut out = StepOutcome::default();
        for _ in 0..ticks {
            let before = self.drive.pose;
            let free = self.drive.step(v_m_s, omega_rad_s, h)?;
            self.drive.pose = before;
            self.drive.pose.yaw_rad = free.yaw_rad;
            out.rotated_rad += wrap_angle(free.yaw_rad - before.yaw_rad);
            self.translate(physics, free.xy() - before.xy(), &mut out);
        }
        Ok(self.finish(out))
    }

    /// [`Self::step_velocity`] with wheel rim speeds (m/s) instead of a twist.
    pub fn step_wheels(
        &mut self,
        physics: &PhysicsWorld,
        left_m_s: f32,
        right_m_s: f32,
        dt_s: f32,
    ) -> Result<StepOutcome> {
        let (v, w) = self.drive.twist_from_wheels(left_m_s, right_m_s);
        self.step_velocity(physics, v, w, dt_s)
    }
}
