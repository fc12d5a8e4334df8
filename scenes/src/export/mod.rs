//! Exporters: glTF 2.0 binary ([`to_glb`]) and MuJoCo MJCF ([`to_mjcf`]).

pub mod glb;
pub mod mjcf;

pub use glb::to_glb;
pub use mjcf::to_mjcf;
