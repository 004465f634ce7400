//! One render: upload the scene, then per tile trace → modulate → decode, and read
//! the decoded image back. Tiles bound the histogram memory whatever the resolution ×
//! bins; each tile's histograms are consumed before the next tile is traced.

use std::time::Instant;

use beatnote_bvh::SceneBvh;
use beatnote_sensor::frames::SensorModel;
use beatnote_sensor::phase::PhaseKey;
use beatnote_transport::reference::Transient;
use beatnote_transport::{PixelHeader, TransportSetup};

use crate::kernels::*;
use crate::layout::*;
use crate::noise::NoiseStage;
pub use crate::stats::{RenderStats, StageStats};
pub use crate::strategy::Strategy;
use crate::timing::PassTimer;
pub use crate::trace::Traversal;
use crate::trace::{TRACE_BYTES_PER_PIXEL, TraceStage, bin_ranges_of, full_bin_range};
use crate::{GpuContext, GpuError, shaders};

/// Histogram memory per tile is kept under this (and under the binding limit).
const TILE_BUDGET_BYTES: u64 = 96 << 20;
/// Paths per trace dispatch: keeps each submission short (watchdogs, progress).
const PATHS_PER_DISPATCH: u64 = 1 << 22;

#[derive(Debug, Clone, Default)]
pub struct RenderOptions {
    /// Pixels per tile; None chooses the largest that fits the memory budget.
    pub tile_pixels: Option<u32>,
    /// Samples per trace dispatch; None chooses from `PATHS_PER_DISPATCH`.
    pub samples_per_pass: Option<u32>,
    /// Return every pixel's histogram (tests, `--save-transient`).
    pub keep_transient: bool,
    /// Return every pixel's frames.
    pub keep_frames: bool,
    /// Return every pixel's tracer header (truth depth, lit and overflow samples): a
    /// scene in motion decodes frames summed over several traces with them.
    pub keep_headers: bool,
    /// Stop at the frames: no noise, no decode, and [`RenderResult::pixels`] is empty
    /// (needs `keep_frames`). A scene in motion traces each piece of an exposure this
    /// way, sums the frames and decodes them once ([`decode_frames`]).
    pub frames_only: bool,
    /// Render only these pixels (row-major indices, `start..end`, end ≤ width·height);
    /// None renders all. Every pixel is independent (random streams keyed by absolute
    /// pixel), so a range decodes bit for bit as it does in a full render: this is how
    /// `--shard I/N` splits the work. [`RenderResult::pixels`] (and the transient,
    /// steady and frames outputs) then hold only the range, in order.
    pub pixel_range: Option<std::ops::Range<u32>>,
    /// Receives every tile's histograms and steady values as soon as the tile is done
    /// (`--save-transient` streams them to disk: memory stays bounded).
    pub transient_sink: Option<TransientSink>,
    /// How rays find their hits (the BVH, or every triangle baked into the shader).
    pub traversal: Traversal,
    /// Modulate every bin of every histogram instead of the range the tracer wrote
    /// (the same bits, slower: to measure and test the range).
    pub modulate_every_bin: bool,
    /// What the tracer hands the modulation stage: histograms, or each line's phasor.
    pub transport_output: TransportOutput,
    /// The trace stage's shape: for a CPU adapter or for a GPU.
    pub strategy: Strategy,
}

/// What the tracer writes per pixel for the modulation stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TransportOutput {
    /// Phasors where [`phasors_pay`] says they cost less and nothing needs the
    /// histograms (no transient kept), else histograms.
    #[default]
    Auto,
    /// The path-length histogram (SPEC §3), modulated bin by bin.
    Histograms,
    /// The phasor of every line that reaches the detector, summed by the tracer at each
    /// contribution's exact path (no histogram; at most
    /// [`crate::trace::MAX_PHASOR_LINES`] lines, no transient).
    Phasors,
}

/// The cost model of [`TransportOutput::Auto`]: per pixel the phasors cost a phase per
/// contribution and line; the histogram a binning per contribution (pending slots,
/// flushes to memory), a clear of every bin and a phase per used bin and line. Measured
/// on llvmpipe with two lines (DC and the fundamental), the phasors were the cheaper at
/// every spp tried (scene (a), 2048 bins, 16–1024 spp: trace 1.2–2.8× faster; (b), 8192
/// bins, 4 bounces, 64 spp: 1.3×, and no 0.3 s modulation), so a binning is taken to cost
/// two phases: phasors when contributions × (lines − 2) ≤ bins + 1, with contributions
/// = spp × bounces × (lights + emitters), and at most
/// [`crate::trace::MAX_PHASOR_LINES`] lines.
pub fn phasors_pay(setup: &TransportSetup, sensor: &SensorModel) -> bool {
    let lines = sensor.lines() as u64;
    let lights = setup.lights.len() as u64 + setup.has_emitters() as u64;
    let contributions = setup.spp.max(1) as u64 * setup.max_bounces.max(1) as u64 * lights.max(1);
    lines <= crate::trace::MAX_PHASOR_LINES as u64
        && contributions * lines.saturating_sub(2) <= setup.bins as u64 + 1
}

/// The phasor lines the tracer sums for this render (0: histograms), or why the options
/// ask for the impossible.
fn phasor_lines(
    options: &RenderOptions,
    setup: &TransportSetup,
    sensor: &SensorModel,
) -> Result<u32, GpuError> {
    let lines = sensor.lines();
    let needs_histograms = options.keep_transient || options.transient_sink.is_some();
    match options.transport_output {
        TransportOutput::Histograms => Ok(0),
        TransportOutput::Auto => Ok(if !needs_histograms && phasors_pay(setup, sensor) {
            lines as u32
        } else {
            0
        }),
        TransportOutput::Phasors if needs_histograms => Err(GpuError::InvalidOptions(
            "phasor output (--tracer-output phasors, TransportOutput::Phasors) keeps no \
             histogram, so no transient can be kept or saved (--save-transient); use \
             histograms or auto"
                .into(),
        )),
        TransportOutput::Phasors if lines > crate::trace::MAX_PHASOR_LINES => {
            Err(GpuError::InvalidOptions(format!(
                "phasor output (--tracer-output phasors, TransportOutput::Phasors): the sensor \
                 has {lines} lines and the tracer sums at most {}; use histograms or auto",
                crate::trace::MAX_PHASOR_LINES
            )))
        }
        TransportOutput::Phasors => Ok(lines as u32),
    }
}

/// The sink's function: a tile's [`Transient`] (`first_pixel` = the tile's first
/// pixel) and its per-pixel steady values; an error message stops the render.
pub type TransientSinkFn = dyn FnMut(&Transient, &[f32]) -> Result<(), String> + Send;

/// A shared [`TransientSinkFn`] (cloneable, so [`RenderOptions`] stays `Clone`).
#[derive(Clone)]
pub struct TransientSink(pub std::sync::Arc<std::sync::Mutex<Box<TransientSinkFn>>>);

impl TransientSink {
    pub fn new(f: impl FnMut(&Transient, &[f32]) -> Result<(), String> + Send + 'static) -> Self {
        Self(std::sync::Arc::new(std::sync::Mutex::new(Box::new(f))))
    }
}

impl std::fmt::Debug for TransientSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("TransientSink")
    }
}

/// What a render returns.
#[derive(Debug, Clone)]
pub struct RenderResult {
    pub width: u32,
    pub height: u32,
    /// Row-major, top row first.
    pub pixels: Vec<DecodedPixel>,
    pub transient: Option<Transient>,
    /// Per pixel, with `keep_transient`: the sum of every path weight, accumulated apart
    /// from the histogram (steady-state radiance, W·m⁻²·sr⁻¹).
    pub steady: Option<Vec<f32>>,
    /// [pixel][frame] when `keep_frames`.
    pub frames: Option<Vec<f32>>,
    /// Every pixel's tracer header when `keep_headers`.
    pub headers: Option<Vec<PixelHeader>>,
    pub frames_per_pixel: usize,
    pub stats: RenderStats,
}

pub(crate) struct Pipelines {
    pub modulate: wgpu::ComputePipeline,
    pub decode: wgpu::ComputePipeline,
}

/// Most lines the modulation stage accumulates in one pass over a histogram. Keep in
/// sync with `LINE_GROUP` in shaders/modulate.wgsl.
const MAX_LINE_GROUP: usize = 4;

/// Lines per pass over the histogram for `sensor`: all of them (every measurement's), up
/// to MAX_LINE_GROUP (more would spend registers on slots few sensors fill).
fn line_group(sensor: &SensorModel) -> u32 {
    sensor.lines().clamp(1, MAX_LINE_GROUP) as u32
}

impl Pipelines {
    /// `from_phasors`: the modulation reads the tracer's phasors, not histograms.
    pub fn new(
        ctx: &GpuContext,
        sensor: &SensorModel,
        from_phasors: bool,
    ) -> Result<Self, GpuError> {
        Ok(Self {
            modulate: pipeline_with_constants(
                ctx,
                &shaders::MODULATE,
                &[
                    ("LINE_GROUP", line_group(sensor) as f64),
                    ("FROM_PHASORS", from_phasors as u32 as f64),
                ],
            )?,
            decode: pipeline(ctx, &shaders::DECODE)?,
        })
    }
}

/// The modulation tables of every measurement together: the lines one after another,
/// each with where its frames go, and their coefficients line by line.
struct ModulationTables {
    lines: wgpu::Buffer,
    coeff: wgpu::Buffer,
    line_count: u32,
}

fn modulation_tables(ctx: &GpuContext, sensor: &SensorModel, bin_width_m: f32) -> ModulationTables {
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
    fn bind(
        &self,
        ctx: &GpuContext,
        pipelines: &Pipelines,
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
            &pipelines.modulate,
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
fn check_modulate_loop(ctx: &GpuContext, sensor: &SensorModel, bins: u32) -> Result<(), GpuError> {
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
struct DecodeTables {
    measurements: wgpu::Buffer,
    weights: wgpu::Buffer,
    params: DecodeParams,
}

fn decode_tables(ctx: &GpuContext, setup: &TransportSetup, sensor: &SensorModel) -> DecodeTables {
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

/// Pixels per tile: a multiple of the workgroup that fits the budget, in as few tiles as
/// the largest such would take, of about equal size.
pub fn choose_tile_pixels(
    ctx: &GpuContext,
    total_pixels: u32,
    bins: u32,
    frames_per_pixel: u32,
) -> Result<u32, GpuError> {
    let hist_per_pixel = (bins as u64 + 1) * 8;
    tile_pixels_for(ctx, total_pixels, hist_per_pixel, frames_per_pixel).ok_or_else(|| {
        GpuError::TooLarge(format!(
            "{bins} temporal bins need {hist_per_pixel} bytes of histogram per pixel; not even {WORKGROUP} pixels fit \
             the {} MiB storage binding. Reduce film.temporal_bins (or widen film.bin_width_opl_m)",
            ctx.max_binding_bytes() >> 20
        ))
    })
}

/// [`choose_tile_pixels`] for `output_per_pixel` bytes of tracer output per pixel
/// (histogram or phasors); `None` when not even a workgroup fits.
fn tile_pixels_for(
    ctx: &GpuContext,
    total_pixels: u32,
    output_per_pixel: u64,
    frames_per_pixel: u32,
) -> Option<u32> {
    let per_pixel = output_per_pixel + TRACE_BYTES_PER_PIXEL + frames_per_pixel as u64 * 4;
    let by_binding = ctx.max_binding_bytes() / output_per_pixel;
    let by_budget = TILE_BUDGET_BYTES / per_pixel;
    let by_dispatch = ctx.limits.max_compute_workgroups_per_dimension as u64 * WORKGROUP as u64;
    let fit = by_binding.min(by_budget).min(by_dispatch);
    (fit >= WORKGROUP as u64).then(|| even_tile_pixels(total_pixels, fit as u32))
}

/// Pixels per tile for `total_pixels` when at most `fit` fit: as many tiles as tiles of
/// `fit` would take, of about equal size, in whole workgroups. A short last tile would
/// leave most of the device's cores idle while it traces (lavapipe runs one workgroup
/// per core thread at a time).
fn even_tile_pixels(total_pixels: u32, fit: u32) -> u32 {
    let fit = fit / WORKGROUP * WORKGROUP;
    let tiles = total_pixels.div_ceil(fit).max(1);
    total_pixels.div_ceil(tiles).div_ceil(WORKGROUP) * WORKGROUP
}

/// Renders `setup` over `bvh` and decodes every measurement of `sensor`, unwrapped
/// into one path per pixel.
pub fn render(
    ctx: &GpuContext,
    setup: &TransportSetup,
    bvh: &SceneBvh,
    sensor: &SensorModel,
    options: &RenderOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<RenderResult, GpuError> {
    let start = Instant::now();
    if options.frames_only && !options.keep_frames {
        return Err(GpuError::InvalidOptions(
            "RenderOptions::frames_only returns nothing but the frames: set keep_frames".into(),
        ));
    }
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let phasor_lines = phasor_lines(options, setup, sensor)?;
    let pipelines = Pipelines::new(ctx, sensor, phasor_lines > 0)?;
    let width = setup.camera.width;
    let height = setup.camera.height;
    let total = width * height;
    let range = options.pixel_range.clone().unwrap_or(0..total);
    if range.start >= range.end || range.end > total {
        return Err(GpuError::InvalidOptions(format!(
            "pixel range {}..{} is empty or outside the image's {total} pixels",
            range.start, range.end
        )));
    }
    let range_len = range.end - range.start;
    let frames_per_pixel = sensor.frames_per_pixel() as u32;
    let tile = match options.tile_pixels {
        Some(t) => t.max(1),
        None if phasor_lines > 0 => {
            let bytes = phasor_lines as u64 * crate::trace::PHASOR_BYTES;
            tile_pixels_for(ctx, range_len, bytes, frames_per_pixel).ok_or_else(|| {
                GpuError::TooLarge(format!(
                    "{phasor_lines} phasors need {bytes} bytes per pixel; not even \
                     {WORKGROUP} pixels fit the device's storage binding"
                ))
            })?
        }
        None => choose_tile_pixels(ctx, range_len, setup.bins, frames_per_pixel)?,
    };
    let stride = setup.bins as u64 + 1;
    let mut stats = RenderStats {
        tile_pixels: tile,
        histogram_bytes: if phasor_lines > 0 {
            0
        } else {
            tile as u64 * stride * 8
        },
        phasor_lines,
        ..Default::default()
    };

    let upload = Instant::now();
    let modulation = modulation_tables(ctx, sensor, setup.bin_width_m);
    let strategy = options.strategy.resolve(ctx)?;
    stats.strategy = strategy;
    let mut trace = TraceStage::new(
        ctx,
        setup,
        bvh,
        range.clone(),
        tile,
        options.traversal,
        strategy,
        &modulation.lines,
        phasor_lines,
    )?;
    stats.trace_device_bytes = trace.bytes;
    stats.baked_triangles = trace.baked_triangles;
    stats.shadow_free_triangles = trace.shadow_free_triangles;
    stats.camera_lists = trace.camera_lists;
    let histogram = trace.histogram.clone();
    let headers = trace.headers.clone();
    let frames = scratch(
        ctx,
        "frames",
        tile as u64 * frames_per_pixel.max(1) as u64 * 4,
    );
    // Indexed by absolute pixel (the decode shader needs it for the pixel's ray).
    let decoded = scratch(
        ctx,
        "decoded",
        range.end as u64 * std::mem::size_of::<DecodedPixel>() as u64,
    );
    if phasor_lines == 0 {
        check_modulate_loop(ctx, sensor, setup.bins)?;
    }
    // Written per tile (its pixel count).
    let (mod_uniform, mod_group) = modulation.bind(
        ctx,
        &pipelines,
        &ModulateParams::default(),
        &histogram,
        &headers,
        &frames,
        &trace.bin_ranges,
        &trace.phasors,
    );
    let noise = if options.frames_only {
        None
    } else {
        NoiseStage::new(ctx, sensor, setup.seed, &frames)?
    };
    let dec = decode_tables(ctx, setup, sensor);
    let dec_uniform = uniform(ctx, "decode_params", &dec.params);
    let decode_group = bind(
        ctx,
        &pipelines.decode,
        &[
            &dec_uniform,
            &dec.measurements,
            &dec.weights,
            &frames,
            &headers,
            &decoded,
        ],
    );
    let modulate_bytes =
        buffer_bytes(&[&frames, &modulation.lines, &modulation.coeff, &mod_uniform]);
    let decode_bytes = buffer_bytes(&[&decoded, &dec.measurements, &dec.weights, &dec_uniform]);
    let mut timer = PassTimer::new(ctx);
    stats.add("upload", upload.elapsed().as_secs_f64(), 0);

    let samples_per_pass = options
        .samples_per_pass
        .unwrap_or_else(|| (PATHS_PER_DISPATCH / tile as u64).clamp(1, u32::MAX as u64) as u32)
        .max(1);
    let mut transient = options.keep_transient.then(|| Transient {
        first_pixel: range.start,
        headers: Vec::with_capacity(range_len as usize),
        histogram: Vec::with_capacity(range_len as usize * stride as usize),
        bins: setup.bins,
        bin_width_m: setup.bin_width_m,
    });
    let mut steady = options
        .keep_transient
        .then(|| Vec::with_capacity(range_len as usize));
    let mut all_frames = options
        .keep_frames
        .then(|| Vec::with_capacity(range_len as usize * frames_per_pixel as usize));
    let mut all_headers = options
        .keep_headers
        .then(|| Vec::with_capacity(range_len as usize));
    let work_total = range_len as f64 * setup.spp as f64;
    let mut tile_start = range.start;
    while tile_start < range.end {
        let count = tile.min(range.end - tile_start);
        trace.run_tile(
            ctx,
            tile_start,
            count,
            samples_per_pass,
            &mut stats,
            &mut timer,
            &mut |done| {
                progress(
                    ((tile_start - range.start) as f64 * setup.spp as f64
                        + count as f64 * done as f64)
                        / work_total,
                )
            },
        )?;
        let states = trace.read_states(ctx, count)?;
        stats.rays += states.iter().map(|st| st.rays as u64).sum::<u64>();
        if let Some(h) = all_headers.as_mut() {
            h.extend(read_back::<PixelHeader>(
                ctx,
                &headers,
                0,
                count as u64 * 16,
            )?);
        }
        if let Some(st) = steady.as_mut() {
            st.extend(states.iter().map(|st| st.steady_w - st.steady_c));
        }
        let t = Instant::now();
        let p = ModulateParams {
            tile_pixels: count,
            bins: setup.bins,
            lines: modulation.line_count,
            frames_per_pixel,
        };
        ctx.queue
            .write_buffer(&mod_uniform, 0, bytemuck::bytes_of(&p));
        if options.modulate_every_bin {
            let every = vec![full_bin_range(setup.bins); count as usize];
            ctx.queue
                .write_buffer(&trace.bin_ranges, 0, bytemuck::cast_slice(&every));
        }
        let writes = timer.writes(ctx, "modulate")?;
        dispatch_timed(ctx, &pipelines.modulate, &mod_group, count, writes);
        wait(ctx)?;
        stats.add("modulate", t.elapsed().as_secs_f64(), 1);
        if let Some(noise) = &noise {
            let t = Instant::now();
            noise.run_tile(ctx, tile_start, count, &mut timer)?;
            wait(ctx)?;
            stats.add("noise", t.elapsed().as_secs_f64(), noise.dispatches());
        }
        if !options.frames_only {
            let t = Instant::now();
            let mut p = dec.params;
            p.tile_start = tile_start;
            p.tile_pixels = count;
            ctx.queue
                .write_buffer(&dec_uniform, 0, bytemuck::bytes_of(&p));
            let writes = timer.writes(ctx, "decode")?;
            dispatch_timed(ctx, &pipelines.decode, &decode_group, count, writes);
            wait(ctx)?;
            stats.add("decode", t.elapsed().as_secs_f64(), 1);
        }
        if transient.is_some() || options.transient_sink.is_some() {
            let tile_transient = Transient {
                first_pixel: tile_start,
                headers: read_back::<PixelHeader>(ctx, &headers, 0, count as u64 * 16)?,
                histogram: read_back::<[f32; 2]>(ctx, &histogram, 0, count as u64 * stride * 8)?,
                bins: setup.bins,
                bin_width_m: setup.bin_width_m,
            };
            if let Some(sink) = &options.transient_sink {
                let tile_steady: Vec<f32> =
                    states.iter().map(|st| st.steady_w - st.steady_c).collect();
                let mut f = sink
                    .0
                    .lock()
                    .map_err(|_| GpuError::Sink("transient sink poisoned".into()))?;
                f(&tile_transient, &tile_steady).map_err(GpuError::Sink)?;
            }
            if let Some(tr) = transient.as_mut() {
                tr.headers.extend(tile_transient.headers);
                tr.histogram.extend(tile_transient.histogram);
            }
        }
        if let Some(f) = all_frames.as_mut() {
            f.extend(read_back::<f32>(
                ctx,
                &frames,
                0,
                count as u64 * frames_per_pixel as u64 * 4,
            )?);
        }
        stats.tiles += 1;
        tile_start += count;
    }
    timer.finish(ctx, &mut stats)?;
    stats.set_device_bytes("trace", trace.bytes);
    stats.set_device_bytes("modulate", modulate_bytes);
    if let Some(noise) = &noise {
        stats.set_device_bytes("noise", noise.bytes);
    }
    let mut pixels: Vec<DecodedPixel> = Vec::new();
    if !options.frames_only {
        stats.set_device_bytes("decode", decode_bytes);
        let t = Instant::now();
        let readback_bytes = range_len as u64 * std::mem::size_of::<DecodedPixel>() as u64;
        pixels = read_back(
            ctx,
            &decoded,
            range.start as u64 * std::mem::size_of::<DecodedPixel>() as u64,
            readback_bytes,
        )?;
        stats.add("readback", t.elapsed().as_secs_f64(), 0);
        // read_back's staging buffer.
        stats.set_device_bytes("readback", readback_bytes.max(4));
    }
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(GpuError::Validation(e.to_string()));
    }
    stats.paths = range_len as u64 * setup.spp as u64;
    stats.rays_upper_bound = stats.rays;
    stats.overflow_samples = pixels.iter().map(|p| p.overflow_samples as u64).sum();
    stats.seconds = start.elapsed().as_secs_f64();
    Ok(RenderResult {
        width,
        height,
        pixels,
        transient,
        steady,
        frames: all_frames,
        headers: all_headers,
        frames_per_pixel: frames_per_pixel as usize,
        stats,
    })
}

/// Runs only the modulation and decode stages over given histograms (tests: exact
/// phases at 100 GHz, mixed pixels, the GPU against the f64 reference).
pub fn modulate_and_decode(
    ctx: &GpuContext,
    setup: &TransportSetup,
    transient: &Transient,
    sensor: &SensorModel,
) -> Result<(Vec<DecodedPixel>, Vec<f32>), GpuError> {
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let pipelines = Pipelines::new(ctx, sensor, false)?;
    let count = transient.headers.len() as u32;
    let frames_per_pixel = sensor.frames_per_pixel() as u32;
    let histogram = storage(ctx, "histogram", &transient.histogram, 1);
    let headers = storage(ctx, "headers", &transient.headers, 1);
    let frames = scratch(ctx, "frames", count as u64 * frames_per_pixel as u64 * 4);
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
        &pipelines,
        &p,
        &histogram,
        &headers,
        &frames,
        &ranges,
        &no_phasors,
    );
    dispatch(ctx, &pipelines.modulate, &g, count);
    let out = noise_then_decode(
        ctx,
        &pipelines,
        setup,
        sensor,
        &headers,
        &frames,
        transient.first_pixel,
        count,
    )?;
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(GpuError::Validation(e.to_string()));
    }
    Ok(out)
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
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let pipelines = Pipelines::new(ctx, sensor, false)?;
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
    let out = noise_then_decode(
        ctx,
        &pipelines,
        setup,
        sensor,
        &headers,
        &frames,
        first_pixel,
        count,
    )?;
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(GpuError::Validation(e.to_string()));
    }
    Ok(out)
}

/// The noise stage (if the sensor asks for it) and the decode over `count` pixels'
/// frames, the first being absolute pixel `first_pixel`; returns the decoded pixels and
/// the frames as the decode read them.
#[allow(clippy::too_many_arguments)]
fn noise_then_decode(
    ctx: &GpuContext,
    pipelines: &Pipelines,
    setup: &TransportSetup,
    sensor: &SensorModel,
    headers: &wgpu::Buffer,
    frames: &wgpu::Buffer,
    first_pixel: u32,
    count: u32,
) -> Result<(Vec<DecodedPixel>, Vec<f32>), GpuError> {
    let frames_per_pixel = sensor.frames_per_pixel() as u32;
    if let Some(noise) = NoiseStage::new(ctx, sensor, setup.seed, frames)? {
        noise.run_tile(ctx, first_pixel, count, &mut PassTimer::off())?;
    }
    let dec = decode_tables(ctx, setup, sensor);
    let mut p = dec.params;
    p.tile_start = first_pixel;
    p.tile_pixels = count;
    let u = uniform(ctx, "decode_params", &p);
    // The decoded buffer is indexed by absolute pixel: size it to cover first_pixel.
    let px = std::mem::size_of::<DecodedPixel>() as u64;
    let decoded = scratch(ctx, "decoded", (first_pixel + count) as u64 * px);
    let g = bind(
        ctx,
        &pipelines.decode,
        &[
            &u,
            &dec.measurements,
            &dec.weights,
            frames,
            headers,
            &decoded,
        ],
    );
    dispatch(ctx, &pipelines.decode, &g, count);
    wait(ctx)?;
    let out = read_back(ctx, &decoded, first_pixel as u64 * px, count as u64 * px)?;
    let f = read_back(ctx, frames, 0, count as u64 * frames_per_pixel as u64 * 4)?;
    Ok((out, f))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_are_of_about_equal_size_and_never_more_than_fit() {
        for total in [1u32, 63, 64, 65, 1000, 16384, 65536, 100_003] {
            for fit in [64u32, 100, 1472, 1536, 6080, 1 << 20] {
                let tile = even_tile_pixels(total, fit);
                assert_eq!(tile % WORKGROUP, 0);
                assert!(
                    tile <= fit.max(WORKGROUP),
                    "{total} px, fit {fit}: tile {tile}"
                );
                // No more tiles than the largest fitting tile would take.
                let largest = fit / WORKGROUP * WORKGROUP;
                assert_eq!(
                    total.div_ceil(tile),
                    total.div_ceil(largest),
                    "{total} px, fit {fit}"
                );
                // The last tile is at least the others' size less a workgroup a tile.
                let tiles = total.div_ceil(tile);
                let last = total - (tiles - 1) * tile;
                assert!(
                    last + tiles * WORKGROUP > tile,
                    "{total} px, fit {fit}: last {last} of {tile}"
                );
            }
        }
        // Scene (b) (8192 bins): 12 tiles of 1472 px left 192 px to the last; now 1408.
        assert_eq!(even_tile_pixels(16384, 1472), 1408);
    }
}
