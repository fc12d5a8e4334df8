//! [`TopDownMap`]: a top-down picture of a scene (rooms, walls, doors, furniture, navigable
//! area, scale bar) onto which paths, goal circles and markers can be drawn.
//!
//! Image frame: world +x points right, world +y points **up** in the image; pixel `(x, y)` has
//! its top-left corner at continuous pixel coordinate `(x, y)` and its centre at
//! `(x + 0.5, y + 0.5)` ([`TopDownMap::world_to_px`] / [`TopDownMap::px_to_world`]).

use gvln_scenes::{catalog, category, Object, Rect, RoomKind, Scene, Shape, WallAxis};

use super::canvas::Canvas;
use super::font::text_size_px;
use super::top_down_map_config::TopDownMapConfig;
use crate::error::{Result, SimError};
use crate::nav::{DistanceField, NavGrid};

/// Images larger than this on either side are refused.
const MAX_SIDE_PX: u32 = 16384;

const BACKGROUND: [u8; 3] = [252, 252, 250];
const FLOOR_NO_ROOM: [u8; 3] = [236, 230, 218];
const WALL: [u8; 3] = [58, 58, 66];
const WINDOW: [u8; 3] = [120, 185, 235];
const DOOR: [u8; 3] = [214, 120, 30];
const TEXT: [u8; 3] = [30, 30, 36];
const HALO: [u8; 3] = [255, 255, 255];
const NAV_TINT: [u8; 3] = [70, 170, 90];

/// A point marker kind for [`TopDownMap::draw_marker`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// A filled disc with a white and a dark ring: the start of an episode.
    Start,
    /// A filled octagon with a white border: where the agent called STOP.
    Stop,
    /// A diagonal cross: any other point (an estimate, a sampled goal).
    Cross,
}

/// A top-down map image of a scene. Overlay methods take world XY in metres.
#[derive(Clone, Debug)]
pub struct TopDownMap {
    canvas: Canvas,
    m_per_px: f32,
    margin_px: u32,
    bounds_m: Rect,
    /// Pixel boxes `[x0, y0, x1, y1]` of labels placed so far (later labels avoid them).
    placed: Vec<[i64; 4]>,
}

/// The pastel floor colour of a room kind.
pub fn room_color(kind: RoomKind) -> [u8; 3] {
    match kind {
        RoomKind::LivingRoom => [255, 226, 190],
        RoomKind::Kitchen => [255, 246, 196],
        RoomKind::DiningRoom => [250, 210, 200],
        RoomKind::Bedroom => [206, 226, 255],
        RoomKind::Bathroom => [196, 240, 236],
        RoomKind::Office => [226, 212, 250],
        RoomKind::Hallway => [232, 230, 222],
        RoomKind::Laundry => [214, 238, 204],
        RoomKind::Other => [238, 238, 238],
    }
}

/// A stable mid-saturation colour for a furniture category (from a hash of its name).
pub fn category_color(category: &str) -> [u8; 3] {
    // FNV-1a: stable across runs and platforms.
    let mut h: u32 = 0x811c_9dc5;
    for b in category.bytes() {
        h = (h ^ b as u32).wrapping_mul(0x0100_0193);
    }
    let hue = (h % 360) as f32;
    hsv(hue, 0.5, 0.78)
}

fn hsv(h_deg: f32, s: f32, v: f32) -> [u8; 3] {
    let c = v * s;
    let hp = h_deg / 60.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|k| ((k + m) * 255.0).round() as u8)
}

fn darker(c: [u8; 3], f: f32) -> [u8; 3] {
    c.map(|k| (k as f32 * f).round() as u8)
}

impl TopDownMap {
    /// An empty map (background only) covering `bounds_m` (world metres).
    ///
    /// Errors on an invalid `cfg` (named field) or an image larger than 16384 px on a side.
    pub fn blank(bounds_m: Rect, cfg: &TopDownMapConfig) -> Result<TopDownMap> {
        cfg.validate()?;
        let (w, h) = (bounds_m.width_m(), bounds_m.depth_m());
        if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
            return Err(SimError::config(
                "bounds_m",
                "must be a finite rectangle of positive size",
            ));
        }
        let side = |m: f32| (m / cfg.m_per_px).ceil() as u64 + 2 * cfg.margin_px as u64;
        let (wp, hp) = (side(w), side(h));
        if wp > MAX_SIDE_PX as u64 || hp > MAX_SIDE_PX as u64 {
            return Err(SimError::config(
                "m_per_px",
                format!(
                    "{} m/px makes a {wp} x {hp} px image, more than {MAX_SIDE_PX} px on a side",
                    cfg.m_per_px
                ),
            ));
        }
        Ok(TopDownMap {
            canvas: Canvas::new(wp as u32, hp as u32, BACKGROUND),
            m_per_px: cfg.m_per_px,
            margin_px: cfg.margin_px,
            bounds_m,
            placed: Vec::new(),
        })
    }

    /// The map of `scene`: room floors in per-kind pastels with their names, walls, windows,
    /// door openings, furniture footprints with category labels, the navigable cells of `grid`
    /// (if given and `cfg.tint_navigable`), the scene name and a scale bar.
    pub fn new(scene: &Scene, grid: Option<&NavGrid>, cfg: &TopDownMapConfig) -> Result<TopDownMap> {
        let mut map = TopDownMap::blank(scene.bounds_m, cfg)?;
        // Floors first (visible where no room is annotated), then rooms over them.
        for o in scene.objects.iter().filter(|o| o.category == category::FLOOR) {
            map.fill_object(o, FLOOR_NO_ROOM, 1.0, None);
        }
        for room in &scene.rooms {
            for r in &room.rects {
                let a = map.world_to_px([r.min_m[0], r.max_m[1]]);
                let b = map.world_to_px([r.max_m[0], r.min_m[1]]);
                map.canvas.fill_rect(a[0], a[1], b[0], b[1], room_color(room.kind), 1.0);
            }
        }
        if let (Some(g), true) = (grid, cfg.tint_navigable) {
            map.tint_navigable(g);
        }
        // Furniture: floor-standing objects filled and outlined, things on top outlined only.
        let mut labels = Vec::new();
        for o in &scene.objects {
            if category::STRUCTURE.contains(&o.category.as_str()) || o.category == category::WINDOW {
                continue;
            }
            let mount = catalog::spec(&o.category).map(|s| s.mount);
            let bottom = o
                .parts
                .iter()
                .map(|p| p.center_m[2] - p.shape.half_height_m())
                .fold(f32::INFINITY, f32::min);
            if mount == Some(catalog::Mount::WallFeature) || bottom > 1.0 {
                continue;
            }
            let color = category_color(&o.category);
            let on_top = mount == Some(catalog::Mount::OnTop);
            let (alpha, outline) = match (o.collides, on_top) {
                (_, true) => (0.0, darker(color, 0.6)),
                (true, false) => (0.55, darker(color, 0.45)),
                (false, false) => (0.25, darker(color, 0.75)),
            };
            if let Some(bb) = map.fill_object(o, color, alpha, Some(outline)) {
                if !on_top {
                    labels.push((o.category.clone(), bb));
                }
            }
        }
        for o in scene.objects.iter().filter(|o| o.category == category::WALL) {
            map.fill_object(o, WALL, 1.0, None);
        }
        for o in scene.objects.iter().filter(|o| o.category == category::WINDOW) {
            map.fill_object(o, WINDOW, 1.0, Some(darker(WINDOW, 0.6)));
        }
        for d in &scene.doors {
            map.draw_door(d.center_m, d.width_m, d.axis, d.open_plan);
        }
        // Room names take precedence over furniture labels.
        for room in &scene.rooms {
            let Some(r) = room.rects.iter().max_by(|a, b| a.area_m2().total_cmp(&b.area_m2())) else {
                continue;
            };
            let c = map.world_to_px(r.center_m());
            let room_w_px = r.width_m() / map.m_per_px;
            let mut scale = cfg.room_text_scale;
            while scale > 1 && text_size_px(&room.name, scale).0 as f32 > 0.95 * room_w_px {
                scale -= 1;
            }
            map.place_label(c, &room.name, scale, TEXT, true);
        }
        if cfg.label_text_scale > 0 {
            for (text, [x0, y0, x1, y1]) in labels {
                let c = [(x0 + x1) as f32 * 0.5, (y0 + y1) as f32 * 0.5];
                map.place_label(c, &text, cfg.label_text_scale, darker(TEXT, 1.0), false);
            }
        }
        let title = match scene.seed {
            Some(s) => format!("{} (seed {s})", scene.name),
            None => scene.name.clone(),
        };
        let m = map.margin_px as i64;
        map.canvas.draw_text(m, (m - 14).max(2), &title, 1, TEXT);
        map.draw_scale_bar();
        Ok(map)
    }

    /// Width of the image, pixels.
    pub fn width_px(&self) -> u32 {
        self.canvas.width()
    }
    /// Height of the image, pixels.
    pub fn height_px(&self) -> u32 {
        self.canvas.height()
    }
    /// Ground size of one pixel, metres.
    pub fn m_per_px(&self) -> f32 {
        self.m_per_px
    }
    /// The drawing surface, for primitives in pixel coordinates.
    pub fn canvas(&self) -> &Canvas {
        &self.canvas
    }
    /// The drawing surface, mutable.
    pub fn canvas_mut(&mut self) -> &mut Canvas {
        &mut self.canvas
    }

    /// World XY (metres) to continuous pixel coordinates `(u right, v down)`.
    pub fn world_to_px(&self, xy: [f32; 2]) -> [f32; 2] {
        let m = self.margin_px as f32;
        [
            (xy[0] - self.bounds_m.min_m[0]) / self.m_per_px + m,
            (self.bounds_m.max_m[1] - xy[1]) / self.m_per_px + m,
        ]
    }
    /// Continuous pixel coordinates `(u, v)` to world XY (metres); inverse of [`Self::world_to_px`].
    pub fn px_to_world(&self, uv: [f32; 2]) -> [f32; 2] {
        let m = self.margin_px as f32;
        [
            self.bounds_m.min_m[0] + (uv[0] - m) * self.m_per_px,
            self.bounds_m.max_m[1] - (uv[1] - m) * self.m_per_px,
        ]
    }

    /// A polyline through world points (metres), `width_px` wide.
    pub fn draw_polyline(&mut self, pts_m: &[[f32; 2]], rgb: [u8; 3], width_px: f32) {
        let px: Vec<[f32; 2]> = pts_m.iter().map(|&p| self.world_to_px(p)).collect();
        self.canvas.polyline(&px, width_px, rgb, 1.0);
    }
    /// A circle outline of radius `radius_m` around a world point, `width_px` wide.
    pub fn draw_circle(&mut self, center_m: [f32; 2], radius_m: f32, rgb: [u8; 3], width_px: f32) {
        let c = self.world_to_px(center_m);
        self.canvas.ring(c, radius_m / self.m_per_px, width_px, rgb, 1.0);
    }
    /// A filled disc of radius `radius_m` around a world point: every pixel whose centre is within
    /// `radius_m` is blended towards `rgb` by `alpha` (1 = opaque).
    pub fn fill_circle(&mut self, center_m: [f32; 2], radius_m: f32, rgb: [u8; 3], alpha: f32) {
        let c = self.world_to_px(center_m);
        self.canvas.disc(c, radius_m / self.m_per_px, rgb, alpha);
    }
    /// A goal (success) circle: a translucent disc of radius `radius_m` with a 2 px rim.
    pub fn draw_goal_circle(&mut self, center_m: [f32; 2], radius_m: f32, rgb: [u8; 3]) {
        self.fill_circle(center_m, radius_m, rgb, 0.22);
        self.draw_circle(center_m, radius_m, rgb, 2.0);
        let c = self.world_to_px(center_m);
        self.canvas.disc(c, 2.5, rgb, 1.0);
    }
    /// A dot of `radius_px` pixels with a dark rim at a world point.
    pub fn draw_point(&mut self, xy_m: [f32; 2], radius_px: f32, rgb: [u8; 3]) {
        let c = self.world_to_px(xy_m);
        self.canvas.disc(c, radius_px + 1.0, darker(rgb, 0.4), 1.0);
        self.canvas.disc(c, radius_px, rgb, 1.0);
    }
    /// A marker at a world point (fixed pixel size, about 16 px across).
    pub fn draw_marker(&mut self, xy_m: [f32; 2], marker: Marker, rgb: [u8; 3]) {
        let c = self.world_to_px(xy_m);
        match marker {
            Marker::Start => {
                self.canvas.disc(c, 8.0, darker(rgb, 0.4), 1.0);
                self.canvas.disc(c, 7.0, HALO, 1.0);
                self.canvas.disc(c, 5.5, rgb, 1.0);
            }
            Marker::Stop => {
                let oct = |r: f32| -> Vec<[f32; 2]> {
                    (0..8)
                        .map(|k| {
                            let a = (k as f32 + 0.5) * std::f32::consts::FRAC_PI_4;
                            [c[0] + r * a.cos(), c[1] + r * a.sin()]
                        })
                        .collect()
                };
                self.canvas.fill_convex(&oct(9.0), darker(rgb, 0.4), 1.0);
                self.canvas.fill_convex(&oct(8.0), HALO, 1.0);
                self.canvas.fill_convex(&oct(6.5), rgb, 1.0);
            }
            Marker::Cross => {
                for (a, b) in [([-6.0, -6.0], [6.0, 6.0]), ([-6.0, 6.0], [6.0, -6.0])] {
                    let (p, q) = ([c[0] + a[0], c[1] + a[1]], [c[0] + b[0], c[1] + b[1]]);
                    self.canvas.line(p, q, 4.5, HALO, 1.0);
                    self.canvas.line(p, q, 2.5, rgb, 1.0);
                }
            }
        }
    }
    /// An agent pose: a dot with a heading tick `length_m` long (`heading_rad` about +Z from +x).
    pub fn draw_pose(&mut self, xy_m: [f32; 2], heading_rad: f32, length_m: f32, rgb: [u8; 3]) {
        let tip = [
            xy_m[0] + length_m * heading_rad.cos(),
            xy_m[1] + length_m * heading_rad.sin(),
        ];
        let (a, b) = (self.world_to_px(xy_m), self.world_to_px(tip));
        self.canvas.line(a, b, 3.0, darker(rgb, 0.5), 1.0);
        self.draw_point(xy_m, 4.0, rgb);
    }
    /// Text centred on a world point, with a white halo.
    pub fn draw_label(&mut self, xy_m: [f32; 2], text: &str, rgb: [u8; 3], scale: u32) {
        let (w, h) = text_size_px(text, scale);
        let c = self.world_to_px(xy_m);
        let (x, y) = (
            (c[0] - w as f32 / 2.0).round() as i64,
            (c[1] - h as f32 / 2.0).round() as i64,
        );
        self.canvas.draw_text_halo(x, y, text, scale, rgb, HALO);
    }

    /// Lines of equal geodesic distance to `field`'s goal every `step_m` metres (one pixel wide,
    /// where the distance band changes between a pixel and its right or lower neighbour).
    /// Errors on a `step_m` that is not finite and positive.
    pub fn draw_distance_isolines(&mut self, field: &DistanceField, step_m: f32, rgb: [u8; 3]) -> Result<()> {
        if !(step_m.is_finite() && step_m > 0.0) {
            return Err(SimError::config(
                "step_m",
                format!("must be finite and > 0, found {step_m}"),
            ));
        }
        let (w, h) = (self.canvas.width() as usize, self.canvas.height() as usize);
        let band: Vec<i64> = (0..w * h)
            .map(|k| {
                let p = self.px_to_world([(k % w) as f32 + 0.5, (k / w) as f32 + 0.5]);
                field.distance_m(p).map_or(-1, |d| (d / step_m).floor() as i64)
            })
            .collect();
        for y in 0..h {
            for x in 0..w {
                let b = band[y * w + x];
                let edge = |o: i64| o >= 0 && b >= 0 && o != b;
                let right = if x + 1 < w { band[y * w + x + 1] } else { -1 };
                let down = if y + 1 < h { band[(y + 1) * w + x] } else { -1 };
                if edge(right) || edge(down) {
                    self.canvas.blend(x as i64, y as i64, rgb, 0.8);
                }
            }
        }
        Ok(())
    }

    /// A legend in the top margin, right-aligned: a colour swatch and a label per entry.
    pub fn draw_legend(&mut self, entries: &[(&str, [u8; 3])]) {
        let m = self.margin_px as i64;
        let y = (m - 14).max(2);
        let mut x = self.canvas.width() as i64 - m;
        for (text, rgb) in entries.iter().rev() {
            let (tw, _) = text_size_px(text, 1);
            x -= tw as i64;
            self.canvas.draw_text(x, y, text, 1, TEXT);
            x -= 14;
            let (u, v) = (x as f32, y as f32);
            self.canvas
                .fill_rect(u, v - 1.0, u + 10.0, v + 8.0, darker(*rgb, 0.5), 1.0);
            self.canvas.fill_rect(u + 1.0, v, u + 9.0, v + 7.0, *rgb, 1.0);
            x -= 12;
        }
    }

    /// The image: row-major RGB8 pixels, width, height.
    pub fn rgb(&self) -> (&[u8], u32, u32) {
        (self.canvas.data(), self.canvas.width(), self.canvas.height())
    }

    /// The image encoded as PNG (8-bit RGB).
    pub fn encode_png(&self) -> Result<Vec<u8>> {
        let io = |e: png::EncodingError| SimError::Io {
            path: "<memory>".into(),
            message: format!("PNG encoding failed: {e}"),
        };
        let mut buf = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut buf, self.canvas.width(), self.canvas.height());
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().map_err(io)?;
            w.write_image_data(self.canvas.data()).map_err(io)?;
        }
        Ok(buf)
    }

    /// Write the image as a PNG file.
    pub fn save_png(&self, path: impl AsRef<std::path::Path>) -> Result<()> {
        let path = path.as_ref();
        let bytes = self.encode_png()?;
        std::fs::write(path, bytes).map_err(|e| SimError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }

    /// Paint the union of an object's part footprints (each pixel once) with `rgb` at `alpha`,
    /// and its boundary pixels with `outline`. Returns the union's pixel bounding box.
    fn fill_object(&mut self, o: &Object, rgb: [u8; 3], alpha: f32, outline: Option<[u8; 3]>) -> Option<[i64; 4]> {
        // Footprints in pixel space: (polygon) for boxes, (centre, radius) for cylinders.
        let mut polys: Vec<[[f32; 2]; 4]> = Vec::new();
        let mut discs: Vec<([f32; 2], f32)> = Vec::new();
        let (mut u0, mut v0, mut u1, mut v1) = (f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY);
        for p in &o.parts {
            let c = [p.center_m[0], p.center_m[1]];
            match p.shape {
                Shape::Box {
                    half_extents_m: [hx, hy, _],
                } => {
                    let (s, co) = p.yaw_rad.sin_cos();
                    let q = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(sx, sy)| {
                        let (lx, ly) = (sx * hx, sy * hy);
                        self.world_to_px([c[0] + co * lx - s * ly, c[1] + s * lx + co * ly])
                    });
                    for k in q {
                        (u0, v0, u1, v1) = (u0.min(k[0]), v0.min(k[1]), u1.max(k[0]), v1.max(k[1]));
                    }
                    polys.push(q);
                }
                Shape::Cylinder { radius_m, .. } => {
                    let pc = self.world_to_px(c);
                    let r = radius_m / self.m_per_px;
                    (u0, v0, u1, v1) = (
                        u0.min(pc[0] - r),
                        v0.min(pc[1] - r),
                        u1.max(pc[0] + r),
                        v1.max(pc[1] + r),
                    );
                    discs.push((pc, r));
                }
                // mesh parts have no analytic footprint; the navigable tint shows their floors
                Shape::Mesh { .. } => {}
            }
        }
        let (w, h) = (self.canvas.width() as i64, self.canvas.height() as i64);
        let x0 = ((u0 - 0.5).ceil() as i64).max(0);
        let y0 = ((v0 - 0.5).ceil() as i64).max(0);
        let x1 = ((u1 - 0.5).floor() as i64).min(w - 1);
        let y1 = ((v1 - 0.5).floor() as i64).min(h - 1);
        if x0 > x1 || y0 > y1 {
            return None;
        }
        let (mw, mh) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
        let mut mask = vec![false; mw * mh];
        for y in 0..mh {
            for x in 0..mw {
                let (u, v) = ((x0 + x as i64) as f32 + 0.5, (y0 + y as i64) as f32 + 0.5);
                let in_poly = polys.iter().any(|q| {
                    let area = (q[1][0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[1][1] - q[0][1]) * (q[2][0] - q[0][0]);
                    let sign = if area >= 0.0 { 1.0 } else { -1.0 };
                    (0..4).all(|k| {
                        let (a, b) = (q[k], q[(k + 1) % 4]);
                        sign * ((b[0] - a[0]) * (v - a[1]) - (b[1] - a[1]) * (u - a[0])) >= 0.0
                    })
                });
                let in_disc = || {
                    discs
                        .iter()
                        .any(|(c, r)| (u - c[0]).powi(2) + (v - c[1]).powi(2) <= r * r)
                };
                mask[y * mw + x] = in_poly || in_disc();
            }
        }
        let at = |x: i64, y: i64| {
            x >= 0 && y >= 0 && (x as usize) < mw && (y as usize) < mh && mask[y as usize * mw + x as usize]
        };
        for y in 0..mh as i64 {
            for x in 0..mw as i64 {
                if !at(x, y) {
                    continue;
                }
                let edge = !(at(x - 1, y) && at(x + 1, y) && at(x, y - 1) && at(x, y + 1));
                match outline {
                    Some(oc) if edge => self.canvas.blend(x0 + x, y0 + y, oc, 1.0),
                    _ if alpha > 0.0 => self.canvas.blend(x0 + x, y0 + y, rgb, alpha),
                    _ => {}
                }
            }
        }
        Some([x0, y0, x1, y1])
    }

    /// Blend every pixel whose centre lies in a navigable grid cell towards the tint.
    fn tint_navigable(&mut self, g: &NavGrid) {
        let (w, h) = (self.canvas.width(), self.canvas.height());
        for y in 0..h {
            for x in 0..w {
                let p = self.px_to_world([x as f32 + 0.5, y as f32 + 0.5]);
                if g.is_navigable(p) {
                    // A light wash plus a sparse diagonal hatch, so the room colour stays readable.
                    let hatch = (x + y) % 8 == 0;
                    self.canvas
                        .blend(x as i64, y as i64, NAV_TINT, if hatch { 0.35 } else { 0.12 });
                }
            }
        }
    }

    /// A door opening: a thick orange bar across the gap with jamb ticks (dashed if open plan).
    fn draw_door(&mut self, center_m: [f32; 2], width_m: f32, axis: WallAxis, open_plan: bool) {
        let (dir, nrm) = match axis {
            WallAxis::X => ([1.0, 0.0], [0.0, 1.0]),
            WallAxis::Y => ([0.0, 1.0], [1.0, 0.0]),
        };
        let at = |t: f32, n: f32| {
            [
                center_m[0] + t * dir[0] + n * nrm[0],
                center_m[1] + t * dir[1] + n * nrm[1],
            ]
        };
        let hw = 0.5 * width_m;
        if open_plan {
            let n = ((width_m / 0.2).round() as i32).max(1);
            for k in 0..n {
                let t0 = -hw + k as f32 * width_m / n as f32;
                let t1 = t0 + 0.5 * width_m / n as f32;
                let (a, b) = (self.world_to_px(at(t0, 0.0)), self.world_to_px(at(t1, 0.0)));
                self.canvas.line(a, b, 3.0, DOOR, 1.0);
            }
            return;
        }
        let (a, b) = (self.world_to_px(at(-hw, 0.0)), self.world_to_px(at(hw, 0.0)));
        self.canvas.line(a, b, 4.0, DOOR, 1.0);
        for t in [-hw, hw] {
            let (p, q) = (self.world_to_px(at(t, -0.12)), self.world_to_px(at(t, 0.12)));
            self.canvas.line(p, q, 3.0, darker(DOOR, 0.7), 1.0);
        }
    }

    /// Place a label centred on pixel `c` unless it overlaps one already placed (`force` places
    /// it anyway). Returns whether it was drawn.
    fn place_label(&mut self, c: [f32; 2], text: &str, scale: u32, rgb: [u8; 3], force: bool) -> bool {
        let (w, h) = text_size_px(text, scale);
        let x = (c[0] - w as f32 / 2.0).round() as i64;
        let y = (c[1] - h as f32 / 2.0).round() as i64;
        let rect = [x - 2, y - 2, x + w as i64 + 2, y + h as i64 + 2];
        let overlaps = self
            .placed
            .iter()
            .any(|r| rect[0] < r[2] && r[0] < rect[2] && rect[1] < r[3] && r[1] < rect[3]);
        if overlaps && !force {
            return false;
        }
        self.placed.push(rect);
        self.canvas.draw_text_halo(x, y, text, scale, rgb, HALO);
        true
    }

    /// A metric scale bar in the bottom-left margin (0.5, 1, 2, 5 or 10 m, whichever is the
    /// longest under a quarter of the image width), with alternating black and white halves.
    fn draw_scale_bar(&mut self) {
        let w = self.canvas.width() as f32;
        let len_m = [10.0f32, 5.0, 2.0, 1.0, 0.5]
            .into_iter()
            .find(|l| l / self.m_per_px <= 0.25 * w)
            .unwrap_or(0.5);
        let len_px = len_m / self.m_per_px;
        let m = self.margin_px as f32;
        let x0 = m;
        let y = self.canvas.height() as f32 - (0.5 * m).max(8.0);
        self.canvas
            .fill_rect(x0 - 1.0, y - 4.0, x0 + len_px + 1.0, y + 4.0, TEXT, 1.0);
        self.canvas
            .fill_rect(x0 + 0.5 * len_px, y - 3.0, x0 + len_px, y + 3.0, HALO, 1.0);
        let label = if len_m < 1.0 {
            format!("{} cm", (len_m * 100.0).round())
        } else {
            format!("{len_m} m")
        };
        self.canvas
            .draw_text((x0 + len_px + 6.0) as i64, (y - 4.0) as i64, &label, 1, TEXT);
    }
}
