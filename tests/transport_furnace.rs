//! SPEC §10.4, the furnace transient, on the GPU: camera and light at the centre of a
//! closed diffuse sphere of radius R and albedo ρ. Bounce k (k reflections) carries
//! ρ^(k−1) times the direct energy, and each extra bounce adds a chord with pdf ℓ/(2R²)
//! on [0, 2R]: mean 4R/3, variance 2R²/9. Bounces are separated by rendering with
//! max_bounces = k and k − 1: the random streams are keyed by (pixel, sample, bounce), so
//! the two renders share their first k − 1 bounces exactly.
//! Plus the emissive furnace: a closed sphere that emits L_e and reflects ρ shows
//! L_e·(1 + ρ + … + ρ^k) with k bounces, whatever its shape (tests MIS and area lights).

mod common;
mod transport_common;

use beatnote_gpu::RenderOptions;
use beatnote_scene::{Integrator, Material, Scene};
use beatnote_transport::test_scenes;
use transport_common::*;

const R: f64 = 1.0;
const RHO: f32 = 0.5;

fn furnace(max_bounces: u32, rr_start_bounce: u32) -> Scene {
    let mut s = test_scenes::furnace(R, RHO, 3, 16, 32);
    s.integrator = Integrator {
        max_bounces,
        rr_start_bounce,
    };
    s
}

/// Σw over the image of a render that kept its histograms.
fn image_energy(out: &beatnote_gpu::RenderResult) -> f64 {
    image_moments(out.transient.as_ref().unwrap()).0
}

/// Σ over the image of (Σw, Σw·L, Σw·L²) for max_bounces = 1..=k.
fn cumulative_moments(ctx: &beatnote_gpu::GpuContext, k: u32) -> Vec<(f64, f64, f64)> {
    (1..=k)
        .map(|b| {
            let out = gpu_render(ctx, &furnace(b, 64), RenderOptions::default());
            image_moments(out.transient.as_ref().unwrap())
        })
        .collect()
}

#[test]
fn furnace_bounces_follow_albedo_and_chord_statistics() {
    let ctx = common::gpu();
    let m = cumulative_moments(&ctx, 3);
    let bounce = |k: usize| {
        if k == 0 {
            m[0]
        } else {
            (
                m[k].0 - m[k - 1].0,
                m[k].1 - m[k - 1].1,
                m[k].2 - m[k - 1].2,
            )
        }
    };
    let stats = |k: usize| {
        let (w, wl, wl2) = bounce(k);
        let mean = wl / w;
        (w, mean, wl2 / w - mean * mean)
    };
    let (e1, l1, v1) = stats(0);
    // Direct: L = 2R (icosphere faces are within 0.3 % of R).
    assert!((l1 - 2.0 * R).abs() < 0.01 * R, "direct path {l1}");
    assert!(v1 < 1e-4 * R * R, "direct path spread {v1}");
    for k in 1..3 {
        let (e, l, v) = stats(k);
        let (ep, lp, _) = stats(k - 1);
        let ratio = e / ep;
        let chord = l - lp;
        eprintln!(
            "bounce {}: energy ratio {ratio:.4} (ρ = {RHO}), added chord {chord:.4} (4R/3 = {:.4}), \
             variance {:.4} ({} × 2R²/9 = {:.4})",
            k + 1,
            4.0 * R / 3.0,
            v - v1,
            k,
            k as f64 * 2.0 * R * R / 9.0
        );
        // 16·16·32 = 8192 paths: the chord mean has σ ≈ 0.47R/√8192 ≈ 0.005R.
        assert!(
            (ratio - RHO as f64).abs() < 0.02 * RHO as f64,
            "bounce {} ratio {ratio}",
            k + 1
        );
        assert!(
            (chord - 4.0 * R / 3.0).abs() < 0.03 * R,
            "bounce {} chord {chord}",
            k + 1
        );
        let want_var = k as f64 * 2.0 * R * R / 9.0;
        assert!(
            ((v - v1) - want_var).abs() < 0.08 * want_var,
            "bounce {} variance {}",
            k + 1,
            v - v1
        );
    }
    assert!(e1 > 0.0);
}

#[test]
fn russian_roulette_keeps_the_expected_energy() {
    // With roulette from the first reflection on, the furnace still sums to
    // E₁(1 + ρ + ρ² + ρ³) within Monte-Carlo error; without it exactly so (per sample).
    let ctx = common::gpu();
    let direct = image_energy(&gpu_render(&ctx, &furnace(1, 64), RenderOptions::default()));
    let want = direct * (1.0 + 0.5 + 0.25 + 0.125);
    let plain = image_energy(&gpu_render(&ctx, &furnace(4, 64), RenderOptions::default()));
    let rr = gpu_render(&ctx, &furnace(4, 1), RenderOptions::default());
    let rr_total = image_energy(&rr);
    eprintln!("E(4 bounces) {plain:.6e}, with roulette {rr_total:.6e}, closed form {want:.6e}");
    assert!(
        (plain - want).abs() < 0.01 * want,
        "no roulette: {plain} vs {want}"
    );
    assert!(
        (rr_total - want).abs() < 0.03 * want,
        "roulette: {rr_total} vs {want}"
    );
    // Roulette really ended paths early: fewer rays than without it.
    let no_rr = gpu_render(&ctx, &furnace(4, 64), RenderOptions::default());
    assert!(
        rr.stats.rays < no_rr.stats.rays * 9 / 10,
        "{} vs {}",
        rr.stats.rays,
        no_rr.stats.rays
    );
}

#[test]
fn emissive_furnace_sums_the_geometric_series() {
    // No point light: every face emits L_e and reflects ρ; radiance L_e Σ_{j ≤ k} ρ^j.
    let ctx = common::gpu();
    let le = 2.0f32;
    for k in [1u32, 3] {
        let mut s = furnace(k, 64);
        s.lights.clear();
        s.materials[0] = Material {
            emission_w_m2_sr: le,
            ..Material::lambertian(RHO)
        };
        s.camera.spp = 16;
        let out = gpu_render(&ctx, &s, RenderOptions::default());
        let steady = out.steady.as_ref().unwrap();
        let mean = steady.iter().map(|&x| x as f64).sum::<f64>() / steady.len() as f64;
        let want = le as f64 * (0..=k).map(|j| (RHO as f64).powi(j as i32)).sum::<f64>();
        eprintln!("emissive furnace, {k} bounces: {mean:.5} vs {want:.5}");
        assert!(
            (mean - want).abs() < 0.02 * want,
            "{k} bounces: {mean} vs {want}"
        );
        // The histogram holds the same energy as the steady accumulator.
        let hist = image_moments(out.transient.as_ref().unwrap()).0 / steady.len() as f64;
        assert!((hist - mean).abs() < 1e-5 * mean, "{hist} vs {mean}");
    }
}
