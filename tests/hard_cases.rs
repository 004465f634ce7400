//! SPEC §11: the hard cases, each a named test through the real GPU path (and the
//! plain-Rust reference where it applies). Each test says in one comment what would
//! go wrong without the mechanism it guards.

mod common;

use beatnote_bvh::SceneBvh;
use beatnote_gpu::layout::{DecodedPixel, FLAG_RETURN};
use beatnote_gpu::{RenderOptions, modulate_and_decode, run_stages};
use beatnote_scene::{Geometry, Lens, PixelSampling, Scene};
use beatnote_sensor::config::{SensorConfig, Waveform};
use beatnote_sensor::model::SensorModel;
use beatnote_sensor::phase::C_M_PER_S;
use beatnote_transport::TransportSetup;
use beatnote_transport::reference::Transient;
use glam::{DQuat, DVec3, Vec3};
use proptest::prelude::*;

fn render_scene(scene: &Scene) -> Vec<DecodedPixel> {
    let ctx = common::gpu();
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
    let model = scene.sensor.model().unwrap();
    common::render_defaults(&ctx, &TransportSetup::new(scene), &bvh, &model).pixels
}

fn decode_on_gpu(model: &SensorModel, paths: &[f64]) -> (Transient, Vec<DecodedPixel>) {
    let scene = common::plane_scene(1.0, paths.len() as u32, 1, 1, PixelSampling::Center);
    let tr = common::single_paths(paths);
    let (px, _) =
        modulate_and_decode(&common::gpu(), &TransportSetup::new(&scene), &tr, model).unwrap();
    (tr, px)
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
            (gpu - common::reference_unwrap(&model, &tr, i).path_m).abs() < 0.5e-6,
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

// ---------------------------------------------------------------------------------
// SPEC §14: precision far from the world origin, and at long range.

/// Rigid motions of the whole world (camera, lights, geometry): large, non-round, along
/// all three axes, up to 10⁶ m (UTM-like), and rotations.
fn world_moves() -> Vec<(&'static str, DQuat, DVec3)> {
    let tilt = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
    let yaw = DQuat::from_euler(glam::EulerRot::YXZ, 2.3, -0.4, 1.1);
    vec![
        ("1 km along x", DQuat::IDENTITY, DVec3::new(1e3, 0.0, 0.0)),
        ("10 km along y", DQuat::IDENTITY, DVec3::new(0.0, 1e4, 0.0)),
        (
            "100 km along -z",
            DQuat::IDENTITY,
            DVec3::new(0.0, 0.0, -1e5),
        ),
        (
            "non-round, all axes",
            DQuat::IDENTITY,
            DVec3::new(123_456.789, -98_765.432_1, 4_321.123_4),
        ),
        (
            "UTM-like 10^6 m",
            DQuat::IDENTITY,
            DVec3::new(987_654.321, -543_210.987, 612_345.678),
        ),
        ("rotated about the origin", tilt, DVec3::ZERO),
        (
            "rotated and moved",
            yaw,
            DVec3::new(-314_159.265, 271_828.182, 141_421.356),
        ),
    ]
}

/// Bound on how much a rigid motion of the world may change a depth (decoded or truth):
/// 2⁻²⁰ of it (8–16 f32 ulps of the depth), the level of the unmoved render's own f32
/// rounding (the plane at 2 m decodes within 2.4e-7·d of the truth), whatever the
/// offset. Re-based in f64, the moved scene's device coordinates round to the same f32
/// numbers except where the f64 rounding of the offset (≤ 1.2e-10 m at 10⁶ m) tips one
/// over a half-ulp boundary; such a one-ulp vertex move shifts a depth by a few ulps
/// (measured: 4 ulps on the key's groove floor at 10⁶ m, every other case bit-identical).
const MOVE_BOUND_REL: f64 = 1.0 / (1u64 << 20) as f64;

/// Worst |Δdepth| / depth and |ΔZ_truth| / Z_truth between two renders of one scene;
/// every pixel must keep its return flag.
fn relative_depth_change(a: &[DecodedPixel], b: &[DecodedPixel], what: &str) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut worst = 0.0f64;
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        assert_eq!(p.flags, q.flags, "{what}: pixel {i} flags");
        if p.flags & FLAG_RETURN == 0 {
            continue;
        }
        let rel = |x: f32, y: f32| ((x as f64 - y as f64) / y as f64).abs();
        worst = worst
            .max(rel(q.depth_m, p.depth_m))
            .max(rel(q.truth_depth_m, p.truth_depth_m));
    }
    worst
}

/// Renders `scene` (anchored at its camera, as a scene file is) and the same scene under
/// every world move; each must match the unmoved render within [`MOVE_BOUND_REL`].
fn renders_the_same_wherever_it_sits(name: &str, scene: &Scene) {
    let anchored = scene.rigidly_moved(DQuat::IDENTITY, DVec3::ZERO);
    let reference = render_scene(&anchored);
    let returns = reference
        .iter()
        .filter(|p| p.flags & FLAG_RETURN != 0)
        .count();
    assert!(
        returns * 8 > reference.len(),
        "{name}: too few returns ({returns})"
    );
    for (what, rotation, offset) in world_moves() {
        let moved = scene.rigidly_moved(rotation, offset);
        let change = relative_depth_change(&reference, &render_scene(&moved), what);
        eprintln!("{name}, {what}: worst relative depth change {change:e}");
        assert!(
            change <= MOVE_BOUND_REL,
            "{name}, {what}: depth changed by {change:e} of itself (bound {MOVE_BOUND_REL:e})"
        );
    }
}

/// The scene as it was rendered before re-basing: world coordinates cast straight to
/// f32 (identity device frame). Only here to show the comparison above can fail.
fn in_raw_world_coordinates(scene: &Scene) -> Scene {
    let mut raw = scene.clone();
    raw.geometry = Geometry::default();
    for (tri, &m) in scene
        .geometry
        .world_triangles()
        .zip(&scene.geometry.material_index)
    {
        raw.geometry.push_world(tri, m);
    }
    raw
}

#[test]
fn pixel_centre_plane_decodes_the_same_depth_wherever_the_world_sits() {
    // Guards the host-side re-basing: in world f32 coordinates the plane 1 km away from
    // the origin decoded within ±11 µm, 10 km away within ±150 µm (ulps of the
    // coordinates, not of the scene).
    let scene = common::plane_scene(2.0, 32, 24, 1, PixelSampling::Center);
    renders_the_same_wherever_it_sits("plane", &scene);
    // Without re-basing the same comparison fails by orders of magnitude.
    let reference = render_scene(&scene);
    let raw = in_raw_world_coordinates(&scene.rigidly_moved(DQuat::IDENTITY, DVec3::X * 1e4));
    assert!(raw.geometry.frame.is_identity());
    let change = relative_depth_change(&reference, &render_scene(&raw), "raw 10 km");
    eprintln!("plane, 10 km along x in raw world f32: worst relative change {change:e}");
    assert!(
        change > 20.0 * MOVE_BOUND_REL,
        "raw world coordinates should lose precision 10 km out ({change:e})"
    );
}

#[test]
fn key_scene_file_decodes_the_same_depth_wherever_the_world_sits() {
    // Guards the scene file's anchoring at the camera: sub-mm grooves seen from 0.25 m.
    let mut scene = common::scene_file("key/key_30mhz.toml");
    beatnote_tools::render::set_resolution(&mut scene, 64, 40);
    scene.sensor.noise = None;
    scene.sensor.photon = None;
    assert!(
        !scene.geometry.frame.is_identity(),
        "scene files are re-based"
    );
    renders_the_same_wherever_it_sits("key", &scene);
}

#[test]
fn path_traced_cornell_box_decodes_the_same_depth_wherever_the_world_sits() {
    // Guards every bounce's ray origins, lifts and light vectors: they are device
    // coordinates too, so indirect light must not move either.
    let scene = beatnote_transport::test_scenes::cornell_box(16, 16, 8, 4);
    renders_the_same_wherever_it_sits("Cornell box", &scene);
}

#[test]
fn thin_lens_render_decodes_the_same_depth_wherever_the_world_sits() {
    // Guards the lens disc and focus plane, set up from the camera's axes in the
    // device frame.
    let mut scene = beatnote_transport::test_scenes::cornell_box(16, 16, 16, 1);
    scene.camera.lens = Lens::ThinLens {
        aperture_diameter_m: 0.05,
        focus_distance_m: 3.0,
    };
    renders_the_same_wherever_it_sits("thin lens", &scene);
}

/// A plane `d` away seen through a 10° field of view (so that every pixel's range stays
/// inside one 30 MHz window starting 0.5 m before the plane).
fn long_range_plane(d: f64, width: u32, spp: u32, sampling: PixelSampling) -> Scene {
    let mut scene = common::plane_scene(d, width, width * 2 / 3, spp, sampling);
    scene.camera.fov_deg = 10.0;
    scene.sensor.range_min_m = d - 0.5;
    scene
}

/// Relative error bound every stage keeps at 2 m and at 50–200 m alike.
const LONG_RANGE_BOUND_REL: f64 = 3e-7;

#[test]
fn long_range_planes_keep_the_relative_error_they_have_at_two_metres() {
    // Guards the stages' use of relative quantities: an absolute tolerance anywhere
    // (origin margin, phase accumulation, lifts) would show as a relative error growing
    // with distance, and f32 paths summed from the origin would lose ulps of 400 m.
    let ctx = common::gpu();
    let opts = RenderOptions {
        keep_transient: true,
        ..Default::default()
    };
    for d in [2.0, 50.0, 100.0, 200.0] {
        let scene = long_range_plane(d, 24, 1, PixelSampling::Center);
        let setup = TransportSetup::new(&scene);
        let bvh =
            SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
        let model = scene.sensor.model().unwrap();
        let out = run_stages(&ctx, &setup, &bvh, &model, &opts, &mut |_| {}).unwrap();
        let tr = out.transient.unwrap();
        let lambda = model.finest().wavelength_m();
        let bin = tr.bin_width_m as f64;
        let [mut origin, mut mean, mut phase, mut depth, mut truth] = [0.0f64; 5];
        for (i, p) in out.pixels.iter().enumerate() {
            assert_eq!(p.flags & FLAG_RETURN, FLAG_RETURN, "d {d}: pixel {i}");
            let cos = -setup.camera.ray_dir_f64(i as u32, [0.5, 0.5]).z;
            let path = 2.0 * d / cos;
            // Histogram origin: two bins below the pixel-centre path, floored to a
            // whole quantum (2⁻²⁰ m; the quantum itself is not an error).
            let h = common::histogram(&tr, i);
            let origin_m = h.origin_quanta as f64 * beatnote_sensor::phase::PATH_QUANTUM_M;
            let quantum = beatnote_sensor::phase::PATH_QUANTUM_M;
            let off = (origin_m - (path - 2.0 * bin)).abs();
            origin = origin.max((off - quantum).max(0.0) / path);
            // Trace: the histogram's mean path (its first moment).
            let (mut w, mut wl) = (0.0, 0.0);
            for b in 0..tr.bins as usize {
                if let Some(l) = h.bin_mean_path_m(b) {
                    w += h.bins[b][0] as f64;
                    wl += h.bins[b][0] as f64 * l;
                }
            }
            mean = mean.max((wl / w - path).abs() / path);
            // Exact phase and unwrapping: the decoded path, in wavelengths and cycles.
            let decoded = (p.wraps as f64 + p.phase_cycles as f64) * lambda;
            phase = phase.max((decoded - path).abs() / path);
            depth = depth.max((p.depth_m as f64 - d).abs() / d);
            truth = truth.max((p.truth_depth_m as f64 - d).abs() / d);
        }
        eprintln!(
            "d = {d} m, worst relative error: origin {origin:.1e}, histogram mean {mean:.1e}, \
             decoded path {phase:.1e}, depth {depth:.1e}, Z_truth {truth:.1e}"
        );
        for (stage, e) in [
            ("origin", origin),
            ("histogram mean", mean),
            ("decoded path", phase),
            ("depth", depth),
            ("Z_truth", truth),
        ] {
            assert!(
                e <= LONG_RANGE_BOUND_REL,
                "d {d} m: {stage} relative error {e:e} (bound {LONG_RANGE_BOUND_REL:e})"
            );
        }
    }
}

#[test]
fn jittered_sub_pixel_samples_decode_their_mean_phasor_at_long_range() {
    // Guards the sub-pixel sampler far away: jittered offsets must map to the same ray
    // directions (f64 twin) at 200 m as at 2 m, and the decode must see their mean
    // phasor, which lies d·δ²/12 beyond the plane at the centre pixel.
    let (w, spp) = (33u32, 64u32);
    for d in [2.0, 100.0, 200.0] {
        let mut scene = long_range_plane(d, w, spp, PixelSampling::Jittered);
        scene.camera.height_px = w;
        let setup = TransportSetup::new(&scene);
        let px = render_scene(&scene);
        let f = scene.sensor.model().unwrap().finest().target_hz();
        let k = std::f64::consts::TAU * f / C_M_PER_S;
        for pixel in [16 * w + 16, 16 * w + 31, 2 * w + 2] {
            let centre = setup.camera.ray_dir_f64(pixel, [0.5, 0.5]);
            let centre_path = 2.0 * d / -centre.z;
            // Mean phasor relative to the centre path (the spread is far below λ).
            let z = common::plane_pixel_phasor(&setup, pixel, d, f, centre_path);
            let mean_path = centre_path - z.arg() / k;
            let expected = mean_path / 2.0 * -centre.z;
            let got = px[pixel as usize].depth_m as f64;
            let bias = expected - d;
            let tolerance = 0.02 * bias.abs() + LONG_RANGE_BOUND_REL * d;
            assert!(
                bias.abs() > 5.0 * LONG_RANGE_BOUND_REL * d,
                "d {d}, pixel {pixel}: the mean-phasor shift must be resolvable ({bias:e})"
            );
            eprintln!(
                "d = {d} m, pixel {pixel}: mean-phasor bias {bias:.3e} m, error {:.1e} m",
                got - expected
            );
            assert!(
                (got - expected).abs() < tolerance,
                "d {d}, pixel {pixel}: depth {got} vs mean phasor {expected} (bias {bias:e})"
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    #[test]
    fn any_world_move_up_to_a_million_metres_keeps_the_depths(
        offset in prop::array::uniform3(-1e6f64..1e6),
        // A rotation as its scaled axis: any axis, angles up to 3√3 rad.
        rotation in prop::array::uniform3(-3.0f64..3.0),
    ) {
        // Guards the same re-basing for arbitrary offsets and orientations, with a
        // path-traced render (two bounces) so indirect paths are compared too.
        let rotation = DQuat::from_scaled_axis(DVec3::from(rotation));
        let scene = beatnote_transport::test_scenes::cornell_box(8, 8, 4, 2);
        let reference = render_scene(&scene.rigidly_moved(DQuat::IDENTITY, DVec3::ZERO));
        let moved = render_scene(&scene.rigidly_moved(rotation, DVec3::from(offset)));
        let change = relative_depth_change(&reference, &moved, "drawn move");
        prop_assert!(change <= MOVE_BOUND_REL, "depth changed by {:e} of itself", change);
    }
}

#[test]
fn paths_beyond_the_last_origin_land_in_the_overflow_bin() {
    // Guards the origin's u32 range (4096 m of path in quanta of 2⁻²⁰ m): for a return
    // 2.1 km away (4.2 km of path) the f32 → u32 conversion was out of range: undefined
    // in SPIR-V (lavapipe saturated it to 4294967040), u32::MAX = "no return" in the
    // CPU twin. The origin now stops at 4095 m on both, and the return is kept in the
    // overflow bin (counted, so reported).
    let d = 2100.0;
    let mut scene = long_range_plane(d, 6, 1, PixelSampling::Center);
    scene.camera.fov_deg = 1.0;
    let setup = TransportSetup::new(&scene);
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
    let model = scene.sensor.model().unwrap();
    let opts = RenderOptions {
        keep_transient: true,
        ..Default::default()
    };
    let out = run_stages(&common::gpu(), &setup, &bvh, &model, &opts, &mut |_| {}).unwrap();
    let tr = out.transient.unwrap();
    let cpu = beatnote_transport::reference::trace_direct(&bvh, &setup, 0, tr.headers.len() as u32);
    let last = beatnote_transport::origin_quanta_below(beatnote_transport::MAX_ORIGIN_PATH_M);
    for (i, (h, p)) in tr.headers.iter().zip(&out.pixels).enumerate() {
        assert_eq!(h.origin_quanta, last, "pixel {i}");
        assert_eq!(cpu.headers[i], *h, "pixel {i}: CPU twin");
        assert_eq!(
            (h.lit_samples, h.overflow_samples),
            (1, 1),
            "pixel {i}: the return is kept, past the last bin"
        );
        assert!(
            (p.truth_depth_m as f64 - d).abs() < 1e-6 * d,
            "pixel {i} truth"
        );
        // The overflow bin keeps the return's mean path, so it even decodes (within an
        // f32 ulp of 2.1 km here), flagged as a return like any other.
        assert_eq!(p.flags & FLAG_RETURN, FLAG_RETURN, "pixel {i}");
        assert!(
            (p.depth_m as f64 - d).abs() < 1e-6 * d,
            "pixel {i}: {}",
            p.depth_m
        );
    }
}
