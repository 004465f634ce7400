//! The modulation and decode stages' pipelines and their device tables (spectral
//! lines and coefficients, measurement descriptors and weights): built alike by the
//! whole render and by the partial pipelines.

use beatnote_sensor::model::SensorModel;
use beatnote_sensor::phase::PhaseKey;
use beatnote_transport::TransportSetup;

use crate::layout::*;
use crate::passes::*;
use crate::timing::PassTimer;
use crate::{GpuContext, GpuError, shaders};

/// Most lines the modulation stage accumulates in one pass over a histogram: the
/// `LINE_GROUP` slots shaders/modulate.wgsl writes out (`LINE_GROUP > 3u` is its last).
const MAX_LINE_GROUP: usize = 4;

/// Lines per pass over the histogram for `sensor`: all of them (every measurement's), up
/// to MAX_LINE_GROUP (more would spend registers on slots few sensors fill).
fn line_group(sensor: &SensorModel) -> u32 {
    sensor.lines().clamp(1, MAX_LINE_GROUP) as u32
}

/// The modulation stage's pipeline for `sensor`; `from_phasors`: it reads the tracer's
/// phasors, not histograms.
pub(super) fn modulate_pipeline(
    ctx: &GpuContext,
    sensor: &SensorModel,
    from_phasors: bool,
) -> Result<wgpu::ComputePipeline, GpuError> {
    pipeline_with_constants(
        ctx,
        &shaders::MODULATE,
        &[
            ("LINE_GROUP", line_group(sensor) as f64),
            ("FROM_PHASORS", from_phasors as u32 as f64),
        ],
    )
}

/// The modulation tables of every measurement together: the lines one after another,
/// each with where its frames go, and their coefficients line by line.
pub(super) struct ModulationTables {
    pub(super) lines: wgpu::Buffer,
    pub(super) coeff: wgpu::Buffer,
    pub(super) line_count: u32,
}

pub(super) fn modulation_tables(
    ctx: &GpuContext,
    sensor: &SensorModel,
    bin_width_m: f32,
) -> ModulationTables {
    let mut lines: Vec<GpuLine> = Vec::new();
    let mut coeff: Vec<[f32; 2]> = Vec::new();
    let mut frame_offset = 0;
    for t in &sensor.tables {
        for (j, &f) in t.line_hz.iter().enumerate() {
            lines.push(GpuLine {
                frame_offset,
                frame_count: t.frames as u32,
                coeff_first: coeff.len() as u32,
                ..PhaseKey::new(f, bin_width_m).into()
            });
            // t.coeff is row-major [frame][line].
            coeff.extend((0..t.frames).map(|k| {
                let c = t.coeff[k * t.line_hz.len() + j];
                [c.re as f32, c.im as f32]
            }));
        }
        frame_offset += t.frames as u32;
    }
    ModulationTables {
        lines: storage(ctx, "lines", &lines, 1),
        coeff: storage(ctx, "coeff", &coeff, 1),
        line_count: lines.len() as u32,
    }
}

impl ModulationTables {
    /// The stage's uniform (holding `params`) and its bind group over these tables.
    pub(super) fn bind(
        &self,
        ctx: &GpuContext,
        pipeline: &wgpu::ComputePipeline,
        params: &ModulateParams,
        histogram: &wgpu::Buffer,
        headers: &wgpu::Buffer,
        frames: &wgpu::Buffer,
        bin_ranges: &wgpu::Buffer,
        phasors: &wgpu::Buffer,
    ) -> (wgpu::Buffer, wgpu::BindGroup) {
        let u = uniform(ctx, "modulate_params", params);
        let g = bind(
            ctx,
            pipeline,
            &[
                &u,
                &self.lines,
                &self.coeff,
                histogram,
                headers,
                frames,
                bin_ranges,
                phasors,
            ],
        );
        (u, g)
    }
}

/// llvmpipe silently ends any shader loop after 65535 iterations per invocation (found
/// by the 2²⁰-sample tracer test). The modulation loops over ⌈lines / group⌉ × (bins + 1)
/// per pixel, so refuse, with the fix, what would be cut short instead of decoding
/// garbage.
pub(super) fn check_modulate_loop(
    ctx: &GpuContext,
    sensor: &SensorModel,
    bins: u32,
) -> Result<(), GpuError> {
    let lines = sensor.lines() as u64;
    let passes = lines.div_ceil(line_group(sensor) as u64);
    let iterations = passes * (bins as u64 + 1);
    if ctx.adapter_info.device_type == wgpu::DeviceType::Cpu && iterations > 65_000 {
        return Err(GpuError::TooLarge(format!(
            "the modulation stage would loop {iterations} times per pixel ({lines} spectral lines in {passes} passes × {} bins), past \
             the 65535 iterations a software Vulkan driver runs per invocation; lower film.temporal_bins or \
             sensor.harmonics (fewer lines), or render on a hardware GPU",
            bins + 1
        )));
    }
    Ok(())
}

/// Whole and fractional parts of a window start measured in wavelengths.
fn window_parts(window_start_m: f64, wavelength_m: f64) -> (i32, f32) {
    let w = window_start_m / wavelength_m;
    (w.floor() as i32, (w - w.floor()) as f32)
}

/// The decode stage's inputs: every measurement's descriptor and weights.
pub(super) struct DecodeTables {
    pub(super) measurements: wgpu::Buffer,
    pub(super) weights: wgpu::Buffer,
    pub(super) params: DecodeParams,
}

pub(super) fn decode_tables(
    ctx: &GpuContext,
    setup: &TransportSetup,
    sensor: &SensorModel,
) -> DecodeTables {
    let mut descriptors = Vec::new();
    let mut weights: Vec<[f32; 2]> = Vec::new();
    for step in &sensor.steps {
        let t = &step.table;
        let inv = t.response.inv();
        let lambda = t.wavelength_m();
        let (window_whole, window_frac) = window_parts(t.window_start_m, lambda);
        descriptors.push(GpuMeasurement {
            inv_response: [inv.re as f32, inv.im as f32],
            wavelength_m: lambda as f32,
            frames: t.frames as u32,
            frame_offset: sensor.frame_offset(step.capture) as u32,
            window_whole,
            window_frac,
            weight_offset: weights.len() as u32,
        });
        weights.extend(t.decode_weight.iter().map(|c| [c.re as f32, c.im as f32]));
    }
    let offset = sensor.frames_per_pixel() as u32;
    let synthetic = sensor.synthetic_wavelength_m();
    let (synthetic_window_whole, synthetic_window_frac) = synthetic.map_or((0, 0.0), |l| {
        window_parts(sensor.tables[0].window_start_m, l)
    });
    let cam = &setup.camera;
    DecodeTables {
        measurements: storage(ctx, "measurements", &descriptors, 1),
        weights: storage(ctx, "weights", &weights, 1),
        params: DecodeParams {
            cam_fwd: cam.forward.into(),
            width: cam.width,
            cam_right: cam.right.into(),
            height: cam.height,
            cam_up: cam.up.into(),
            tile_start: 0,
            light_offset: setup.decode_light_offset().into(),
            tile_pixels: 0,
            measurements: descriptors.len() as u32,
            frames_per_pixel: offset,
            synthetic: synthetic.is_some() as u32,
            synthetic_wavelength_m: synthetic.unwrap_or(0.0) as f32,
            synthetic_window_whole,
            synthetic_window_frac,
            _pad: [0; 2],
        },
    }
}

/// The decode stage over `frames` and `headers`: its pipeline, tables and output over
/// every pixel up to `pixels_end` (indexed by absolute pixel: the shader needs it for the
/// pixel's ray).
pub(super) struct DecodeStage {
    pipeline: wgpu::ComputePipeline,
    params: DecodeParams,
    uniform: wgpu::Buffer,
    group: wgpu::BindGroup,
    /// Indexed by absolute pixel.
    pub(super) decoded: wgpu::Buffer,
    pub(super) bytes: u64,
}

impl DecodeStage {
    pub(super) fn new(
        ctx: &GpuContext,
        setup: &TransportSetup,
        sensor: &SensorModel,
        frames: &wgpu::Buffer,
        headers: &wgpu::Buffer,
        pixels_end: u32,
    ) -> Result<Self, GpuError> {
        let dec = decode_tables(ctx, setup, sensor);
        let synthetic = dec.params.synthetic != 0;
        let pipeline = pipeline_with_constants(
            ctx,
            &shaders::DECODE,
            &[
                (
                    "UNWRAPS",
                    (dec.params.measurements > 1 || synthetic) as u32 as f64,
                ),
                ("SYNTHETIC", synthetic as u32 as f64),
            ],
        )?;
        let decoded = scratch(
            ctx,
            "decoded",
            pixels_end as u64 * std::mem::size_of::<DecodedPixel>() as u64,
        );
        let uniform = uniform(ctx, "decode_params", &dec.params);
        let group = bind(
            ctx,
            &pipeline,
            &[
                &uniform,
                &dec.measurements,
                &dec.weights,
                frames,
                headers,
                &decoded,
            ],
        );
        let bytes = buffer_bytes(&[&decoded, &dec.measurements, &dec.weights, &uniform]);
        Ok(Self {
            pipeline,
            params: dec.params,
            uniform,
            group,
            decoded,
            bytes,
        })
    }

    /// Compiles the decode pipeline on the driver if it has never run
    /// ([`compile_on_first_use`]: the stage's uniform still says 0 pixels here).
    pub(super) fn compile_on_first_use(&self, ctx: &GpuContext) -> Result<bool, GpuError> {
        compile_on_first_use(ctx, &self.pipeline, &self.group)
    }

    /// Decodes the `count` pixels from absolute pixel `tile_start` (the frames and
    /// headers hold them from their start), timed by `timer`.
    pub(super) fn run(
        &self,
        ctx: &GpuContext,
        tile_start: u32,
        count: u32,
        timer: &mut PassTimer,
    ) -> Result<(), GpuError> {
        let mut p = self.params;
        p.tile_start = tile_start;
        p.tile_pixels = count;
        ctx.queue
            .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&p));
        let writes = timer.writes(ctx, "decode")?;
        dispatch_timed(ctx, &self.pipeline, &self.group, count, writes);
        wait(ctx)
    }
}
