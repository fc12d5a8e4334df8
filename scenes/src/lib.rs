//! `gvln-scenes`: procedural houses as plain data.
//!
//! A [`Scene`] holds rooms, doors and objects (structure included) made of primitive [`Part`]s
//! posed in the world frame (Z up, metres, radians; DESIGN §2). It has no physics and no
//! rendering: `gvln-sim` builds both from it. [`TriMesh`] triangulates a scene for renderers and
//! exporters; [`BoxHouse`] reads the peer benchmarks' scene format; [`import`] reads scanned or
//! authored meshes (glTF/GLB, OBJ+MTL) into scenes of [`SceneMesh`] parts.
#![warn(missing_docs)]

pub mod box_house;
pub mod catalog;
pub mod error;
pub mod export;
pub mod gen;
pub mod import;
pub mod mesh;
pub mod mesh_texture;
pub mod scene;
pub mod scene_mesh;
pub mod staircase;

pub use box_house::BoxHouse;
pub use error::{Result, SceneError};
pub use export::{to_glb, to_mjcf};
pub use gen::{HouseGenerator, HouseSpec};
pub use import::{import_gltf, import_obj, import_scene_file, ImportOptions, UpAxis};
pub use mesh::TriMesh;
pub use mesh_texture::MeshTexture;
pub use scene::{
    category, Door, InstanceId, Material, Object, Part, Pattern, Rect, Room, RoomKind, Scene, Shape, Storey, WallAxis,
    SCENE_FORMAT_TAG, SCENE_FORMAT_VERSION,
};
pub use scene_mesh::SceneMesh;
pub use staircase::{Flight, Landing, Staircase};

/// Everything a consumer usually needs.
pub mod prelude {
    pub use crate::{
        HouseGenerator, HouseSpec, Material, Object, Part, Pattern, Rect, Room, RoomKind, Scene, SceneError, Shape,
        TriMesh,
    };
}
