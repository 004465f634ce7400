// Stage 3 — decode: frames → lock-in phasor Z = Σ_k w_k I_k → phase (system phase
// removed) → unwrapped path in the window → radial and planar depth (SPEC §6).
// CPU twin: beatnote_sensor::decode::decode (f64).
// Prepended: shared/phase.wgsl.

// Keep in sync with beatnote_gpu::layout::DecodeParams.
struct DecodeParams {
    cam_fwd: vec3<f32>,
    width: u32,
    cam_right: vec3<f32>,
    height: u32,
    cam_up: vec3<f32>,
    tile_start: u32,
    // Light offset from the camera (m), for radial distance from path length.
    light_offset: vec3<f32>,
    tile_pixels: u32,
    // conj(response) / |response|²: multiplying Z by it removes the system phase.
    inv_response: vec2<f32>,
    wavelength_m: f32,
    frames: u32,
    // Unambiguous window start in wavelengths: whole and fractional parts.
    window_whole: i32,
    window_frac: f32,
    frame_offset: u32,
    frames_per_pixel: u32,
}

// Keep in sync with beatnote_gpu::layout::PixelHeader.
struct PixelHeader {
    origin_quanta: u32,
    truth_depth_m: f32,
    overflow_samples: u32,
    lit_samples: u32,
}

// Keep in sync with beatnote_gpu::layout::DecodedPixel.
struct DecodedPixel {
    depth_m: f32,
    path_m: f32,
    phase_cycles: f32,
    wraps: i32,
    amplitude: f32,
    truth_depth_m: f32,
    // Bit 0: a return was decoded.
    flags: u32,
    overflow_samples: u32,
}

@group(0) @binding(0) var<uniform> params: DecodeParams;
@group(0) @binding(1) var<storage, read> weights: array<vec2<f32>>;
@group(0) @binding(2) var<storage, read> frames: array<f32>;
@group(0) @binding(3) var<storage, read> headers: array<PixelHeader>;
@group(0) @binding(4) var<storage, read_write> decoded: array<DecodedPixel>;

fn is_finite(x: f32) -> bool {
    return x == x && abs(x) <= 3.4028234e38;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if local >= params.tile_pixels {
        return;
    }
    let pixel = params.tile_start + local;
    let header = headers[local];
    var out: DecodedPixel;
    out.truth_depth_m = header.truth_depth_m;
    out.overflow_samples = header.overflow_samples;
    out.flags = 0u;
    let base = local * params.frames_per_pixel + params.frame_offset;
    var z = vec2<f32>(0.0);
    for (var k = 0u; k < params.frames; k++) {
        z += frames[base + k] * weights[k];
    }
    let r = vec2<f32>(z.x * params.inv_response.x - z.y * params.inv_response.y,
                      z.x * params.inv_response.y + z.y * params.inv_response.x);
    out.amplitude = length(r);
    let cycles = arg_cycles(r);
    out.phase_cycles = cycles;
    out.wraps = params.window_whole + select(0, 1, cycles < params.window_frac);
    let path = (f32(out.wraps) + cycles) * params.wavelength_m;
    out.path_m = path;
    let px = f32(pixel % params.width) + 0.5;
    let py = f32(pixel / params.width) + 0.5;
    let dir = normalize(params.cam_fwd + (2.0 * px / f32(params.width) - 1.0) * params.cam_right
        + (1.0 - 2.0 * py / f32(params.height)) * params.cam_up);
    let l = params.light_offset;
    let radial = (path * path - dot(l, l)) / (2.0 * (path - dot(dir, l)));
    out.depth_m = radial * dot(dir, params.cam_fwd);
    if header.lit_samples > 0u && out.amplitude > 0.0 && is_finite(out.amplitude) && is_finite(out.depth_m) {
        out.flags = 1u;
    } else {
        out.depth_m = 0.0;
        out.path_m = 0.0;
    }
    decoded[pixel] = out;
}
