//! The trace stage on the device: scene upload, the pipeline specialised for the
//! scene's effects (override constants: bounces, emitters, thin lens), the per-tile
//! histogram/header/state buffers, and the sample passes of one tile.

use std::ops::Range;
use std::time::Instant;

use beatnote_bvh::SceneBvh;
use beatnote_transport::reference::Transient;
use beatnote_transport::{TraceState, TransportSetup, sampling};

use crate::camera_lists::{CameraLists, camera_lists};
use crate::geometry::{
    BAKE_MAX_TRIANGLES, Binding, BvhRecords, GeometryRecords, RecordLayout, baked_traversal_wgsl,
    bind_numbered, bvh_records, record_constants,
};
use crate::layout::{HistogramBin, PixelHeader, TraceParams, device_bytes};
use crate::passes::{
    buffer_bytes, compile_on_first_use, pipeline_with_baked, read_back, scratch, storage, uniform,
};
use crate::shaders::{Build, Lanes};
use crate::stats::RenderStats;
use crate::strategy::Strategy;
use crate::timing::PassTimer;
use crate::wide::{WideGeometry, scene_node_count};
use crate::{GpuContext, GpuError, shaders};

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

/// The `@workgroup_size` of `main` in shaders/shared/lanes.wgsl and lanes_single.wgsl
/// (checked by the `layout` tests).
pub const TRACE_WORKGROUP: u32 = 64;

/// Lights and materials the uniform-buffer tables hold (60 KiB): `UNIFORM_LIGHTS` and
/// `UNIFORM_MATERIALS` in shaders/trace/bindings.wgsl (checked by the `layout` tests).
pub const UNIFORM_LIGHTS: usize = 256;
pub const UNIFORM_MATERIALS: usize = 3072;

/// Whether the trace stage reads `setup`'s lights and materials from the uniform-buffer
/// tables (cheaper on lavapipe) rather than from storage buffers (any number): the
/// CPU-adapter strategy's choice when they fit. The GPU strategy reads storage buffers.
pub fn tables_in_uniform(setup: &TransportSetup, strategy: Strategy) -> bool {
    strategy != Strategy::Gpu
        && setup.lights.len() <= UNIFORM_LIGHTS
        && setup.materials.len() <= UNIFORM_MATERIALS
}

/// The uniform tables' bytes: the lights, then the materials, each padded to its
/// capacity (zeros when the tables are not used: the binding is declared either way).
fn uniform_tables(setup: &TransportSetup, strategy: Strategy) -> Vec<u8> {
    let light = std::mem::size_of::<beatnote_transport::DeltaLight>();
    let material = std::mem::size_of::<beatnote_transport::SurfaceMaterial>();
    let mut bytes = vec![0u8; UNIFORM_LIGHTS * light + UNIFORM_MATERIALS * material];
    if tables_in_uniform(setup, strategy) {
        let l: &[u8] = bytemuck::cast_slice(&setup.lights);
        let m: &[u8] = bytemuck::cast_slice(&setup.materials);
        bytes[..l.len()].copy_from_slice(l);
        let at = UNIFORM_LIGHTS * light;
        bytes[at..at + m.len()].copy_from_slice(m);
    }
    bytes
}

/// Bytes of per-pixel trace memory besides the histogram: header + accumulator state +
/// bin range.
pub const TRACE_BYTES_PER_PIXEL: u64 =
    device_bytes::<PixelHeader>(1) + device_bytes::<TraceState>(1) + device_bytes::<BinRange>(1);

/// The bins of a pixel's histogram that may hold weight, as the tracer records them for
/// the modulation stage (`bin_ranges` in shaders/trace/bindings.wgsl and modulate.wgsl):
/// `[0xffffffff − lowest, highest + 1]`, `[0, 0]` for none, so that a cleared buffer
/// means "nothing yet" and the tracer merges with a plain max.
pub type BinRange = [u32; 2];

/// A range covering every bin of `bins` (+ the overflow bin): the modulation then loops
/// over the whole histogram, as it did before ranges existed (tests compare the two).
pub fn full_bin_range(bins: u32) -> BinRange {
    [u32::MAX, bins + 1]
}

/// Most lines the tracer sums phasors for itself: `MAX_PHASOR_LINES` in shaders/trace.wgsl
/// (checked by the `layout` tests).
pub const MAX_PHASOR_LINES: usize = 8;

/// Device bytes per pixel and line of the tracer's phasors: (re, im) and their Kahan
/// compensation, f32.
pub const PHASOR_BYTES: u64 = 16;

/// The CPU twin of the tracer's ranges: the bins of each pixel of `transient` with
/// nonzero weight or moment (what the modulation must read).
pub fn bin_ranges_of(transient: &Transient) -> Vec<BinRange> {
    (0..transient.headers.len())
        .map(|i| {
            let bins = transient.pixel_bins(i);
            let used = |b: &[f32; 2]| b[0] != 0.0 || b[1] != 0.0;
            match (bins.iter().position(used), bins.iter().rposition(used)) {
                (Some(lo), Some(hi)) => [!(lo as u32), hi as u32 + 1],
                _ => [0, 0],
            }
        })
        .collect()
}

pub(crate) struct TraceStage {
    pipeline: wgpu::ComputePipeline,
    params: TraceParams,
    uniform: wgpu::Buffer,
    group: wgpu::BindGroup,
    pub histogram: wgpu::Buffer,
    pub headers: wgpu::Buffer,
    pub states: wgpu::Buffer,
    /// Per pixel of the tile, its [`BinRange`].
    pub bin_ranges: wgpu::Buffer,
    /// Per pixel of the tile and line, its phasor (when `phasor_lines` > 0).
    pub phasors: wgpu::Buffer,
    /// Lines whose phasors the tracer sums (0: it writes histograms).
    pub phasor_lines: u32,
    status: wgpu::Buffer,
    /// Bytes of every buffer this stage allocated.
    pub bytes: u64,
    /// Triangles baked into the shader (0: the BVH).
    pub baked_triangles: u32,
    /// Of those, the ones the shadow test leaves out (they cannot block one).
    pub shadow_free_triangles: u32,
    /// Camera rays test candidate lists: their mean candidates per packet.
    pub camera_lists: Option<f64>,
    /// The wide BVH was the device's kept one ([`crate::wide::WideMemo`]).
    pub wide_bvh_reused: bool,
    spp: u32,
}

/// Loop iterations an invocation may start new samples within. lavapipe (llvmpipe)
/// silently ends the loops of a SIMD batch of 8 invocations after 65535 iterations per
/// dispatch, counted once per iteration of the batch. One ray per lane: the lanes'
/// loops may all run apart, and with every invocation under 2 × 4096 the batch stays
/// under 65535 whatever they do. Packets: every loop but the emitter search runs with
/// all lanes in step (uniform control flow), so the batch counts what each lane
/// counts, plus at most one iteration a path vertex where the lanes' binary searches
/// differ in depth — under 2 × (2 × 12288) = 49152. (Larger budgets were seen to change
/// a long render's bits: docs/performance.md, "Measurements behind the code"; tests/transport_invariance.rs holds the
/// renders.) Other drivers have no such limit.
pub fn iteration_budget(ctx: &GpuContext) -> u32 {
    match (is_llvmpipe(ctx), ctx.lanes) {
        (false, _) => 1 << 30,
        (true, Lanes::Single) => 4096,
        (true, _) => 12288,
    }
}

fn is_llvmpipe(ctx: &GpuContext) -> bool {
    ctx.adapter_info.name.to_lowercase().contains("llvmpipe")
}

/// The override constants of the trace pipeline for `setup` (SPEC §8: what the scene
/// does not ask for is compiled out) under `strategy` (resolved: not Auto).
pub fn trace_constants(
    setup: &TransportSetup,
    layout: RecordLayout,
    per_record: usize,
    lanes: Lanes,
    strategy: Strategy,
) -> Vec<(&'static str, f64)> {
    let has = |kind| setup.materials.iter().any(|m| m.kind == kind) as u32 as f64;
    let [bvh_in_uniform, record_triangles] = record_constants(layout, per_record);
    vec![
        ("MAX_BOUNCES", setup.max_bounces as f64),
        ("HAS_EMITTERS", setup.has_emitters() as u32 as f64),
        ("THIN_LENS", setup.camera.thin_lens as u32 as f64),
        ("LIGHT_COUNT", setup.lights.len() as f64),
        ("LIGHT0_AT_CAMERA", setup.light0_at_camera() as u32 as f64),
        (
            "HAS_SPOT",
            setup.lights.iter().any(|l| l.is_spot()) as u32 as f64,
        ),
        ("HAS_GGX", has(sampling::KIND_GGX)),
        ("HAS_MIRROR", has(sampling::KIND_MIRROR)),
        bvh_in_uniform,
        record_triangles,
        (
            "TABLES_IN_UNIFORM",
            tables_in_uniform(setup, strategy) as u32 as f64,
        ),
        ("PACKETS", (lanes != Lanes::Single) as u32 as f64),
    ]
}

/// The camera lists the trace stage uses for `traversal`, or None for the BVH: with
/// `Traversal::Auto` where they apply (the CPU-adapter strategy with subgroups of 8, direct
/// light, a pinhole, tiles of whole packets) and pay ([`CameraLists::pay`]);
/// `Traversal::CameraLists` forces them (an error where they do not apply).
fn camera_lists_for(
    ctx: &GpuContext,
    setup: &TransportSetup,
    records: &BvhRecords,
    range: Range<u32>,
    tile: u32,
    traversal: Traversal,
    strategy: Strategy,
) -> Result<Option<CameraLists>, GpuError> {
    let direct = !setup.path_traces();
    // A packet is 8 consecutive pixels of a tile: every tile must start a whole number
    // of packets past the range's start (the tiles the renderer chooses are whole
    // workgroups).
    let applies = strategy == Strategy::CpuAdapter
        && ctx.lanes == (Lanes::Subgroup { eight: true })
        && direct
        && !setup.camera.thin_lens
        && records.triangle_count() > 0
        && tile.is_multiple_of(crate::camera_lists::PACKET_PIXELS);
    match traversal {
        Traversal::CameraLists if !applies => Err(GpuError::InvalidOptions(
            "Traversal::CameraLists needs the CPU-adapter strategy on an adapter with \
             subgroups of 8 lanes (lavapipe), direct light (max_bounces = 1, no emitters), \
             a pinhole camera and tiles of a multiple of 8 pixels; use Traversal::Auto"
                .into(),
        )),
        Traversal::CameraLists => camera_lists(&setup.camera, records, range)
            .map(Some)
            .ok_or_else(|| {
                GpuError::TooLarge(format!(
                    "a camera list would hold more than {} candidates (or all more than {}); \
                     use Traversal::Auto",
                    crate::camera_lists::MAX_LIST_CAPACITY,
                    crate::camera_lists::MAX_CANDIDATES
                ))
            }),
        Traversal::Auto if applies => {
            Ok(camera_lists(&setup.camera, records, range).filter(CameraLists::pay))
        }
        _ => Ok(None),
    }
}

/// How the trace stage finds hits for `traversal`: true to bake every triangle into the
/// shader, false for the BVH (an error where `traversal` cannot be had).
fn bakes(
    traversal: Traversal,
    gpu_shaped: bool,
    path_tracing: bool,
    records: &BvhRecords,
) -> Result<bool, GpuError> {
    let count = records.triangle_count();
    match traversal {
        Traversal::Baked if gpu_shaped => Err(GpuError::InvalidOptions(
            "Traversal::Baked is the CPU-adapter strategy's; the GPU strategy always \
             traverses its wide BVH (use Traversal::Auto or Bvh, or Strategy::CpuAdapter)"
                .into(),
        )),
        _ if gpu_shaped => Ok(false),
        Traversal::Auto => Ok(path_tracing && records.bake_pays()),
        Traversal::Bvh => Ok(false),
        Traversal::Baked if count > BAKE_MAX_TRIANGLES => Err(GpuError::InvalidOptions(format!(
            "Traversal::Baked: the scene has {count} triangles and at most \
                 {BAKE_MAX_TRIANGLES} are baked into a shader; use Traversal::Auto or Bvh"
        ))),
        Traversal::Baked => Ok(true),
        Traversal::CameraLists => Ok(false),
    }
}

/// The trace stage's own buffers: the scene's tables and a tile's worth of per-pixel
/// output and state.
struct TraceBuffers {
    materials: wgpu::Buffer,
    lights: wgpu::Buffer,
    emitters: wgpu::Buffer,
    tables: wgpu::Buffer,
    histogram: wgpu::Buffer,
    phasors: wgpu::Buffer,
    headers: wgpu::Buffer,
    states: wgpu::Buffer,
    status: wgpu::Buffer,
    bin_ranges: wgpu::Buffer,
}

impl TraceBuffers {
    fn new(
        ctx: &GpuContext,
        setup: &TransportSetup,
        strategy: Strategy,
        tile: u32,
        phasor_lines: u32,
    ) -> Self {
        let stride = setup.bins as u64 + 1;
        // With phasors nothing is binned: a placeholder binding.
        let histogram_bytes = if phasor_lines > 0 {
            8
        } else {
            device_bytes::<HistogramBin>(tile as u64 * stride)
        };
        Self {
            materials: storage(ctx, "materials", &setup.materials, 1),
            lights: storage(ctx, "lights", &setup.lights, 1),
            emitters: storage(ctx, "emitters", &setup.emitters, 1),
            tables: wgpu::util::DeviceExt::create_buffer_init(
                &ctx.device,
                &wgpu::util::BufferInitDescriptor {
                    label: Some("trace_tables"),
                    contents: &uniform_tables(setup, strategy),
                    usage: wgpu::BufferUsages::UNIFORM,
                },
            ),
            histogram: scratch(ctx, "histogram", histogram_bytes),
            phasors: scratch(
                ctx,
                "phasors",
                (tile as u64 * phasor_lines as u64 * PHASOR_BYTES).max(PHASOR_BYTES),
            ),
            headers: scratch(ctx, "headers", device_bytes::<PixelHeader>(tile as u64)),
            states: scratch(ctx, "trace_states", device_bytes::<TraceState>(tile as u64)),
            status: scratch(ctx, "trace_status", 8),
            bin_ranges: scratch(ctx, "bin_ranges", device_bytes::<BinRange>(tile as u64)),
        }
    }

    fn bytes(&self) -> u64 {
        buffer_bytes(&[
            &self.materials,
            &self.lights,
            &self.emitters,
            &self.tables,
            &self.histogram,
            &self.headers,
            &self.states,
            &self.status,
            &self.bin_ranges,
            &self.phasors,
        ])
    }
}

/// The trace stage's uniform at the start of a render (the tile and sample fields are
/// set per dispatch).
fn initial_params(
    ctx: &GpuContext,
    setup: &TransportSetup,
    range: &Range<u32>,
    node_count: u32,
) -> TraceParams {
    let cam = &setup.camera;
    TraceParams {
        cam_pos: cam.position.into(),
        width: cam.width,
        cam_fwd: cam.forward.into(),
        height: cam.height,
        cam_right: cam.right.into(),
        spp: setup.spp,
        cam_up: cam.up.into(),
        sampling: if setup.center_sampling { 0 } else { 1 },
        lens_right: cam.lens_right.into(),
        focus_distance_m: cam.focus_distance_m,
        lens_up: cam.lens_up.into(),
        emitter_power: setup.emitter_power,
        tile_start: 0,
        tile_pixels: 0,
        bins: setup.bins,
        bin_width_m: setup.bin_width_m,
        origin_mode: setup.fixed_origin_quanta.is_some() as u32,
        fixed_origin_quanta: setup.fixed_origin_quanta.unwrap_or(0),
        light_count: setup.lights.len() as u32,
        node_count,
        seed: setup.seed,
        sample_begin: 0,
        sample_end: 0,
        emitter_count: setup.emitters.len() as u32,
        rr_start_bounce: setup.rr_start_bounce,
        first_dispatch: 0,
        iteration_budget: iteration_budget(ctx),
        kahan_one: 1.0,
        list_origin: range.start,
        sample_first: setup.first_sample,
        _pad: 0,
    }
}

/// The trace stage's bind group: bindings 0–13 in shaders/trace/bindings.wgsl's order,
/// then the wide BVH's two (GPU strategy) and the camera lists' (when used).
#[allow(clippy::too_many_arguments)]
fn bind_trace(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    uniform: &wgpu::Buffer,
    geometry: &GeometryRecords,
    buffers: &TraceBuffers,
    lines: &wgpu::Buffer,
    wide: Option<&WideGeometry>,
    list_buffer: Option<&wgpu::Buffer>,
) -> wgpu::BindGroup {
    use Binding::{Buffer, Texture};
    let b = buffers;
    bind_numbered(
        ctx,
        pipeline,
        &[
            Buffer(uniform),
            Texture(&geometry.view),
            Buffer(&b.materials),
            Buffer(&b.lights),
            Buffer(&b.emitters),
            Buffer(&b.histogram),
            Buffer(&b.headers),
            Buffer(&b.states),
            Buffer(&b.status),
            Buffer(&geometry.uniform),
            Buffer(&b.tables),
            Buffer(&b.bin_ranges),
            Buffer(lines),
            Buffer(&b.phasors),
        ]
        .into_iter()
        .chain(
            wide.iter()
                .flat_map(|w| [Buffer(&w.nodes), Buffer(&w.triangles)]),
        )
        .enumerate()
        .map(|(i, b)| (i as u32, b))
        .chain(list_buffer.map(|b| (crate::camera_lists::LISTS_BINDING, Buffer(b))))
        .collect::<Vec<_>>(),
    )
}

impl TraceStage {
    /// `lines` is the modulation stage's line table; with `phasor_lines` > 0 the tracer
    /// sums the phasors of its first `phasor_lines` lines instead of writing histograms.
    /// `range`: the pixels the stage will trace (the camera lists cover them).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        ctx: &GpuContext,
        setup: &TransportSetup,
        bvh: &SceneBvh,
        range: Range<u32>,
        tile: u32,
        traversal: Traversal,
        strategy: Strategy,
        lines: &wgpu::Buffer,
        phasor_lines: u32,
    ) -> Result<Self, GpuError> {
        let gpu_shaped = strategy == Strategy::Gpu;
        // The GPU strategy builds its stage without subgroups (any subgroup size), and
        // on llvmpipe keeps the one-lane loop budget.
        let ctx = &ctx.with_lanes(if gpu_shaped { Lanes::Single } else { ctx.lanes });
        // The GPU strategy traverses the wide BVH: the records are placeholders.
        let records = if gpu_shaped {
            BvhRecords::placeholder()
        } else {
            bvh_records(bvh)
        };
        let wide = WideGeometry::for_stage(ctx, bvh, gpu_shaped)?;
        let count = records.triangle_count();
        let bake = bakes(traversal, gpu_shaped, setup.path_traces(), &records)?;
        let lists = camera_lists_for(
            ctx,
            setup,
            &records,
            range.clone(),
            tile,
            traversal,
            strategy,
        )?;
        let shadow_free = if bake {
            crate::hull_faces::shadow_free_triangles(bvh, setup)
        } else {
            Vec::new()
        };
        let baked = bake.then(|| baked_traversal_wgsl(&records, &shadow_free));
        let layout = RecordLayout::for_records(&records);
        let geometry = GeometryRecords::with_layout(ctx, records, layout)?;
        let mut constants = trace_constants(
            setup,
            geometry.layout,
            geometry.per_record,
            ctx.lanes,
            strategy,
        );
        constants.push(("PHASOR_LINES", phasor_lines as f64));
        let build = if gpu_shaped {
            Build::Wide
        } else if let Some(l) = &lists {
            Build::CameraLists {
                capacity: crate::camera_lists::shader_capacity(l.longest()),
            }
        } else {
            Build::Records
        };
        let pipeline =
            pipeline_with_baked(ctx, &shaders::TRACE, baked.as_deref(), build, &constants)?;
        // Before the tile buffers exist: lavapipe's shader compile leaves its freed heap
        // in the allocator, which would otherwise stay under them.
        crate::context::release_freed_heap();
        let buffers = TraceBuffers::new(ctx, setup, strategy, tile, phasor_lines);
        let params = initial_params(
            ctx,
            setup,
            &range,
            scene_node_count(&geometry, wide.as_ref()),
        );
        let uniform = uniform(ctx, "trace_params", &params);
        let list_buffer = lists
            .as_ref()
            .map(|l| storage(ctx, "camera_lists", &l.texels, 1));
        let group = bind_trace(
            ctx,
            &pipeline,
            &uniform,
            &geometry,
            &buffers,
            lines,
            wide.as_ref(),
            list_buffer.as_ref(),
        );
        let bytes = geometry.bytes
            + wide.as_ref().map_or(0, |w| w.bytes)
            + list_buffer.as_ref().map_or(0, |b| b.size())
            + buffer_bytes(&[&uniform])
            + buffers.bytes();
        let TraceBuffers {
            histogram,
            phasors,
            headers,
            states,
            status,
            bin_ranges,
            ..
        } = buffers;
        Ok(Self {
            pipeline,
            params,
            uniform,
            group,
            histogram,
            headers,
            states,
            bin_ranges,
            phasors,
            phasor_lines,
            status,
            bytes,
            baked_triangles: if bake { count as u32 } else { 0 },
            shadow_free_triangles: shadow_free.iter().filter(|&&f| f).count() as u32,
            camera_lists: lists.as_ref().map(CameraLists::mean_candidates),
            wide_bvh_reused: wide.as_ref().is_some_and(|w| w.reused),
            spp: setup.spp,
        })
    }

    /// Compiles the trace pipeline on the driver if it has never run
    /// ([`compile_on_first_use`]: the stage's uniform still says 0 pixels here).
    pub fn compile_on_first_use(&self, ctx: &GpuContext) -> Result<bool, GpuError> {
        debug_assert_eq!(self.params.tile_pixels, 0, "before the first tile");
        compile_on_first_use(ctx, &self.pipeline, &self.group)
    }

    /// Traces every sample of pixels `tile_start .. tile_start + count`, in passes of
    /// `samples_per_pass` samples; a pass is dispatched again until every pixel has
    /// finished it (the shader stops early when its loop budget runs out).
    /// `progress` receives the samples done in this tile; `timer` times every pass.
    #[allow(clippy::too_many_arguments)]
    pub fn run_tile(
        &mut self,
        ctx: &GpuContext,
        tile_start: u32,
        count: u32,
        samples_per_pass: u32,
        stats: &mut RenderStats,
        timer: &mut PassTimer,
        progress: &mut dyn FnMut(u32),
    ) -> Result<(), GpuError> {
        self.params.tile_start = tile_start;
        self.params.tile_pixels = count;
        self.params.first_dispatch = 1;
        let stride = self.params.bins as u64 + 1;
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        if self.phasor_lines == 0 {
            let bytes = device_bytes::<HistogramBin>(count as u64 * stride);
            enc.clear_buffer(&self.histogram, 0, Some(bytes));
        }
        enc.clear_buffer(
            &self.bin_ranges,
            0,
            Some(device_bytes::<BinRange>(count as u64)),
        );
        ctx.queue.submit([enc.finish()]);
        // Absolute sample indices: this render's run of the pixel's sample sequence.
        let first = self.params.sample_first;
        let end = first + self.spp;
        let mut s = first;
        while s < end || s == first {
            self.params.sample_begin = s;
            self.params.sample_end = (s + samples_per_pass).min(end);
            loop {
                let t = Instant::now();
                ctx.queue
                    .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&self.params));
                let mut enc = ctx.device.create_command_encoder(&Default::default());
                enc.clear_buffer(&self.status, 0, None);
                {
                    let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: None,
                        timestamp_writes: timer.writes(ctx, "trace")?,
                    });
                    pass.set_pipeline(&self.pipeline);
                    pass.set_bind_group(0, &self.group, &[]);
                    pass.dispatch_workgroups(count.div_ceil(TRACE_WORKGROUP), 1, 1);
                }
                ctx.queue.submit([enc.finish()]);
                let status: Vec<u32> = read_back(ctx, &self.status, 0, 8)?;
                stats.add("trace", t.elapsed().as_secs_f64(), 1);
                self.params.first_dispatch = 0;
                if status[1] != 0 {
                    return Err(GpuError::TooLarge(format!(
                        "a path needed more than {} loop iterations in one dispatch (BVH traversal \
                         and bounces); lavapipe ends loops after 65535 iterations per 8 pixels, so \
                         the result could be wrong. Reduce integrator.max_bounces or simplify the scene",
                        self.params.iteration_budget
                    )));
                }
                if status[0] == 0 {
                    break;
                }
            }
            progress(self.params.sample_end - first);
            s = self.params.sample_end.max(first + 1);
        }
        Ok(())
    }

    /// The accumulator states of the first `count` pixels of the tile.
    pub fn read_states(&self, ctx: &GpuContext, count: u32) -> Result<Vec<TraceState>, GpuError> {
        read_back(
            ctx,
            &self.states,
            0,
            device_bytes::<TraceState>(count as u64),
        )
    }
}
