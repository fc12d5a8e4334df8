//! [`StairHall`]: the annex along a two-storey house's south wall that holds its staircase.
//!
//! Plan view (y up = north = into the house; the annex spans `x0 ..= x0 + length`,
//! `-depth ..= 0`). A corridor `CORRIDOR_M` deep runs along the house wall on both storeys (the
//! upper one is a slab over the lower one) and holds the door into the house on each storey.
//!
//! ```text
//! straight                                  L-shaped
//!  y=0  ====house wall=====D============     y=0  ====house wall====D=====
//!       corridor (upper slab above)               corridor (upper slab)
//!  -C   .....|railing/wall y=-C|........     -C   .........middle.....|F2|
//!       appr | F1 treads  --> x | top           appr (slab above)   wall|^ |
//!            |                  | landing       ..........wall.........|^ |
//!  -D   ================================     -D   appr|F1 treads -->  |L |
//! ```
//! Treads are solid blocks from z = 0 (the space under a flight is closed), so from below they
//! block like walls and from above they are the surface walked on. Walls or railings
//! (`RAILING_M` high) border every edge of the stairwell opening on the upper floor.

use rand::Rng;
use rand_pcg::Pcg64Mcg;

use crate::scene::Rect;
use crate::staircase::{Flight, Landing, Staircase};

/// Depth of the corridor along the house wall, metres (centre line to centre line).
pub(crate) const CORRIDOR_M: f32 = 1.2;
/// Flight width and landing size, metres (centre line to centre line: 1.0 m clear with 0.1 m walls).
pub(crate) const FLIGHT_W_M: f32 = 1.1;
/// Length of the level approach before the first riser, metres.
pub(crate) const APPROACH_M: f32 = 1.1;
/// Height of railings above the upper floor, metres.
pub(crate) const RAILING_M: f32 = 1.0;
/// Highest riser the generator builds, metres.
pub(crate) const MAX_RISE_M: f32 = 0.2;
/// Upper floor slab thickness above the ground floor's ceiling slab, metres (the ceiling slab is
/// 0.05 m thick on top of the walls, the upper floor slab 0.05 m on top of that).
pub(crate) const SLAB_STACK_M: f32 = 0.1;

/// A contiguous stretch of the south wall: x start, x end, its segments `(index, start, end)`.
type WallRun = (f32, f32, Vec<(usize, f32, f32)>);

/// Straight or L-shaped staircase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StairShape {
    /// One flight climbing +x.
    Straight,
    /// A flight climbing +x, a square landing, a flight climbing +y (towards the house).
    L,
}

/// A vertical box piece: footprint and z range.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Slab {
    /// Footprint.
    pub rect: Rect,
    /// Bottom, metres.
    pub z0: f32,
    /// Top, metres.
    pub z1: f32,
}

/// A planned stair hall.
#[derive(Clone, Debug)]
pub(crate) struct StairHall {
    /// West end of the annex, metres.
    pub x0: f32,
    /// Length along x, metres.
    pub length: f32,
    /// Depth along -y, metres.
    pub depth: f32,
    /// Height of the upper floor, metres.
    pub z1: f32,
    /// The staircase shape.
    pub shape: StairShape,
    /// Analytic staircase.
    pub stairs: Staircase,
    /// Index of the house-wall segment holding the door, and the door opening `[u0, u1]` along x.
    pub door: (usize, f32, f32),
}

impl StairHall {
    /// Plan a stair hall against the house's south wall. `south` holds, per exterior segment on
    /// line y = 0, `(segment index, x start, x end)` in increasing x. Fails (so the caller retries
    /// another floor plan) when no stretch of that wall is long enough for either shape.
    #[allow(clippy::too_many_arguments)]
    pub fn plan(
        south: &[(usize, f32, f32)],
        wall_h: f32,
        wall_t: f32,
        door_w: f32,
        rng: &mut Pcg64Mcg,
    ) -> Result<StairHall, String> {
        let z1 = wall_h + SLAB_STACK_M;
        let risers = (z1 / MAX_RISE_M - 1e-4).ceil() as u32;
        let rise = z1 / risers as f32;
        let tread = rng.random_range(0.26f32..0.30);
        let (k1, k2) = (risers / 2, risers - risers / 2);
        let straight_len = APPROACH_M + (risers - 1) as f32 * tread + FLIGHT_W_M;
        let l_len = APPROACH_M + (k1 - 1) as f32 * tread + FLIGHT_W_M;
        // contiguous runs of exterior wall along y = 0
        let mut runs: Vec<WallRun> = Vec::new();
        for &(k, a, b) in south {
            match runs.last_mut() {
                Some(r) if (r.1 - a).abs() < 1e-4 => {
                    r.1 = b;
                    r.2.push((k, a, b));
                }
                _ => runs.push((a, b, vec![(k, a, b)])),
            }
        }
        let prefer_straight = rng.random_bool(0.5);
        let order = if prefer_straight {
            [StairShape::Straight, StairShape::L]
        } else {
            [StairShape::L, StairShape::Straight]
        };
        let margin = 0.5 * wall_t + 0.1;
        for shape in order {
            let length = if shape == StairShape::Straight {
                straight_len
            } else {
                l_len
            };
            let fits: Vec<&WallRun> = runs.iter().filter(|r| r.1 - r.0 >= length - 1e-4).collect();
            if fits.is_empty() {
                continue;
            }
            let run = fits[rng.random_range(0..fits.len())];
            for _ in 0..8 {
                let x0 = if run.1 - run.0 - length > 1e-3 {
                    rng.random_range(run.0..run.1 - length)
                } else {
                    run.0
                };
                // a door on one segment, inside the annex, clear of its end walls
                let spots: Vec<(usize, f32, f32)> = run
                    .2
                    .iter()
                    .filter_map(|&(k, a, b)| {
                        let lo = (a + margin).max(x0 + margin) + 0.5 * door_w;
                        let hi = (b - margin).min(x0 + length - margin) - 0.5 * door_w;
                        (hi >= lo).then_some((k, lo, hi))
                    })
                    .collect();
                if spots.is_empty() {
                    continue;
                }
                let (k, lo, hi) = spots[rng.random_range(0..spots.len())];
                let c = if hi > lo { rng.random_range(lo..hi) } else { lo };
                let (stairs, depth) = staircase(shape, x0, risers, rise, tread, k1, k2);
                return Ok(StairHall {
                    x0,
                    length,
                    depth,
                    z1,
                    shape,
                    stairs,
                    door: (k, c - 0.5 * door_w, c + 0.5 * door_w),
                });
            }
        }
        Err(format!(
            "no stretch of the south wall fits a stair hall ({l_len:.2} m for an L-shaped, {straight_len:.2} m for a straight staircase)"
        ))
    }

    /// The annex footprint (wall centre lines).
    pub fn rect(&self) -> Rect {
        Rect::new([self.x0, -self.depth], [self.x0 + self.length, 0.0])
    }

    /// Upper-floor slabs of the annex (everything but the stairwell opening).
    pub fn upper_floor(&self) -> Vec<Rect> {
        let (x0, x1, d) = (self.x0, self.x0 + self.length, self.depth);
        let c = -CORRIDOR_M;
        let mut v = vec![Rect::new([x0, c], [x1, 0.0])];
        match self.shape {
            StairShape::Straight => {
                let xt = self.stairs.flights[0].foot_m[0] + self.stairs.flights[0].run_m();
                v.push(Rect::new([x0, -d], [x0 + APPROACH_M, c]));
                v.push(Rect::new([xt, -d], [x1, c]));
            }
            StairShape::L => {
                let xl = x1 - FLIGHT_W_M;
                v.push(Rect::new([x0, -d + FLIGHT_W_M], [xl, c]));
                v.push(Rect::new([x0, -d], [x0 + APPROACH_M, -d + FLIGHT_W_M]));
            }
        }
        v
    }

    /// The tread blocks and landings (solid from z = 0), one box each.
    pub fn stair_blocks(&self) -> Vec<Slab> {
        let mut v = Vec::new();
        for f in &self.stairs.flights {
            let [ux, uy] = f.direction;
            for i in 1..f.risers {
                let (a, b) = ((i - 1) as f32 * f.tread_m, i as f32 * f.tread_m);
                let (p, q) = (
                    [f.foot_m[0] + ux * a, f.foot_m[1] + uy * a],
                    [f.foot_m[0] + ux * b, f.foot_m[1] + uy * b],
                );
                let hw = 0.5 * f.width_m;
                let (min, max) = if ux != 0.0 {
                    ([p[0].min(q[0]), f.foot_m[1] - hw], [p[0].max(q[0]), f.foot_m[1] + hw])
                } else {
                    ([f.foot_m[0] - hw, p[1].min(q[1])], [f.foot_m[0] + hw, p[1].max(q[1])])
                };
                v.push(Slab {
                    rect: Rect::new(min, max),
                    z0: 0.0,
                    z1: f.foot_m[2] + i as f32 * f.rise_m,
                });
            }
        }
        for l in &self.stairs.landings {
            v.push(Slab {
                rect: l.rect,
                z0: 0.0,
                z1: l.z_m,
            });
        }
        v
    }

    /// Walls and railings inside the annex that border the stairs: `(piece, is_railing)`.
    /// Side walls rise from the ground to the upper floor; railings continue them (or stand
    /// alone) `RAILING_M` above it.
    pub fn dividers(&self, wall_t: f32) -> Vec<(Slab, bool)> {
        let ht = 0.5 * wall_t;
        let (x0, x1, d, z1) = (self.x0, self.x0 + self.length, self.depth, self.z1);
        let c = -CORRIDOR_M;
        let along_x = |xa: f32, xb: f32, y: f32| Rect::new([xa, y - ht], [xb, y + ht]);
        let along_y = |ya: f32, yb: f32, x: f32| Rect::new([x - ht, ya], [x + ht, yb]);
        let sides: Vec<Rect>;
        let rails: Vec<Rect>;
        match self.shape {
            StairShape::Straight => {
                let xt = self.stairs.flights[0].foot_m[0] + self.stairs.flights[0].run_m();
                sides = vec![along_x(x0 + APPROACH_M, xt, c)];
                rails = vec![along_y(-d, c, x0 + APPROACH_M)];
            }
            StairShape::L => {
                let xl = x1 - FLIGHT_W_M;
                sides = vec![
                    along_x(x0 + APPROACH_M, xl + ht, -d + FLIGHT_W_M),
                    along_y(-d + FLIGHT_W_M, c, xl),
                ];
                rails = vec![along_y(-d, -d + FLIGHT_W_M, x0 + APPROACH_M)];
            }
        }
        let mut v = Vec::new();
        for r in sides {
            v.push((Slab { rect: r, z0: 0.0, z1 }, false));
            v.push((
                Slab {
                    rect: r,
                    z0: z1,
                    z1: z1 + RAILING_M,
                },
                true,
            ));
        }
        for r in rails {
            v.push((
                Slab {
                    rect: r,
                    z0: z1,
                    z1: z1 + RAILING_M,
                },
                true,
            ));
        }
        v
    }

    /// The annex's own outer walls (west, south, east), full height of both storeys.
    pub fn outer_walls(&self, wall_t: f32, wall_h: f32) -> Vec<Slab> {
        let ht = 0.5 * wall_t;
        let (x0, x1, d) = (self.x0, self.x0 + self.length, self.depth);
        let top = self.z1 + wall_h;
        [
            Rect::new([x0 - ht, -d - ht], [x0 + ht, 0.0]),
            Rect::new([x0 - ht, -d - ht], [x1 + ht, -d + ht]),
            Rect::new([x1 - ht, -d - ht], [x1 + ht, 0.0]),
        ]
        .into_iter()
        .map(|rect| Slab { rect, z0: 0.0, z1: top })
        .collect()
    }
}

/// The staircase of `shape` for an annex starting at `x0`, and the annex depth it needs.
fn staircase(shape: StairShape, x0: f32, risers: u32, rise: f32, tread: f32, k1: u32, k2: u32) -> (Staircase, f32) {
    let fx = x0 + APPROACH_M;
    match shape {
        StairShape::Straight => {
            let depth = CORRIDOR_M + FLIGHT_W_M;
            let f = Flight {
                foot_m: [fx, -CORRIDOR_M - 0.5 * FLIGHT_W_M, 0.0],
                direction: [1.0, 0.0],
                width_m: FLIGHT_W_M,
                risers,
                rise_m: rise,
                tread_m: tread,
            };
            (
                Staircase {
                    from_storey: 0,
                    flights: vec![f],
                    landings: vec![],
                },
                depth,
            )
        }
        StairShape::L => {
            let depth = CORRIDOR_M + (k2 - 1) as f32 * tread + FLIGHT_W_M;
            let f1 = Flight {
                foot_m: [fx, -depth + 0.5 * FLIGHT_W_M, 0.0],
                direction: [1.0, 0.0],
                width_m: FLIGHT_W_M,
                risers: k1,
                rise_m: rise,
                tread_m: tread,
            };
            let xl = fx + f1.run_m();
            let zl = k1 as f32 * rise;
            let landing = Landing {
                rect: Rect::new([xl, -depth], [xl + FLIGHT_W_M, -depth + FLIGHT_W_M]),
                z_m: zl,
            };
            let f2 = Flight {
                foot_m: [xl + 0.5 * FLIGHT_W_M, -depth + FLIGHT_W_M, zl],
                direction: [0.0, 1.0],
                width_m: FLIGHT_W_M,
                risers: k2,
                rise_m: rise,
                tread_m: tread,
            };
            (
                Staircase {
                    from_storey: 0,
                    flights: vec![f1, f2],
                    landings: vec![landing],
                },
                depth,
            )
        }
    }
}
