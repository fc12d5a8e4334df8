//! [`CategorySpec`]: the static description of one furniture / wall-feature category.

use super::builder::LocalFrame;
use super::{appliances as ap, decor as de, seating as se, storage as st};
use crate::scene::Part;

/// How an object of a category is mounted in a room.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mount {
    /// Stands on the floor with its back (-x) against a wall, facing into the room.
    Wall,
    /// Stands on the floor in a corner or along a wall.
    Corner,
    /// Stands on the floor away from walls.
    Free,
    /// Stands on top of another object (lamp on a nightstand).
    OnTop,
    /// Hangs flat on a wall (painting, window), its back against the wall face.
    WallFeature,
}

/// Static description of a category: nominal size, mounting, collision, and its part builder.
#[derive(Clone, Copy)]
pub struct CategorySpec {
    /// Category noun ("dining table").
    pub name: &'static str,
    /// Nominal size: depth along the object's facing (+x), width (y), height (z), metres.
    pub size_m: [f32; 3],
    /// Each axis of a sampled size is the nominal one times `U(1 - jitter, 1 + jitter)`.
    pub size_jitter: f32,
    /// How it is mounted.
    pub mount: Mount,
    /// Whether the agent collides with it.
    pub collides: bool,
    /// Depth of free floor kept in front of it for access, metres (0 = none).
    pub front_clearance_m: f32,
    /// For wall features: range of the bottom edge height above the floor, metres.
    pub mount_z_m: (f32, f32),
    build: fn(&mut LocalFrame, f32, f32, f32),
}

impl std::fmt::Debug for CategorySpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CategorySpec")
            .field("name", &self.name)
            .field("size_m", &self.size_m)
            .field("mount", &self.mount)
            .finish()
    }
}

impl CategorySpec {
    /// The parts of an object of this category of size `size_m` (depth, width, height; metres),
    /// whose footprint centre at its base is `base_m` (world) and whose front faces `yaw_rad`.
    /// Every part lies inside that oriented box. `variant` picks colours deterministically.
    pub fn build(&self, size_m: [f32; 3], base_m: [f32; 3], yaw_rad: f32, variant: u64) -> Vec<Part> {
        let mut f = LocalFrame::new(base_m, yaw_rad, variant);
        (self.build)(&mut f, size_m[0], size_m[1], size_m[2]);
        f.parts
    }
}

const fn c(
    name: &'static str,
    size_m: [f32; 3],
    mount: Mount,
    front_clearance_m: f32,
    build: fn(&mut LocalFrame, f32, f32, f32),
) -> CategorySpec {
    CategorySpec {
        name,
        size_m,
        size_jitter: 0.1,
        mount,
        collides: true,
        front_clearance_m,
        mount_z_m: (0.0, 0.0),
        build,
    }
}

const fn wf(
    name: &'static str,
    size_m: [f32; 3],
    mount_z_m: (f32, f32),
    build: fn(&mut LocalFrame, f32, f32, f32),
) -> CategorySpec {
    CategorySpec {
        name,
        size_m,
        size_jitter: 0.15,
        mount: Mount::WallFeature,
        collides: false,
        front_clearance_m: 0.0,
        mount_z_m,
        build,
    }
}

use Mount::*;

/// Every category of the catalogue.
pub(crate) static SPECS: [CategorySpec; 44] = [
    c("sofa", [0.9, 2.0, 0.85], Wall, 0.6, se::sofa),
    c("armchair", [0.85, 0.85, 0.85], Wall, 0.5, se::armchair),
    c("bed", [2.05, 1.45, 1.0], Wall, 0.6, se::bed),
    c("chair", [0.48, 0.45, 0.9], Free, 0.0, se::chair),
    c("office chair", [0.6, 0.6, 1.0], Free, 0.0, se::office_chair),
    c("stool", [0.38, 0.38, 0.7], Free, 0.0, se::stool),
    c("bench", [0.4, 1.2, 0.45], Wall, 0.4, se::bench),
    c("dining table", [0.9, 1.5, 0.75], Free, 0.0, st::dining_table),
    c("coffee table", [0.55, 1.0, 0.42], Free, 0.0, st::coffee_table),
    c("side table", [0.45, 0.45, 0.55], Corner, 0.0, st::side_table),
    c("desk", [0.65, 1.3, 0.75], Wall, 0.6, st::desk),
    c("bookshelf", [0.35, 0.9, 1.9], Wall, 0.5, st::bookshelf),
    c("shelf", [0.32, 0.8, 1.0], Wall, 0.4, st::shelf),
    c("wardrobe", [0.6, 1.3, 2.0], Wall, 0.6, st::wardrobe),
    c("cabinet", [0.45, 0.9, 0.9], Wall, 0.5, st::cabinet),
    c("dresser", [0.5, 1.2, 0.85], Wall, 0.5, st::dresser),
    c("nightstand", [0.42, 0.45, 0.55], Wall, 0.0, st::nightstand),
    c("tv stand", [0.45, 1.5, 0.5], Wall, 0.6, st::tv_stand),
    c("counter", [0.62, 1.2, 0.92], Wall, 0.6, st::counter),
    c("sink", [0.6, 0.9, 0.9], Wall, 0.6, ap::sink),
    c("oven", [0.62, 0.6, 0.92], Wall, 0.6, ap::oven),
    c("fridge", [0.7, 0.75, 1.85], Wall, 0.6, ap::fridge),
    c("dishwasher", [0.62, 0.6, 0.88], Wall, 0.6, ap::dishwasher),
    c("microwave", [0.38, 0.5, 0.3], OnTop, 0.0, ap::microwave),
    c("washing machine", [0.6, 0.6, 0.85], Wall, 0.6, ap::washing_machine),
    c("clothes dryer", [0.6, 0.6, 0.85], Wall, 0.6, ap::clothes_dryer),
    c("toilet", [0.7, 0.42, 0.8], Wall, 0.5, ap::toilet),
    c("bathtub", [0.75, 1.7, 0.58], Wall, 0.5, ap::bathtub),
    c("shower", [0.9, 0.9, 2.05], Corner, 0.5, ap::shower),
    c("towel rack", [0.3, 0.6, 1.1], Wall, 0.3, ap::towel_rack),
    c("tv", [0.2, 1.1, 0.7], OnTop, 0.0, ap::tv),
    c("piano", [0.6, 1.5, 1.25], Wall, 0.6, de::piano),
    c("fireplace", [0.45, 1.4, 1.1], Wall, 0.6, de::fireplace),
    c("plant", [0.45, 0.45, 1.1], Corner, 0.0, de::plant),
    c("floor lamp", [0.4, 0.4, 1.6], Corner, 0.0, de::floor_lamp),
    c("lamp", [0.28, 0.28, 0.5], OnTop, 0.0, de::lamp),
    c("fan", [0.4, 0.4, 1.2], Corner, 0.0, de::fan),
    c("bin", [0.3, 0.3, 0.45], Corner, 0.0, de::bin),
    c("vase", [0.15, 0.15, 0.3], OnTop, 0.0, de::vase),
    CategorySpec {
        collides: false,
        size_jitter: 0.2,
        ..c("rug", [1.6, 2.2, 0.01], Free, 0.0, de::rug)
    },
    wf("painting", [0.03, 0.9, 0.65], (1.2, 1.45), de::painting),
    wf("mirror", [0.03, 0.6, 0.85], (1.05, 1.2), de::mirror),
    wf("clock", [0.04, 0.35, 0.35], (1.75, 1.9), de::clock),
    wf("window", [0.04, 1.2, 1.15], (0.85, 0.95), de::window),
];
