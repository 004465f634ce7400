// Stage 2b — sensor noise (SPEC §7), in place on each pixel's frames: frame units →
// electrons (photon budget), + ambient and dark offsets, Poisson shot noise, Gaussian
// read noise, full well and ADC; back to frame units. A saturated frame becomes
// SATURATED_FRAME, which the decode flags. Only the effects a scene asks for are compiled in: each is
// an `override` constant, so a disabled effect costs no instruction.
// CPU twin: beatnote_sensor::noise::noisy_frame. Prepended: shared/random.wgsl,
// shared/phase.wgsl (cos_sin_cycles), shared/pixel.wgsl (SATURATED_FRAME).

override SHOT: bool = false;
override READ_NOISE: bool = false;
override FULL_WELL: bool = false;
override ADC: bool = false;

// Host twin: beatnote_gpu::layout::NoiseParams.
struct NoiseParams {
    tile_start: u32,
    tile_pixels: u32,
    frames: u32,
    frame_offset: u32,
    frames_per_pixel: u32,
    adc_bits: u32,
    seed: vec2<u32>,
    electrons_per_unit: f32,
    read_noise_e: f32,
    gain_e_per_dn: f32,
    full_well_e: f32,
}

@group(0) @binding(0) var<uniform> params: NoiseParams;
// Ambient + dark electrons of each frame of this measurement.
@group(0) @binding(1) var<storage, read> offset_e: array<f32>;
@group(0) @binding(2) var<storage, read_write> frames: array<f32>;

// Host twin: beatnote_sensor::noise::NOISE_STREAM.
const NOISE_STREAM: u32 = 0x6e6f6973u;

fn noise_uniform(pixel: u32, frame: u32, dim: u32) -> vec4<f32> {
    let h = pcg4d(vec4<u32>(pixel, frame, dim ^ NOISE_STREAM ^ params.seed.y, params.seed.x));
    return vec4<f32>(h >> vec4<u32>(8u)) * (1.0 / 16777216.0);
}

fn gaussian(u1: f32, u2: f32) -> f32 {
    return sqrt(-2.0 * log(1.0 - u1)) * cos_sin_cycles(u2).x;
}

fn ln_factorial(k: f32) -> f32 {
    if k < 16.0 {
        var s = 0.0;
        for (var i = 2.0; i <= k; i += 1.0) {
            s += log(i);
        }
        return s;
    }
    let x = k + 1.0;
    return (x - 0.5) * log(x) - x + 0.9189385 + 1.0 / (12.0 * x) - 1.0 / (360.0 * x * x * x);
}

// ln P(k; λ) without cancelling λ-sized terms in f32 (twin of log_poisson_pmf).
fn log_poisson_pmf(k: f32, mean: f32) -> f32 {
    if k < 16.0 {
        return k * log(mean) - mean - ln_factorial(k);
    }
    let x = (k - mean) / mean;
    var l1p = log(1.0 + x);
    if abs(x) < 0.1 {
        l1p = x * (1.0 - x * (0.5 - x * (1.0 / 3.0 - x * (0.25 - x * (0.2 - x / 6.0)))));
    }
    return -k * l1p + (k - mean) - 0.5 * log(6.2831853 * k) - 1.0 / (12.0 * k) + 1.0 / (360.0 * k * k * k);
}

// Inversion below 12, PTRS (Hörmann 1993) up to 2^24, normal above (twin of `poisson`).
fn poisson(mean: f32, pixel: u32, frame: u32) -> f32 {
    var dim = 0u;
    if mean <= 0.0 {
        return 0.0;
    }
    if mean < 12.0 {
        let u = noise_uniform(pixel, frame, dim).x;
        var k = 0.0;
        var p = exp(-mean);
        var cdf = p;
        while u > cdf && k < 200.0 {
            k += 1.0;
            p *= mean / k;
            cdf += p;
        }
        return k;
    }
    if mean < 16777216.0 {
        let slam = sqrt(mean);
        let b = 0.931 + 2.53 * slam;
        let a = -0.059 + 0.02483 * b;
        let inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
        let vr = 0.9277 - 3.6224 / (b - 2.0);
        for (var i = 0; i < 64; i++) {
            let r = noise_uniform(pixel, frame, dim);
            dim += 1u;
            for (var j = 0; j < 2; j++) {
                let u = select(r.z, r.x, j == 0) - 0.5;
                let v = select(r.w, r.y, j == 0);
                let us = 0.5 - abs(u);
                let k = floor((2.0 * a / us + b) * u + mean + 0.43);
                if us >= 0.07 && v <= vr {
                    return k;
                }
                if k < 0.0 || (us < 0.013 && v > us) {
                    continue;
                }
                if log(v * inv_alpha / (a / (us * us) + b)) <= log_poisson_pmf(k, mean) {
                    return k;
                }
            }
        }
        return round(mean);
    }
    let r = noise_uniform(pixel, frame, dim);
    return max(round(mean + sqrt(mean) * gaussian(r.x, r.y)), 0.0);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if local >= params.tile_pixels {
        return;
    }
    let pixel = params.tile_start + local;
    let base = local * params.frames_per_pixel + params.frame_offset;
    for (var k = 0u; k < params.frames; k++) {
        let frame = params.frame_offset + k;
        let offset = offset_e[k];
        var e = frames[base + k] * params.electrons_per_unit + offset;
        if SHOT {
            e = poisson(max(e, 0.0), pixel, frame);
        }
        if READ_NOISE {
            // Stream 100+: never the shot-noise draws of the same frame.
            let u = noise_uniform(pixel, frame, 100u);
            e += params.read_noise_e * gaussian(u.x, u.y);
        }
        var saturated = false;
        if FULL_WELL {
            saturated = e >= params.full_well_e;
        }
        if ADC {
            let max_dn = f32((1u << params.adc_bits) - 1u);
            let dn = clamp(round(e / params.gain_e_per_dn), 0.0, max_dn);
            saturated = saturated || dn >= max_dn;
            e = dn * params.gain_e_per_dn;
        }
        if saturated {
            // A finite sentinel: WGSL lets implementations assume NaN never occurs.
            frames[base + k] = SATURATED_FRAME;
        } else {
            frames[base + k] = (e - offset) / params.electrons_per_unit;
        }
    }
}
