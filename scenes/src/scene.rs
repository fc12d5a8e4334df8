//! [`Scene`]: a house as plain, serialisable data.
//!
//! Frames and units follow DESIGN §2: world right-handed, **Z up**, metres, radians. Every solid
//! thing in a scene, structure included (floor, ceiling, walls), is an [`Object`] made of
//! primitive [`Part`]s whose poses are given **in the world frame**, so a consumer (physics,
//! renderer, navigation grid, exporters) never has to compose transforms. Each object carries an
//! instance id, which is what the renderer writes into its instance buffer.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SceneError};
pub use crate::scene_mesh::SceneMesh;
use crate::staircase::Staircase;

/// The scene file format version this build reads and writes.
pub const SCENE_FORMAT_VERSION: u32 = 1;

/// The `format` tag of a scene file.
pub const SCENE_FORMAT_TAG: &str = "gvln-scene";

/// Instance id of an object. `0` is reserved for "nothing" (background, sky) in instance buffers.
pub type InstanceId = u16;

/// Reserved categories for the structure of a house. Furniture uses free nouns ("sofa").
pub mod category {
    /// Walkable floor slabs: the navigation grid's support surfaces.
    pub const FLOOR: &str = "floor";
    /// Ceiling slabs.
    pub const CEILING: &str = "ceiling";
    /// Walls, including the lintels above door openings.
    pub const WALL: &str = "wall";
    /// Window panes set into walls (a wall feature).
    pub const WINDOW: &str = "window";
    /// Stair treads and landings of a multi-storey house: walkable support surfaces like floors
    /// (not colliders; the agent climbs them), and a landmark instructions may name.
    pub const STAIRS: &str = "stairs";
    /// Railings guarding the stairwell opening of an upper floor (colliding).
    pub const RAILING: &str = "railing";
    /// Structure categories; everything else is furniture or a wall feature.
    pub const STRUCTURE: [&str; 3] = [FLOOR, CEILING, WALL];
}

/// A whole house (or any scene of primitives).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Always [`SCENE_FORMAT_TAG`].
    pub format: String,
    /// Always [`SCENE_FORMAT_VERSION`] for files this build writes.
    pub version: u32,
    /// Human-readable name (`house-42`, `box_house`).
    pub name: String,
    /// The generator seed, when the scene was generated.
    pub seed: Option<u64>,
    /// Axis-aligned outer bounds of the house footprint in the XY plane, metres.
    pub bounds_m: Rect,
    /// Height of walls (floor top to ceiling bottom), metres.
    pub wall_height_m: f32,
    /// Rooms (may be empty for scenes imported without room annotations).
    pub rooms: Vec<Room>,
    /// Door openings between rooms (or to the outside).
    pub doors: Vec<Door>,
    /// Every solid thing, structure included, each with a unique instance id.
    pub objects: Vec<Object>,
    /// Triangle meshes referenced by [`Shape::Mesh`] parts (imported scenes); empty for
    /// generated houses, and then absent from the JSON, so primitive scene files are unchanged.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub meshes: Vec<SceneMesh>,
    /// The storeys of a multi-storey house, ground floor first; empty for a single-storey scene
    /// (everything on z = 0), and then absent from the JSON, so such scene files are unchanged.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub storeys: Vec<Storey>,
    /// Staircases joining the storeys (their treads are objects of category
    /// [`category::STAIRS`]; this is their analytic description for navigation and text).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stairs: Vec<Staircase>,
}

/// One storey of a multi-storey house.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Storey {
    /// Height of the storey's finished floor (top of its slab) above the ground floor, metres.
    pub floor_z_m: f32,
}

/// An axis-aligned rectangle in the XY plane, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rect {
    /// Minimum corner (x, y).
    pub min_m: [f32; 2],
    /// Maximum corner (x, y).
    pub max_m: [f32; 2],
}

impl Rect {
    /// A rectangle from its corners.
    pub fn new(min_m: [f32; 2], max_m: [f32; 2]) -> Self {
        Rect { min_m, max_m }
    }
    /// Width along x, metres.
    pub fn width_m(&self) -> f32 {
        self.max_m[0] - self.min_m[0]
    }
    /// Depth along y, metres.
    pub fn depth_m(&self) -> f32 {
        self.max_m[1] - self.min_m[1]
    }
    /// Area, square metres.
    pub fn area_m2(&self) -> f32 {
        self.width_m() * self.depth_m()
    }
    /// Centre point.
    pub fn center_m(&self) -> [f32; 2] {
        [
            0.5 * (self.min_m[0] + self.max_m[0]),
            0.5 * (self.min_m[1] + self.max_m[1]),
        ]
    }
    /// Whether `p` lies inside or on the boundary.
    pub fn contains(&self, p: [f32; 2]) -> bool {
        p[0] >= self.min_m[0] && p[0] <= self.max_m[0] && p[1] >= self.min_m[1] && p[1] <= self.max_m[1]
    }
}

/// The kind of a room, used for furnishing, adjacency rules and instruction text.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomKind {
    /// Living room.
    LivingRoom,
    /// Kitchen.
    Kitchen,
    /// Dining room.
    DiningRoom,
    /// Bedroom.
    Bedroom,
    /// Bathroom.
    Bathroom,
    /// Office / study.
    Office,
    /// Hallway / corridor.
    Hallway,
    /// Laundry room.
    Laundry,
    /// A room of unknown purpose (imported scenes).
    Other,
}

impl RoomKind {
    /// Every kind, in a fixed order.
    pub const ALL: [RoomKind; 9] = [
        RoomKind::LivingRoom,
        RoomKind::Kitchen,
        RoomKind::DiningRoom,
        RoomKind::Bedroom,
        RoomKind::Bathroom,
        RoomKind::Office,
        RoomKind::Hallway,
        RoomKind::Laundry,
        RoomKind::Other,
    ];

    /// The noun used in text ("living room").
    pub fn noun(self) -> &'static str {
        match self {
            RoomKind::LivingRoom => "living room",
            RoomKind::Kitchen => "kitchen",
            RoomKind::DiningRoom => "dining room",
            RoomKind::Bedroom => "bedroom",
            RoomKind::Bathroom => "bathroom",
            RoomKind::Office => "office",
            RoomKind::Hallway => "hallway",
            RoomKind::Laundry => "laundry room",
            RoomKind::Other => "room",
        }
    }
}

/// A room: a union of axis-aligned rectangles (interior floor area, inside the walls' centre lines).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Room {
    /// Room id, unique in the scene (the index into [`Scene::rooms`] for generated houses).
    pub id: u32,
    /// What the room is.
    pub kind: RoomKind,
    /// Display name, unique in the scene ("bedroom 2").
    pub name: String,
    /// Rectangles whose union is the room's floor area, measured to the walls' centre lines.
    pub rects: Vec<Rect>,
    /// Index into [`Scene::storeys`] of the room's storey (0, and absent from the JSON, for the
    /// ground floor and single-storey scenes).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub storey: u32,
}

fn is_zero(v: &u32) -> bool {
    *v == 0
}

impl Room {
    /// Whether the XY point lies in the room.
    pub fn contains(&self, p: [f32; 2]) -> bool {
        self.rects.iter().any(|r| r.contains(p))
    }
    /// Floor area, square metres (the rectangles do not overlap).
    pub fn area_m2(&self) -> f32 {
        self.rects.iter().map(Rect::area_m2).sum()
    }
}

/// Orientation of the wall a door sits in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallAxis {
    /// The wall runs along world x (it separates rooms north and south of it).
    X,
    /// The wall runs along world y (it separates rooms east and west of it).
    Y,
}

/// A door opening (a gap in a wall, or an open-plan connection with no wall at all).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Door {
    /// Door id, unique in the scene.
    pub id: u32,
    /// The two rooms it connects; `None` for the outside.
    pub rooms: [Option<u32>; 2],
    /// Centre of the opening on the wall's centre line, metres.
    pub center_m: [f32; 2],
    /// Clear width of the opening, metres.
    pub width_m: f32,
    /// Orientation of the wall the opening is in.
    pub axis: WallAxis,
    /// An open-plan connection: the wall between the rooms is left out over this span.
    pub open_plan: bool,
    /// Index into [`Scene::storeys`] of the door's storey (0, and absent from the JSON, on the
    /// ground floor).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub storey: u32,
}

/// A solid thing with an instance id: a piece of structure, furniture or a wall feature.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// Instance id, unique in the scene, never 0.
    pub id: InstanceId,
    /// Category noun ("sofa", "dining table", or a structure category of [`category`]).
    pub category: String,
    /// The room it stands in, if any.
    pub room: Option<u32>,
    /// Reference position in the world (for furniture: centre of its footprint on the floor).
    pub position_m: [f32; 3],
    /// Heading of the object's front (+x of its own frame) about +Z from world +X, radians.
    pub yaw_rad: f32,
    /// Whether the agent collides with it (false for rugs, paintings, windows, ceilings).
    pub collides: bool,
    /// The primitives it is made of, posed in the world frame.
    pub parts: Vec<Part>,
}

/// One primitive of an object, posed in the world frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// Shape and size.
    pub shape: Shape,
    /// Centre of the shape in the world, metres.
    pub center_m: [f32; 3],
    /// Rotation about world +Z, radians (parts are always upright).
    pub yaw_rad: f32,
    /// Surface appearance.
    pub material: Material,
}

/// A primitive shape, centred on its part's `center_m`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A box with the given half extents along its own x, y, z (z is world up), metres.
    Box {
        /// Half extents, metres, all > 0.
        half_extents_m: [f32; 3],
    },
    /// An upright cylinder (axis = world +Z).
    Cylinder {
        /// Radius, metres, > 0.
        radius_m: f32,
        /// Half height, metres, > 0.
        half_height_m: f32,
    },
    /// World-frame triangles: [`Scene::meshes`]`[mesh]`. The part's `center_m` is the centre of
    /// the triangles' axis-aligned bounding box and `half_extents_m` its half size (each >= 0: a
    /// floor mesh may be flat), `yaw_rad` is 0. A consumer that needs only a conservative
    /// bound (band tests, landmark radii) treats it as that box; renderer, physics and the
    /// navigation grid use the triangles.
    Mesh {
        /// Index into [`Scene::meshes`].
        mesh: u32,
        /// Half extents of the world axis-aligned bounding box, metres, all >= 0.
        half_extents_m: [f32; 3],
    },
}

impl Shape {
    /// Half height along world Z, metres.
    pub fn half_height_m(&self) -> f32 {
        match *self {
            Shape::Box { half_extents_m } | Shape::Mesh { half_extents_m, .. } => half_extents_m[2],
            Shape::Cylinder { half_height_m, .. } => half_height_m,
        }
    }
}

/// A procedural surface pattern, evaluated by the renderer in world or object space.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pattern {
    /// Flat colour.
    Plain,
    /// Wooden floor planks.
    Planks,
    /// Square tiles with grout lines.
    Tiles,
    /// Painted plaster with faint roller noise.
    Paint,
    /// Woven fabric.
    Fabric,
    /// Generic value noise (stone, carpet).
    Noise,
    /// Glass / mirror: flat and bright.
    Glass,
}

/// Appearance of a part.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Base colour, sRGB 8-bit.
    pub rgb: [u8; 3],
    /// Procedural pattern.
    pub pattern: Pattern,
}

impl Material {
    /// A material from colour and pattern.
    pub const fn new(rgb: [u8; 3], pattern: Pattern) -> Self {
        Material { rgb, pattern }
    }
}

impl Scene {
    /// An empty scene with the given name and bounds (used by generators and importers).
    pub fn empty(name: impl Into<String>, bounds_m: Rect, wall_height_m: f32) -> Self {
        Scene {
            format: SCENE_FORMAT_TAG.to_string(),
            version: SCENE_FORMAT_VERSION,
            name: name.into(),
            seed: None,
            bounds_m,
            wall_height_m,
            rooms: Vec::new(),
            doors: Vec::new(),
            objects: Vec::new(),
            meshes: Vec::new(),
            storeys: Vec::new(),
            stairs: Vec::new(),
        }
    }

    /// The object with this instance id.
    pub fn object(&self, id: InstanceId) -> Option<&Object> {
        self.objects.iter().find(|o| o.id == id)
    }

    /// The room with this id.
    pub fn room(&self, id: u32) -> Option<&Room> {
        self.rooms.iter().find(|r| r.id == id)
    }

    /// The room containing the XY point, if any.
    pub fn room_at(&self, p: [f32; 2]) -> Option<&Room> {
        self.rooms.iter().find(|r| r.contains(p))
    }

    /// A table from instance id to object index: `lookup[id] = index + 1`, 0 = no object.
    pub fn instance_lookup(&self) -> Vec<u32> {
        let max = self.objects.iter().map(|o| o.id).max().unwrap_or(0) as usize;
        let mut lut = vec![0u32; max + 1];
        for (i, o) in self.objects.iter().enumerate() {
            lut[o.id as usize] = i as u32 + 1;
        }
        lut
    }

    /// Serialise to pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a Scene always serialises")
    }

    /// Parse and validate a scene file. Errors name the offending field.
    pub fn from_json(text: &str) -> Result<Scene> {
        // Check the version first so an old or future file says so instead of failing on a field.
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(text) {
            if let Some(found) = v.get("version").and_then(|x| x.as_u64()) {
                if found != SCENE_FORMAT_VERSION as u64 {
                    return Err(SceneError::Version {
                        found,
                        expected: SCENE_FORMAT_VERSION,
                    });
                }
            }
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        let scene: Scene = serde_path_to_error::deserialize(&mut *de).map_err(|e| SceneError::Parse {
            path: e.path().to_string(),
            message: e.inner().to_string(),
        })?;
        de.end().map_err(|e| SceneError::Parse {
            path: ".".to_string(),
            message: format!("trailing data after the JSON document: {e}"),
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Load a scene file from disk: our format, the peer "box house" format (detected by its
    /// `boxes` key), or a mesh file (`.glb`, `.gltf`, `.obj`: [`crate::import_scene_file`] with
    /// default options, i.e. a Y-up file).
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Scene> {
        let path = path.as_ref();
        if crate::import::is_mesh_file(path) {
            return crate::import_scene_file(path, &crate::ImportOptions::default());
        }
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.display().to_string(),
            error: source,
        })?;
        if crate::box_house::BoxHouse::looks_like(&text) {
            return Ok(crate::box_house::BoxHouse::from_json(&text)?.to_scene());
        }
        Scene::from_json(&text)
    }

    /// Write the scene as JSON.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json()).map_err(|source| SceneError::Io {
            path: path.display().to_string(),
            error: source,
        })
    }

    /// Whether the scene has more than one storey (then the agent's support height varies).
    pub fn is_multi_storey(&self) -> bool {
        self.storeys.len() > 1
    }

    /// Storeys: ground floor at 0, strictly increasing; rooms, doors and staircases refer to
    /// existing storeys, and each staircase climbs exactly to the next storey's floor.
    fn validate_storeys(&self) -> Result<()> {
        for (i, s) in self.storeys.iter().enumerate() {
            let prev = if i == 0 {
                None
            } else {
                Some(self.storeys[i - 1].floor_z_m)
            };
            let ok = s.floor_z_m.is_finite()
                && match prev {
                    None => s.floor_z_m == 0.0,
                    Some(p) => s.floor_z_m > p,
                };
            if !ok {
                return Err(SceneError::invalid(
                    format!("storeys[{i}].floor_z_m"),
                    format!(
                        "must be finite, 0 for the ground floor and increasing upwards, found {}",
                        s.floor_z_m
                    ),
                ));
            }
        }
        let n = self.storeys.len().max(1) as u32;
        for (i, r) in self.rooms.iter().enumerate() {
            if r.storey >= n {
                return Err(SceneError::invalid(
                    format!("rooms[{i}].storey"),
                    format!("refers to storey {}, the scene has {n}", r.storey),
                ));
            }
        }
        for (i, d) in self.doors.iter().enumerate() {
            if d.storey >= n {
                return Err(SceneError::invalid(
                    format!("doors[{i}].storey"),
                    format!("refers to storey {}, the scene has {n}", d.storey),
                ));
            }
        }
        for (i, st) in self.stairs.iter().enumerate() {
            let f = format!("stairs[{i}]");
            st.validate(&f)?;
            let from = st.from_storey as usize;
            if from + 1 >= self.storeys.len() {
                return Err(SceneError::invalid(
                    format!("{f}.from_storey"),
                    format!(
                        "a staircase needs a storey above storey {from}; the scene has {}",
                        self.storeys.len()
                    ),
                ));
            }
            let (z0, z1) = (self.storeys[from].floor_z_m, self.storeys[from + 1].floor_z_m);
            let first = st.flights[0].foot_m[2];
            let last = st.flights.last().map_or(0.0, |l| l.foot_m[2] + l.height_m());
            if (first - z0).abs() > 1e-4 || (last - z1).abs() > 1e-4 {
                return Err(SceneError::invalid(
                    format!("{f}.flights"),
                    format!("must climb from {z0} to {z1} m, found {first} to {last} m"),
                ));
            }
        }
        Ok(())
    }

    /// Check every invariant consumers rely on; the error names the first offending field.
    pub fn validate(&self) -> Result<()> {
        if self.format != SCENE_FORMAT_TAG {
            return Err(SceneError::invalid(
                "format",
                format!("must be \"{SCENE_FORMAT_TAG}\", found \"{}\"", self.format),
            ));
        }
        if self.version != SCENE_FORMAT_VERSION {
            return Err(SceneError::Version {
                found: self.version.into(),
                expected: SCENE_FORMAT_VERSION,
            });
        }
        check_rect("bounds_m", &self.bounds_m)?;
        check_pos("wall_height_m", self.wall_height_m)?;
        self.validate_storeys()?;
        let mut room_ids = std::collections::HashSet::new();
        for (i, r) in self.rooms.iter().enumerate() {
            if !room_ids.insert(r.id) {
                return Err(SceneError::invalid(
                    format!("rooms[{i}].id"),
                    format!("duplicate room id {}", r.id),
                ));
            }
            if r.rects.is_empty() {
                return Err(SceneError::invalid(format!("rooms[{i}].rects"), "must not be empty"));
            }
            for (j, rect) in r.rects.iter().enumerate() {
                let f = format!("rooms[{i}].rects[{j}]");
                check_rect(&f, rect)?;
                if !(in_rect(&self.bounds_m, rect.min_m) && in_rect(&self.bounds_m, rect.max_m)) {
                    return Err(SceneError::invalid(
                        f,
                        format!("{:?}..{:?} lies outside bounds_m", rect.min_m, rect.max_m),
                    ));
                }
            }
        }
        let check_room = |field: String, id: Option<u32>| -> Result<()> {
            match id {
                Some(id) if !room_ids.contains(&id) => {
                    Err(SceneError::invalid(field, format!("refers to unknown room {id}")))
                }
                _ => Ok(()),
            }
        };
        let mut door_ids = std::collections::HashSet::new();
        for (i, d) in self.doors.iter().enumerate() {
            if !door_ids.insert(d.id) {
                return Err(SceneError::invalid(
                    format!("doors[{i}].id"),
                    format!("duplicate door id {}", d.id),
                ));
            }
            for (k, r) in d.rooms.iter().enumerate() {
                check_room(format!("doors[{i}].rooms[{k}]"), *r)?;
            }
            check_finite2(&format!("doors[{i}].center_m"), d.center_m)?;
            if !in_rect(&self.bounds_m, d.center_m) {
                return Err(SceneError::invalid(
                    format!("doors[{i}].center_m"),
                    format!("{:?} lies outside bounds_m", d.center_m),
                ));
            }
            check_pos(&format!("doors[{i}].width_m"), d.width_m)?;
        }
        for (i, m) in self.meshes.iter().enumerate() {
            m.validate(&format!("meshes[{i}]"))?;
        }
        let mut ids = std::collections::HashSet::new();
        for (i, o) in self.objects.iter().enumerate() {
            if o.id == 0 {
                return Err(SceneError::invalid(
                    format!("objects[{i}].id"),
                    "0 is reserved for background",
                ));
            }
            if !ids.insert(o.id) {
                return Err(SceneError::invalid(
                    format!("objects[{i}].id"),
                    format!("duplicate instance id {}", o.id),
                ));
            }
            if o.category.trim().is_empty() {
                return Err(SceneError::invalid(
                    format!("objects[{i}].category"),
                    "must not be empty",
                ));
            }
            check_room(format!("objects[{i}].room"), o.room)?;
            check_finite3(&format!("objects[{i}].position_m"), o.position_m)?;
            check_finite(&format!("objects[{i}].yaw_rad"), o.yaw_rad)?;
            if o.parts.is_empty() {
                return Err(SceneError::invalid(format!("objects[{i}].parts"), "must not be empty"));
            }
            for (j, p) in o.parts.iter().enumerate() {
                let f = format!("objects[{i}].parts[{j}]");
                check_finite3(&format!("{f}.center_m"), p.center_m)?;
                check_finite(&format!("{f}.yaw_rad"), p.yaw_rad)?;
                match p.shape {
                    Shape::Box { half_extents_m } => {
                        for (k, h) in half_extents_m.iter().enumerate() {
                            check_pos(&format!("{f}.shape.half_extents_m[{k}]"), *h)?;
                        }
                    }
                    Shape::Cylinder {
                        radius_m,
                        half_height_m,
                    } => {
                        check_pos(&format!("{f}.shape.radius_m"), radius_m)?;
                        check_pos(&format!("{f}.shape.half_height_m"), half_height_m)?;
                    }
                    Shape::Mesh { mesh, half_extents_m } => {
                        let Some(m) = self.meshes.get(mesh as usize) else {
                            return Err(SceneError::invalid(
                                format!("{f}.shape.mesh"),
                                format!("refers to mesh {mesh}, the scene has {}", self.meshes.len()),
                            ));
                        };
                        if p.yaw_rad != 0.0 {
                            return Err(SceneError::invalid(
                                format!("{f}.yaw_rad"),
                                "must be 0 for a mesh part (its triangles are in the world frame)",
                            ));
                        }
                        for (k, h) in half_extents_m.iter().enumerate() {
                            if !(h.is_finite() && *h >= 0.0) {
                                return Err(SceneError::invalid(
                                    format!("{f}.shape.half_extents_m[{k}]"),
                                    format!("must be finite and >= 0, found {h}"),
                                ));
                            }
                        }
                        // consumers cull and band-test with the box: it must hold every vertex
                        if let Some((lo, hi)) = m.bounds_m() {
                            for k in 0..3 {
                                let tol = 1e-4 * (1.0 + p.center_m[k].abs() + half_extents_m[k]);
                                if lo[k] < p.center_m[k] - half_extents_m[k] - tol
                                    || hi[k] > p.center_m[k] + half_extents_m[k] + tol
                                {
                                    return Err(SceneError::invalid(
                                        format!("{f}.shape.half_extents_m[{k}]"),
                                        format!(
                                            "the box does not hold mesh {mesh} (vertices span [{}, {}])",
                                            lo[k], hi[k]
                                        ),
                                    ));
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

/// Largest magnitude of any coordinate, size or angle in a scene file. Beyond it f32 positions lose
/// millimetres (at 10 km one ulp is about 1 mm) and the renderer's and grid's arithmetic breaks down, so a
/// larger value is a broken file, not a big building.
pub const MAX_SCENE_MAGNITUDE: f32 = 1.0e4;

fn check_finite(field: &str, v: f32) -> Result<()> {
    if v.is_finite() && v.abs() <= MAX_SCENE_MAGNITUDE {
        Ok(())
    } else {
        Err(SceneError::invalid(
            field,
            format!("must be finite and within +-{MAX_SCENE_MAGNITUDE}, found {v}"),
        ))
    }
}

fn check_pos(field: &str, v: f32) -> Result<()> {
    if v.is_finite() && v > 0.0 && v <= MAX_SCENE_MAGNITUDE {
        Ok(())
    } else {
        Err(SceneError::invalid(
            field,
            format!("must be finite, > 0 and <= {MAX_SCENE_MAGNITUDE}, found {v}"),
        ))
    }
}

/// Whether `p` lies in `r` grown by 1 mm (rounding of generated or hand-written coordinates).
fn in_rect(r: &Rect, p: [f32; 2]) -> bool {
    const TOL_M: f32 = 1e-3;
    (0..2).all(|k| p[k] >= r.min_m[k] - TOL_M && p[k] <= r.max_m[k] + TOL_M)
}

fn check_finite2(field: &str, v: [f32; 2]) -> Result<()> {
    v.iter()
        .enumerate()
        .try_for_each(|(k, x)| check_finite(&format!("{field}[{k}]"), *x))
}

fn check_finite3(field: &str, v: [f32; 3]) -> Result<()> {
    v.iter()
        .enumerate()
        .try_for_each(|(k, x)| check_finite(&format!("{field}[{k}]"), *x))
}

fn check_rect(field: &str, r: &Rect) -> Result<()> {
    check_finite2(&format!("{field}.min_m"), r.min_m)?;
    check_finite2(&format!("{field}.max_m"), r.max_m)?;
    if r.max_m[0] <= r.min_m[0] || r.max_m[1] <= r.min_m[1] {
        return Err(SceneError::invalid(field, "max_m must exceed min_m on both axes"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Scene {
        let mut s = Scene::empty("t", Rect::new([0.0, 0.0], [4.0, 3.0]), 2.6);
        s.rooms.push(Room {
            id: 0,
            kind: RoomKind::Kitchen,
            name: "kitchen".into(),
            rects: vec![Rect::new([0.0, 0.0], [4.0, 3.0])],
            storey: 0,
        });
        s.objects.push(Object {
            id: 1,
            category: "floor".into(),
            room: Some(0),
            position_m: [2.0, 1.5, 0.0],
            yaw_rad: 0.0,
            collides: false,
            parts: vec![Part {
                shape: Shape::Box {
                    half_extents_m: [2.0, 1.5, 0.025],
                },
                center_m: [2.0, 1.5, -0.025],
                yaw_rad: 0.0,
                material: Material::new([150, 100, 60], Pattern::Planks),
            }],
        });
        s
    }

    #[test]
    fn json_round_trip_is_identity() {
        let s = tiny();
        let back = Scene::from_json(&s.to_json()).unwrap();
        assert_eq!(s, back);
    }

    #[test]
    fn bad_field_is_named() {
        let text = tiny()
            .to_json()
            .replace("\"half_extents_m\": [\n", "\"half_extents_m\": [\n -1.0,\n");
        let err = Scene::from_json(&text).unwrap_err().to_string();
        assert!(err.contains("objects[0].parts[0].shape"), "{err}");
        let mut s = tiny();
        s.objects[0].parts[0].shape = Shape::Box {
            half_extents_m: [2.0, -1.0, 0.1],
        };
        let err = Scene::from_json(&s.to_json()).unwrap_err().to_string();
        assert!(err.contains("objects[0].parts[0].shape.half_extents_m[1]"), "{err}");
    }

    #[test]
    fn truncated_file_is_an_error_not_a_panic() {
        let text = tiny().to_json();
        for cut in [0, 1, text.len() / 3, text.len() / 2, text.len() - 2] {
            assert!(Scene::from_json(&text[..cut]).is_err());
        }
    }

    #[test]
    fn wrong_version_is_reported_as_such() {
        let text = tiny().to_json().replace("\"version\": 1", "\"version\": 7");
        match Scene::from_json(&text) {
            Err(SceneError::Version { found: 7, expected: 1 }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_version_beyond_32_bits_is_reported_as_found() {
        let text = tiny().to_json().replace("\"version\": 1", "\"version\": 4294967297");
        match Scene::from_json(&text) {
            Err(SceneError::Version {
                found: 4_294_967_297,
                expected: 1,
            }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn trailing_data_after_the_document_is_an_error() {
        let text = tiny().to_json();
        for tail in ["garbage here", "{}", "1"] {
            let err = Scene::from_json(&format!("{text}\n{tail}")).unwrap_err().to_string();
            assert!(err.contains("trailing data"), "{tail}: {err}");
        }
        // whitespace after the document is not data
        Scene::from_json(&format!("{text}\n\n")).unwrap();
    }

    /// Finite values far beyond any building (f32 geometry degrades) and rooms or doors outside the
    /// scene's own bounds are errors naming the field.
    #[test]
    fn absurd_sizes_and_outlying_rooms_and_doors_are_named() {
        let door = Door {
            id: 4,
            rooms: [Some(0), None],
            center_m: [4.0, 1.5],
            width_m: 0.9,
            axis: WallAxis::Y,
            open_plan: false,
            storey: 0,
        };
        let mut ok = tiny();
        ok.doors.push(door.clone());
        Scene::from_json(&ok.to_json()).unwrap();
        type Edit = Box<dyn Fn(&mut Scene)>;
        let cases: Vec<(Edit, &str)> = vec![
            (Box::new(|s| s.bounds_m.max_m[0] = 1e30), "bounds_m.max_m[0]"),
            (Box::new(|s| s.wall_height_m = 2e4), "wall_height_m"),
            (Box::new(|s| s.objects[0].yaw_rad = 1e30), "objects[0].yaw_rad"),
            (Box::new(|s| s.rooms[0].rects[0].max_m[1] = 3.5), "rooms[0].rects[0]"),
            (Box::new(|s| s.doors[0].center_m = [4.5, 1.5]), "doors[0].center_m"),
            (Box::new(move |s| s.doors.push(door.clone())), "doors[1].id"),
        ];
        for (edit, field) in cases {
            let mut s = ok.clone();
            edit(&mut s);
            let err = Scene::from_json(&s.to_json()).unwrap_err().to_string();
            assert!(err.contains(&format!("`{field}`")), "{field}: {err}");
        }
    }

    #[test]
    fn unknown_room_reference_is_rejected() {
        let mut s = tiny();
        s.objects[0].room = Some(9);
        let err = Scene::from_json(&s.to_json()).unwrap_err().to_string();
        assert!(
            err.contains("objects[0].room") && err.contains("unknown room 9"),
            "{err}"
        );
    }
}
