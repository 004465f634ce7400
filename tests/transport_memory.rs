//! Histograms at any size: tiles keep the device memory bounded (under lavapipe's
//! 128 MiB storage binding) whatever resolution × bins, and a histogram too long for
//! even one workgroup of pixels is refused with the fix.

mod common;
mod transport_common;

use beatnote_bvh::SceneBvh;
use beatnote_gpu::{GpuError, RenderOptions, TransportOutput, run_stages};
use beatnote_transport::{TransportSetup, test_scenes};
use transport_common::*;

#[test]
fn long_histograms_are_tiled_under_the_binding_limit() {
    let ctx = common::gpu();
    let mut scene = test_scenes::blocks_plane(96, 64, 1, 2);
    scene.film.temporal_bins = 8192;
    let out = gpu_render(&ctx, &scene, RenderOptions::default());
    let s = &out.stats;
    eprintln!(
        "{} tiles of {} px, {} MiB of histogram, {} MiB of trace buffers",
        s.tiles,
        s.tile_pixels,
        s.histogram_bytes >> 20,
        s.trace_device_bytes >> 20
    );
    assert!(s.tiles > 1);
    assert!(s.histogram_bytes <= ctx.max_binding_bytes().min(128 << 20));
    assert!(s.trace_device_bytes < 128 << 20);
    // Streaming did not lose a pixel: every one has its return.
    let tr = out.transient.as_ref().unwrap();
    assert!((0..tr.headers.len()).all(|p| moments(tr, p).0 > 0.0));
}

#[test]
fn a_histogram_longer_than_the_binding_is_refused() {
    let ctx = common::gpu();
    let mut scene = test_scenes::blocks_plane(8, 8, 1, 2);
    scene.film.temporal_bins = 1 << 22;
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
    let setup = TransportSetup::new(&scene);
    let sensor = scene.sensor.model().unwrap();
    let options = RenderOptions {
        transport_output: TransportOutput::Histograms,
        ..Default::default()
    };
    match run_stages(&ctx, &setup, &bvh, &sensor, &options, &mut |_| {}) {
        Err(GpuError::TooLarge(msg)) => assert!(msg.contains("temporal_bins"), "{msg}"),
        other => panic!("expected TooLarge, got {:?}", other.map(|r| r.stats.tiles)),
    }
    // Without a histogram (the phasors the cost model picks here) the bins cost nothing.
    let out = common::render_defaults(&ctx, &setup, &bvh, &sensor);
    assert!(out.stats.phasor_lines > 0);
    assert!(out.pixels.iter().all(|p| p.depth_m.is_finite()));
}
