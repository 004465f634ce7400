// Stage 1 — transient path tracer. One invocation owns one pixel of the tile and
// accumulates its samples in order, so no atomics are needed and the sums are
// deterministic. Writes the pixel's path-length histogram (SPEC §3): bins of
// (Σw, Σw·(L − L_b)) from the per-pixel origin, plus an overflow bin at index `bins`.
//
// Estimator: unidirectional path tracing; at every non-mirror vertex next-event
// estimation to every point/spot light and to one emissive triangle chosen by power
// (MIS with BSDF sampling, power heuristic); at most MAX_BOUNCES reflections; Russian
// roulette from rr_start_bounce reflections on. Path length relative to the pixel's
// origin L0: ((t0 + last segment) − L0) + Σ middle segments, so the large parts cancel
// before the middle of an indirect path is added, and a direct path is exactly what the
// direct-light tracer computed.
//
// Contributions are summed in registers (two Kahan-summed pending bins, slot = bin
// parity) and a bin is written only when a contribution lands elsewhere; the pending
// sums live in `states` between dispatches, so the output does not depend on how
// samples are batched or where a dispatch stops.
// CPU twin: crates/beatnote-transport/src/reference.rs.
// With PHASOR_LINES > 0 the pixel keeps no histogram: every contribution is added
// straight to the phasor of each emitted line that reaches the detector, at its own exact
// path (the fixed-point phase of the modulation stage, with the sample's own residual
// instead of its bin's mean), and the modulation stage only turns those into frames.
// This file: the camera rays, the histogram origin, the paths and the entry's loop. The
// rest of the stage: trace/bindings.wgsl (parameters, bindings, tables),
// trace/accumulate.wgsl (pending bins, histogram, phasors), trace/lights.wgsl
// (next-event estimation).
// Prepended: shared/random.wgsl, shared/geometry.wgsl, shared/sampling.wgsl,
// shared/phase.wgsl, shared/pixel.wgsl; appended: the three trace/ files, then
// the scene's baked triangles (or shared/baked_none.wgsl), shared/wide.wgsl (GPU
// strategy; else shared/wide_none.wgsl), shared/lists.wgsl (camera rays against
// candidate lists; else shared/lists_none.wgsl) and shared/lanes.wgsl (or
// lanes_single.wgsl), which holds the entry point.

// Effects are opt-in (SPEC §8): these specialise the pipeline, so a direct-light render
// of a scene without emitters or lens runs none of that code.
// Reflections per path (1: direct light only).
override MAX_BOUNCES: u32 = 1u;
// Some triangle emits: sample area lights, add emission seen along paths.
override HAS_EMITTERS: bool = false;
// Thin lens (aperture > 0).
override THIN_LENS: bool = false;
// Number of point/spot lights (constant, so light loops unroll).
override LIGHT_COUNT: u32 = 1u;
// Light 0 sits at a pinhole camera: the camera ray's hit needs no shadow ray toward it.
override LIGHT0_AT_CAMERA: bool = false;
// Some light is a spot.
override HAS_SPOT: bool = false;
// The device has subgroups (shared/lanes.wgsl): direct-light renders trace packets.
override PACKETS: bool = false;
// Lines whose phasors the tracer accumulates instead of writing a histogram (0: write
// the histogram). At most MAX_PHASOR_LINES.
override PHASOR_LINES: u32 = 0u;
const MAX_PHASOR_LINES: u32 = 8u;

// Direct-light renders trace their camera and shadow rays as packets of neighbouring
// pixels (trace_ray_packet). That needs uniform control flow where rays are traced:
// every lane runs the same samples in step (lane 0 decides the loop), lanes past the end
// of the tile run along as ghosts that write nothing, and a lane with no ray to trace
// follows the packet instead of skipping the call.
override PACKET_RAYS: bool = PACKETS && MAX_BOUNCES == 1u && !HAS_EMITTERS;
// Path tracing with subgroups runs in uniform control flow too: every lane takes a step
// of its path in every iteration (a lane without a path follows), so that its rays are
// traced as packets: the shadow rays, which all head for the same few lights, share
// most nodes; bounce rays scatter, and as packets they cost about what they cost one
// per lane (docs/performance.md, "Measurements behind the code").
override PATH_PACKETS: bool = PACKETS && !PACKET_RAYS;

const PATH_QUANTA_PER_M: f32 = 1048576.0;
// R2 low-discrepancy sequence (Roberts 2018).
const R2: vec2<f32> = vec2<f32>(0.75487766624669276, 0.56984029099805327);
const NO_ORIGIN: u32 = 0xffffffffu;
const NO_BIN: u32 = 0xffffffffu;
// Random-number dimensions; host twin: beatnote_transport::random.
const DIM_PIXEL_ROTATION: u32 = 0u;
const DIM_LENS: u32 = 1u;

// This invocation's pixel: header, accumulator state, first histogram entry.
var<private> hdr: PixelHeader;
var<private> st: TraceState;
var<private> hist_base: u32;
var<private> bin_range: vec2<u32>;
var<private> phasor_acc: array<vec4<f32>, MAX_PHASOR_LINES>;
// phasor_lines, read once per invocation: on lavapipe a storage load runs lane by lane
// with a bounds check, too slow at every contribution (docs/performance.md, "Measurements behind the code"). The
// loops over lines have a constant trip count and unroll, so these stay in registers.
var<private> lines_cache: array<Line, MAX_PHASOR_LINES>;

fn scene_node_count() -> u32 {
    return params.node_count;
}

fn dim_light(vertex: u32) -> u32 {
    return 2u + 2u * vertex;
}

fn dim_bsdf(vertex: u32) -> u32 {
    return 3u + 2u * vertex;
}

// Column and row of `pixel`, as floats (exact).
fn pixel_xy(pixel: u32) -> vec2<f32> {
    return vec2<f32>(f32(pixel % params.width), f32(pixel / params.width));
}

fn pixel_ray_dir(xy: vec2<f32>, offset: vec2<f32>) -> vec3<f32> {
    let px = xy.x + offset.x;
    let py = xy.y + offset.y;
    let ndc_x = 2.0 * px / f32(params.width) - 1.0;
    let ndc_y = 1.0 - 2.0 * py / f32(params.height);
    return normalize(params.cam_fwd + ndc_x * params.cam_right + ndc_y * params.cam_up);
}

struct CameraRay {
    origin: vec3<f32>,
    dir: vec3<f32>,
    // Optical path to add to the hit distance (ideal, isochronous lens).
    path_offset_m: f32,
}

// Twin of CameraBasis::ray.
fn camera_ray(xy: vec2<f32>, offset: vec2<f32>, lens_u: vec2<f32>) -> CameraRay {
    let pin = pixel_ray_dir(xy, offset);
    if !THIN_LENS {
        return CameraRay(params.cam_pos, pin, 0.0);
    }
    let d = concentric_disk(lens_u);
    let a = d.x * params.lens_right + d.y * params.lens_up;
    let s = params.focus_distance_m / dot(pin, params.cam_fwd);
    let q = pin * s - a;
    let len_q = length(q);
    return CameraRay(params.cam_pos + a, q / len_q, (2.0 * s * dot(pin, a) - dot(a, a)) / (s + len_q));
}

// Floor to a whole number of path quanta; the result is exact in f32.
// Clamped to MAX_ORIGIN_PATH_M (a u32 of quanta holds 4096 m; the top value is
// NO_ORIGIN): longer paths land in the overflow bin, reported, never wrapped.
const MAX_ORIGIN_PATH_M: f32 = 4095.0;
fn origin_quanta_below(path_m: f32) -> u32 {
    return u32(floor(clamp(path_m, 0.0, MAX_ORIGIN_PATH_M) * PATH_QUANTA_PER_M));
}

struct SurfaceHit {
    hit: bool,
    t_m: f32,
    point: vec3<f32>,
    // Geometric normal on the side the ray came from.
    normal: vec3<f32>,
    material: u32,
}

// With packets every lane calls it (uniform control flow), and a lane with `traced`
// false traces nothing. `baked`: the path's rays test the baked triangles (when BAKED);
// the pixel-centre ray, traced once per pixel, takes the BVH (each call site compiles
// its own copy of every baked triangle).
fn closest_surface(origin: vec3<f32>, dir: vec3<f32>, traced: bool, baked: bool) -> SurfaceHit {
    var out: SurfaceHit;
    var h: Hit;
    if BAKED && baked {
        h = traverse_baked(origin, dir, 0.0, 3.0e38);
        h.triangle = select(NO_HIT, h.triangle, traced);
    } else if PACKETS {
        h = trace_ray_packet(origin, dir, 0.0, 3.0e38, false, traced);
    } else {
        h = traverse(origin, dir, 0.0, 3.0e38, false, false, traced);
    }
    // Without a branch (lavapipe runs both sides): a miss reads record 0 and reports
    // no hit.
    out.hit = h.triangle != NO_HIT;
    let tri = fetch_triangle(select(0u, h.triangle, out.hit));
    out.t_m = h.t;
    // Barycentric reconstruction: error bounded by the vertices' magnitude, not t.
    out.point = (1.0 - h.u - h.v) * tri.v0 + h.u * tri.v1 + h.v * tri.v2;
    let n = normalize(tri.n);
    out.normal = select(n, -n, dot(n, dir) > 0.0);
    out.material = tri.material;
    return out;
}

// Offset that lifts a ray origin off its surface, relative to the coordinates'
// magnitude (f32 rounding of the hit point scales with it): scale-invariant.
fn surface_offset(p: vec3<f32>) -> f32 {
    let m = max(max(abs(p.x), abs(p.y)), max(abs(p.z), 1e-30));
    return m * 3.0e-6;
}

// Something blocks (0, t_max) along the ray. Called by every lane of a packet; a lane
// with `wanted` false traces nothing (and counts no ray).
fn occluded(origin: vec3<f32>, dir: vec3<f32>, t_max: f32, wanted: bool) -> bool {
    if wanted {
        st.rays += 1u;
    }
    if BAKED {
        return wanted && occluded_baked(origin, dir, 0.0, t_max);
    }
    if PACKETS {
        return trace_ray_packet(origin, dir, 0.0, t_max, true, wanted).triangle != NO_HIT;
    }
    if !wanted {
        return false;
    }
    return trace_ray(origin, dir, 0.0, t_max, true).triangle != NO_HIT;
}

// Where a first-hit origin is probed from: the pixel centre, then (jittered sampling)
// the pixel's four corners, which bound every sub-pixel sample's camera ray.
fn origin_probe_offset(k: u32) -> vec2<f32> {
    if k == 0u {
        return vec2<f32>(0.5);
    }
    return vec2<f32>(f32((k - 1u) & 1u), f32((k - 1u) >> 1u));
}

// Truth depth from the pixel-centre ray; histogram origin two bins below the shortest
// direct path of the centre ray and, with jittered sampling, of the four corner rays
// (samples shorter than the origin would all share bin 0 at their mean path: off-axis
// a pixel's paths spread by cm, which at GHz is a phase error).
fn init_pixel(pixel: u32) {
    hdr.origin_quanta = NO_ORIGIN;
    hdr.truth_depth_m = -1.0;
    hdr.overflow_samples = 0u;
    hdr.lit_samples = 0u;
    st = TraceState(vec2<u32>(NO_BIN), vec2<f32>(0.0), vec2<f32>(0.0), vec2<f32>(0.0), 0.0, 0.0, 1u, params.sample_first);
    let first_hit = params.origin_mode == 0u;
    let probes = select(1u, 5u, first_hit && params.sampling == 1u);
    var shortest = 3.0e38;
    for (var k = 0u; k < probes; k++) {
        loop_iterations += 1u;
        if k > 0u {
            st.rays += 1u;
        }
        let dir = pixel_ray_dir(pixel_xy(pixel), origin_probe_offset(k));
        // A probe is a camera ray of the pixel (its centre or a corner, both inside the
        // packet's pyramid the lists are built for): through the list it gets the BVH's
        // hit bit for bit, and the direct-light variant compiles without this BVH walk
        // (lavapipe compiles every branch; docs/performance.md has the cold-start figures).
        var probe: SurfaceHit;
        if CAMERA_LISTS {
            probe = closest_camera_hit(params.cam_pos, dir);
        } else {
            probe = closest_surface(params.cam_pos, dir, true, false);
        }
        if !probe.hit {
            continue;
        }
        if k == 0u {
            hdr.truth_depth_m = probe.t_m * dot(dir, params.cam_fwd);
        }
        for (var l = 0u; l < params.light_count; l++) {
            loop_iterations += 1u;
            shortest = min(shortest, probe.t_m + distance(light_at(l).position, probe.point));
        }
        if HAS_EMITTERS && material_at(probe.material).emission_w_m2_sr > 0.0 {
            shortest = min(shortest, probe.t_m);
        }
    }
    if !first_hit {
        hdr.origin_quanta = params.fixed_origin_quanta;
    } else if shortest < 3.0e38 {
        hdr.origin_quanta = origin_quanta_below(shortest - 2.0 * params.bin_width_m);
    }
}

fn camera_sample(pixel: u32, xy: vec2<f32>, s: u32, rotation: vec2<f32>) -> CameraRay {
    let offset = select(vec2<f32>(0.5), fract(rotation + f32(s) * R2), params.sampling != 0u);
    var lens_u = vec2<f32>(0.0);
    if THIN_LENS {
        lens_u = random4(params.seed, pixel, s, DIM_LENS).xy;
    }
    return camera_ray(xy, offset, lens_u);
}

// Direct light only, no emitters: the camera ray's hit and its light samples. (On
// lavapipe every branch of a shader runs, masked: this specialisation is what keeps the
// path-tracing code out of direct-light renders.)
// `ghost`: a lane past the end of the tile, tracing along with its packet.
fn trace_direct_sample(pixel: u32, xy: vec2<f32>, s: u32, rotation: vec2<f32>, ghost: bool) {
    let ray = camera_sample(pixel, xy, s, rotation);
    if !ghost {
        st.rays += 1u;
    }
    var hit: SurfaceHit;
    if CAMERA_LISTS {
        hit = closest_camera_hit(ray.origin, ray.dir);
    } else {
        hit = closest_surface(ray.origin, ray.dir, true, true);
    }
    let t0 = hit.t_m + ray.path_offset_m;
    next_event(pixel, s, 0u, make_vertex(hit, ray.dir), hit.hit && !ghost, t0, 0.0, 1.0 / f32(params.spp));
}

// The path in flight (path tracing): one vertex per step of main's loop, and a new
// sample starts as soon as the previous path ends, so the lanes of a SIMD batch stay
// busy whatever the lengths of their paths (path regeneration). Per pixel, samples and
// their vertices still run in order: the results are those of a loop per sample.
struct Path {
    alive: bool,
    s: u32,
    v: u32,
    origin: vec3<f32>,
    dir: vec3<f32>,
    path_offset_m: f32,
    beta: f32,
    t0: f32,
    tail: f32,
    prev_pdf: f32,
    prev_specular: bool,
}

var<private> path: Path;

fn path_start(pixel: u32, xy: vec2<f32>, s: u32, rotation: vec2<f32>) {
    let ray = camera_sample(pixel, xy, s, rotation);
    path = Path(true, s, 0u, ray.origin, ray.dir, ray.path_offset_m, 1.0, 0.0, 0.0, 0.0, true);
}

// Vertex `path.v` of the path in flight; clears `path.alive` when the path ends.
// `has_path` false (PATH_PACKETS only): this lane has no path and follows the others
// through the rays of the step.
fn path_step(pixel: u32, has_path: bool) {
    let inv_spp = 1.0 / f32(params.spp);
    let v = path.v;
    let s = path.s;
    if has_path {
        path.v = v + 1u;
        st.rays += 1u;
    }
    let hit = closest_surface(path.origin, path.dir, has_path, true);
    var live = has_path && hit.hit;
    if !live {
        path.alive = false;
        if !PATH_PACKETS {
            return;
        }
    }
    if live {
        if v == 0u {
            path.t0 = hit.t_m + path.path_offset_m;
        } else {
            path.tail += hit.t_m;
        }
    }
    let x = make_vertex(hit, path.dir);
    if live && HAS_EMITTERS && x.mat.emission_w_m2_sr > 0.0 {
        var w = path.beta * x.mat.emission_w_m2_sr;
        if !path.prev_specular {
            let cos_l = -dot(x.n, path.dir);
            let light_pdf = x.mat.emission_w_m2_sr / params.emitter_power * (hit.t_m * hit.t_m) / cos_l;
            w *= power_heuristic(path.prev_pdf, light_pdf);
        }
        contribute(path.t0, path.tail, 0.0, w * inv_spp);
    }
    if v == MAX_BOUNCES {
        path.alive = false;
        live = false;
        if !PATH_PACKETS {
            return;
        }
    }
    next_event(pixel, s, v, x, live, path.t0, path.tail, path.beta * inv_spp);
    if !live {
        return;
    }
    if v + 1u == MAX_BOUNCES && !HAS_EMITTERS {
        path.alive = false;
        return;
    }
    let u = random4(params.seed, pixel, s, dim_bsdf(v));
    let bs = bsdf_sample(x.mat, x.wo, u.xy);
    if !bs.ok {
        path.alive = false;
        return;
    }
    path.beta *= bs.weight;
    if !(path.beta > 0.0) {
        path.alive = false;
        return;
    }
    path.prev_pdf = bs.pdf;
    path.prev_specular = HAS_MIRROR && x.mat.kind == KIND_MIRROR;
    if v + 1u >= params.rr_start_bounce && v + 1u < MAX_BOUNCES {
        let q = min(path.beta, 1.0);
        if u.z >= q {
            path.alive = false;
            return;
        }
        path.beta /= q;
    }
    path.dir = normalize(to_world(bs.wi, x.frame));
    path.origin = x.point + x.lift;
}

// One invocation per pixel of the tile. Samples run in order from the pixel's
// `next_sample` to the pass's `sample_end`, or until the iteration budget is spent; the
// host dispatches again until every pixel has finished the pass. Where a dispatch stops
// does not change a bit of the result (the state carries over).
// Entry point: `main` in shared/lanes.wgsl / lanes_single.wgsl calls this.
fn stage_main(gid: vec3<u32>) {
    let local = gid.x;
    let ghost = local >= params.tile_pixels;
    if PACKETS {
        // A subgroup of ghosts leaves together; a ghost beside real pixels follows the
        // packet as the tile's last pixel and writes nothing.
        if lanes_or(select(0u, 1u, !ghost)) == 0u {
            return;
        }
    } else if ghost {
        return;
    }
    let me = min(local, params.tile_pixels - 1u);
    let pixel = params.tile_start + me;
    let stride = params.bins + 1u;
    hist_base = me * stride;
    loop_iterations = 0u;
    // The packet's list first: the pixel's first-hit probes are traced through it.
    if CAMERA_LISTS {
        load_packet_list(local);
    }
    // The host clears the tile's histogram before its first dispatch.
    if params.first_dispatch != 0u {
        init_pixel(pixel);
    } else {
        hdr = headers[me];
        st = states[me];
    }
    bin_range = bin_ranges[me];
    let phasor_base = me * PHASOR_LINES;
    for (var j = 0u; j < PHASOR_LINES; j++) {
        lines_cache[j] = phasor_lines[j];
        if params.first_dispatch != 0u {
            phasor_acc[j] = vec4<f32>(0.0);
        } else {
            phasor_acc[j] = phasors[phasor_base + j];
        }
    }
    let rotation = random2(params.seed, pixel, 0u, DIM_PIXEL_ROTATION);
    let xy = pixel_xy(pixel);
    var s = st.next_sample;
    if MAX_BOUNCES == 1u && !HAS_EMITTERS {
        loop {
            let mine = !ghost && s < params.sample_end && loop_iterations < params.iteration_budget;
            // Packets: the lanes loop together while any has a sample to trace; a lane
            // without one traces along as a ghost.
            var go = mine;
            if PACKET_RAYS {
                go = lanes_or(select(0u, 1u, mine)) != 0u;
            }
            if !go {
                break;
            }
            loop_iterations += 1u;
            trace_direct_sample(pixel, xy, s, rotation, !mine);
            if mine {
                s += 1u;
            }
        }
    } else {
        path.alive = false;
        loop {
            if !path.alive && !ghost && s < params.sample_end && loop_iterations < params.iteration_budget {
                path_start(pixel, xy, s, rotation);
                s += 1u;
            }
            // Packets: the lanes step together while any has a path.
            var go = path.alive;
            if PATH_PACKETS {
                go = lanes_or(select(0u, 1u, path.alive)) != 0u;
            }
            if !go {
                break;
            }
            loop_iterations += 1u;
            path_step(pixel, path.alive);
        }
    }
    if ghost {
        return;
    }
    st.next_sample = s;
    if s < params.sample_end {
        atomicStore(&status[0], 1u);
    }
    if loop_iterations >= 2u * params.iteration_budget {
        atomicStore(&status[1], 1u);
    }
    if s >= params.sample_first + params.spp {
        flush();
    }
    headers[me] = hdr;
    states[me] = st;
    bin_ranges[me] = bin_range;
    for (var j = 0u; j < PHASOR_LINES; j++) {
        phasors[phasor_base + j] = phasor_acc[j];
    }
}
