//! One render: upload the scene, then per tile trace → modulate → decode, and read
//! the decoded image back. Tiles bound the histogram memory whatever the resolution ×
//! bins; each tile's histograms are consumed before the next tile is traced. Here: the
//! options, the result and the whole render; apart, the tile sizing (`tiles`), the
//! stages' pipelines and tables (`stages`), histograms or phasors (`tracer_output`) and
//! the partial pipelines (`partial`).

mod partial;
mod stages;
mod tiles;
mod tracer_output;

use std::ops::Range;
use std::time::Instant;

use beatnote_bvh::SceneBvh;
use beatnote_sensor::model::SensorModel;
use beatnote_transport::reference::Transient;
use beatnote_transport::{TraceState, TransportSetup};

use crate::layout::*;
use crate::noise::NoiseStage;
use crate::passes::*;
pub use crate::stats::{RenderStats, StageStats};
pub use crate::strategy::Strategy;
use crate::timing::PassTimer;
pub use crate::trace::Traversal;
use crate::trace::{TraceStage, full_bin_range};
use crate::{GpuContext, GpuError};
pub use partial::{decode_frames, modulate_and_decode};
use stages::{
    DecodeStage, ModulationTables, check_modulate_loop, modulate_pipeline, modulation_tables,
};
pub use tiles::choose_tile_pixels;
use tiles::tile_pixels_for;
use tracer_output::phasor_lines;
pub use tracer_output::{OutputCosts, TransportOutput, phasors_pay, tracer_output_bytes};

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
    /// Stop at the frames: no noise, no decode (none is set up, so the sensor model need
    /// not be decodable: a piece of a scene in motion records one frame), and
    /// [`RenderResult::pixels`] is empty (needs `keep_frames`). A scene in motion traces each piece of an exposure this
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

/// Runs the device stages for one still scene: traces `setup` over `bvh`, modulates the
/// result into `sensor`'s frames, adds noise and decodes every measurement, unwrapped
/// into one path per pixel, tile after tile. The CLI's pipeline (`beatnote_cli::pipeline`)
/// is the user's way in; this is the layer it and the tests drive.
pub fn run_stages(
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
    let scope = ValidationScope::push(ctx);
    let TilePlan {
        tile_pixels: tile,
        phasor_lines,
        strategy,
        ..
    } = plan_tiles(ctx, options, setup, sensor)?;
    let modulate = modulate_pipeline(ctx, sensor, phasor_lines > 0)?;
    let range = pixel_range(options, setup)?;
    let frames_per_pixel = sensor.frames_per_pixel() as u32;
    let mut stats = RenderStats {
        tile_pixels: tile,
        histogram_bytes: if phasor_lines > 0 {
            0
        } else {
            tile as u64 * tracer_output_bytes(setup.bins, 0)
        },
        phasor_lines,
        strategy,
        output_costs: Some(OutputCosts::estimate(
            setup,
            sensor,
            (range.end - range.start) as u64,
        )),
        ..Default::default()
    };
    let upload = Instant::now();
    let mut stages = DeviceStages::upload(
        ctx,
        setup,
        bvh,
        sensor,
        options,
        modulate,
        &range,
        tile,
        phasor_lines,
        &mut stats,
    )?;
    let mut timer = PassTimer::new(ctx);
    stats.add("upload", upload.elapsed().as_secs_f64(), 0);
    let compile = Instant::now();
    let compiled = stages.compile_on_first_use(ctx)?;
    if compiled > 0 {
        stats.add("compile", compile.elapsed().as_secs_f64(), compiled);
    }

    let samples_per_pass = options
        .samples_per_pass
        .unwrap_or_else(|| (PATHS_PER_DISPATCH / tile as u64).clamp(1, u32::MAX as u64) as u32)
        .max(1);
    let mut kept = KeptOutputs::new(options, setup, &range, frames_per_pixel);
    let work_total = (range.end - range.start) as f64 * setup.spp as f64;
    let mut tile_start = range.start;
    while tile_start < range.end {
        let count = tile.min(range.end - tile_start);
        let done_before = (tile_start - range.start) as f64 * setup.spp as f64;
        stages.trace.run_tile(
            ctx,
            tile_start,
            count,
            samples_per_pass,
            &mut stats,
            &mut timer,
            &mut |done| progress((done_before + count as f64 * done as f64) / work_total),
        )?;
        let states = stages.trace.read_states(ctx, count)?;
        stats.rays += states.iter().map(|st| st.rays as u64).sum::<u64>();
        let headers = kept.tile_headers(ctx, &stages, options, count)?;
        kept.steady_of(&states);
        stages.modulate_noise_decode(
            ctx, options, setup, tile_start, count, &mut stats, &mut timer,
        )?;
        kept.transient_of(
            ctx, &stages, options, setup, tile_start, count, &states, &headers,
        )?;
        if let (Some(kept), Some(tile)) = (kept.headers.as_mut(), headers) {
            kept.extend(tile);
        }
        kept.frames_of(ctx, &stages, count)?;
        stats.tiles += 1;
        tile_start += count;
    }
    timer.finish(ctx, &mut stats)?;
    let pixels = stages.read_decoded(ctx, &range, &mut stats)?;
    scope.pop()?;
    let range_len = range.end - range.start;
    stats.paths = range_len as u64 * setup.spp as u64;
    stats.overflow_samples = pixels.iter().map(|p| p.overflow_samples as u64).sum();
    stats.seconds = start.elapsed().as_secs_f64();
    Ok(RenderResult {
        width: setup.camera.width,
        height: setup.camera.height,
        pixels,
        transient: kept.transient,
        steady: kept.steady,
        frames: kept.frames,
        headers: kept.headers,
        frames_per_pixel: frames_per_pixel as usize,
        stats,
    })
}

/// The pixels `options` asks for (all by default), checked against the image.
fn pixel_range(options: &RenderOptions, setup: &TransportSetup) -> Result<Range<u32>, GpuError> {
    let total = setup.camera.width * setup.camera.height;
    let range = options.pixel_range.clone().unwrap_or(0..total);
    if range.start >= range.end || range.end > total {
        return Err(GpuError::InvalidOptions(format!(
            "pixel range {}..{} is empty or outside the image's {total} pixels",
            range.start, range.end
        )));
    }
    Ok(range)
}

/// How a render will tile its pixels: what [`run_stages`] uses, and what a memory budget
/// plans with ([`plan_tiles`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TilePlan {
    pub tile_pixels: u32,
    /// The phasor lines the tracer sums (0: it writes histograms).
    pub phasor_lines: u32,
    /// Device bytes of tracer output (histogram or phasors) per pixel.
    pub output_bytes_per_pixel: u64,
    /// The trace strategy, resolved.
    pub strategy: Strategy,
}

/// The tracer output and tile size a render of `setup` with `options` will use, or why
/// the options ask for the impossible.
pub fn plan_tiles(
    ctx: &GpuContext,
    options: &RenderOptions,
    setup: &TransportSetup,
    sensor: &SensorModel,
) -> Result<TilePlan, GpuError> {
    let phasor_lines = phasor_lines(options, setup, sensor)?;
    let range = pixel_range(options, setup)?;
    let strategy = options.strategy.resolve(ctx)?;
    let frames_per_pixel = sensor.frames_per_pixel() as u32;
    let tile_pixels = tile_pixels(
        ctx,
        options,
        setup,
        strategy,
        phasor_lines,
        &range,
        frames_per_pixel,
    )?;
    Ok(TilePlan {
        tile_pixels,
        phasor_lines,
        output_bytes_per_pixel: tracer_output_bytes(setup.bins, phasor_lines),
        strategy,
    })
}

/// Pixels per tile: the caller's, or the most whose tracer output (histograms or
/// phasors) and frames fit the device — on a CPU adapter, no more than one trace pass
/// takes ([`tiles::one_pass_tile_pixels`]).
fn tile_pixels(
    ctx: &GpuContext,
    options: &RenderOptions,
    setup: &TransportSetup,
    strategy: Strategy,
    phasor_lines: u32,
    range: &Range<u32>,
    frames_per_pixel: u32,
) -> Result<u32, GpuError> {
    let range_len = range.end - range.start;
    if let Some(t) = options.tile_pixels {
        return Ok(t.max(1));
    }
    let fit = fitting_tile_pixels(ctx, setup, phasor_lines, range_len, frames_per_pixel)?;
    Ok(match strategy {
        Strategy::CpuAdapter => {
            tiles::one_pass_tile_pixels(range_len, fit, setup.spp, PATHS_PER_DISPATCH)
        }
        _ => fit,
    })
}

/// The most pixels per tile whose tracer output and frames fit the device.
fn fitting_tile_pixels(
    ctx: &GpuContext,
    setup: &TransportSetup,
    phasor_lines: u32,
    range_len: u32,
    frames_per_pixel: u32,
) -> Result<u32, GpuError> {
    match phasor_lines {
        1.. => {
            let bytes = tracer_output_bytes(setup.bins, phasor_lines);
            tile_pixels_for(ctx, range_len, bytes, frames_per_pixel).ok_or_else(|| {
                GpuError::TooLarge(format!(
                    "{phasor_lines} phasors need {bytes} bytes per pixel; not even \
                     {WORKGROUP} pixels fit the device's storage binding"
                ))
            })
        }
        0 => choose_tile_pixels(ctx, range_len, setup.bins, frames_per_pixel),
    }
}

/// Every stage of a render on the device, with the buffers they share: the tracer's
/// histograms (or phasors) and headers feed the modulation, whose frames feed the
/// noise and the decode.
struct DeviceStages {
    trace: TraceStage,
    modulate: wgpu::ComputePipeline,
    modulation: ModulationTables,
    mod_uniform: wgpu::Buffer,
    mod_group: wgpu::BindGroup,
    frames: wgpu::Buffer,
    frames_per_pixel: u32,
    modulate_bytes: u64,
    noise: Option<NoiseStage>,
    decode: Option<DecodeStage>,
}

impl DeviceStages {
    /// Uploads the scene and the sensor's tables and builds every stage's pipeline
    /// (what the stage table calls "upload").
    #[allow(clippy::too_many_arguments)]
    fn upload(
        ctx: &GpuContext,
        setup: &TransportSetup,
        bvh: &SceneBvh,
        sensor: &SensorModel,
        options: &RenderOptions,
        modulate: wgpu::ComputePipeline,
        range: &Range<u32>,
        tile: u32,
        phasor_lines: u32,
        stats: &mut RenderStats,
    ) -> Result<Self, GpuError> {
        let modulation = modulation_tables(ctx, sensor, setup.bin_width_m);
        // Resolved by run_stages (the tile size depends on it).
        let strategy = stats.strategy;
        let trace = TraceStage::new(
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
        stats.light0_at_pinhole = setup.light0_at_camera();
        stats.wide_bvh_reused = trace.wide_bvh_reused;
        let frames_per_pixel = sensor.frames_per_pixel() as u32;
        let frames = scratch(
            ctx,
            "frames",
            device_bytes::<f32>(tile as u64 * frames_per_pixel.max(1) as u64),
        );
        if phasor_lines == 0 {
            check_modulate_loop(ctx, sensor, setup.bins)?;
        }
        // Written per tile (its pixel count).
        let (mod_uniform, mod_group) = modulation.bind(
            ctx,
            &modulate,
            &ModulateParams::default(),
            &trace.histogram,
            &trace.headers,
            &frames,
            &trace.bin_ranges,
            &trace.phasors,
        );
        let noise = if options.frames_only {
            None
        } else {
            NoiseStage::new(ctx, sensor, setup.seed, &frames)?
        };
        // No decode for a render that stops at the frames: its sensor may hold only the
        // frames one trace records (a piece of a scene in motion).
        let decode = if options.frames_only {
            None
        } else {
            Some(DecodeStage::new(
                ctx,
                setup,
                sensor,
                &frames,
                &trace.headers,
                range.end,
            )?)
        };
        let modulate_bytes =
            buffer_bytes(&[&frames, &modulation.lines, &modulation.coeff, &mod_uniform]);
        Ok(Self {
            trace,
            modulate,
            modulation,
            mod_uniform,
            mod_group,
            frames,
            frames_per_pixel,
            modulate_bytes,
            noise,
            decode,
        })
    }

    /// The traced tile's frames, their noise and their decode.
    #[allow(clippy::too_many_arguments)]
    fn modulate_noise_decode(
        &self,
        ctx: &GpuContext,
        options: &RenderOptions,
        setup: &TransportSetup,
        tile_start: u32,
        count: u32,
        stats: &mut RenderStats,
        timer: &mut PassTimer,
    ) -> Result<(), GpuError> {
        let t = Instant::now();
        let p = ModulateParams {
            tile_pixels: count,
            bins: setup.bins,
            lines: self.modulation.line_count,
            frames_per_pixel: self.frames_per_pixel,
        };
        ctx.queue
            .write_buffer(&self.mod_uniform, 0, bytemuck::bytes_of(&p));
        if options.modulate_every_bin {
            let every = vec![full_bin_range(setup.bins); count as usize];
            ctx.queue
                .write_buffer(&self.trace.bin_ranges, 0, bytemuck::cast_slice(&every));
        }
        let writes = timer.writes(ctx, "modulate")?;
        dispatch_timed(ctx, &self.modulate, &self.mod_group, count, writes);
        wait(ctx)?;
        stats.add("modulate", t.elapsed().as_secs_f64(), 1);
        if let Some(noise) = &self.noise {
            let t = Instant::now();
            noise.run_tile(ctx, tile_start, count, timer)?;
            wait(ctx)?;
            stats.add("noise", t.elapsed().as_secs_f64(), noise.dispatches());
        }
        if let Some(decode) = &self.decode {
            let t = Instant::now();
            decode.run(ctx, tile_start, count, timer)?;
            stats.add("decode", t.elapsed().as_secs_f64(), 1);
        }
        Ok(())
    }

    /// Dispatches each stage's pipeline once over no pixels if it has never run on the
    /// device ([`compile_on_first_use`]), before any tile: the pipelines compiled.
    fn compile_on_first_use(&self, ctx: &GpuContext) -> Result<u32, GpuError> {
        let mut compiled = self.trace.compile_on_first_use(ctx)? as u32;
        compiled += compile_on_first_use(ctx, &self.modulate, &self.mod_group)? as u32;
        if let Some(noise) = &self.noise {
            compiled += noise.compile_on_first_use(ctx)? as u32;
        }
        if let Some(decode) = &self.decode {
            compiled += decode.compile_on_first_use(ctx)? as u32;
        }
        Ok(compiled)
    }

    /// Records every stage's device memory and reads the decoded pixels of `range` back
    /// (none for a render that stops at the frames).
    fn read_decoded(
        &self,
        ctx: &GpuContext,
        range: &Range<u32>,
        stats: &mut RenderStats,
    ) -> Result<Vec<DecodedPixel>, GpuError> {
        stats.set_device_bytes("trace", self.trace.bytes);
        stats.set_device_bytes("modulate", self.modulate_bytes);
        if let Some(noise) = &self.noise {
            stats.set_device_bytes("noise", noise.bytes);
        }
        let Some(decode) = &self.decode else {
            return Ok(Vec::new());
        };
        stats.set_device_bytes("decode", decode.bytes);
        let t = Instant::now();
        let readback_bytes = device_bytes::<DecodedPixel>((range.end - range.start) as u64);
        let pixels = read_back(
            ctx,
            &decode.decoded,
            device_bytes::<DecodedPixel>(range.start as u64),
            readback_bytes,
        )?;
        stats.add("readback", t.elapsed().as_secs_f64(), 0);
        // read_back's staging buffer.
        stats.set_device_bytes("readback", readback_bytes.max(4));
        Ok(pixels)
    }
}

/// What a render returns besides the decoded pixels, as [`RenderOptions`] asks: every
/// tile's histograms, steady values, headers and frames, gathered as the tiles finish.
struct KeptOutputs {
    transient: Option<Transient>,
    steady: Option<Vec<f32>>,
    frames: Option<Vec<f32>>,
    headers: Option<Vec<PixelHeader>>,
}

impl KeptOutputs {
    fn new(
        options: &RenderOptions,
        setup: &TransportSetup,
        range: &Range<u32>,
        frames_per_pixel: u32,
    ) -> Self {
        let range_len = (range.end - range.start) as usize;
        Self {
            transient: options.keep_transient.then(|| Transient {
                first_pixel: range.start,
                headers: Vec::with_capacity(range_len),
                histogram: Vec::with_capacity(range_len * (setup.bins as usize + 1)),
                bins: setup.bins,
                bin_width_m: setup.bin_width_m,
            }),
            steady: options
                .keep_transient
                .then(|| Vec::with_capacity(range_len)),
            frames: options
                .keep_frames
                .then(|| Vec::with_capacity(range_len * frames_per_pixel as usize)),
            headers: options.keep_headers.then(|| Vec::with_capacity(range_len)),
        }
    }

    /// The tile's tracer headers, read back once when the render keeps them or hands the
    /// histograms on (the transient carries them too); None when neither.
    fn tile_headers(
        &self,
        ctx: &GpuContext,
        stages: &DeviceStages,
        options: &RenderOptions,
        count: u32,
    ) -> Result<Option<Vec<PixelHeader>>, GpuError> {
        let wanted =
            self.headers.is_some() || self.transient.is_some() || options.transient_sink.is_some();
        wanted
            .then(|| {
                read_back::<PixelHeader>(
                    ctx,
                    &stages.trace.headers,
                    0,
                    device_bytes::<PixelHeader>(count as u64),
                )
            })
            .transpose()
    }

    fn steady_of(&mut self, states: &[TraceState]) {
        if let Some(st) = self.steady.as_mut() {
            st.extend(states.iter().map(|st| st.steady_w - st.steady_c));
        }
    }

    /// The tile's histograms (with its `headers`, from [`Self::tile_headers`]), kept and
    /// handed to the transient sink.
    #[allow(clippy::too_many_arguments)]
    fn transient_of(
        &mut self,
        ctx: &GpuContext,
        stages: &DeviceStages,
        options: &RenderOptions,
        setup: &TransportSetup,
        tile_start: u32,
        count: u32,
        states: &[TraceState],
        headers: &Option<Vec<PixelHeader>>,
    ) -> Result<(), GpuError> {
        let Some(headers) = headers else {
            return Ok(());
        };
        if self.transient.is_none() && options.transient_sink.is_none() {
            return Ok(());
        }
        let stride = setup.bins as u64 + 1;
        let tile_transient = Transient {
            first_pixel: tile_start,
            headers: headers.clone(),
            histogram: read_back(
                ctx,
                &stages.trace.histogram,
                0,
                device_bytes::<HistogramBin>(count as u64 * stride),
            )?,
            bins: setup.bins,
            bin_width_m: setup.bin_width_m,
        };
        if let Some(sink) = &options.transient_sink {
            let tile_steady: Vec<f32> = states.iter().map(|st| st.steady_w - st.steady_c).collect();
            let mut f = sink
                .0
                .lock()
                .map_err(|_| GpuError::Sink("transient sink poisoned".into()))?;
            f(&tile_transient, &tile_steady).map_err(GpuError::Sink)?;
        }
        if let Some(tr) = self.transient.as_mut() {
            tr.headers.extend(tile_transient.headers);
            tr.histogram.extend(tile_transient.histogram);
        }
        Ok(())
    }

    fn frames_of(
        &mut self,
        ctx: &GpuContext,
        stages: &DeviceStages,
        count: u32,
    ) -> Result<(), GpuError> {
        if let Some(f) = self.frames.as_mut() {
            f.extend(read_back::<f32>(
                ctx,
                &stages.frames,
                0,
                device_bytes::<f32>(count as u64 * stages.frames_per_pixel as u64),
            )?);
        }
        Ok(())
    }
}
