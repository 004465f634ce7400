//! Camera rays against per-packet candidate lists (`Traversal::CameraLists`,
//! beatnote_gpu::camera_lists) give the BVH's bits on lavapipe: the same histograms,
//! headers, decoded pixels and ray counts, direct light with shadow rays to other lights,
//! across tilings, shards that start mid-packet, phasor and histogram output, triangles
//! that reach behind the camera and exact ties between coincident triangles; `Auto` uses
//! them where they apply, and forcing them elsewhere is a clear error.

mod common;
mod transport_common;

use beatnote_gpu::{RenderOptions, TransportOutput, Traversal};
use beatnote_scene::{Lens, Scene};
use beatnote_transport::test_scenes;
use transport_common::*;

/// Renders `scene` with the lists and with the BVH under each of `options` and asserts
/// equal bits; returns the lists' mean candidates a packet.
fn assert_lists_match_the_bvh(name: &str, scene: &Scene, options: &[RenderOptions]) -> f64 {
    let ctx = common::gpu();
    let mut mean = 0.0f64;
    for o in options {
        let with = |traversal| RenderOptions {
            traversal,
            ..o.clone()
        };
        let lists = gpu_render(&ctx, scene, with(Traversal::CameraLists));
        let bvh = gpu_render(&ctx, scene, with(Traversal::Bvh));
        let candidates = lists
            .stats
            .camera_lists
            .unwrap_or_else(|| panic!("{name}: the lists were not used"));
        assert!(bvh.stats.camera_lists.is_none(), "{name}: Bvh used lists");
        assert!(
            bits(&lists) == bits(&bvh),
            "{name}, tile {:?}, range {:?}: the lists and the BVH differ",
            o.tile_pixels,
            o.pixel_range
        );
        assert_eq!(lists.stats.rays, bvh.stats.rays, "{name}: rays");
        assert!(
            lists.pixels.iter().any(|p| p.depth_m > 0.0),
            "{name}: nothing decoded"
        );
        mean = mean.max(candidates);
    }
    mean
}

fn tilings(pixels: u32) -> Vec<RenderOptions> {
    let base = RenderOptions {
        samples_per_pass: Some(3),
        ..Default::default()
    };
    vec![
        base.clone(),
        RenderOptions {
            tile_pixels: Some(64),
            ..base.clone()
        },
        RenderOptions {
            tile_pixels: Some(8),
            ..base.clone()
        },
        // A shard that starts and ends mid-packet.
        RenderOptions {
            pixel_range: Some(13..pixels - 5),
            ..base
        },
    ]
}

#[test]
fn the_lists_give_the_bvh_bits_with_shadow_rays_in_every_tiling() {
    // Shadow rays to a second light and a spot, 37×23 px (packets wrap across rows,
    // ghost lanes in the last one).
    let scene = shadowed_scene();
    let mean = assert_lists_match_the_bvh("blocks", &scene, &tilings(37 * 23));
    assert!(mean > 1.0, "{mean}");
}

#[test]
fn the_lists_give_the_bvh_bits_where_triangles_reach_behind_the_camera_and_tie() {
    let scene = test_scenes::room_around_camera(45, 31, 4);
    assert_lists_match_the_bvh("room", &scene, &tilings(45 * 31));
    // The coincident panel decides: swapping which of its two copies comes first in
    // the scene changes the image (the lower triangle order wins the tie), so the tie
    // rule is exercised.
    let mut swapped = scene.clone();
    let n = swapped.geometry.material_index.len();
    let [a, b] = [swapped.materials.len() - 2, swapped.materials.len() - 1].map(|m| m as u32);
    for m in &mut swapped.geometry.material_index[n - 4..] {
        *m = if *m == a { b } else { a };
    }
    let ctx = common::gpu();
    let one = gpu_render(&ctx, &scene, RenderOptions::default());
    let two = gpu_render(&ctx, &swapped, RenderOptions::default());
    assert!(bits(&one) != bits(&two), "the tied panel does not show");
}

#[test]
fn the_lists_give_the_bvh_bits_with_phasors_and_with_histograms() {
    let scene = test_scenes::blocks_plane(24, 16, 8, 2);
    for output in [TransportOutput::Phasors, TransportOutput::Histograms] {
        let ctx = common::gpu();
        let (setup, bvh) = prepare(&scene);
        let sensor = scene.sensor.model().unwrap();
        let run = |traversal| {
            let options = RenderOptions {
                transport_output: output,
                traversal,
                samples_per_pass: Some(3),
                ..Default::default()
            };
            beatnote_gpu::run_stages(&ctx, &setup, &bvh, &sensor, &options, &mut |_| {}).unwrap()
        };
        let (lists, bvh) = (run(Traversal::CameraLists), run(Traversal::Bvh));
        assert!(lists.stats.camera_lists.is_some());
        assert_eq!(
            lists.stats.phasor_lines > 0,
            output == TransportOutput::Phasors
        );
        let px = |r: &beatnote_gpu::RenderResult| bytemuck::cast_slice::<_, u8>(&r.pixels).to_vec();
        assert!(px(&lists) == px(&bvh), "{output:?}: the renders differ");
    }
}

#[test]
fn the_key_scene_gives_the_bvh_bits_with_lists() {
    // Sub-mm grooves seen from 0.25 m, hundreds of triangles.
    let mut scene = common::scene_file("key/key_1ghz.toml");
    scene.camera.spp = 2;
    // At the scene's own resolution (coarser images put more grooves in a packet than a
    // list holds), rows 64..96.
    let width = scene.camera.width_px;
    let options = RenderOptions {
        pixel_range: Some(64 * width..96 * width),
        ..Default::default()
    };
    let mean = assert_lists_match_the_bvh("key", &scene, &[options]);
    assert!(mean > 4.0, "{mean}");
}

#[test]
fn auto_uses_the_lists_in_direct_pinhole_renders_and_forcing_them_elsewhere_is_an_error() {
    let ctx = common::gpu();
    let auto = gpu_render(
        &ctx,
        &test_scenes::blocks_plane(32, 16, 2, 2),
        RenderOptions::default(),
    );
    if std::env::var("BEATNOTE_STRATEGY").is_err() {
        assert!(
            auto.stats.camera_lists.is_some(),
            "Auto did not use the lists"
        );
    }
    let forced = RenderOptions {
        traversal: Traversal::CameraLists,
        ..Default::default()
    };
    let try_render = |scene: &Scene, options: &RenderOptions| {
        let (setup, bvh) = prepare(scene);
        let sensor = scene.sensor.model().unwrap();
        beatnote_gpu::run_stages(&ctx, &setup, &bvh, &sensor, options, &mut |_| {})
            .err()
            .map(|e| e.to_string())
    };
    // Path tracing: lanes are at different bounces, no packet of camera rays.
    let cornell = test_scenes::cornell_box(16, 16, 2, 3);
    let err = try_render(&cornell, &forced).expect("path tracing refused");
    assert!(
        err.contains("direct light") && err.contains("Traversal::Auto"),
        "{err}"
    );
    // A thin lens: rays do not start at one point.
    let mut lens = test_scenes::blocks_plane(16, 16, 2, 2);
    lens.camera.lens = Lens::ThinLens {
        aperture_diameter_m: 0.01,
        focus_distance_m: 2.0,
    };
    let err = try_render(&lens, &forced).expect("thin lens refused");
    assert!(err.contains("pinhole"), "{err}");
    // Tiles that do not start on a packet.
    let odd = RenderOptions {
        tile_pixels: Some(37),
        ..forced.clone()
    };
    let err =
        try_render(&test_scenes::blocks_plane(16, 16, 2, 2), &odd).expect("odd tiles refused");
    assert!(err.contains("multiple of 8"), "{err}");
}
