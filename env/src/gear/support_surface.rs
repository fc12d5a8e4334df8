//! The connected local support surface reconstructed from one stitched RGB-D observation (V_nav, Δh).

use std::collections::VecDeque;

use gvln_sim::math::Vec3;

use crate::executor::{floor_i64, MIN_TREAD_M};

/// A horizontal grid (world XY, `cell_m` squares) of support heights connected to the agent.
///
/// Every valid depth pixel is unprojected to the world. A grid cell is a support candidate when its points
/// span at most `flat_tol_m` vertically (floor, stair tread, landing); a cell holding anything taller
/// (furniture, walls) is occupied. Candidates within `seed_radius_m` of the agent and within `max_step_m`
/// of its floor height seed a 4-connected flood fill whose steps between neighbouring cells are at most
/// `max_step_m`; what it reaches is the support surface.
#[derive(Debug, Clone)]
pub struct SupportSurface {
    cell_m: f32,
    /// Grid key of cell `(0, 0)` of the dense arrays.
    origin: (i32, i32),
    nx: usize,
    ny: usize,
    /// Support height per cell (m), NaN where there is no connected support.
    heights_m: Vec<f32>,
}

/// Parameters of [`SupportSurface::build`] (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportParams {
    /// Grid cell size.
    pub cell_m: f32,
    /// Maximum vertical spread of the points of a support cell.
    pub flat_tol_m: f32,
    /// Maximum height step between connected cells (a stair riser).
    pub max_step_m: f32,
    /// Radius around the agent from which the flood fill is seeded: the pitched cameras first see the floor
    /// about 1.5 m ahead (groundingvln rig), so the seed reaches past that.
    pub seed_radius_m: f32,
    /// Minimum |n_z| of a point's unit surface normal (estimated from its image neighbours) for it to count
    /// as horizontal; a cell holding any non-horizontal point is occupied. Stops a small flat-looking
    /// patch of a wall (its lower part hidden) from passing as a stair tread.
    pub min_normal_z: f32,
    /// Staircase mode (multi-storey scenes; off by default, and then every result is the planar
    /// one): a cell whose points span more than `flat_tol_m` but at most `max_step_m` is a step cell
    /// (a riser with the treads either side) supporting at its top whatever its normals, and the
    /// fill is also seeded across the cameras' blind disc (radius `blind_radius_m` round the
    /// agent, never seen): a support cell next to an unseen cell connected through unseen cells
    /// to the agent seeds when within `max_step_m` plus the stair slope (`max_step_m` per 0.25 m)
    /// times its distance of the feet height. So the treads ahead of an agent on (or at the foot
    /// of) a flight are reached although the treads right in front of it are never seen.
    pub stairs: bool,
    /// The cameras' blind disc radius for `stairs` (the nearest floor distance they see), metres.
    pub blind_radius_m: f32,
}

impl Default for SupportParams {
    fn default() -> Self {
        Self {
            cell_m: 0.10,
            flat_tol_m: 0.08,
            max_step_m: 0.20,
            seed_radius_m: 3.0,
            min_normal_z: 0.9,
            stairs: false,
            blind_radius_m: 0.0,
        }
    }
}

impl SupportParams {
    /// The defaults in staircase mode with blind disc radius `blind_radius_m` (see `stairs`).
    pub fn stairs(blind_radius_m: f32) -> SupportParams {
        SupportParams {
            stairs: true,
            blind_radius_m,
            ..SupportParams::default()
        }
    }
}

impl SupportParams {
    /// [`SupportParams::stairs`] with the blind disc of `rig` mounted on a base at the feet: the
    /// nearest distance at which a bottom-row pixel ray meets the feet plane (0 if none looks down).
    pub fn stairs_for_rig(rig: &gvln_sim::sensor::CameraRig) -> crate::error::Result<SupportParams> {
        let l = rig.layout();
        let mut r = f32::INFINITY;
        for col in 0..l.width_px() {
            let px = l.panel_pixel_from_stitched(col, l.height_px() - 1)?;
            let ray = rig.ray_in_base(px.centre())?;
            let (o, d) = (ray.origin_m, ray.direction);
            if d.z < -1e-6 && o.z > 0.0 {
                let t = -o.z / d.z;
                r = r.min((o.x + t * d.x).hypot(o.y + t * d.y));
            }
        }
        Ok(SupportParams::stairs(if r.is_finite() { r } else { 0.0 }))
    }
}

/// `x.floor() as i32` (saturating) without the libm call: the executor's [`floor_i64`], clamped.
#[inline]
fn floor_i32(x: f32) -> i32 {
    floor_i64(x).clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

#[inline]
fn key(p: Vec3, cell_m: f32) -> (i32, i32) {
    (floor_i32(p.x / cell_m), floor_i32(p.y / cell_m))
}

impl SupportSurface {
    /// Builds the surface from world points (one per valid depth pixel) around `agent_m` (base origin, on
    /// the floor). Non-finite points are ignored.
    pub fn build(points_m: impl IntoIterator<Item = Vec3>, agent_m: Vec3, params: &SupportParams) -> SupportSurface {
        Self::build_with_normals(points_m.into_iter().map(|p| (p, true)), agent_m, params)
    }

    /// [`SupportSurface::build`] from points flagged horizontal (`true`) or not: a cell holding a
    /// non-horizontal point (a wall, a furniture side) is occupied whatever its vertical spread.
    pub fn build_with_normals(
        points_m: impl IntoIterator<Item = (Vec3, bool)>,
        agent_m: Vec3,
        params: &SupportParams,
    ) -> SupportSurface {
        let pts: Vec<((i32, i32), f32, bool)> = points_m
            .into_iter()
            .filter(|(p, _)| p.is_finite())
            .map(|(p, flat)| (key(p, params.cell_m), p.z, flat))
            .collect();
        let empty = SupportSurface {
            cell_m: params.cell_m,
            origin: (0, 0),
            nx: 0,
            ny: 0,
            heights_m: Vec::new(),
        };
        let Some(&(k0, _, _)) = pts.first() else { return empty };
        let (mut lo, mut hi) = (k0, k0);
        for &(k, _, _) in &pts {
            lo = (lo.0.min(k.0), lo.1.min(k.1));
            hi = (hi.0.max(k.0), hi.1.max(k.1));
        }
        let (nx, ny) = ((hi.0 - lo.0 + 1) as usize, (hi.1 - lo.1 + 1) as usize);
        let idx = |k: (i32, i32)| (k.1 - lo.1) as usize * nx + (k.0 - lo.0) as usize;
        let mut span = vec![(f32::INFINITY, f32::NEG_INFINITY); nx * ny];
        for &(k, z, flat) in &pts {
            let e = &mut span[idx(k)];
            e.0 = e.0.min(z);
            // A non-horizontal point occupies its cell: an unbounded spread.
            e.1 = if flat { e.1.max(z) } else { f32::INFINITY };
        }
        // Candidate height per cell (NaN: empty or occupied).
        let cand: Vec<f32> = span
            .iter()
            .map(|&(a, b)| {
                if a <= b && b - a <= params.flat_tol_m {
                    0.5 * (a + b)
                } else {
                    f32::NAN
                }
            })
            .collect();
        if params.stairs {
            // Step cells: recompute the spans without the normal flag (a riser's face is vertical).
            let mut raw = vec![(f32::INFINITY, f32::NEG_INFINITY); nx * ny];
            for &(k, z, _) in &pts {
                let e = &mut raw[idx(k)];
                e.0 = e.0.min(z);
                e.1 = e.1.max(z);
            }
            let cand: Vec<f32> = cand
                .iter()
                .zip(&raw)
                .map(|(&c, &(a, b))| step_candidate(c, a, b, params))
                .collect();
            let empty: Vec<bool> = raw.iter().map(|&(a, b)| a > b).collect();
            return Self::flood_stairs(&cand, &empty, lo, nx, ny, agent_m, params);
        }
        Self::flood(&cand, lo, nx, ny, agent_m, params)
    }

    /// [`SupportSurface::build_with_normals`] over one observation's unprojected pixels (`None` = invalid
    /// depth), asking `is_horizontal(i)` only for pixels whose cell could still be support (its points span
    /// at most `flat_tol_m`): wall and furniture cells are occupied by their spread alone, so their normals
    /// are never needed. The result is the same as flagging every pixel first.
    pub fn build_from_pixels(
        points_m: &[Option<Vec3>],
        mut is_horizontal: impl FnMut(usize) -> bool,
        agent_m: Vec3,
        params: &SupportParams,
    ) -> SupportSurface {
        const NONE: u32 = u32::MAX;
        // Two passes over the points (the bounds, then the cells), recomputing each key rather than storing
        // it: one 4-byte cell index per pixel is the only per-pixel buffer.
        let (mut lo, mut hi) = ((i32::MAX, i32::MAX), (i32::MIN, i32::MIN));
        let mut any = false;
        for p in points_m.iter().flatten().filter(|p| p.is_finite()) {
            let k = key(*p, params.cell_m);
            lo = (lo.0.min(k.0), lo.1.min(k.1));
            hi = (hi.0.max(k.0), hi.1.max(k.1));
            any = true;
        }
        if !any {
            return SupportSurface {
                cell_m: params.cell_m,
                origin: (0, 0),
                nx: 0,
                ny: 0,
                heights_m: Vec::new(),
            };
        }
        let (nx, ny) = ((hi.0 - lo.0 + 1) as usize, (hi.1 - lo.1 + 1) as usize);
        let mut span = vec![(f32::INFINITY, f32::NEG_INFINITY); nx * ny];
        let mut cells: Vec<u32> = Vec::with_capacity(points_m.len());
        for p in points_m {
            match p {
                Some(p) if p.is_finite() => {
                    let k = key(*p, params.cell_m);
                    let c = (k.1 - lo.1) as usize * nx + (k.0 - lo.0) as usize;
                    let e = &mut span[c];
                    e.0 = e.0.min(p.z);
                    e.1 = e.1.max(p.z);
                    cells.push(c as u32);
                }
                _ => cells.push(NONE),
            }
        }
        let mut occupied: Vec<bool> = span
            .iter()
            .map(|&(a, b)| !(a <= b && b - a <= params.flat_tol_m))
            .collect();
        for (i, &c) in cells.iter().enumerate() {
            if c != NONE && !occupied[c as usize] && !is_horizontal(i) {
                occupied[c as usize] = true;
            }
        }
        let cand: Vec<f32> = span
            .iter()
            .zip(&occupied)
            .map(|(&(a, b), &occ)| if occ { f32::NAN } else { 0.5 * (a + b) })
            .collect();
        if params.stairs {
            let cand: Vec<f32> = cand
                .iter()
                .zip(&span)
                .map(|(&c, &(a, b))| step_candidate(c, a, b, params))
                .collect();
            let empty: Vec<bool> = span.iter().map(|&(a, b)| a > b).collect();
            return Self::flood_stairs(&cand, &empty, lo, nx, ny, agent_m, params);
        }
        Self::flood(&cand, lo, nx, ny, agent_m, params)
    }

    /// Staircase mode's fill (`SupportParams::stairs`): the planar seeds, plus the support cells
    /// bordering the unseen cells of the blind disc that connect to the agent, within the climb plus
    /// the stair slope times their distance of the feet; then the same fill.
    fn flood_stairs(
        cand: &[f32],
        empty: &[bool],
        lo: (i32, i32),
        nx: usize,
        ny: usize,
        agent_m: Vec3,
        params: &SupportParams,
    ) -> SupportSurface {
        let c = params.cell_m;
        let r = (params.blind_radius_m / c).ceil() as i32;
        let a = (floor_i32(agent_m.x / c), floor_i32(agent_m.y / c));
        let dense = |k: (i32, i32)| {
            let (i, j) = (k.0 - lo.0, k.1 - lo.1);
            (i >= 0 && j >= 0 && (i as usize) < nx && (j as usize) < ny).then(|| j as usize * nx + i as usize)
        };
        let in_disc = |k: (i32, i32)| {
            let (dx, dy) = ((k.0 - a.0) as f32 * c, (k.1 - a.1) as f32 * c);
            dx * dx + dy * dy <= params.blind_radius_m * params.blind_radius_m
        };
        let unseen = |k: (i32, i32)| dense(k).is_none_or(|n| empty[n]);
        // Breadth-first over the unseen cells of the disc from the agent's cell (a local window).
        let side = (2 * r + 1) as usize;
        let local = |k: (i32, i32)| ((k.1 - a.1 + r) as usize) * side + (k.0 - a.0 + r) as usize;
        let mut reached = vec![false; side * side];
        let mut queue = VecDeque::from([a]);
        reached[local(a)] = true;
        let mut extra: Vec<usize> = Vec::new();
        let slope = params.max_step_m / MIN_TREAD_M;
        while let Some(k) = queue.pop_front() {
            for n in [(k.0 + 1, k.1), (k.0 - 1, k.1), (k.0, k.1 + 1), (k.0, k.1 - 1)] {
                if let Some(d) = dense(n) {
                    let z = cand[d];
                    let (dx, dy) = ((n.0 as f32 + 0.5) * c - agent_m.x, (n.1 as f32 + 0.5) * c - agent_m.y);
                    if !z.is_nan() && (z - agent_m.z).abs() <= params.max_step_m + slope * dx.hypot(dy) {
                        extra.push(d);
                    }
                }
                if in_disc(n) && unseen(n) && !reached[local(n)] {
                    reached[local(n)] = true;
                    queue.push_back(n);
                }
            }
        }
        Self::flood_seeded(cand, lo, nx, ny, agent_m, params, &extra)
    }

    /// The 4-connected flood fill from the seed cells near the agent over candidate heights `cand` (NaN:
    /// empty or occupied) of the `nx` x `ny` grid whose cell (0, 0) has key `lo`.
    fn flood(
        cand: &[f32],
        lo: (i32, i32),
        nx: usize,
        ny: usize,
        agent_m: Vec3,
        params: &SupportParams,
    ) -> SupportSurface {
        Self::flood_seeded(cand, lo, nx, ny, agent_m, params, &[])
    }

    /// [`SupportSurface::flood`] with the dense cells `extra` seeded too (after the planar seeds).
    fn flood_seeded(
        cand: &[f32],
        lo: (i32, i32),
        nx: usize,
        ny: usize,
        agent_m: Vec3,
        params: &SupportParams,
        extra: &[usize],
    ) -> SupportSurface {
        let mut heights_m = vec![f32::NAN; nx * ny];
        let mut queue = VecDeque::new();
        let r2 = params.seed_radius_m * params.seed_radius_m;
        for j in 0..ny {
            for i in 0..nx {
                let z = cand[j * nx + i];
                let cx = ((lo.0 + i as i32) as f32 + 0.5) * params.cell_m - agent_m.x;
                let cy = ((lo.1 + j as i32) as f32 + 0.5) * params.cell_m - agent_m.y;
                if cx * cx + cy * cy <= r2 && (z - agent_m.z).abs() <= params.max_step_m {
                    heights_m[j * nx + i] = z;
                    queue.push_back((i, j));
                }
            }
        }
        for &d in extra {
            if heights_m[d].is_nan() {
                heights_m[d] = cand[d];
                queue.push_back((d % nx, d / nx));
            }
        }
        while let Some((i, j)) = queue.pop_front() {
            let z = heights_m[j * nx + i];
            let mut visit = |ni: usize, nj: usize| {
                let n = nj * nx + ni;
                if heights_m[n].is_nan() && (cand[n] - z).abs() <= params.max_step_m {
                    heights_m[n] = cand[n];
                    queue.push_back((ni, nj));
                }
            };
            if i + 1 < nx {
                visit(i + 1, j);
            }
            if i > 0 {
                visit(i - 1, j);
            }
            if j + 1 < ny {
                visit(i, j + 1);
            }
            if j > 0 {
                visit(i, j - 1);
            }
        }
        SupportSurface {
            cell_m: params.cell_m,
            origin: lo,
            nx,
            ny,
            heights_m,
        }
    }

    /// The support height under world point `p` (m), `None` where there is no connected support.
    pub fn height_at(&self, p: Vec3) -> Option<f32> {
        let k = key(p, self.cell_m);
        let (i, j) = (k.0 - self.origin.0, k.1 - self.origin.1);
        if i < 0 || j < 0 || i as usize >= self.nx || j as usize >= self.ny {
            return None;
        }
        let h = self.heights_m[j as usize * self.nx + i as usize];
        (!h.is_nan()).then_some(h)
    }

    /// Number of support cells.
    pub fn len(&self) -> usize {
        self.heights_m.iter().filter(|h| !h.is_nan()).count()
    }

    /// No support cell at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Staircase mode's candidate height of a cell: the planar one `planar` (NaN: empty or occupied),
/// else the top of a span `[a, b]` taller than `flat_tol_m` but within `max_step_m` (a step cell).
fn step_candidate(planar: f32, a: f32, b: f32, params: &SupportParams) -> f32 {
    if !planar.is_nan() {
        planar
    } else if a <= b && b - a > params.flat_tol_m && b - a <= params.max_step_m {
        b
    } else {
        f32::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::floor_i32;

    /// Against `f32::floor` on integers, half-integers, values a few ulps either side of integers, and
    /// the saturating ends.
    #[test]
    fn floor_i32_matches_f32_floor() {
        let mut xs = vec![0.0f32, -0.0, 1e-30, -1e-30, 3e9, -3e9, f32::MAX, f32::MIN];
        for k in -2000..2000 {
            let x = k as f32 * 0.5;
            xs.extend([
                x,
                f32::from_bits(x.to_bits() + 1),
                f32::from_bits(x.to_bits().wrapping_sub(1)),
            ]);
            xs.push(k as f32 * 0.1 / 0.1);
        }
        for x in xs.into_iter().filter(|x| x.is_finite()) {
            assert_eq!(floor_i32(x), x.floor() as i32, "x = {x:e}");
        }
    }
}
