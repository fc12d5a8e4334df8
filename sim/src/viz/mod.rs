//! Pictures for people: the top-down map of a scene ([`TopDownMap`]) with room colours and
//! names, walls, doors, furniture labels, the navigable area and a scale bar, onto which paths,
//! goal circles and markers are drawn; its raster surface [`Canvas`] and the 5x7 bitmap font.

mod canvas;
pub mod font;
#[cfg(test)]
mod tests;
mod top_down_map;
mod top_down_map_config;

pub use canvas::Canvas;
pub use top_down_map::{category_color, room_color, Marker, TopDownMap};
pub use top_down_map_config::TopDownMapConfig;
