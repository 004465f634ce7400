//! Energy bookkeeping on the GPU: a pixel's histogram holds exactly the energy of an
//! independently accumulated steady-state value (Kahan sum of every contribution, kept
//! apart from the bins), and a million samples sum to the f64 closed form (SPEC §11).

mod common;
mod transport_common;

use beatnote_gpu::RenderOptions;
use beatnote_scene::{Material, MaterialKind};
use beatnote_transport::random::jittered_offset;
use beatnote_transport::test_scenes;
use transport_common::*;

#[test]
fn histogram_sums_equal_the_steady_state_accumulator_with_gi() {
    let ctx = common::gpu();
    let mut scene = test_scenes::cornell_box(16, 16, 16, 4);
    // A glossy floor and a mirror block too, so every material path contributes.
    scene.materials[0] = Material {
        kind: MaterialKind::Ggx,
        roughness: 0.4,
        ..Material::lambertian(0.8)
    };
    scene.materials[3].kind = MaterialKind::Mirror;
    scene.film.temporal_bins = 512;
    let out = gpu_render(&ctx, &scene, RenderOptions::default());
    let tr = out.transient.as_ref().unwrap();
    let steady = out.steady.as_ref().unwrap();
    let cpu = cpu_trace(&scene);
    let mut lit = 0;
    for (i, &st) in steady.iter().enumerate() {
        let (w, _, _) = moments(tr, i);
        if st == 0.0 {
            assert_eq!(w, 0.0, "pixel {i}");
            continue;
        }
        lit += 1;
        assert!(
            ((w - st as f64) / st as f64).abs() < 1e-5,
            "pixel {i}: histogram {w} vs steady {st}"
        );
        // The CPU twin's own steady value: the same paths, the same energy.
        let c = cpu.steady[i] as f64;
        assert!(
            ((c - st as f64) / c).abs() < 1e-3,
            "pixel {i}: GPU {st} vs CPU twin {c}"
        );
    }
    assert!(lit > 200, "{lit}");
}

#[test]
fn a_million_samples_sum_like_f64() {
    // One pixel on the analytic plane, 2^20 jittered samples: each weight is
    // ρ/π · I cos θ / r² / spp; their f64 sum is the reference. The steady value is a
    // Kahan sum, so it is exact whatever the pixel; the bins hold two Kahan-summed
    // pending slots (by bin parity), exact for a pixel whose returns straddle two bins
    // as this one's do (2° field of view at 2 m: 1.2 mm of path).
    let ctx = common::gpu();
    let spp = 1u32 << 20;
    let mut scene = common::plane_scene(2.0, 1, 1, spp, beatnote_scene::PixelSampling::Jittered);
    scene.camera.fov_deg = 2.0;
    let out = gpu_render(&ctx, &scene, RenderOptions::default());
    let (setup, _) = prepare(&scene);
    let mut want = 0.0f64;
    let i = 1.0 / (4.0 * std::f64::consts::PI);
    for s in 0..spp {
        let o = jittered_offset(setup.seed, 0, s);
        let d = setup.camera.ray_dir_f64(0, [o[0] as f64, o[1] as f64]);
        let cos = -d.z;
        let r = 2.0 / cos;
        want += 0.5 / std::f64::consts::PI * i * cos / (r * r) / spp as f64;
    }
    let steady = out.steady.as_ref().unwrap()[0] as f64;
    let hist = moments(out.transient.as_ref().unwrap(), 0).0;
    eprintln!("2^20 samples: steady {steady:.9e}, histogram {hist:.9e}, f64 {want:.9e}");
    assert_eq!(out.transient.as_ref().unwrap().headers[0].lit_samples, spp);
    assert!(
        (steady - want).abs() < 1e-5 * want,
        "steady {steady} vs {want}"
    );
    assert!(
        (hist - want).abs() < 1e-5 * want,
        "histogram {hist} vs {want}"
    );
}
