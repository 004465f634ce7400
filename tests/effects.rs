//! SPEC §8: an effect the scene does not ask for costs nothing — no stage, no shader
//! variant, no ray — and turning one on changes exactly the outputs it should: global
//! illumination the transient (not the first-hit depth), noise the decoded depth (not the
//! transient), harmonics the frames (not the transient), and only where the waveform has
//! them.

mod common;
mod transport_common;

use beatnote_gpu::RenderOptions;
use beatnote_gpu::geometry::RecordLayout;
use beatnote_gpu::trace::trace_constants;
use beatnote_scene::{PixelSampling, Scene};
use beatnote_sensor::Waveform;
use beatnote_sensor::config::NoiseConfig;
use beatnote_transport::test_scenes;
use transport_common::*;

/// Blocks on a plane, light at the camera, 30 MHz sine homodyne, no noise: 24×16, 4 spp.
fn plain() -> Scene {
    test_scenes::blocks_plane(24, 16, 4, 2)
}

fn render(ctx: &beatnote_gpu::GpuContext, scene: &Scene) -> beatnote_gpu::RenderResult {
    gpu_render(
        ctx,
        scene,
        RenderOptions {
            keep_frames: true,
            ..Default::default()
        },
    )
}

fn histogram_bits(out: &beatnote_gpu::RenderResult) -> Vec<u8> {
    bytemuck::cast_slice(&out.transient.as_ref().unwrap().histogram).to_vec()
}

fn truth_bits(out: &beatnote_gpu::RenderResult) -> Vec<u32> {
    out.pixels
        .iter()
        .map(|p| p.truth_depth_m.to_bits())
        .collect()
}

#[test]
fn a_plain_direct_scene_builds_and_runs_only_what_it_needs() {
    let ctx = common::gpu();
    let scene = plain();
    let (setup, _) = prepare(&scene);
    let constants = trace_constants(
        &setup,
        RecordLayout::Uniform,
        2,
        ctx.lanes,
        beatnote_gpu::Strategy::CpuAdapter,
    );
    let get = |name: &str| constants.iter().find(|(n, _)| *n == name).unwrap().1;
    for (name, off) in [
        ("MAX_BOUNCES", 1.0),
        ("HAS_EMITTERS", 0.0),
        ("THIN_LENS", 0.0),
        ("HAS_SPOT", 0.0),
        ("HAS_GGX", 0.0),
        ("HAS_MIRROR", 0.0),
        ("LIGHT0_AT_CAMERA", 1.0),
    ] {
        assert_eq!(get(name), off, "{name}: the scene does not ask for it");
    }
    let out = render(&ctx, &scene);
    let names: Vec<&str> = out.stats.stages.iter().map(|s| s.name).collect();
    assert!(!names.contains(&"noise"), "no noise stage: {names:?}");
    // One ray per path (no bounce, no shadow ray to a light at the camera), plus each
    // pixel's centre ray (the first-hit truth depth) and, the sampling being jittered,
    // its four corner rays (the first-hit origin).
    assert_eq!(scene.camera.sampling, PixelSampling::Jittered);
    let pixels = (scene.camera.width_px * scene.camera.height_px) as u64;
    assert_eq!(out.stats.rays, out.stats.paths + 5 * pixels);
}

#[test]
fn global_illumination_changes_the_transient_and_not_the_first_hit() {
    let ctx = common::gpu();
    let direct = plain();
    let mut gi = plain();
    gi.integrator.max_bounces = 3;
    let (a, b) = (render(&ctx, &direct), render(&ctx, &gi));
    assert_eq!(
        truth_bits(&a),
        truth_bits(&b),
        "first-hit depth is geometry"
    );
    assert!(
        b.stats.rays > b.stats.paths,
        "bounces and shadow rays were traced"
    );
    assert_ne!(histogram_bits(&a), histogram_bits(&b));
    // Paths share their first vertex (counter-based random numbers): the indirect light
    // only adds energy, in every pixel, and some pixels get some (block sides light the
    // plane and each other).
    let (sa, sb) = (a.steady.as_ref().unwrap(), b.steady.as_ref().unwrap());
    let mut brighter = 0;
    for (p, (x, y)) in sa.iter().zip(sb).enumerate() {
        assert!(*y >= *x * (1.0 - 1e-6), "pixel {p}: {y} < {x}");
        brighter += (*y > *x * (1.0 + 1e-4)) as usize;
    }
    assert!(
        brighter > sa.len() / 20,
        "indirect light in {brighter} pixels"
    );
}

#[test]
fn noise_changes_the_decoded_depth_and_not_the_transient() {
    let ctx = common::gpu();
    let quiet = plain();
    let mut noisy = plain();
    noisy.sensor.photon = Some(common::photon(1e4));
    noisy.sensor.noise = Some(NoiseConfig {
        shot: true,
        read_noise_e: 2.0,
        ..Default::default()
    });
    let (a, b) = (render(&ctx, &quiet), render(&ctx, &noisy));
    assert_eq!(
        histogram_bits(&a),
        histogram_bits(&b),
        "the tracer knows no noise"
    );
    assert_eq!(truth_bits(&a), truth_bits(&b));
    assert!(b.stats.stages.iter().any(|s| s.name == "noise"));
    let moved = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| p.depth_m.to_bits() != q.depth_m.to_bits())
        .count();
    assert!(moved > a.pixels.len() / 2, "noise moved {moved} depths");
}

#[test]
fn harmonics_change_the_frames_only_where_the_waveform_has_them() {
    let ctx = common::gpu();
    let with = |waveform: Waveform, harmonics: u32| {
        let mut s = plain();
        s.sensor.waveform = Some(waveform);
        s.sensor.harmonics = harmonics;
        render(&ctx, &s)
    };
    let frames_bits = |out: &beatnote_gpu::RenderResult| -> Vec<u32> {
        out.frames
            .as_ref()
            .unwrap()
            .iter()
            .map(|f| f.to_bits())
            .collect()
    };
    // A square wave has odd harmonics: H = 5 adds the 3rd and 5th to the correlation.
    let (sq1, sq5) = (with(Waveform::Square, 1), with(Waveform::Square, 5));
    assert_eq!(
        histogram_bits(&sq1),
        histogram_bits(&sq5),
        "harmonics are the sensor's"
    );
    assert_ne!(frames_bits(&sq1), frames_bits(&sq5));
    // A sine has none: the same frames whatever H.
    let (s1, s5) = (with(Waveform::Sine, 1), with(Waveform::Sine, 5));
    let (f1, f5) = (s1.frames.as_ref().unwrap(), s5.frames.as_ref().unwrap());
    let scale = f1.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    let worst = f1
        .iter()
        .zip(f5)
        .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()))
        / scale;
    assert!(
        scale > 0.0 && worst < 1e-6,
        "a sine's frames moved by {worst:e} of their scale with H"
    );
}

/// The light at the pinhole traces no shadow ray from a camera ray's hit, and that is
/// exact: the plain path (the same light 1 µm aside, so the shortcut is off) traces one
/// more ray for every camera ray that hits and decodes the same image; where the
/// shortcut must not apply it does not: a light 1 m aside is blocked by the blocks (their
/// shadows fall where the camera sees the plane), a thin lens (rays leave the whole
/// aperture, not the light's point) traces the shadow rays.
#[test]
fn a_light_at_the_pinhole_needs_no_shadow_ray_and_anywhere_else_it_gets_one() {
    use beatnote_gpu::layout::FLAG_RETURN;
    use beatnote_scene::{Lens, Light};
    let ctx = common::gpu();
    let at_pinhole = plain();
    let with_light_at = |x_m: f64| {
        let mut s = at_pinhole.clone();
        let camera = s.camera.position_m;
        s.lights = vec![Light::Point {
            position_m: camera + glam::DVec3::new(x_m, 0.0, 0.0),
            power_w: 1.0,
        }];
        s
    };
    assert!(prepare(&at_pinhole).0.light0_at_camera());
    let (near, far) = (with_light_at(1e-6), with_light_at(1.0));
    assert!(!prepare(&near).0.light0_at_camera());
    let mut thin_lens = at_pinhole.clone();
    thin_lens.camera.lens = Lens::ThinLens {
        aperture_diameter_m: 0.01,
        focus_distance_m: 2.0,
    };
    assert!(!prepare(&thin_lens).0.light0_at_camera());

    let (a, b) = (render(&ctx, &at_pinhole), render(&ctx, &near));
    assert!(a.stats.light0_at_pinhole && !b.stats.light0_at_pinhole);
    // Every camera ray hits (the plane fills the view): one shadow ray a path.
    assert_eq!(b.stats.rays - a.stats.rays, a.stats.paths);
    for (i, (p, q)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        assert_eq!(p.flags, q.flags, "pixel {i}");
        // 1 µm aside changes each path by under 1 µm.
        assert!(
            (p.depth_m - q.depth_m).abs() <= 2e-6,
            "pixel {i}: {} m at the pinhole, {} m with the plain shadow ray",
            p.depth_m,
            q.depth_m
        );
    }
    let returns = |r: &beatnote_gpu::RenderResult| {
        r.pixels
            .iter()
            .filter(|p| p.flags & FLAG_RETURN != 0)
            .count()
    };
    let shadowed = render(&ctx, &far);
    assert!(
        returns(&shadowed) < returns(&a),
        "the blocks must shadow part of the plane: {} returns against {}",
        returns(&shadowed),
        returns(&a)
    );
    let lens = render(&ctx, &thin_lens);
    assert!(!lens.stats.light0_at_pinhole);
    assert_eq!(lens.stats.rays - a.stats.rays, a.stats.paths);
}
