//! Reference-route geometry: polylines in the world XY plane.
pub mod polyline;
