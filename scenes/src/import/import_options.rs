//! [`ImportOptions`]: how a mesh file's frame maps onto the world frame.

/// Which axis of the file points up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum UpAxis {
    /// +Y up (the glTF convention; Habitat, HM3D, MP3D `.glb`, most OBJ exporters): file
    /// `(x, y, z)` becomes world `(x, -z, y)`, the inverse of our glb exporter's change.
    #[default]
    Y,
    /// +Z up, already our world frame (DESIGN §2): coordinates are kept.
    Z,
}

impl UpAxis {
    /// File coordinates to world (Z up); a proper rotation, so windings are kept.
    pub fn to_world(self, p: [f32; 3]) -> [f32; 3] {
        match self {
            UpAxis::Y => [p[0], -p[2], p[1]],
            UpAxis::Z => p,
        }
    }
}

/// Options of [`crate::import_gltf`], [`crate::import_obj`] and [`crate::import_scene_file`].
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// The file's up axis (default [`UpAxis::Y`], glTF's convention).
    pub up_axis: UpAxis,
    /// Added to every world position after the axis change, metres: the agent walks on the
    /// plane z = 0, so a scan whose floor is at another height needs a shift.
    pub offset_m: [f32; 3],
    /// Scene name (default: the file stem).
    pub name: Option<String>,
    /// Category of objects the file gives no name or label to.
    pub default_category: String,
    /// glTF only: keep `COLOR_0` as its 8-bit values (no base-colour factor, no linear-to-sRGB
    /// conversion), for semantic meshes whose vertex colours are object keys
    /// ([`crate::import::import_hm3d_semantic`]). Default `false`.
    pub raw_vertex_colors: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            up_axis: UpAxis::Y,
            offset_m: [0.0; 3],
            name: None,
            default_category: "mesh".to_string(),
            raw_vertex_colors: false,
        }
    }
}

impl ImportOptions {
    /// File point to world: axis change, then offset.
    pub fn to_world(&self, p: [f32; 3]) -> [f32; 3] {
        let w = self.up_axis.to_world(p);
        std::array::from_fn(|k| w[k] + self.offset_m[k])
    }
}
