//! [`StoreySupport`]: the agent's support height and height-dependent obstacles in a
//! multi-storey scene.

use gvln_scenes::{category, InstanceId, Scene, Shape};
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::partitioning::{Bvh, BvhBuildStrategy};

use crate::error::{Result, SimError};
use crate::math::{Vec2, Vec3};
use crate::physics::footprint::{first_disk_hit, planar_aabb};
use crate::physics::{AgentHit, Footprint};
use crate::robot::AgentConfig;

/// Collision queries for an agent whose feet stand at a variable height `z` (stairs, landings,
/// upper floors), built only for multi-storey scenes ([`Scene::is_multi_storey`]); single-storey
/// scenes keep the planar queries of [`crate::physics::PhysicsWorld`] unchanged.
///
/// Every box or cylinder part of a colliding object, and every part of a `floor` or `stairs`
/// object (supports: slabs and solid tread blocks), is kept with its vertical extent. An agent
/// standing at height `z` is blocked by the parts overlapping its band
/// `[z + max_climb, z + height]` (so a riser at most `max_climb` high is stepped onto, a higher
/// block or a slab edge at head height is a wall), and it stands on the highest support whose
/// top at its centre is at most `z + max_climb` above its feet.
#[derive(Clone, Debug)]
pub struct StoreySupport {
    /// Obstacle footprints with `(bottom, top)` heights, metres, and instance ids.
    pub obstacles: Vec<(Footprint, f32, f32, InstanceId)>,
    /// Bounding volume tree over `obstacles` (planar: z spans [0, 1]).
    pub obstacle_bvh: Bvh,
    /// Support footprints with their top height, metres.
    pub supports: Vec<(Footprint, f32)>,
    /// Band of the agent above its feet `(lo, hi)`, metres (see [`AgentConfig::collision_band_m`]).
    pub band_m: (f32, f32),
    /// Highest step the agent climbs (and deepest it steps down), metres.
    pub max_climb_m: f32,
    /// Agent radius, metres.
    pub radius_m: f32,
}

fn footprint_of(shape: &Shape, center: Vec2, yaw: f32) -> Option<Footprint> {
    match *shape {
        Shape::Box {
            half_extents_m: [hx, hy, _],
        } => Some(Footprint::Rect {
            center,
            axis_x: Vec2::from_angle(yaw),
            half: Vec2::new(hx, hy),
        }),
        Shape::Cylinder { radius_m, .. } => Some(Footprint::Disk {
            center,
            radius: radius_m,
        }),
        Shape::Mesh { .. } => None,
    }
}

impl StoreySupport {
    /// The support and obstacle sets of `scene` for `agent`. Errors on mesh parts (multi-storey
    /// scenes are made of primitives; see docs/storeys.md).
    pub fn new(scene: &Scene, agent: &AgentConfig) -> Result<Self> {
        let mut obstacles = Vec::new();
        let mut supports = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            let support = o.category == category::FLOOR || o.category == category::STAIRS;
            if !(o.collides || support) {
                continue;
            }
            for (j, p) in o.parts.iter().enumerate() {
                let c = Vec2::new(p.center_m[0], p.center_m[1]);
                let Some(fp) = footprint_of(&p.shape, c, p.yaw_rad) else {
                    return Err(SimError::config(
                        format!("scene.objects[{i}].parts[{j}]"),
                        "mesh parts are not supported in multi-storey scenes",
                    ));
                };
                let hz = p.shape.half_height_m();
                let (z0, z1) = (p.center_m[2] - hz, p.center_m[2] + hz);
                obstacles.push((fp, z0, z1, o.id));
                if support {
                    supports.push((fp, z1));
                }
            }
        }
        let leaves: Vec<(usize, Aabb)> = obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| (i, planar_aabb(o.0.bounds(0.0))))
            .collect();
        Ok(StoreySupport {
            obstacle_bvh: Bvh::from_iter(BvhBuildStrategy::default(), leaves),
            obstacles,
            supports,
            band_m: agent.collision_band_m(),
            max_climb_m: agent.max_climb_m,
            radius_m: agent.radius_m,
        })
    }

    /// Height of the surface the agent's centre stands on at `xy` when its feet were at `z`:
    /// the highest support top at most `max_climb` above `z`, `None` over no support at all.
    /// A result more than `max_climb` below `z` is a drop (see [`Self::step_height`]).
    pub fn support_z(&self, xy: Vec2, z: f32) -> Option<f32> {
        let reach = z + self.max_climb_m + 1e-4;
        self.supports
            .iter()
            .filter(|(f, top)| *top <= reach && f.distance_and_normal(xy).0 <= 0.0)
            .map(|(_, top)| *top)
            .reduce(f32::max)
    }

    /// The feet height after stepping to `xy` from feet height `z`, or `None` when the step is
    /// not allowed: no support there, or a drop deeper than `max_climb` (a landing's or stair's
    /// edge blocks like a wall).
    pub fn step_height(&self, xy: Vec2, z: f32) -> Option<f32> {
        self.support_z(xy, z).filter(|s| *s >= z - self.max_climb_m - 1e-4)
    }

    fn in_band(&self, z: f32, z0: f32, z1: f32) -> bool {
        z0 < z + self.band_m.1 && z1 > z + self.band_m.0
    }

    /// [`crate::physics::PhysicsWorld::cast_agent`] for feet at height `z`.
    pub fn cast_agent(&self, from: Vec2, z: f32, motion: Vec2) -> Option<AgentHit> {
        if !(motion.is_finite() && from.is_finite() && z.is_finite()) || motion == Vec2::ZERO {
            return None;
        }
        let r = self.radius_m;
        let best = first_disk_hit(&self.obstacle_bvh, from, motion, r, |i| {
            let (fp, z0, z1, _) = &self.obstacles[i];
            self.in_band(z, *z0, *z1).then_some(fp)
        });
        best.map(|(t, n, i)| {
            let c = from + motion * t - n * r;
            AgentHit {
                toi: t,
                normal: n,
                instance: self.obstacles[i].3,
                point: Vec3::new(c.x, c.y, z + 0.5 * (self.band_m.0 + self.band_m.1)),
            }
        })
    }

    /// The obstacle an agent with feet at `z` standing at `xy` overlaps, if any (lowest index).
    pub fn agent_overlapping(&self, xy: Vec2, z: f32) -> Option<InstanceId> {
        let r = self.radius_m;
        let aabb = planar_aabb((xy - Vec2::splat(r), xy + Vec2::splat(r)));
        self.obstacle_bvh
            .leaves(|node| node.aabb().intersects(&aabb))
            .filter(|&i| {
                let (f, z0, z1, _) = &self.obstacles[i as usize];
                self.in_band(z, *z0, *z1) && f.distance_and_normal(xy).0 < r
            })
            .min()
            .map(|i| self.obstacles[i as usize].3)
    }
}
