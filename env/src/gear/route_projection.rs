//! Projection of a world point onto the reference route (arc length s and lateral distance d⊥).

/// The arc length `s` (m from the route start) of the nearest point of polyline `route_xy_m` to `p_xy_m`,
/// and the distance `d⊥` to it (m), in the world XY plane. `None` for a route with fewer than 2 points.
pub fn project_on_route(route_xy_m: &[[f64; 2]], p_xy_m: [f64; 2]) -> Option<(f64, f64)> {
    if route_xy_m.len() < 2 {
        return None;
    }
    let mut best: Option<(f64, f64)> = None;
    let mut s0 = 0.0;
    for w in route_xy_m.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let len = len2.sqrt();
        let t = if len2 > 0.0 {
            (((p_xy_m[0] - a[0]) * dx + (p_xy_m[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (qx, qy) = (a[0] + t * dx, a[1] + t * dy);
        let d = ((p_xy_m[0] - qx).powi(2) + (p_xy_m[1] - qy).powi(2)).sqrt();
        // Strictly closer wins, so the earliest of equally near points is kept.
        if best.is_none_or(|(_, bd)| d < bd) {
            best = Some((s0 + t * len, d));
        }
        s0 += len;
    }
    best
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
