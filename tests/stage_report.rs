//! Every render reports the stages that ran and what each cost (SPEC §8): compute
//! passes, GPU time from timestamp queries (lavapipe has them) and the device bytes each
//! stage allocated, checked against sizes computed here from the scene alone.

mod common;

use std::mem::size_of;

use beatnote_gpu::layout::{
    DecodeParams, DecodedPixel, GpuLine, GpuMeasurement, ModulateParams, NoiseParams,
};
use beatnote_gpu::{RenderOptions, RenderResult, StageStats, TransportOutput, run_stages};
use beatnote_scene::{PixelSampling, Scene};
use beatnote_sensor::config::NoiseConfig;
use beatnote_sensor::model::SensorModel;
use beatnote_transport::{TraceState, TransportSetup};

const TILE: u32 = 64;
const COMPUTE: [&str; 4] = ["trace", "modulate", "noise", "decode"];

/// The render (histograms: their memory is checked below), and whether its adapter has
/// GPU timestamps (lavapipe must).
fn render_scene(scene: &Scene, sensor: &SensorModel) -> (RenderResult, bool) {
    render_scene_with(scene, sensor, TransportOutput::Histograms)
}

fn render_scene_with(
    scene: &Scene,
    sensor: &SensorModel,
    transport_output: TransportOutput,
) -> (RenderResult, bool) {
    let ctx = common::gpu();
    assert!(
        ctx.timestamps || !ctx.adapter_info.name.contains("llvmpipe"),
        "lavapipe has timestamp queries: {}",
        ctx.describe()
    );
    let bvh =
        beatnote_bvh::SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
            .unwrap();
    let options = RenderOptions {
        tile_pixels: Some(TILE),
        // One sample per trace dispatch: several timed passes per tile.
        samples_per_pass: Some(1),
        transport_output,
        ..Default::default()
    };
    let out = run_stages(
        &ctx,
        &TransportSetup::new(scene),
        &bvh,
        sensor,
        &options,
        &mut |_| {},
    )
    .unwrap();
    (out, ctx.timestamps)
}

fn stage<'a>(out: &'a RenderResult, name: &str) -> &'a StageStats {
    out.stats
        .stages
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("no {name} stage: {:?}", out.stats.stages))
}

fn noisy(scene: &mut Scene) {
    scene.sensor.photon = Some(common::photon(1e6));
    scene.sensor.noise = Some(NoiseConfig {
        shot: true,
        read_noise_e: 3.0,
        ..Default::default()
    });
}

#[test]
fn every_stage_that_ran_reports_its_passes_gpu_time_and_memory() {
    let (width, height, spp) = (24u32, 8u32, 2u32);
    let mut scene = common::plane_scene(2.0, width, height, spp, PixelSampling::Jittered);
    noisy(&mut scene);
    let sensor = scene.sensor.model().unwrap();
    let (out, timestamps) = render_scene(&scene, &sensor);
    let s = &out.stats;
    let names: Vec<&str> = s.stages.iter().map(|s| s.name).collect();
    assert_eq!(
        names,
        [
            "upload", "compile", "trace", "modulate", "noise", "decode", "readback"
        ]
    );
    let tiles = (width * height).div_ceil(TILE);
    assert_eq!(s.tiles, tiles);
    let measurements = sensor.tables.len() as u32;

    // Compute passes: one trace pass per sample at least (more where the loop budget
    // splits one), one modulation pass (every measurement), one noise pass per
    // measurement, one decode pass.
    assert!(stage(&out, "trace").dispatches >= tiles * spp);
    assert_eq!(stage(&out, "modulate").dispatches, tiles);
    assert_eq!(stage(&out, "noise").dispatches, tiles * measurements);
    assert_eq!(stage(&out, "decode").dispatches, tiles);
    assert_eq!(stage(&out, "upload").dispatches, 0);
    assert_eq!(stage(&out, "readback").dispatches, 0);
    // A new device: each of the four pipelines dispatched once over no pixels, untimed
    // on the device (its time is the driver's compile, not a stage's work).
    assert_eq!(stage(&out, "compile").dispatches, 4);
    assert_eq!(stage(&out, "compile").gpu_seconds, None);

    // GPU time: every compute stage timed (where the adapter has timestamps),
    // positive and finite; the copy-only stages run no compute pass and have none.
    for name in COMPUTE {
        let gpu = stage(&out, name).gpu_seconds;
        assert_eq!(gpu.is_some(), timestamps, "{name}: GPU seconds {gpu:?}");
        assert!(
            gpu.is_none_or(|g| g.is_finite() && g > 0.0),
            "{name}: GPU seconds {gpu:?}"
        );
    }
    assert_eq!(stage(&out, "upload").gpu_seconds, None);
    assert_eq!(stage(&out, "readback").gpu_seconds, None);

    // Device memory, from the scene alone.
    let stride = scene.film.temporal_bins as u64 + 1;
    let tile = TILE as u64;
    let trace = stage(&out, "trace").device_bytes;
    assert_eq!(trace, s.trace_device_bytes);
    let histogram = tile * stride * 8;
    assert_eq!(s.histogram_bytes, histogram);
    assert!(
        trace >= histogram + tile * 16 + tile * size_of::<TraceState>() as u64,
        "trace: {trace} bytes cannot hold the histograms, headers and states"
    );
    let frames_per_pixel = sensor.frames_per_pixel() as u64;
    // Every measurement's lines and coefficients in one table, one uniform.
    let tables: u64 = sensor
        .tables
        .iter()
        .map(|t| (t.line_hz.len() * size_of::<GpuLine>() + t.coeff.len() * 8) as u64)
        .sum();
    assert_eq!(
        stage(&out, "modulate").device_bytes,
        tile * frames_per_pixel * 4 + tables + size_of::<ModulateParams>() as u64,
        "modulate: frames + lines + coefficients + uniform"
    );
    let noise: u64 = sensor
        .noise
        .as_ref()
        .unwrap()
        .iter()
        .map(|m| (size_of::<NoiseParams>() + m.offset_e.len().max(1) * 4) as u64)
        .sum();
    assert_eq!(
        stage(&out, "noise").device_bytes,
        noise,
        "noise: uniforms + offsets"
    );
    let pixels = (width * height) as u64;
    let weights: usize = sensor.tables.iter().map(|t| t.decode_weight.len()).sum();
    assert_eq!(
        stage(&out, "decode").device_bytes,
        pixels * size_of::<DecodedPixel>() as u64
            + (sensor.tables.len() * size_of::<GpuMeasurement>()
                + weights * 8
                + size_of::<DecodeParams>()) as u64,
        "decode: decoded pixels + measurements + weights + uniform"
    );
    assert_eq!(
        stage(&out, "readback").device_bytes,
        pixels * size_of::<DecodedPixel>() as u64
    );
    assert_eq!(stage(&out, "upload").device_bytes, 0);
}

#[test]
fn more_passes_than_the_query_set_holds_are_all_timed() {
    // One pass per sample: more than the 2048 begin/end pairs of one query set, so the
    // set is read back and reused mid-render.
    let spp = 2100;
    let scene = common::plane_scene(2.0, 8, 8, spp, PixelSampling::Jittered);
    let sensor = scene.sensor.model().unwrap();
    let (out, timestamps) = render_scene(&scene, &sensor);
    let trace = stage(&out, "trace");
    assert!(trace.dispatches >= spp, "{trace:?}");
    assert_eq!(trace.gpu_seconds.is_some(), timestamps, "{trace:?}");
    assert!(trace.gpu_seconds.is_none_or(|g| g.is_finite() && g > 0.0));
    let decode = stage(&out, "decode");
    assert_eq!(decode.gpu_seconds.is_some(), timestamps, "{decode:?}");
}

#[test]
fn phasor_output_keeps_no_histogram_and_bills_its_phasors() {
    let scene = common::plane_scene(2.0, 24, 8, 2, PixelSampling::Jittered);
    let sensor = scene.sensor.model().unwrap();
    let (out, _) = render_scene_with(&scene, &sensor, TransportOutput::Phasors);
    let s = &out.stats;
    let lines = sensor.lines() as u64;
    assert_eq!(s.phasor_lines as u64, lines);
    assert_eq!(s.histogram_bytes, 0);
    let tile = TILE as u64;
    assert!(
        s.trace_device_bytes
            >= tile * lines * 16 + tile * 16 + tile * size_of::<TraceState>() as u64,
        "trace: {} bytes cannot hold the phasors, headers and states",
        s.trace_device_bytes
    );
    // And far less than the histograms would take.
    let (hist, _) = render_scene(&scene, &sensor);
    assert!(s.trace_device_bytes < hist.stats.trace_device_bytes);
    assert_eq!(hist.stats.phasor_lines, 0);
}

/// `frames_only` (a scene in motion traces each piece of an exposure this way): the
/// frames of a whole render, noise-free, and no noise, decode or readback stage; asking
/// for it without `keep_frames` is an error that says so.
#[test]
fn frames_only_stops_at_the_frames() {
    let ctx = common::gpu();
    let mut scene = common::plane_scene(2.0, 24, 8, 2, PixelSampling::Jittered);
    noisy(&mut scene);
    let sensor = scene.sensor.model().unwrap();
    let bvh =
        beatnote_bvh::SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
            .unwrap();
    let setup = TransportSetup::new(&scene);
    let run = |frames_only: bool, keep_frames: bool| {
        let options = RenderOptions {
            frames_only,
            keep_frames,
            ..Default::default()
        };
        run_stages(&ctx, &setup, &bvh, &sensor, &options, &mut |_| {})
    };
    let err = run(true, false).unwrap_err().to_string();
    assert!(err.contains("keep_frames"), "{err}");
    let frames = run(true, true).unwrap();
    assert!(frames.pixels.is_empty());
    let names: Vec<&str> = frames.stats.stages.iter().map(|s| s.name).collect();
    for absent in ["noise", "decode", "readback"] {
        assert!(!names.contains(&absent), "{absent} ran: {names:?}");
    }
    // The noise-free frames: those of the same render without its noise.
    scene.sensor.noise = None;
    let clean_sensor = scene.sensor.model().unwrap();
    let whole = run_stages(
        &ctx,
        &setup,
        &bvh,
        &clean_sensor,
        &RenderOptions {
            keep_frames: true,
            ..Default::default()
        },
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(whole.pixels.len(), 24 * 8);
    assert!(frames.frames.unwrap() == whole.frames.unwrap());
}
