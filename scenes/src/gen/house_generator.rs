//! [`HouseGenerator`]: a seed in, a furnished, connected [`Scene`] out.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::floorplan::{pick_kinds, Floorplan};
use super::furnisher::{Aabb2, Furnisher, Run};
use super::house_spec::HouseSpec;
use super::stair_hall::StairHall;
use crate::error::{Result, SceneError};
use crate::scene::{
    category, Door, Material, Object, Part, Pattern, Rect, Room, RoomKind, Scene, Shape, Storey, WallAxis,
};

/// Generates houses from a validated [`HouseSpec`]; cheap to clone and share across threads.
///
/// ```
/// use gvln_scenes::{HouseGenerator, HouseSpec};
/// let gen = HouseGenerator::new(HouseSpec::default()).unwrap();
/// let house = gen.generate(7).unwrap();
/// assert!(house.rooms.len() >= 3 && house.rooms.len() <= 9);
/// assert_eq!(house, gen.generate(7).unwrap());
/// ```
#[derive(Clone, Debug)]
pub struct HouseGenerator {
    spec: HouseSpec,
}

/// A maximal stretch of grid edges on one line between the same two rooms (`None` = outside).
#[derive(Clone, Copy, Debug)]
struct Seg {
    along_x: bool,
    line: usize,
    s: usize,
    e: usize,
    a: Option<usize>,
    b: Option<usize>,
}

/// A door as planned: segment, opening `[u0, u1]` along the line, open plan or not.
#[derive(Clone, Copy, Debug)]
struct Opening {
    seg: usize,
    u0: f32,
    u1: f32,
    open_plan: bool,
}

const PAINT: [[u8; 3]; 8] = [
    [236, 230, 215],
    [214, 224, 230],
    [225, 215, 190],
    [200, 215, 195],
    [240, 240, 236],
    [230, 205, 195],
    [190, 200, 215],
    [215, 205, 225],
];
const EXTERIOR: [u8; 3] = [205, 200, 190];

fn is_public(k: RoomKind) -> bool {
    matches!(
        k,
        RoomKind::LivingRoom | RoomKind::Kitchen | RoomKind::DiningRoom | RoomKind::Hallway
    )
}

fn is_open_plan_kind(k: RoomKind) -> bool {
    matches!(k, RoomKind::LivingRoom | RoomKind::Kitchen | RoomKind::DiningRoom)
}

/// A 64-bit mix (splitmix64) to derive independent sub-seeds from `(seed, attempt)`.
fn mix(seed: u64, k: u64) -> u64 {
    let mut z = seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn find(p: &mut [usize], x: usize) -> usize {
    let mut r = x;
    while p[r] != r {
        r = p[r];
    }
    p[x] = r;
    r
}

impl HouseGenerator {
    /// A generator for `spec`; fails with [`SceneError::Spec`] naming the bad field.
    pub fn new(spec: HouseSpec) -> Result<Self> {
        spec.validate()?;
        Ok(HouseGenerator { spec })
    }

    /// The specification.
    pub fn spec(&self) -> &HouseSpec {
        &self.spec
    }

    /// The house for `seed`: same spec and seed, same scene, bit for bit. Candidates that break a
    /// rule (a room too small, rooms that cannot all be joined by doors) are retried with derived
    /// sub-seeds; after `max_attempts` the result is [`SceneError::Generation`].
    pub fn generate(&self, seed: u64) -> Result<Scene> {
        let mut reason = String::new();
        for attempt in 0..self.spec.max_attempts as u64 {
            let mut rng = Pcg64Mcg::seed_from_u64(mix(seed, attempt));
            match self.attempt(seed, &mut rng) {
                Ok(s) => return Ok(s),
                Err(e) => reason = e,
            }
        }
        Err(SceneError::Generation { seed, reason })
    }

    fn attempt(&self, seed: u64, rng: &mut Pcg64Mcg) -> std::result::Result<Scene, String> {
        let sp = &self.spec;
        let n = rng.random_range(sp.min_rooms..=sp.max_rooms);
        let kinds = pick_kinds(n, rng);
        let cell = if sp.cell_m.1 > sp.cell_m.0 {
            rng.random_range(sp.cell_m.0..sp.cell_m.1)
        } else {
            sp.cell_m.0
        };
        let plan = Floorplan::grow(kinds, cell, rng)?;
        let t = sp.wall_thickness_m;
        let ht = 0.5 * t;
        let (w, h) = (plan.w, plan.h);

        // boundary segments, line by line
        let mut segs: Vec<Seg> = Vec::new();
        for along_x in [true, false] {
            let (lines, len) = if along_x { (h + 1, w) } else { (w + 1, h) };
            for line in 0..lines {
                let pair = |k: usize| {
                    let (l, k) = (line as isize, k as isize);
                    if along_x {
                        (plan.room_at(k, l - 1), plan.room_at(k, l))
                    } else {
                        (plan.room_at(l - 1, k), plan.room_at(l, k))
                    }
                };
                let mut k = 0;
                while k < len {
                    let (a, b) = pair(k);
                    if a == b {
                        k += 1;
                        continue;
                    }
                    let s = k;
                    while k < len && pair(k) == (a, b) {
                        k += 1;
                    }
                    segs.push(Seg {
                        along_x,
                        line,
                        s,
                        e: k,
                        a,
                        b,
                    });
                }
            }
        }

        // door graph: a spanning tree preferring private-to-public and public-to-public links
        let margin = ht + 0.1;
        let min_len = sp.door_width_m.0 + 2.0 * margin;
        let mut best: std::collections::BTreeMap<(usize, usize), usize> = Default::default();
        for (k, s) in segs.iter().enumerate() {
            if let (Some(a), Some(b)) = (s.a, s.b) {
                let len = (s.e - s.s) as f32 * cell;
                if len + 1e-4 < min_len {
                    continue;
                }
                let key = (a.min(b), a.max(b));
                let better = best.get(&key).is_none_or(|&o| segs[o].e - segs[o].s < s.e - s.s);
                if better {
                    best.insert(key, k);
                }
            }
        }
        let mut edges: Vec<(f32, (usize, usize), usize)> = best
            .iter()
            .map(|(&(a, b), &k)| {
                let (ka, kb) = (plan.kinds[a], plan.kinds[b]);
                let base = match (is_public(ka), is_public(kb)) {
                    (true, true) => 1.5,
                    (false, false) => 5.0,
                    _ => 1.0,
                };
                let hall = if ka == RoomKind::Hallway || kb == RoomKind::Hallway {
                    -0.4
                } else {
                    0.0
                };
                (base + hall + rng.random_range(0.0..0.8), (a, b), k)
            })
            .collect();
        edges.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut uf: Vec<usize> = (0..n).collect();
        let mut chosen: Vec<((usize, usize), usize)> = Vec::new();
        let mut spare = Vec::new();
        for &(_, (a, b), k) in &edges {
            let (ra, rb) = (find(&mut uf, a), find(&mut uf, b));
            if ra != rb {
                uf[ra] = rb;
                chosen.push(((a, b), k));
            } else {
                spare.push(((a, b), k));
            }
        }
        if chosen.len() + 1 != n {
            return Err(format!("{n} rooms cannot all be joined by doors"));
        }
        // a few loops between public rooms
        for ((a, b), k) in spare {
            if is_public(plan.kinds[a]) && is_public(plan.kinds[b]) && rng.random_bool(0.4) {
                chosen.push(((a, b), k));
            }
        }
        chosen.sort_by_key(|c| c.1);

        let mut openings: Vec<Opening> = Vec::new();
        let mut doors: Vec<Door> = Vec::new();
        for &((a, b), k) in &chosen {
            let s = segs[k];
            let (s0, s1) = (s.s as f32 * cell, s.e as f32 * cell);
            let open_plan = is_open_plan_kind(plan.kinds[a])
                && is_open_plan_kind(plan.kinds[b])
                && rng.random_bool(sp.open_plan_prob as f64);
            let (u0, u1) = if open_plan {
                (s0, s1)
            } else {
                let wmax = sp.door_width_m.1.min(s1 - s0 - 2.0 * margin);
                let dw = if wmax > sp.door_width_m.0 {
                    rng.random_range(sp.door_width_m.0..wmax)
                } else {
                    sp.door_width_m.0
                };
                let lo = s0 + margin + 0.5 * dw;
                let hi = s1 - margin - 0.5 * dw;
                let c = if hi > lo {
                    rng.random_range(lo..hi)
                } else {
                    0.5 * (s0 + s1)
                };
                (c - 0.5 * dw, c + 0.5 * dw)
            };
            let line_m = s.line as f32 * cell;
            let u = 0.5 * (u0 + u1);
            doors.push(Door {
                id: doors.len() as u32,
                rooms: [s.a.map(|r| r as u32), s.b.map(|r| r as u32)],
                center_m: if s.along_x { [u, line_m] } else { [line_m, u] },
                width_m: u1 - u0,
                axis: if s.along_x { WallAxis::X } else { WallAxis::Y },
                open_plan,
                storey: 0,
            });
            openings.push(Opening {
                seg: k,
                u0,
                u1,
                open_plan,
            });
        }

        // two storeys: a stair hall against the south wall, entered by one more door
        let hall = if sp.storeys == 2 {
            let south: Vec<(usize, f32, f32)> = segs
                .iter()
                .enumerate()
                .filter(|(_, s)| s.along_x && s.line == 0 && s.a.is_none() && s.b.is_some())
                .map(|(k, s)| (k, s.s as f32 * cell, s.e as f32 * cell))
                .collect();
            let hall = StairHall::plan(&south, sp.wall_height_m, t, sp.door_width_m.0, rng)?;
            let (k, u0, u1) = hall.door;
            doors.push(Door {
                id: doors.len() as u32,
                rooms: [Some(n as u32), segs[k].b.map(|r| r as u32)],
                center_m: [0.5 * (u0 + u1), 0.0],
                width_m: u1 - u0,
                axis: WallAxis::X,
                open_plan: false,
                storey: 0,
            });
            openings.push(Opening {
                seg: k,
                u0,
                u1,
                open_plan: false,
            });
            Some(hall)
        } else {
            None
        };
        // room ids: ground rooms 0..n, then (two storeys) the stair hall n, the upper rooms
        // n+1..=2n over the ground rooms, the upper landing 2n+1
        let up = |r: usize| (n + 1 + r) as u32;
        let mut scene = Scene::empty(
            format!("house-{seed}"),
            Rect::new([-ht, -ht], [w as f32 * cell + ht, h as f32 * cell + ht]),
            sp.wall_height_m,
        );
        scene.seed = Some(seed);
        scene.doors = doors;
        let mut counts = std::collections::HashMap::new();
        for (r, kind) in plan.kinds.iter().enumerate() {
            let c = counts.entry(*kind).or_insert(0);
            *c += 1;
            let name = if *c == 1 {
                kind.noun().to_string()
            } else {
                format!("{} {}", kind.noun(), c)
            };
            scene.rooms.push(Room {
                id: r as u32,
                kind: *kind,
                name,
                rects: plan.room_rects(r),
                storey: 0,
            });
        }
        let paint: Vec<[u8; 3]> = (0..n).map(|_| PAINT[rng.random_range(0..PAINT.len())]).collect();
        let mut upper_kinds = Vec::new();
        let mut paint_up = Vec::new();
        let mut hall_paint = EXTERIOR;
        if let Some(hall) = &hall {
            let door_room = segs[hall.door.0].b;
            upper_kinds = (0..n)
                .map(|r| {
                    if Some(r) == door_room {
                        RoomKind::Hallway
                    } else {
                        [
                            RoomKind::Bedroom,
                            RoomKind::Bedroom,
                            RoomKind::Bathroom,
                            RoomKind::Office,
                        ][rng.random_range(0..4)]
                    }
                })
                .collect();
            let mut name = |kind: RoomKind| {
                let c = counts.entry(kind).or_insert(0);
                *c += 1;
                if *c == 1 {
                    kind.noun().to_string()
                } else {
                    format!("{} {}", kind.noun(), c)
                }
            };
            scene.rooms.push(Room {
                id: n as u32,
                kind: RoomKind::Hallway,
                name: "stair hall".into(),
                rects: vec![hall.rect()],
                storey: 0,
            });
            for (r, kind) in upper_kinds.iter().enumerate() {
                let name = name(*kind);
                scene.rooms.push(Room {
                    id: up(r),
                    kind: *kind,
                    name,
                    rects: plan.room_rects(r),
                    storey: 1,
                });
            }
            scene.rooms.push(Room {
                id: up(n),
                kind: RoomKind::Hallway,
                name: "upstairs landing".into(),
                rects: vec![hall.rect()],
                storey: 1,
            });
            // the same door graph upstairs, plus the stair hall's door on both storeys
            let ground: Vec<Door> = scene.doors.clone();
            for d in ground {
                let lift = |r: Option<u32>| r.map(|r| if r == n as u32 { up(n) } else { up(r as usize) });
                scene.doors.push(Door {
                    id: scene.doors.len() as u32,
                    rooms: [lift(d.rooms[0]), lift(d.rooms[1])],
                    storey: 1,
                    ..d
                });
            }
            paint_up = (0..n).map(|_| PAINT[rng.random_range(0..PAINT.len())]).collect();
            hall_paint = PAINT[rng.random_range(0..PAINT.len())];
            scene.storeys = vec![Storey { floor_z_m: 0.0 }, Storey { floor_z_m: hall.z1 }];
            scene.stairs = vec![hall.stairs.clone()];
            scene.bounds_m.min_m[1] = -hall.depth - ht;
        }

        // floors and ceilings
        // instance ids are 1.. in push order: structure first, then furniture
        let push = |scene: &mut Scene,
                    cat: &str,
                    room: Option<u32>,
                    pos: [f32; 3],
                    yaw: f32,
                    collides: bool,
                    parts: Vec<Part>| {
            let id = (scene.objects.len() + 1) as u16;
            scene.objects.push(Object {
                id,
                category: cat.to_string(),
                room,
                position_m: pos,
                yaw_rad: yaw,
                collides,
                parts,
            });
        };
        let slab = |r: &Rect, z: f32, m: Material| Part {
            shape: Shape::Box {
                half_extents_m: [0.5 * r.width_m(), 0.5 * r.depth_m(), 0.025],
            },
            center_m: [r.center_m()[0], r.center_m()[1], z],
            yaw_rad: 0.0,
            material: m,
        };
        for (r, room) in scene.rooms.clone().iter().enumerate().take(n) {
            let floor = floor_material(room.kind, rng);
            let c = room.rects[0].center_m();
            let parts = room.rects.iter().map(|x| slab(x, -0.025, floor)).collect();
            push(
                &mut scene,
                category::FLOOR,
                Some(r as u32),
                [c[0], c[1], 0.0],
                0.0,
                false,
                parts,
            );
            let ceil = Material::new([245, 245, 242], Pattern::Plain);
            let parts = room
                .rects
                .iter()
                .map(|x| slab(x, sp.wall_height_m + 0.025, ceil))
                .collect();
            push(
                &mut scene,
                category::CEILING,
                Some(r as u32),
                [c[0], c[1], sp.wall_height_m],
                0.0,
                false,
                parts,
            );
        }

        let wh = sp.wall_height_m;
        let dh = sp.door_height_m;
        if let Some(hall) = &hall {
            let ceil = Material::new([245, 245, 242], Pattern::Plain);
            let z1 = hall.z1;
            let hall_floor = Material::new([150, 150, 148], Pattern::Noise);
            let hr = hall.rect();
            push(
                &mut scene,
                category::FLOOR,
                Some(n as u32),
                [hr.center_m()[0], hr.center_m()[1], 0.0],
                0.0,
                false,
                vec![slab(&hr, -0.025, hall_floor)],
            );
            for (r, kind) in upper_kinds.iter().enumerate() {
                let floor = floor_material(*kind, rng);
                let rects = plan.room_rects(r);
                let c = rects[0].center_m();
                let parts = rects.iter().map(|x| slab(x, z1 - 0.025, floor)).collect();
                push(
                    &mut scene,
                    category::FLOOR,
                    Some(up(r)),
                    [c[0], c[1], z1],
                    0.0,
                    false,
                    parts,
                );
                let parts = rects.iter().map(|x| slab(x, z1 + wh + 0.025, ceil)).collect();
                push(
                    &mut scene,
                    category::CEILING,
                    Some(up(r)),
                    [c[0], c[1], z1 + wh],
                    0.0,
                    false,
                    parts,
                );
            }
            let parts = hall
                .upper_floor()
                .iter()
                .map(|x| slab(x, z1 - 0.025, hall_floor))
                .collect();
            push(
                &mut scene,
                category::FLOOR,
                Some(up(n)),
                [hr.center_m()[0], hr.center_m()[1], z1],
                0.0,
                false,
                parts,
            );
            push(
                &mut scene,
                category::CEILING,
                Some(up(n)),
                [hr.center_m()[0], hr.center_m()[1], z1 + wh],
                0.0,
                false,
                vec![slab(&hr, z1 + wh + 0.025, ceil)],
            );
        }

        // walls: one object per maximal straight run; two half-thickness leaves coloured per side
        // (a second storey repeats them from the ground walls' top to its ceiling)
        let is_open = |k: usize| openings.iter().any(|o| o.seg == k && o.open_plan);
        // (object z, leaf bottom, leaf top, lintel bottom, room paints) per storey
        let levels: Vec<WallLevel> = match &hall {
            None => vec![(0.0, 0.0, wh, dh, &paint[..])],
            Some(hall) => vec![
                (0.0, 0.0, wh, dh, &paint[..]),
                (hall.z1, wh, hall.z1 + wh, hall.z1 + dh, &paint_up[..]),
            ],
        };
        for &(zpos, zb, zt, zl, pal) in &levels {
            let mut k = 0;
            while k < segs.len() {
                if is_open(k) {
                    k += 1;
                    continue;
                }
                let mut e = k + 1;
                while e < segs.len()
                    && !is_open(e)
                    && segs[e].along_x == segs[k].along_x
                    && segs[e].line == segs[k].line
                    && segs[e].s == segs[e - 1].e
                {
                    e += 1;
                }
                let mut parts = Vec::new();
                let s0 = segs[k];
                let line_m = s0.line as f32 * cell;
                let mut leaf = |u0: f32, u1: f32, z0: f32, z1: f32, side: f32, rgb: [u8; 3]| {
                    if u1 - u0 < 1e-4 {
                        return;
                    }
                    let across = line_m + side * 0.5 * ht;
                    let (cx, cy, hx, hy) = if s0.along_x {
                        (0.5 * (u0 + u1), across, 0.5 * (u1 - u0), 0.5 * ht)
                    } else {
                        (across, 0.5 * (u0 + u1), 0.5 * ht, 0.5 * (u1 - u0))
                    };
                    parts.push(Part {
                        shape: Shape::Box {
                            half_extents_m: [hx, hy, 0.5 * (z1 - z0)],
                        },
                        center_m: [cx, cy, 0.5 * (z0 + z1)],
                        yaw_rad: 0.0,
                        material: Material::new(rgb, Pattern::Paint),
                    });
                };
                for (si, seg) in segs.iter().enumerate().take(e).skip(k) {
                    let mut a = seg.s as f32 * cell;
                    let mut b = seg.e as f32 * cell;
                    if si == k {
                        a -= ht;
                    }
                    if si == e - 1 {
                        b += ht;
                    }
                    let mut gaps: Vec<(f32, f32)> =
                        openings.iter().filter(|o| o.seg == si).map(|o| (o.u0, o.u1)).collect();
                    gaps.sort_by(|x, y| x.0.total_cmp(&y.0));
                    for (side, room) in [(-1.0f32, seg.a), (1.0, seg.b)] {
                        let rgb = room.map_or(EXTERIOR, |r| pal[r]);
                        let mut u = a;
                        for &(g0, g1) in &gaps {
                            leaf(u, g0, zb, zt, side, rgb);
                            leaf(g0, g1, zl, zt, side, rgb);
                            u = g1;
                        }
                        leaf(u, b, zb, zt, side, rgb);
                    }
                }
                let (a, b) = (segs[k].s as f32 * cell, segs[e - 1].e as f32 * cell);
                let mid = 0.5 * (a + b);
                let pos = if s0.along_x {
                    [mid, line_m, zpos]
                } else {
                    [line_m, mid, zpos]
                };
                push(&mut scene, category::WALL, None, pos, 0.0, true, parts);
                k = e;
            }
        }
        if let Some(hall) = &hall {
            let hall_mat = Material::new(hall_paint, Pattern::Paint);
            let boxed = |p: &super::stair_hall::Slab, m: Material| Part {
                shape: Shape::Box {
                    half_extents_m: [0.5 * p.rect.width_m(), 0.5 * p.rect.depth_m(), 0.5 * (p.z1 - p.z0)],
                },
                center_m: [p.rect.center_m()[0], p.rect.center_m()[1], 0.5 * (p.z0 + p.z1)],
                yaw_rad: 0.0,
                material: m,
            };
            let hr = hall.rect().center_m();
            let tread = Material::new([170, 130, 90], Pattern::Planks);
            let parts = hall.stair_blocks().iter().map(|b| boxed(b, tread)).collect();
            let foot = hall.stairs.flights[0].foot_m;
            push(&mut scene, category::STAIRS, Some(n as u32), foot, 0.0, false, parts);
            let parts = hall.outer_walls(t, wh).iter().map(|b| boxed(b, hall_mat)).collect();
            push(&mut scene, category::WALL, None, [hr[0], hr[1], 0.0], 0.0, true, parts);
            let rail = Material::new([90, 70, 55], Pattern::Plain);
            for (piece, is_rail) in hall.dividers(t) {
                let c = piece.rect.center_m();
                if is_rail {
                    let part = boxed(&piece, rail);
                    push(
                        &mut scene,
                        category::RAILING,
                        Some(up(n)),
                        [c[0], c[1], piece.z0],
                        0.0,
                        true,
                        vec![part],
                    );
                } else {
                    let part = boxed(&piece, hall_mat);
                    push(
                        &mut scene,
                        category::WALL,
                        None,
                        [c[0], c[1], 0.0],
                        0.0,
                        true,
                        vec![part],
                    );
                }
            }
        }

        // door clearance zones (whole house) and, per room, the points in front of its doors
        let zones: Vec<Aabb2> = scene
            .doors
            .iter()
            .map(|d| {
                let (along, across) = (0.5 * d.width_m + 0.1, ht + 0.9);
                let (ex, ey) = if d.axis == WallAxis::X {
                    (along, across)
                } else {
                    (across, along)
                };
                (
                    [d.center_m[0] - ex, d.center_m[1] - ey],
                    [d.center_m[0] + ex, d.center_m[1] + ey],
                )
            })
            .collect();
        let has_dining = plan.kinds.contains(&RoomKind::DiningRoom);
        for r in 0..n {
            let pts = door_clear_points(scene.doors.iter(), r as u32, ht);
            let runs = room_runs(&plan, &segs, &openings, r);
            let mut f = Furnisher::new(&plan, r, runs, t, wh, &zones, &pts);
            f.furnish(rng, sp.furniture_density, sp.windows, has_dining);
            for p in f.placed {
                let variant = rng.random::<u64>();
                let parts = p.spec.build(p.size_m, p.base_m, p.yaw_rad, variant);
                if scene.objects.len() + 1 >= u16::MAX as usize {
                    return Err("more than 65534 objects".into());
                }
                push(
                    &mut scene,
                    p.spec.name,
                    Some(r as u32),
                    p.base_m,
                    p.yaw_rad,
                    p.spec.collides,
                    parts,
                );
            }
        }
        if let Some(hall) = &hall {
            let z1 = hall.z1;
            let mut plan_up = plan.clone();
            plan_up.kinds = upper_kinds.clone();
            for r in 0..n {
                let pts = door_clear_points(scene.doors.iter().filter(|d| d.storey == 1), up(r), ht);
                let runs = room_runs(&plan, &segs, &openings, r);
                let mut f = Furnisher::new(&plan_up, r, runs, t, wh, &zones, &pts);
                f.furnish(rng, sp.furniture_density, sp.windows, false);
                for p in f.placed {
                    let variant = rng.random::<u64>();
                    let mut parts = p.spec.build(p.size_m, p.base_m, p.yaw_rad, variant);
                    for part in &mut parts {
                        part.center_m[2] += z1;
                    }
                    if scene.objects.len() + 1 >= u16::MAX as usize {
                        return Err("more than 65534 objects".into());
                    }
                    let base = [p.base_m[0], p.base_m[1], p.base_m[2] + z1];
                    push(
                        &mut scene,
                        p.spec.name,
                        Some(up(r)),
                        base,
                        p.yaw_rad,
                        p.spec.collides,
                        parts,
                    );
                }
            }
        }
        scene.validate().map_err(|e| e.to_string())?;
        Ok(scene)
    }
}

/// Wall leaves of one storey: object z, leaf bottom, leaf top, lintel bottom, room paints.
type WallLevel<'a> = (f32, f32, f32, f32, &'a [[u8; 3]]);

/// A floor finish for a room of `kind`: tiles in wet rooms, planks elsewhere.
fn floor_material(kind: RoomKind, rng: &mut Pcg64Mcg) -> Material {
    match kind {
        RoomKind::Kitchen | RoomKind::Bathroom | RoomKind::Laundry => {
            let tiles = [[220, 220, 215], [180, 185, 190], [235, 225, 205], [120, 125, 130]];
            Material::new(tiles[rng.random_range(0..tiles.len())], Pattern::Tiles)
        }
        _ => {
            let wood = [[160, 115, 75], [185, 145, 100], [120, 85, 55], [200, 170, 130]];
            Material::new(wood[rng.random_range(0..wood.len())], Pattern::Planks)
        }
    }
}

/// The walls of room `r` that things can stand against: edges with `r` on one side and a wall
/// (not open plan) between, merged along each line while the other side's outside-ness is equal.
fn room_runs(plan: &Floorplan, segs: &[Seg], openings: &[Opening], r: usize) -> Vec<Run> {
    let mut runs: Vec<Run> = Vec::new();
    let c = plan.cell_m;
    for (k, s) in segs.iter().enumerate() {
        if openings.iter().any(|o| o.seg == k && o.open_plan) {
            continue;
        }
        let (normal, other) = if s.b == Some(r) {
            (1.0, s.a)
        } else if s.a == Some(r) {
            (-1.0, s.b)
        } else {
            continue;
        };
        let run = Run {
            along_x: s.along_x,
            line_m: s.line as f32 * c,
            u0: s.s as f32 * c,
            u1: s.e as f32 * c,
            normal,
            exterior: other.is_none(),
        };
        if let Some(last) = runs.last_mut() {
            if last.along_x == run.along_x
                && last.line_m == run.line_m
                && last.normal == run.normal
                && last.exterior == run.exterior
                && (last.u1 - run.u0).abs() < 1e-4
            {
                last.u1 = run.u1;
                continue;
            }
        }
        runs.push(run);
    }
    runs
}

/// The points in front of each of `room`'s doors (on its side, `ht + 0.45` m from the door line)
/// that furniture must keep clear, in door order.
fn door_clear_points<'a>(doors: impl Iterator<Item = &'a Door>, room: u32, ht: f32) -> Vec<[f32; 2]> {
    let mut pts = Vec::new();
    for d in doors {
        for (side, r) in [(-1.0f32, d.rooms[0]), (1.0, d.rooms[1])] {
            if r == Some(room) {
                let off = side * (ht + 0.45);
                pts.push(if d.axis == WallAxis::X {
                    [d.center_m[0], d.center_m[1] + off]
                } else {
                    [d.center_m[0] + off, d.center_m[1]]
                });
            }
        }
    }
    pts
}
