//! Tables and storage: dining / coffee / side table, desk, bookshelf, shelf, wardrobe, cabinet,
//! dresser, nightstand, tv stand, counter.

use super::builder::LocalFrame;
use super::palette::*;

/// Table top of thickness 0.04 on four legs.
fn table(f: &mut LocalFrame, d: f32, w: f32, h: f32, leg: f32) {
    let top = f.pick(&WOOD);
    let legs = if f.uniform(0.0, 1.0) < 0.5 { top } else { f.pick(&METAL) };
    f.cuboid([-0.5 * d, -0.5 * w, h - 0.04], [0.5 * d, 0.5 * w, h], top);
    f.legs(d, w, 0.04, leg, h - 0.04, legs);
}

/// Dining table.
pub(crate) fn dining_table(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    table(f, d, w, h, 0.06);
}

/// Coffee table: top, legs and a lower shelf.
pub(crate) fn coffee_table(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    table(f, d, w, h, 0.05);
    let shelf = f.pick(&WOOD);
    f.cuboid(
        [-0.5 * d + 0.06, -0.5 * w + 0.06, 0.1],
        [0.5 * d - 0.06, 0.5 * w - 0.06, 0.12],
        shelf,
    );
}

/// Side table: round top on a column and a round foot.
pub(crate) fn side_table(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let top = f.pick(&WOOD);
    let r = 0.5 * d.min(w);
    f.cylinder(0.0, 0.0, h - 0.03, h, r, top);
    f.cylinder(0.0, 0.0, 0.03, h - 0.03, 0.03, top);
    f.cylinder(0.0, 0.0, 0.0, 0.03, 0.7 * r, top);
}

/// Desk: top, two side panels, a drawer block.
pub(crate) fn desk(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let body = f.pick(&WOOD);
    let handle = f.pick(&METAL);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, h - 0.035], [x1, y1, h], body);
    f.cuboid([x0, y0, 0.0], [x1, y0 + 0.03, h - 0.035], body);
    f.cuboid([x0, y1 - 0.03, 0.0], [x1, y1, h - 0.035], body);
    f.cuboid([x0, y1 - 0.43, h - 0.2], [x1 - 0.01, y1 - 0.03, h - 0.035], body);
    f.cuboid([x1 - 0.01, y1 - 0.28, h - 0.13], [x1, y1 - 0.18, h - 0.11], handle);
    f.cuboid([x0, y0 + 0.03, 0.3], [x0 + 0.02, y1 - 0.03, h - 0.035], body);
}

/// Open shelving: back, sides, boards and a few books. `boards` counts the inner boards.
fn shelving(f: &mut LocalFrame, d: f32, w: f32, h: f32, boards: usize) {
    let wood = f.pick(&WOOD);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x0 + 0.02, y1, h], wood);
    f.cuboid([x0 + 0.02, y0, 0.0], [x1, y0 + 0.02, h], wood);
    f.cuboid([x0 + 0.02, y1 - 0.02, 0.0], [x1, y1, h], wood);
    let step = h / (boards + 1) as f32;
    for i in 0..=boards + 1 {
        let z = (i as f32 * step).min(h - 0.02);
        f.cuboid([x0 + 0.02, y0 + 0.02, z], [x1, y1 - 0.02, z + 0.02], wood);
        if i <= boards {
            // books: a row of boxes of varying height on the board
            let mut y = y0 + 0.04;
            while y + 0.08 < y1 - 0.1 {
                let bw = f.uniform(0.03, 0.07);
                let bh = f.uniform(0.5, 0.85) * (step - 0.03);
                let book = f.pick(&FABRIC);
                f.cuboid([x0 + 0.04, y, z + 0.02], [x1 - 0.03, y + bw, z + 0.02 + bh], book);
                y += bw + f.uniform(0.0, 0.05);
                if f.uniform(0.0, 1.0) < 0.1 {
                    y += 0.15;
                }
            }
        }
    }
}

/// Bookshelf: tall shelving with four boards.
pub(crate) fn bookshelf(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    shelving(f, d, w, h, 4);
}

/// Shelf: low open shelving unit.
pub(crate) fn shelf(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    shelving(f, d, w, h, 1);
}

/// Closed body with `rows` x `cols` fronts and handles, on a plinth.
fn case(f: &mut LocalFrame, d: f32, w: f32, h: f32, rows: usize, cols: usize, plinth: f32) {
    let body = f.pick(&WOOD);
    let front = if f.uniform(0.0, 1.0) < 0.5 {
        body
    } else {
        f.pick(&PAINTED)
    };
    let handle = f.pick(&METAL);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1 - 0.05, y1, plinth.max(0.01)], body);
    f.cuboid([x0, y0, plinth.max(0.01)], [x1 - 0.03, y1, h], body);
    let (fw, fh) = ((w - 0.02) / cols as f32, (h - plinth - 0.02) / rows as f32);
    for r in 0..rows {
        for c in 0..cols {
            let (ya, za) = (y0 + 0.01 + c as f32 * fw, plinth + 0.01 + r as f32 * fh);
            f.cuboid(
                [x1 - 0.03, ya + 0.005, za + 0.005],
                [x1 - 0.01, ya + fw - 0.005, za + fh - 0.005],
                front,
            );
            let (hy, hz) = if rows > 1 {
                (ya + 0.5 * fw, za + 0.5 * fh)
            } else {
                (ya + 0.8 * fw, za + 0.7 * fh)
            };
            f.cuboid([x1 - 0.01, hy - 0.05, hz - 0.01], [x1, hy + 0.05, hz + 0.01], handle);
        }
    }
}

/// Wardrobe: two tall doors.
pub(crate) fn wardrobe(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    case(f, d, w, h, 1, 2, 0.06);
}

/// Cabinet: two doors on short legs.
pub(crate) fn cabinet(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    case(f, d, w, h, 1, 2, 0.08);
}

/// Dresser: three rows of two drawers.
pub(crate) fn dresser(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    case(f, d, w, h, 3, 2, 0.06);
}

/// Nightstand: two drawers.
pub(crate) fn nightstand(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    case(f, d, w, h, 2, 1, 0.08);
}

/// TV stand: low, wide, three doors.
pub(crate) fn tv_stand(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    case(f, d, w, h, 1, 3, 0.06);
}

/// Kitchen counter: base cabinets under a stone worktop.
pub(crate) fn counter(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let top = f.pick(&STONE);
    let cols = ((w / 0.45).round() as usize).max(1);
    case(f, d - 0.02, w, h - 0.04, 1, cols, 0.1);
    f.cuboid([-0.5 * d, -0.5 * w, h - 0.04], [0.5 * d, 0.5 * w, h], top);
}
