//! Tests of the map's geometry and its PNG output.

use gvln_scenes::Rect;

use super::*;

#[test]
fn world_pixel_round_trip_and_orientation() {
    let cfg = TopDownMapConfig::default();
    let map = TopDownMap::blank(Rect::new([-2.0, 1.0], [6.0, 5.0]), &cfg).unwrap();
    // 8 m / 0.025 = 320 px plus two 36 px margins; 4 m -> 160 px.
    assert_eq!((map.width_px(), map.height_px()), (392, 232));
    for p in [[-2.0, 1.0], [6.0, 5.0], [0.337, 2.71]] {
        let q = map.px_to_world(map.world_to_px(p));
        assert!(
            (q[0] - p[0]).abs() < 1e-5 && (q[1] - p[1]).abs() < 1e-5,
            "{p:?} -> {q:?}"
        );
    }
    // World +y is up in the image: the north-west corner is at the top-left inside the margin.
    assert_eq!(map.world_to_px([-2.0, 5.0]), [36.0, 36.0]);
    assert_eq!(map.world_to_px([6.0, 1.0]), [356.0, 196.0]);
    assert!(TopDownMap::blank(
        Rect::new([0.0, 0.0], [1.0, 1.0]),
        &TopDownMapConfig { m_per_px: 0.0, ..cfg }
    )
    .unwrap_err()
    .to_string()
    .contains("`m_per_px`"));
    assert!(TopDownMap::blank(Rect::new([0.0, 0.0], [1000.0, 1.0]), &cfg).is_err());
}

#[test]
fn goal_circle_covers_the_analytic_pixels() {
    let cfg = TopDownMapConfig::default();
    let mut map = TopDownMap::blank(Rect::new([0.0, 0.0], [4.0, 4.0]), &cfg).unwrap();
    let (c, r) = ([1.73, 2.21], 0.5);
    map.fill_circle(c, r, [255, 0, 0], 1.0);
    let (painted, mut inside) = (map.canvas().clone(), 0);
    for y in 0..map.height_px() {
        for x in 0..map.width_px() {
            // The pixel centre in the world, through the inverse mapping.
            let p = map.px_to_world([x as f32 + 0.5, y as f32 + 0.5]);
            let d = (p[0] - c[0]).hypot(p[1] - c[1]);
            let red = painted.get(x, y) == Some([255, 0, 0]);
            if d < r - 1e-4 {
                assert!(red, "pixel ({x}, {y}) at {d} m should be inside");
                inside += 1;
            } else if d > r + 1e-4 {
                assert!(!red, "pixel ({x}, {y}) at {d} m should be outside");
            }
        }
    }
    // About the disc's area in pixels: pi (0.5 / 0.025)^2 = 1256.6.
    assert!((inside as f32 - 1256.6).abs() < 40.0, "{inside}");
}

#[test]
fn polyline_pixels_are_within_half_width() {
    let mut map = TopDownMap::blank(Rect::new([0.0, 0.0], [3.0, 3.0]), &TopDownMapConfig::default()).unwrap();
    let pts = [[0.5, 0.5], [2.5, 1.0], [1.0, 2.5]];
    map.draw_polyline(&pts, [0, 0, 255], 3.0);
    let px: Vec<[f32; 2]> = pts.iter().map(|&p| map.world_to_px(p)).collect();
    let mut n = 0;
    for y in 0..map.height_px() {
        for x in 0..map.width_px() {
            if map.canvas().get(x, y) != Some([0, 0, 255]) {
                continue;
            }
            n += 1;
            let (u, v) = (x as f32 + 0.5, y as f32 + 0.5);
            let near = px.windows(2).any(|w| {
                let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
                let t = (((u - w[0][0]) * dx + (v - w[0][1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
                (w[0][0] + t * dx - u).hypot(w[0][1] + t * dy - v) <= 1.5 + 1e-3
            });
            assert!(near, "({x}, {y})");
        }
    }
    // Length in px (82.5 + 84.85) times 3 px wide, roughly.
    assert!(n > 400 && n < 600, "{n}");
}

#[test]
fn png_decodes_to_the_right_size_and_pixels() {
    let mut map = TopDownMap::blank(Rect::new([0.0, 0.0], [2.0, 1.0]), &TopDownMapConfig::default()).unwrap();
    map.draw_marker([1.0, 0.5], Marker::Stop, [200, 0, 0]);
    map.draw_label([0.5, 0.5], "Hi", [0, 0, 0], 2);
    let bytes = map.encode_png().unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (map.width_px(), map.height_px()));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let (data, w, h) = map.rgb();
    assert_eq!((w, h), (152, 112));
    assert_eq!(&buf[..info.buffer_size()], data);
    let path = std::env::temp_dir().join(format!("gvln_viz_test_{}.png", std::process::id()));
    map.save_png(&path).unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() > 100);
    std::fs::remove_file(&path).ok();
    assert!(map
        .save_png("/nonexistent-dir/x.png")
        .unwrap_err()
        .to_string()
        .contains("/nonexistent-dir/x.png"));
}

/// Where to write pictures for a person to look at (`GVLN_VIZ_OUT=/tmp/maps cargo test ...`).
fn out_dir() -> Option<std::path::PathBuf> {
    let d = std::path::PathBuf::from(std::env::var_os("GVLN_VIZ_OUT")?);
    std::fs::create_dir_all(&d).ok()?;
    Some(d)
}

/// Draw the standard overlays: reference path, goal circle, start and stop markers.
fn overlay_episode(map: &mut TopDownMap, grid: &crate::nav::NavGrid, a: [f32; 2], b: [f32; 2]) -> Vec<[f32; 2]> {
    let big = grid.largest_component();
    let (a, b) = (grid.snap(a, big).unwrap(), grid.snap(b, big).unwrap());
    let path = grid.shortest_path(a, b).expect("connected");
    let field = crate::nav::DistanceField::from_goal(grid, b).unwrap();
    map.draw_distance_isolines(&field, 1.0, [90, 90, 160]).unwrap();
    assert!(map
        .draw_distance_isolines(&field, 0.0, [0, 0, 0])
        .unwrap_err()
        .to_string()
        .contains("`step_m`"));
    map.draw_goal_circle(b, 1.0, [40, 110, 220]);
    map.draw_polyline(&path, [220, 40, 40], 3.0);
    map.draw_pose(a, 0.3, 0.5, [40, 170, 60]);
    map.draw_marker(a, Marker::Start, [40, 170, 60]);
    map.draw_marker(path[path.len() / 2], Marker::Stop, [220, 40, 40]);
    map.draw_marker([b[0] - 0.4, b[1] + 0.3], Marker::Cross, [120, 40, 160]);
    map.draw_legend(&[
        ("path", [220, 40, 40]),
        ("goal", [40, 110, 220]),
        ("start", [40, 170, 60]),
    ]);
    path
}

#[test]
fn box_house_map_shows_structure_and_overlays() {
    let bh = crate::physics::test_support::peer_box_house();
    let scene = bh.to_scene();
    let grid = crate::nav::NavGrid::build(&scene, &crate::nav::NavGridConfig::for_agent(0.18, 1.2)).unwrap();
    let mut map = TopDownMap::new(&scene, Some(&grid), &TopDownMapConfig::default()).unwrap();
    // A wall pixel is dark; a navigable floor pixel is light; the outside margin is background.
    let px = |m: &TopDownMap, xy: [f32; 2]| {
        let q = m.world_to_px(xy);
        m.canvas().get(q[0] as u32, q[1] as u32).unwrap()
    };
    let lum = |c: [u8; 3]| c.iter().map(|&k| k as u32).sum::<u32>() / 3;
    assert!(lum(px(&map, [4.0, 1.0])) < 80, "wall at x = 4");
    assert!(lum(px(&map, [6.0, 3.0])) > 180, "open floor");
    assert_eq!(px(&map, [-0.5, -0.5]), [252, 252, 250]);
    overlay_episode(&mut map, &grid, [2.0, 3.0], [9.5, 8.0]);
    if let Some(d) = out_dir() {
        map.save_png(d.join("box_house.png")).unwrap();
    }
}

#[test]
fn generated_house_map() {
    let gen = gvln_scenes::gen::HouseGenerator::new(gvln_scenes::gen::HouseSpec::default()).unwrap();
    // One house always; more when a person asked for pictures.
    let seeds: Vec<u64> = if out_dir().is_some() {
        vec![3, 0, 11, 42, 7, 19]
    } else {
        vec![3]
    };
    for seed in seeds {
        let scene = gen.generate(seed).unwrap();
        let grid = crate::nav::NavGrid::build(&scene, &crate::nav::NavGridConfig::default()).unwrap();
        let mut map = TopDownMap::new(&scene, Some(&grid), &TopDownMapConfig::default()).unwrap();
        // Every room's name is drawn: some text pixels (the dark text colour) appear in each room.
        for room in &scene.rooms {
            let r = room
                .rects
                .iter()
                .max_by(|a, b| a.area_m2().total_cmp(&b.area_m2()))
                .unwrap();
            let c = map.world_to_px(r.center_m());
            let dark = (-20..20)
                .flat_map(|dy| (-60..60).map(move |dx| (dx, dy)))
                .filter(|(dx, dy)| {
                    map.canvas().get((c[0] + *dx as f32) as u32, (c[1] + *dy as f32) as u32) == Some([30, 30, 36])
                })
                .count();
            assert!(dark > 10, "seed {seed}: no name text near the centre of {}", room.name);
        }
        let big = grid.largest_component().unwrap();
        let mut rng = <rand_pcg::Pcg64Mcg as rand::SeedableRng>::seed_from_u64(seed);
        let a = grid.sample_navigable(&mut rng, Some(big)).unwrap();
        let b = grid.sample_navigable(&mut rng, Some(big)).unwrap();
        overlay_episode(&mut map, &grid, a, b);
        if let Some(d) = out_dir() {
            map.save_png(d.join(format!("house_{seed}.png"))).unwrap();
        }
    }
}

/// Text is clipped to the canvas: glyphs past its right edge are not drawn (so a megabyte label
/// costs no more than the ones that fit), and what is drawn is the same as for the visible prefix,
/// also for text starting left of the canvas.
#[test]
fn text_beyond_the_canvas_is_clipped_not_drawn() {
    let draw = |x: i64, text: &str| {
        let mut c = Canvas::new(40, 12, [0, 0, 0]);
        c.draw_text(x, 2, text, 1, [255, 255, 255]);
        c.data().to_vec()
    };
    let long = format!("ABCDEFGHIJ{}", "W".repeat(4_000_000));
    let clipped = draw(1, &long);
    assert_eq!(clipped, draw(1, "ABCDEFGHIJ"), "only the first glyphs fit in 40 px");
    assert!(clipped.contains(&255), "something is drawn");
    // starting off the left edge: the glyphs that reach into the canvas are drawn, as before
    assert_eq!(draw(-20, &long), draw(-20, "ABCDEFGHIJ"));
    // entirely above or below: nothing
    let mut c = Canvas::new(40, 12, [0, 0, 0]);
    c.draw_text(0, 40, &long, 1, [255, 255, 255]);
    assert!(c.data().iter().all(|&v| v == 0));
    // a glyph cut by the right edge keeps its visible columns
    assert_eq!(draw(36, "A"), draw(36, "AB"));
    assert!(draw(36, "A").contains(&255));
}
