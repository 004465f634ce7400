// Stage 3 — decode: for each decode step (a measurement, or a line of a beat comb),
// frames → lock-in phasor Z = Σ_k w_k I_k → phase with the system phase removed; then
// unwrapping across the steps (coarsest first) → path length → radial and planar depth
// (SPEC §6, §12).
// CPU twin: beatnote_sensor::decode::{decode, unwrap} (f64).
// Prepended: shared/phase.wgsl, shared/pixel.wgsl.

// Host twin: beatnote_gpu::layout::DecodeParams.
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
    measurements: u32,
    frames_per_pixel: u32,
    // 1: the first two measurements form a synthetic wavelength (paper eq. 11).
    synthetic: u32,
    synthetic_wavelength_m: f32,
    // Window start in synthetic wavelengths: whole and fractional parts.
    synthetic_window_whole: i32,
    synthetic_window_frac: f32,
    pad0: u32,
    pad1: u32,
}

// One decode step: a measurement's target, or one line of a beat comb (several steps
// then read the same capture's frames, each with its own weights).
// Host twin: beatnote_gpu::layout::GpuMeasurement.
struct Measurement {
    // conj(response) / |response|²: multiplying Z by it removes the system phase.
    inv_response: vec2<f32>,
    wavelength_m: f32,
    frames: u32,
    // The step's capture's first frame in the pixel's frame record.
    frame_offset: u32,
    // Unambiguous window start in wavelengths: whole and fractional parts.
    window_whole: i32,
    window_frac: f32,
    weight_offset: u32,
}

// Host twin: beatnote_gpu::layout::DecodedPixel.
struct DecodedPixel {
    depth_m: f32,
    path_m: f32,
    phase_cycles: f32,
    wraps: i32,
    amplitude: f32,
    truth_depth_m: f32,
    // Bit 0: a return was decoded. Bit 1: the measurements disagree (unwrapping).
    // Bit 2: a frame saturated.
    flags: u32,
    overflow_samples: u32,
}

// The steps are unwrapped against each other: more than one, or a synthetic pair. Off,
// the refinement loop (which would run no iteration) is specialised out: lavapipe
// compiles every copy of the lock-in and its arctangent, each a large share of the
// stage's compile time.
override UNWRAPS: bool = true;
// The first two steps form a synthetic wavelength (`params.synthetic`).
override SYNTHETIC: bool = true;

@group(0) @binding(0) var<uniform> params: DecodeParams;
@group(0) @binding(1) var<storage, read> measurements: array<Measurement>;
// Decode weights w_k of every frame of every measurement, (re, im).
@group(0) @binding(2) var<storage, read> weights: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> frames: array<f32>;
@group(0) @binding(4) var<storage, read> headers: array<PixelHeader>;
@group(0) @binding(5) var<storage, read_write> decoded: array<DecodedPixel>;

// By the bits: WGSL lets implementations assume NaN never occurs, so x == x may fold.
fn is_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

struct Phase {
    cycles: f32,
    amplitude: f32,
}

fn lock_in(local: u32, m: Measurement) -> Phase {
    let base = local * params.frames_per_pixel + m.frame_offset;
    var z = vec2<f32>(0.0);
    for (var k = 0u; k < m.frames; k++) {
        z += frames[base + k] * weights[m.weight_offset + k];
    }
    let r = vec2<f32>(z.x * m.inv_response.x - z.y * m.inv_response.y,
                      z.x * m.inv_response.y + z.y * m.inv_response.x);
    return Phase(arg_cycles(r), length(r));
}

// Smallest path (whole + frac + cycles)·λ at or above the window start.
fn first_wrap(whole: i32, frac: f32, cycles: f32) -> i32 {
    return whole + select(0, 1, cycles < frac);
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

    let m0 = measurements[0];
    let p0 = lock_in(local, m0);
    var amplitude = p0.amplitude;
    var min_amplitude = p0.amplitude;
    var wraps = first_wrap(m0.window_whole, m0.window_frac, p0.cycles);
    var cycles = p0.cycles;
    var path = (f32(wraps) + cycles) * m0.wavelength_m;
    var consistent = true;
    var first_refined = 1u;
    if SYNTHETIC {
        if params.synthetic == 1u {
            let p1 = lock_in(local, measurements[1]);
            let c = fract(p1.cycles - p0.cycles);
            let n = first_wrap(params.synthetic_window_whole, params.synthetic_window_frac, c);
            path = (f32(n) + c) * params.synthetic_wavelength_m;
            first_refined = 0u;
        }
    }
    if UNWRAPS {
        for (var i = first_refined; i < params.measurements; i++) {
            let m = measurements[i];
            var p = p0;
            if i > 0u {
                p = lock_in(local, m);
            }
            let n = round(path / m.wavelength_m - p.cycles);
            let refined = (n + p.cycles) * m.wavelength_m;
            consistent = consistent && abs(refined - path) <= 0.25 * m.wavelength_m;
            path = refined;
            wraps = i32(n);
            cycles = p.cycles;
            amplitude = p.amplitude;
            min_amplitude = min(min_amplitude, p.amplitude);
        }
    }
    out.phase_cycles = cycles;
    out.wraps = wraps;
    out.path_m = path;
    out.amplitude = amplitude;
    let px = f32(pixel % params.width) + 0.5;
    let py = f32(pixel / params.width) + 0.5;
    let dir = normalize(params.cam_fwd + (2.0 * px / f32(params.width) - 1.0) * params.cam_right
        + (1.0 - 2.0 * py / f32(params.height)) * params.cam_up);
    let l = params.light_offset;
    let radial = (path * path - dot(l, l)) / (2.0 * (path - dot(dir, l)));
    out.depth_m = radial * dot(dir, params.cam_fwd);
    if header.lit_samples > 0u && min_amplitude > 0.0 && is_finite(amplitude) && is_finite(out.depth_m) {
        out.flags = 1u;
    } else {
        out.depth_m = 0.0;
        out.path_m = 0.0;
    }
    if !consistent {
        out.flags |= 2u;
    }
    // The noise stage marks a frame that hit full well or the ADC's top code.
    let base = local * params.frames_per_pixel;
    for (var k = 0u; k < params.frames_per_pixel; k++) {
        if frames[base + k] <= SATURATED_FRAME {
            out.flags = (out.flags & ~1u) | 4u;
            out.depth_m = 0.0;
            out.path_m = 0.0;
        }
    }
    decoded[pixel] = out;
}
