//! [`ShortestPathFollower`]: the privileged oracle that follows the geodesic to a goal in VLN-CE
//! primitive actions, as Habitat's `ShortestPathFollower` does for the `shortest-path` baseline and
//! for ground-truth action sequences.

use gvln_sim::frames::wrap_angle;
use gvln_sim::nav::{DistanceField, GoalField, LayeredDistanceField, NavGrid};
use gvln_sim::robot::{PlanarPose, PrimitiveAction};

/// Follows the shortest path to one goal.
#[derive(Clone, Debug)]
pub struct ShortestPathFollower {
    /// Stop once the geodesic distance to the goal is below this, metres (Habitat uses 0.25 m).
    pub goal_radius_m: f32,
    /// Turn when the heading error exceeds this, radians (half the turn angle, so one turn never
    /// overshoots by more than it corrects).
    pub heading_tolerance_rad: f32,
    /// Look this far along the path for the point to steer at, metres.
    pub lookahead_m: f32,
}

impl ShortestPathFollower {
    /// A follower for an agent turning `turn_angle_rad` per primitive turn and stepping
    /// `forward_step_m` per forward step.
    pub fn new(turn_angle_rad: f32, forward_step_m: f32) -> Self {
        ShortestPathFollower {
            goal_radius_m: 0.25,
            heading_tolerance_rad: 0.5 * turn_angle_rad + 1e-4,
            lookahead_m: forward_step_m,
        }
    }

    /// The next action from `pose` towards the field's goal. `Stop` at the goal, and also when the
    /// pose is somewhere the field cannot reach (nothing better exists).
    pub fn next_action(&self, grid: &NavGrid, field: &DistanceField, pose: PlanarPose) -> PrimitiveAction {
        let here = [pose.x_m, pose.y_m];
        match field.distance_m(here) {
            Some(d) if d < self.goal_radius_m => return PrimitiveAction::Stop,
            None => return PrimitiveAction::Stop,
            _ => {}
        }
        let Some(path) = field.path_from(grid, here).or_else(|| {
            // Sliding can leave the agent in a cell the grid calls blocked: steer from the nearest
            // navigable cell instead.
            let snapped = grid.snap(here, None)?;
            let mut p = field.path_from(grid, snapped)?;
            p.insert(0, here);
            Some(p)
        }) else {
            return PrimitiveAction::Stop;
        };
        self.steer(&path, pose)
    }

    /// The next action from `pose` with feet at `z_m` towards a layered field's goal (the
    /// geodesic may climb or descend stairs; the physics lifts the feet, the follower only
    /// steers). `Stop` at the goal, or when no standable node near the pose reaches it.
    pub fn next_action_layered(&self, field: &LayeredDistanceField, pose: PlanarPose, z_m: f32) -> PrimitiveAction {
        let here = [pose.x_m, pose.y_m];
        if field.distance_m(here, z_m).is_some_and(|d| d < self.goal_radius_m) {
            return PrimitiveAction::Stop;
        }
        // `path_from` snaps a pose pushed off the standable cells to the nearest node.
        let Some(path) = field.path_from(here, z_m) else {
            return PrimitiveAction::Stop;
        };
        let path: Vec<[f32; 2]> = path.iter().map(|p| [p[0], p[1]]).collect();
        self.steer(&path, pose)
    }

    /// The next action towards either kind of goal field (`z_m` is read by a layered one only).
    pub fn next_action_towards(
        &self,
        grid: &NavGrid,
        field: &GoalField,
        pose: PlanarPose,
        z_m: f32,
    ) -> PrimitiveAction {
        match field {
            GoalField::Planar(f) => self.next_action(grid, f, pose),
            GoalField::Layered(f) => self.next_action_layered(f, pose, z_m),
        }
    }

    /// Turn towards, or step to, the point `lookahead_m` along `path` (which starts at the pose).
    fn steer(&self, path: &[[f32; 2]], pose: PlanarPose) -> PrimitiveAction {
        let here = [pose.x_m, pose.y_m];
        let target = lookahead_point(path, self.lookahead_m);
        let desired = (target[1] - here[1]).atan2(target[0] - here[0]);
        let err = wrap_angle(desired - pose.yaw_rad);
        if err > self.heading_tolerance_rad {
            PrimitiveAction::TurnLeft
        } else if err < -self.heading_tolerance_rad {
            PrimitiveAction::TurnRight
        } else {
            PrimitiveAction::MoveForward
        }
    }
}

/// The point `ahead_m` along the polyline from its first point (or its last point).
fn lookahead_point(path: &[[f32; 2]], ahead_m: f32) -> [f32; 2] {
    let mut left = ahead_m;
    for w in path.windows(2) {
        let seg = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
        if seg >= left && seg > 0.0 {
            let t = left / seg;
            return [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
        }
        left -= seg;
    }
    *path.last().expect("a path has at least one point")
}
