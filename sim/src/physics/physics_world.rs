//! [`PhysicsWorld`]: the static rapier colliders of a scene and the agent's collision queries.

use gvln_scenes::{InstanceId, Scene, Shape};
use rapier3d::geometry::{Collider, ColliderBuilder, ColliderSet, Ray};
use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::partitioning::{Bvh, BvhBuildStrategy};
use rapier3d::parry::query::{DefaultQueryDispatcher, ShapeCastOptions};
use rapier3d::parry::shape::Cylinder;
use rapier3d::pipeline::{QueryFilter, QueryPipeline};
use rapier3d::prelude::RigidBodySet;

use crate::error::{Result, SimError};
use crate::math::{Pose, Rot3, Vec2, Vec3};
use crate::robot::AgentConfig;

/// Rotation taking parry's Y-axis cylinders to upright (world +Z) ones.
fn z_up() -> Rot3 {
    Rot3::from_rotation_x(std::f32::consts::FRAC_PI_2)
}

/// The first obstacle met by the agent cylinder swept along a horizontal motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentHit {
    /// Fraction of the motion travelled at first contact, in `[0, 1]` (0: touching or
    /// penetrating at the start while moving inwards).
    pub toi: f32,
    /// Unit horizontal contact normal, pointing out of the obstacle towards the agent.
    pub normal: Vec2,
    /// Instance id of the obstacle.
    pub instance: InstanceId,
    /// Contact point on the obstacle (world frame, metres).
    pub point: Vec3,
}

/// The static collision world of one scene.
///
/// Every part of every object with `collides == true` is one rapier collider (a cuboid for
/// [`Shape::Box`], an upright cylinder for [`Shape::Cylinder`]) whose `user_data` is its
/// object's instance id. Floors are not colliders: the agent moves kinematically in the plane
/// z = 0, and only obstacles overlapping its band `[max_climb_m, height_m]` block it (the agent's
/// collision cylinder spans exactly that band, so a rug is stepped over and a lintel passed under
/// by geometry, not by special cases).
///
/// The scene is static, so instead of rapier's incremental broad phase the colliders sit in a
/// bulk-built (binned SAH) parry [`Bvh`] whose leaf indices are the collider indices; queries run
/// through rapier's [`QueryPipeline`] over it. Fields are public, like rapier's `PhysicsWorld`.
pub struct PhysicsWorld {
    /// Bodies: empty (the colliders have no parent body), kept because queries take one.
    pub bodies: RigidBodySet,
    /// One collider per colliding part.
    pub colliders: ColliderSet,
    /// Bounding volume tree over `colliders` (leaf index = collider index).
    pub bvh: Bvh,
    /// The agent's collision cylinder (Y-axis in parry's convention; see `agent_z_m`).
    pub agent_shape: Cylinder,
    /// Height of the agent cylinder's centre, metres.
    pub agent_z_m: f32,
    /// Agent radius, metres.
    pub agent_radius_m: f32,
}

impl PhysicsWorld {
    /// Build the colliders of `scene` for an agent of shape `agent` (the config is validated).
    pub fn from_scene(scene: &Scene, agent: &AgentConfig) -> Result<Self> {
        agent.validate()?;
        scene.validate()?;
        let mut colliders = ColliderSet::new();
        for object in scene.objects.iter().filter(|o| o.collides) {
            for part in &object.parts {
                let [x, y, z] = part.center_m;
                let yaw = Rot3::from_rotation_z(part.yaw_rad);
                let builder = match part.shape {
                    Shape::Box {
                        half_extents_m: [hx, hy, hz],
                    } => ColliderBuilder::cuboid(hx, hy, hz).position(Pose::from_parts(Vec3::new(x, y, z), yaw)),
                    Shape::Cylinder {
                        radius_m,
                        half_height_m,
                    } => ColliderBuilder::cylinder(half_height_m, radius_m)
                        .position(Pose::from_parts(Vec3::new(x, y, z), yaw * z_up())),
                };
                colliders.insert(builder.user_data(object.id as u128).build());
            }
        }
        let leaves: Vec<(usize, Aabb)> = colliders
            .iter()
            .map(|(h, c)| (h.into_raw_parts().0 as usize, c.compute_aabb()))
            .collect();
        let bvh = Bvh::from_iter(BvhBuildStrategy::default(), leaves);
        let (lo, hi) = agent.collision_band_m();
        Ok(PhysicsWorld {
            bodies: RigidBodySet::new(),
            colliders,
            bvh,
            agent_shape: Cylinder::new(0.5 * (hi - lo), agent.radius_m),
            agent_z_m: 0.5 * (hi + lo),
            agent_radius_m: agent.radius_m,
        })
    }

    /// A rapier query pipeline over every collider.
    pub fn query_pipeline(&self) -> QueryPipeline<'_> {
        QueryPipeline {
            dispatcher: &DefaultQueryDispatcher,
            bvh: &self.bvh,
            bodies: &self.bodies,
            colliders: &self.colliders,
            filter: QueryFilter::default(),
        }
    }

    /// Number of colliders.
    pub fn num_colliders(&self) -> usize {
        self.colliders.len()
    }

    /// The agent cylinder's pose when standing at `xy` (its heading is irrelevant: it is round).
    pub fn agent_pose_at(&self, xy: Vec2) -> Pose {
        Pose::from_parts(Vec3::new(xy.x, xy.y, self.agent_z_m), z_up())
    }

    /// Sweep the agent cylinder from `from` (world xy, metres) along the horizontal `motion`
    /// (metres) and return the first obstacle it would touch, if any within the motion.
    ///
    /// An agent already touching or penetrating an obstacle reports a hit at `toi = 0` only if the
    /// motion goes further in; moving away or tangentially is free.
    pub fn cast_agent(&self, from: Vec2, motion: Vec2) -> Option<AgentHit> {
        if !(motion.is_finite() && from.is_finite()) || motion == Vec2::ZERO {
            return None;
        }
        let options = ShapeCastOptions {
            max_time_of_impact: 1.0,
            target_distance: 0.0,
            stop_at_penetration: false,
            compute_impact_geometry_on_penetration: true,
        };
        let qp = self.query_pipeline();
        let (handle, hit) = qp.cast_shape(
            &self.agent_pose_at(from),
            Vec3::new(motion.x, motion.y, 0.0),
            &self.agent_shape,
            options,
        )?;
        let n = Vec2::new(hit.normal1.x, hit.normal1.y);
        // A vertical normal cannot stop horizontal motion; fall back to opposing the motion.
        let normal = n.try_normalize().unwrap_or(-motion.normalize());
        Some(AgentHit {
            toi: hit.time_of_impact.clamp(0.0, 1.0),
            normal,
            instance: instance_of(&self.colliders[handle]),
            point: hit.witness1,
        })
    }

    /// Whether the agent standing at `xy` (world, metres) overlaps (or touches) any obstacle.
    pub fn agent_overlaps(&self, xy: Vec2) -> bool {
        self.agent_overlapping(xy).is_some()
    }

    /// The instance id of an obstacle the agent standing at `xy` overlaps, if any.
    pub fn agent_overlapping(&self, xy: Vec2) -> Option<InstanceId> {
        let qp = self.query_pipeline();
        let pose = self.agent_pose_at(xy);
        let found = qp
            .intersect_shape(pose, &self.agent_shape)
            .next()
            .map(|(_, c)| instance_of(c));
        found
    }

    /// Cast a ray from `origin` (world, metres) along `dir` (any non-zero length; normalised
    /// here) up to `max_m` metres. Returns `(distance_m, instance, unit outward normal)` of the
    /// first collider hit. A ray starting inside a collider hits it at distance 0. A zero or
    /// non-finite direction hits nothing. Only colliding objects are seen (not floors/ceilings).
    pub fn cast_ray(&self, origin: Vec3, dir: Vec3, max_m: f32) -> Option<(f32, InstanceId, Vec3)> {
        let d = dir.try_normalize()?;
        if !origin.is_finite() || max_m.is_nan() || max_m < 0.0 {
            return None;
        }
        let qp = self.query_pipeline();
        let (handle, hit) = qp.cast_ray_and_get_normal(&Ray::new(origin, d), max_m, true)?;
        Some((hit.time_of_impact, instance_of(&self.colliders[handle]), hit.normal))
    }

    /// Check that `xy` is a legal place for the agent; the error says which obstacle is in the way.
    pub fn check_agent_free(&self, xy: Vec2) -> Result<()> {
        if !xy.is_finite() {
            return Err(SimError::OutOfRange(format!("agent position {xy:?} is not finite")));
        }
        match self.agent_overlapping(xy) {
            Some(id) => Err(SimError::OutOfRange(format!(
                "agent at ({}, {}) overlaps obstacle instance {id}",
                xy.x, xy.y
            ))),
            None => Ok(()),
        }
    }
}

fn instance_of(c: &Collider) -> InstanceId {
    c.user_data as InstanceId
}
