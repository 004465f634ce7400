//! The light-transport fields of the scene file: `[integrator]`, spot lights, thin-lens
//! cameras and mesh materials (kind, roughness, emission): resolution, defaults and the
//! `file:line:col: field: message` errors.

mod common;

use std::path::Path;

use beatnote_scene::*;
use common::{BASE, base_with, scene_error_in, write};
use glam::DVec3;

fn parse(text: &str) -> Result<Scene, SceneError> {
    parse_scene_str(text, Path::new("/scenes/test"), "scene.toml")
}

#[track_caller]
fn assert_error(text: &str, expected: &str) {
    match parse(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with(expected),
                "got:      {msg}\nexpected: {expected}…"
            );
        }
    }
}

#[test]
fn integrator_defaults_to_direct_light_and_resolves_its_fields() {
    let scene = parse(BASE).unwrap();
    assert_eq!(scene.integrator, Integrator::default());
    assert_eq!(scene.integrator.max_bounces, 1);
    assert_eq!(scene.integrator.rr_start_bounce, 3);
    let scene = parse(&format!(
        "{BASE}\n[integrator]\nmax_bounces = 4\nrr_start_bounce = 2\n"
    ))
    .unwrap();
    assert_eq!(
        scene.integrator,
        Integrator {
            max_bounces: 4,
            rr_start_bounce: 2
        }
    );
}

#[test]
fn integrator_values_are_checked() {
    // BASE has 23 lines; [integrator] is line 25, its first key line 26.
    assert_error(
        &format!("{BASE}\n[integrator]\nmax_bounces = 0\n"),
        "scene.toml:26:15: integrator.max_bounces: 0 must be in 1..=64",
    );
    assert_error(
        &format!("{BASE}\n[integrator]\nmax_bounces = 65\n"),
        "scene.toml:26:15: integrator.max_bounces: 65 must be in 1..=64",
    );
    assert_error(
        &format!("{BASE}\n[integrator]\nrr_start_bounce = 0\n"),
        "scene.toml:26:19: integrator.rr_start_bounce: 0",
    );
    assert_error(
        &format!("{BASE}\n[integrator]\nmax_bounce = 3\n"),
        "scene.toml:26:1: integrator.max_bounce: unknown field `max_bounce`, expected `max_bounces` or `rr_start_bounce`; did you mean `max_bounces`?",
    );
}

#[test]
fn spot_light_resolves_with_defaults_and_normalised_direction() {
    let spot = base_with(
        "type = \"point\"\npower_w = 1.0",
        "type = \"spot\"\npower_w = 2.0\ndirection = [0, 0, -2]\ncutoff_angle_deg = 30\nbeam_width_deg = 10",
    );
    let scene = parse(&spot).unwrap();
    assert_eq!(
        scene.lights,
        vec![Light::Spot {
            position_m: DVec3::ZERO,
            direction: DVec3::new(0.0, 0.0, -1.0),
            power_w: 2.0,
            cutoff_angle_deg: 30.0,
            beam_width_deg: 10.0,
        }]
    );
    // Defaults: along the camera's view, Mitsuba's 20° cutoff and ¾ of it as beam width.
    let scene = parse(&base_with("type = \"point\"", "type = \"spot\"")).unwrap();
    let Light::Spot {
        direction,
        cutoff_angle_deg,
        beam_width_deg,
        ..
    } = scene.lights[0]
    else {
        panic!("spot expected")
    };
    assert_eq!(direction, DVec3::new(0.0, 0.0, -1.0));
    assert_eq!((cutoff_angle_deg, beam_width_deg), (20.0, 15.0));
}

#[test]
fn spot_intensity_integrates_to_its_power() {
    // ∫ I dω over the sphere equals power_w for the smoothstep falloff in cos θ.
    let light = Light::Spot {
        position_m: DVec3::ZERO,
        direction: DVec3::Z,
        power_w: 3.0,
        cutoff_angle_deg: 40.0,
        beam_width_deg: 25.0,
    };
    let i0 = light.peak_intensity_w_sr();
    let (cos_cut, cos_beam) = (40f64.to_radians().cos(), 25f64.to_radians().cos());
    let n = 200_000;
    let mut power = 0.0;
    for k in 0..n {
        let c = -1.0 + 2.0 * (k as f64 + 0.5) / n as f64;
        let t = ((c - cos_cut) / (cos_beam - cos_cut)).clamp(0.0, 1.0);
        power += i0 * t * t * (3.0 - 2.0 * t) * std::f64::consts::TAU * 2.0 / n as f64;
    }
    assert!((power - 3.0).abs() < 1e-6, "power {power}");
    let point = Light::Point {
        position_m: DVec3::ZERO,
        power_w: 4.0 * std::f64::consts::PI,
    };
    assert_eq!(point.peak_intensity_w_sr(), 1.0);
}

#[test]
fn spot_fields_are_checked() {
    let with = |extra: &str| base_with("power_w = 1.0", &format!("power_w = 1.0\n{extra}"));
    assert_error(
        &with("direction = [0, 0, 1]"),
        "scene.toml:15:13: light[0].direction: only used with type = \"spot\"",
    );
    let spot = |extra: &str| {
        base_with(
            "type = \"point\"\npower_w = 1.0",
            &format!("type = \"spot\"\npower_w = 1.0\n{extra}"),
        )
    };
    assert_error(
        &spot("direction = [0, 0, 0]"),
        "scene.toml:15:13: light[0].direction: [0, 0, 0] has no direction",
    );
    assert_error(
        &spot("cutoff_angle_deg = 180"),
        "scene.toml:15:20: light[0].cutoff_angle_deg: 180 must be in (0, 180) degrees",
    );
    assert_error(
        &spot("cutoff_angle_deg = 10\nbeam_width_deg = 12"),
        "scene.toml:16:18: light[0].beam_width_deg: 12 must be in (0, cutoff_angle_deg = 10]",
    );
}

#[test]
fn thin_lens_needs_both_fields_and_jittered_sampling() {
    let lens = |fields: &str| {
        base_with(
            "spp = 1\nsampling = \"center\"",
            &format!("spp = 4\nsampling = \"jittered\"\n{fields}"),
        )
    };
    let scene = parse(&lens("aperture_diameter_m = 0.01\nfocus_distance_m = 0.25")).unwrap();
    assert_eq!(
        scene.camera.lens,
        Lens::ThinLens {
            aperture_diameter_m: 0.01,
            focus_distance_m: 0.25
        }
    );
    // A zero aperture is a pinhole.
    let scene = parse(&lens("aperture_diameter_m = 0\nfocus_distance_m = 1")).unwrap();
    assert_eq!(scene.camera.lens, Lens::Pinhole);
    assert_eq!(parse(BASE).unwrap().camera.lens, Lens::Pinhole);
    assert_error(
        &lens("aperture_diameter_m = 0.01"),
        "scene.toml:11:23: camera.focus_distance_m: a thin lens (aperture_diameter_m) needs focus_distance_m",
    );
    assert_error(
        &lens("focus_distance_m = 1"),
        "scene.toml:11:20: camera.focus_distance_m: only used with aperture_diameter_m",
    );
    assert_error(
        &lens("aperture_diameter_m = -1\nfocus_distance_m = 1"),
        "scene.toml:11:23: camera.aperture_diameter_m: -1 m must be finite and at least 0",
    );
    assert_error(
        &lens("aperture_diameter_m = 0.1\nfocus_distance_m = 0"),
        "scene.toml:12:20: camera.focus_distance_m: 0 m must be positive and finite",
    );
    assert_error(
        &base_with(
            "sampling = \"center\"",
            "sampling = \"center\"\naperture_diameter_m = 0.01\nfocus_distance_m = 1",
        ),
        "scene.toml:10:12: camera.sampling: \"center\" traces only the lens centre",
    );
}

#[test]
fn mesh_materials_resolve_kind_roughness_and_emission() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "t.obj",
        "v 0 0 -1\nv 1 0 -1\nv 0 1 -1\nf 1 2 3\n",
    );
    let text = format!(
        "{BASE}\n[[mesh]]\nfile = \"t.obj\"\nmaterial = \"ggx\"\nalbedo = 0.9\nroughness = 0.3\n\n\
         [[mesh]]\nfile = \"t.obj\"\nmaterial = \"mirror\"\nalbedo = 1.0\n\n\
         [[mesh]]\nfile = \"t.obj\"\nemission_w_m2_sr = 10\n"
    );
    let scene = parse_scene_str(&text, dir.path(), "scene.toml").unwrap();
    assert_eq!(
        scene.materials,
        vec![
            Material {
                kind: MaterialKind::Ggx,
                albedo: 0.9,
                roughness: 0.3,
                emission_w_m2_sr: 0.0
            },
            Material {
                kind: MaterialKind::Mirror,
                albedo: 1.0,
                roughness: 1.0,
                emission_w_m2_sr: 0.0
            },
            Material {
                kind: MaterialKind::Lambertian,
                albedo: 0.5,
                roughness: 1.0,
                emission_w_m2_sr: 10.0
            },
        ]
    );
    assert_eq!(scene.geometry.material_index, vec![0, 1, 2]);
}

#[test]
fn mesh_material_fields_are_checked_before_loading() {
    let cases = [
        (
            "material = \"ggx\"",
            "scene.toml:27:12: mesh[0].roughness: material = \"ggx\" needs roughness",
        ),
        (
            "material = \"ggx\"\nroughness = 0",
            "scene.toml:28:13: mesh[0].roughness: 0 must be in (0, 1]",
        ),
        (
            "material = \"ggx\"\nroughness = 1.5",
            "scene.toml:28:13: mesh[0].roughness: 1.5 must be in (0, 1]",
        ),
        (
            "roughness = 0.5",
            "scene.toml:27:13: mesh[0].roughness: only used with material = \"ggx\"",
        ),
        (
            "emission_w_m2_sr = -1",
            "scene.toml:27:20: mesh[0].emission_w_m2_sr: -1 W/(m² sr) must be finite and at least 0",
        ),
        (
            "material = \"glossy\"",
            "scene.toml:27:12: mesh[0].material: unknown variant `glossy`, expected one of `lambertian`, `mirror`, `ggx`",
        ),
    ];
    for (line, expected) in cases {
        assert_error(
            &format!("{BASE}\n[[mesh]]\nfile = \"missing.obj\"\n{line}\n"),
            expected,
        );
    }
}

#[test]
fn an_emissive_mesh_is_a_light() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "t.obj",
        "v 0 0 -1\nv 1 0 -1\nv 0 1 -1\nf 1 2 3\n",
    );
    let no_light = base_with("[[light]]\ntype = \"point\"\npower_w = 1.0\n", "");
    let text = format!("{no_light}\n[[mesh]]\nfile = \"t.obj\"\nemission_w_m2_sr = 1\n");
    let scene = parse_scene_str(&text, dir.path(), "scene.toml").unwrap();
    assert!(scene.lights.is_empty());
    let text = format!("{no_light}\n[[mesh]]\nfile = \"t.obj\"\n");
    let msg = scene_error_in(dir.path(), &text);
    assert!(
        msg.starts_with("scene.toml:1:1: light: the scene has no light"),
        "{msg}"
    );
}
