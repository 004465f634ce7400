//! Counter-based randomness keyed by (seed, pixel, sample, bounce): a global-illumination
//! render does not change a bit with the tile size, the samples per pass or where the
//! device splits a pass; the same seed gives the same histograms, another seed others.
//! Nor with how rays find their hits: the BVH or every triangle baked into the shader.

mod common;
mod transport_common;

use beatnote_gpu::{RenderOptions, Traversal};
use beatnote_scene::Scene;
use transport_common::*;

/// Every code path of the path tracer, with roulette and 700 bins.
fn gi_scene() -> Scene {
    let mut s = every_path_box(12, 10, 7, 4);
    s.integrator.rr_start_bounce = 2;
    s.film.temporal_bins = 700;
    s
}

#[test]
fn gi_render_is_independent_of_tiling_and_batching() {
    let ctx = common::gpu();
    let scene = gi_scene();
    let whole = gpu_render(&ctx, &scene, RenderOptions::default());
    let reference = bits(&whole);
    for (tile, pass) in [(64, 1), (64 * 3, 2), (128, 5)] {
        let split = gpu_render(
            &ctx,
            &scene,
            RenderOptions {
                tile_pixels: Some(tile),
                samples_per_pass: Some(pass),
                ..Default::default()
            },
        );
        assert!(split.stats.tiles > 1 || tile >= 120);
        assert!(
            bits(&split) == reference,
            "tile {tile}, pass {pass} changed the output"
        );
        assert_eq!(split.steady, whole.steady);
    }
}

#[test]
fn same_seed_same_bits_other_seed_other_paths() {
    let ctx = common::gpu();
    let mut scene = gi_scene();
    let a = bits(&gpu_render(&ctx, &scene, RenderOptions::default()));
    let b = bits(&gpu_render(&ctx, &scene, RenderOptions::default()));
    assert!(a == b, "the same seed must reproduce the render exactly");
    scene.seed = 2;
    let c = bits(&gpu_render(&ctx, &scene, RenderOptions::default()));
    assert!(a.0 != c.0, "another seed must draw other paths");
}

/// The shader splits a pass itself where an invocation's loop budget runs out (lavapipe
/// silently ends the loops of a SIMD batch after 65535 iterations a dispatch; see
/// beatnote_gpu::trace::iteration_budget). A render long enough to be split that way,
/// packets and one ray a lane, must give the bits of one traced in short passes, which
/// never reach the budget: a budget too large for the driver's limit cuts paths short.
#[test]
fn passes_split_by_the_loop_budget_change_nothing() {
    let base = common::gpu();
    let mut scene = every_path_box(8, 8, 2048, 4);
    scene.integrator.rr_start_bounce = 3;
    for ctx in [
        base.with_lanes(base.lanes),
        base.with_lanes(beatnote_gpu::shaders::Lanes::Single),
    ] {
        // The BVH's loops count most; baked triangles count only the path's steps.
        for traversal in [Traversal::Bvh, Traversal::Auto] {
            let long = gpu_render(
                &ctx,
                &scene,
                RenderOptions {
                    traversal,
                    ..Default::default()
                },
            );
            let trace = |r: &beatnote_gpu::RenderResult| {
                r.stats
                    .stages
                    .iter()
                    .find(|s| s.name == "trace")
                    .unwrap()
                    .dispatches
            };
            assert!(
                trace(&long) >= 2,
                "{:?} {traversal:?}: one dispatch traced every sample; the test needs the budget to split it",
                ctx.lanes
            );
            let short = gpu_render(
                &ctx,
                &scene,
                RenderOptions {
                    samples_per_pass: Some(16),
                    traversal,
                    ..Default::default()
                },
            );
            assert_eq!(trace(&short), 2048 / 16);
            assert!(
                bits(&long) == bits(&short),
                "{:?} {traversal:?}: passes split by the loop budget changed the output",
                ctx.lanes
            );
        }
    }
}

/// Path tracing in a small enclosure tests every triangle, baked into the shader
/// (Traversal::Auto); the BVH gives the same bits, with one ray a lane as with packets.
/// The baked shadow test leaves out the hull faces with every light on their side and the
/// faces of closed convex solids turned away from every light (hull_faces.rs): in the
/// point-lit Cornell box, the walls, the blocks' feet and their faces turned away; a light
/// beside the box, outside the right wall and in front of the opening, lights the box
/// partly through the opening, and that wall must stay in the test.
/// Direct light (coherent camera rays) and a scene whose BVH culls well keep the BVH.
#[test]
fn baked_triangles_and_the_bvh_give_the_same_bits() {
    let base = common::gpu();
    let point_lit = {
        let mut s = beatnote_transport::test_scenes::cornell_box(12, 10, 7, 4);
        s.film.temporal_bins = 700;
        s
    };
    let beside = {
        let mut s = point_lit.clone();
        s.lights[0] = beatnote_scene::Light::Point {
            position_m: glam::DVec3::new(1.5, 0.3, -2.2),
            power_w: 1.0,
        };
        s
    };
    for (what, scene, shadow_free) in [
        ("the Cornell box with an area light", gi_scene(), None),
        ("the point-lit Cornell box", point_lit, Some(24)),
        ("the Cornell box lit from beside", beside, Some(20)),
    ] {
        for ctx in [
            base.with_lanes(base.lanes),
            base.with_lanes(beatnote_gpu::shaders::Lanes::Single),
        ] {
            let baked = gpu_render(&ctx, &scene, RenderOptions::default());
            assert_eq!(
                baked.stats.baked_triangles as usize,
                scene.geometry.triangles.len(),
                "{what} bakes"
            );
            if let Some(n) = shadow_free {
                assert_eq!(baked.stats.shadow_free_triangles, n, "{what}");
            }
            assert!(
                bits(&baked).0.iter().any(|&b| b != 0),
                "{what}: nothing lit, the comparison would test nothing"
            );
            let bvh = gpu_render(
                &ctx,
                &scene,
                RenderOptions {
                    traversal: Traversal::Bvh,
                    ..Default::default()
                },
            );
            assert_eq!(bvh.stats.baked_triangles, 0);
            assert_eq!(baked.stats.rays, bvh.stats.rays);
            assert!(
                bits(&baked) == bits(&bvh),
                "{what}, {:?}: baked triangles and the BVH gave different bits",
                ctx.lanes
            );
        }
    }
    let direct = beatnote_transport::test_scenes::cornell_box(8, 8, 1, 1);
    let open = {
        let mut s = beatnote_transport::test_scenes::blocks_plane(8, 8, 1, 2);
        s.integrator.max_bounces = 4;
        s
    };
    for (what, s) in [("direct light", direct), ("the blocks plane", open.clone())] {
        let out = gpu_render(&base, &s, RenderOptions::default());
        assert_eq!(out.stats.baked_triangles, 0, "{what} keeps the BVH");
    }
    // Forcing it past the limit is an error that says what to do.
    let (setup, bvh) = prepare(&open);
    let err = beatnote_gpu::run_stages(
        &base,
        &setup,
        &bvh,
        &open.sensor.model().unwrap(),
        &RenderOptions {
            traversal: Traversal::Baked,
            ..Default::default()
        },
        &mut |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("98 triangles") && err.contains("Traversal::Auto"),
        "{err}"
    );
}

/// Every stage reaches the driver with its constants applied and the branches they rule
/// out removed (beatnote_gpu::specialize). Handed the whole module and the constants
/// instead, the driver must give the same bits: histograms, headers, frames and decoded
/// pixels; with histograms and with phasor lines, baked triangles and the BVH, packets
/// and one ray a lane, spot and area lights, noise on.
#[test]
fn specialised_stages_give_the_same_bits() {
    use beatnote_gpu::{Strategy, TransportOutput, run_stages};
    use beatnote_sensor::config::NoiseConfig;
    let base = common::gpu();
    let whole = base.unspecialised();
    let noisy = {
        let mut s = beatnote_transport::test_scenes::blocks_plane(16, 16, 4, 2);
        s.sensor.photon = Some(common::photon(1e6));
        s.sensor.noise = Some(NoiseConfig {
            shot: true,
            read_noise_e: 2.0,
            ..Default::default()
        });
        s
    };
    let cornell = beatnote_transport::test_scenes::cornell_box(8, 8, 4, 4);
    let cases = [
        (
            "every path, baked",
            gi_scene(),
            Strategy::CpuAdapter,
            Traversal::Auto,
        ),
        (
            "the point-lit Cornell box, baked",
            cornell,
            Strategy::CpuAdapter,
            Traversal::Auto,
        ),
        (
            "a spot light, one ray a lane",
            every_path_box_with_spot(8, 8, 4, 3),
            Strategy::Gpu,
            Traversal::Auto,
        ),
        (
            "blocks on a plane, noisy, camera lists",
            noisy,
            Strategy::CpuAdapter,
            Traversal::Auto,
        ),
    ];
    let run = |ctx: &beatnote_gpu::GpuContext, scene: &Scene, options: &RenderOptions| {
        let (setup, bvh) = prepare(scene);
        let sensor = scene.sensor.model().unwrap();
        let out = run_stages(ctx, &setup, &bvh, &sensor, options, &mut |_| {}).unwrap();
        let transient = out.transient.as_ref().map(|t| {
            let mut b: Vec<u8> = bytemuck::cast_slice(&t.histogram).to_vec();
            b.extend_from_slice(bytemuck::cast_slice(&t.headers));
            b
        });
        (
            transient,
            bytemuck::cast_slice::<_, u8>(out.frames.as_ref().unwrap()).to_vec(),
            bytemuck::cast_slice::<_, u8>(out.headers.as_ref().unwrap()).to_vec(),
            bytemuck::cast_slice::<_, u8>(&out.pixels).to_vec(),
            (out.stats.phasor_lines > 0, out.stats.strategy),
        )
    };
    for (what, scene, strategy, traversal) in &cases {
        let (strategy, traversal) = (*strategy, *traversal);
        let output = if what.contains("noisy") {
            TransportOutput::Phasors
        } else {
            TransportOutput::Histograms
        };
        let options = RenderOptions {
            keep_transient: output == TransportOutput::Histograms,
            keep_frames: true,
            keep_headers: true,
            strategy,
            traversal,
            transport_output: output,
            ..Default::default()
        };
        let specialised = run(&base, scene, &options);
        assert_eq!(
            specialised.4,
            (output == TransportOutput::Phasors, strategy),
            "{what}: {output:?} or {strategy:?} did not run"
        );
        let unspecialised = run(&whole, scene, &options);
        assert!(
            specialised == unspecialised,
            "{what} ({strategy:?}, {traversal:?}, {output:?}): specialised stages changed the output"
        );
    }
}
