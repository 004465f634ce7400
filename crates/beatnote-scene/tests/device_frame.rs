//! SPEC §14 on the host side: scene files store their triangles in the camera's frame,
//! and a rigid move of the whole world leaves those f32 numbers as they were (up to the
//! f32 rounding of coordinates that agree to f64 rounding), however far it goes.

mod common;

use beatnote_scene::*;
use common::{BASE, write};
use glam::{DQuat, DVec3, Vec3};
use proptest::prelude::*;

/// A camera at (3, −2, 5) looking at (4, 1, 1), up +z, and a 20-triangle height field
/// ~5 m in front of it: a frame that is neither identity nor axis-aligned.
fn tilted_scene() -> Scene {
    let dir = tempfile::tempdir().unwrap();
    let mut obj = String::new();
    for j in 0..3 {
        for i in 0..6 {
            let (x, y) = (i as f64 * 0.4 - 1.0, j as f64 * 0.5 - 0.5);
            obj += &format!("v {x} {y} {}\n", 0.05 * (x * 3.0).sin() * y);
        }
    }
    for j in 0..2 {
        for i in 0..5 {
            let a = j * 6 + i + 1;
            obj += &format!("f {a} {} {}\nf {a} {} {}\n", a + 1, a + 7, a + 7, a + 6);
        }
    }
    write(dir.path(), "field.obj", obj);
    let text =
        BASE.replace(
            "position_m = [0.0, 0.0, 0.0]",
            "position_m = [3.0, -2.0, 5.0]",
        )
        .replace(
            "look_at_m = [0.0, 0.0, -1.0]",
            "look_at_m = [4.0, 1.0, 1.0]\nup = [0.0, 0.0, 1.0]",
        ) + "\n[[mesh]]\nfile = \"field.obj\"\nalbedo = 0.5\ntranslation_m = [4.0, 1.0, 1.0]\n";
    parse_scene_str(&text, dir.path(), "tilted.toml").unwrap()
}

/// One f32 ulp at |x| (the spacing of f32 numbers there).
fn ulp(x: f32) -> f32 {
    let x = x.abs().max(f32::MIN_POSITIVE);
    f32::from_bits(x.to_bits() + 1) - x
}

#[test]
fn the_camera_frame_puts_the_camera_at_the_origin_looking_down_minus_z() {
    let scene = tilted_scene();
    let frame = scene.geometry.frame;
    assert_eq!(frame, DeviceFrame::of_camera(&scene.camera));
    let r = frame.rotation;
    assert!((r * r.transpose() - glam::DMat3::IDENTITY).abs_diff_eq(glam::DMat3::ZERO, 1e-15));
    assert!((r.determinant() - 1.0).abs() < 1e-15);
    assert_eq!(frame.to_device(scene.camera.position_m), DVec3::ZERO);
    let gaze = scene.camera.look_at_m - scene.camera.position_m;
    let look = frame.to_device(scene.camera.look_at_m);
    assert!((look - DVec3::new(0.0, 0.0, -gaze.length())).length() < 1e-14);
    // Up (+z in the world) maps into the device's y–z plane, on the +y side.
    let up = frame.to_device_vector(DVec3::Z);
    assert!(up.x.abs() < 1e-15 && up.y > 0.0, "{up}");
    // The round trip is exact to f64 rounding.
    let p = DVec3::new(-1.25, 7.5, 0.1);
    assert!((frame.to_world(frame.to_device(p)) - p).length() < 1e-14);
    // The stored numbers are small: the field is ~5 m from the camera.
    for t in &scene.geometry.triangles {
        for v in t {
            assert!(v.length() < 7.0, "{v}");
        }
    }
}

#[test]
fn the_identity_frame_keeps_world_numbers_bit_for_bit() {
    let p = DVec3::new(123_456.789, -0.1, 3.0e-9);
    assert_eq!(DeviceFrame::IDENTITY.to_device(p), p);
    assert_eq!(DeviceFrame::IDENTITY.to_world(p), p);
    assert_eq!(DeviceFrame::default(), DeviceFrame::IDENTITY);
}

#[test]
fn push_world_counts_what_it_skips_as_stored() {
    let mut g = Geometry::default();
    g.push_world([DVec3::ZERO, DVec3::X, DVec3::Y], 0);
    g.push_world([DVec3::ZERO, DVec3::X, DVec3::new(f64::NAN, 0.0, 0.0)], 0);
    g.push_world([DVec3::ZERO, DVec3::X, DVec3::X * 2.0], 0);
    // Non-degenerate in f64, collapsed once cast to f32: its area as stored is zero.
    g.push_world([DVec3::ZERO, DVec3::X, DVec3::new(0.5, 1e-50, 0.0)], 0);
    // Finite in f64, infinite in f32.
    g.push_world([DVec3::ZERO, DVec3::X, DVec3::Y * 1e39], 0);
    assert_eq!(g.triangles, vec![[Vec3::ZERO, Vec3::X, Vec3::Y]]);
    assert_eq!((g.skipped_degenerate, g.skipped_non_finite), (2, 2));
}

fn moved_device_coordinates_agree(rotation: DQuat, offset: DVec3) -> Result<(), TestCaseError> {
    let scene = tilted_scene();
    let moved = scene.rigidly_moved(rotation, offset);
    // The camera and the light follow, and the frame follows the camera.
    let expected_camera = rotation * scene.camera.position_m + offset;
    prop_assert!(
        (moved.camera.position_m - expected_camera).length() <= 1e-9 * (1.0 + offset.length())
    );
    prop_assert_eq!(moved.geometry.frame, DeviceFrame::of_camera(&moved.camera));
    prop_assert_eq!(
        moved.geometry.triangles.len(),
        scene.geometry.triangles.len()
    );
    for (a, b) in scene
        .geometry
        .triangles
        .iter()
        .zip(&moved.geometry.triangles)
    {
        for (u, v) in a.iter().zip(b) {
            for k in 0..3 {
                // At most one f32 ulp of the coordinate: the f64 rounding of the move
                // (≤ 1.2e-10 m at 10⁶ m) can only tip a half-ulp boundary.
                prop_assert!(
                    (u[k] - v[k]).abs() <= ulp(u[k]),
                    "coordinate {} vs {} (offset {}, rotation {})",
                    u[k],
                    v[k],
                    offset,
                    rotation
                );
            }
        }
    }
    // World positions move as asked.
    for (a, b) in scene
        .geometry
        .world_triangles()
        .zip(moved.geometry.world_triangles())
    {
        for (u, v) in a.iter().zip(&b) {
            let want = rotation * *u + offset;
            prop_assert!((*v - want).length() <= 1e-6, "{} vs {}", v, want);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn a_rigid_move_up_to_a_million_metres_keeps_the_device_coordinates(
        offset in prop::array::uniform3(-1e6f64..1e6),
        // A rotation as its scaled axis: any axis, angles up to 3√3 rad.
        rotation in prop::array::uniform3(-3.0f64..3.0),
    ) {
        let rotation = DQuat::from_scaled_axis(DVec3::from(rotation));
        moved_device_coordinates_agree(rotation, DVec3::from(offset))?;
    }
}

#[test]
fn scene_files_far_from_the_origin_store_the_same_numbers() {
    // The same scene file with every position shifted by a UTM-like offset: parsed,
    // not moved in code.
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "tri.obj",
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n",
    );
    let scene_at = |o: [f64; 3]| {
        let text =
            BASE.replace(
                "position_m = [0.0, 0.0, 0.0]",
                &format!("position_m = [{}, {}, {}]", o[0], o[1], o[2]),
            )
            .replace(
                "look_at_m = [0.0, 0.0, -1.0]",
                &format!("look_at_m = [{}, {}, {}]", o[0], o[1], o[2] - 1.0),
            ) + &format!(
                "\n[[mesh]]\nfile = \"tri.obj\"\nalbedo = 0.5\ntranslation_m = [{}, {}, {}]\n",
                o[0] + 0.25,
                o[1] - 0.5,
                o[2] - 2.0
            );
        parse_scene_str(&text, dir.path(), "far.toml").unwrap()
    };
    let near = scene_at([0.0, 0.0, 0.0]);
    let far = scene_at([612_345.678, 4_312_345.678, 123.456]);
    assert_eq!(near.geometry.triangles, far.geometry.triangles);
    assert_eq!(
        far.geometry.triangles[0][0],
        Vec3::new(-0.75, -1.5, -2.0),
        "stored relative to the camera"
    );
}
