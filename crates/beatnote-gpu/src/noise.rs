//! The noise stage (shaders/noise.wgsl): exists only when the scene asks for noise —
//! no pipeline, no buffer and no dispatch otherwise (SPEC §8). Each effect is an
//! `override` constant, so the compiled shader holds only the effects asked for.

use beatnote_sensor::model::SensorModel;
use beatnote_sensor::noise::NoiseModel;

use crate::layout::{NoiseParams, device_bytes};
use crate::passes::{
    ValidationScope, bind, buffer_bytes, compile_on_first_use, dispatch_timed,
    pipeline_with_constants, read_back, scratch, storage, uniform, wait,
};
use crate::timing::PassTimer;
use crate::{GpuContext, GpuError, shaders};

/// Frame value of a saturated frame: `SATURATED_FRAME` in shaders/shared/pixel.wgsl
/// (checked by the `layout` tests).
pub const SATURATED_FRAME: f32 = -3.0e38;

pub(crate) struct NoiseStage {
    pipeline: wgpu::ComputePipeline,
    /// Per measurement: its uniform, its bind group and its parameters.
    passes: Vec<(wgpu::Buffer, wgpu::BindGroup, NoiseParams)>,
    /// Bytes of the buffers this stage allocated (uniforms, offsets; the frames it
    /// changes in place belong to the modulation stage).
    pub bytes: u64,
}

/// The override constants that specialise the shader to the scene's effects.
pub fn constants(model: &NoiseModel) -> Vec<(&'static str, f64)> {
    vec![
        ("SHOT", model.shot as u8 as f64),
        ("READ_NOISE", (model.read_noise_e > 0.0) as u8 as f64),
        ("FULL_WELL", model.full_well_e.is_some() as u8 as f64),
        ("ADC", model.adc.is_some() as u8 as f64),
    ]
}

impl NoiseStage {
    /// None when the sensor has no noise: the stage is skipped entirely.
    pub fn new(
        ctx: &GpuContext,
        sensor: &SensorModel,
        seed: [u32; 2],
        frames: &wgpu::Buffer,
    ) -> Result<Option<Self>, GpuError> {
        let Some(models) = &sensor.noise else {
            return Ok(None);
        };
        // Effects are scene-wide: every measurement shares one specialised pipeline.
        let pipeline = pipeline_with_constants(ctx, &shaders::NOISE, &constants(&models[0]))?;
        let frames_per_pixel = sensor.frames_per_pixel() as u32;
        let mut frame_offset = 0;
        let mut passes = Vec::new();
        let mut bytes = 0;
        for (table, model) in sensor.tables.iter().zip(models) {
            let params = NoiseParams {
                tile_start: 0,
                tile_pixels: 0,
                frames: table.frames as u32,
                frame_offset,
                frames_per_pixel,
                adc_bits: model.adc.map_or(0, |(bits, _)| bits),
                seed,
                electrons_per_unit: model.electrons_per_unit as f32,
                read_noise_e: model.read_noise_e as f32,
                gain_e_per_dn: model.adc.map_or(1.0, |(_, g)| g as f32),
                full_well_e: model.full_well_e.unwrap_or(f64::MAX) as f32,
            };
            let offsets: Vec<f32> = model.offset_e.iter().map(|&e| e as f32).collect();
            let u = uniform(ctx, "noise_params", &params);
            let offsets = storage(ctx, "noise_offsets", &offsets, 1);
            let group = bind(ctx, &pipeline, &[&u, &offsets, frames]);
            bytes += buffer_bytes(&[&u, &offsets]);
            passes.push((u, group, params));
            frame_offset += table.frames as u32;
        }
        Ok(Some(Self {
            pipeline,
            passes,
            bytes,
        }))
    }

    /// Compiles the noise pipeline on the driver if it has never run
    /// ([`compile_on_first_use`]: the stage's uniforms still say 0 pixels here).
    pub fn compile_on_first_use(&self, ctx: &GpuContext) -> Result<bool, GpuError> {
        match self.passes.first() {
            Some((_, group, _)) => compile_on_first_use(ctx, &self.pipeline, group),
            None => Ok(false),
        }
    }

    /// Compute passes per tile: one per measurement.
    pub fn dispatches(&self) -> u32 {
        self.passes.len() as u32
    }

    /// Adds noise to the frames of pixels tile_start .. tile_start + count.
    pub fn run_tile(
        &self,
        ctx: &GpuContext,
        tile_start: u32,
        count: u32,
        timer: &mut PassTimer,
    ) -> Result<(), GpuError> {
        for (u, group, params) in &self.passes {
            let p = NoiseParams {
                tile_start,
                tile_pixels: count,
                ..*params
            };
            ctx.queue.write_buffer(u, 0, bytemuck::bytes_of(&p));
            let writes = timer.writes(ctx, "noise")?;
            dispatch_timed(ctx, &self.pipeline, group, count, writes);
        }
        Ok(())
    }
}

/// Runs the noise stage alone over `frames` ([pixel][frame], absolute pixels
/// `first_pixel ..` in order), `tile_pixels` pixels at a time through one frames
/// buffer as a render's tiles go; the frames after noise (unchanged without noise).
/// What tests/noise_twin.rs compares with `beatnote_sensor::noise::noisy_frame`.
pub fn noisy_frames(
    ctx: &GpuContext,
    sensor: &SensorModel,
    seed: [u32; 2],
    first_pixel: u32,
    tile_pixels: u32,
    frames: &[f32],
) -> Result<Vec<f32>, GpuError> {
    let per_pixel = sensor.frames_per_pixel();
    if per_pixel == 0 || !frames.len().is_multiple_of(per_pixel) || tile_pixels == 0 {
        return Err(GpuError::InvalidOptions(format!(
            "{} frame values in tiles of {tile_pixels} pixels of {per_pixel} frames",
            frames.len()
        )));
    }
    let scope = ValidationScope::push(ctx);
    let tile_values = tile_pixels as usize * per_pixel;
    let buffer = scratch(ctx, "frames", device_bytes::<f32>(tile_values as u64));
    let stage = NoiseStage::new(ctx, sensor, seed, &buffer)?;
    let mut out = Vec::with_capacity(frames.len());
    for (i, tile) in frames.chunks(tile_values).enumerate() {
        let Some(stage) = &stage else {
            out.extend_from_slice(tile);
            continue;
        };
        let count = (tile.len() / per_pixel) as u32;
        ctx.queue
            .write_buffer(&buffer, 0, bytemuck::cast_slice(tile));
        let tile_start = first_pixel + i as u32 * tile_pixels;
        stage.run_tile(ctx, tile_start, count, &mut PassTimer::off())?;
        wait(ctx)?;
        out.extend(read_back::<f32>(
            ctx,
            &buffer,
            0,
            device_bytes::<f32>(tile.len() as u64),
        )?);
    }
    scope.pop()?;
    Ok(out)
}
