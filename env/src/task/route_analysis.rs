//! From a reference path in a house to [`RouteFacts`]: the rooms it passes, its turns, and the
//! landmarks that are actually visible from it (checked with ray casts against the collision
//! world), so every word of a generated instruction is backed by the geometry.

use gvln_scenes::{category, Object, Scene, Shape};
use gvln_sim::math::Vec3;
use gvln_sim::physics::PhysicsWorld;

use gvln_scenes::Room;

use crate::instruction::{Landmark, Leg, RouteFacts, Side, StairDirection, StairPlace, Turn};
use crate::route::polyline;

/// Eye height used for visibility checks, metres (the camera mount height of every rig preset).
pub const EYE_HEIGHT_M: f32 = 1.25;
/// Landmarks farther than this from the leg are not mentioned, metres.
pub const LANDMARK_RANGE_M: f32 = 3.0;
/// A goal landmark must be within this distance of the goal, metres.
pub const GOAL_LANDMARK_RANGE_M: f32 = 2.0;

/// Categories too generic or too small to name in an instruction.
const UNNAMEABLE: [&str; 3] = ["box", "bin", "vase"];

/// A leg whose ends differ in height by more than this walks a flight, metres (a flight of
/// the generator rises at least half a storey; single risers and rounding stay below).
pub const STAIR_LEG_RISE_M: f32 = 0.5;

/// Analyse a route. `waypoints_m` are the sparse reference waypoints (at least two),
/// `start_heading_rad` the agent's initial heading.
pub fn route_facts(
    scene: &Scene,
    physics: &PhysicsWorld,
    waypoints_m: &[[f32; 2]],
    start_heading_rad: f32,
) -> RouteFacts {
    let w: Vec<[f32; 3]> = waypoints_m.iter().map(|p| [p[0], p[1], 0.0]).collect();
    route_facts_3d(scene, physics, &w, start_heading_rad)
}

/// The storey whose floor the feet at height `z_m` stand on or above (the highest floor at
/// most a riser-and-a-bit below them; on a flight, the storey it climbs from until its top
/// tread), 0 in a single-storey scene.
pub fn storey_at_height(scene: &Scene, z_m: f32) -> usize {
    scene
        .storeys
        .iter()
        .rposition(|s| s.floor_z_m <= z_m + 0.25)
        .unwrap_or(0)
}

/// The room holding `p` on the storey of feet height `z_m` ([`Scene::room_at`] in a
/// single-storey scene, where rooms do not overlap).
pub fn room_at_height(scene: &Scene, p: [f32; 2], z_m: f32) -> Option<&Room> {
    if !scene.is_multi_storey() {
        return scene.room_at(p);
    }
    let k = storey_at_height(scene, z_m) as u32;
    scene.rooms.iter().find(|r| r.storey == k && r.contains(p))
}

/// Whether object `o` stands on storey `k` (its lowest part starts at most 5 cm below that
/// floor and below the next one): a landmark is named only from its own floor.
fn on_storey(scene: &Scene, o: &Object, k: usize) -> bool {
    let bottom = o
        .parts
        .iter()
        .map(|p| p.center_m[2] - p.shape.half_height_m())
        .fold(f32::INFINITY, f32::min);
    storey_at_height(scene, bottom + 0.05 - 0.25) == k
}

/// [`route_facts`] for 3-D waypoints (z = feet height): rooms are looked up on the storey of
/// each point, landmarks only on the leg's storey and from an eye 1.25 m above its feet, and a
/// leg whose ends differ by more than [`STAIR_LEG_RISE_M`] walks a flight (no landmarks: the
/// stairs are the landmark), with the leg after it starting at the top, bottom or a landing.
/// With every z = 0 on a single-storey scene this is exactly [`route_facts`].
pub fn route_facts_3d(
    scene: &Scene,
    physics: &PhysicsWorld,
    waypoints_m: &[[f32; 3]],
    start_heading_rad: f32,
) -> RouteFacts {
    let xy = |p: [f32; 3]| [p[0], p[1]];
    let room_noun = |p: [f32; 3]| room_at_height(scene, xy(p), p[2]).map(|r| (r.id, r.kind.noun().to_string()));
    let multi = scene.is_multi_storey();
    let mut legs = Vec::new();
    let mut heading = start_heading_rad;
    let mut mentioned = std::collections::HashSet::new();
    let mut prev_stairs: Option<StairDirection> = None;
    for k in 0..waypoints_m.len().saturating_sub(1) {
        let (a3, b3) = (waypoints_m[k], waypoints_m[k + 1]);
        let (a, b) = (xy(a3), xy(b3));
        let dz = b3[2] - a3[2];
        let stairs = (multi && dz.abs() > STAIR_LEG_RISE_M).then_some(if dz > 0.0 {
            StairDirection::Up
        } else {
            StairDirection::Down
        });
        let on_level = |z: f32| scene.storeys.iter().any(|s| (s.floor_z_m - z).abs() < 1e-3);
        let after_stairs = prev_stairs.map(|d| match (d, on_level(a3[2])) {
            (_, false) => StairPlace::Landing,
            (StairDirection::Up, true) => StairPlace::Top,
            (StairDirection::Down, true) => StairPlace::Bottom,
        });
        prev_stairs = stairs;
        let h = polyline::heading(a, b);
        let turn = Turn::from_heading_change(polyline::heading_change(heading, h));
        heading = h;
        let from = room_noun(a3);
        let to = room_noun(b3);
        let enters_room = match (&from, &to) {
            (Some((fa, _)), Some((tb, noun))) if fa != tb => Some(noun.clone()),
            (None, Some((_, noun))) => Some(noun.clone()),
            _ => None,
        };
        let mut landmarks = match (multi, stairs) {
            (false, _) => visible_landmarks(scene, physics, a, b, 0.0, None),
            (true, None) => visible_landmarks(scene, physics, a, b, a3[2], Some(storey_at_height(scene, a3[2]))),
            (true, Some(_)) => Vec::new(),
        };
        // Prefer objects not mentioned yet, so the instruction names different things.
        landmarks.sort_by_key(|(lm, d)| (mentioned.contains(&lm.instance), (d * 100.0) as i64));
        let landmarks: Vec<Landmark> = landmarks.into_iter().map(|(lm, _)| lm).take(3).collect();
        for lm in &landmarks {
            mentioned.insert(lm.instance);
        }
        legs.push(Leg {
            waypoint_start: k,
            waypoint_end: k + 1,
            turn,
            from_room: from.map(|x| x.1),
            enters_room,
            landmarks,
            length_m: polyline::dist(a, b),
            stairs,
            after_stairs,
        });
    }
    let goal3 = *waypoints_m.last().expect("at least two waypoints");
    let goal_room = room_noun(goal3).map(|x| x.1);
    let prev = xy(waypoints_m[waypoints_m.len().saturating_sub(2)]);
    let storey = multi.then(|| storey_at_height(scene, goal3[2]));
    let goal_landmark = goal_landmark(scene, physics, xy(goal3), goal3[2], prev, storey);
    RouteFacts {
        legs,
        goal_landmark,
        goal_room,
    }
}

fn nameable(o: &Object) -> bool {
    !category::STRUCTURE.contains(&o.category.as_str())
        && o.category != category::WINDOW
        && !UNNAMEABLE.contains(&o.category.as_str())
}

/// A point on the object to look at: its footprint centre at the height of its tallest part's
/// middle (capped at eye height above `floor_z_m`, its storey's floor, so rays stay near
/// horizontal).
fn look_point(o: &Object, floor_z_m: f32) -> Vec3 {
    let top = o
        .parts
        .iter()
        .map(|p| p.center_m[2] + p.shape.half_height_m())
        .fold(f32::NEG_INFINITY, f32::max);
    let bottom = o
        .parts
        .iter()
        .map(|p| p.center_m[2] - p.shape.half_height_m())
        .fold(f32::INFINITY, f32::min);
    let z = (0.5 * (top + bottom)).min(floor_z_m + EYE_HEIGHT_M);
    Vec3::new(o.position_m[0], o.position_m[1], z)
}

/// Radius of the object's footprint, a rough size used to accept rays that end on its surface.
fn footprint_radius_m(o: &Object) -> f32 {
    o.parts
        .iter()
        .map(|p| {
            let d = ((p.center_m[0] - o.position_m[0]).powi(2) + (p.center_m[1] - o.position_m[1]).powi(2)).sqrt();
            d + match p.shape {
                Shape::Box { half_extents_m } | Shape::Mesh { half_extents_m, .. } => {
                    half_extents_m[0].hypot(half_extents_m[1])
                }
                Shape::Cylinder { radius_m, .. } => radius_m,
            }
        })
        .fold(0.0, f32::max)
}

/// Whether `o` is visible from an eye at `eye`: the ray towards its look point hits it, or (for
/// objects outside the collision world, such as paintings) hits nothing before reaching it.
pub fn is_visible(physics: &PhysicsWorld, eye: Vec3, o: &Object) -> bool {
    is_visible_above(physics, eye, o, 0.0)
}

/// [`is_visible`] for an object standing on the floor at `floor_z_m`.
pub fn is_visible_above(physics: &PhysicsWorld, eye: Vec3, o: &Object, floor_z_m: f32) -> bool {
    let target = look_point(o, floor_z_m);
    let dir = target - eye;
    let dist = dir.length();
    if dist < 1e-3 {
        return true;
    }
    match physics.cast_ray(eye, dir, dist) {
        None => true,
        // A non-colliding object (painting, mirror) is not in the collision world: it is visible only
        // when nothing at all is hit before its look point (a wall hit just short of it means the
        // object hangs on the wall's far side).
        Some((t, id, _)) => id == o.id || (!o.collides && t >= dist - 0.01),
    }
}

/// Visible, nameable objects within range of the leg `a`-`b` (feet at `z_m`; only objects on
/// storey `storey` when given), with their distance to the leg.
fn visible_landmarks(
    scene: &Scene,
    physics: &PhysicsWorld,
    a: [f32; 2],
    b: [f32; 2],
    z_m: f32,
    storey: Option<usize>,
) -> Vec<(Landmark, f32)> {
    let len = polyline::dist(a, b);
    let dir = if len > 1e-6 {
        [(b[0] - a[0]) / len, (b[1] - a[1]) / len]
    } else {
        [1.0, 0.0]
    };
    let samples: Vec<[f32; 2]> = polyline::resample(&[a, b], 0.75);
    let mut out = Vec::new();
    let eye_z = z_m + EYE_HEIGHT_M;
    for o in scene
        .objects
        .iter()
        .filter(|o| nameable(o) && storey.is_none_or(|k| on_storey(scene, o, k)))
    {
        let p = [o.position_m[0], o.position_m[1]];
        let d = polyline::point_segment_dist(p, a, b);
        if d > LANDMARK_RANGE_M {
            continue;
        }
        let visible = samples.iter().any(|s| {
            polyline::dist(*s, p) <= LANDMARK_RANGE_M && is_visible_above(physics, Vec3::new(s[0], s[1], eye_z), o, z_m)
        });
        if !visible {
            continue;
        }
        // Side relative to the direction of travel; "ahead" when it lies beyond the leg's end
        // within a 30° cone.
        let rel = [p[0] - a[0], p[1] - a[1]];
        let along = rel[0] * dir[0] + rel[1] * dir[1];
        let across = dir[0] * rel[1] - dir[1] * rel[0];
        let side = if along > len && across.abs() < (along - len).max(0.3) * 0.58 {
            Side::Ahead
        } else if across > 0.0 {
            Side::Left
        } else {
            Side::Right
        };
        out.push((
            Landmark {
                category: o.category.clone(),
                side,
                instance: o.id,
            },
            d,
        ));
    }
    out
}

/// The nearest nameable object visible from the goal (feet at `z_m`, approached from `prev`)
/// within [`GOAL_LANDMARK_RANGE_M`], on storey `storey` when given.
fn goal_landmark(
    scene: &Scene,
    physics: &PhysicsWorld,
    goal: [f32; 2],
    z_m: f32,
    prev: [f32; 2],
    storey: Option<usize>,
) -> Option<Landmark> {
    let eye = Vec3::new(goal[0], goal[1], z_m + EYE_HEIGHT_M);
    let dir = polyline::heading(prev, goal);
    scene
        .objects
        .iter()
        .filter(|o| nameable(o) && storey.is_none_or(|k| on_storey(scene, o, k)))
        .map(|o| {
            let p = [o.position_m[0], o.position_m[1]];
            // distance from the goal to the object's footprint edge
            let d = (polyline::dist(goal, p) - footprint_radius_m(o)).max(0.0);
            (o, p, d)
        })
        .filter(|(o, _, d)| *d <= GOAL_LANDMARK_RANGE_M && is_visible_above(physics, eye, o, z_m))
        .min_by(|x, y| x.2.total_cmp(&y.2))
        .map(|(o, p, _)| {
            let across = polyline::heading_change(dir, polyline::heading(goal, p));
            let side = if across.abs() < 0.5 {
                Side::Ahead
            } else if across > 0.0 {
                Side::Left
            } else {
                Side::Right
            };
            Landmark {
                category: o.category.clone(),
                side,
                instance: o.id,
            }
        })
}
