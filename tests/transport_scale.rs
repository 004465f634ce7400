//! SPEC §11: a 50 µm feature seen from 2 m, and the same scene scaled ×1e-2 and ×1e2,
//! keep the same relative path error (scale-aware offsets, watertight intersection, no
//! absolute epsilon); and a global-illumination render scales exactly with the scene.

mod common;
mod transport_common;

use beatnote_gpu::RenderOptions;
use beatnote_scene::{Material, PixelSampling, Scene};
use beatnote_transport::test_scenes;
use glam::{DVec3, Vec3};
use transport_common::*;

const H: f64 = 50e-6;
const HALF: f64 = 0.2;

/// A plane at 2 m with a 40 cm square raised 50 µm, camera and light at the origin.
fn feature_scene() -> Scene {
    let mut s = test_scenes::base_scene(48, 36, 1);
    s.camera.sampling = PixelSampling::Center;
    s.camera.fov_deg = 30.0;
    test_scenes::add_mesh(
        &mut s,
        test_scenes::grid_plane(-2.0, 6.0, 2, 0.0),
        Material::lambertian(0.5),
    );
    let lo = Vec3::new(-HALF as f32, -HALF as f32, -2.0);
    let hi = Vec3::new(HALF as f32, HALF as f32, (-2.0 + H) as f32);
    test_scenes::add_mesh(
        &mut s,
        test_scenes::cuboid(lo, hi),
        Material::lambertian(0.5),
    );
    s
}

/// Closed-form first-hit distance of direction `d` from the origin in the scene scaled
/// by k: f64 arithmetic on the very f32 vertices the renderer traces.
fn hit_distance(d: DVec3, k: f64) -> f64 {
    let kf = k as f32;
    let top = ((-2.0 + H) as f32 * kf) as f64;
    let half = (HALF as f32 * kf) as f64;
    let plane = (-2.0f32 * kf) as f64;
    let lo = DVec3::new(-half, -half, plane);
    let hi = DVec3::new(half, half, top);
    let inv = DVec3::ONE / d;
    let (t0, t1) = (lo * inv, hi * inv);
    let near = t0.min(t1).max_element();
    let far = t0.max(t1).min_element();
    if near <= far && near > 0.0 {
        near
    } else {
        plane / d.z
    }
}

#[test]
fn a_50_um_feature_keeps_its_relative_error_at_every_scale() {
    let ctx = common::gpu();
    let mut worst = Vec::new();
    for k in [1e-2, 1.0, 1e2] {
        let scene = test_scenes::scaled(feature_scene(), k);
        let out = gpu_render(&ctx, &scene, RenderOptions::default());
        let tr = out.transient.as_ref().unwrap();
        let (setup, _) = prepare(&scene);
        let (mut rel, mut on_feature) = (0.0f64, 0);
        for p in 0..tr.headers.len() {
            let d = setup.camera.ray_dir_f64(p as u32, [0.5, 0.5]);
            let want = 2.0 * hit_distance(d, k);
            let (w, wl, _) = moments(tr, p);
            let got = wl / w;
            rel = rel.max((got - want).abs() / want);
            // Pixels on the feature return 2·50 µm·k/cos θ earlier than the plane.
            if 2.0 * (-2.0 * k) / d.z - want > 1.5 * H * k {
                on_feature += 1;
            }
        }
        eprintln!(
            "scale {k:e}: worst relative path error {rel:.2e}, {on_feature} pixels on the feature"
        );
        assert!(on_feature > 50, "the feature must be seen ({on_feature})");
        assert!(rel < 1e-6, "scale {k}: relative error {rel:e}");
        worst.push(rel);
    }
    let (lo, hi) = worst
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(
        hi < 6.0 * lo.max(2e-8),
        "relative errors differ across scales: {worst:?}"
    );
}

#[test]
fn global_illumination_scales_with_the_scene() {
    // Cornell box, 4 bounces: scaled ×1e-2 and ×1e2 (powers ×k²), radiance is the same
    // and every path length scales by k.
    let ctx = common::gpu();
    let base = test_scenes::cornell_box(12, 12, 8, 4);
    let reference = gpu_render(&ctx, &base, RenderOptions::default());
    let rt = reference.transient.as_ref().unwrap();
    for k in [1e-2, 1e2] {
        let out = gpu_render(
            &ctx,
            &test_scenes::scaled(base.clone(), k),
            RenderOptions::default(),
        );
        let tr = out.transient.as_ref().unwrap();
        let (mut e, mut worst_path) = (0.0f64, 0.0f64);
        let (mut sum_a, mut sum_b) = (0.0, 0.0);
        for p in 0..tr.headers.len() {
            let (wa, la, _) = moments(rt, p);
            let (wb, lb, _) = moments(tr, p);
            sum_a += wa;
            sum_b += wb;
            if wa > 0.0 {
                e = e.max((wb - wa).abs() / wa);
                worst_path = worst_path.max((lb / wb / k - la / wa).abs() / (la / wa));
            }
        }
        eprintln!(
            "scale {k:e}: per-pixel radiance within {e:.2e}, mean path within {worst_path:.2e}"
        );
        assert!(
            (sum_b - sum_a).abs() < 1e-4 * sum_a,
            "scale {k}: energy {sum_b} vs {sum_a}"
        );
        assert!(e < 1e-4, "scale {k}: a pixel's radiance changed by {e}");
        assert!(
            worst_path < 1e-5,
            "scale {k}: a pixel's mean path changed by {worst_path}"
        );
    }
}
