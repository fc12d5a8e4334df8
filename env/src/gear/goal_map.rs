//! The 256×68 execution-aware goal reward map M_t (appendix Eq. "conservative cell score").

use super::{GearConfig, PointScore};
use crate::protocol::COORD_MAX;
use crate::{EnvError, Result};

/// Map columns (normalized x).
pub const MAP_W: usize = 256;
/// Map rows (normalized y).
pub const MAP_H: usize = 68;

/// One map cell as stored: the 8-bit quality and the two indicators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GoalCell {
    /// Q_{t,j} quantized to 8 bits: `round(Q·255)`; 0 for a cell with V_{t,j} = 0 whose exact minimum
    /// was not computed (rejected by the stencil).
    pub q_u8: u8,
    /// V_{t,j} = 1[min V_score = 1]·1[Q_{t,j} ≥ 0.25].
    pub valid: bool,
    /// V^nav_{t,j}: some stencil point has navigable support (no route or panel gates).
    pub nav: bool,
}

impl GoalCell {
    /// The dequantized quality `q_u8 / 255`.
    pub fn q(&self) -> f64 {
        f64::from(self.q_u8) / 255.0
    }
}

/// The reward map of one anchor: `MAP_H` rows × `MAP_W` columns, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalMap {
    cells: Vec<GoalCell>,
}

/// The map column of normalized x (and row of y with `n = MAP_H`): `⌊c·n/1001⌋`, so the 1001 integer
/// coordinates 0..=1000 split into `n` contiguous, near-equal runs Ω_j.
fn cell_of(c: u16, n: usize) -> usize {
    usize::from(c) * n / (usize::from(COORD_MAX) + 1)
}

/// The integer coordinate range `[lo, hi]` of map index `i` along an axis of `n` cells.
fn cell_range(i: usize, n: usize) -> (u16, u16) {
    let total = usize::from(COORD_MAX) + 1;
    // Smallest c with ⌊c·n/total⌋ ≥ i is ⌈i·total/n⌉.
    let lo = (i * total).div_ceil(n);
    let hi = ((i + 1) * total).div_ceil(n) - 1;
    (lo as u16, hi as u16)
}

impl GoalMap {
    /// Builds the map from a per-point scorer `score(x, y)` over integer normalized coordinates.
    ///
    /// A five-point stencil (centre and four corners of Ω_j) first rejects cells whose minimum is
    /// certainly not valid (a stencil point with V_score = 0 or Q < `cell_q_min`: the minimum over Ω_j is
    /// no larger) and sets V^nav_{t,j}; every integer coordinate of a surviving cell is then checked.
    pub fn build(cfg: &GearConfig, mut score: impl FnMut(u16, u16) -> PointScore) -> GoalMap {
        let mut cells = Vec::with_capacity(MAP_W * MAP_H);
        for row in 0..MAP_H {
            let (y0, y1) = cell_range(row, MAP_H);
            for col in 0..MAP_W {
                let (x0, x1) = cell_range(col, MAP_W);
                let stencil = [((x0 + x1) / 2, (y0 + y1) / 2), (x0, y0), (x1, y0), (x0, y1), (x1, y1)];
                let mut nav = false;
                let mut provisional = true;
                for (x, y) in stencil {
                    let s = score(x, y);
                    nav |= s.v_nav;
                    provisional &= s.v_score && s.q >= cfg.cell_q_min;
                }
                let mut cell = GoalCell {
                    q_u8: 0,
                    valid: false,
                    nav,
                };
                if provisional {
                    let mut q_min = f64::INFINITY;
                    let mut all_valid = true;
                    'scan: for y in y0..=y1 {
                        for x in x0..=x1 {
                            let s = score(x, y);
                            if !s.v_score {
                                all_valid = false;
                                q_min = 0.0;
                                break 'scan;
                            }
                            q_min = q_min.min(s.q);
                        }
                    }
                    cell.valid = all_valid && q_min >= cfg.cell_q_min;
                    cell.q_u8 = (q_min.clamp(0.0, 1.0) * 255.0).round() as u8;
                }
                cells.push(cell);
            }
        }
        GoalMap { cells }
    }

    /// The cell j(p) holding normalized point `p` (coordinates must be ≤ 1000, as parsed decisions are).
    pub fn cell_at(&self, p: [u16; 2]) -> GoalCell {
        let col = cell_of(p[0].min(COORD_MAX), MAP_W);
        let row = cell_of(p[1].min(COORD_MAX), MAP_H);
        self.cells[row * MAP_W + col]
    }

    /// Cell `(row, col)`, `None` outside the map.
    pub fn cell(&self, row: usize, col: usize) -> Option<GoalCell> {
        (row < MAP_H && col < MAP_W).then(|| self.cells[row * MAP_W + col])
    }

    /// The retention rule: keep a target-bearing anchor only when its annotated cell has V = 1 and Q ≥ 0.80.
    pub fn retains(&self, gold_point: [u16; 2], cfg: &GearConfig) -> bool {
        self.allows(gold_point, cfg.retain_q_min)
    }

    /// Whether the cell of `p` is valid with Q ≥ `q_min` (the retention rule at another threshold).
    pub fn allows(&self, p: [u16; 2], q_min: f64) -> bool {
        let c = self.cell_at(p);
        c.valid && c.q() >= q_min
    }

    /// A map from stored row-major `[MAP_H, MAP_W]` arrays (as [`GoalMap::q_u8`], [`GoalMap::valid_mask`]
    /// and [`GoalMap::nav_mask`] return them; masks are 0/1). Errors on a wrong length or a mask entry other
    /// than 0 or 1 (qualities are not re-checked against a config: the map may come from any config).
    pub fn from_parts(q_u8: &[u8], valid: &[u8], nav: &[u8]) -> Result<GoalMap> {
        let n = MAP_W * MAP_H;
        for (name, a) in [("q", q_u8), ("valid", valid), ("nav", nav)] {
            if a.len() != n {
                return Err(EnvError::Invalid(format!(
                    "goal map: `{name}` has {} entries, a {MAP_H}x{MAP_W} map needs {n}",
                    a.len()
                )));
            }
        }
        for (name, a) in [("valid", valid), ("nav", nav)] {
            if let Some(i) = a.iter().position(|&v| v > 1) {
                return Err(EnvError::Invalid(format!(
                    "goal map: `{name}` entry {i} (row {}, col {}) is {}, a mask holds 0 or 1",
                    i / MAP_W,
                    i % MAP_W,
                    a[i]
                )));
            }
        }
        let cells = (0..n)
            .map(|i| GoalCell {
                q_u8: q_u8[i],
                valid: valid[i] == 1,
                nav: nav[i] == 1,
            })
            .collect();
        Ok(GoalMap { cells })
    }

    /// The quantized qualities, row-major `[MAP_H, MAP_W]`.
    pub fn q_u8(&self) -> Vec<u8> {
        self.cells.iter().map(|c| c.q_u8).collect()
    }

    /// V_{t,j} as 0/1, row-major `[MAP_H, MAP_W]`.
    pub fn valid_mask(&self) -> Vec<u8> {
        self.cells.iter().map(|c| u8::from(c.valid)).collect()
    }

    /// V^nav_{t,j} as 0/1, row-major `[MAP_H, MAP_W]`.
    pub fn nav_mask(&self) -> Vec<u8> {
        self.cells.iter().map(|c| u8::from(c.nav)).collect()
    }

    /// Number of cells with V_{t,j} = 1.
    pub fn valid_count(&self) -> usize {
        self.cells.iter().filter(|c| c.valid).count()
    }

    /// The map index `(row, col)` of the cell j(p) holding normalized point `p` (coordinates clamped to 1000
    /// as in [`GoalMap::cell_at`]).
    pub fn cell_index(p: [u16; 2]) -> (usize, usize) {
        (cell_of(p[1].min(COORD_MAX), MAP_H), cell_of(p[0].min(COORD_MAX), MAP_W))
    }

    /// The integer normalized coordinate range `([x0, x1], [y0, y1])` of cell `(row, col)` (Ω_j).
    pub fn cell_bounds(row: usize, col: usize) -> ([u16; 2], [u16; 2]) {
        let (x0, x1) = cell_range(col, MAP_W);
        let (y0, y1) = cell_range(row, MAP_H);
        ([x0, x1], [y0, y1])
    }
}
