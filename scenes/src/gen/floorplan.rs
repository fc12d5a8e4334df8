//! [`Floorplan`]: a house footprint on a square grid, partitioned into rooms by constrained growth
//! (seed cells, rectangular growth, then L-shaped growth, then filling leftovers), in the manner of
//! ProcTHOR's floorplan stage (Lopes et al. 2010). Grid cell `(i, j)` covers
//! `[i, i + 1) x [j, j + 1)` cells of `cell_m` metres from the world origin.

use rand::seq::SliceRandom;
use rand::Rng;
use rand_pcg::Pcg64Mcg;

use crate::scene::{Rect, RoomKind};

const OUTSIDE: i16 = -2;
const FREE: i16 = -1;

/// Relative floor area of a room kind (1 unit is about 4.4 m²).
pub(crate) fn area_units(kind: RoomKind) -> f32 {
    match kind {
        RoomKind::LivingRoom => 3.6,
        RoomKind::Kitchen => 2.2,
        RoomKind::DiningRoom => 2.2,
        RoomKind::Bedroom => 2.6,
        RoomKind::Bathroom => 1.1,
        RoomKind::Office => 1.7,
        RoomKind::Hallway => 1.4,
        RoomKind::Laundry => 1.0,
        RoomKind::Other => 2.0,
    }
}

fn is_small(kind: RoomKind) -> bool {
    matches!(kind, RoomKind::Bathroom | RoomKind::Laundry)
}

/// The room programme of an `n`-room house: the public rooms first, then private ones.
pub(crate) fn pick_kinds(n: usize, rng: &mut Pcg64Mcg) -> Vec<RoomKind> {
    use RoomKind::*;
    let mut kinds = match n {
        1 => vec![LivingRoom],
        2 => vec![LivingRoom, if rng.random_bool(0.5) { Bedroom } else { Kitchen }],
        3 => {
            if rng.random_bool(0.5) {
                vec![LivingRoom, Kitchen, Bedroom]
            } else {
                vec![LivingRoom, Bedroom, Bathroom]
            }
        }
        _ => vec![LivingRoom, Kitchen, Bedroom, Bathroom],
    };
    // (kind, weight, most of that kind in a house)
    let pool = [
        (Bedroom, 3.0, 4),
        (DiningRoom, 2.0, 1),
        (Hallway, 2.0, 1),
        (Office, 1.5, 1),
        (Laundry, 1.2, 1),
        (Bathroom, 1.2, 2),
    ];
    while kinds.len() < n {
        let ok: Vec<_> = pool
            .iter()
            .filter(|(k, _, max)| kinds.iter().filter(|x| *x == k).count() < *max)
            .collect();
        if ok.is_empty() {
            kinds.push(Bedroom);
            continue;
        }
        let total: f32 = ok.iter().map(|p| p.1).sum();
        let mut t = rng.random_range(0.0..total);
        let mut pick = ok[ok.len() - 1].0;
        for p in &ok {
            if t < p.1 {
                pick = p.0;
                break;
            }
            t -= p.1;
        }
        kinds.push(pick);
    }
    kinds
}

/// A footprint grid partitioned into rooms.
#[derive(Clone, Debug)]
pub(crate) struct Floorplan {
    /// Cells along x.
    pub w: usize,
    /// Cells along y.
    pub h: usize,
    /// Cell size, metres.
    pub cell_m: f32,
    /// Room index per cell (`i + j * w`), or a negative value outside the house.
    labels: Vec<i16>,
    /// Room kinds, indexed by room.
    pub kinds: Vec<RoomKind>,
}

impl Floorplan {
    /// Room index of cell `(i, j)`, `None` outside the grid or the house.
    pub fn room_at(&self, i: isize, j: isize) -> Option<usize> {
        if i < 0 || j < 0 || i >= self.w as isize || j >= self.h as isize {
            return None;
        }
        let l = self.labels[i as usize + j as usize * self.w];
        (l >= 0).then_some(l as usize)
    }

    /// Whether the axis-aligned box `[min, max]` (metres) lies in cells of `room` only.
    pub fn box_inside(&self, room: usize, min: [f32; 2], max: [f32; 2]) -> bool {
        let c = self.cell_m;
        let i0 = (min[0] / c).floor() as isize;
        let j0 = (min[1] / c).floor() as isize;
        let i1 = ((max[0] - 1e-5) / c).floor() as isize;
        let j1 = ((max[1] - 1e-5) / c).floor() as isize;
        for j in j0..=j1 {
            for i in i0..=i1 {
                if self.room_at(i, j) != Some(room) {
                    return false;
                }
            }
        }
        true
    }

    /// Number of cells of each room.
    pub fn areas(&self) -> Vec<usize> {
        let mut a = vec![0; self.kinds.len()];
        for &l in &self.labels {
            if l >= 0 {
                a[l as usize] += 1;
            }
        }
        a
    }

    /// The room's cells as disjoint rectangles (row runs merged upwards), metres.
    pub fn room_rects(&self, room: usize) -> Vec<Rect> {
        // (i0, i1 exclusive, j0, j1 exclusive)
        let mut open: Vec<(usize, usize, usize, usize)> = Vec::new();
        let mut done = Vec::new();
        for j in 0..self.h {
            let mut runs = Vec::new();
            let mut i = 0;
            while i < self.w {
                if self.room_at(i as isize, j as isize) == Some(room) {
                    let s = i;
                    while i < self.w && self.room_at(i as isize, j as isize) == Some(room) {
                        i += 1;
                    }
                    runs.push((s, i));
                } else {
                    i += 1;
                }
            }
            let mut next = Vec::new();
            for (a, b) in runs {
                if let Some(k) = open.iter().position(|r| r.0 == a && r.1 == b && r.3 == j) {
                    let mut r = open.swap_remove(k);
                    r.3 = j + 1;
                    next.push(r);
                } else {
                    next.push((a, b, j, j + 1));
                }
            }
            done.append(&mut open);
            open = next;
        }
        done.append(&mut open);
        done.sort_by_key(|r| (r.2, r.0));
        let c = self.cell_m;
        done.iter()
            .map(|&(i0, i1, j0, j1)| Rect::new([i0 as f32 * c, j0 as f32 * c], [i1 as f32 * c, j1 as f32 * c]))
            .collect()
    }

    /// Grow a floor plan for these room kinds; `Err` says why a candidate was rejected.
    pub fn grow(kinds: Vec<RoomKind>, cell_m: f32, rng: &mut Pcg64Mcg) -> Result<Floorplan, String> {
        let n = kinds.len();
        let units: Vec<f32> = kinds.iter().map(|k| area_units(*k)).collect();
        let total_units: f32 = units.iter().sum();
        let cells_needed = total_units * 4.4 / (cell_m * cell_m);
        let area = cells_needed * rng.random_range(1.0..1.12) / 0.9;
        let aspect = rng.random_range(1.0f32..1.6);
        let mut w = ((area * aspect).sqrt().round() as usize).max(3);
        let mut h = ((area / w as f32).round() as usize).max(2);
        if rng.random_bool(0.5) {
            std::mem::swap(&mut w, &mut h);
        }
        let mut labels = vec![FREE; w * h];
        // corner cuts, at most a quarter of the rectangle in total
        let n_cuts = rng.random_range(0..=(n / 2).min(3));
        let mut corners = [0usize, 1, 2, 3];
        corners.shuffle(rng);
        let mut cut = 0;
        for &corner in corners.iter().take(n_cuts) {
            let cw = rng.random_range(1..=(w / 3).max(1));
            let ch = rng.random_range(1..=(h / 3).max(1));
            if (cut + cw * ch) * 4 > w * h || cw >= w || ch >= h {
                continue;
            }
            cut += cw * ch;
            for dj in 0..ch {
                for di in 0..cw {
                    let i = if corner & 1 == 0 { di } else { w - 1 - di };
                    let j = if corner & 2 == 0 { dj } else { h - 1 - dj };
                    labels[i + j * w] = OUTSIDE;
                }
            }
        }
        let footprint = labels.iter().filter(|l| **l == FREE).count();
        if footprint < n * 3 {
            return Err(format!("footprint of {footprint} cells is too small for {n} rooms"));
        }
        let target: Vec<f32> = units.iter().map(|u| u / total_units * footprint as f32).collect();
        let mut plan = Floorplan {
            w,
            h,
            cell_m,
            labels,
            kinds,
        };
        let mut bbox = vec![(0isize, 0isize, 0isize, 0isize); n];
        let mut area = vec![0usize; n];
        // seeds, the largest rooms first, each far from the others
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|a, b| target[*b].total_cmp(&target[*a]));
        let free_cells: Vec<usize> = (0..w * h).filter(|k| plan.labels[*k] == FREE).collect();
        let mut seeds: Vec<(isize, isize)> = Vec::new();
        for &r in &order {
            let mut best = None;
            let mut best_score = f32::MIN;
            for _ in 0..16 {
                let k = free_cells[rng.random_range(0..free_cells.len())];
                if plan.labels[k] != FREE {
                    continue;
                }
                let (i, j) = ((k % w) as isize, (k / w) as isize);
                let d = seeds
                    .iter()
                    .map(|s| (s.0 - i).abs().max((s.1 - j).abs()))
                    .min()
                    .unwrap_or(100) as f32;
                let score = d + rng.random_range(0.0..0.5);
                if score > best_score {
                    best_score = score;
                    best = Some((i, j));
                }
            }
            let (i, j) = best.ok_or("no free cell for a room seed")?;
            plan.labels[i as usize + j as usize * w] = r as i16;
            seeds.push((i, j));
            bbox[r] = (i, j, i, j);
            area[r] = 1;
        }
        // 1. rectangular growth up to the target area
        let dirs = [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)];
        let mut stuck = vec![false; n];
        // round robin, so small rooms get compact before big ones surround them
        let mut queue: Vec<usize> = Vec::new();
        loop {
            if queue.is_empty() {
                queue = (0..n)
                    .filter(|r| !stuck[*r] && (area[*r] as f32) < target[*r])
                    .collect();
                if queue.is_empty() {
                    break;
                }
                queue.shuffle(rng);
            }
            let r = queue.pop().expect("non-empty");
            let mut ds = dirs;
            ds.shuffle(rng);
            // grow the short side first so rooms stay compact
            let b = bbox[r];
            let (bw, bh) = (b.2 - b.0, b.3 - b.1);
            ds.sort_by_key(|d| if (d.0 != 0) == (bw <= bh) { 0 } else { 1 });
            let mut grew = false;
            for d in ds {
                let strip = plan.rect_strip(bbox[r], d);
                let aspect_max = if plan.kinds[r] == RoomKind::Hallway { 6 } else { 2 };
                let nb = extend(bbox[r], d);
                let (bw, bh) = (nb.2 - nb.0 + 1, nb.3 - nb.1 + 1);
                if bw.max(bh) > aspect_max * bw.min(bh) + 1 {
                    continue;
                }
                if strip.iter().all(|&(i, j)| plan.is_free(i, j)) {
                    for &(i, j) in &strip {
                        plan.labels[i as usize + j as usize * w] = r as i16;
                    }
                    area[r] += strip.len();
                    bbox[r] = nb;
                    grew = true;
                    break;
                }
            }
            if !grew {
                stuck[r] = true;
            }
        }
        // 2. L-shaped growth: the longest run of free cells along one side
        let mut stuck = vec![false; n];
        loop {
            let cands: Vec<usize> = (0..n)
                .filter(|r| !stuck[*r] && (!is_small(plan.kinds[*r]) || (area[*r] as f32) < 1.5 * target[*r]))
                .collect();
            if cands.is_empty() {
                break;
            }
            let r = weighted(rng, &cands, |r| target[r]);
            let mut ds = dirs;
            ds.shuffle(rng);
            let mut grew = false;
            for d in ds {
                let run = plan.l_run(r, bbox[r], d);
                if !run.is_empty() {
                    for &(i, j) in &run {
                        plan.labels[i as usize + j as usize * w] = r as i16;
                        let b = &mut bbox[r];
                        *b = (b.0.min(i), b.1.min(j), b.2.max(i), b.3.max(j));
                    }
                    area[r] += run.len();
                    grew = true;
                    break;
                }
            }
            if !grew {
                stuck[r] = true;
            }
        }
        // 3. leftovers join a neighbouring room (never a bathroom or laundry if avoidable)
        loop {
            let mut changed = false;
            let mut left = false;
            for k in 0..w * h {
                if plan.labels[k] != FREE {
                    continue;
                }
                left = true;
                let (i, j) = ((k % w) as isize, (k / w) as isize);
                let mut best: Option<usize> = None;
                for d in dirs {
                    if let Some(r) = plan.room_at(i + d.0, j + d.1) {
                        let better = match best {
                            None => true,
                            Some(b) => is_small(plan.kinds[b]) && !is_small(plan.kinds[r]),
                        };
                        if better {
                            best = Some(r);
                        }
                    }
                }
                if let Some(r) = best {
                    plan.labels[k] = r as i16;
                    changed = true;
                }
            }
            if !left {
                break;
            }
            if !changed {
                return Err("unreachable leftover cells".into());
            }
        }
        // every room must be usable
        let areas = plan.areas();
        for (r, &a) in areas.iter().enumerate() {
            if a < 3 {
                return Err(format!("room {r} has only {a} cells"));
            }
            if plan.kinds[r] != RoomKind::Hallway && !plan.has_2x2(r) {
                return Err(format!("room {r} has no 2x2 block"));
            }
        }
        Ok(plan)
    }

    fn is_free(&self, i: isize, j: isize) -> bool {
        i >= 0
            && j >= 0
            && i < self.w as isize
            && j < self.h as isize
            && self.labels[i as usize + j as usize * self.w] == FREE
    }

    fn has_2x2(&self, r: usize) -> bool {
        let r = Some(r);
        (0..self.h as isize - 1).any(|j| {
            (0..self.w as isize - 1).any(|i| {
                self.room_at(i, j) == r
                    && self.room_at(i + 1, j) == r
                    && self.room_at(i, j + 1) == r
                    && self.room_at(i + 1, j + 1) == r
            })
        })
    }

    /// Cells just outside side `d` of the bounding box.
    fn rect_strip(&self, b: (isize, isize, isize, isize), d: (isize, isize)) -> Vec<(isize, isize)> {
        match d {
            (1, 0) => (b.1..=b.3).map(|j| (b.2 + 1, j)).collect(),
            (-1, 0) => (b.1..=b.3).map(|j| (b.0 - 1, j)).collect(),
            (0, 1) => (b.0..=b.2).map(|i| (i, b.3 + 1)).collect(),
            _ => (b.0..=b.2).map(|i| (i, b.1 - 1)).collect(),
        }
    }

    /// The longest contiguous run of free cells beyond side `d` next to the room's own cells.
    fn l_run(&self, r: usize, b: (isize, isize, isize, isize), d: (isize, isize)) -> Vec<(isize, isize)> {
        let line: Vec<((isize, isize), (isize, isize))> = match d {
            (1, 0) => (b.1..=b.3).map(|j| ((b.2, j), (b.2 + 1, j))).collect(),
            (-1, 0) => (b.1..=b.3).map(|j| ((b.0, j), (b.0 - 1, j))).collect(),
            (0, 1) => (b.0..=b.2).map(|i| ((i, b.3), (i, b.3 + 1))).collect(),
            _ => (b.0..=b.2).map(|i| ((i, b.1), (i, b.1 - 1))).collect(),
        };
        let mut best: Vec<(isize, isize)> = Vec::new();
        let mut cur: Vec<(isize, isize)> = Vec::new();
        for (inside, out) in line {
            if self.room_at(inside.0, inside.1) == Some(r) && self.is_free(out.0, out.1) {
                cur.push(out);
            } else {
                if cur.len() > best.len() {
                    best = std::mem::take(&mut cur);
                }
                cur.clear();
            }
        }
        if cur.len() > best.len() {
            best = cur;
        }
        best
    }
}

fn extend(b: (isize, isize, isize, isize), d: (isize, isize)) -> (isize, isize, isize, isize) {
    match d {
        (1, 0) => (b.0, b.1, b.2 + 1, b.3),
        (-1, 0) => (b.0 - 1, b.1, b.2, b.3),
        (0, 1) => (b.0, b.1, b.2, b.3 + 1),
        _ => (b.0, b.1 - 1, b.2, b.3),
    }
}

/// Pick one of `items` with probability proportional to `weight` (all weights > 0).
pub(crate) fn weighted<T: Copy>(rng: &mut Pcg64Mcg, items: &[T], weight: impl Fn(T) -> f32) -> T {
    let total: f32 = items.iter().map(|x| weight(*x).max(1e-6)).sum();
    let mut t = rng.random_range(0.0..total);
    for &x in items {
        let wt = weight(x).max(1e-6);
        if t < wt {
            return x;
        }
        t -= wt;
    }
    items[items.len() - 1]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn rects_tile_each_room_exactly() {
        let mut ok = 0;
        for seed in 0..40u64 {
            let mut rng = Pcg64Mcg::seed_from_u64(seed);
            let kinds = pick_kinds(3 + (seed as usize % 7), &mut rng);
            let Ok(plan) = Floorplan::grow(kinds, 1.1, &mut rng) else {
                continue;
            };
            ok += 1;
            let areas = plan.areas();
            for (r, &a) in areas.iter().enumerate() {
                let rects = plan.room_rects(r);
                let sum: f32 = rects.iter().map(|x| x.area_m2()).sum();
                assert!((sum - a as f32 * 1.21).abs() < 1e-3, "room {r}: {sum} vs {a} cells");
                // every cell centre of the room lies in exactly one rect, others in none
                for j in 0..plan.h {
                    for i in 0..plan.w {
                        let p = [(i as f32 + 0.5) * 1.1, (j as f32 + 0.5) * 1.1];
                        let hits = rects.iter().filter(|x| x.contains(p)).count();
                        let mine = plan.room_at(i as isize, j as isize) == Some(r);
                        assert_eq!(hits, mine as usize);
                    }
                }
            }
        }
        assert!(ok > 20, "only {ok} of 40 plans grew");
    }
}
