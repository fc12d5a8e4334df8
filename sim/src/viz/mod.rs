//! Pictures for people: the top-down map of a scene ([`TopDownMap`]) with room colours and
//! names, walls, doors, furniture labels, the navigable area and a scale bar, onto which paths,
//! goal circles and markers are drawn; its raster surface [`Canvas`] and the 5x7 bitmap font.
//!
//! ```
//! use gvln_scenes::Rect;
//! use gvln_sim::viz::{Marker, TopDownMap, TopDownMapConfig};
//!
//! // `TopDownMap::new(&scene, Some(&grid), &cfg)` draws a scene; a blank map takes overlays too.
//! let mut map = TopDownMap::blank(Rect::new([0.0, 0.0], [4.0, 3.0]), &TopDownMapConfig::default())?;
//! map.draw_polyline(&[[0.5, 0.5], [2.0, 2.5], [3.5, 2.5]], [220, 40, 40], 3.0);
//! map.draw_goal_circle([3.5, 2.5], 0.5, [40, 110, 220]);
//! map.draw_marker([0.5, 0.5], Marker::Start, [40, 170, 60]);
//! let (rgb, w, h) = map.rgb();
//! assert_eq!(rgb.len(), (w * h * 3) as usize);
//! let png_bytes = map.encode_png()?;
//! assert_eq!(&png_bytes[1..4], b"PNG");
//! # Ok::<(), gvln_sim::SimError>(())
//! ```

mod canvas;
pub mod font;
#[cfg(test)]
mod tests;
mod top_down_map;
mod top_down_map_config;

pub use canvas::Canvas;
pub use top_down_map::{category_color, room_color, Marker, TopDownMap};
pub use top_down_map_config::TopDownMapConfig;
