//! SPEC §10.2: the fronto-parallel Lambertian plane, rendered on the GPU, against its
//! closed form and against the plain-Rust twins of every stage.

mod common;

use beatnote_bvh::SceneBvh;
use beatnote_gpu::{RenderOptions, layout::FLAG_RETURN, run_stages};
use beatnote_scene::{PixelSampling, Scene};
use beatnote_sensor::decode::{decode, frames as reference_frames};
use beatnote_sensor::model::SensorModel;
use beatnote_transport::{TransportSetup, reference::trace_direct};

const D: f64 = 2.0;

fn setup(scene: &Scene) -> (TransportSetup, SceneBvh, SensorModel) {
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
    (
        TransportSetup::new(scene),
        bvh,
        scene.sensor.model().unwrap(),
    )
}

#[test]
fn plane_decodes_to_its_distance_at_every_pixel() {
    let ctx = common::gpu();
    let scene = common::plane_scene(D, 64, 48, 1, PixelSampling::Center);
    let (setup, bvh, tables) = setup(&scene);
    let out = common::render_defaults(&ctx, &setup, &bvh, &tables);
    let mut worst = 0.0f64;
    for (i, p) in out.pixels.iter().enumerate() {
        assert_eq!(
            p.flags & FLAG_RETURN,
            FLAG_RETURN,
            "pixel {i} has no return"
        );
        let err = (p.depth_m as f64 - D).abs();
        worst = worst.max(err);
        assert!(
            err <= 1e-6 * D,
            "pixel {i}: depth {} (error {err:e} m)",
            p.depth_m
        );
        assert!(
            (p.truth_depth_m as f64 - D).abs() <= 1e-6 * D,
            "pixel {i}: truth {}",
            p.truth_depth_m
        );
    }
    eprintln!("worst planar depth error {worst:e} m at d = {D} m");
    // Far inside the contract: guards the own cos/sin/arg of shared/phase.wgsl. With
    // the built-ins, lavapipe showed 1.4 µm rings (7e-7·d); other GPUs may be worse.
    assert!(
        worst <= 3e-7 * D,
        "worst error {worst:e} m: trig or phase precision regressed"
    );
}

#[test]
fn plane_radiance_matches_the_closed_form() {
    // Outgoing radiance ρ/π · I cos θ / r², r = d / cos θ, I = P / 4π.
    let ctx = common::gpu();
    let scene = common::plane_scene(D, 16, 12, 1, PixelSampling::Center);
    let (setup, bvh, tables) = setup(&scene);
    let opts = RenderOptions {
        keep_transient: true,
        ..Default::default()
    };
    let out = run_stages(&ctx, &setup, &bvh, &tables, &opts, &mut |_| {}).unwrap();
    let tr = out.transient.unwrap();
    for pixel in 0..(16 * 12) {
        let dir = setup.camera.ray_dir_f64(pixel, [0.5, 0.5]);
        let cos = -dir.z;
        let r = D / cos;
        let want =
            0.5 / std::f64::consts::PI * (1.0 / (4.0 * std::f64::consts::PI)) * cos / (r * r);
        let h = common::histogram(&tr, pixel as usize);
        let got = h.total_weight();
        assert!(
            (got - want).abs() <= 2e-6 * want,
            "pixel {pixel}: radiance {got} vs {want}"
        );
        let path = h
            .bin_mean_path_m(2)
            .or_else(|| h.bin_mean_path_m(1))
            .expect("return two bins above origin");
        assert!(
            (path - 2.0 * r).abs() <= 1e-6 * 2.0 * r,
            "pixel {pixel}: path {path} vs {}",
            2.0 * r
        );
    }
}

#[test]
fn gpu_stages_match_their_plain_rust_twins() {
    let ctx = common::gpu();
    let mut scene = common::plane_scene(D, 24, 16, 5, PixelSampling::Jittered);
    // A tilted plane so pixels differ in path, origin and weight.
    for t in &mut scene.geometry.triangles {
        for v in t.iter_mut() {
            v.z -= 0.3 * v.x;
        }
    }
    let (setup, bvh, tables) = setup(&scene);
    let opts = RenderOptions {
        keep_transient: true,
        keep_frames: true,
        ..Default::default()
    };
    let out = run_stages(&ctx, &setup, &bvh, &tables, &opts, &mut |_| {}).unwrap();
    let gpu = out.transient.unwrap();
    let cpu = trace_direct(&bvh, &setup, 0, 24 * 16);
    let table = &tables.tables[0];
    for i in 0..(24 * 16) {
        let (gh, ch) = (gpu.headers[i], cpu.headers[i]);
        // Origins may differ by a quantum (~1 µm) where the GPU rounds a sum differently.
        assert!(
            gh.origin_quanta.abs_diff(ch.origin_quanta) <= 2,
            "pixel {i} origin {} vs {}",
            gh.origin_quanta,
            ch.origin_quanta
        );
        assert_eq!(gh.lit_samples, ch.lit_samples, "pixel {i} samples");
        let gh_hist = common::histogram(&gpu, i);
        let ch_hist = common::histogram(&cpu, i);
        // Trace: the same energy at the same mean path (bins may split differently
        // where f32 division rounds differently, the moments make that immaterial).
        let (gw, cw) = (gh_hist.total_weight(), ch_hist.total_weight());
        assert!(
            (gw - cw).abs() <= 1e-5 * cw,
            "pixel {i}: weight {gw} vs {cw}"
        );
        // Modulation: GPU frames against the f64 reference on the GPU's histogram.
        let want = reference_frames(table, &gh_hist);
        let got = &out.frames.as_ref().unwrap()[i * table.frames..(i + 1) * table.frames];
        let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for k in 0..table.frames {
            assert!(
                (got[k] as f64 - want[k]).abs() <= 2e-6 * scale,
                "pixel {i} frame {k}: {} vs {}",
                got[k],
                want[k]
            );
        }
        // Decode: the GPU's path against the f64 decode of the f64 frames.
        let d = decode(table, &want);
        let p = out.pixels[i];
        assert!(
            (p.path_m as f64 - d.path_m).abs() <= 2e-6 * d.path_m,
            "pixel {i}: path {} vs {}",
            p.path_m,
            d.path_m
        );
        assert!(
            (p.amplitude as f64 - d.amplitude).abs() <= 1e-5 * d.amplitude,
            "pixel {i}: amplitude"
        );
        // And the CPU tracer's histogram decodes to the same path.
        let dc = decode(table, &reference_frames(table, &ch_hist));
        assert!(
            (dc.path_m - d.path_m).abs() <= 2e-6 * d.path_m,
            "pixel {i}: CPU trace {} vs GPU trace {}",
            dc.path_m,
            d.path_m
        );
    }
}

#[test]
fn sub_pixel_samples_decode_the_mean_phasor() {
    // SPEC §10.2: with a box filter a pixel decodes the phase of its mean phasor, which
    // lies beyond d: physics, not error. Expected here: the mean phasor of the closed-form
    // returns at the very sub-pixel positions the renderer drew (CPU twin of its
    // sampler), in f64. Off-axis the path varies linearly across the pixel, so that
    // mean depends on the samples' centroid; at the centre it does not, and the bias
    // is d·δ²/12 for a square pixel of angular size δ (δ²/24 per axis).
    let ctx = common::gpu();
    let (w, h, spp) = (33, 33, 256);
    let scene = common::plane_scene(D, w, h, spp, PixelSampling::Jittered);
    let (setup, bvh, tables) = setup(&scene);
    let out = common::render_defaults(&ctx, &setup, &bvh, &tables);
    let f = tables.finest().target_hz();
    let k = std::f64::consts::TAU * f / beatnote_sensor::phase::C_M_PER_S;
    let centre_pixel = 16 * 33 + 16;
    for pixel in [centre_pixel, 16 * 33 + 31, 2 * 33 + 2] {
        let z = common::plane_pixel_phasor(&setup, pixel, D, f, 0.0);
        let mean_path = (-z.arg()).rem_euclid(std::f64::consts::TAU) / k;
        let centre = setup.camera.ray_dir_f64(pixel, [0.5, 0.5]);
        let expected = mean_path / 2.0 * -centre.z;
        let got = out.pixels[pixel as usize].depth_m as f64;
        let bias = expected - D;
        assert!(
            bias.abs() > 1e-5,
            "pixel {pixel}: the mean-phasor shift must be resolvable ({bias:e})"
        );
        assert!(
            (got - expected).abs() < 0.02 * bias.abs(),
            "pixel {pixel}: depth {got} vs mean phasor {expected} (bias {bias:e})"
        );
        if pixel == centre_pixel {
            let delta = 2.0 * 30f64.to_radians().tan() / w as f64;
            assert!(
                (bias - D * delta * delta / 12.0).abs() < 0.03 * bias,
                "centre bias {bias:e}"
            );
        }
    }
}

#[test]
fn tiles_and_passes_do_not_change_a_single_bit() {
    let ctx = common::gpu();
    let scene = common::plane_scene(D, 20, 13, 7, PixelSampling::Jittered);
    let (setup, bvh, tables) = setup(&scene);
    let whole = common::render_defaults(&ctx, &setup, &bvh, &tables);
    for (tile, pass) in [(64, 1), (128, 3), (64 * 5, 7)] {
        let opts = RenderOptions {
            tile_pixels: Some(tile),
            samples_per_pass: Some(pass),
            ..Default::default()
        };
        let split = run_stages(&ctx, &setup, &bvh, &tables, &opts, &mut |_| {}).unwrap();
        assert!(split.stats.tiles >= 1);
        for (i, (a, b)) in whole.pixels.iter().zip(&split.pixels).enumerate() {
            assert_eq!(
                bytemuck::bytes_of(a),
                bytemuck::bytes_of(b),
                "pixel {i} differs with tile {tile}, pass {pass}"
            );
        }
    }
}
