//! The scene file: resolution of every field, defaults, and the error messages
//! (`file:line:col: field: message`) for unknown keys, wrong types and bad values.

mod common;

use std::path::Path;

use beatnote_scene::*;
use beatnote_sensor::Waveform;
use common::{BASE, base_with, scene_error_in, write};
use glam::{DVec3, Vec3};

fn parse(text: &str) -> Result<Scene, SceneError> {
    parse_scene_str(text, Path::new("/scenes/test"), "scene.toml")
}

/// The error message for `text`, which must not parse.
fn error(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[track_caller]
fn assert_error(text: &str, expected: &str) {
    let msg = error(text);
    assert!(
        msg.starts_with(expected),
        "got:      {msg}\nexpected: {expected}…"
    );
}

/// The scene of `full_scene_with_obj_quad_resolves_every_field`: no field left to its
/// default (its mesh `plane.obj` is a quad).
const FULL_SCENE: &str = r#"
version = 1
seed = 42

[camera]
position_m = [0.0, 0.5, 1.0]
look_at_m = [0, 0.5, -1]
up = [1.0, 0.0, 0.0]
fov_deg = 60
resolution = [32, 24]
spp = 16
sampling = "jittered"

[[light]]
type = "point"
power_w = 2.5
position_m = [1, 2, 3]

[[light]]
type = "point"
power_w = 0.5

[[mesh]]
file = "plane.obj"
albedo = 0.8
translation_m = [0, 0, -2]

[film]
bin_width_opl_m = 2e-3
temporal_bins = 128
origin = "fixed"
start_opl_m = 1.5

[sensor]
type = "homodyne"
waveform = "square"
frequencies_hz = [20e6]
exposure_s = 2e-3

[output]
directory = "renders"
name = "quad"
"#;

/// `world` equals `expected` vertex by vertex, to 1e-6 m.
#[track_caller]
fn assert_triangles_near(world: &[[DVec3; 3]], expected: &[[DVec3; 3]]) {
    assert_eq!(world.len(), expected.len());
    for (got, want) in world.iter().zip(expected) {
        for (g, w) in got.iter().zip(want) {
            assert!((*g - *w).length() < 1e-6, "vertex {g} != {w}");
        }
    }
}

#[test]
fn full_scene_with_obj_quad_resolves_every_field() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "plane.obj",
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3 4\n",
    );
    let scene = parse_scene_str(FULL_SCENE, dir.path(), "plane.toml").unwrap();
    assert_eq!(scene.source, None);
    assert_eq!(scene.seed, 42);
    assert_eq!(
        scene.camera,
        Camera {
            position_m: DVec3::new(0.0, 0.5, 1.0),
            look_at_m: DVec3::new(0.0, 0.5, -1.0),
            up: DVec3::X,
            fov_deg: 60.0,
            width_px: 32,
            height_px: 24,
            spp: 16,
            sampling: PixelSampling::Jittered,
            lens: Lens::Pinhole,
        }
    );
    assert_eq!(
        scene.lights,
        vec![
            Light::Point {
                position_m: DVec3::new(1.0, 2.0, 3.0),
                power_w: 2.5
            },
            // Omitted position: co-located with the camera.
            Light::Point {
                position_m: DVec3::new(0.0, 0.5, 1.0),
                power_w: 0.5
            },
        ]
    );
    // Stored in the camera's frame (origin at the camera, x right, y up, z backwards;
    // up = +x here), so the f32 numbers are lengths within the scene.
    assert_eq!(scene.geometry.frame, DeviceFrame::of_camera(&scene.camera));
    let expected_world = [
        [
            DVec3::new(-1.0, -1.0, -2.0),
            DVec3::new(1.0, -1.0, -2.0),
            DVec3::new(1.0, 1.0, -2.0),
        ],
        [
            DVec3::new(-1.0, -1.0, -2.0),
            DVec3::new(1.0, 1.0, -2.0),
            DVec3::new(-1.0, 1.0, -2.0),
        ],
    ];
    let world: Vec<[DVec3; 3]> = scene.geometry.world_triangles().collect();
    assert_triangles_near(&world, &expected_world);
    // The first vertex in the camera frame: camera at (0, 0.5, 1) looking along −z
    // with up +x, so device x (right) = world −y, device y (up) = world x.
    let v0 = scene.geometry.triangles[0][0];
    assert!((v0 - Vec3::new(1.5, -1.0, -3.0)).length() < 1e-6, "{v0}");
    assert_eq!(scene.geometry.material_index, vec![0, 0]);
    assert_eq!(
        (
            scene.geometry.skipped_degenerate,
            scene.geometry.skipped_non_finite
        ),
        (0, 0)
    );
    assert_eq!(scene.materials, vec![Material::lambertian(0.8)]);
    assert_eq!(
        scene.film,
        Film {
            bin_width_opl_m: 2e-3,
            temporal_bins: 128,
            origin: FilmOrigin::Fixed { start_opl_m: 1.5 }
        }
    );
    assert_eq!(scene.sensor.waveform, Some(Waveform::Square));
    assert_eq!(scene.sensor.frequencies_hz, vec![20e6]);
    assert_eq!(scene.sensor.exposure_s, Some(2e-3));
    // Four phase steps by default: one frame each.
    assert_eq!(scene.sensor.measurements().unwrap()[0].frames.len(), 4);
    assert_eq!(scene.output.directory, dir.path().join("renders"));
    assert_eq!(scene.output.name, "quad");
}

#[test]
fn defaults_apply_and_zero_meshes_is_allowed() {
    let text = BASE
        .replace("seed = 7\n", "")
        .replace("spp = 1\n", "")
        .replace("sampling = \"center\"\n", "");
    let scene = parse_scene_str(&text, Path::new("/scenes/test"), "dir/plane.toml").unwrap();
    assert_eq!(scene.seed, 0);
    assert_eq!(scene.camera.up, DVec3::Y);
    assert_eq!(scene.camera.spp, 1);
    assert_eq!(scene.camera.sampling, PixelSampling::Jittered);
    assert_eq!(
        scene.lights,
        vec![Light::Point {
            position_m: DVec3::ZERO,
            power_w: 1.0
        }]
    );
    assert_eq!(scene.film.origin, FilmOrigin::FirstHit);
    assert_eq!(scene.geometry, Geometry::default());
    assert!(scene.materials.is_empty());
    assert_eq!(scene.output.directory, Path::new("/scenes/test/out"));
    assert_eq!(scene.output.name, "plane");
    // Center sampling with the default spp is fine.
    assert_eq!(parse(BASE).unwrap().camera.sampling, PixelSampling::Center);
}

#[test]
fn load_scene_reads_the_file_and_resolves_paths_against_its_directory() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "quad.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    let path = dir.path().join("room.toml");
    write(
        dir.path(),
        "room.toml",
        format!("{BASE}\n[[mesh]]\nfile = \"quad.obj\"\n"),
    );
    let scene = load_scene(&path).unwrap();
    assert_eq!(scene.source.as_deref(), Some(path.as_path()));
    assert_eq!(scene.geometry.triangles.len(), 1);
    assert_eq!(scene.output.directory, dir.path().join("out"));
    assert_eq!(scene.output.name, "room");

    // Messages name the file as given.
    write(
        dir.path(),
        "bad.toml",
        base_with("fov_deg = 40.0", "fov_deg = 190"),
    );
    let bad = dir.path().join("bad.toml");
    let msg = load_scene(&bad).unwrap_err().to_string();
    assert_eq!(
        msg,
        format!(
            "{}:7:11: camera.fov_deg: 190 must be in (0, 180) degrees",
            bad.display()
        )
    );

    let missing = dir.path().join("none.toml");
    let msg = load_scene(&missing).unwrap_err().to_string();
    assert!(
        msg.starts_with(&format!("{}: cannot read scene file: ", missing.display())),
        "{msg}"
    );
}

#[test]
fn unknown_keys_name_the_location_and_suggest_the_nearest_key() {
    let msg = error(&base_with("fov_deg = 40.0", "fov_dg = 40.0"));
    assert!(
        msg.starts_with("scene.toml:7:1: camera.fov_dg: unknown field `fov_dg`, expected one of"),
        "{msg}"
    );
    // toml's list of expected keys is kept, then the suggestion.
    assert!(msg.contains("`fov_deg`, `resolution`"), "{msg}");
    assert!(msg.ends_with("; did you mean `fov_deg`?"), "{msg}");

    let msg = error(&base_with("seed = 7", "sed = 7"));
    assert!(
        msg.starts_with("scene.toml:2:1: sed: unknown field `sed`"),
        "{msg}"
    );
    assert!(msg.ends_with("did you mean `seed`?"), "{msg}");

    let msg = error(&base_with("power_w = 1.0", "power = 1.0"));
    assert!(
        msg.starts_with("scene.toml:14:1: light[0].power: unknown field `power`"),
        "{msg}"
    );
    assert!(msg.ends_with("did you mean `power_w`?"), "{msg}");

    let msg = error(&base_with(
        "frequencies_hz = [30e6]",
        "frequency_hz = [30e6]",
    ));
    assert!(
        msg.starts_with("scene.toml:23:1: sensor.frequency_hz: unknown field"),
        "{msg}"
    );
    assert!(msg.ends_with("did you mean `frequencies_hz`?"), "{msg}");

    let msg = error(&format!("{BASE}[output]\ndir = \"x\"\n"));
    assert!(
        msg.starts_with("scene.toml:25:1: output.dir: unknown field `dir`"),
        "{msg}"
    );
    assert!(msg.ends_with("did you mean `directory`?"), "{msg}");

    // Nothing close: no suggestion, the expected list is still there.
    let msg = error(&base_with("fov_deg = 40.0", "fov_deg = 40.0\ncolour = 1"));
    assert!(
        msg.contains("camera.colour: unknown field `colour`, expected one of"),
        "{msg}"
    );
    assert!(!msg.contains("did you mean"), "{msg}");
}

#[test]
fn unknown_variants_suggest_the_nearest_value() {
    assert_error(
        &base_with("sampling = \"center\"", "sampling = \"jitered\""),
        "scene.toml:10:12: camera.sampling: unknown variant `jitered`, expected `center` or `jittered`; did you mean `jittered`?",
    );
    assert_error(
        &base_with("type = \"point\"", "type = \"spto\""),
        "scene.toml:13:8: light[0].type: unknown variant `spto`, expected `point` or `spot`; did you mean `spot`?",
    );
    assert_error(
        &base_with("waveform = \"sine\"", "waveform = \"sin\""),
        "scene.toml:22:12: sensor.waveform: unknown variant `sin`, expected one of `sine`, `square`, `triangle`; did you mean `sine`?",
    );
}

#[test]
fn wrong_types_name_the_field_and_the_expected_type() {
    assert_error(
        &base_with("fov_deg = 40.0", "fov_deg = \"wide\""),
        "scene.toml:7:11: camera.fov_deg: invalid type: string \"wide\", expected f64",
    );
    assert_error(
        &base_with("resolution = [64, 48]", "resolution = [64, 4.8]"),
        "scene.toml:8:19: camera.resolution[1]: invalid type: floating point `4.8`, expected u32",
    );
    assert_error(
        &base_with("resolution = [64, 48]", "resolution = [64, -48]"),
        "scene.toml:8:19: camera.resolution[1]: invalid value: integer `-48`, expected u32",
    );
    assert_error(
        &base_with("resolution = [64, 48]", "resolution = [64]"),
        "scene.toml:8:14: camera.resolution: invalid length 1, expected an array of length 2",
    );
    assert_error(
        &base_with("[camera]", "camera = 3"),
        "scene.toml:4:10: camera: invalid type: integer `3`",
    );
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{BASE}\n[[mesh]]\nfile = \"a.obj\"\nscale = \"big\"\n");
    let msg = scene_error_in(dir.path(), &text);
    assert!(
        msg.starts_with("scene.toml:27:9: mesh[0].scale: invalid type: string \"big\", expected a number or an array [sx, sy, sz]"),
        "{msg}"
    );
}

#[test]
fn missing_required_fields_point_at_their_table() {
    assert_error(
        &base_with("fov_deg = 40.0\n", ""),
        "scene.toml:4:1: camera.fov_deg: missing field `fov_deg`",
    );
    assert_error(
        &base_with("[film]\nbin_width_opl_m = 1e-3\ntemporal_bins = 256\n", ""),
        "scene.toml:1:1: film: missing field `film`",
    );
    assert_error(
        &format!("{BASE}\n[[mesh]]\nalbedo = 0.5\n"),
        "scene.toml:25:1: mesh[0].file: missing field `file`",
    );
}

// One flat table, long by nature: each case is a BASE edit and the message it must give.
#[test]
fn out_of_range_values_are_reported_at_the_value() {
    let cases = [
        (
            "fov_deg = 40.0",
            "fov_deg = 190",
            "scene.toml:7:11: camera.fov_deg: 190 must be in (0, 180) degrees",
        ),
        (
            "fov_deg = 40.0",
            "fov_deg = 0",
            "scene.toml:7:11: camera.fov_deg: 0 must be in (0, 180) degrees",
        ),
        (
            "fov_deg = 40.0",
            "fov_deg = nan",
            "scene.toml:7:11: camera.fov_deg: NaN must be in (0, 180) degrees",
        ),
        (
            "resolution = [64, 48]",
            "resolution = [0, 48]",
            "scene.toml:8:14: camera.resolution: [0, 48]: width and height must each be at least 1 pixel",
        ),
        (
            "spp = 1",
            "spp = 0",
            "scene.toml:9:7: camera.spp: 0 samples per pixel",
        ),
        (
            "spp = 1",
            "spp = 4",
            "scene.toml:10:12: camera.sampling: \"center\" with spp = 4 would trace the same ray 4 times",
        ),
        (
            "position_m = [0.0, 0.0, 0.0]",
            "position_m = [0.0, inf, 0.0]",
            "scene.toml:5:14: camera.position_m: [0.0, inf, 0.0] must be finite",
        ),
        (
            "look_at_m = [0.0, 0.0, -1.0]",
            "look_at_m = [0.0, 0.0, 0.0]",
            "scene.toml:6:13: camera.look_at_m: equals camera.position_m",
        ),
        (
            "look_at_m = [0.0, 0.0, -1.0]",
            "look_at_m = [0.0, -3.0, 0.0]",
            "scene.toml:6:13: camera.up: the default [0, 1, 0] is zero or parallel to the view direction",
        ),
        (
            "look_at_m = [0.0, 0.0, -1.0]",
            "look_at_m = [0.0, 0.0, -1.0]\nup = [0, 0, 2]",
            "scene.toml:7:6: camera.up: [0.0, 0.0, 2.0] is zero or parallel to the view direction",
        ),
        (
            "power_w = 1.0",
            "power_w = -1.0",
            "scene.toml:14:11: light[0].power_w: -1 W must be positive and finite",
        ),
        (
            "power_w = 1.0",
            "power_w = 0",
            "scene.toml:14:11: light[0].power_w: 0 W must be positive and finite",
        ),
        (
            "power_w = 1.0",
            "power_w = 1.0\nposition_m = [nan, 0, 0]",
            "scene.toml:15:14: light[0].position_m: [NaN, 0.0, 0.0] must be finite",
        ),
        (
            "temporal_bins = 256",
            "temporal_bins = 0",
            "scene.toml:18:17: film.temporal_bins: 0 bins; use at least 1",
        ),
        (
            "bin_width_opl_m = 1e-3",
            "bin_width_opl_m = 0.0",
            "scene.toml:17:19: film.bin_width_opl_m: 0 m must be positive and finite",
        ),
        (
            "bin_width_opl_m = 1e-3",
            "bin_width_opl_m = -1e-3",
            "scene.toml:17:19: film.bin_width_opl_m: -0.001 m must be positive and finite",
        ),
        (
            "temporal_bins = 256",
            "temporal_bins = 256\nstart_opl_m = 1.0",
            "scene.toml:19:15: film.start_opl_m: only used with origin = \"fixed\"",
        ),
        (
            "temporal_bins = 256",
            "temporal_bins = 256\norigin = \"fixed\"",
            "scene.toml:19:10: film.start_opl_m: origin = \"fixed\" needs start_opl_m",
        ),
        (
            "temporal_bins = 256",
            "temporal_bins = 256\norigin = \"fixed\"\nstart_opl_m = -2",
            "scene.toml:20:15: film.start_opl_m: -2 m must be finite and at least 0",
        ),
        (
            "frequencies_hz = [30e6]",
            "frequencies_hz = [-30e6]",
            "scene.toml:23:19: sensor.frequencies_hz[0]: -30000000 Hz must be positive and finite",
        ),
        (
            "frequencies_hz = [30e6]",
            "frequencies_hz = [30e6]\nharmonics = 0",
            "scene.toml:24:13: sensor.harmonics: 0 must be in 1..=63",
        ),
        (
            "version = 1",
            "version = 2",
            "scene.toml:1:11: version: scene file version 2 is not supported; supported versions: 1",
        ),
        (
            "version = 1",
            "version = \"1\"",
            "scene.toml:1:11: version: must be an integer (supported versions: 1), not a string",
        ),
        (
            "version = 1\n",
            "",
            "scene.toml:1:1: version: missing; start the file with `version = 1`",
        ),
    ];
    for (from, to, expected) in cases {
        assert_error(&base_with(from, to), expected);
    }
}

#[test]
fn version_is_checked_before_the_rest_of_the_schema() {
    // A future file with keys this version does not know still says "unsupported version".
    assert_error(
        "version = 3\n[scene]\nthing = 1\n",
        "scene.toml:1:11: version: scene file version 3 is not supported",
    );
}

#[test]
fn mesh_entry_values_are_validated_before_loading() {
    let cases = [
        (
            "albedo = 1.5",
            "scene.toml:27:10: mesh[0].albedo: 1.5 must be in [0, 1]",
        ),
        (
            "albedo = -0.1",
            "scene.toml:27:10: mesh[0].albedo: -0.1 must be in [0, 1]",
        ),
        (
            "scale = 0",
            "scene.toml:27:9: mesh[0].scale: [0.0, 0.0, 0.0]: every factor must be nonzero and finite",
        ),
        (
            "scale = [1, 0, 1]",
            "scene.toml:27:9: mesh[0].scale: [1.0, 0.0, 1.0]: every factor",
        ),
        (
            "rotation_deg = [0, nan, 0]",
            "scene.toml:27:16: mesh[0].rotation_deg: [0.0, NaN, 0.0] must be finite",
        ),
        (
            "translation_m = [0, 0]",
            "scene.toml:27:17: mesh[0].translation_m: invalid length 2",
        ),
    ];
    for (line, expected) in cases {
        // The file does not exist: validation must fail first.
        assert_error(
            &format!("{BASE}\n[[mesh]]\nfile = \"missing.obj\"\n{line}\n"),
            expected,
        );
    }
}

#[test]
fn missing_mesh_file_names_the_entry_the_path_and_the_os_error() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{BASE}\n[[mesh]]\nfile = \"meshes/missing.obj\"\n");
    let err = parse_scene_str(&text, dir.path(), "scene.toml").unwrap_err();
    let path = dir.path().join("meshes/missing.obj");
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!(
            "scene.toml:26:8: mesh[0].file: cannot load mesh `{}`: ",
            path.display()
        )),
        "{msg}"
    );
    assert!(msg.contains("No such file or directory"), "{msg}");
    assert_eq!(err.field(), Some("mesh[0].file"));
    assert_eq!(err.location().map(|l| (l.line, l.column)), Some((26, 8)));
    let SceneError::Mesh { error, .. } = err else {
        panic!("expected a mesh error");
    };
    assert!(matches!(*error, MeshError::Io(_)));
}

#[test]
fn a_scene_needs_a_light() {
    let text = base_with("[[light]]\ntype = \"point\"\npower_w = 1.0\n", "");
    assert_error(
        &text,
        "scene.toml:1:1: light: the scene has no light; add a [[light]] table",
    );
}

#[test]
fn output_name_must_be_a_plain_stem() {
    assert_error(
        &format!("{BASE}[output]\nname = \"a/b\"\n"),
        "scene.toml:25:8: output.name: \"a/b\" must be a plain file stem",
    );
}

#[test]
fn toml_syntax_errors_have_a_location() {
    let msg = error(&base_with("fov_deg = 40.0", "fov_deg = = 40.0"));
    assert!(msg.starts_with("scene.toml:7:"), "{msg}");
    assert!(msg.contains("TOML syntax error"), "{msg}");
    assert!(matches!(parse("a = [1,\n"), Err(SceneError::Syntax { .. })));
}
