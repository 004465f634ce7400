// Stage 2 — modulation: each pixel's histogram → phasors H(ν_j) at the emitted lines
// that reach the detector → frames I_k = Σ_j Re(C_kj H(ν_j)) (SPEC §5).
// CPU twin: beatnote_sensor::decode::{phasor, frames} (f64) and
// beatnote_gpu::reference::modulate_pixel (same f32 arithmetic).
// Prepended: shared/phase.wgsl.

// Keep in sync with beatnote_gpu::layout::ModulateParams.
struct ModulateParams {
    tile_pixels: u32,
    bins: u32,
    lines: u32,
    frames: u32,
    // Offset of this measurement's frames inside a pixel's frame record.
    frame_offset: u32,
    frames_per_pixel: u32,
    pad0: u32,
    pad1: u32,
}

// Keep in sync with beatnote_gpu::layout::PixelHeader (only the origin is read).
struct PixelHeader {
    origin_quanta: u32,
    truth_depth_m: f32,
    overflow_samples: u32,
    lit_samples: u32,
}

@group(0) @binding(0) var<uniform> params: ModulateParams;
@group(0) @binding(1) var<storage, read> lines: array<Line>;
// C_kj, row-major [frame][line], (re, im).
@group(0) @binding(2) var<storage, read> coeff: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> histogram: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read> headers: array<PixelHeader>;
@group(0) @binding(5) var<storage, read_write> frames: array<f32>;

// Lines whose phasors one pass over the histogram accumulates (1–4; the host sets it
// to the measurement's line count, at most 4). On lavapipe a storage load runs lane by
// lane, and reading each bin once per line was three quarters of this stage's time
// (two lines, 8193 bins: measured with tools/profile/jit_profile.sh).
override LINE_GROUP: u32 = 1u;

// Adds Re(C_kj H_j) to the frames (line j's phasor h).
fn add_line(out_base: u32, j: u32, h: vec2<f32>) {
    for (var k = 0u; k < params.frames; k++) {
        let c = coeff[k * params.lines + j];
        frames[out_base + k] += c.x * h.x - c.y * h.y;
    }
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if local >= params.tile_pixels {
        return;
    }
    let out_base = local * params.frames_per_pixel + params.frame_offset;
    for (var k = 0u; k < params.frames; k++) {
        frames[out_base + k] = 0.0;
    }
    let origin = headers[local].origin_quanta;
    if origin == 0xffffffffu {
        return;
    }
    let base = local * (params.bins + 1u);
    let last = params.lines - 1u;
    for (var j = 0u; j < params.lines; j += LINE_GROUP) {
        // Past the last line a slot repeats it, and its sum is dropped.
        let line0 = lines[j];
        let line1 = lines[min(j + 1u, last)];
        let line2 = lines[min(j + 2u, last)];
        let line3 = lines[min(j + 3u, last)];
        var h0 = vec2<f32>(0.0);
        var h1 = vec2<f32>(0.0);
        var h2 = vec2<f32>(0.0);
        var h3 = vec2<f32>(0.0);
        for (var b = 0u; b <= params.bins; b++) {
            let wm = histogram[base + b];
            if wm.x == 0.0 {
                continue;
            }
            let residual_m = wm.y / wm.x;
            // e^{-iφ}, one line per slot.
            let cs0 = cos_sin_cycles(phase_cycles(line0, origin, b, residual_m));
            h0 += wm.x * vec2<f32>(cs0.x, -cs0.y);
            if LINE_GROUP > 1u {
                let cs = cos_sin_cycles(phase_cycles(line1, origin, b, residual_m));
                h1 += wm.x * vec2<f32>(cs.x, -cs.y);
            }
            if LINE_GROUP > 2u {
                let cs = cos_sin_cycles(phase_cycles(line2, origin, b, residual_m));
                h2 += wm.x * vec2<f32>(cs.x, -cs.y);
            }
            if LINE_GROUP > 3u {
                let cs = cos_sin_cycles(phase_cycles(line3, origin, b, residual_m));
                h3 += wm.x * vec2<f32>(cs.x, -cs.y);
            }
        }
        // In line order, as one line at a time would add them.
        add_line(out_base, j, h0);
        if LINE_GROUP > 1u && j + 1u < params.lines {
            add_line(out_base, j + 1u, h1);
        }
        if LINE_GROUP > 2u && j + 2u < params.lines {
            add_line(out_base, j + 2u, h2);
        }
        if LINE_GROUP > 3u && j + 3u < params.lines {
            add_line(out_base, j + 3u, h3);
        }
    }
}
