//! The connected local support surface reconstructed from one stitched RGB-D observation (V_nav, Δh).

use std::collections::VecDeque;

use gvln_sim::math::Vec3;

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
}

impl Default for SupportParams {
    fn default() -> Self {
        Self {
            cell_m: 0.10,
            flat_tol_m: 0.08,
            max_step_m: 0.20,
            seed_radius_m: 3.0,
            min_normal_z: 0.9,
        }
    }
}

fn key(p: Vec3, cell_m: f32) -> (i32, i32) {
    ((p.x / cell_m).floor() as i32, (p.y / cell_m).floor() as i32)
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
