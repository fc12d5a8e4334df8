//! Kitchen, bathroom and laundry fixtures: sink, oven, fridge, dishwasher, microwave, washing
//! machine, clothes dryer, toilet, bathtub, shower, towel rack, tv.

use super::builder::LocalFrame;
use super::palette::*;

/// Sink: a vanity / base cabinet with a basin on top and a tap at the back.
pub(crate) fn sink(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let body = f.pick(&PAINTED);
    let top = f.pick(&STONE);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1 - 0.02, y1, h - 0.04], body);
    f.cuboid([x1 - 0.02, y0 + 0.02, 0.1], [x1, y1 - 0.02, h - 0.08], body);
    f.cuboid([x0, y0, h - 0.04], [x1, y1, h - 0.02], top);
    f.cuboid([x0 + 0.15, -0.35 * w, h - 0.02], [x1 - 0.05, 0.35 * w, h], CERAMIC);
    f.cylinder(x0 + 0.07, 0.0, h - 0.02, h, 0.025, METAL[0]);
}

/// Oven / range: body, glass door, handle, black cooktop, knobs.
pub(crate) fn oven(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let body = f.pick(&WHITE_GOODS);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1 - 0.03, y1, h - 0.02], body);
    f.cuboid([x0, y0, h - 0.02], [x1 - 0.03, y1, h], DARK);
    f.cuboid([x1 - 0.03, y0 + 0.04, 0.12], [x1 - 0.01, y1 - 0.04, h - 0.2], GLASS);
    f.cuboid([x1 - 0.01, y0 + 0.08, h - 0.26], [x1, y1 - 0.08, h - 0.23], METAL[0]);
    for k in 0..4 {
        let y = y0 + (k as f32 + 0.5) * w / 4.0;
        f.cuboid([x1 - 0.03, y - 0.02, h - 0.12], [x1, y + 0.02, h - 0.08], METAL[1]);
    }
}

/// Fridge: tall body, freezer and fridge doors, vertical handles.
pub(crate) fn fridge(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let body = f.pick(&WHITE_GOODS);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1 - 0.05, y1, h], body);
    let split = 0.62 * h;
    f.cuboid([x1 - 0.05, y0, 0.02], [x1 - 0.03, y1, split - 0.01], body);
    f.cuboid([x1 - 0.05, y0, split + 0.01], [x1 - 0.03, y1, h - 0.01], body);
    f.cuboid(
        [x1 - 0.03, y1 - 0.08, split - 0.45],
        [x1, y1 - 0.05, split - 0.05],
        METAL[0],
    );
    f.cuboid(
        [x1 - 0.03, y1 - 0.08, split + 0.05],
        [x1, y1 - 0.05, split + 0.35],
        METAL[0],
    );
}

/// Dishwasher: body, front panel, handle bar, control strip.
pub(crate) fn dishwasher(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let body = f.pick(&WHITE_GOODS);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1 - 0.03, y1, h], body);
    f.cuboid([x1 - 0.03, y0 + 0.01, 0.08], [x1 - 0.01, y1 - 0.01, h - 0.1], body);
    f.cuboid([x1 - 0.03, y0 + 0.01, h - 0.1], [x1 - 0.01, y1 - 0.01, h - 0.01], DARK);
    f.cuboid([x1 - 0.01, y0 + 0.1, h - 0.16], [x1, y1 - 0.1, h - 0.13], METAL[0]);
}

/// Microwave: body, dark glass door, control panel.
pub(crate) fn microwave(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let body = f.pick(&WHITE_GOODS);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1 - 0.01, y1, h], body);
    f.cuboid([x1 - 0.01, y0 + 0.02, 0.03], [x1, y1 - 0.14, h - 0.03], DARK);
    f.cuboid([x1 - 0.01, y1 - 0.12, 0.03], [x1, y1 - 0.02, h - 0.03], METAL[1]);
}

/// Front-loading washer or dryer: body, control strip, square porthole.
fn front_loader(f: &mut LocalFrame, d: f32, w: f32, h: f32, dryer: bool) {
    let body = if dryer {
        f.pick(&WHITE_GOODS[..2])
    } else {
        WHITE_GOODS[0]
    };
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1 - 0.03, y1, h], body);
    f.cuboid(
        [x1 - 0.03, y0 + 0.02, h - 0.13],
        [x1 - 0.01, y1 - 0.02, h - 0.02],
        METAL[1],
    );
    let s = 0.34 * w;
    let zc = 0.42 * h;
    let ring = if dryer { METAL[1] } else { METAL[0] };
    f.cuboid([x1 - 0.03, -s, zc - s], [x1 - 0.01, s, zc + s], ring);
    f.cuboid([x1 - 0.01, -0.8 * s, zc - 0.8 * s], [x1, 0.8 * s, zc + 0.8 * s], GLASS);
}

/// Washing machine.
pub(crate) fn washing_machine(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    front_loader(f, d, w, h, false);
}

/// Clothes dryer.
pub(crate) fn clothes_dryer(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    front_loader(f, d, w, h, true);
}

/// Toilet: pedestal, bowl, seat, cistern at the back.
pub(crate) fn toilet(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let (x0, x1) = (-0.5 * d, 0.5 * d);
    let r = (0.5 * w).min(0.5 * (d - 0.2));
    let bx = x1 - r;
    f.cuboid([bx - 0.6 * r, -0.5 * r, 0.0], [bx + 0.4 * r, 0.5 * r, 0.3], CERAMIC);
    f.cylinder(bx, 0.0, 0.25, 0.4, r, CERAMIC);
    f.cylinder(bx, 0.0, 0.4, 0.42, 0.95 * r, METAL[2]);
    f.cuboid([x0, -0.5 * w, 0.42], [x0 + 0.2, 0.5 * w, h], CERAMIC);
    f.cuboid([x0 + 0.02, -0.3 * w, 0.0], [bx - 0.6 * r, 0.3 * w, 0.42], CERAMIC);
}

/// Bathtub: shell walls around a floor, a tap at one end.
pub(crate) fn bathtub(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let shell = CERAMIC;
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    let t = 0.07;
    let hr = h - 0.12;
    f.cuboid([x0, y0, 0.0], [x1, y1, 0.12], shell);
    f.cuboid([x0, y0, 0.12], [x0 + t, y1, hr], shell);
    f.cuboid([x1 - t, y0, 0.12], [x1, y1, hr], shell);
    f.cuboid([x0 + t, y0, 0.12], [x1 - t, y0 + t, hr], shell);
    f.cuboid([x0 + t, y1 - t, 0.12], [x1 - t, y1, hr], shell);
    f.cylinder(x0 + 0.035, y1 - 0.15, hr, h, 0.02, METAL[0]);
}

/// Shower: low tray, two glass walls, a riser and a head.
pub(crate) fn shower(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([x0, y0, 0.0], [x1, y1, 0.08], CERAMIC);
    f.cuboid([x1 - 0.02, y0, 0.08], [x1, y1 - 0.35, h - 0.1], GLASS);
    f.cuboid([x0, y1 - 0.02, 0.08], [x1 - 0.02, y1, h - 0.1], GLASS);
    f.cylinder(x0 + 0.03, 0.0, 0.08, h - 0.15, 0.015, METAL[0]);
    f.cuboid([x0 + 0.02, -0.08, h - 0.18], [x0 + 0.2, 0.08, h - 0.15], METAL[0]);
}

/// Towel rack: two posts on feet, two bars, a towel.
pub(crate) fn towel_rack(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let metal = f.pick(&METAL);
    let towel = f.pick(&FABRIC);
    let (x0, x1, y0, y1) = (-0.5 * d, 0.5 * d, -0.5 * w, 0.5 * w);
    for y in [y0 + 0.03, y1 - 0.03] {
        f.cuboid([x0, y - 0.02, 0.0], [x1, y + 0.02, 0.03], metal);
        f.cylinder(0.0, y, 0.03, h, 0.015, metal);
    }
    for z in [0.7 * h, h - 0.03] {
        f.cuboid([-0.012, y0 + 0.045, z], [0.012, y1 - 0.045, z + 0.02], metal);
    }
    f.cuboid([-0.03, y0 + 0.1, 0.45 * h], [0.03, y1 - 0.1, h - 0.01], towel);
}

/// TV: a foot, a neck and a thin dark screen.
pub(crate) fn tv(f: &mut LocalFrame, d: f32, w: f32, h: f32) {
    let (x0, y0, y1) = (-0.5 * d, -0.5 * w, 0.5 * w);
    f.cuboid([-0.5 * d, -0.15 * w, 0.0], [0.5 * d, 0.15 * w, 0.02], METAL[1]);
    f.cuboid([x0 + 0.02, -0.03, 0.02], [x0 + 0.06, 0.03, 0.1], METAL[1]);
    f.cuboid([x0, y0, 0.1], [x0 + 0.06, y1, h], DARK);
    f.cuboid([x0 + 0.06, y0 + 0.02, 0.12], [x0 + 0.065, y1 - 0.02, h - 0.02], GLASS);
}
