// Stage 1's data (part of trace.wgsl's stage): its parameters, the per-pixel records it
// keeps between dispatches, the bindings, and the light and material tables.

// Host twin: beatnote_gpu::layout::TraceParams.
struct TraceParams {
    cam_pos: vec3<f32>,
    width: u32,
    cam_fwd: vec3<f32>,
    height: u32,
    // Right and up axes scaled by tan(fov/2) and tan(fov/2)·height/width.
    cam_right: vec3<f32>,
    spp: u32,
    cam_up: vec3<f32>,
    // 0: pixel centre, 1: jittered (R2 rotated per pixel).
    sampling: u32,
    // Unit right/up scaled by the aperture radius.
    lens_right: vec3<f32>,
    focus_distance_m: f32,
    lens_up: vec3<f32>,
    // Σ area·radiance of the emitters.
    emitter_power: f32,
    tile_start: u32,
    tile_pixels: u32,
    bins: u32,
    bin_width_m: f32,
    // 0: first hit, 1: fixed.
    origin_mode: u32,
    fixed_origin_quanta: u32,
    light_count: u32,
    node_count: u32,
    seed: vec2<u32>,
    sample_begin: u32,
    sample_end: u32,
    emitter_count: u32,
    rr_start_bounce: u32,
    // 1 on the tile's first dispatch: initialise every pixel's header and state.
    first_dispatch: u32,
    // Stop starting samples once this invocation has run this many loop iterations;
    // more than twice as many is reported (lavapipe may have cut a loop short).
    iteration_budget: u32,
    // 1.0, opaque to the compiler: Kahan's compensation (t − s) − y is algebraically
    // zero, and lavapipe's optimiser folds it away unless t is written t·kahan_one.
    kahan_one: f32,
    // The first pixel of the render's range: camera list k holds pixels list_origin + 8k ..
    // (shared/lists.wgsl).
    list_origin: u32,
    // Samples sample_first .. sample_first + spp are this render's (a scene in motion
    // traces each piece of an exposure with its own share of the pixel's samples).
    sample_first: u32,
    pad2: u32,
}

// Host twin: beatnote_transport::DeltaLight.
struct Light {
    position: vec3<f32>,
    intensity_w_sr: f32,
    // Spot axis; zero for a point light.
    direction: vec3<f32>,
    // Spot: cos of the cutoff half-angle; point: -2.
    cos_cutoff: f32,
    cos_beam: f32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// Host twin: beatnote_transport::Emitter.
struct Emitter {
    v0: vec3<f32>,
    cdf: f32,
    v1: vec3<f32>,
    area_m2: f32,
    v2: vec3<f32>,
    radiance_w_m2_sr: f32,
}

// Host twin: beatnote_transport::TraceState.
struct TraceState {
    // Two pending sums, slot = bin parity (a pixel straddling two bins never flushes).
    pending_bin: vec2<u32>,
    pending_w: vec2<f32>,
    pending_c: vec2<f32>,
    pending_m: vec2<f32>,
    steady_w: f32,
    steady_c: f32,
    rays: u32,
    // The next sample to trace.
    next_sample: u32,
}

@group(0) @binding(0) var<uniform> params: TraceParams;
@group(0) @binding(1) var bvh_tex: texture_2d<u32>;
@group(0) @binding(2) var<storage, read> materials: array<Material>;
@group(0) @binding(3) var<storage, read> lights: array<Light>;
@group(0) @binding(4) var<storage, read> emitters: array<Emitter>;
@group(0) @binding(5) var<storage, read_write> histogram: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> headers: array<PixelHeader>;
@group(0) @binding(7) var<storage, read_write> states: array<TraceState>;
// [0]: some pixel has samples of this pass left (dispatch again); [1]: some invocation
// ran past twice its iteration budget.
@group(0) @binding(8) var<storage, read_write> status: array<atomic<u32>, 2>;
@group(0) @binding(9) var<uniform> bvh_uniform: array<vec4<u32>, GEOMETRY_UNIFORM_TEXELS>;
@group(0) @binding(10) var<uniform> tables: SceneTables;
// Per pixel of the tile, the bins the tracer wrote: (0xffffffff − lowest, highest + 1);
// (0, 0) when none (the host clears it with the histogram). The modulation stage loops
// over that range only: a direct-light pixel's returns span a few of thousands of bins.
// Host twin: beatnote_gpu::trace::BinRange.
@group(0) @binding(11) var<storage, read_write> bin_ranges: array<vec2<u32>>;
// PHASOR_LINES > 0: the lines (shared/phase.wgsl; the modulation stage's table) and, per
// pixel of the tile and line, the phasor Σ w·e^{−iφ} with its Kahan compensation
// (re, im, c_re, c_im). Host twin: beatnote_gpu::trace::PHASOR_BYTES.
@group(0) @binding(12) var<storage, read> phasor_lines: array<Line>;
@group(0) @binding(13) var<storage, read_write> phasors: array<vec4<f32>>;
// The GPU strategy's wide BVH (shared/wide.wgsl); the CPU-adapter build does not use
// them (and binds nothing here).
@group(0) @binding(14) var<storage, read> wide_nodes: array<vec4<u32>>;
@group(0) @binding(15) var<storage, read> wide_triangles: array<vec4<u32>>;

// The lights and materials live in `tables` (a uniform buffer) instead of the storage
// buffers when they fit: on lavapipe a storage load runs lane by lane with a bounds
// check, and the light and material reads of every path vertex are a visible part of a
// direct-light render (docs/performance.md, "Measurements behind the code"). A specialisation, like BVH_IN_UNIFORM.
override TABLES_IN_UNIFORM: bool = false;
// Host twin: beatnote_gpu::trace::{UNIFORM_LIGHTS, UNIFORM_MATERIALS}
// (256 · 48 B + 3072 · 16 B = 60 KiB of the 64 KiB a uniform binding may hold).
const UNIFORM_LIGHTS: u32 = 256u;
const UNIFORM_MATERIALS: u32 = 3072u;

struct SceneTables {
    lights: array<Light, UNIFORM_LIGHTS>,
    materials: array<Material, UNIFORM_MATERIALS>,
}

fn light_at(l: u32) -> Light {
    if TABLES_IN_UNIFORM {
        return tables.lights[l];
    }
    return lights[l];
}

fn material_at(m: u32) -> Material {
    if TABLES_IN_UNIFORM {
        return tables.materials[m];
    }
    return materials[m];
}
