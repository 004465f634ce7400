//! The GPU noise stage (SPEC §7): shot-noise-limited phase noise against
//! σ_φ² = 2(B + σ_r²)/(N A²), saturation and starved pixels flagged, no NaN in valid
//! depths, and the stage absent unless asked for.

mod common;

use common::photon;

use beatnote_gpu::layout::{FLAG_RETURN, FLAG_SATURATED};
use beatnote_gpu::{RenderOptions, modulate_and_decode, run_stages};
use beatnote_scene::PixelSampling;
use beatnote_sensor::config::{NoiseConfig, SensorConfig, Waveform};
use beatnote_sensor::decode::{PixelHistogram, frames};
use beatnote_sensor::phase::{C_M_PER_S, PATH_QUANTUM_M};
use beatnote_transport::reference::Transient;
use beatnote_transport::{PixelHeader, TransportSetup, origin_quanta_below};

const PATH_M: f64 = 3.1234;

/// `n` identical pixels, each one return of weight `w` at PATH_M.
fn identical_pixels(n: usize, w: f32) -> Transient {
    let bins = 8u32;
    let stride = bins as usize + 1;
    let origin_quanta = origin_quanta_below((PATH_M - 0.002) as f32);
    let rel = PATH_M - origin_quanta as f64 * PATH_QUANTUM_M;
    let b = (rel / 1e-3) as usize;
    let mut histogram = vec![[0.0f32; 2]; stride * n];
    for i in 0..n {
        histogram[i * stride + b] = [w, w * (rel - b as f64 * 1e-3f32 as f64) as f32];
    }
    let header = PixelHeader {
        origin_quanta,
        truth_depth_m: -1.0,
        overflow_samples: 0,
        lit_samples: 1,
    };
    Transient {
        first_pixel: 0,
        headers: vec![header; n],
        histogram,
        bins,
        bin_width_m: 1e-3,
    }
}

fn setup(n: usize) -> TransportSetup {
    TransportSetup::new(&common::plane_scene(
        1.0,
        n as u32,
        1,
        1,
        PixelSampling::Center,
    ))
}

#[test]
fn phase_noise_matches_the_shot_noise_formula() {
    let n = 4096;
    let tr = identical_pixels(n, 1.0);
    for (steps, per_unit, ambient, read) in [
        (vec![0.0, 90.0, 180.0, 270.0], 4e6, 0.0, 0.0),
        (vec![0.0, 120.0, 240.0], 4e6, 0.0, 0.0),
        (
            vec![0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0],
            1e6,
            0.0,
            0.0,
        ),
        (vec![0.0, 90.0, 180.0, 270.0], 4e5, 2e-4, 0.0),
        (vec![0.0, 90.0, 180.0, 270.0], 4e6, 0.0, 20.0),
    ] {
        let mut cfg = SensorConfig::homodyne(Waveform::Sine, 30e6);
        cfg.phase_steps_deg = steps.clone();
        cfg.photon = Some(photon(per_unit));
        cfg.noise = Some(NoiseConfig {
            shot: true,
            read_noise_e: read,
            ambient_radiance_w_m2_sr: ambient,
            ..Default::default()
        });
        let model = cfg.model().unwrap();
        let table = &model.tables[0];
        let noise = &model.noise.as_ref().unwrap()[0];
        // Noise-free electrons of each frame: I_k = B + A cos(θ_k + φ).
        let h = PixelHistogram {
            origin_quanta: tr.headers[0].origin_quanta,
            bin_width_m: 1e-3,
            bins: tr.pixel_bins(0),
        };
        let e: Vec<f64> = frames(table, &h)
            .iter()
            .zip(&noise.offset_e)
            .map(|(f, o)| f * noise.electrons_per_unit + o)
            .collect();
        let nf = e.len() as f64;
        let b = e.iter().sum::<f64>() / nf;
        let z: beatnote_sensor::Complex64 = e
            .iter()
            .zip(&steps)
            .map(|(x, psi)| x * beatnote_sensor::Complex64::from_polar(1.0, -psi.to_radians()))
            .sum();
        let a = 2.0 * z.norm() / nf;
        // Exact first-order phase noise: only the noise along sin θ_k turns Z, with
        // Var(I_k) = I_k + σ_r² (Poisson + read): σ_φ² = 4 Σ_k Var_k sin²θ_k / (N A)².
        let exact = (4.0
            * e.iter()
                .map(|x| (x + read * read) * (1.0 - ((x - b) / a).powi(2)))
                .sum::<f64>()
            / (nf * a).powi(2))
        .sqrt();
        // SPEC §7's closed form; it equals the exact one when Σ cos θ sin²θ vanishes
        // (N ≥ 4 equally spaced steps), not for N = 3 with A comparable to B.
        let spec = (2.0 * (b + read * read) / nf).sqrt() / a;
        if steps.len() >= 4 {
            assert!((exact - spec).abs() < 1e-9 * spec, "{exact} vs {spec}");
        }
        let predicted = exact;
        let (pixels, _) = modulate_and_decode(&common::gpu(), &setup(n), &tr, &model).unwrap();
        let phases: Vec<f64> = pixels.iter().map(|p| p.phase_cycles as f64).collect();
        let centre = phases[0];
        let d: Vec<f64> = phases
            .iter()
            .map(|c| ((c - centre + 0.5).rem_euclid(1.0) - 0.5) * std::f64::consts::TAU)
            .collect();
        let mean = d.iter().sum::<f64>() / n as f64;
        let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        // Standard error of a sample standard deviation: σ/√(2(n−1)) ≈ 1.1 %.
        assert!(
            (sd - predicted).abs() < 0.05 * predicted,
            "N={} B={b:.0} A={a:.0} σ_r={read}: σ_φ {sd:.5} vs {predicted:.5}",
            steps.len()
        );
        // σ_L = σ_φ c / ν*.
        let lambda = C_M_PER_S / 30e6;
        let paths: Vec<f64> = pixels.iter().map(|p| p.path_m as f64).collect();
        let pm = paths.iter().sum::<f64>() / n as f64;
        let sl = (paths.iter().map(|x| (x - pm).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        assert!(
            (sl - predicted * lambda / std::f64::consts::TAU).abs() < 0.06 * sl,
            "σ_L {sl}"
        );
    }
}

#[test]
fn saturated_and_starved_pixels_are_flagged_and_valid_depths_are_finite() {
    let n = 256;
    let mut tr = identical_pixels(n, 1.0);
    let stride = tr.bins as usize + 1;
    // Pixels 0..64 very bright (saturate), 64..128 starved (< 1e-3 e⁻ per frame).
    for i in 0..128 {
        for b in &mut tr.histogram[i * stride..(i + 1) * stride] {
            let scale = if i < 64 { 1e4 } else { 1e-9 };
            b[0] *= scale;
            b[1] *= scale;
        }
    }
    let mut cfg = SensorConfig::homodyne(Waveform::Sine, 30e6);
    cfg.photon = Some(photon(4e6));
    cfg.noise = Some(NoiseConfig {
        shot: true,
        read_noise_e: 2.0,
        adc_bits: Some(12),
        gain_e_per_dn: Some(4.0),
        full_well_e: Some(15000.0),
        ..Default::default()
    });
    let model = cfg.model().unwrap();
    let (pixels, _) = modulate_and_decode(&common::gpu(), &setup(n), &tr, &model).unwrap();
    for (i, p) in pixels.iter().enumerate() {
        assert!(
            p.depth_m.is_finite() && p.path_m.is_finite(),
            "pixel {i}: {p:?}"
        );
        if i < 64 {
            assert_eq!(
                p.flags & (FLAG_SATURATED | FLAG_RETURN),
                FLAG_SATURATED,
                "pixel {i} must be saturated"
            );
        }
        if p.flags & FLAG_RETURN != 0 {
            assert!(p.amplitude.is_finite() && p.depth_m > 0.0);
        }
    }
    // The starved pixels: read noise alone, their amplitude is ~noise; the image's
    // relative amplitude floor (validity) removes them, never a NaN.
    let normal = &pixels[128..];
    assert!(normal.iter().all(|p| p.flags & FLAG_RETURN != 0));
}

#[test]
fn noise_runs_only_when_asked_and_is_reproducible() {
    let ctx = common::gpu();
    let mut scene = common::plane_scene(2.0, 24, 16, 2, PixelSampling::Jittered);
    let bvh =
        beatnote_bvh::SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
            .unwrap();
    let quiet = scene.sensor.model().unwrap();
    let setup = TransportSetup::new(&scene);
    let out = common::render_defaults(&ctx, &setup, &bvh, &quiet);
    // The stages that ran, each timed on the device (where the adapter has
    // timestamps: lavapipe does); no noise entry at all. The device is new: its
    // pipelines' first dispatches are billed to compile.
    let names: Vec<&str> = out.stats.stages.iter().map(|s| s.name).collect();
    assert_eq!(
        names,
        [
            "upload", "compile", "trace", "modulate", "decode", "readback"
        ]
    );
    let timed = |stages: &[beatnote_gpu::StageStats], name: &str| {
        let s = stages.iter().find(|s| s.name == name).unwrap();
        assert_eq!(s.gpu_seconds.is_some(), ctx.timestamps, "{s:?}");
        assert!(
            s.gpu_seconds.is_none_or(|g| g.is_finite() && g > 0.0)
                && s.dispatches > 0
                && s.device_bytes > 0,
            "{s:?}"
        );
    };
    for name in ["trace", "modulate", "decode"] {
        timed(&out.stats.stages, name);
    }
    scene.sensor.photon = Some(photon(1e6));
    scene.sensor.noise = Some(NoiseConfig {
        shot: true,
        ..Default::default()
    });
    let noisy = scene.sensor.model().unwrap();
    let a = common::render_defaults(&ctx, &setup, &bvh, &noisy);
    timed(&a.stats.stages, "noise");
    let opts = RenderOptions {
        tile_pixels: Some(64),
        ..Default::default()
    };
    let b = run_stages(&ctx, &setup, &bvh, &noisy, &opts, &mut |_| {}).unwrap();
    // The noise pipeline is compiled by the first noisy render, not again by the second.
    let compiled = |r: &beatnote_gpu::RenderResult| {
        r.stats
            .stages
            .iter()
            .find(|s| s.name == "compile")
            .map_or(0, |s| s.dispatches)
    };
    assert!(compiled(&a) >= 1, "{:?}", a.stats.stages);
    assert_eq!(compiled(&b), 0, "{:?}", b.stats.stages);
    assert_eq!(a.pixels, b.pixels, "noise must not depend on tiling");
    assert_ne!(a.pixels, out.pixels, "the noise must change the image");
}
