//! The connected local support surface reconstructed from one stitched RGB-D observation (V_nav, Δh).

use std::collections::{HashMap, VecDeque};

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
    heights_m: HashMap<(i32, i32), f32>,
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
}

impl Default for SupportParams {
    fn default() -> Self {
        Self {
            cell_m: 0.10,
            flat_tol_m: 0.08,
            max_step_m: 0.20,
            seed_radius_m: 3.0,
        }
    }
}

fn key(p: Vec3, cell_m: f32) -> (i32, i32) {
    ((p.x / cell_m).floor() as i32, (p.y / cell_m).floor() as i32)
}

impl SupportSurface {
    /// Builds the surface from world points (one per valid depth pixel) around `agent_m` (base origin, on
    /// the floor).
    pub fn build(points_m: impl IntoIterator<Item = Vec3>, agent_m: Vec3, params: &SupportParams) -> SupportSurface {
        let mut span: HashMap<(i32, i32), (f32, f32)> = HashMap::new();
        for p in points_m {
            let e = span.entry(key(p, params.cell_m)).or_insert((p.z, p.z));
            e.0 = e.0.min(p.z);
            e.1 = e.1.max(p.z);
        }
        let candidates: HashMap<(i32, i32), f32> = span
            .into_iter()
            .filter(|(_, (lo, hi))| hi - lo <= params.flat_tol_m)
            .map(|(k, (lo, hi))| (k, 0.5 * (lo + hi)))
            .collect();
        let mut heights_m = HashMap::new();
        let mut queue = VecDeque::new();
        let r2 = params.seed_radius_m * params.seed_radius_m;
        for (&k, &z) in &candidates {
            let cx = (k.0 as f32 + 0.5) * params.cell_m - agent_m.x;
            let cy = (k.1 as f32 + 0.5) * params.cell_m - agent_m.y;
            if cx * cx + cy * cy <= r2 && (z - agent_m.z).abs() <= params.max_step_m {
                heights_m.insert(k, z);
                queue.push_back(k);
            }
        }
        while let Some(k) = queue.pop_front() {
            let z = heights_m[&k];
            for n in [(k.0 + 1, k.1), (k.0 - 1, k.1), (k.0, k.1 + 1), (k.0, k.1 - 1)] {
                if heights_m.contains_key(&n) {
                    continue;
                }
                if let Some(&nz) = candidates.get(&n) {
                    if (nz - z).abs() <= params.max_step_m {
                        heights_m.insert(n, nz);
                        queue.push_back(n);
                    }
                }
            }
        }
        SupportSurface {
            cell_m: params.cell_m,
            heights_m,
        }
    }

    /// The support height under world point `p` (m), `None` where there is no connected support.
    pub fn height_at(&self, p: Vec3) -> Option<f32> {
        self.heights_m.get(&key(p, self.cell_m)).copied()
    }

    /// Number of support cells.
    pub fn len(&self) -> usize {
        self.heights_m.len()
    }

    /// No support cell at all.
    pub fn is_empty(&self) -> bool {
        self.heights_m.is_empty()
    }
}
