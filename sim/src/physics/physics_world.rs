//! [`PhysicsWorld`]: the static rapier colliders of a scene and the agent's collision queries.

use gvln_scenes::{InstanceId, Scene, Shape};
use rapier3d::geometry::{Collider, ColliderBuilder, ColliderSet, Ray};
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::partitioning::{Bvh, BvhBuildStrategy};
use rapier3d::parry::query::{DefaultQueryDispatcher, ShapeCastOptions};
use rapier3d::parry::shape::Cylinder;
use rapier3d::pipeline::{QueryFilter, QueryPipeline};
use rapier3d::prelude::RigidBodySet;

use crate::error::{Result, SimError};
use crate::math::{Pose, Rot3, Vec2, Vec3};
use crate::physics::footprint::{first_disk_hit, planar_aabb};
use crate::physics::{band_footprints, is_closed, Footprint, SolidSlice, StoreySupport};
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
/// [`Shape::Box`], an upright cylinder for [`Shape::Cylinder`], a triangle mesh for
/// [`Shape::Mesh`]) whose `user_data` is its object's instance id. Floors are not colliders: the agent moves kinematically in the plane
/// z = 0, and only obstacles overlapping its band `[max_climb_m, height_m]` block it (the agent's
/// collision cylinder spans exactly that band, so a rug is stepped over and a lintel passed under
/// by geometry, not by special cases).
///
/// The scene is static, so instead of rapier's incremental broad phase the colliders sit in a
/// bulk-built (binned SAH) parry [`Bvh`] whose leaf indices are the collider indices; ray casts
/// run through rapier's [`QueryPipeline`] over it.
///
/// The agent's queries ([`Self::cast_agent`], [`Self::agent_overlaps`]) are planar: every part is
/// upright (boxes yawed about +Z, Z-axis cylinders) and the agent moves horizontally, so sweeping
/// its cylinder against the parts that overlap its band is exactly sweeping its disk against
/// their horizontal [`Footprint`]s. Those are kept in a second [`Bvh`] (the broad phase) and
/// swept analytically (the narrow phase), which is exact. A mesh triangle's footprint is the
/// shadow of its piece inside the band ([`band_footprints`]), so mesh obstacles are swept exactly
/// too (their 3D trimesh colliders serve ray casts). Parry's GJK cylinder–cuboid cast
/// ([`Self::cast_agent_gjk`], kept as a cross-check) overshoots contacts by millimetres at small
/// gaps, enough to creep into walls over many ticks. Fields are public, like rapier's
/// `PhysicsWorld`.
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
    /// Footprints of the parts overlapping the agent's band, with their instance ids.
    pub footprints: Vec<(Footprint, InstanceId)>,
    /// Bounding volume tree over `footprints` (leaf index = index into it; z spans [0, 1]).
    pub footprint_bvh: Bvh,
    /// Cross-sections at mid-band of the closed meshes overlapping the agent's band (their
    /// inside; their surface is in `footprints`), see [`SolidSlice`].
    pub solids: Vec<SolidSlice>,
    /// Height-aware queries of a multi-storey scene (`None` for a single-storey one, whose agent
    /// stays on z = 0 and uses the planar queries above unchanged).
    pub storeys: Option<StoreySupport>,
}

impl PhysicsWorld {
    /// Build the colliders of `scene` for an agent of shape `agent` (the config is validated).
    pub fn from_scene(scene: &Scene, agent: &AgentConfig) -> Result<Self> {
        agent.validate()?;
        scene.validate()?;
        let (lo, hi) = agent.collision_band_m();
        let mut colliders = ColliderSet::new();
        let mut footprints = Vec::new();
        let mut tri_fp = Vec::new();
        let mut solids = Vec::new();
        for object in scene.objects.iter().filter(|o| o.collides) {
            for part in &object.parts {
                if let Shape::Mesh { mesh, .. } = part.shape {
                    // validated above: the index and every vertex index are in range
                    let m = &scene.meshes[mesh as usize];
                    if is_closed(m) {
                        solids.extend(SolidSlice::new(m, 0.5 * (lo + hi), object.id));
                    }
                    for t in 0..m.triangles.len() {
                        tri_fp.clear();
                        band_footprints(m.triangle(t), lo, hi, &mut tri_fp);
                        footprints.extend(tri_fp.iter().map(|f| (*f, object.id)));
                    }
                    let vertices: Vec<Vec3> = m.positions_m.iter().map(|&p| Vec3::from(p)).collect();
                    let builder = ColliderBuilder::trimesh(vertices, m.triangles.clone()).map_err(|e| {
                        SimError::config(
                            format!("scene.meshes[{mesh}]"),
                            format!("cannot build a triangle-mesh collider: {e}"),
                        )
                    })?;
                    colliders.insert(builder.user_data(object.id as u128).build());
                    continue;
                }
                let [x, y, z] = part.center_m;
                let hz = part.shape.half_height_m();
                if z - hz < hi && z + hz > lo {
                    let center = Vec2::new(x, y);
                    let fp = match part.shape {
                        Shape::Box {
                            half_extents_m: [hx, hy, _],
                        } => Footprint::Rect {
                            center,
                            axis_x: Vec2::from_angle(part.yaw_rad),
                            half: Vec2::new(hx, hy),
                        },
                        Shape::Cylinder { radius_m, .. } => Footprint::Disk {
                            center,
                            radius: radius_m,
                        },
                        Shape::Mesh { .. } => continue, // handled above
                    };
                    footprints.push((fp, object.id));
                }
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
                    Shape::Mesh { .. } => continue, // handled above
                };
                colliders.insert(builder.user_data(object.id as u128).build());
            }
        }
        let leaves: Vec<(usize, Aabb)> = colliders
            .iter()
            .map(|(h, c)| (h.into_raw_parts().0 as usize, c.compute_aabb()))
            .collect();
        let bvh = Bvh::from_iter(BvhBuildStrategy::default(), leaves);
        let fp_leaves: Vec<(usize, Aabb)> = footprints
            .iter()
            .enumerate()
            .map(|(i, (f, _))| (i, planar_aabb(f.bounds(0.0))))
            .collect();
        let footprint_bvh = Bvh::from_iter(BvhBuildStrategy::default(), fp_leaves);
        Ok(PhysicsWorld {
            bodies: RigidBodySet::new(),
            colliders,
            bvh,
            agent_shape: Cylinder::new(0.5 * (hi - lo), agent.radius_m),
            agent_z_m: 0.5 * (hi + lo),
            agent_radius_m: agent.radius_m,
            footprints,
            footprint_bvh,
            solids,
            storeys: if scene.is_multi_storey() {
                Some(StoreySupport::new(scene, agent)?)
            } else {
                None
            },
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

    /// [`Self::cast_agent`] for an agent whose feet are at height `z_m`: in a multi-storey scene
    /// the obstacles are those overlapping its band at that height ([`StoreySupport`]); in a
    /// single-storey scene `z_m` is ignored and this is exactly [`Self::cast_agent`].
    pub fn cast_agent_at(&self, from: Vec2, z_m: f32, motion: Vec2) -> Option<AgentHit> {
        match &self.storeys {
            Some(s) => s.cast_agent(from, z_m, motion),
            None => self.cast_agent(from, motion),
        }
    }

    /// [`Self::agent_overlapping`] for feet at height `z_m` (see [`Self::cast_agent_at`]).
    pub fn agent_overlapping_at(&self, xy: Vec2, z_m: f32) -> Option<InstanceId> {
        match &self.storeys {
            Some(s) => s.agent_overlapping(xy, z_m),
            None => self.agent_overlapping(xy),
        }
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
        let r = self.agent_radius_m;
        let best = first_disk_hit(&self.footprint_bvh, from, motion, r, |i| Some(&self.footprints[i].0));
        best.map(|(t, n, i)| {
            let c = from + motion * t - n * r;
            AgentHit {
                toi: t,
                normal: n,
                instance: self.footprints[i].1,
                point: Vec3::new(c.x, c.y, self.agent_z_m),
            }
        })
    }

    /// Sweep the agent cylinder from `from` (world xy, metres) along the horizontal `motion`
    /// (metres) and return the first obstacle it would touch, if any within the motion.
    ///
    /// Reference implementation through rapier's [`QueryPipeline`] and parry's GJK shape cast of
    /// the 3D cylinder; slower and millimetres less exact than [`Self::cast_agent`] (see the type
    /// docs), kept to cross-check it.
    pub fn cast_agent_gjk(&self, from: Vec2, motion: Vec2) -> Option<AgentHit> {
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

    /// Whether the agent standing at `xy` (world, metres) overlaps any obstacle.
    pub fn agent_overlaps(&self, xy: Vec2) -> bool {
        self.agent_overlapping(xy).is_some()
    }

    /// The instance id of an obstacle the agent standing at `xy` overlaps, if any (the lowest
    /// footprint index wins). Touching exactly is not overlapping.
    pub fn agent_overlapping(&self, xy: Vec2) -> Option<InstanceId> {
        let r = self.agent_radius_m;
        let aabb = planar_aabb((xy - Vec2::splat(r), xy + Vec2::splat(r)));
        self.footprint_bvh
            .leaves(|node| node.aabb().intersects(&aabb))
            .filter(|&i| self.footprints[i as usize].0.distance_and_normal(xy).0 < r)
            .min()
            .map(|i| self.footprints[i as usize].1)
            // deep inside a closed mesh, farther than the radius from its surface
            .or_else(|| self.solids.iter().find(|s| s.contains(xy)).map(|s| s.instance))
    }

    /// [`Self::agent_overlapping`] through rapier's [`QueryPipeline`] (parry's intersection test
    /// of the 3D cylinder), kept to cross-check it.
    pub fn agent_overlapping_gjk(&self, xy: Vec2) -> Option<InstanceId> {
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

/// A planar box as a 3D AABB with z in [0, 1] (the footprint tree is planar).
fn instance_of(c: &Collider) -> InstanceId {
    c.user_data as InstanceId
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::test_support::{box_scene, object, TestBox};

    fn agent() -> AgentConfig {
        AgentConfig::r2r_ce()
    }

    #[test]
    fn ray_hits_box_at_the_analytic_distance() {
        let scene = box_scene(&[TestBox::standing(2.0, 0.0, 0.5, 1.0, 2.0)]);
        let w = PhysicsWorld::from_scene(&scene, &agent()).unwrap();
        assert_eq!(w.num_colliders(), 1, "the floor is not a collider");
        for dir in [Vec3::X, Vec3::new(3.0, 0.0, 0.0)] {
            let (d, id, n) = w.cast_ray(Vec3::new(0.0, 0.0, 1.0), dir, 10.0).unwrap();
            assert!((d - 1.5).abs() < 1e-5, "{d}");
            assert_eq!(id, 1);
            assert!((n - Vec3::NEG_X).length() < 1e-5, "{n:?}");
        }
        // from above onto the top face (z = 2)
        let (d, _, n) = w.cast_ray(Vec3::new(2.2, 0.3, 5.0), Vec3::NEG_Z, 10.0).unwrap();
        assert!((d - 3.0).abs() < 1e-5 && (n - Vec3::Z).length() < 1e-5, "{d} {n:?}");
        assert!(
            w.cast_ray(Vec3::new(0.0, 0.0, 1.0), Vec3::X, 1.4).is_none(),
            "beyond max_m"
        );
        assert!(
            w.cast_ray(Vec3::new(10.0, 10.0, 1.0), Vec3::NEG_Z, 5.0).is_none(),
            "floor is not solid"
        );
        assert!(w.cast_ray(Vec3::ZERO, Vec3::ZERO, 5.0).is_none());
    }

    #[test]
    fn ray_hits_yawed_box_and_upright_cylinder() {
        let mut scene = box_scene(&[]);
        let mut slab = object(
            7,
            "shelf",
            true,
            [0.0, 0.0, 1.0],
            Shape::Box {
                half_extents_m: [1.0, 0.1, 1.0],
            },
        );
        slab.parts[0].yaw_rad = std::f32::consts::FRAC_PI_4;
        scene.objects.push(slab);
        let cyl = Shape::Cylinder {
            radius_m: 0.4,
            half_height_m: 0.5,
        };
        scene.objects.push(object(8, "stool", true, [0.0, 3.0, 0.5], cyl));
        let w = PhysicsWorld::from_scene(&scene, &agent()).unwrap();
        // Along +x at y = 0 the 45°-yawed slab is entered where |local y| = 0.1, x = -0.1·√2.
        let (d, id, _) = w.cast_ray(Vec3::new(-3.0, 0.0, 0.5), Vec3::X, 10.0).unwrap();
        assert_eq!(id, 7);
        assert!((d - (3.0 - 0.1 * std::f32::consts::SQRT_2)).abs() < 1e-4, "{d}");
        // The cylinder is upright: its top is at z = 1.0 and its side at radius 0.4 along y.
        let (d, id, n) = w.cast_ray(Vec3::new(0.0, 3.0, 5.0), Vec3::NEG_Z, 10.0).unwrap();
        assert_eq!(id, 8);
        assert!((d - 4.0).abs() < 1e-4 && (n - Vec3::Z).length() < 1e-4, "{d} {n:?}");
        let (d, _, n) = w.cast_ray(Vec3::new(0.0, 1.0, 0.5), Vec3::Y, 10.0).unwrap();
        assert!((d - 1.6).abs() < 1e-4 && (n - Vec3::NEG_Y).length() < 1e-4, "{d} {n:?}");
        // Above its top (z = 1.2) a horizontal ray misses it.
        assert!(w.cast_ray(Vec3::new(0.0, 1.0, 1.2), Vec3::Y, 10.0).is_none());
    }

    #[test]
    fn agent_cast_toi_and_normal_are_analytic() {
        let scene = box_scene(&[TestBox::standing(2.0, 0.0, 0.5, 1.0, 2.0)]);
        let w = PhysicsWorld::from_scene(&scene, &agent()).unwrap();
        // face at x = 1.5, agent radius 0.1: contact after 1.4 of a 2.0 motion
        let hit = w.cast_agent(Vec2::ZERO, Vec2::new(2.0, 0.0)).unwrap();
        assert!((hit.toi - 0.7).abs() < 1e-4, "{hit:?}");
        assert!((hit.normal - Vec2::new(-1.0, 0.0)).length() < 1e-4 && hit.instance == 1);
        assert!(w.cast_agent(Vec2::ZERO, Vec2::new(1.3, 0.0)).is_none(), "stops short");
        assert!(w.cast_agent(Vec2::ZERO, Vec2::new(-2.0, 0.0)).is_none(), "away");
        // diagonal from (0.5, 2.0) straight at the corner (1.5, 1.0): contact when the centre is
        // 0.1 from the corner, before either face is reached
        let dir = Vec2::new(1.0, -1.0).normalize();
        let hit = w.cast_agent(Vec2::new(0.5, 2.0), dir * 3.0).unwrap();
        let travelled = hit.toi * 3.0;
        assert!(
            (travelled - (std::f32::consts::SQRT_2 - 0.1)).abs() < 1e-3,
            "{travelled}"
        );
        assert!((hit.normal + dir).length() < 1e-2, "{hit:?}");
    }

    #[test]
    fn rugs_are_stepped_over_and_lintels_passed_under() {
        let boxes = [
            // rug 2 cm high, a step exactly max_climb high, a lintel from 2.1 m (agent height 1.5 m)
            TestBox::standing(1.0, 0.0, 0.3, 1.0, 0.02),
            TestBox::standing(2.0, 0.0, 0.3, 1.0, 0.2),
            TestBox {
                center: [3.0, 0.0, 2.35],
                half: [0.3, 1.0, 0.25],
            },
            // a table top from 0.7 to 0.75 m blocks
            TestBox {
                center: [5.0, 0.0, 0.725],
                half: [0.3, 1.0, 0.025],
            },
        ];
        let w = PhysicsWorld::from_scene(&box_scene(&boxes), &agent()).unwrap();
        let hit = w.cast_agent(Vec2::ZERO, Vec2::new(6.0, 0.0)).unwrap();
        assert_eq!(hit.instance, 4, "{hit:?}");
        assert!((hit.toi * 6.0 - 4.6).abs() < 1e-3, "{hit:?}");
        for x in [1.0, 2.0, 3.0] {
            assert!(!w.agent_overlaps(Vec2::new(x, 0.0)), "x = {x}");
        }
        assert!(w.agent_overlaps(Vec2::new(5.0, 0.0)));
    }

    #[test]
    fn overlap_matches_cylinder_vs_aabb() {
        let b = TestBox::standing(0.0, 0.0, 0.6, 0.3, 1.0);
        let w = PhysicsWorld::from_scene(&box_scene(&[b]), &agent()).unwrap();
        let r = agent().radius_m;
        let mut checked = 0;
        for i in -40..=40 {
            for j in -30..=30 {
                let (x, y) = (i as f32 * 0.0237, j as f32 * 0.0191);
                let d = b.footprint_distance(x, y);
                if (d - r).abs() < 1e-3 {
                    continue;
                }
                assert_eq!(w.agent_overlaps(Vec2::new(x, y)), d < r, "({x}, {y}) d = {d}");
                checked += 1;
            }
        }
        assert!(checked > 4000);
    }

    #[test]
    fn bad_scene_or_config_is_an_error() {
        let mut scene = box_scene(&[TestBox::standing(0.0, 0.0, 0.5, 0.5, 1.0)]);
        let bad = AgentConfig {
            radius_m: -1.0,
            ..agent()
        };
        let e = PhysicsWorld::from_scene(&scene, &bad).err().unwrap().to_string();
        assert!(e.contains("agent.radius_m"), "{e}");
        scene.objects[0].parts[0].shape = Shape::Box {
            half_extents_m: [0.5, f32::NAN, 0.5],
        };
        let e = PhysicsWorld::from_scene(&scene, &agent()).err().unwrap().to_string();
        assert!(e.contains("half_extents_m[1]"), "{e}");
    }

    /// The analytic planar sweep agrees with parry's GJK cast of the 3D cylinder (an independent
    /// implementation) to within GJK's millimetre accuracy, on yawed boxes and cylinders.
    #[test]
    fn planar_sweep_agrees_with_parry_gjk() {
        use rand::{Rng, SeedableRng};
        let mut scene = box_scene(&[TestBox::standing(0.0, 0.0, 0.6, 0.3, 1.0)]);
        let mut slab = object(
            5,
            "shelf",
            true,
            [2.0, 1.0, 0.8],
            Shape::Box {
                half_extents_m: [0.5, 0.2, 0.8],
            },
        );
        slab.parts[0].yaw_rad = 0.7;
        scene.objects.push(slab);
        let cyl = Shape::Cylinder {
            radius_m: 0.3,
            half_height_m: 0.4,
        };
        scene.objects.push(object(6, "stool", true, [-1.5, 1.5, 0.4], cyl));
        let w = PhysicsWorld::from_scene(&scene, &agent()).unwrap();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let (mut hits, mut n) = (0, 0);
        while n < 400 {
            let from = Vec2::new(rng.random_range(-3.0..4.0), rng.random_range(-2.0..3.5));
            if w.agent_overlaps(from) {
                assert!(w.agent_overlapping_gjk(from).is_some(), "{from:?}");
                continue;
            }
            let motion = Vec2::from_angle(rng.random_range(0.0..std::f32::consts::TAU)) * rng.random_range(0.1..3.0);
            let (a, b) = (w.cast_agent(from, motion), w.cast_agent_gjk(from, motion));
            match (a, b) {
                (Some(a), Some(b)) => {
                    assert_eq!(a.instance, b.instance);
                    let len = motion.length();
                    assert!(
                        (a.toi - b.toi).abs() * len < 3e-3,
                        "{from:?} {motion:?}: {a:?} vs {b:?}"
                    );
                    assert!((a.normal - b.normal).length() < 0.05, "{a:?} vs {b:?}");
                    hits += 1;
                }
                (None, None) => {}
                // a near-graze may differ; it must then be a near-tangent contact
                (Some(h), None) | (None, Some(h)) => {
                    assert!(
                        h.normal.dot(motion.normalize()).abs() < 0.05,
                        "{from:?} {motion:?}: {h:?}"
                    );
                }
            }
            n += 1;
        }
        assert!(hits > 50, "{hits}");
    }
}
