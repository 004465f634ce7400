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
    for (var j = 0u; j < params.lines; j++) {
        let line = lines[j];
        var h = vec2<f32>(0.0);
        for (var b = 0u; b <= params.bins; b++) {
            let wm = histogram[base + b];
            if wm.x == 0.0 {
                continue;
            }
            let cs = cos_sin_cycles(phase_cycles(line, origin, b, wm.y / wm.x));
            // e^{-iφ}
            h += wm.x * vec2<f32>(cs.x, -cs.y);
        }
        for (var k = 0u; k < params.frames; k++) {
            let c = coeff[k * params.lines + j];
            frames[out_base + k] += c.x * h.x - c.y * h.y;
        }
    }
}
