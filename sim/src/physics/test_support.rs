//! Scenes and analytic geometry shared by the physics / robot / world unit tests.

use gvln_scenes::{category, Material, Object, Part, Pattern, Rect, Scene, Shape};

/// One axis-aligned test box: centre and half extents, metres.
#[derive(Clone, Copy, Debug)]
pub struct TestBox {
    pub center: [f32; 3],
    pub half: [f32; 3],
}

impl TestBox {
    /// A box standing on the floor, `height` tall.
    pub fn standing(cx: f32, cy: f32, hx: f32, hy: f32, height: f32) -> Self {
        TestBox {
            center: [cx, cy, 0.5 * height],
            half: [hx, hy, 0.5 * height],
        }
    }

    /// Horizontal distance from `(x, y)` to the box's footprint (0 inside), computed analytically.
    pub fn footprint_distance(&self, x: f32, y: f32) -> f32 {
        let dx = ((x - self.center[0]).abs() - self.half[0]).max(0.0);
        let dy = ((y - self.center[1]).abs() - self.half[1]).max(0.0);
        dx.hypot(dy)
    }

    /// Whether the box overlaps the vertical band `[lo, hi]`.
    pub fn overlaps_band(&self, lo: f32, hi: f32) -> bool {
        self.center[2] - self.half[2] < hi && self.center[2] + self.half[2] > lo
    }
}

/// A scene made of the given boxes (all colliding), instance ids 1, 2, ... in order, plus a
/// non-colliding floor slab with the next id.
pub fn box_scene(boxes: &[TestBox]) -> Scene {
    let mut s = Scene::empty("test", Rect::new([-20.0, -20.0], [20.0, 20.0]), 2.6);
    for (i, b) in boxes.iter().enumerate() {
        s.objects.push(object(
            i as u16 + 1,
            category::WALL,
            true,
            b.center,
            Shape::Box { half_extents_m: b.half },
        ));
    }
    let floor = Shape::Box {
        half_extents_m: [20.0, 20.0, 0.025],
    };
    s.objects.push(object(
        boxes.len() as u16 + 1,
        category::FLOOR,
        false,
        [0.0, 0.0, -0.025],
        floor,
    ));
    s
}

/// One single-part object.
pub fn object(id: u16, cat: &str, collides: bool, center: [f32; 3], shape: Shape) -> Object {
    Object {
        id,
        category: cat.to_string(),
        room: None,
        position_m: center,
        yaw_rad: 0.0,
        collides,
        parts: vec![Part {
            shape,
            center_m: center,
            yaw_rad: 0.0,
            material: Material::new([128, 128, 128], Pattern::Plain),
        }],
    }
}

/// The peer box house (the repository's copy of shared/peers/box_house.json).
pub fn peer_box_house() -> gvln_scenes::BoxHouse {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/data/box_house.json");
    gvln_scenes::BoxHouse::load(p).unwrap_or_else(|e| panic!("{p}: {e}"))
}
