//! χ² tests of the GPU direction samplers (shaders/shared/sampling.wgsl), with the same
//! test and pdfs as the CPU twins' (beatnote_transport::sampling).

mod common;

use beatnote_transport::SurfaceMaterial;
use beatnote_transport::chi2::{Chi2Test, SIGNIFICANCE};
use beatnote_transport::sampling::{KIND_GGX, KIND_LAMBERTIAN, ggx_pdf};
use glam::Vec3;

#[test]
fn gpu_cosine_and_ggx_sampling_pass_chi2() {
    let ctx = common::gpu();
    let n = 200_000;
    let lambert = SurfaceMaterial {
        kind: KIND_LAMBERTIAN,
        albedo: 0.6,
        alpha: 1.0,
        emission_w_m2_sr: 0.0,
    };
    let wo = Vec3::new(0.3, 0.1, 0.95).normalize();
    let samples: Vec<Option<Vec3>> =
        beatnote_gpu::sampling::sample_directions(&ctx, lambert, wo, [9, 1], n)
            .unwrap()
            .iter()
            .map(|s| s.map(|(wi, _)| wi))
            .collect();
    let test = Chi2Test::hemisphere(10, 20);
    let r = test.run(&samples, |w| w.z.max(0.0) as f64 / std::f64::consts::PI);
    assert!(r.p_value > SIGNIFICANCE, "cosine: {r:?}");
    for (alpha, theta_o) in [(0.09f32, 30.0f32), (0.36, 75.0), (1.0, 0.0)] {
        let t = theta_o.to_radians();
        let wo = Vec3::new(t.sin(), 0.0, t.cos());
        let m = SurfaceMaterial {
            kind: KIND_GGX,
            albedo: 1.0,
            alpha,
            emission_w_m2_sr: 0.0,
        };
        let out = beatnote_gpu::sampling::sample_directions(&ctx, m, wo, [3, 7], n).unwrap();
        let samples: Vec<Option<Vec3>> = out.iter().map(|s| s.map(|(wi, _)| wi)).collect();
        let r = Chi2Test::hemisphere(12, 24).run(&samples, |wi| ggx_pdf(alpha, wo, wi) as f64);
        assert!(
            r.p_value > SIGNIFICANCE,
            "GGX α {alpha}, θo {theta_o}°: {r:?}"
        );
        // The weights are F·G₂/G₁ ≤ 1 (F = 1 here).
        assert!(
            out.iter()
                .flatten()
                .all(|&(_, w)| w > 0.0 && w <= 1.0 + 1e-5)
        );
    }
    // The test has teeth: the GPU samples of α = 0.36 against the pdf of α = 0.25.
    let wo = Vec3::new(0.5, 0.0, 0.866);
    let m = SurfaceMaterial {
        kind: KIND_GGX,
        albedo: 1.0,
        alpha: 0.36,
        emission_w_m2_sr: 0.0,
    };
    let out = beatnote_gpu::sampling::sample_directions(&ctx, m, wo, [3, 8], n).unwrap();
    let samples: Vec<Option<Vec3>> = out.iter().map(|s| s.map(|(wi, _)| wi)).collect();
    let r = Chi2Test::hemisphere(12, 24).run(&samples, |wi| ggx_pdf(0.25, wo, wi) as f64);
    assert!(r.p_value < 1e-6, "a wrong pdf must be rejected: {r:?}");
}
