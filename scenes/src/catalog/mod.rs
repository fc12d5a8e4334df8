//! The furniture and wall-feature catalogue: category nouns (mpcat40 / common indoor nouns) and
//! builders that make each from a few boxes and upright cylinders, posed in the world frame.
//!
//! Local frame of an object (see [`LocalFrame`]): +x is its front, origin at the centre of its
//! footprint at its base; parts stay inside the `depth x width x height` box of [`CategorySpec`].

mod appliances;
mod builder;
mod category_spec;
mod decor;
mod palette;
mod seating;
mod storage;

pub use builder::LocalFrame;
pub use category_spec::{CategorySpec, Mount};

use category_spec::SPECS;

static NAMES: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();

/// Every furniture / wall-feature category the generator can place, in catalogue order.
pub fn categories() -> &'static [&'static str] {
    NAMES.get_or_init(|| SPECS.iter().map(|s| s.name).collect())
}

/// The specification of a category, if it is in the catalogue.
pub fn spec(category: &str) -> Option<&'static CategorySpec> {
    SPECS.iter().find(|s| s.name == category)
}

/// Every category specification, in catalogue order.
pub fn specs() -> &'static [CategorySpec] {
    &SPECS
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Shape;

    #[test]
    fn at_least_forty_unique_categories() {
        let c = categories();
        assert!(c.len() >= 40, "{}", c.len());
        let set: std::collections::HashSet<_> = c.iter().collect();
        assert_eq!(set.len(), c.len());
        assert!(c.contains(&crate::scene::category::WINDOW));
        for s in crate::scene::category::STRUCTURE {
            assert!(!c.contains(&s));
        }
    }

    /// Every part of every builder, at random sizes and a turned pose, stays inside the declared
    /// oriented box (checked by transforming part corners back into the local frame).
    #[test]
    fn parts_stay_inside_the_declared_box() {
        let yaw = 0.7f32;
        let base = [3.0f32, -2.0, 0.5];
        for s in specs() {
            for (k, scale) in [0.9f32, 1.0, 1.1].iter().enumerate() {
                let size = [s.size_m[0] * scale, s.size_m[1] * scale, s.size_m[2] * scale];
                let parts = s.build(size, base, yaw, k as u64);
                assert!(
                    parts.len() >= 2 || s.name == "rug",
                    "{} has {} parts",
                    s.name,
                    parts.len()
                );
                for p in &parts {
                    let (hx, hy, hz, circ) = match p.shape {
                        Shape::Box { half_extents_m: h } | Shape::Mesh { half_extents_m: h, .. } => {
                            (h[0], h[1], h[2], false)
                        }
                        Shape::Cylinder {
                            radius_m,
                            half_height_m,
                        } => (radius_m, radius_m, half_height_m, true),
                    };
                    assert!(hx > 0.0 && hy > 0.0 && hz > 0.0, "{}", s.name);
                    let (ps, pc) = p.yaw_rad.sin_cos();
                    let (ys, yc) = yaw.sin_cos();
                    // box corners; for a cylinder the four points where it touches its local bounding square
                    let probe: [(f32, f32); 4] = if circ {
                        [(hx, 0.0), (-hx, 0.0), (0.0, hy), (0.0, -hy)]
                    } else {
                        [(hx, hy), (-hx, hy), (hx, -hy), (-hx, -hy)]
                    };
                    for (lx, ly) in probe {
                        let wx = p.center_m[0] + pc * lx - ps * ly - base[0];
                        let wy = p.center_m[1] + ps * lx + pc * ly - base[1];
                        let (ox, oy) = (yc * wx + ys * wy, -ys * wx + yc * wy);
                        let tol = 1e-4;
                        assert!(
                            ox.abs() <= 0.5 * size[0] + tol && oy.abs() <= 0.5 * size[1] + tol,
                            "{}: part point at local ({ox}, {oy}) outside {size:?}",
                            s.name
                        );
                    }
                    let z0 = p.center_m[2] - hz - base[2];
                    let z1 = p.center_m[2] + hz - base[2];
                    assert!(
                        z0 >= -1e-4 && z1 <= size[2] + 1e-4,
                        "{}: z {z0}..{z1} outside {}",
                        s.name,
                        size[2]
                    );
                }
            }
        }
    }
}
