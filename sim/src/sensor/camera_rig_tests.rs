//! Camera rig tests: presets by hand, round trips, seams, and rendering against analytic depth.
