//! Two-storey houses: the opt-in second storey, its staircase and its validation.

use gvln_scenes::{category, HouseGenerator, HouseSpec, Scene, SceneError, Shape};

fn two_storey() -> HouseGenerator {
    HouseGenerator::new(HouseSpec {
        storeys: 2,
        ..HouseSpec::default()
    })
    .unwrap()
}

/// Whether a part of an object of `cat` holds the point `p` (xy) in its box and its top is at `z`.
fn part_top_at(scene: &Scene, cat: &str, p: [f32; 2], z: f32) -> bool {
    scene.objects.iter().filter(|o| o.category == cat).any(|o| {
        o.parts.iter().any(|q| match q.shape {
            Shape::Box { half_extents_m: h } => {
                (p[0] - q.center_m[0]).abs() < h[0]
                    && (p[1] - q.center_m[1]).abs() < h[1]
                    && (q.center_m[2] + h[2] - z).abs() < 1e-4
            }
            _ => false,
        })
    })
}

#[test]
fn two_storey_houses_are_deterministic_valid_and_climbable() {
    let gen = two_storey();
    let mut shapes = [0usize; 2];
    for seed in 0..12u64 {
        let h = gen.generate(seed).unwrap();
        assert_eq!(h, gen.generate(seed).unwrap(), "seed {seed}: same seed, same house");
        h.validate().unwrap();
        assert_eq!(Scene::from_json(&h.to_json()).unwrap(), h, "JSON round trip");
        assert_eq!(h.storeys.len(), 2);
        let z1 = h.storeys[1].floor_z_m;
        assert!((z1 - (h.wall_height_m + 0.1)).abs() < 1e-5);
        assert_eq!(h.stairs.len(), 1);
        let st = &h.stairs[0];
        shapes[st.flights.len() - 1] += 1;
        let risers: u32 = st.flights.iter().map(|f| f.risers).sum();
        let mut top = 0.0;
        for f in &st.flights {
            assert!(f.rise_m <= 0.2 + 1e-6, "seed {seed}: rise {}", f.rise_m);
            assert!((0.25..=0.30).contains(&f.tread_m), "seed {seed}: tread {}", f.tread_m);
            assert!((f.foot_m[2] - top).abs() < 1e-4);
            top += f.height_m();
            // every tread is a stairs block whose top is the analytic tread height
            for i in 1..f.risers {
                let along = (i as f32 - 0.5) * f.tread_m;
                let p = [
                    f.foot_m[0] + f.direction[0] * along,
                    f.foot_m[1] + f.direction[1] * along,
                ];
                let want = f.foot_m[2] + i as f32 * f.rise_m;
                assert!(part_top_at(&h, category::STAIRS, p, want), "seed {seed}: tread {i}");
                // the stairwell is open: no upper floor slab above a tread
                assert!(
                    !part_top_at(&h, category::FLOOR, p, z1),
                    "seed {seed}: slab over tread {i}"
                );
            }
        }
        assert!((top - z1).abs() < 1e-4 && (risers as f32 * st.flights[0].rise_m - z1).abs() < 1e-3);
        // rooms and doors on both storeys; the stair hall's door joins it to a ground-floor room
        let up: Vec<_> = h.rooms.iter().filter(|r| r.storey == 1).collect();
        let down: Vec<_> = h.rooms.iter().filter(|r| r.storey == 0).collect();
        assert_eq!(
            up.len(),
            down.len(),
            "each ground room has one above it, the hall a landing"
        );
        assert!(h.doors.iter().filter(|d| d.storey == 1).count() >= up.len() - 1);
        let hall = h.rooms.iter().find(|r| r.name == "stair hall").unwrap();
        assert!(h
            .doors
            .iter()
            .any(|d| d.storey == 0 && d.rooms.contains(&Some(hall.id))));
        for d in &h.doors {
            for r in d.rooms.iter().flatten() {
                assert_eq!(
                    h.room(*r).unwrap().storey,
                    d.storey,
                    "seed {seed}: door {} storey",
                    d.id
                );
            }
        }
        // railings exist and collide; furniture upstairs stands on the upper floor
        assert!(h.objects.iter().any(|o| o.category == category::RAILING && o.collides));
        for o in h
            .objects
            .iter()
            .filter(|o| o.room.is_some_and(|r| h.room(r).unwrap().storey == 1))
        {
            assert!(
                o.position_m[2] >= z1 - 1e-4,
                "seed {seed}: {} at z {}",
                o.category,
                o.position_m[2]
            );
        }
        assert!(h.bounds_m.min_m[1] < -2.0, "the stair hall is south of the house");
    }
    assert!(
        shapes[0] > 0 && shapes[1] > 0,
        "both straight and L staircases occur: {shapes:?}"
    );
}

#[test]
fn single_storey_files_carry_no_storey_fields_and_bad_counts_are_named() {
    let h = HouseGenerator::new(HouseSpec::default()).unwrap().generate(3).unwrap();
    let json = h.to_json();
    assert!(!json.contains("storey") && !json.contains("stairs") && h.storeys.is_empty());
    assert!(!serde_json::to_string(&HouseSpec::default())
        .unwrap()
        .contains("storeys"));
    for bad in [0, 3] {
        match HouseGenerator::new(HouseSpec {
            storeys: bad,
            ..HouseSpec::default()
        }) {
            Err(SceneError::Spec { field, .. }) => assert_eq!(field, "storeys"),
            other => panic!("expected a spec error, got {other:?}"),
        }
    }
}

#[test]
fn invalid_staircases_are_rejected_with_their_field() {
    let mut h = two_storey().generate(1).unwrap();
    h.stairs[0].flights[0].rise_m = -0.1;
    let e = h.validate().unwrap_err().to_string();
    assert!(e.contains("stairs[0].flights[0].rise_m"), "{e}");
    let mut h = two_storey().generate(1).unwrap();
    h.storeys[1].floor_z_m = 9.0;
    let e = h.validate().unwrap_err().to_string();
    assert!(e.contains("stairs[0].flights"), "{e}");
    let mut h = two_storey().generate(1).unwrap();
    h.rooms[0].storey = 5;
    assert!(h.validate().unwrap_err().to_string().contains("rooms[0].storey"));
}
