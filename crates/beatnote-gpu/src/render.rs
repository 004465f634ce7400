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

use std::time::Instant;

use beatnote_bvh::SceneBvh;
use beatnote_sensor::frames::SensorModel;
use beatnote_transport::reference::Transient;
use beatnote_transport::{PixelHeader, TransportSetup};

use crate::kernels::*;
use crate::layout::*;
use crate::noise::NoiseStage;
pub use crate::stats::{RenderStats, StageStats};
pub use crate::strategy::Strategy;
use crate::timing::PassTimer;
pub use crate::trace::Traversal;
use crate::trace::{TraceStage, full_bin_range};
use crate::{GpuContext, GpuError};
pub use partial::{decode_frames, modulate_and_decode};
use stages::{DecodeStage, check_modulate_loop, modulate_pipeline, modulation_tables};
pub use tiles::choose_tile_pixels;
use tiles::tile_pixels_for;
use tracer_output::phasor_lines;
pub use tracer_output::{TransportOutput, phasors_pay};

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
    let scope = ValidationScope::push(ctx);
    let phasor_lines = phasor_lines(options, setup, sensor)?;
    let modulate = modulate_pipeline(ctx, sensor, phasor_lines > 0)?;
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
    if phasor_lines == 0 {
        check_modulate_loop(ctx, sensor, setup.bins)?;
    }
    // Written per tile (its pixel count).
    let (mod_uniform, mod_group) = modulation.bind(
        ctx,
        &modulate,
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
    // No decode for a render that stops at the frames: its sensor may hold only the
    // frames one trace records (a piece of a scene in motion).
    let decode = if options.frames_only {
        None
    } else {
        Some(DecodeStage::new(
            ctx, setup, sensor, &frames, &headers, range.end,
        )?)
    };
    let modulate_bytes =
        buffer_bytes(&[&frames, &modulation.lines, &modulation.coeff, &mod_uniform]);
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
        dispatch_timed(ctx, &modulate, &mod_group, count, writes);
        wait(ctx)?;
        stats.add("modulate", t.elapsed().as_secs_f64(), 1);
        if let Some(noise) = &noise {
            let t = Instant::now();
            noise.run_tile(ctx, tile_start, count, &mut timer)?;
            wait(ctx)?;
            stats.add("noise", t.elapsed().as_secs_f64(), noise.dispatches());
        }
        if let Some(decode) = &decode {
            let t = Instant::now();
            decode.run(ctx, tile_start, count, &mut timer)?;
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
    if let Some(decode) = &decode {
        stats.set_device_bytes("decode", decode.bytes);
        let t = Instant::now();
        let readback_bytes = range_len as u64 * std::mem::size_of::<DecodedPixel>() as u64;
        pixels = read_back(
            ctx,
            &decode.decoded,
            range.start as u64 * std::mem::size_of::<DecodedPixel>() as u64,
            readback_bytes,
        )?;
        stats.add("readback", t.elapsed().as_secs_f64(), 0);
        // read_back's staging buffer.
        stats.set_device_bytes("readback", readback_bytes.max(4));
    }
    scope.pop()?;
    stats.paths = range_len as u64 * setup.spp as u64;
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
