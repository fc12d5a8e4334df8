//! Seating and beds: sofa, armchair, chair, office chair, stool, bench, bed.

use super::builder::{mat, LocalFrame};
use super::palette::*;
use crate::scene::Pattern;

/// Sofa: feet, base, seat cushions, back rest, two arms.
pub(crate) fn sofa(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    upholstered(f, d, w, h, if w > 1.3 { 3 } else { 1 });
}

/// Armchair: a one-seat sofa.
pub(crate) fn armchair(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    upholstered(f, d, w, h, 1);
}

fn upholstered(f: &mut LocalFrame, d: f32, w: f32, h: f32, seats: usize) {
    let cloth = f.pick(&FABRIC);
    let cushion = f.pick(&FABRIC);
    let feet = f.pick(&WOOD);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.legs(d, w, 0.04, 0.05, 0.08, feet);
    f.cuboid([x0, y0, 0.08], [x1, y1, 0.38], cloth);
    let back = 0.2f32.min(0.3 * d);
    let arm = 0.15f32.min(0.2 * w);
    f.cuboid([x0, y0, 0.38], [x0 + back, y1, h], cloth);
    f.cuboid([x0 + back, y0, 0.38], [x1, y0 + arm, 0.62f32.min(h)], cloth);
    f.cuboid([x0 + back, y1 - arm, 0.38], [x1, y1, 0.62f32.min(h)], cloth);
    let span = (w - 2.0 * arm) / seats as f32;
    for i in 0..seats {
        let a = y0 + arm + i as f32 * span;
        f.cuboid([x0 + back, a + 0.01, 0.38], [x1 - 0.01, a + span - 0.01, 0.48], cushion);
    }
}

/// Chair: four legs, seat, back rest at the rear (-x).
pub(crate) fn chair(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let wood = f.pick(&WOOD);
    let seat_z = 0.45f32.min(0.5 * h);
    f.legs(d, w, 0.02, 0.04, seat_z - 0.04, wood);
    f.cuboid([-0.5 * d, -0.5 * w, seat_z - 0.04], [0.5 * d, 0.5 * w, seat_z], wood);
    f.cuboid([-0.5 * d, -0.5 * w, seat_z], [-0.5 * d + 0.04, 0.5 * w, h], wood);
    let pad = f.pick(&FABRIC);
    f.cuboid(
        [-0.5 * d + 0.05, -0.5 * w + 0.03, seat_z],
        [0.5 * d - 0.03, 0.5 * w - 0.03, seat_z + 0.03],
        pad,
    );
}

/// Office chair: disc base, gas column, seat, back rest, arm rests.
pub(crate) fn office_chair(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let dark = f.pick(&METAL[1..]);
    let cloth = f.pick(&FABRIC);
    let r = 0.5 * d.min(w);
    f.cylinder(0.0, 0.0, 0.0, 0.06, r, dark);
    f.cylinder(0.0, 0.0, 0.06, 0.42, 0.03, METAL[0]);
    f.cuboid(
        [-0.5 * d + 0.05, -0.5 * w + 0.05, 0.42],
        [0.5 * d - 0.05, 0.5 * w - 0.05, 0.5],
        cloth,
    );
    f.cuboid(
        [-0.5 * d, -0.5 * w + 0.08, 0.5],
        [-0.5 * d + 0.07, 0.5 * w - 0.08, h],
        cloth,
    );
    for s in [-1.0f32, 1.0] {
        let y = s * (0.5 * w - 0.05);
        f.cuboid([-0.1, y - 0.03, 0.5], [0.15, y + 0.03, 0.66], dark);
    }
}

/// Stool: round seat on three thin legs arranged in a triangle.
pub(crate) fn stool(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let top = f.pick(&WOOD);
    let leg = f.pick(&METAL);
    let r = 0.5 * d.min(w);
    f.cylinder(0.0, 0.0, h - 0.04, h, r, top);
    for k in 0..3 {
        let a = k as f32 * std::f32::consts::TAU / 3.0;
        f.cylinder(0.6 * r * a.cos(), 0.6 * r * a.sin(), 0.0, h - 0.04, 0.018, leg);
    }
    f.cylinder(0.0, 0.0, 0.25 * h, 0.25 * h + 0.02, 0.62 * r, leg);
}

/// Bench: a slab on two slab legs.
pub(crate) fn bench(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let wood = f.pick(&WOOD);
    f.cuboid([-0.5 * d, -0.5 * w, h - 0.05], [0.5 * d, 0.5 * w, h], wood);
    for s in [-1.0f32, 1.0] {
        let y = s * (0.5 * w - 0.1);
        f.cuboid(
            [-0.5 * d + 0.03, y - 0.03, 0.0],
            [0.5 * d - 0.03, y + 0.03, h - 0.05],
            wood,
        );
    }
}

/// Bed: headboard at the rear (-x), frame on legs, mattress, blanket, pillows.
pub(crate) fn bed(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let wood = f.pick(&WOOD);
    let sheet = mat(235, 235, 228, Pattern::Fabric);
    let blanket = f.pick(&FABRIC);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x0 + 0.06, y1, h], wood);
    f.legs(d - 0.06, w, 0.02, 0.06, 0.12, wood);
    f.cuboid([x0 + 0.06, y0, 0.12], [x1, y1, 0.32], wood);
    f.cuboid([x0 + 0.08, y0 + 0.03, 0.32], [x1 - 0.02, y1 - 0.03, 0.52], sheet);
    f.cuboid([x0 + 0.6, y0 + 0.02, 0.45], [x1, y1 - 0.02, 0.56], blanket);
    let pillows = if w > 1.2 { 2 } else { 1 };
    let span = (w - 0.1) / pillows as f32;
    for i in 0..pillows {
        let a = y0 + 0.05 + i as f32 * span;
        f.cuboid([x0 + 0.1, a + 0.03, 0.52], [x0 + 0.5, a + span - 0.03, 0.64], sheet);
    }
}
