//! [`EpisodeVideo`]: an animated GIF of a decision policy's episode — at each decision the stitched
//! view with the decision's groundings and pixel goal drawn on it, beside the top-down map with the
//! path so far (`gvln eval --video DIR`).

use std::path::Path;

use gvln_sim::robot::PlanarPose;
use gvln_sim::sensor::{NormalizedPoint, Observation, StitchedLayout};
use gvln_sim::viz::{Canvas, Marker, TopDownMap};

use crate::error::{EnvError, Result};
use crate::protocol::{Decision, GroundingKind};

/// Colour of `<obj>` markers.
const OBJ_RGB: [u8; 3] = [40, 220, 90];
/// Colour of `<prev_obj>` markers.
const PREV_OBJ_RGB: [u8; 3] = [250, 210, 40];
/// Colour of the `<target>` / pixel goal.
const TARGET_RGB: [u8; 3] = [240, 40, 40];

/// Frames of one episode.
pub struct EpisodeVideo {
    base_map: TopDownMap,
    goal_m: [f32; 2],
    success_radius_m: f32,
    frames: Vec<Canvas>,
}

impl EpisodeVideo {
    /// A video over `base_map` (the house map) for a goal at `goal_m`.
    pub fn new(base_map: TopDownMap, goal_m: [f32; 2], success_radius_m: f32) -> Self {
        EpisodeVideo {
            base_map,
            goal_m,
            success_radius_m,
            frames: Vec::new(),
        }
    }

    /// Number of frames so far.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no frame was added.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Add the frame of one decision: `obs` is what the policy saw, `decision` what it decided
    /// (`None` for an invalid reply), `path_m` the agent's positions so far.
    pub fn add_frame(
        &mut self,
        obs: &Observation,
        layout: &StitchedLayout,
        decision: Option<&Decision>,
        path_m: &[[f32; 2]],
        pose: PlanarPose,
        caption: &str,
    ) -> Result<()> {
        let mut view = Canvas::from_rgb(obs.width_px, obs.height_px, obs.rgb.clone())?;
        if let Some(d) = decision {
            for g in &d.groundings {
                let (x, y) = to_px(layout, g.point)?;
                let rgb = match g.kind {
                    GroundingKind::Obj => OBJ_RGB,
                    GroundingKind::PrevObj => PREV_OBJ_RGB,
                    GroundingKind::Target => TARGET_RGB,
                };
                if g.kind == GroundingKind::Target {
                    view.disc([x, y], 4.0, rgb, 1.0);
                }
                view.ring([x, y], 7.0, 2.0, rgb, 1.0);
                view.draw_text_halo(x as i64 + 9, y as i64 - 3, &g.label, 1, rgb, [0, 0, 0]);
            }
        }
        view.draw_text_halo(6, 6, caption, 1, [255, 255, 255], [0, 0, 0]);
        let mut map = self.base_map.clone();
        map.draw_goal_circle(self.goal_m, self.success_radius_m, [30, 150, 60]);
        map.draw_polyline(path_m, [220, 50, 40], 2.5);
        if let Some(first) = path_m.first() {
            map.draw_marker(*first, Marker::Start, [40, 160, 40]);
        }
        map.draw_pose([pose.x_m, pose.y_m], pose.yaw_rad, 0.6, [200, 30, 30]);
        let m = map.canvas();
        let (w, h) = (view.width() + m.width(), view.height().max(m.height()));
        let mut frame = Canvas::new(w, h, [255, 255, 255]);
        frame.paste(&view, 0, 0);
        frame.paste(m, view.width(), 0);
        self.frames.push(frame);
        Ok(())
    }

    /// Write the frames as an animated GIF (`delay_cs` hundredths of a second per frame).
    pub fn write_gif(&self, path: &Path, delay_cs: u16) -> Result<()> {
        let io = |e: String| EnvError::Io {
            path: path.display().to_string(),
            message: e,
        };
        let Some(first) = self.frames.first() else {
            return Err(io("no frames to write".into()));
        };
        let (w, h) = (first.width(), first.height());
        let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
            return Err(io(format!("frame {w}x{h} exceeds GIF's 65535 px limit")));
        };
        let file = std::fs::File::create(path).map_err(|e| io(e.to_string()))?;
        let mut enc = gif::Encoder::new(std::io::BufWriter::new(file), w16, h16, &[]).map_err(|e| io(e.to_string()))?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(|e| io(e.to_string()))?;
        for c in &self.frames {
            // all frames of an episode share the size of the first (same view and map)
            let mut frame = gif::Frame::from_rgb_speed(w16, h16, c.data(), 20);
            frame.delay = delay_cs;
            enc.write_frame(&frame).map_err(|e| io(e.to_string()))?;
        }
        Ok(())
    }
}

fn to_px(layout: &StitchedLayout, p: [u16; 2]) -> Result<(f32, f32)> {
    let n = NormalizedPoint::new(i64::from(p[0]), i64::from(p[1]))?;
    let ip = layout.image_point_from_normalized(n);
    Ok((layout.panel_x_offset_px(ip.panel) as f32 + ip.u_px, ip.v_px))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gvln_scenes::Rect;
    use gvln_sim::viz::TopDownMapConfig;

    #[test]
    fn gif_round_trips_frame_count_and_size() {
        let layout = StitchedLayout::new(&[40, 40, 40], 30).unwrap();
        let mut obs = Observation::new(120, 30);
        obs.rgb.iter_mut().enumerate().for_each(|(i, v)| *v = (i % 251) as u8);
        let map = TopDownMap::blank(Rect::new([0.0, 0.0], [2.0, 2.0]), &TopDownMapConfig::default()).unwrap();
        let mut video = EpisodeVideo::new(map, [1.0, 1.0], 0.5);
        let d = crate::protocol::parse_decision(
            "<think>I see <obj>sofa|[100,500]</obj> and go to <target>floor|[500,900]</target>.</think>\n\
             {\"subtask\": \"go\", \"action\": \"MOVE\", \"target\": {\"label\": \"floor\", \"point\": [500, 900]}}",
        )
        .unwrap();
        for k in 0..3 {
            video
                .add_frame(
                    &obs,
                    &layout,
                    (k != 1).then_some(&d),
                    &[[0.5, 0.5], [1.0, 1.0]],
                    PlanarPose::new(1.0, 1.0, 0.3),
                    "t",
                )
                .unwrap();
        }
        let path = std::env::temp_dir().join(format!("gvln-video-{}.gif", std::process::id()));
        video.write_gif(&path, 50).unwrap();
        let mut dec = gif::DecodeOptions::new();
        dec.set_color_output(gif::ColorOutput::RGBA);
        let mut r = dec.read_info(std::fs::File::open(&path).unwrap()).unwrap();
        let (w, h) = (r.width() as u32, r.height() as u32);
        let mut n = 0;
        while r.read_next_frame().unwrap().is_some() {
            n += 1;
        }
        assert_eq!(n, 3);
        assert_eq!(w, 120 + video.base_map.width_px());
        assert_eq!(h, 30u32.max(video.base_map.height_px()));
        std::fs::remove_file(&path).ok();
    }
}
