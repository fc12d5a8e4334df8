//! [`MountedCamera`]: a camera's intrinsics plus its mount on the agent.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::math::Pose;
use crate::render::CameraSpec;
use crate::sensor::camera_mount::CameraMount;

/// One camera of a rig: a name, where it is mounted and its pinhole intrinsics.
///
/// `base_from_camera` (optical frame -> agent base frame) is derived from the mount by
/// [`CameraMount::base_from_camera`] at construction and cached; fields are read-only so the two
/// never disagree. Serialized as `{uuid, mount: {...}, width_px, height_px, fx_px, fy_px, cx_px,
/// cy_px, near_m, far_m}`; deserializing validates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MountedCameraConfig", into = "MountedCameraConfig")]
pub struct MountedCamera {
    uuid: String,
    mount: CameraMount,
    spec: CameraSpec,
    base_from_camera: Pose,
}

impl MountedCamera {
    /// A camera named `uuid` (non-empty) with `spec` mounted at `mount`. Errors name the bad field.
    pub fn new(uuid: impl Into<String>, mount: CameraMount, spec: CameraSpec) -> Result<Self> {
        let uuid = uuid.into();
        if uuid.trim().is_empty() {
            return Err(SimError::config("uuid", "must not be empty"));
        }
        mount.validate()?;
        spec.validate()?;
        Ok(MountedCamera {
            base_from_camera: mount.base_from_camera(),
            uuid,
            mount,
            spec,
        })
    }

    /// The camera's name (`"left"`, `"front"`, ...), unique within its rig.
    pub fn uuid(&self) -> &str {
        &self.uuid
    }

    /// Where the camera is mounted.
    pub fn mount(&self) -> &CameraMount {
        &self.mount
    }

    /// Pinhole intrinsics and clip planes.
    pub fn spec(&self) -> &CameraSpec {
        &self.spec
    }

    /// Optical frame (x right, y down, z forward) -> agent base frame (x forward, y left, z up).
    pub fn base_from_camera(&self) -> &Pose {
        &self.base_from_camera
    }
}

/// The serialized form of a [`MountedCamera`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MountedCameraConfig {
    uuid: String,
    mount: CameraMount,
    width_px: u32,
    height_px: u32,
    fx_px: f32,
    fy_px: f32,
    cx_px: f32,
    cy_px: f32,
    near_m: f32,
    far_m: f32,
}

impl TryFrom<MountedCameraConfig> for MountedCamera {
    type Error = SimError;

    fn try_from(c: MountedCameraConfig) -> Result<Self> {
        let spec = CameraSpec {
            width_px: c.width_px,
            height_px: c.height_px,
            fx_px: c.fx_px,
            fy_px: c.fy_px,
            cx_px: c.cx_px,
            cy_px: c.cy_px,
            near_m: c.near_m,
            far_m: c.far_m,
        };
        MountedCamera::new(c.uuid, c.mount, spec)
    }
}

impl From<MountedCamera> for MountedCameraConfig {
    fn from(m: MountedCamera) -> Self {
        let s = m.spec;
        MountedCameraConfig {
            uuid: m.uuid,
            mount: m.mount,
            width_px: s.width_px,
            height_px: s.height_px,
            fx_px: s.fx_px,
            fy_px: s.fy_px,
            cx_px: s.cx_px,
            cy_px: s.cy_px,
            near_m: s.near_m,
            far_m: s.far_m,
        }
    }
}
