// Stage 1 — transient path tracer, direct light (primary ray + shadow ray to each
// point light). One invocation owns one pixel of the tile and accumulates its
// samples in order, so no atomics are needed and the sums are deterministic.
// Writes the pixel's path-length histogram (SPEC §3): bins of (Σw, Σw·(L − L_b))
// from the per-pixel origin, plus an overflow bin at index `bins`.
// CPU twin: crates/beatnote-transport/src/reference.rs.
// Prepended: shared/random.wgsl, shared/geometry.wgsl.

// Keep in sync with beatnote_gpu::layout::TraceParams.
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
}

// Keep in sync with beatnote_gpu::layout::GpuLight.
struct PointLight {
    position: vec3<f32>,
    intensity_w_sr: f32,
}

// Keep in sync with beatnote_gpu::layout::PixelHeader.
struct PixelHeader {
    // Histogram origin in path quanta (2^-20 m); 0xffffffff until a sample hits.
    origin_quanta: u32,
    // Planar depth of the pixel-centre ray's first hit (m), or -1 when it misses.
    truth_depth_m: f32,
    // Samples whose path landed in the overflow bin.
    overflow_samples: u32,
    // Samples that hit geometry and saw a light.
    lit_samples: u32,
}

@group(0) @binding(0) var<uniform> params: TraceParams;
@group(0) @binding(1) var<storage, read> bvh_nodes: array<BvhNode>;
@group(0) @binding(2) var<storage, read> triangles: array<Triangle>;
@group(0) @binding(3) var<storage, read> albedo: array<f32>;
@group(0) @binding(4) var<storage, read> lights: array<PointLight>;
@group(0) @binding(5) var<storage, read_write> histogram: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> headers: array<PixelHeader>;

const PATH_QUANTA_PER_M: f32 = 1048576.0;
const INV_PI: f32 = 0.31830988618;
// R2 low-discrepancy sequence (Roberts 2018).
const R2: vec2<f32> = vec2<f32>(0.75487766624669276, 0.56984029099805327);
const NO_ORIGIN: u32 = 0xffffffffu;

fn scene_node_count() -> u32 {
    return params.node_count;
}

fn pixel_ray_dir(pixel: u32, offset: vec2<f32>) -> vec3<f32> {
    let px = f32(pixel % params.width) + offset.x;
    let py = f32(pixel / params.width) + offset.y;
    let ndc_x = 2.0 * px / f32(params.width) - 1.0;
    let ndc_y = 1.0 - 2.0 * py / f32(params.height);
    return normalize(params.cam_fwd + ndc_x * params.cam_right + ndc_y * params.cam_up);
}

fn sample_offset(pixel: u32, s: u32) -> vec2<f32> {
    if params.sampling == 0u {
        return vec2<f32>(0.5);
    }
    let rotation = random2(params.seed, pixel, 0u, 0u);
    return fract(rotation + f32(s) * R2);
}

// Floor to a whole number of path quanta; the result is exact in f32.
fn origin_quanta_below(path_m: f32) -> u32 {
    return u32(floor(max(path_m, 0.0) * PATH_QUANTA_PER_M));
}

struct DirectPath {
    // Optical path camera → surface → light (m), per light.
    hit: bool,
    t_m: f32,
    point: vec3<f32>,
    normal: vec3<f32>,
    material: u32,
}

fn first_hit(dir: vec3<f32>) -> DirectPath {
    var out: DirectPath;
    out.hit = false;
    let h = trace_ray(params.cam_pos, dir, 0.0, 3.0e38, false);
    if h.triangle == NO_HIT {
        return out;
    }
    let tri = triangles[h.triangle];
    out.hit = true;
    out.t_m = h.t;
    // Barycentric reconstruction: error bounded by the vertices' magnitude, not t.
    out.point = (1.0 - h.u - h.v) * tri.v0 + h.u * tri.v1 + h.v * tri.v2;
    let n = normalize(cross(tri.v1 - tri.v0, tri.v2 - tri.v0));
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

fn add_to_histogram(base: u32, origin_quanta: u32, path_m: f32, weight: f32) -> bool {
    let origin_m = f32(origin_quanta) / PATH_QUANTA_PER_M;
    let rel = path_m - origin_m;
    var bin = 0u;
    if rel > 0.0 {
        bin = u32(min(floor(rel / params.bin_width_m), f32(params.bins)));
    }
    let moment = rel - f32(bin) * params.bin_width_m;
    histogram[base + bin] += vec2<f32>(weight, weight * moment);
    return bin == params.bins;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if local >= params.tile_pixels {
        return;
    }
    let pixel = params.tile_start + local;
    let stride = params.bins + 1u;
    let base = local * stride;
    var header: PixelHeader;
    if params.sample_begin == 0u {
        for (var b = 0u; b < stride; b++) {
            histogram[base + b] = vec2<f32>(0.0);
        }
        header.origin_quanta = NO_ORIGIN;
        header.truth_depth_m = -1.0;
        header.overflow_samples = 0u;
        header.lit_samples = 0u;
        let centre_dir = pixel_ray_dir(pixel, vec2<f32>(0.5));
        let centre = first_hit(centre_dir);
        if centre.hit {
            header.truth_depth_m = centre.t_m * dot(centre_dir, params.cam_fwd);
        }
        if params.origin_mode == 1u {
            header.origin_quanta = params.fixed_origin_quanta;
        } else if centre.hit && params.light_count > 0u {
            // Two bins of headroom below the centre ray's shortest direct path.
            var shortest = 3.0e38;
            for (var l = 0u; l < params.light_count; l++) {
                shortest = min(shortest, centre.t_m + distance(lights[l].position, centre.point));
            }
            header.origin_quanta = origin_quanta_below(shortest - 2.0 * params.bin_width_m);
        }
    } else {
        header = headers[local];
    }
    let inv_spp = 1.0 / f32(params.spp);
    for (var s = params.sample_begin; s < params.sample_end; s++) {
        let dir = pixel_ray_dir(pixel, sample_offset(pixel, s));
        let path = first_hit(dir);
        if !path.hit {
            continue;
        }
        let lift = path.normal * surface_offset(path.point);
        for (var l = 0u; l < params.light_count; l++) {
            let to_light = lights[l].position - path.point;
            let dist = length(to_light);
            let wi = to_light / dist;
            let cos_i = dot(path.normal, wi);
            if cos_i <= 0.0 {
                continue;
            }
            let shadow = trace_ray(path.point + lift, wi, 0.0, dist * (1.0 - 1.0e-6), true);
            if shadow.triangle != NO_HIT {
                continue;
            }
            // Lambertian radiance toward the camera: ρ/π · I cos θ_i / d².
            let weight = albedo[path.material] * INV_PI * lights[l].intensity_w_sr * cos_i / (dist * dist) * inv_spp;
            let path_m = path.t_m + dist;
            if header.origin_quanta == NO_ORIGIN {
                header.origin_quanta = origin_quanta_below(path_m - 2.0 * params.bin_width_m);
            }
            if add_to_histogram(base, header.origin_quanta, path_m, weight) {
                header.overflow_samples += 1u;
            }
            header.lit_samples += 1u;
        }
    }
    headers[local] = header;
}
