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
