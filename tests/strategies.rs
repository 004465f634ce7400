//! The two trace strategies (`Strategy::CpuAdapter`: packets, uniform-buffer or texture
//! BVH2 records, baked enclosures; `Strategy::Gpu`: one ray per invocation through the
//! compressed wide BVH in storage buffers) give the same bits on lavapipe: the same
//! histograms, headers, decoded pixels and ray counts, direct and path-traced, with
//! phasor output, whatever the tiling; and the wide traversal picks the CPU twin's
//! triangle, ties included (tests/transport_packets.rs, tests/gpu_traversal.rs).

mod common;
mod transport_common;

use beatnote_gpu::{RenderOptions, Strategy, TransportOutput, Traversal};
use beatnote_scene::Scene;
use beatnote_transport::test_scenes;
use transport_common::*;

fn with(strategy: Strategy, options: &RenderOptions) -> RenderOptions {
    RenderOptions {
        strategy,
        ..options.clone()
    }
}

/// Renders `scene` with both strategies under each of `options` and asserts equal
/// bits; returns how the CPU-adapter render traced (baked triangles).
fn assert_strategies_agree(name: &str, scene: &Scene, options: &[RenderOptions]) -> u32 {
    let ctx = common::gpu();
    let mut baked = 0;
    for o in options {
        let cpu = gpu_render(&ctx, scene, with(Strategy::CpuAdapter, o));
        let gpu = gpu_render(&ctx, scene, with(Strategy::Gpu, o));
        assert_eq!(cpu.stats.strategy, Strategy::CpuAdapter);
        assert_eq!(gpu.stats.strategy, Strategy::Gpu);
        assert_eq!(
            gpu.stats.baked_triangles, 0,
            "{name}: the GPU strategy bakes nothing"
        );
        assert!(
            bits(&cpu) == bits(&gpu),
            "{name}, tile {:?}: the strategies differ",
            o.tile_pixels
        );
        assert_eq!(cpu.stats.rays, gpu.stats.rays, "{name}: rays");
        assert!(
            cpu.pixels.iter().any(|p| p.depth_m > 0.0),
            "{name}: nothing decoded"
        );
        baked = baked.max(cpu.stats.baked_triangles);
    }
    baked
}

fn tilings() -> Vec<RenderOptions> {
    [None, Some(37), Some(100)]
        .into_iter()
        .map(|tile| RenderOptions {
            tile_pixels: tile,
            samples_per_pass: Some(3),
            ..Default::default()
        })
        .collect()
}

#[test]
fn a_direct_render_gives_the_same_bits_with_either_strategy() {
    // Shadow rays to a second light and a spot, 37×23 px (ghost lanes).
    let scene = shadowed_scene();
    assert_strategies_agree("blocks", &scene, &tilings());
}

#[test]
fn a_path_traced_box_gives_the_same_bits_with_either_strategy_baked_or_not() {
    // Mirror, GGX, an area light, a spot, a thin lens, roulette.
    let mut scene = every_path_box_with_spot(19, 13, 4, 4);
    scene.integrator.rr_start_bounce = 2;
    let baked = assert_strategies_agree("box", &scene, &tilings());
    assert!(baked > 0, "the CPU-adapter strategy bakes this enclosure");
    // And against the CPU-adapter strategy's BVH.
    let bvh = RenderOptions {
        traversal: Traversal::Bvh,
        ..Default::default()
    };
    assert_eq!(assert_strategies_agree("box, BVH", &scene, &[bvh]), 0);
}

#[test]
fn the_key_scene_gives_the_same_bits_with_either_strategy() {
    // Sub-mm grooves seen from 0.25 m, hundreds of triangles.
    let mut scene = common::scene_file("key/key_1ghz.toml");
    beatnote_tools::render::set_resolution(&mut scene, 48, 32);
    scene.camera.spp = 4;
    assert!(
        scene.geometry.triangles.len() > 300,
        "{}",
        scene.geometry.triangles.len()
    );
    assert_strategies_agree("key", &scene, &[RenderOptions::default()]);
}

#[test]
fn phasor_output_gives_the_same_bits_with_either_strategy() {
    let scene = test_scenes::blocks_plane(24, 16, 8, 2);
    let options = RenderOptions {
        transport_output: TransportOutput::Phasors,
        samples_per_pass: Some(3),
        ..Default::default()
    };
    let ctx = common::gpu();
    let (setup, bvh) = prepare(&scene);
    let sensor = scene.sensor.model().unwrap();
    let run = |s| {
        beatnote_gpu::run_stages(&ctx, &setup, &bvh, &sensor, &with(s, &options), &mut |_| {})
            .unwrap()
    };
    let (cpu, gpu) = (run(Strategy::CpuAdapter), run(Strategy::Gpu));
    assert!(gpu.stats.phasor_lines > 0);
    let px = |r: &beatnote_gpu::RenderResult| bytemuck::cast_slice::<_, u8>(&r.pixels).to_vec();
    assert!(px(&cpu) == px(&gpu), "phasor renders differ");
}

#[test]
fn auto_picks_the_cpu_adapter_strategy_on_lavapipe_and_baked_needs_it() {
    let ctx = common::gpu();
    // Unless the environment forces one (BEATNOTE_STRATEGY: CI runs the suite that way).
    if std::env::var("BEATNOTE_STRATEGY").is_err() {
        assert_eq!(Strategy::Auto.resolve(&ctx).unwrap(), Strategy::CpuAdapter);
    }
    assert_eq!(Strategy::parse("gpu").unwrap(), Strategy::Gpu);
    assert_eq!(
        Strategy::parse("CPU-Adapter").unwrap(),
        Strategy::CpuAdapter
    );
    let err = Strategy::parse("fast").unwrap_err();
    assert!(err.contains("auto, cpu-adapter or gpu"), "{err}");
    let scene = test_scenes::blocks_plane(8, 8, 1, 2);
    let options = RenderOptions {
        strategy: Strategy::Gpu,
        traversal: Traversal::Baked,
        ..Default::default()
    };
    let err = common::render_with(&scene, &options)
        .unwrap_err()
        .to_string();
    assert!(err.contains("CPU-adapter strategy"), "{err}");
}

#[test]
fn a_ray_straight_down_a_large_flat_mesh_stays_within_the_loop_budget() {
    // 8×8 px: the centre pixel-corner probe runs parallel to x and y. Taking the slabs of
    // those axes to hold it everywhere made it enter every box of the 20k-triangle grid
    // (past llvmpipe's loop budget: a "render too large" error, in both strategies).
    let mut scene = test_scenes::blocks_plane(8, 8, 1, 20_000);
    scene.film.temporal_bins = 2048;
    assert_strategies_agree("flat mesh", &scene, &[RenderOptions::default()]);
}

#[test]
fn the_gpu_strategy_keeps_its_wide_bvh_for_the_same_triangles_only() {
    let ctx = common::gpu();
    let options = RenderOptions {
        strategy: Strategy::Gpu,
        ..Default::default()
    };
    let a = test_scenes::blocks_plane(16, 12, 2, 2);
    // The blocks (the last 8 × 12 triangles) raised 1 cm: other triangles, so another
    // wide BVH.
    let mut b = a.clone();
    let blocks = b.geometry.triangles.len() - 96;
    for t in &mut b.geometry.triangles[blocks..] {
        for v in t {
            v.z += 0.01;
        }
    }
    let first = gpu_render(&ctx, &a, options.clone());
    let again = gpu_render(&ctx, &a, options.clone());
    let other = gpu_render(&ctx, &b, options.clone());
    let back = gpu_render(&ctx, &a, options.clone());
    let reused = [&first, &again, &other, &back].map(|r| r.stats.wide_bvh_reused);
    assert_eq!(reused, [false, true, false, false]);
    assert!(
        bits(&first) == bits(&again),
        "the kept wide BVH renders other bits"
    );
    assert!(
        bits(&first) == bits(&back),
        "a rebuilt wide BVH renders other bits"
    );
    // The moved corner is seen: the other scene was not served the kept BVH.
    assert!(
        bits(&first) != bits(&other),
        "the moved triangle was not traced"
    );
    // And the CPU-adapter strategy never builds one (forced: `Auto` is the GPU strategy
    // on a GPU or under BEATNOTE_STRATEGY=gpu).
    let cpu = gpu_render(
        &ctx,
        &a,
        RenderOptions {
            strategy: Strategy::CpuAdapter,
            ..Default::default()
        },
    );
    assert_eq!(cpu.stats.strategy, Strategy::CpuAdapter);
    assert!(!cpu.stats.wide_bvh_reused);
}
