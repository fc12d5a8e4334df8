//! The peer benchmark "box house" format (`shared/peers/box_house.json`): axis-aligned boxes plus
//! the robot spec, camera poses and drive schedule the pybullet and MuJoCo scripts use.

use serde::Deserialize;

use crate::error::{Result, SceneError};
use crate::scene::{category, Material, Object, Part, Pattern, Rect, Scene, Shape, MAX_SCENE_MAGNITUDE};

/// The whole peer file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxHouse {
    /// Scene name.
    pub name: String,
    /// Generator seed of the peer script.
    pub seed: u64,
    /// Units, as free text for the reader (the file is in metres, seconds and radians, except `yaw_deg`
    /// and `hfov_deg`).
    pub units: String,
    /// Frame, as free text for the reader (z up, x east, y north, origin at the outer south-west corner).
    pub frame: String,
    /// Footprint size (x, y), metres, with the origin at the outer south-west corner.
    pub footprint: [f32; 2],
    /// Wall thickness the generator used, metres (the walls themselves are in `boxes`).
    pub wall_thickness: f32,
    /// Wall height, metres.
    pub wall_height: f32,
    /// Door width the generator used, metres (the openings are gaps between the wall boxes).
    pub door_width: f32,
    /// Camera settings shared by the peers.
    pub camera: BoxHouseCamera,
    /// Robot and drive schedule.
    pub robot: BoxHouseRobot,
    /// The boxes (floor, ceiling, walls, furniture).
    pub boxes: Vec<BoxHouseBox>,
    /// Eye poses the render benchmarks cycle through.
    pub camera_poses: Vec<BoxHouseCameraPose>,
}

/// Camera settings of the peer benchmarks.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxHouseCamera {
    /// Eye height, metres.
    pub height: f32,
    /// Horizontal field of view, degrees (file format; converted at the boundary).
    pub hfov_deg: f32,
    /// Near plane, metres.
    pub near: f32,
    /// Far plane, metres.
    pub far: f32,
}

/// The peers' robot and drive schedule.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxHouseRobot {
    /// Collision shape; only `cylinder` exists in the peer scripts.
    pub shape: String,
    /// Cylinder radius, metres.
    pub radius: f32,
    /// Cylinder height, metres.
    pub height: f32,
    /// Mass, kg (the peers' dynamics; gvln's physics bench derives its acceleration limits from it).
    pub mass: f32,
    /// Gap between the cylinder's bottom and the floor, metres.
    pub z_clearance: f32,
    /// Friction coefficient of the robot against the boxes (the peers' contacts; gvln's kinematic
    /// agent slides along walls without friction).
    pub contact_friction: f32,
    /// Largest planar force of the peers' velocity servos, N.
    #[serde(rename = "max_force_N")]
    pub max_force_n: f32,
    /// Largest yaw torque of the peers' velocity servo, N m.
    #[serde(rename = "max_yaw_torque_Nm")]
    pub max_yaw_torque_nm: f32,
    /// Start pose.
    pub start: BoxHouseStart,
    /// Physics step, seconds.
    pub dt: f64,
    /// Forward speed, m/s.
    pub v: f32,
    /// The yaw rate switches every this many seconds.
    pub yaw_rate_period_s: f64,
    /// Yaw rates cycled through, rad/s.
    pub yaw_rates: Vec<f32>,
}

/// Start pose of the robot.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxHouseStart {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// Heading, radians.
    pub yaw: f32,
}

/// One axis-aligned box.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxHouseBox {
    /// Box id in the file.
    pub id: u32,
    /// `floor`, `ceiling`, `wall` or `furniture`.
    pub kind: String,
    /// Centre, metres.
    pub center: [f32; 3],
    /// Half extents, metres.
    pub half_extents: [f32; 3],
    /// Colour, linear floats in [0, 1].
    pub rgb: [f32; 3],
}

/// A camera eye pose.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxHouseCameraPose {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// Eye height, metres.
    pub z: f32,
    /// Heading in degrees (file format; use [`BoxHouseCameraPose::yaw_rad`]).
    pub yaw_deg: f32,
}

impl BoxHouseCameraPose {
    /// Heading in radians.
    pub fn yaw_rad(&self) -> f32 {
        self.yaw_deg.to_radians()
    }
}

impl BoxHouse {
    /// Whether a JSON text is in this format (it has a top-level `boxes`, `footprint` or `camera_poses`).
    pub fn looks_like(text: &str) -> bool {
        // keys only the peer format has; text that is not JSON at all goes by the same keys, so a
        // truncated peer file is reported against the peer format
        const KEYS: [&str; 3] = ["boxes", "footprint", "camera_poses"];
        // a file with our format's `format` tag is a scene file, whatever stray keys it has
        match serde_json::from_str::<serde_json::Value>(text) {
            Ok(v) => v.get("format").is_none() && KEYS.iter().any(|k| v.get(k).is_some()),
            Err(_) => !text.contains("\"format\"") && KEYS.iter().any(|k| text.contains(&format!("\"{k}\""))),
        }
    }

    /// Parse the peer file; errors name the field.
    pub fn from_json(text: &str) -> Result<BoxHouse> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let bh: BoxHouse = serde_path_to_error::deserialize(&mut *de).map_err(|e| SceneError::Parse {
            path: e.path().to_string(),
            message: e.inner().to_string(),
        })?;
        de.end().map_err(|e| SceneError::Parse {
            path: ".".to_string(),
            message: format!("trailing data after the JSON document: {e}"),
        })?;
        bh.validate()?;
        Ok(bh)
    }

    /// Checks what serde cannot: finite, positive sizes; colours in [0, 1]; known kinds; box ids
    /// unique and below 65535 (instance id = id + 1 must fit 16 bits and not be the background's 0);
    /// a usable camera (positive height and near plane, far beyond near, field of view in (0, 180)
    /// degrees) and robot (positive sizes, step and period; finite start, speed and yaw rates);
    /// finite camera poses; and that the boxes make a valid [`Scene`]. The error names the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: String, reason: String| Err(SceneError::Invalid { field, reason });
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        if !(finite(&self.footprint) && self.footprint.iter().all(|&v| v > 0.0)) {
            return bad(
                "footprint".into(),
                format!("must be finite and > 0, found {:?}", self.footprint),
            );
        }
        let positive = |field: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                bad(field.into(), format!("must be finite and > 0, found {v}"))
            }
        };
        // sizes beyond the scene format's limit are a broken file (see MAX_SCENE_MAGNITUDE)
        let length = |field: &str, v: f32| -> Result<()> {
            if v.is_finite() && v > 0.0 && v <= MAX_SCENE_MAGNITUDE {
                Ok(())
            } else {
                bad(
                    field.into(),
                    format!("must be finite, > 0 and <= {MAX_SCENE_MAGNITUDE} m, found {v}"),
                )
            }
        };
        length("footprint[0]", self.footprint[0])?;
        length("footprint[1]", self.footprint[1])?;
        length("wall_thickness", self.wall_thickness)?;
        length("wall_height", self.wall_height)?;
        length("door_width", self.door_width)?;
        let c = &self.camera;
        positive("camera.height", c.height.into())?;
        positive("camera.near", c.near.into())?;
        if !(c.hfov_deg.is_finite() && c.hfov_deg > 0.0 && c.hfov_deg < 180.0) {
            return bad(
                "camera.hfov_deg".into(),
                format!("must be in (0, 180) degrees, found {}", c.hfov_deg),
            );
        }
        if !(c.far.is_finite() && c.far > c.near) {
            return bad(
                "camera.far".into(),
                format!("must be finite and beyond camera.near ({}), found {}", c.near, c.far),
            );
        }
        let r = &self.robot;
        if r.shape != "cylinder" {
            return bad(
                "robot.shape".into(),
                format!("{:?} is not supported (the peers' robot is a \"cylinder\")", r.shape),
            );
        }
        length("robot.radius", r.radius)?;
        length("robot.height", r.height)?;
        positive("robot.mass", r.mass.into())?;
        positive("robot.max_force_N", r.max_force_n.into())?;
        positive("robot.max_yaw_torque_Nm", r.max_yaw_torque_nm.into())?;
        for (field, v) in [
            ("robot.z_clearance", r.z_clearance),
            ("robot.contact_friction", r.contact_friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field.into(), format!("must be finite and >= 0, found {v}"));
            }
        }
        positive("robot.dt", r.dt)?;
        positive("robot.yaw_rate_period_s", r.yaw_rate_period_s)?;
        if !r.v.is_finite() {
            return bad("robot.v".into(), format!("must be finite, found {}", r.v));
        }
        if !finite(&[r.start.x, r.start.y, r.start.yaw]) {
            return bad("robot.start".into(), format!("must be finite, found {:?}", r.start));
        }
        if r.yaw_rates.is_empty() || !finite(&r.yaw_rates) {
            return bad(
                "robot.yaw_rates".into(),
                format!("must be a non-empty list of finite rates, found {:?}", r.yaw_rates),
            );
        }
        if self.boxes.is_empty() {
            return bad("boxes".into(), "is empty".into());
        }
        let mut ids = std::collections::BTreeSet::new();
        for (i, b) in self.boxes.iter().enumerate() {
            let f = |name: &str| format!("boxes[{i}].{name}");
            if b.id >= u16::MAX as u32 {
                return bad(f("id"), format!("{} must be < 65535", b.id));
            }
            if !ids.insert(b.id) {
                return bad(f("id"), format!("{} repeats an earlier box's id", b.id));
            }
            if !matches!(b.kind.as_str(), "floor" | "ceiling" | "wall" | "furniture") {
                return bad(
                    f("kind"),
                    format!("{:?} is not one of floor, ceiling, wall, furniture", b.kind),
                );
            }
            if !finite(&b.center) {
                return bad(f("center"), format!("must be finite, found {:?}", b.center));
            }
            if !(finite(&b.half_extents) && b.half_extents.iter().all(|&v| v > 0.0 && v <= MAX_SCENE_MAGNITUDE)) {
                return bad(
                    f("half_extents"),
                    format!(
                        "must be finite, > 0 and <= {MAX_SCENE_MAGNITUDE} m, found {:?}",
                        b.half_extents
                    ),
                );
            }
            // the footprint is the outer extent: every box lies inside it (1 mm for rounding)
            const TOL_M: f32 = 1e-3;
            if (0..2).any(|k| {
                b.center[k] - b.half_extents[k] < -TOL_M || b.center[k] + b.half_extents[k] > self.footprint[k] + TOL_M
            }) {
                return bad(
                    f("center"),
                    format!(
                        "the box {:?} +- {:?} reaches outside the footprint [0, {}] x [0, {}]",
                        b.center, b.half_extents, self.footprint[0], self.footprint[1]
                    ),
                );
            }
            if !b.rgb.iter().all(|c| (0.0..=1.0).contains(c)) {
                return bad(f("rgb"), format!("must be in [0, 1], found {:?}", b.rgb));
            }
        }
        for (i, p) in self.camera_poses.iter().enumerate() {
            if !finite(&[p.x, p.y, p.z, p.yaw_deg]) {
                return bad(format!("camera_poses[{i}]"), format!("must be finite, found {p:?}"));
            }
            if p.yaw_deg.abs() > 360.0 {
                return bad(
                    format!("camera_poses[{i}].yaw_deg"),
                    format!("must be within +-360 degrees, found {}", p.yaw_deg),
                );
            }
            if !(p.z > 0.0 && p.z < self.wall_height) {
                return bad(
                    format!("camera_poses[{i}].z"),
                    format!(
                        "must be between the floor (0) and the ceiling ({} m), found {}",
                        self.wall_height, p.z
                    ),
                );
            }
            if !(0.0..=self.footprint[0]).contains(&p.x) || !(0.0..=self.footprint[1]).contains(&p.y) {
                return bad(
                    format!("camera_poses[{i}]"),
                    format!("({}, {}) lies outside the footprint", p.x, p.y),
                );
            }
        }
        self.to_scene().validate()
    }

    /// Read the peer file from disk.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<BoxHouse> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.display().to_string(),
            error: source,
        })?;
        Self::from_json(&text)
    }

    /// The boxes as a [`Scene`]: one object per box, instance id = box id + 1, categories from
    /// `kind` (furniture boxes become category "box"). No rooms: the file has none.
    pub fn to_scene(&self) -> Scene {
        let bounds = Rect::new([0.0, 0.0], self.footprint);
        let mut scene = Scene::empty(self.name.clone(), bounds, self.wall_height);
        scene.seed = Some(self.seed);
        for b in &self.boxes {
            let rgb = b.rgb.map(|c| (c * 255.0).round() as u8);
            let (cat, pattern, collides) = match b.kind.as_str() {
                "floor" => (category::FLOOR, Pattern::Planks, false),
                "ceiling" => (category::CEILING, Pattern::Plain, false),
                "wall" => (category::WALL, Pattern::Paint, true),
                _ => ("box", Pattern::Plain, true),
            };
            scene.objects.push(Object {
                id: (b.id + 1) as u16,
                category: cat.to_string(),
                room: None,
                position_m: b.center,
                yaw_rad: 0.0,
                collides,
                parts: vec![Part {
                    shape: Shape::Box {
                        half_extents_m: b.half_extents,
                    },
                    center_m: b.center,
                    yaw_rad: 0.0,
                    material: Material::new(rgb, pattern),
                }],
            });
        }
        scene
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn peer_file() -> String {
        let p = concat!(env!("CARGO_MANIFEST_DIR"), "/data/box_house.json");
        std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{p}: {e}"))
    }

    #[test]
    fn peer_box_house_loads_as_a_valid_scene() {
        let text = peer_file();
        assert!(BoxHouse::looks_like(&text));
        let bh = BoxHouse::from_json(&text).unwrap();
        let scene = bh.to_scene();
        scene.validate().unwrap();
        assert_eq!(scene.objects.len(), 56);
        assert_eq!(scene.objects.iter().filter(|o| o.category == "wall").count(), 14);
        assert_eq!(bh.camera_poses.len(), 50);
    }

    #[test]
    fn malformed_box_is_named() {
        let text = r#"{"name":"x","seed":1,"units":"m","frame":"z up","footprint":[1,1],"wall_thickness":0.1,
            "wall_height":2.6,"door_width":0.9,
            "camera":{"height":1.25,"hfov_deg":90,"near":0.05,"far":20},
            "robot":{"shape":"cylinder","mass":20,"z_clearance":0.02,"contact_friction":0.1,"max_force_N":500,
                     "max_yaw_torque_Nm":50,"radius":0.18,"height":1.2,"start":{"x":0,"y":0,"yaw":0},"dt":0.0166,
                     "v":0.5,"yaw_rate_period_s":2,"yaw_rates":[1]},
            "boxes":[{"id":0,"kind":"floor","center":[0,0],"half_extents":[1,1,1],"rgb":[0,0,0]}],
            "camera_poses":[]}"#;
        let err = BoxHouse::from_json(text).unwrap_err().to_string();
        assert!(err.contains("boxes[0].center"), "{err}");
    }

    /// Values serde accepts but the scene cannot use are errors naming the field, not clamped or
    /// wrapped: colours outside [0, 1], non-positive or overflowing sizes, ids whose instance id
    /// would not fit 16 bits, repeated ids, unknown kinds, no boxes.
    #[test]
    fn out_of_range_values_are_named() {
        let file = |boxes: &str, footprint: &str| {
            format!(
                r#"{{"name":"x","seed":1,"units":"m","frame":"z up","footprint":{footprint},
                "wall_thickness":0.1,"wall_height":2.6,"door_width":0.9,
                "camera":{{"height":1.25,"hfov_deg":90,"near":0.05,"far":20}},
                "robot":{{"shape":"cylinder","mass":20,"z_clearance":0.02,"contact_friction":0.1,
                         "max_force_N":500,"max_yaw_torque_Nm":50,"radius":0.18,"height":1.2,"start":{{"x":0,"y":0,"yaw":0}},"dt":0.0166,
                         "v":0.5,"yaw_rate_period_s":2,"yaw_rates":[1]}},
                "boxes":[{boxes}],"camera_poses":[]}}"#
            )
        };
        let good = r#"{"id":0,"kind":"floor","center":[1,1,-0.05],"half_extents":[1,1,0.05],"rgb":[0.5,0.5,0.5]}"#;
        BoxHouse::from_json(&file(good, "[2,2]")).unwrap();
        let cases = [
            (good.replace("[0.5,0.5,0.5]", "[1.5,0.5,0.5]"), "boxes[0].rgb"),
            (good.replace("[1,1,0.05]", "[1,0,0.05]"), "boxes[0].half_extents"),
            (good.replace("[1,1,0.05]", "[1,1e39,0.05]"), "boxes[0].half_extents"),
            // finite but beyond any building: f32 geometry at 1e30 m loses the floor
            (good.replace("[1,1,0.05]", "[1,1,1e30]"), "boxes[0].half_extents"),
            // the footprint is the outer extent
            (good.replace("[1,1,-0.05]", "[1.5,1,-0.05]"), "boxes[0].center"),
            (good.replace("\"id\":0", "\"id\":65535"), "boxes[0].id"),
            (good.replace("floor", "sofa"), "boxes[0].kind"),
            (format!("{good},{good}"), "boxes[1].id"),
            (String::new(), "boxes"),
        ];
        for (boxes, field) in cases {
            let err = BoxHouse::from_json(&file(&boxes, "[2,2]")).unwrap_err().to_string();
            // (1e39 is rejected by serde at `half_extents[1]` or, with other serde_json features in
            // the build, read as inf and rejected by the check)
            assert!(err.contains(&format!("`{field}")), "{boxes}: {err}");
        }
        let err = BoxHouse::from_json(&file(good, "[2,-2]")).unwrap_err().to_string();
        assert!(err.contains("`footprint`"), "{err}");
        // the camera and robot the peer scripts read are checked as strictly as the boxes
        let base = file(good, "[2,2]");
        for (from, to, field) in [
            ("\"hfov_deg\":90", "\"hfov_deg\":0", "camera.hfov_deg"),
            ("\"hfov_deg\":90", "\"hfov_deg\":-90", "camera.hfov_deg"),
            ("\"hfov_deg\":90", "\"hfov_deg\":180", "camera.hfov_deg"),
            ("\"near\":0.05", "\"near\":-1", "camera.near"),
            ("\"far\":20", "\"far\":0.01", "camera.far"),
            ("\"height\":1.25", "\"height\":0", "camera.height"),
            ("\"radius\":0.18", "\"radius\":-1", "robot.radius"),
            ("\"height\":1.2,", "\"height\":0,", "robot.height"),
            ("\"dt\":0.0166", "\"dt\":0", "robot.dt"),
            (
                "\"yaw_rate_period_s\":2",
                "\"yaw_rate_period_s\":-2",
                "robot.yaw_rate_period_s",
            ),
            ("\"yaw_rates\":[1]", "\"yaw_rates\":[]", "robot.yaw_rates"),
            ("\"shape\":\"cylinder\"", "\"shape\":\"sphere\"", "robot.shape"),
            ("\"mass\":20", "\"mass\":-20", "robot.mass"),
            ("\"max_force_N\":500", "\"max_force_N\":0", "robot.max_force_N"),
            (
                "\"contact_friction\":0.1",
                "\"contact_friction\":-0.1",
                "robot.contact_friction",
            ),
            ("\"wall_thickness\":0.1", "\"wall_thickness\":-1", "wall_thickness"),
            ("\"door_width\":0.9", "\"door_width\":0", "door_width"),
            ("\"wall_height\":2.6", "\"wall_height\":1e30", "wall_height"),
            ("\"footprint\":[2,2]", "\"footprint\":[1e30,2]", "footprint[0]"),
            (
                "\"camera_poses\":[]",
                "\"camera_poses\":[{\"x\":1,\"y\":1,\"z\":-1,\"yaw_deg\":0}]",
                "camera_poses[0].z",
            ),
            (
                "\"camera_poses\":[]",
                "\"camera_poses\":[{\"x\":1,\"y\":1,\"z\":1,\"yaw_deg\":1e30}]",
                "camera_poses[0].yaw_deg",
            ),
            (
                "\"camera_poses\":[]",
                "\"camera_poses\":[{\"x\":5,\"y\":1,\"z\":1,\"yaw_deg\":0}]",
                "camera_poses[0]",
            ),
        ] {
            assert!(base.contains(from), "{from}");
            let err = BoxHouse::from_json(&base.replacen(from, to, 1))
                .unwrap_err()
                .to_string();
            assert!(err.contains(&format!("`{field}`")), "{to}: {err}");
        }
        // a truncated peer file is reported against the peer format, not ours
        let cut = &file(good, "[2,2]")[..60];
        assert!(BoxHouse::looks_like(cut));
    }

    /// What the peer scripts read must be there and well-typed, and nothing else may be: a typo'd or
    /// extra key, or a second document after the first, is an error, not ignored.
    #[test]
    fn unknown_keys_wrong_types_and_trailing_data_are_errors() {
        let text = peer_file();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let with = |f: &dyn Fn(&mut serde_json::Value)| {
            let mut w = v.clone();
            f(&mut w);
            BoxHouse::from_json(&w.to_string()).unwrap_err().to_string()
        };
        let err = with(&|w| w["wall_thickness"] = "x".into());
        assert!(err.contains("`wall_thickness`"), "{err}");
        let err = with(&|w| w["boxes"][3]["colour"] = 1.into());
        assert!(err.contains("`boxes[3].colour`"), "{err}");
        let err = with(&|w| w["robot"]["masss"] = 20.into());
        assert!(err.contains("masss"), "{err}");
        let err = with(&|w| {
            w["robot"].as_object_mut().unwrap().remove("max_force_N");
        });
        assert!(err.contains("max_force_N"), "{err}");
        for tail in ["garbage here", "{\"x\":1}"] {
            let err = BoxHouse::from_json(&format!("{text}\n{tail}")).unwrap_err().to_string();
            assert!(err.contains("trailing data"), "{tail}: {err}");
        }
    }

    /// A scene file (it carries the `format` tag) with a stray peer key is still read as a scene, so
    /// the stray key is what the error names.
    #[test]
    fn a_scene_file_with_a_boxes_key_is_not_taken_for_a_peer_file() {
        let scene = r#"{"format":"gvln-scene","boxes":[]}"#;
        assert!(!BoxHouse::looks_like(scene));
        assert!(!BoxHouse::looks_like(&scene[..30]));
        assert!(BoxHouse::looks_like(&peer_file()));
    }
}
