//! Decor and wall features: piano, fireplace, plant, floor lamp, lamp, fan, bin, vase, rug,
//! painting, mirror, clock, window.

use super::builder::{mat, LocalFrame};
use super::palette::*;
use crate::scene::Pattern;

/// Upright piano: case, keyboard shelf with white and black keys, legs, music desk.
pub(crate) fn piano(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let body = f.pick(&[DARK, WOOD[3], WOOD[1]]);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x0 + 0.35, y1, h], body);
    f.cuboid([x0 + 0.35, y0, 0.62], [x1, y1, 0.72], body);
    f.cuboid([x0 + 0.37, y0 + 0.06, 0.72], [x1 - 0.02, y1 - 0.06, 0.74], CERAMIC);
    f.cuboid([x0 + 0.37, y0 + 0.06, 0.74], [x0 + 0.45, y1 - 0.06, 0.75], DARK);
    for y in [y0 + 0.02, y1 - 0.06] {
        f.cuboid([x1 - 0.06, y, 0.0], [x1 - 0.02, y + 0.04, 0.62], body);
    }
    f.cuboid([x0 + 0.35, y0 + 0.3, 0.9], [x0 + 0.38, y1 - 0.3, 1.1f32.min(h)], body);
}

/// Fireplace: stone surround, dark firebox, mantel shelf, hearth.
pub(crate) fn fireplace(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let stone = f.pick(&STONE);
    let mantel = f.pick(&WOOD);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1, y1, 0.05], stone);
    f.cuboid([x0, y0 + 0.05, 0.05], [x1 - 0.15, y1 - 0.05, h - 0.06], stone);
    f.cuboid([x1 - 0.15, -0.3 * w, 0.05], [x1 - 0.14, 0.3 * w, 0.6 * h], DARK);
    f.cuboid(
        [x1 - 0.14, -0.2 * w, 0.05],
        [x1 - 0.06, 0.2 * w, 0.12],
        mat(200, 90, 30, Pattern::Noise),
    );
    f.cuboid([x0, y0, h - 0.06], [x1, y1, h], mantel);
}

/// Potted plant: pot, soil, stem, layered foliage.
pub(crate) fn plant(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let pot = f.pick(&[CERAMIC, mat(170, 90, 60, Pattern::Plain), DARK]);
    let leaf = f.pick(&[
        mat(60, 120, 55, Pattern::Noise),
        mat(40, 95, 50, Pattern::Noise),
        mat(90, 140, 60, Pattern::Noise),
    ]);
    let r = 0.5 * d.min(w);
    let pot_h = 0.28 * h;
    f.cylinder(0.0, 0.0, 0.0, pot_h, 0.55 * r, pot);
    f.cylinder(0.0, 0.0, pot_h, pot_h + 0.01, 0.5 * r, mat(70, 50, 35, Pattern::Noise));
    f.cylinder(0.0, 0.0, pot_h, 0.55 * h, 0.02, mat(90, 70, 40, Pattern::Plain));
    let layers = 3;
    for k in 0..layers {
        let z0 = 0.45 * h + k as f32 * 0.18 * h;
        let rr = r * (1.0 - 0.25 * k as f32);
        f.cylinder(0.0, 0.0, z0, (z0 + 0.2 * h).min(h), rr, leaf);
    }
}

/// Lamp shade on a pole on a round base; `base_r` is the base radius.
fn pole_lamp(f: &mut LocalFrame, d: f32, w: f32, h: f32, pole_r: f32) {
    let metal = f.pick(&METAL);
    let shade = f.pick(&[
        mat(240, 230, 205, Pattern::Fabric),
        mat(250, 250, 245, Pattern::Fabric),
        mat(200, 170, 120, Pattern::Fabric),
    ]);
    let r = 0.5 * d.min(w);
    let shade_h = 0.3 * h;
    f.cylinder(0.0, 0.0, 0.0, 0.03, 0.6 * r, metal);
    f.cylinder(0.0, 0.0, 0.03, h - 0.5 * shade_h, pole_r, metal);
    f.cylinder(0.0, 0.0, h - shade_h, h, r, shade);
}

/// Floor lamp.
pub(crate) fn floor_lamp(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    pole_lamp(f, d, w, h, 0.015);
}

/// Table lamp.
pub(crate) fn lamp(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    pole_lamp(f, d, w, h, 0.012);
}

/// Pedestal fan: base, pole, motor, square guard facing front.
pub(crate) fn fan(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let body = f.pick(&[CERAMIC, METAL[1], METAL[2]]);
    let r = 0.5 * d.min(w);
    f.cylinder(0.0, 0.0, 0.0, 0.04, 0.8 * r, body);
    f.cylinder(0.0, 0.0, 0.04, h - 0.3, 0.015, METAL[0]);
    f.cuboid([-0.5 * d, -0.07, h - 0.3], [-0.5 * d + 0.15, 0.07, h - 0.18], body);
    f.cuboid(
        [-0.5 * d + 0.15, -0.5 * w, h - 0.4],
        [-0.5 * d + 0.2, 0.5 * w, h],
        mat(200, 205, 210, Pattern::Glass),
    );
}

/// Waste bin: a cylinder with a rim.
pub(crate) fn bin(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let c = f.pick(&[METAL[0], METAL[1], mat(60, 120, 70, Pattern::Plain), CERAMIC]);
    let r = 0.5 * d.min(w);
    f.cylinder(0.0, 0.0, 0.0, h - 0.03, 0.9 * r, c);
    f.cylinder(0.0, 0.0, h - 0.03, h, r, c);
}

/// Vase: body and neck.
pub(crate) fn vase(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let c = f.pick(&[
        mat(40, 80, 140, Pattern::Plain),
        CERAMIC,
        mat(170, 60, 50, Pattern::Plain),
        mat(220, 190, 90, Pattern::Plain),
    ]);
    let r = 0.5 * d.min(w);
    f.cylinder(0.0, 0.0, 0.0, 0.65 * h, r, c);
    f.cylinder(0.0, 0.0, 0.65 * h, h, 0.55 * r, c);
}

/// Rug: a 1 cm two-tone slab.
pub(crate) fn rug(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let a = f.pick(&FABRIC);
    let b = f.pick(&FABRIC);
    f.cuboid([-0.5 * d, -0.5 * w, 0.0], [0.5 * d, 0.5 * w, 0.7 * h], a);
    f.cuboid(
        [-0.5 * d + 0.1, -0.5 * w + 0.1, 0.7 * h],
        [0.5 * d - 0.1, 0.5 * w - 0.1, h],
        b,
    );
}

/// Framed flat panel of a wall feature: frame at the back, `face` proud of it.
fn framed(f: &mut LocalFrame, d: f32, w: f32, h: f32, frame: crate::scene::Material, face: crate::scene::Material) {
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1 - 0.005, y1, h], frame);
    f.cuboid([x1 - 0.005, y0 + 0.04, 0.04], [x1, y1 - 0.04, h - 0.04], face);
}

/// Painting: frame and canvas.
pub(crate) fn painting(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let frame = f.pick(&[WOOD[1], WOOD[2], DARK, mat(190, 160, 80, Pattern::Plain)]);
    let canvas = f.pick(&[
        mat(70, 110, 160, Pattern::Noise),
        mat(200, 120, 60, Pattern::Noise),
        mat(90, 150, 90, Pattern::Noise),
        mat(180, 60, 80, Pattern::Noise),
        mat(230, 210, 150, Pattern::Noise),
    ]);
    framed(f, d, w, h, frame, canvas);
}

/// Mirror: frame and glass.
pub(crate) fn mirror(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let frame = f.pick(&[WOOD[2], METAL[0], DARK]);
    framed(f, d, w, h, frame, mat(215, 225, 230, Pattern::Glass));
}

/// Clock: square face with two hands.
pub(crate) fn clock(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let rim = f.pick(&[DARK, WOOD[1], METAL[0]]);
    let x1 = 0.5 * d;
    framed(f, d - 0.005, w, h, rim, CERAMIC);
    f.cuboid([x1 - 0.005, -0.006, 0.5 * h], [x1, 0.006, 0.85 * h], DARK);
    f.cuboid([x1 - 0.005, 0.0, 0.5 * h - 0.006], [x1, 0.3 * w, 0.5 * h + 0.006], DARK);
}

/// Window: frame, glass, a mullion and a sill, set on the inner face of an outside wall.
pub(crate) fn window(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let frame = f.pick(&[CERAMIC, WOOD[0], DARK]);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid(
        [x0, y0 + 0.05, 0.05],
        [x0 + 0.01, y1 - 0.05, h - 0.05],
        mat(185, 215, 240, Pattern::Glass),
    );
    f.cuboid([x0, y0, 0.0], [x1, y1, 0.05], frame);
    f.cuboid([x0, y0, h - 0.05], [x0 + 0.03, y1, h], frame);
    f.cuboid([x0, y0, 0.05], [x0 + 0.03, y0 + 0.05, h - 0.05], frame);
    f.cuboid([x0, y1 - 0.05, 0.05], [x0 + 0.03, y1, h - 0.05], frame);
    f.cuboid([x0, -0.02, 0.05], [x0 + 0.03, 0.02, h - 0.05], frame);
}
