//! From a reference path in a house to [`RouteFacts`]: the rooms it passes, its turns, and the
//! landmarks that are actually visible from it (checked with ray casts against the collision
//! world), so every word of a generated instruction is backed by the geometry.

use gvln_scenes::{category, Object, Scene, Shape};
use gvln_sim::math::Vec3;
use gvln_sim::physics::PhysicsWorld;

use crate::instruction::{Landmark, Leg, RouteFacts, Side, Turn};
use crate::route::polyline;

/// Eye height used for visibility checks, metres (the camera mount height of every rig preset).
pub const EYE_HEIGHT_M: f32 = 1.25;
/// Landmarks farther than this from the leg are not mentioned, metres.
pub const LANDMARK_RANGE_M: f32 = 3.0;
/// A goal landmark must be within this distance of the goal, metres.
pub const GOAL_LANDMARK_RANGE_M: f32 = 2.0;

/// Categories too generic or too small to name in an instruction.
const UNNAMEABLE: [&str; 3] = ["box", "bin", "vase"];

/// Analyse a route. `waypoints_m` are the sparse reference waypoints (at least two),
/// `start_heading_rad` the agent's initial heading.
pub fn route_facts(
    scene: &Scene,
    physics: &PhysicsWorld,
    waypoints_m: &[[f32; 2]],
    start_heading_rad: f32,
) -> RouteFacts {
    let room_noun = |p: [f32; 2]| scene.room_at(p).map(|r| (r.id, r.kind.noun().to_string()));
    let mut legs = Vec::new();
    let mut heading = start_heading_rad;
    let mut mentioned = std::collections::HashSet::new();
    for k in 0..waypoints_m.len().saturating_sub(1) {
        let (a, b) = (waypoints_m[k], waypoints_m[k + 1]);
        let h = polyline::heading(a, b);
        let turn = Turn::from_heading_change(polyline::heading_change(heading, h));
        heading = h;
        let from = room_noun(a);
        let to = room_noun(b);
        let enters_room = match (&from, &to) {
            (Some((fa, _)), Some((tb, noun))) if fa != tb => Some(noun.clone()),
            (None, Some((_, noun))) => Some(noun.clone()),
            _ => None,
        };
        let mut landmarks = visible_landmarks(scene, physics, a, b);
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
        });
    }
    let goal = *waypoints_m.last().expect("at least two waypoints");
    let goal_room = room_noun(goal).map(|x| x.1);
    let goal_landmark = goal_landmark(scene, physics, goal, waypoints_m);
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
/// middle (capped at eye height so rays stay near horizontal).
fn look_point(o: &Object) -> Vec3 {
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
    let z = (0.5 * (top + bottom)).min(EYE_HEIGHT_M);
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
    let target = look_point(o);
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

/// Visible, nameable objects within range of the leg `a`-`b`, with their distance to the leg.
fn visible_landmarks(scene: &Scene, physics: &PhysicsWorld, a: [f32; 2], b: [f32; 2]) -> Vec<(Landmark, f32)> {
    let len = polyline::dist(a, b);
    let dir = if len > 1e-6 {
        [(b[0] - a[0]) / len, (b[1] - a[1]) / len]
    } else {
        [1.0, 0.0]
    };
    let samples: Vec<[f32; 2]> = polyline::resample(&[a, b], 0.75);
    let mut out = Vec::new();
    for o in scene.objects.iter().filter(|o| nameable(o)) {
        let p = [o.position_m[0], o.position_m[1]];
        let d = polyline::point_segment_dist(p, a, b);
        if d > LANDMARK_RANGE_M {
            continue;
        }
        let visible = samples.iter().any(|s| {
            polyline::dist(*s, p) <= LANDMARK_RANGE_M && is_visible(physics, Vec3::new(s[0], s[1], EYE_HEIGHT_M), o)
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

/// The nearest nameable object visible from the goal within [`GOAL_LANDMARK_RANGE_M`].
fn goal_landmark(scene: &Scene, physics: &PhysicsWorld, goal: [f32; 2], waypoints: &[[f32; 2]]) -> Option<Landmark> {
    let eye = Vec3::new(goal[0], goal[1], EYE_HEIGHT_M);
    let prev = waypoints[waypoints.len().saturating_sub(2)];
    let dir = polyline::heading(prev, goal);
    scene
        .objects
        .iter()
        .filter(|o| nameable(o))
        .map(|o| {
            let p = [o.position_m[0], o.position_m[1]];
            // distance from the goal to the object's footprint edge
            let d = (polyline::dist(goal, p) - footprint_radius_m(o)).max(0.0);
            (o, p, d)
        })
        .filter(|(o, _, d)| *d <= GOAL_LANDMARK_RANGE_M && is_visible(physics, eye, o))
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
