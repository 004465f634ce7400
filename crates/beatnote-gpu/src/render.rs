//! One render: upload the scene, then per tile trace → modulate → decode, and read
//! the decoded image back. Tiles bound the histogram memory whatever the resolution ×
//! bins; each tile's histograms are consumed before the next tile is traced.

use std::time::Instant;

use beatnote_bvh::SceneBvh;
use beatnote_sensor::frames::SensorModel;
use beatnote_sensor::phase::PhaseKey;
use beatnote_transport::reference::Transient;
use beatnote_transport::{PixelHeader, TransportSetup};
use bytemuck::Pod;
use wgpu::util::DeviceExt;

use crate::layout::*;
use crate::noise::NoiseStage;
use crate::timing::PassTimer;
use crate::trace::{TRACE_BYTES_PER_PIXEL, TraceStage, bin_ranges_of, full_bin_range};
use crate::{GpuContext, GpuError, shaders};

const WORKGROUP: u32 = 64;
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

/// How the tracer finds a ray's closest hit and its shadow rays' blockers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Traversal {
    /// Path tracing in a scene where it pays ([`crate::geometry::BvhRecords::bake_pays`]:
    /// small enclosures) tests every triangle, baked into the shader; otherwise the BVH.
    /// Direct-light renders always use the BVH: their packets of camera rays are coherent.
    #[default]
    Auto,
    /// The BVH, always (tests compare the two: the same bits).
    Bvh,
    /// Every triangle baked into the shader, whatever the estimate says (direct light
    /// too; to measure the choice): an error past [`crate::geometry::BAKE_MAX_TRIANGLES`].
    Baked,
    /// Camera rays test their packet's candidate list ([`crate::camera_lists`]) whatever
    /// the estimate says; `Auto` does so in direct-light pinhole renders on lavapipe when
    /// the lists are short. An error where they do not apply.
    CameraLists,
}

/// How the trace stage is shaped for the adapter it runs on. Both strategies give the
/// same bits (tests compare them with each other and with the CPU twin on lavapipe).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Strategy {
    /// `BEATNOTE_STRATEGY` when set (`cpu-adapter` or `gpu`), else by the adapter's type:
    /// [`Strategy::CpuAdapter`] on a CPU adapter (lavapipe, WARP), [`Strategy::Gpu`] on
    /// every other.
    #[default]
    Auto,
    /// Shaped for llvmpipe, a GPU emulated on CPU cores with SIMD batches of 8 lanes:
    /// packets of 8 rays that share every node fetch (subgroups), the BVH2 records in a
    /// 64 KiB uniform buffer or a texture (storage loads go lane by lane there), small
    /// path-traced enclosures baked into the shader ([`Traversal`]), lights and
    /// materials in uniform tables, and loop budgets against llvmpipe's limit of 65535
    /// loop iterations per dispatch.
    CpuAdapter,
    /// Shaped for GPUs: one ray per invocation through a compressed wide BVH
    /// ([`crate::wide`]) in storage buffers, no subgroup operations (any subgroup size),
    /// no baked triangles, storage-buffer tables; dispatches of at most
    /// `PATHS_PER_DISPATCH` camera paths, so that a dispatch's length is bounded (against
    /// desktop drivers' watchdogs; not yet timed on a discrete GPU). Forced onto
    /// llvmpipe (tests), it keeps the loop budget the driver needs.
    Gpu,
}

impl Strategy {
    /// `auto`, `cpu-adapter` or `gpu`.
    pub fn parse(name: &str) -> Result<Self, String> {
        match name.trim().to_ascii_lowercase().as_str() {
            "auto" | "" => Ok(Self::Auto),
            "cpu-adapter" | "cpu" => Ok(Self::CpuAdapter),
            "gpu" => Ok(Self::Gpu),
            other => Err(format!(
                "unknown trace strategy `{other}`; use auto, cpu-adapter or gpu"
            )),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::CpuAdapter => "cpu-adapter",
            Self::Gpu => "gpu",
        }
    }

    /// The strategy a render on `ctx` runs ([`Strategy::Auto`] resolved).
    pub fn resolve(self, ctx: &GpuContext) -> Result<Self, GpuError> {
        if self != Self::Auto {
            return Ok(self);
        }
        if let Ok(name) = std::env::var("BEATNOTE_STRATEGY") {
            let s = Self::parse(&name)
                .map_err(|e| GpuError::InvalidOptions(format!("BEATNOTE_STRATEGY: {e}")))?;
            if s != Self::Auto {
                return Ok(s);
            }
        }
        Ok(if ctx.adapter_info.device_type == wgpu::DeviceType::Cpu {
            Self::CpuAdapter
        } else {
            Self::Gpu
        })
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

/// What one pipeline stage cost over the whole render. A stage that did not run has
/// no entry.
#[derive(Debug, Clone, PartialEq)]
pub struct StageStats {
    pub name: &'static str,
    /// Host wall time, submission to completion.
    pub seconds: f64,
    /// Compute passes dispatched (0 for the stages that only copy: upload, readback).
    pub dispatches: u32,
    /// Device time of the stage's compute passes, from GPU timestamp queries; None
    /// where the adapter has no timestamps, or the stage runs no compute pass.
    pub gpu_seconds: Option<f64>,
    /// Bytes of the device buffers allocated for this stage (its inputs that another
    /// stage produced are billed to that stage: the histograms to trace, the frames to
    /// modulate).
    pub device_bytes: u64,
}

#[derive(Debug, Clone, Default)]
pub struct RenderStats {
    pub stages: Vec<StageStats>,
    pub tiles: u32,
    pub tile_pixels: u32,
    /// Camera paths traced (pixels × spp).
    pub paths: u64,
    /// Rays traced (counted on the device: camera, continuation and shadow rays).
    pub rays: u64,
    /// Same as `rays` (kept for callers of the direct-light tracer, which estimated it).
    pub rays_upper_bound: u64,
    /// Bytes of every device buffer the trace stage allocated (scene, tile histograms,
    /// headers, accumulator states).
    pub trace_device_bytes: u64,
    /// Bytes of histogram storage on the device.
    pub histogram_bytes: u64,
    /// Triangles baked into the trace shader ([`Traversal::Auto`]); 0: the BVH.
    pub baked_triangles: u32,
    /// Camera rays tested candidate lists ([`Traversal::CameraLists`]): their mean
    /// candidates per packet of 8 pixels; None: the BVH (or baked triangles).
    pub camera_lists: Option<f64>,
    /// Lines whose phasors the tracer summed itself (0: it wrote histograms).
    pub phasor_lines: u32,
    /// The strategy the trace stage ran ([`Strategy::Auto`] resolved).
    pub strategy: Strategy,
    /// Sample–light pairs that fell past the last bin.
    pub overflow_samples: u64,
    /// Traces a scene in motion took, each of the scene at one instant (0: static).
    pub motion_traces: u32,
    /// Pieces each exposure of a scene in motion was cut into.
    pub motion_pieces: u32,
    pub seconds: f64,
}

impl RenderStats {
    /// Adds `seconds` of host time and `dispatches` compute passes to stage `name`.
    pub fn add(&mut self, name: &'static str, seconds: f64, dispatches: u32) {
        match self.stages.iter_mut().find(|s| s.name == name) {
            Some(s) => {
                s.seconds += seconds;
                s.dispatches += dispatches;
            }
            None => self.stages.push(StageStats {
                name,
                seconds,
                dispatches,
                gpu_seconds: None,
                device_bytes: 0,
            }),
        }
    }

    /// Adds another render's work to this one's (a scene in motion is several traces):
    /// stage times and passes, rays, paths and overflow; device bytes are the larger.
    pub fn absorb(&mut self, other: &RenderStats) {
        for s in &other.stages {
            self.add(s.name, s.seconds, s.dispatches);
            let mine = self
                .stages
                .iter_mut()
                .find(|m| m.name == s.name)
                .expect("added above");
            mine.device_bytes = mine.device_bytes.max(s.device_bytes);
            mine.gpu_seconds = match (mine.gpu_seconds, s.gpu_seconds) {
                (None, None) => None,
                (a, b) => Some(a.unwrap_or(0.0) + b.unwrap_or(0.0)),
            };
        }
        self.tiles += other.tiles;
        self.tile_pixels = self.tile_pixels.max(other.tile_pixels);
        self.paths += other.paths;
        self.rays += other.rays;
        self.rays_upper_bound += other.rays_upper_bound;
        self.trace_device_bytes = self.trace_device_bytes.max(other.trace_device_bytes);
        self.histogram_bytes = self.histogram_bytes.max(other.histogram_bytes);
        self.baked_triangles = self.baked_triangles.max(other.baked_triangles);
        self.camera_lists = self.camera_lists.or(other.camera_lists);
        self.phasor_lines = self.phasor_lines.max(other.phasor_lines);
        self.strategy = other.strategy;
        self.overflow_samples += other.overflow_samples;
    }

    /// Records the device bytes of stage `name`, if it ran.
    fn set_device_bytes(&mut self, name: &str, bytes: u64) {
        if let Some(s) = self.stages.iter_mut().find(|s| s.name == name) {
            s.device_bytes = bytes;
        }
    }
}

/// Bytes of `buffers`, as allocated.
pub(crate) fn buffer_bytes(buffers: &[&wgpu::Buffer]) -> u64 {
    buffers.iter().map(|b| b.size()).sum()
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

pub(crate) fn storage<T: Pod>(
    ctx: &GpuContext,
    label: &str,
    data: &[T],
    min_items: usize,
) -> wgpu::Buffer {
    // Zero-sized bindings are invalid: pad empty inputs with zeroed items.
    let mut bytes = bytemuck::cast_slice::<T, u8>(data).to_vec();
    let min = min_items.max(1) * std::mem::size_of::<T>();
    if bytes.len() < min {
        bytes.resize(min, 0);
    }
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: &bytes,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
        })
}

pub(crate) fn scratch(ctx: &GpuContext, label: &str, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(16),
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

pub(crate) fn uniform<T: Pod>(ctx: &GpuContext, label: &str, value: &T) -> wgpu::Buffer {
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::bytes_of(value),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        })
}

/// Copies `bytes` of `buffer` (from `offset`) back to the host.
pub(crate) fn read_back<T: Pod>(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    offset: u64,
    bytes: u64,
) -> Result<Vec<T>, GpuError> {
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: bytes.max(4),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(buffer, offset, &staging, 0, bytes);
    ctx.queue.submit([enc.finish()]);
    let slice = staging.slice(..bytes);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    wait(ctx)?;
    rx.recv()
        .map_err(|_| GpuError::Readback("map callback never ran".into()))?
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    let view = slice
        .get_mapped_range()
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    // cast_slice needs alignment the mapping does not promise: copy bytewise.
    let data = bytemuck::pod_collect_to_vec::<u8, T>(&view);
    drop(view);
    staging.unmap();
    Ok(data)
}

pub(crate) fn wait(ctx: &GpuContext) -> Result<(), GpuError> {
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Device(e.to_string()))?;
    Ok(())
}

pub(crate) struct Pipelines {
    pub modulate: wgpu::ComputePipeline,
    pub decode: wgpu::ComputePipeline,
}

pub(crate) fn pipeline(
    ctx: &GpuContext,
    stage: &shaders::StageSource,
) -> Result<wgpu::ComputePipeline, GpuError> {
    pipeline_with_constants(ctx, stage, &[])
}

/// A pipeline with its `override` constants set (pipeline specialisation).
pub(crate) fn pipeline_with_constants(
    ctx: &GpuContext,
    stage: &shaders::StageSource,
    constants: &[(&str, f64)],
) -> Result<wgpu::ComputePipeline, GpuError> {
    pipeline_with_baked(ctx, stage, None, shaders::Build::Records, constants)
}

/// The same, with `baked` triangles (the generated `traverse_baked`,
/// [`crate::geometry::baked_traversal_wgsl`]) in a stage that traverses; such a stage's
/// `BAKED` constant says whether they were given. `build`: what else the stage's text
/// carries (the GPU strategy's wide-BVH traversal, camera lists).
pub(crate) fn pipeline_with_baked(
    ctx: &GpuContext,
    stage: &shaders::StageSource,
    baked: Option<&str>,
    build: shaders::Build,
    constants: &[(&str, f64)],
) -> Result<wgpu::ComputePipeline, GpuError> {
    let mut constants = constants.to_vec();
    if stage.traverses {
        constants.push(("BAKED", baked.is_some() as u32 as f64));
    }
    if stage.uses_lanes {
        let eight = ctx.lanes == (shaders::Lanes::Subgroup { eight: true });
        constants.push(("LANES_EIGHT", eight as u32 as f64));
    }
    // Built before on this device (same stage, lanes, baked triangles and constants):
    // the same pipeline. The baked text is hashed whole, the constants printed exactly.
    let key = {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        baked.hash(&mut h);
        let constants: Vec<String> = constants
            .iter()
            .map(|(n, v)| format!("{n}={:016x}", v.to_bits()))
            .collect();
        format!(
            "{}|{:?}|{:016x}|{build:?}|{}",
            stage.name,
            ctx.lanes,
            h.finish(),
            constants.join(",")
        )
    };
    if let Some(p) = ctx.built.lock().expect("pipeline memo").get(&key) {
        return Ok(p);
    }
    // naga first: its errors point at the shader source; wgpu's only say "invalid".
    stage
        .validate_with(ctx.lanes, baked, build)
        .map_err(GpuError::Shader)?;
    let module = ctx
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(stage.name),
            source: wgpu::ShaderSource::Wgsl(stage.source_with(ctx.lanes, baked, build).into()),
        });
    let pipeline = ctx
        .device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(stage.name),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            },
            cache: ctx.pipeline_cache.as_ref().map(|store| {
                store.mark_used();
                &store.cache
            }),
        });
    (ctx.built.lock().expect("pipeline memo")).insert(key, pipeline.clone());
    Ok(pipeline)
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

pub(crate) fn bind(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    })
}

/// Submits one untimed compute pass.
pub(crate) fn dispatch(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    group: &wgpu::BindGroup,
    invocations: u32,
) {
    dispatch_timed(ctx, pipeline, group, invocations, None);
}

/// Submits one compute pass, timed when `timestamp_writes` is given.
pub(crate) fn dispatch_timed(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    group: &wgpu::BindGroup,
    invocations: u32,
    timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
) {
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: None,
            timestamp_writes,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.dispatch_workgroups(invocations.div_ceil(WORKGROUP), 1, 1);
    }
    ctx.queue.submit([enc.finish()]);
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
    let noise = NoiseStage::new(ctx, sensor, setup.seed, &frames)?;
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
        {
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
    stats.set_device_bytes("decode", decode_bytes);
    let t = Instant::now();
    let readback_bytes = range_len as u64 * std::mem::size_of::<DecodedPixel>() as u64;
    let pixels: Vec<DecodedPixel> = read_back(
        ctx,
        &decoded,
        range.start as u64 * std::mem::size_of::<DecodedPixel>() as u64,
        readback_bytes,
    )?;
    stats.add("readback", t.elapsed().as_secs_f64(), 0);
    // read_back's staging buffer.
    stats.set_device_bytes("readback", readback_bytes.max(4));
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
