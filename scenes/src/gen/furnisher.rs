//! [`Furnisher`]: places a room's furniture and wall features.
//!
//! Every object is an axis-aligned footprint (yaws are multiples of 90°). A candidate is kept only
//! if it lies in the room's own cells clear of the walls, stays out of every door clearance zone,
//! does not touch another object's box or access clearance, keeps its own access clearance free,
//! and (for things the agent collides with) leaves the door approaches of the room connected on a
//! 10 cm raster of agent centres kept [`WALKWAY_HALF_M`] from every obstacle.

use std::f32::consts::{FRAC_PI_2, PI};

use rand::Rng;
use rand_pcg::Pcg64Mcg;

use super::floorplan::{weighted, Floorplan};
use super::room_program::program;
use crate::catalog::{self, CategorySpec, Mount};
use crate::scene::RoomKind;

/// Half of the narrowest walkway the furnisher leaves between obstacles, metres.
pub(crate) const WALKWAY_HALF_M: f32 = 0.25;
const RASTER_M: f32 = 0.1;

/// An axis-aligned rectangle `(min, max)` in the XY plane, metres.
pub(crate) type Aabb2 = ([f32; 2], [f32; 2]);

fn overlap2(a: &Aabb2, b: &Aabb2, gap: f32) -> bool {
    a.0[0] < b.1[0] + gap && b.0[0] < a.1[0] + gap && a.0[1] < b.1[1] + gap && b.0[1] < a.1[1] + gap
}

/// A wall stretch a room can put things against.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Run {
    /// The wall runs along world x (`true`) or y.
    pub along_x: bool,
    /// Coordinate of the wall's centre line across the run, metres.
    pub line_m: f32,
    /// Extent along the run, metres.
    pub u0: f32,
    /// End of the run, metres.
    pub u1: f32,
    /// `+1` if the room lies on the positive side of the line.
    pub normal: f32,
    /// The other side is outside the house.
    pub exterior: bool,
}

/// One placed object (not yet turned into parts).
#[derive(Clone, Debug)]
pub(crate) struct Placed {
    pub spec: &'static CategorySpec,
    pub size_m: [f32; 3],
    pub base_m: [f32; 3],
    pub yaw_rad: f32,
    pub lo: [f32; 3],
    pub hi: [f32; 3],
    pub clearance: Option<Aabb2>,
    pub parent: Option<usize>,
    pub run: Option<(usize, f32)>,
}

impl Placed {
    fn blocking(&self) -> bool {
        self.spec.collides && self.spec.mount != Mount::OnTop
    }
    fn foot(&self) -> Aabb2 {
        ([self.lo[0], self.lo[1]], [self.hi[0], self.hi[1]])
    }
}

/// Unit facing vector of a yaw that is a multiple of 90°.
fn dir(yaw: f32) -> [f32; 2] {
    [yaw.cos().round(), yaw.sin().round()]
}

/// Places the contents of one room.
pub(crate) struct Furnisher<'a> {
    plan: &'a Floorplan,
    room: usize,
    half_t: f32,
    wall_h: f32,
    zones: &'a [Aabb2],
    runs: Vec<Run>,
    pub placed: Vec<Placed>,
    // raster of agent centres
    r0: [f32; 2],
    nx: usize,
    ny: usize,
    free: Vec<bool>,
    targets: Vec<usize>,
    room_box: ([f32; 2], [f32; 2]),
}

impl<'a> Furnisher<'a> {
    /// A furnisher for `room`; `door_points` are points just inside the room in front of its
    /// doors, `zones` the door clearance zones of the whole house.
    pub fn new(
        plan: &'a Floorplan,
        room: usize,
        runs: Vec<Run>,
        wall_thickness_m: f32,
        wall_h: f32,
        zones: &'a [Aabb2],
        door_points: &[[f32; 2]],
    ) -> Self {
        let c = plan.cell_m;
        let (mut i0, mut j0, mut i1, mut j1) = (usize::MAX, usize::MAX, 0, 0);
        for j in 0..plan.h {
            for i in 0..plan.w {
                if plan.room_at(i as isize, j as isize) == Some(room) {
                    (i0, j0, i1, j1) = (i0.min(i), j0.min(j), i1.max(i), j1.max(j));
                }
            }
        }
        let r0 = [i0 as f32 * c, j0 as f32 * c];
        let nx = (((i1 + 1 - i0) as f32 * c) / RASTER_M).ceil() as usize;
        let ny = (((j1 + 1 - j0) as f32 * c) / RASTER_M).ceil() as usize;
        let half_t = 0.5 * wall_thickness_m;
        let m = half_t + WALKWAY_HALF_M;
        let mut free = vec![false; nx * ny];
        for y in 0..ny {
            for x in 0..nx {
                let p = [r0[0] + (x as f32 + 0.5) * RASTER_M, r0[1] + (y as f32 + 0.5) * RASTER_M];
                free[x + y * nx] = plan.box_inside(room, [p[0] - m, p[1] - m], [p[0] + m, p[1] + m]);
            }
        }
        let mut f = Furnisher {
            plan,
            room,
            half_t,
            wall_h,
            zones,
            runs,
            placed: Vec::new(),
            r0,
            nx,
            ny,
            free,
            targets: Vec::new(),
            room_box: (r0, [(i1 + 1) as f32 * c, (j1 + 1) as f32 * c]),
        };
        for p in door_points {
            if let Some(k) = f.nearest_free(*p) {
                f.targets.push(k);
            }
        }
        f
    }

    fn nearest_free(&self, p: [f32; 2]) -> Option<usize> {
        let cx = ((p[0] - self.r0[0]) / RASTER_M).floor() as isize;
        let cy = ((p[1] - self.r0[1]) / RASTER_M).floor() as isize;
        for rad in 0..4isize {
            for dy in -rad..=rad {
                for dx in -rad..=rad {
                    let (x, y) = (cx + dx, cy + dy);
                    if x >= 0 && y >= 0 && (x as usize) < self.nx && (y as usize) < self.ny {
                        let k = x as usize + y as usize * self.nx;
                        if self.free[k] {
                            return Some(k);
                        }
                    }
                }
            }
        }
        None
    }

    /// Raster cells whose agent centre would come within the walkway half width of `foot`.
    fn cells_of(&self, foot: &Aabb2) -> (usize, usize, usize, usize) {
        let m = WALKWAY_HALF_M;
        let x0 = ((foot.0[0] - m - self.r0[0]) / RASTER_M - 0.5).ceil().max(0.0) as usize;
        let y0 = ((foot.0[1] - m - self.r0[1]) / RASTER_M - 0.5).ceil().max(0.0) as usize;
        let x1 = (((foot.1[0] + m - self.r0[0]) / RASTER_M - 0.5).floor() as isize).min(self.nx as isize - 1);
        let y1 = (((foot.1[1] + m - self.r0[1]) / RASTER_M - 0.5).floor() as isize).min(self.ny as isize - 1);
        if x1 < 0 || y1 < 0 {
            return (1, 1, 0, 0);
        }
        (x0, y0, x1 as usize, y1 as usize)
    }

    /// Whether blocking `foot` keeps every door approach connected, with no more than a small
    /// share of the room's free floor cut off into pockets.
    fn stays_connected(&self, foot: &Aabb2) -> bool {
        if self.targets.is_empty() {
            return true;
        }
        let (x0, y0, x1, y1) = self.cells_of(foot);
        let mut free = self.free.clone();
        for y in y0..=y1.min(self.ny.saturating_sub(1)) {
            for x in x0..=x1.min(self.nx.saturating_sub(1)) {
                free[x + y * self.nx] = false;
            }
        }
        if self.targets.iter().any(|t| !free[*t]) {
            return false;
        }
        let total = free.iter().filter(|f| **f).count();
        let mut stack = vec![self.targets[0]];
        free[self.targets[0]] = false;
        let mut seen = vec![false; free.len()];
        seen[self.targets[0]] = true;
        while let Some(k) = stack.pop() {
            let (x, y) = (k % self.nx, k / self.nx);
            let mut push = |n: usize| {
                if free[n] {
                    free[n] = false;
                    seen[n] = true;
                    stack.push(n);
                }
            };
            if x > 0 {
                push(k - 1);
            }
            if x + 1 < self.nx {
                push(k + 1);
            }
            if y > 0 {
                push(k - self.nx);
            }
            if y + 1 < self.ny {
                push(k + self.nx);
            }
        }
        let reached = seen.iter().filter(|s| **s).count();
        self.targets.iter().all(|t| seen[*t]) && reached * 100 >= total * 85
    }

    fn commit(&mut self, p: Placed) -> usize {
        if p.blocking() {
            let (x0, y0, x1, y1) = self.cells_of(&p.foot());
            for y in y0..=y1.min(self.ny.saturating_sub(1)) {
                for x in x0..=x1.min(self.nx.saturating_sub(1)) {
                    self.free[x + y * self.nx] = false;
                }
            }
        }
        self.placed.push(p);
        self.placed.len() - 1
    }

    /// A candidate posed at `base` (footprint centre at its base height) facing `yaw`.
    fn candidate(
        &self,
        spec: &'static CategorySpec,
        size: [f32; 3],
        base: [f32; 3],
        yaw: f32,
        parent: Option<usize>,
    ) -> Placed {
        let d = dir(yaw);
        let (hx, hy) = if d[0] != 0.0 {
            (0.5 * size[0], 0.5 * size[1])
        } else {
            (0.5 * size[1], 0.5 * size[0])
        };
        let clearance = (spec.front_clearance_m > 0.0).then(|| {
            let f = 0.5 * size[0] + 0.5 * spec.front_clearance_m;
            let c = [base[0] + d[0] * f, base[1] + d[1] * f];
            let (ex, ey) = if d[0] != 0.0 {
                (0.5 * spec.front_clearance_m, 0.5 * size[1])
            } else {
                (0.5 * size[1], 0.5 * spec.front_clearance_m)
            };
            ([c[0] - ex, c[1] - ey], [c[0] + ex, c[1] + ey])
        });
        Placed {
            spec,
            size_m: size,
            base_m: base,
            yaw_rad: yaw,
            lo: [base[0] - hx, base[1] - hy, base[2]],
            hi: [base[0] + hx, base[1] + hy, base[2] + size[2]],
            clearance,
            parent,
            run: None,
        }
    }

    /// Every rule of the module doc.
    fn acceptable(&self, p: &Placed) -> bool {
        let feature = p.spec.mount == Mount::WallFeature;
        let m = if feature {
            self.half_t + 0.002
        } else {
            self.half_t + 0.01
        };
        let foot = p.foot();
        if !self.plan.box_inside(
            self.room,
            [foot.0[0] - m, foot.0[1] - m],
            [foot.1[0] + m, foot.1[1] + m],
        ) {
            return false;
        }
        if p.hi[2] > self.wall_h - 0.05 {
            return false;
        }
        if self.zones.iter().any(|z| overlap2(z, &foot, 0.0)) {
            return false;
        }
        for q in &self.placed {
            let sep = (0..3).any(|k| p.lo[k] >= q.hi[k] + 0.001 || q.lo[k] >= p.hi[k] + 0.001);
            if !sep {
                return false;
            }
        }
        if p.blocking() {
            for (k, q) in self.placed.iter().enumerate() {
                let related = p.parent == Some(k) || q.parent == p.parent && p.parent.is_some();
                if related {
                    continue;
                }
                if let Some(c) = &q.clearance {
                    if overlap2(c, &foot, 0.0) {
                        return false;
                    }
                }
                if let Some(c) = &p.clearance {
                    if q.blocking() && overlap2(c, &q.foot(), 0.0) {
                        return false;
                    }
                }
            }
            if let Some(c) = &p.clearance {
                let m = self.half_t;
                if !self
                    .plan
                    .box_inside(self.room, [c.0[0] - m, c.0[1] - m], [c.1[0] + m, c.1[1] + m])
                {
                    return false;
                }
            }
            if !self.stays_connected(&foot) {
                return false;
            }
        }
        true
    }

    fn sample_size(spec: &CategorySpec, rng: &mut Pcg64Mcg) -> [f32; 3] {
        let j = spec.size_jitter;
        std::array::from_fn(|k| spec.size_m[k] * rng.random_range(1.0 - j..1.0 + j))
    }

    /// Against a wall (or in a corner, or flat on it for wall features).
    fn place_on_wall(&mut self, spec: &'static CategorySpec, rng: &mut Pcg64Mcg) -> Option<usize> {
        let feature = spec.mount == Mount::WallFeature;
        let exterior_only = spec.name == catalog_window();
        let gap = if feature {
            self.half_t + 0.004
        } else {
            self.half_t + 0.02
        };
        const TRIES: usize = 14;
        for attempt in 0..TRIES {
            let size = Self::shrunk(Self::sample_size(spec, rng), attempt, TRIES, 0.25);
            let need = size[1] + 2.0 * (self.half_t + 0.02);
            let runs: Vec<usize> = (0..self.runs.len())
                .filter(|k| self.runs[*k].u1 - self.runs[*k].u0 >= need && (!exterior_only || self.runs[*k].exterior))
                .collect();
            if runs.is_empty() {
                return None;
            }
            let ri = weighted(rng, &runs, |k| self.runs[k].u1 - self.runs[k].u0);
            let run = self.runs[ri];
            let (a, b) = (run.u0 + 0.5 * need, run.u1 - 0.5 * need);
            let u = if spec.mount == Mount::Corner {
                if rng.random_bool(0.5) {
                    a
                } else {
                    b
                }
            } else if a < b {
                rng.random_range(a..b)
            } else {
                a
            };
            let z = if feature {
                rng.random_range(spec.mount_z_m.0..spec.mount_z_m.1 + 1e-3)
            } else {
                0.0
            };
            let across = run.line_m + run.normal * (gap + 0.5 * size[0]);
            let (base, yaw) = if run.along_x {
                ([u, across, z], if run.normal > 0.0 { FRAC_PI_2 } else { -FRAC_PI_2 })
            } else {
                ([across, u, z], if run.normal > 0.0 { 0.0 } else { PI })
            };
            let mut p = self.candidate(spec, size, base, yaw, None);
            p.run = Some((ri, u));
            if self.acceptable(&p) {
                return Some(self.commit(p));
            }
        }
        None
    }

    /// In free floor, `margin_m` clear of the walls, anywhere in the room (L shapes included).
    fn place_free(&mut self, spec: &'static CategorySpec, margin_m: f32, rng: &mut Pcg64Mcg) -> Option<usize> {
        let (lo, hi) = self.room_box;
        let long_x = hi[0] - lo[0] >= hi[1] - lo[1];
        let rug = spec.name == "rug";
        const TRIES: usize = 16;
        for attempt in 0..TRIES {
            let mut size = Self::shrunk(
                Self::sample_size(spec, rng),
                attempt,
                TRIES,
                if rug { 0.55 } else { 0.3 },
            );
            if rug {
                size[2] = 0.01;
            }
            // long side (width) along the room's long side
            let yaw = match (long_x, rng.random_bool(0.5)) {
                (true, true) => FRAC_PI_2,
                (true, false) => -FRAC_PI_2,
                (false, true) => 0.0,
                (false, false) => PI,
            };
            let (hx, hy) = if long_x {
                (0.5 * size[1], 0.5 * size[0])
            } else {
                (0.5 * size[0], 0.5 * size[1])
            };
            let m = self.half_t + margin_m;
            let (x0, x1) = (lo[0] + m + hx, hi[0] - m - hx);
            let (y0, y1) = (lo[1] + m + hy, hi[1] - m - hy);
            if x0 > x1 || y0 > y1 {
                continue;
            }
            let x = if x0 < x1 { rng.random_range(x0..x1) } else { x0 };
            let y = if y0 < y1 { rng.random_range(y0..y1) } else { y0 };
            // the margin is measured to the room's own cells, so L-shaped rooms work too
            if !self
                .plan
                .box_inside(self.room, [x - hx - m, y - hy - m], [x + hx + m, y + hy + m])
            {
                continue;
            }
            let p = self.candidate(spec, size, [x, y, 0.0], yaw, None);
            if self.acceptable(&p) {
                return Some(self.commit(p));
            }
        }
        None
    }

    /// Later attempts try smaller footprints, down to `1 - max` of the sampled width and depth.
    fn shrunk(mut size: [f32; 3], attempt: usize, tries: usize, max: f32) -> [f32; 3] {
        let s = 1.0 - max * attempt as f32 / (tries - 1) as f32;
        size[0] *= s;
        size[1] *= s;
        size
    }

    /// Try one pose relative to a parent; scale `size` by the parent where asked.
    fn place_at(&mut self, cat: &str, size: [f32; 3], base: [f32; 3], yaw: f32, parent: usize) -> Option<usize> {
        let spec = catalog::spec(cat).expect("programme categories are in the catalogue");
        let p = self.candidate(spec, size, base, yaw, Some(parent));
        self.acceptable(&p).then(|| self.commit(p))
    }

    /// Something on top of `parent`, centred, facing the same way, shrunk to fit.
    fn place_on_top(&mut self, cat: &str, parent: usize, rng: &mut Pcg64Mcg) -> Option<usize> {
        let spec = catalog::spec(cat).expect("catalogue category");
        let q = self.placed[parent].clone();
        let mut size = Self::sample_size(spec, rng);
        let s = ((q.size_m[0] - 0.06) / size[0])
            .min((q.size_m[1] - 0.06) / size[1])
            .min(1.0);
        if s < 0.5 {
            return None;
        }
        size = [size[0] * s, size[1] * s, size[2] * s.max(0.8)];
        let d = dir(q.yaw_rad);
        let left = [-d[1], d[0]];
        // lamps and vases sit off centre so they do not hide the whole top
        let off = if cat == "tv" || cat == "microwave" {
            0.0
        } else {
            rng.random_range(-0.3..0.3) * (q.size_m[1] - size[1])
        };
        let base = [
            q.base_m[0] + left[0] * off,
            q.base_m[1] + left[1] * off,
            q.hi[2] + 0.002,
        ];
        self.place_at(cat, size, base, q.yaw_rad, parent)
    }

    /// A wall feature right above `parent` (mirror above a sink).
    fn place_above(&mut self, cat: &str, parent: usize, rng: &mut Pcg64Mcg) -> Option<usize> {
        let spec = catalog::spec(cat).expect("catalogue category");
        let q = self.placed[parent].clone();
        let (ri, u) = q.run?;
        let run = self.runs[ri];
        let size = Self::sample_size(spec, rng);
        let z = spec.mount_z_m.0.max(q.hi[2] + 0.15);
        let across = run.line_m + run.normal * (self.half_t + 0.004 + 0.5 * size[0]);
        let base = if run.along_x { [u, across, z] } else { [across, u, z] };
        self.place_at(cat, size, base, q.yaw_rad, parent)
    }

    /// Chairs and the like beside / in front of / around a parent.
    // every arm reads "with probability p, add X", which match guards would obscure
    #[allow(clippy::collapsible_match)]
    fn companions(&mut self, k: usize, rng: &mut Pcg64Mcg, p_scale: f32) {
        let q = self.placed[k].clone();
        let d = dir(q.yaw_rad);
        let left = [-d[1], d[0]];
        let (qd, qw) = (q.size_m[0], q.size_m[1]);
        let at = |fwd: f32, side: f32| {
            [
                q.base_m[0] + d[0] * fwd + left[0] * side,
                q.base_m[1] + d[1] * fwd + left[1] * side,
                0.0,
            ]
        };
        let chance = |rng: &mut Pcg64Mcg, p: f32| rng.random_bool((p * p_scale).min(1.0) as f64);
        let size_of = |cat: &str, rng: &mut Pcg64Mcg| Self::sample_size(catalog::spec(cat).expect("catalogue"), rng);
        match q.spec.name {
            "sofa" | "armchair" => {
                if q.spec.name == "sofa" && chance(rng, 0.8) {
                    let mut s = size_of("coffee table", rng);
                    s[1] = s[1].min(0.7 * qw);
                    if let Some(t) =
                        self.place_at("coffee table", s, at(0.5 * qd + 0.42 + 0.5 * s[0], 0.0), q.yaw_rad, k)
                    {
                        if chance(rng, 0.3) {
                            self.place_on_top("vase", t, rng);
                        }
                    }
                }
                if chance(rng, 0.5) {
                    let s = size_of("side table", rng);
                    let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                    let pos = at(-0.5 * qd + 0.5 * s[0], side * (0.5 * qw + 0.05 + 0.5 * s[1]));
                    if let Some(t) = self.place_at("side table", s, pos, q.yaw_rad, k) {
                        let top = if rng.random_bool(0.5) { "lamp" } else { "vase" };
                        if chance(rng, 0.6) {
                            self.place_on_top(top, t, rng);
                        }
                    }
                }
            }
            "bed" => {
                for side in [1.0f32, -1.0] {
                    if chance(rng, 0.8) {
                        let s = size_of("nightstand", rng);
                        let pos = at(-0.5 * qd + 0.5 * s[0], side * (0.5 * qw + 0.05 + 0.5 * s[1]));
                        if let Some(t) = self.place_at("nightstand", s, pos, q.yaw_rad, k) {
                            if chance(rng, 0.6) {
                                self.place_on_top("lamp", t, rng);
                            }
                        }
                    }
                }
            }
            "dining table" => {
                // the table's long side is its width (local y)
                for (fwd_sign, along) in [(1.0f32, true), (-1.0, true), (0.0, false)] {
                    let s = size_of("chair", rng);
                    if along {
                        let n = ((qw / 0.6).floor() as usize).clamp(1, 3);
                        for i in 0..n {
                            if !chance(rng, 0.85) {
                                continue;
                            }
                            let side = -0.5 * qw + (i as f32 + 0.5) * qw / n as f32;
                            let pos = at(fwd_sign * (0.5 * qd + 0.06 + 0.5 * s[0]), side);
                            let yaw = q.yaw_rad + if fwd_sign > 0.0 { PI } else { 0.0 };
                            self.place_at("chair", s, pos, yaw, k);
                        }
                    } else {
                        for side in [1.0f32, -1.0] {
                            if chance(rng, 0.5) {
                                let pos = at(0.0, side * (0.5 * qw + 0.06 + 0.5 * s[0]));
                                let yaw = q.yaw_rad + if side > 0.0 { -FRAC_PI_2 } else { FRAC_PI_2 };
                                self.place_at("chair", s, pos, yaw, k);
                            }
                        }
                    }
                }
                if chance(rng, 0.5) {
                    self.place_on_top("vase", k, rng);
                }
            }
            "desk" => {
                if chance(rng, 0.9) {
                    let s = size_of("office chair", rng);
                    self.place_at(
                        "office chair",
                        s,
                        at(0.5 * qd + 0.02 + 0.5 * s[0], 0.0),
                        q.yaw_rad + PI,
                        k,
                    );
                }
                if chance(rng, 0.4) {
                    self.place_on_top("lamp", k, rng);
                }
            }
            "tv stand" => {
                if chance(rng, 0.95) {
                    self.place_on_top("tv", k, rng);
                }
            }
            "counter" => {
                if chance(rng, 0.4) {
                    self.place_on_top("microwave", k, rng);
                }
            }
            "dresser" => {
                if chance(rng, 0.3) {
                    self.place_on_top("vase", k, rng);
                }
                if chance(rng, 0.4) {
                    self.place_above("mirror", k, rng);
                }
            }
            "sink" if self.plan.kinds[self.room] == RoomKind::Bathroom => {
                if chance(rng, 0.8) {
                    self.place_above("mirror", k, rng);
                }
            }
            "side table" | "nightstand" => {
                if chance(rng, 0.5) {
                    self.place_on_top("lamp", k, rng);
                }
            }
            _ => {}
        }
    }

    /// Furnish the room after its programme, probabilities times `density`.
    pub fn furnish(&mut self, rng: &mut Pcg64Mcg, density: f32, windows: bool, has_dining_room: bool) {
        let kind = self.plan.kinds[self.room];
        let mut lines = program(kind, has_dining_room);
        // floor items first, rugs after them (they must not lie under anything), wall features last
        let rank = |cat: &str| match catalog::spec(cat).map(|s| s.mount) {
            Some(Mount::WallFeature) => 2,
            _ if cat == "rug" => 1,
            _ => 0,
        };
        lines.sort_by_key(|l| rank(l.0));
        let mut wet_done = false;
        for (cat, p, most) in lines {
            let spec = catalog::spec(cat).expect("programme categories are in the catalogue");
            if cat == "window" && !windows {
                continue;
            }
            for _ in 0..most {
                if !rng.random_bool((p * density).min(1.0) as f64) {
                    continue;
                }
                // a bathroom gets a bathtub or a shower, not both
                if (cat == "bathtub" || cat == "shower") && wet_done {
                    continue;
                }
                let k = match spec.mount {
                    Mount::Free => {
                        let margin = if cat == "dining table" {
                            0.45
                        } else if cat == "rug" {
                            0.15
                        } else {
                            0.3
                        };
                        self.place_free(spec, margin, rng)
                    }
                    Mount::OnTop => None,
                    _ => self.place_on_wall(spec, rng),
                };
                if let Some(k) = k {
                    if cat == "bathtub" || cat == "shower" {
                        wet_done = true;
                    }
                    self.companions(k, rng, density);
                }
            }
        }
    }
}

fn catalog_window() -> &'static str {
    crate::scene::category::WINDOW
}
