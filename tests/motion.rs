//! Scenes in motion (SPEC §13), on the GPU against the f64 frame model: a plane moving
//! along the camera axis, seen by the 4-bucket homodyne camera and by the 3 GHz cascade.

mod common;

use std::f64::consts::PI;

use beatnote_cli::motion::{mid_time_s, plan, substeps};
use beatnote_cli::pipeline::{render_in_memory, sensor_model};
use beatnote_gpu::{GpuContext, RenderOptions, TransportOutput};
use beatnote_scene::{Motion, MotionPath, PixelSampling, Scene, Trajectory};
use beatnote_sensor::SensorConfig;
use beatnote_sensor::config::Waveform;
use beatnote_sensor::decode::frames_from_phasors;
use beatnote_sensor::frames::FrameTable;
use beatnote_sensor::phase::cycles_f64;
use common::{gpu, plane_scene};
use glam::DVec3;
use num_complex::Complex64;

const Z0_M: f64 = 2.0;

/// The default options, keeping the frames (to compare with the f64 frame model).
fn keeping_frames() -> RenderOptions {
    RenderOptions {
        keep_frames: true,
        ..Default::default()
    }
}

/// The 8×6 px plane 2 m away (one ray through each pixel centre), moving away from the
/// camera at `v_m_s`.
fn receding_plane(v_m_s: f64, sensor: SensorConfig, pieces: Option<u32>) -> Scene {
    let mut scene = plane_scene(Z0_M, 8, 6, 1, PixelSampling::Center);
    scene.sensor = sensor;
    scene.motion = Some(Motion {
        meshes: vec![Some(Trajectory {
            pivot_m: DVec3::ZERO,
            path: MotionPath::Constant {
                velocity_m_s: DVec3::new(0.0, 0.0, -v_m_s),
                angular_velocity_rad_s: DVec3::ZERO,
            },
        })],
        camera: None,
        lights_with_camera: vec![true],
        substeps: pieces,
    });
    scene
}

fn kinect_like() -> SensorConfig {
    let mut s = SensorConfig::homodyne(Waveform::Sine, 30e6);
    s.exposure_s = Some(1e-3);
    s
}

fn cascade_3ghz() -> SensorConfig {
    SensorConfig::mz_cascade(&[3e9], &[10.0], 40.0, 8)
}

/// Each pixel's return at t = 0, from a static render's histograms: (weight, path).
fn returns_at_rest(ctx: &GpuContext, scene: &Scene) -> Vec<(f64, f64)> {
    let still = scene.at_time(0.0);
    let options = RenderOptions {
        keep_transient: true,
        transport_output: TransportOutput::Histograms,
        ..Default::default()
    };
    let tr = render_in_memory(ctx, &still, &options)
        .unwrap()
        .result
        .transient
        .unwrap();
    (0..tr.headers.len())
        .map(|i| {
            let h = common::histogram(&tr, i);
            let w = h.total_weight();
            let path = (0..h.bins.len())
                .filter_map(|b| h.bin_mean_path_m(b).map(|l| l * h.bins[b][0] as f64))
                .sum::<f64>()
                / w;
            (w, path)
        })
        .collect()
}

fn unit_phasors(table: &FrameTable, path_m: f64) -> Vec<Complex64> {
    table
        .line_hz
        .iter()
        .map(|&f| Complex64::from_polar(1.0, -2.0 * PI * cycles_f64(f, path_m)))
        .collect()
}

/// The f64 frame model of a pixel whose return (weight w₀, path L₀ at t = 0) recedes
/// with the plane: z(t) = z₀ + v t, L(t) = L₀ z/z₀, w(t) = w₀ (z₀/z)² (a point light at
/// the camera), each exposure integrated over the pieces the render uses.
fn model_frames(scene: &Scene, v_m_s: f64, (w0, l0): (f64, f64)) -> Vec<f64> {
    let recorded = scene.sensor.recorded_measurements(0).unwrap();
    let pieces = substeps(scene, &recorded);
    let mut frames: Vec<f64> = recorded
        .iter()
        .flat_map(|m| vec![0.0; m.frames.len()])
        .collect();
    let offsets: Vec<usize> = recorded
        .iter()
        .scan(0, |at, m| {
            let o = *at;
            *at += m.frames.len();
            Some(o)
        })
        .collect();
    for step in plan(&recorded, pieces, 1) {
        let t = step.time_s();
        let z = Z0_M + v_m_s * t;
        let table = recorded[step.capture]
            .exposed_window(step.frame, step.start_s, step.exposure_s)
            .frame_table();
        let f = frames_from_phasors(&table, &unit_phasors(&table, l0 * z / Z0_M));
        frames[offsets[step.capture] + step.frame] += w0 * (Z0_M / z).powi(2) * f[step.frame];
    }
    frames
}

/// The largest |a − b| over two frame records.
fn max_diff<T: Copy + Into<f64>>(a: &[T], b: &[T]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (x.into() - y.into()).abs())
        .fold(0.0, f64::max)
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn a_receding_plane_gives_the_frame_model_integrated_over_each_exposure() {
    let ctx = gpu();
    // Homodyne taps 1 ms apart: the plane moves 5–40 mm over the four taps.
    for (v, pieces) in [(1.25, None), (5.0, Some(4)), (10.0, Some(3))] {
        let scene = receding_plane(v, kinect_like(), pieces);
        let rest = returns_at_rest(&ctx, &scene);
        let options = keeping_frames();
        let r = render_in_memory(&ctx, &scene, &options).unwrap().result;
        assert!(
            r.stats.motion_traces >= 4,
            "{} traces",
            r.stats.motion_traces
        );
        let gpu_frames = r.frames.as_ref().unwrap();
        let n = r.frames_per_pixel;
        let sensor = sensor_model(&scene).unwrap();
        let recorded = scene.sensor.recorded_measurements(0).unwrap();
        let t_c = mid_time_s(&recorded);
        for (i, &ret) in rest.iter().enumerate() {
            let expect = model_frames(&scene, v, ret);
            let got: Vec<f64> = gpu_frames[i * n..(i + 1) * n]
                .iter()
                .map(|&x| x as f64)
                .collect();
            let scale = max_abs(&expect);
            let err = max_diff(&got, &expect);
            assert!(
                err < 2e-5 * scale,
                "v {v} pixel {i}: frames {got:?} vs model {expect:?}"
            );
            // The decode of those frames: the f64 twin's, and biased away from the path at
            // the middle of the taps (a phase ramp across them).
            let (_, twin) = sensor.decode_pixel(&expect);
            let path = r.pixels[i].path_m as f64;
            assert!(
                (path - twin.path_m).abs() < 2e-5,
                "v {v} pixel {i}: {path} vs {}",
                twin.path_m
            );
            let mid_path = ret.1 * (Z0_M + v * t_c) / Z0_M;
            if v >= 5.0 {
                assert!(
                    (path - mid_path).abs() > 1e-3,
                    "v {v} pixel {i}: decoded {path} is the mid-capture path {mid_path}: no ramp bias?"
                );
            }
        }
    }
}

#[test]
fn the_3ghz_cascade_sees_the_doppler_shifted_beat_and_decodes_the_mid_capture_depth() {
    let ctx = gpu();
    let v = 1e-3;
    let scene = receding_plane(v, cascade_3ghz(), None);
    let rest = returns_at_rest(&ctx, &scene);
    let options = keeping_frames();
    let r = render_in_memory(&ctx, &scene, &options).unwrap().result;
    let frames = r.frames.as_ref().unwrap();
    let n = r.frames_per_pixel;
    let m = scene.sensor.measurements().unwrap().remove(0);
    for (i, &(w0, l0)) in rest.iter().enumerate() {
        let got: Vec<f64> = frames[i * n..(i + 1) * n]
            .iter()
            .map(|&x| x as f64)
            .collect();
        // Closed form: a sinc about the beat shifted by ν·L̇/c (L̇ = 2v/cos θ: 0.02 Hz on
        // axis); the weight changes by 2e-4 over the capture, hence the tolerance.
        let rate = 2.0 * v * l0 / (2.0 * Z0_M);
        let doppler = m.frame_table_with_path_rate(rate);
        let expect: Vec<f64> = frames_from_phasors(&doppler, &unit_phasors(&doppler, l0))
            .iter()
            .map(|f| f * w0)
            .collect();
        let still_table = m.frame_table();
        let still: Vec<f64> = frames_from_phasors(&still_table, &unit_phasors(&still_table, l0))
            .iter()
            .map(|f| f * w0)
            .collect();
        // Relative to the beat's swing (the frames also carry a DC level).
        let swing = still.iter().fold(f64::MIN, |a, &b| a.max(b))
            - still.iter().fold(f64::MAX, |a, &b| a.min(b));
        let exact = model_frames(&scene, v, (w0, l0));
        assert!(
            max_diff(&got, &expect) < 1e-3 * swing,
            "pixel {i}: {got:?} vs {expect:?}"
        );
        // 0.025 rad of phase over the capture: about 1 % of the swing.
        assert!(
            max_diff(&got, &still) > 5e-3 * swing,
            "pixel {i}: the motion left the frames as they were"
        );
        // The exact model (weights included) to f32.
        assert!(
            max_diff(&got, &exact) < 1e-4 * swing,
            "pixel {i}: {got:?} vs {exact:?}"
        );
    }
    // The path decoded is the f64 twin's decode of those frames, and the path at the
    // middle of the capture (0.1 s: the plane is 0.1 mm further) up to the static cyclic
    // error of the plane held there and the bias of the 0.02 Hz shift: the decode's
    // matched filter is the nominal beat's, so the mirror line leaks in by about half the
    // frame-to-frame phase slip (≈ 1.6e-3 rad, 25 µm of path). Compared modulo the 10 cm
    // wavelength (the window wraps across the image).
    let lambda = beatnote_sensor::phase::C_M_PER_S / 3e9;
    let wrapped = |a: f64, b: f64| ((a - b + lambda / 2.0).rem_euclid(lambda) - lambda / 2.0).abs();
    let recorded = scene.sensor.recorded_measurements(0).unwrap();
    let t_mid = mid_time_s(&recorded);
    assert!((t_mid - 0.1).abs() < 1e-12);
    let sensor = sensor_model(&scene).unwrap();
    let mid_path = |i: usize| rest[i].1 * (Z0_M + v * t_mid) / Z0_M;
    // The largest bias of the slip over a wavelength of paths, from the f64 model.
    let on_axis_rate = 2.0 * v;
    let slip = m.frame_table_with_path_rate(on_axis_rate);
    let bias = (0..64)
        .map(|k| {
            let l = 4.0 + k as f64 * lambda / 64.0;
            let f = frames_from_phasors(&slip, &unit_phasors(&slip, l));
            wrapped(sensor.decode_pixel(&f).1.path_m, l + on_axis_rate * t_mid)
        })
        .fold(0.0, f64::max);
    assert!(bias > 1e-6 && bias < 4e-5, "slip bias {bias} m");
    let held = render_in_memory(&ctx, &scene.at_time(t_mid), &RenderOptions::default())
        .unwrap()
        .result;
    let static_error = (0..rest.len())
        .map(|i| wrapped(held.pixels[i].path_m as f64, mid_path(i)))
        .fold(0.0, f64::max);
    for (i, p) in r.pixels.iter().enumerate() {
        let truth = p.truth_depth_m as f64;
        assert!(
            (truth - (Z0_M + v * t_mid)).abs() < 1e-6,
            "truth {truth} is not the mid-capture depth"
        );
        let path = p.path_m as f64;
        let twin = sensor
            .decode_pixel(&model_frames(&scene, v, rest[i]))
            .1
            .path_m;
        assert!(
            wrapped(path, twin) < 4e-6,
            "pixel {i}: {path} vs the twin's {twin}"
        );
        let err = wrapped(path, mid_path(i));
        assert!(
            err <= static_error + 1.2 * bias + 4e-6,
            "pixel {i}: {err} m off (static {static_error} m, slip {bias} m)"
        );
        assert!(
            wrapped(path, rest[i].1) > 1.5e-4,
            "pixel {i}: decoded the path at t = 0"
        );
    }
}

#[test]
fn a_zero_velocity_is_a_static_scene() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy("scenes/plane/plane.obj", dir.path().join("plane.obj")).unwrap();
    let text = std::fs::read_to_string("scenes/plane/scene.toml").unwrap();
    let still = beatnote_scene::parse_scene_str(&text, dir.path(), "scene.toml").unwrap();
    assert!(still.motion.is_none());
    let zero = text.replace(
        "translation_m = [0.0, 0.0, -2.0]",
        "translation_m = [0.0, 0.0, -2.0]\nvelocity_m_s = [0.0, 0.0, 0.0]\nangular_velocity_deg_s = [0, 0, 0]",
    );
    assert_ne!(zero, text);
    let parsed = beatnote_scene::parse_scene_str(&zero, dir.path(), "scene.toml").unwrap();
    // The same Scene, so the same render bit for bit: no motion code runs.
    assert_eq!(parsed, still);
    let moving = text.replace(
        "translation_m = [0.0, 0.0, -2.0]",
        "translation_m = [0.0, 0.0, -2.0]\nvelocity_m_s = [0.0, 0.0, -1.0]",
    );
    let parsed = beatnote_scene::parse_scene_str(&moving, dir.path(), "scene.toml").unwrap();
    assert!(parsed.motion.is_some());
}

/// A near plane (z = 1.5 m, covering x < edge) over a far one (z = 2 m), its edge moving
/// along +x at `v_m_s`; 32×4 px, one ray through each pixel centre. `near_edge_m`: the
/// edge at t = 0 (None: no near plane).
fn step_edge(v_m_s: f64, near_edge_m: Option<f32>, pieces: u32) -> Scene {
    let mut scene = beatnote_transport::test_scenes::base_scene(32, 4, 1);
    scene.camera.sampling = PixelSampling::Center;
    scene.sensor = kinect_like();
    let mut motion = Motion {
        meshes: vec![None],
        camera: None,
        lights_with_camera: vec![true],
        substeps: Some(pieces),
    };
    beatnote_transport::test_scenes::add_mesh(
        &mut scene,
        common::square(-2.0, 16.0),
        beatnote_scene::Material::lambertian(0.5),
    );
    if let Some(edge) = near_edge_m {
        let p = |x: f32, y: f32| glam::Vec3::new(x, y, -1.5);
        beatnote_transport::test_scenes::add_mesh(
            &mut scene,
            vec![
                [p(-4.0, -1.0), p(edge, -1.0), p(edge, 1.0)],
                [p(-4.0, -1.0), p(edge, 1.0), p(-4.0, 1.0)],
            ],
            beatnote_scene::Material::lambertian(0.5),
        );
        motion.meshes.push(Some(Trajectory {
            pivot_m: DVec3::ZERO,
            path: MotionPath::Constant {
                velocity_m_s: DVec3::new(v_m_s, 0.0, 0.0),
                angular_velocity_rad_s: DVec3::ZERO,
            },
        }));
    }
    scene.motion = (v_m_s != 0.0).then_some(motion);
    scene
}

#[test]
fn a_moving_step_edge_blurs_into_pixels_whose_frames_mix_the_two_returns() {
    let ctx = gpu();
    // 30 m/s over the 4 ms of the four taps: the edge sweeps 12 cm, 3.5 px at 1.5 m.
    let (v, pieces, edge0) = (30.0, 8u32, -0.05f32);
    let options = keeping_frames();
    let frames_of = |scene: &Scene| {
        let r = render_in_memory(&ctx, scene, &options).unwrap().result;
        (r.frames.clone().unwrap(), r)
    };
    let (near, _) = frames_of(&step_edge(0.0, Some(4.0), pieces));
    let (far, _) = frames_of(&step_edge(0.0, None, pieces));
    let moving = step_edge(v, Some(edge0), pieces);
    let (got, r) = frames_of(&moving);
    let n = r.frames_per_pixel;
    let recorded = moving.sensor.recorded_measurements(0).unwrap();
    let steps = plan(&recorded, pieces, 1);
    let sensor = sensor_model(&moving).unwrap();
    let tan_half = (30f64).to_radians().tan();
    let mut mixed_columns = 0;
    for px in 0..32usize {
        // Where the pixel-centre ray crosses z = 1.5 m; the near plane covers x < edge.
        let x = 1.5 * tan_half * (2.0 * (px as f64 + 0.5) / 32.0 - 1.0);
        let near_share: Vec<f64> = (0..n)
            .map(|k| {
                let mine = steps.iter().filter(|s| s.frame == k);
                let seen = mine
                    .clone()
                    .filter(|s| x < edge0 as f64 + v * s.time_s())
                    .count();
                seen as f64 / mine.count() as f64
            })
            .collect();
        if near_share.iter().any(|&a| a > 0.0 && a < 1.0)
            || near_share.windows(2).any(|w| w[0] != w[1])
        {
            mixed_columns += 1;
        }
        for row in 0..4usize {
            let i = row * 32 + px;
            // Each frame the two returns' frames in the shares of its exposure.
            let expect: Vec<f64> = (0..n)
                .map(|k| {
                    near_share[k] * near[i * n + k] as f64
                        + (1.0 - near_share[k]) * far[i * n + k] as f64
                })
                .collect();
            let scale = max_abs(&expect);
            for k in 0..n {
                let e = (got[i * n + k] as f64 - expect[k]).abs();
                assert!(
                    e < 2e-5 * scale,
                    "px {px} row {row} frame {k}: {} vs {}",
                    got[i * n + k],
                    expect[k]
                );
            }
            let twin = sensor.decode_pixel(&expect).1.path_m;
            let path = r.pixels[i].path_m as f64;
            assert!(
                (path - twin).abs() < 5e-5,
                "px {px}: decoded {path}, the mixed frames decode to {twin}"
            );
        }
    }
    // The blur: the edge sweeps v·(capture − one piece) = 11.6 cm, 3.4 px at 1.5 m.
    let footprint = 1.5 * 2.0 * tan_half / 32.0;
    let sweep = v * (4e-3 - 1e-3 / pieces as f64) / footprint;
    assert!(
        (mixed_columns as f64 - sweep).abs() <= 1.0,
        "{mixed_columns} mixed columns for a sweep of {sweep:.2} px"
    );
}

#[test]
fn only_relative_motion_counts_and_keyframes_interpolate_it() {
    let ctx = gpu();
    let v = 5.0;
    let options = keeping_frames();
    let frames_of = |scene: &Scene| {
        render_in_memory(&ctx, scene, &options)
            .unwrap()
            .result
            .frames
            .unwrap()
    };
    let receding = receding_plane(v, kinect_like(), Some(2));
    let reference = frames_of(&receding);
    // The camera (and the light riding with it) backing away from a still plane.
    let mut backing = receding.clone();
    let mut motion = backing.motion.take().unwrap();
    motion.camera = motion.meshes[0].take().map(|mut t| {
        if let MotionPath::Constant { velocity_m_s, .. } = &mut t.path {
            *velocity_m_s = -*velocity_m_s;
        }
        t
    });
    backing.motion = Some(motion);
    // The plane keyframed along the same line: at rest at 0, 5 m further at 1 s.
    let mut keyed = receding.clone();
    keyed.motion.as_mut().unwrap().meshes[0] = Some(Trajectory {
        pivot_m: DVec3::ZERO,
        path: MotionPath::Keyframes(vec![
            beatnote_scene::Keyframe {
                time_s: 0.0,
                offset_m: DVec3::ZERO,
                rotation: glam::DQuat::IDENTITY,
            },
            beatnote_scene::Keyframe {
                time_s: 1.0,
                offset_m: DVec3::new(0.0, 0.0, -v),
                rotation: glam::DQuat::IDENTITY,
            },
        ]),
    });
    let scale = reference
        .iter()
        .fold(0.0f64, |m, &x| m.max((x as f64).abs()));
    for (name, scene) in [("camera backing away", &backing), ("keyframes", &keyed)] {
        let f = frames_of(scene);
        let err = max_diff(&f, &reference);
        assert!(
            err < 1e-5 * scale,
            "{name}: frames differ by {err} (of {scale})"
        );
    }
    // And the motion is seen: a still plane's frames differ.
    let still = frames_of(&receding.at_time(0.0));
    let moved = max_diff(&still, &reference);
    assert!(
        moved > 1e-3 * scale,
        "the motion changed the frames by only {moved}"
    );
}

/// Motion that moves nothing: every piece traces the static scene, so the render reports
/// what the static one does. Each pixel's overflowing contributions (here all of them:
/// the histogram ends 2 cm short of the plane's path) are counted once over its samples,
/// not once per frame and piece; with fewer samples than pieces, too (every piece then
/// traces all of them).
#[test]
fn motion_that_moves_nothing_counts_what_a_static_render_does() {
    let ctx = gpu();
    for spp in [8, 2] {
        let mut moving = receding_plane(0.0, kinect_like(), Some(4));
        moving.camera.spp = spp;
        moving.camera.sampling = PixelSampling::Jittered;
        moving.film.origin = beatnote_scene::FilmOrigin::Fixed {
            start_opl_m: 2.0 * Z0_M - 0.02 - moving.film.bin_width_opl_m * 16.0,
        };
        moving.film.temporal_bins = 16;
        let mut still = moving.clone();
        still.motion = None;
        let options = RenderOptions {
            transport_output: TransportOutput::Histograms,
            ..Default::default()
        };
        let a = render_in_memory(&ctx, &moving, &options).unwrap().result;
        let b = render_in_memory(&ctx, &still, &options).unwrap().result;
        assert!(a.stats.motion_traces > 4, "the motion path ran");
        let counts = |r: &beatnote_gpu::RenderResult| -> Vec<u32> {
            r.pixels.iter().map(|p| p.overflow_samples).collect()
        };
        assert!(counts(&b).iter().all(|&n| n == spp), "{:?}", counts(&b));
        assert_eq!(counts(&a), counts(&b), "spp {spp}");
        assert_eq!(a.stats.overflow_samples, b.stats.overflow_samples);
    }
}

/// A path-traced enclosure that would bake its triangles into the trace shader takes the
/// BVH once a mesh or the camera moves (a moving camera re-anchors a loaded scene's
/// device frame): baked triangles are shader constants, and every piece would compile a
/// shader of its own. Without motion it bakes.
#[test]
fn a_moving_mesh_keeps_path_traced_pieces_on_the_bvh() {
    let ctx = gpu();
    let mut still = beatnote_transport::test_scenes::cornell_box(8, 8, 4, 3);
    still.sensor = kinect_like();
    let mut moving = still.clone();
    let blocks = Trajectory {
        pivot_m: DVec3::ZERO,
        path: MotionPath::Constant {
            velocity_m_s: DVec3::new(1.0, 0.0, 0.0),
            angular_velocity_rad_s: DVec3::ZERO,
        },
    };
    moving.motion = Some(Motion {
        meshes: vec![None, None, None, Some(blocks)],
        camera: None,
        lights_with_camera: vec![true],
        substeps: Some(2),
    });
    let options = RenderOptions::default();
    let baked = |s: &Scene| {
        let r = render_in_memory(&ctx, s, &options).unwrap().result;
        (r.stats.baked_triangles, r.stats.motion_traces)
    };
    assert_eq!(baked(&still), (34, 0));
    let (triangles, traces) = baked(&moving);
    assert!(traces > 2, "the motion path ran");
    assert_eq!(
        triangles, 0,
        "pieces of a moving mesh baked their triangles"
    );
    // A moving camera re-anchors the device frame of a loaded scene: every vertex moves.
    let mut panning = still.clone();
    panning.motion = Some(Motion {
        meshes: vec![None; 4],
        camera: Some(Trajectory {
            pivot_m: DVec3::ZERO,
            path: MotionPath::Constant {
                velocity_m_s: DVec3::new(0.5, 0.0, 0.0),
                angular_velocity_rad_s: DVec3::ZERO,
            },
        }),
        lights_with_camera: vec![true],
        substeps: Some(2),
    });
    let (triangles, traces) = baked(&panning);
    assert!(traces > 2, "the motion path ran");
    assert_eq!(
        triangles, 0,
        "pieces of a moving camera baked their triangles"
    );
}

/// Two captures (30 and 120 MHz), their frames traced piece by piece: each piece's one
/// frame lands in its own capture's slot, and with nothing moving the pieces of an
/// exposure add up to the still scene's frames.
#[test]
fn pieces_of_two_captures_add_up_to_the_still_frames() {
    let ctx = gpu();
    let mut sensor = kinect_like();
    sensor.frequencies_hz = vec![30e6, 120e6];
    let moving = receding_plane(0.0, sensor, Some(3));
    let mut still = moving.clone();
    still.motion = None;
    let options = keeping_frames();
    let a = render_in_memory(&ctx, &moving, &options).unwrap().result;
    let b = render_in_memory(&ctx, &still, &options).unwrap().result;
    assert!(a.stats.motion_traces > 1, "the motion path ran");
    assert_eq!(a.frames_per_pixel, 8);
    let (fa, fb) = (a.frames.unwrap(), b.frames.unwrap());
    let scale = max_abs(&fb.iter().map(|&f| f as f64).collect::<Vec<_>>());
    assert!(scale > 0.0);
    let diff = max_diff(&fa, &fb);
    assert!(
        diff < 1e-5 * scale,
        "frames differ by {diff} (scale {scale})"
    );
}

/// The automatic piece count (no `substeps` given) is the fewest pieces that keep a
/// receding plane's phase step, 2π·f·2v·T/(n·c) at 30 MHz, under MAX_PHASE_STEP_RAD,
/// and a sliding plane's image step under MAX_PIXEL_STEP pixels where the plane is
/// nearest (its middle, not a corner of its two triangles); it stops at
/// MAX_AUTO_SUBSTEPS; a given `substeps` is kept.
#[test]
fn the_automatic_piece_count_bounds_the_phase_and_pixel_steps() {
    use beatnote_cli::motion::{MAX_AUTO_SUBSTEPS, MAX_PHASE_STEP_RAD, MAX_PIXEL_STEP};
    let exposure_s = 1e-3;
    let pieces = |scene: &Scene| substeps(scene, &scene.sensor.recorded_measurements(0).unwrap());
    for v in [300.0, 1000.0, 3000.0] {
        let scene = receding_plane(v, kinect_like(), None);
        let step = |n: u32| 2.0 * PI * 30e6 * 2.0 * v * exposure_s / (n as f64 * 299_792_458.0);
        let n = pieces(&scene);
        assert!(step(n) <= MAX_PHASE_STEP_RAD, "{v} m/s: {n} pieces");
        assert!(
            n == 1 || step(n - 1) > MAX_PHASE_STEP_RAD,
            "{v} m/s: {n} pieces, fewer do"
        );
    }
    // 0.5 m away, sliding sideways: 8 px over 60°, so a pixel spans 0.5·2·tan 30°/8 m.
    let pixel_m = 0.5 * 2.0 * (30f64).to_radians().tan() / 8.0;
    for v in [20.0, 100.0] {
        let mut scene = plane_scene(0.5, 8, 6, 1, PixelSampling::Center);
        scene.sensor = kinect_like();
        scene.motion = Some(Motion {
            meshes: vec![Some(Trajectory {
                pivot_m: DVec3::ZERO,
                path: MotionPath::Constant {
                    velocity_m_s: DVec3::new(v, 0.0, 0.0),
                    angular_velocity_rad_s: DVec3::ZERO,
                },
            })],
            camera: None,
            lights_with_camera: vec![true],
            substeps: None,
        });
        let n = pieces(&scene);
        let pixels = v * exposure_s / n as f64 / pixel_m;
        assert!(
            pixels <= MAX_PIXEL_STEP,
            "{v} m/s: {n} pieces move {pixels} px"
        );
    }
    assert_eq!(
        pieces(&receding_plane(1e6, kinect_like(), None)),
        MAX_AUTO_SUBSTEPS
    );
    assert_eq!(pieces(&receding_plane(1e6, kinect_like(), Some(5))), 5);
}
