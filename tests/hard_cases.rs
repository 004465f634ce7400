//! SPEC §11: the hard cases, each a named test through the real GPU path (and the
//! plain-Rust reference where it applies). Each test says in one comment what would
//! go wrong without the mechanism it guards.

mod common;

use beatnote_bvh::SceneBvh;
use beatnote_gpu::layout::{DecodedPixel, FLAG_RETURN};
use beatnote_gpu::{RenderOptions, modulate_and_decode, render};
use beatnote_scene::{PixelSampling, Scene};
use beatnote_sensor::config::{SensorConfig, Waveform};
use beatnote_sensor::decode::{PixelHistogram, decode, frames, unwrap};
use beatnote_sensor::frames::SensorModel;
use beatnote_sensor::phase::C_M_PER_S;
use beatnote_transport::TransportSetup;
use beatnote_transport::reference::Transient;
use glam::Vec3;

fn render_scene(scene: &Scene) -> Vec<DecodedPixel> {
    let ctx = common::gpu();
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
    let model = scene.sensor.model().unwrap();
    render(
        &ctx,
        &TransportSetup::new(scene),
        &bvh,
        &model,
        &RenderOptions::default(),
        &mut |_| {},
    )
    .unwrap()
    .pixels
}

fn decode_on_gpu(model: &SensorModel, paths: &[f64]) -> (Transient, Vec<DecodedPixel>) {
    let scene = common::plane_scene(1.0, paths.len() as u32, 1, 1, PixelSampling::Center);
    let tr = common::single_paths(paths);
    let (px, _) =
        modulate_and_decode(&common::gpu(), &TransportSetup::new(&scene), &tr, model).unwrap();
    (tr, px)
}

fn reference_path(model: &SensorModel, tr: &Transient, i: usize) -> f64 {
    let h = PixelHistogram {
        origin_quanta: tr.headers[i].origin_quanta,
        bin_width_m: tr.bin_width_m,
        bins: tr.pixel_bins(i),
    };
    let d: Vec<_> = model
        .tables
        .iter()
        .map(|t| decode(t, &frames(t, &h)))
        .collect();
    unwrap(&model.tables, &d, model.unwrap).path_m
}

#[test]
fn hundred_gigahertz_at_twenty_metres_of_path() {
    // Guards the exact fixed-point phase: f32 sin(νL/c) is off by ~1e-3 rad at 100 GHz
    // and 20 m, i.e. ~0.5 µm; the GPU must stay within 0.5 µm of the f64 reference.
    let mut cfg = SensorConfig::mz_cascade(&[100e9], &[1.0], 4.0, 4);
    cfg.range_min_m = 9.9995;
    let model = cfg.model().unwrap();
    let paths: Vec<f64> = (0..32).map(|i| 19.9991 + i as f64 * 0.000_071_3).collect();
    let (tr, px) = decode_on_gpu(&model, &paths);
    let lambda = model.finest().wavelength_m();
    for (i, p) in px.iter().enumerate() {
        let gpu = (p.wraps as f64 + p.phase_cycles as f64) * lambda;
        assert!(
            (gpu - reference_path(&model, &tr, i)).abs() < 0.5e-6,
            "{}: {gpu}",
            paths[i]
        );
    }
}

/// A 2 m plane with a raised square `feature_m` wide and high, all scaled by `s`.
fn feature_scene(s: f64, feature_m: f64) -> Scene {
    let mut scene = common::plane_scene(2.0 * s, 48, 48, 1, PixelSampling::Center);
    scene.camera.fov_deg = 0.01; // ≈ 350 µm across at 2 m: the feature spans pixels
    let h = (feature_m * s) as f32;
    let z = (-2.0 * s) as f32 + h;
    let half = h / 2.0;
    let p = |x: f32, y: f32| Vec3::new(x, y, z);
    scene
        .geometry
        .triangles
        .push([p(-half, -half), p(half, -half), p(half, half)]);
    scene
        .geometry
        .triangles
        .push([p(-half, -half), p(half, half), p(-half, half)]);
    scene.geometry.material_index.extend([0, 0]);
    // Scale time too: same phase per metre of scene.
    scene.film.bin_width_opl_m *= s;
    scene.sensor = SensorConfig::homodyne(Waveform::Sine, 10e9 / s);
    scene.sensor.range_min_m = 1.995 * s;
    scene
}

#[test]
fn fifty_micrometre_feature_has_the_same_relative_error_at_every_scale() {
    // Guards scale-aware offsets and watertight intersection: an absolute epsilon
    // would swallow the feature at ×1e-2 or break shadow rays at ×1e2.
    let mut errors = Vec::new();
    for s in [1e-2, 1.0, 1e2] {
        let scene = feature_scene(s, 50e-6);
        let px = render_scene(&scene);
        let mut worst = 0.0f64;
        let mut on_feature = 0;
        for p in &px {
            assert_eq!(p.flags & FLAG_RETURN, FLAG_RETURN);
            let rel = ((p.depth_m - p.truth_depth_m) as f64 / p.truth_depth_m as f64).abs();
            worst = worst.max(rel);
            if (p.truth_depth_m as f64) < 2.0 * s * (1.0 - 10e-6) {
                on_feature += 1;
            }
        }
        assert!(
            on_feature > 20,
            "scale {s}: the feature must cover pixels ({on_feature})"
        );
        errors.push(worst);
    }
    for (s, e) in [1e-2, 1.0, 1e2].iter().zip(&errors) {
        assert!(*e < 5e-7, "scale {s}: worst relative depth error {e:e}");
    }
}

fn closed_box(half: f32) -> Vec<[Vec3; 3]> {
    // 12 triangles sharing edges and vertices; normals inward or outward do not matter.
    let v = |x: f32, y: f32, z: f32| Vec3::new(x * half, y * half, z * half);
    let c = [
        v(-1., -1., -1.),
        v(1., -1., -1.),
        v(1., 1., -1.),
        v(-1., 1., -1.),
        v(-1., -1., 1.),
        v(1., -1., 1.),
        v(1., 1., 1.),
        v(-1., 1., 1.),
    ];
    let quads = [
        [0, 1, 2, 3],
        [4, 7, 6, 5],
        [0, 4, 5, 1],
        [3, 2, 6, 7],
        [0, 3, 7, 4],
        [1, 5, 6, 2],
    ];
    quads
        .iter()
        .flat_map(|q| [[c[q[0]], c[q[1]], c[q[2]]], [c[q[0]], c[q[2]], c[q[3]]]])
        .collect()
}

#[test]
fn closed_box_seen_from_inside_returns_at_every_pixel() {
    // Guards watertightness: rays through shared edges and vertices (the box's
    // diagonals and corners) must hit something; a leak shows as a missing return.
    let mut scene = common::plane_scene(1.0, 63, 63, 1, PixelSampling::Center);
    scene.camera.fov_deg = 120.0;
    scene.camera.look_at_m = glam::DVec3::new(1.0, 1.0, -1.0); // diagonal: edges and corners in view
    let tris = closed_box(1.0);
    scene.geometry.material_index = vec![0; tris.len()];
    scene.geometry.triangles = tris;
    scene.film.temporal_bins = 256;
    for p in render_scene(&scene) {
        assert_eq!(p.flags & FLAG_RETURN, FLAG_RETURN, "leak: {p:?}");
        assert!(p.depth_m.is_finite() && p.depth_m > 0.0);
    }
}

#[test]
fn grazing_rays_at_89_99_degrees_stay_finite() {
    // Guards the intersection distance at grazing incidence (Woop's sheared t was off
    // by 4e-6 relative) and the Lambertian cosine near zero: no NaN, no negative depth.
    let mut scene = common::plane_scene(1.0, 32, 8, 1, PixelSampling::Center);
    // A floor 1 cm below the camera seen along the horizon: cos θ ≈ 1.7e-4 at the far end.
    let y = -0.01f32;
    let p = |x: f32, z: f32| Vec3::new(x, y, z);
    scene.geometry.triangles = vec![
        [p(-100., 0.), p(100., 0.), p(100., -100.)],
        [p(-100., 0.), p(100., -100.), p(-100., -100.)],
    ];
    scene.camera.fov_deg = 10.0;
    scene.camera.look_at_m = glam::DVec3::new(
        0.0,
        (0.01f64 - 57.3f64 * (89.99f64.to_radians().cos())).min(0.0),
        -1.0,
    );
    scene.film.temporal_bins = 64;
    scene.sensor.range_min_m = 0.0;
    for p in render_scene(&scene) {
        assert!(
            p.depth_m.is_finite() && p.amplitude.is_finite() && p.path_m.is_finite(),
            "{p:?}"
        );
        if p.flags & FLAG_RETURN != 0 {
            assert!(p.depth_m > 0.0 && p.truth_depth_m > 0.0);
        }
    }
}

#[test]
fn phase_exactly_at_the_wrap_boundary_has_no_spurious_jump() {
    // Guards the window arithmetic: phases just below 1 and just above 0 cycles must
    // land on the same side of the window, never a wavelength apart.
    let mut cfg = SensorConfig::homodyne(Waveform::Sine, 1e9);
    let lambda = C_M_PER_S / 1e9;
    cfg.range_min_m = 0.5 * 2.5 * lambda; // window [2.5λ, 3.5λ): cycle 0 sits inside
    let model = cfg.model().unwrap();
    let boundary = 3.0 * lambda;
    let offsets = [-3e-7, -1e-7, -1e-8, 0.0, 1e-8, 1e-7, 3e-7];
    let paths: Vec<f64> = offsets.iter().map(|d| boundary + d).collect();
    let (_, px) = decode_on_gpu(&model, &paths);
    for (p, l) in px.iter().zip(&paths) {
        let got = (p.wraps as f64 + p.phase_cycles as f64) * lambda;
        assert!(
            (got - l).abs() < 2e-8,
            "path {l}: decoded {got} (wraps {}, cycles {})",
            p.wraps,
            p.phase_cycles
        );
    }
}

#[test]
fn no_return_and_empty_scenes_are_invalid_without_nan() {
    // Guards the decode of zero frames: 0/0 must become "no return", never NaN depth.
    let mut scene = common::plane_scene(1.0, 16, 16, 1, PixelSampling::Center);
    scene.geometry.triangles.clear();
    scene.geometry.material_index.clear();
    for p in render_scene(&scene) {
        assert_eq!(p.flags & FLAG_RETURN, 0);
        assert!(p.depth_m == 0.0 && p.amplitude.is_finite());
    }
    // Half the view empty: the background is invalid, the plane valid.
    let mut scene = common::plane_scene(1.0, 16, 16, 1, PixelSampling::Center);
    for t in &mut scene.geometry.triangles {
        for v in t.iter_mut() {
            v.x = v.x.max(0.0);
        }
    }
    let px = render_scene(&scene);
    assert!(
        px.iter().any(|p| p.flags & FLAG_RETURN == 0)
            && px.iter().any(|p| p.flags & FLAG_RETURN != 0)
    );
    assert!(px.iter().all(|p| p.depth_m.is_finite()));
}

#[test]
fn degenerate_duplicated_and_non_finite_triangles_never_hang() {
    // Guards the BVH build and traversal against zero-area, repeated and NaN input:
    // they must be dropped (counted by the loader) or harmless, never a hang or crash.
    let mut scene = common::plane_scene(1.0, 16, 16, 1, PixelSampling::Center);
    let t = scene.geometry.triangles[0];
    for _ in 0..200 {
        scene.geometry.triangles.push(t); // duplicated
    }
    scene.geometry.triangles.push([t[0], t[0], t[1]]); // degenerate (zero area)
    scene
        .geometry
        .triangles
        .push([t[0], t[0] * 2.0, t[0] * 3.0]); // collinear
    scene.geometry.material_index = vec![0; scene.geometry.triangles.len()];
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
    assert_eq!(bvh.duplicates_removed, 200);
    let px = render_scene(&scene);
    assert!(
        px.iter()
            .all(|p| p.flags & FLAG_RETURN != 0 && p.depth_m.is_finite())
    );
    // Non-finite triangles never reach the BVH: the loader drops and counts them.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.obj"),
        "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 1 2 5\n",
    )
    .unwrap();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/plane/scene.toml"
    ))
    .unwrap();
    let text = text.replace("file = \"plane.obj\"", "file = \"bad.obj\"");
    let loaded = beatnote_scene::parse_scene_str(&text, dir.path(), "bad.toml").unwrap();
    assert_eq!(loaded.geometry.skipped_non_finite, 1);
    assert_eq!(loaded.geometry.skipped_degenerate, 1);
    assert_eq!(loaded.geometry.triangles.len(), 1);
}

#[test]
fn bessel_functions_to_1e_12() {
    // Guards the Mach–Zehnder coefficients: J_n(η) for n ≤ 15, η ≤ 5 against mpmath.
    let table = include_str!("../crates/beatnote-sensor/data/bessel_jn.csv");
    for line in table.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split(',').collect();
        let (n, x, want): (i32, f64, f64) = (
            f[0].parse().unwrap(),
            f[1].parse().unwrap(),
            f[2].parse().unwrap(),
        );
        if n <= 15 && x <= 5.0 {
            assert!(
                (beatnote_sensor::bessel::bessel_j(n, x) - want).abs() <= 1e-12,
                "J_{n}({x})"
            );
        }
    }
}

#[test]
fn multi_frequency_unwrapping_at_the_edges_of_the_range() {
    // Guards coarse-to-fine rounding at both ends of the unambiguous range: a path a
    // hair inside either edge must not jump by a coarse wavelength.
    let cfg: SensorConfig =
        toml::from_str("type = \"homodyne\"\npreset = \"kinect_v2\"\n").unwrap();
    let model = cfg.model().unwrap();
    let range = C_M_PER_S / 16e6;
    let paths = [1e-6, 1e-4, 1e-3, range - 1e-3, range - 1e-4, range - 1e-6];
    let (_, px) = decode_on_gpu(&model, &paths);
    for (p, l) in px.iter().zip(&paths) {
        let lambda = model.finest().wavelength_m();
        let got = (p.wraps as f64 + p.phase_cycles as f64) * lambda;
        // Near the top edge the path is also one full range below: both are right.
        let err = (got - l).abs().min((got - (l - range)).abs());
        assert!(err < 1e-6, "path {l}: decoded {got}");
    }
}
