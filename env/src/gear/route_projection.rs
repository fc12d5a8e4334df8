//! Projection of a world point onto the reference route (arc length s and lateral distance d⊥).

/// The arc length `s` (m from the route start) of the nearest point of polyline `route_xy_m` to `p_xy_m`,
/// and the distance `d⊥` to it (m), in the world XY plane. `None` for a route with fewer than 2 points.
pub fn project_on_route(route_xy_m: &[[f64; 2]], p_xy_m: [f64; 2]) -> Option<(f64, f64)> {
    super::RouteProjector::new(route_xy_m).map(|r| r.project(p_xy_m))
}

/// The reference route as the agent would walk it: the navigation grid's geodesic between consecutive
/// reference waypoints (world, z = the waypoints' z), as the pixel oracle densifies it for its gold decisions.
/// A leg without a grid path stays a straight segment. Straight segments between sparse waypoints can cut
/// through a door jamb, which would misplace s(p) and d⊥(p) for the targets the oracle picks on the geodesic.
pub fn geodesic_route_m(grid: &gvln_sim::nav::NavGrid, waypoints_m: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let Some(first) = waypoints_m.first() else {
        return Vec::new();
    };
    let mut out = vec![*first];
    for w in waypoints_m.windows(2) {
        let z = w[1][2];
        match grid.shortest_path([w[0][0], w[0][1]], [w[1][0], w[1][1]]) {
            Some(leg) if leg.len() >= 2 => out.extend(leg[1..leg.len() - 1].iter().map(|p| [p[0], p[1], z])),
            _ => {}
        }
        out.push(w[1]);
    }
    out
}
