//! MuJoCo MJCF export of a [`Scene`].
//!
//! One static body (no joint, so welded to the world) per object, named `"{category}_{id}"` with
//! spaces in the category turned into `_`; one geom per part, posed in the world frame (MuJoCo is
//! Z up like our world, so no frame change). Boxes use MuJoCo's half extents `size="hx hy hz"`,
//! cylinders `size="r half_height"`; yaw is `euler="0 0 yaw"` with `angle="radian"`. Colliding
//! objects use default class `collide` (contype = conaffinity = 1), the others class `visual`
//! (contype = conaffinity = 0). A [`Shape::Mesh`] part is an inline `<asset><mesh vertex face>`
//! named `mesh_{index}` (world-frame vertices) and a `type="mesh"` geom at the origin.

use std::fmt::Write;

use crate::scene::{Scene, Shape};

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// The scene as an MJCF XML model (see the module doc).
pub fn to_mjcf(scene: &Scene) -> String {
    let mut x = String::with_capacity(256 + scene.objects.len() * 600);
    let _ = writeln!(x, "<mujoco model=\"{}\">", escape(&scene.name));
    x.push_str("  <compiler angle=\"radian\"/>\n");
    x.push_str("  <default>\n");
    x.push_str("    <default class=\"collide\"><geom contype=\"1\" conaffinity=\"1\"/></default>\n");
    x.push_str("    <default class=\"visual\"><geom contype=\"0\" conaffinity=\"0\"/></default>\n");
    x.push_str("  </default>\n");
    if !scene.meshes.is_empty() {
        x.push_str("  <asset>\n");
        for (i, m) in scene.meshes.iter().enumerate() {
            let mut vert = String::with_capacity(m.positions_m.len() * 24);
            for p in &m.positions_m {
                let _ = write!(vert, "{} {} {} ", p[0], p[1], p[2]);
            }
            let mut face = String::with_capacity(m.triangles.len() * 18);
            for t in &m.triangles {
                let _ = write!(face, "{} {} {} ", t[0], t[1], t[2]);
            }
            let _ = writeln!(
                x,
                "    <mesh name=\"mesh_{i}\" vertex=\"{}\" face=\"{}\"/>",
                vert.trim_end(),
                face.trim_end()
            );
        }
        x.push_str("  </asset>\n");
    }
    x.push_str("  <worldbody>\n");
    for o in &scene.objects {
        let name = format!("{}_{}", o.category.replace(' ', "_"), o.id);
        let class = if o.collides { "collide" } else { "visual" };
        let _ = writeln!(x, "    <body name=\"{}\">", escape(&name));
        for (k, p) in o.parts.iter().enumerate() {
            let c = p.material.rgb.map(|v| v as f32 / 255.0);
            if let Shape::Mesh { mesh, .. } = p.shape {
                let _ = writeln!(
                    x,
                    "      <geom name=\"{}_{k}\" class=\"{class}\" type=\"mesh\" mesh=\"mesh_{mesh}\" \
                     rgba=\"{} {} {} 1\"/>",
                    escape(&name),
                    c[0],
                    c[1],
                    c[2]
                );
                continue;
            }
            let (kind, size) = match p.shape {
                Shape::Box { half_extents_m: h } => ("box", format!("{} {} {}", h[0], h[1], h[2])),
                Shape::Cylinder {
                    radius_m,
                    half_height_m,
                } => ("cylinder", format!("{radius_m} {half_height_m}")),
                Shape::Mesh { .. } => continue, // written above
            };
            let _ = writeln!(
                x,
                "      <geom name=\"{}_{k}\" class=\"{class}\" type=\"{kind}\" size=\"{size}\" pos=\"{} {} {}\" \
                 euler=\"0 0 {}\" rgba=\"{} {} {} 1\"/>",
                escape(&name),
                p.center_m[0],
                p.center_m[1],
                p.center_m[2],
                p.yaw_rad,
                c[0],
                c[1],
                c[2]
            );
        }
        x.push_str("    </body>\n");
    }
    x.push_str("  </worldbody>\n</mujoco>\n");
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HouseGenerator, HouseSpec};

    #[test]
    fn well_formed_with_one_geom_per_part_and_mujoco_sizes() {
        let scene = HouseGenerator::new(HouseSpec::default()).unwrap().generate(9).unwrap();
        let text = to_mjcf(&scene);
        let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "mujoco");
        let world = root.children().find(|n| n.has_tag_name("worldbody")).unwrap();
        let bodies: Vec<_> = world.children().filter(|n| n.has_tag_name("body")).collect();
        assert_eq!(bodies.len(), scene.objects.len());
        let mut geoms = 0;
        for (b, o) in bodies.iter().zip(&scene.objects) {
            assert_eq!(
                b.attribute("name").unwrap(),
                format!("{}_{}", o.category.replace(' ', "_"), o.id)
            );
            let gs: Vec<_> = b.children().filter(|n| n.has_tag_name("geom")).collect();
            assert_eq!(gs.len(), o.parts.len());
            geoms += gs.len();
            for (g, p) in gs.iter().zip(&o.parts) {
                assert_eq!(
                    g.attribute("class").unwrap(),
                    if o.collides { "collide" } else { "visual" }
                );
                let size: Vec<f32> = g
                    .attribute("size")
                    .unwrap()
                    .split(' ')
                    .map(|v| v.parse().unwrap())
                    .collect();
                match p.shape {
                    Shape::Box { half_extents_m } => {
                        assert_eq!(g.attribute("type"), Some("box"));
                        assert_eq!(size, half_extents_m.to_vec());
                    }
                    Shape::Cylinder {
                        radius_m,
                        half_height_m,
                    } => {
                        assert_eq!(g.attribute("type"), Some("cylinder"));
                        assert_eq!(size, vec![radius_m, half_height_m]);
                    }
                    Shape::Mesh { .. } => panic!("a generated house has no mesh parts"),
                }
                let pos: Vec<f32> = g
                    .attribute("pos")
                    .unwrap()
                    .split(' ')
                    .map(|v| v.parse().unwrap())
                    .collect();
                assert_eq!(pos, p.center_m.to_vec());
            }
        }
        assert_eq!(geoms, scene.objects.iter().map(|o| o.parts.len()).sum::<usize>());
        // the visual class really disables contacts
        let defaults = root.children().find(|n| n.has_tag_name("default")).unwrap();
        let visual = defaults
            .children()
            .find(|n| n.attribute("class") == Some("visual"))
            .unwrap();
        let g = visual.children().find(|n| n.has_tag_name("geom")).unwrap();
        assert_eq!(
            (g.attribute("contype"), g.attribute("conaffinity")),
            (Some("0"), Some("0"))
        );
    }

    #[test]
    fn names_are_escaped() {
        let mut scene = HouseGenerator::new(HouseSpec::default()).unwrap().generate(1).unwrap();
        scene.name = "a<b&\"c\"".into();
        scene.objects[0].category = "x&y".into();
        let text = to_mjcf(&scene);
        let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
        assert_eq!(doc.root_element().attribute("model"), Some("a<b&\"c\""));
    }
}
