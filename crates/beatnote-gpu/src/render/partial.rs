//! The partial pipelines: modulation and decode over given histograms, or noise and
//! decode over given frames (tests against the CPU twins; a scene in motion decoding
//! the frames it summed over several traces).

use beatnote_sensor::model::SensorModel;
use beatnote_transport::reference::Transient;
use beatnote_transport::{PixelHeader, TransportSetup};

use super::stages::{DecodeStage, check_modulate_loop, modulate_pipeline, modulation_tables};
use crate::layout::*;
use crate::noise::NoiseStage;
use crate::passes::*;
use crate::timing::PassTimer;
use crate::trace::bin_ranges_of;
use crate::{GpuContext, GpuError};

/// Runs only the modulation and decode stages over given histograms (tests: exact
/// phases at 100 GHz, mixed pixels, the GPU against the f64 reference).
pub fn modulate_and_decode(
    ctx: &GpuContext,
    setup: &TransportSetup,
    transient: &Transient,
    sensor: &SensorModel,
) -> Result<(Vec<DecodedPixel>, Vec<f32>), GpuError> {
    noise_then_decode(ctx, setup, sensor, transient.first_pixel, |modulate| {
        let count = transient.headers.len() as u32;
        let frames_per_pixel = sensor.frames_per_pixel() as u32;
        let histogram = storage(ctx, "histogram", &transient.histogram, 1);
        let headers = storage(ctx, "headers", &transient.headers, 1);
        let frame_bytes = device_bytes::<f32>(count as u64 * frames_per_pixel as u64);
        let frames = scratch(ctx, "frames", frame_bytes);
        check_modulate_loop(ctx, sensor, transient.bins)?;
        let modulation = modulation_tables(ctx, sensor, transient.bin_width_m);
        let p = ModulateParams {
            tile_pixels: count,
            bins: transient.bins,
            lines: modulation.line_count,
            frames_per_pixel,
        };
        let ranges = storage(ctx, "bin_ranges", &bin_ranges_of(transient), 1);
        let no_phasors = scratch(ctx, "phasors", crate::trace::PHASOR_BYTES);
        let (_uniform, g) = modulation.bind(
            ctx,
            modulate,
            &p,
            &histogram,
            &headers,
            &frames,
            &ranges,
            &no_phasors,
        );
        dispatch(ctx, modulate, &g, count);
        Ok((headers, frames, count))
    })
}

/// Runs only the noise and decode stages over given frames ([pixel][frame], pixels
/// `first_pixel ..` in order) with the tracer's `headers` of those pixels: a scene in
/// motion sums its frames over several traces, then decodes them once.
pub fn decode_frames(
    ctx: &GpuContext,
    setup: &TransportSetup,
    sensor: &SensorModel,
    headers: &[PixelHeader],
    first_pixel: u32,
    frames: &[f32],
) -> Result<(Vec<DecodedPixel>, Vec<f32>), GpuError> {
    noise_then_decode(ctx, setup, sensor, first_pixel, |_| {
        let count = headers.len() as u32;
        let per_pixel = sensor.frames_per_pixel();
        if frames.len() != headers.len() * per_pixel {
            return Err(GpuError::InvalidOptions(format!(
                "{} frame values for {count} pixels of {per_pixel} frames",
                frames.len()
            )));
        }
        let headers = storage(ctx, "headers", headers, 1);
        let frames = storage(ctx, "frames", frames, 1);
        Ok((headers, frames, count))
    })
}

/// What the partial pipelines share, in one validation scope: the modulation pipeline;
/// `frames_of`, which puts `count` pixels' tracer headers and frames on the device
/// (running whatever stage makes the frames) and returns (headers, frames, count); then
/// the noise stage (if the sensor asks for it) and the decode over those frames, the
/// first being absolute pixel `first_pixel`. Returns the decoded pixels and the frames
/// as the decode read them.
fn noise_then_decode(
    ctx: &GpuContext,
    setup: &TransportSetup,
    sensor: &SensorModel,
    first_pixel: u32,
    frames_of: impl FnOnce(
        &wgpu::ComputePipeline,
    ) -> Result<(wgpu::Buffer, wgpu::Buffer, u32), GpuError>,
) -> Result<(Vec<DecodedPixel>, Vec<f32>), GpuError> {
    let scope = ValidationScope::push(ctx);
    let modulate = modulate_pipeline(ctx, sensor, false)?;
    let (headers, frames, count) = frames_of(&modulate)?;
    let frames_per_pixel = sensor.frames_per_pixel() as u32;
    if let Some(noise) = NoiseStage::new(ctx, sensor, setup.seed, &frames)? {
        noise.run_tile(ctx, first_pixel, count, &mut PassTimer::off())?;
    }
    let decode = DecodeStage::new(ctx, setup, sensor, &frames, &headers, first_pixel + count)?;
    decode.run(ctx, first_pixel, count, &mut PassTimer::off())?;
    let px = std::mem::size_of::<DecodedPixel>() as u64;
    let out = read_back(
        ctx,
        &decode.decoded,
        first_pixel as u64 * px,
        count as u64 * px,
    )?;
    let f = read_back(
        ctx,
        &frames,
        0,
        device_bytes::<f32>(count as u64 * frames_per_pixel as u64),
    )?;
    scope.pop()?;
    Ok((out, f))
}
