//! The noise stage (shaders/noise.wgsl): exists only when the scene asks for noise —
//! no pipeline, no buffer and no dispatch otherwise (SPEC §8). Each effect is an
//! `override` constant, so the compiled shader holds only the effects asked for.

use beatnote_sensor::frames::SensorModel;
use beatnote_sensor::noise::NoiseModel;

use crate::kernels::{
    bind, buffer_bytes, dispatch_timed, pipeline_with_constants, storage, uniform,
};
use crate::layout::NoiseParams;
use crate::timing::PassTimer;
use crate::{GpuContext, GpuError, shaders};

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
