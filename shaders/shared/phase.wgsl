// Exact range-reduced phase: 64-bit fixed-point products of integer path indices
// with frac(f·q/c) and frac(f·Δ/c). CPU twin: crates/beatnote-sensor/src/phase.rs.

// Host twin: beatnote_gpu::layout::GpuLine.
struct Line {
    // frac(f·q/c) as a 64-bit fixed-point number: (lo, hi) words.
    per_quantum: vec2<u32>,
    // frac(f·Δ/c), Δ the bin width.
    per_bin: vec2<u32>,
    // f/c in cycles per metre, for the sub-bin residual.
    per_metre: f32,
    // Where the line's contributions go (the modulation stage): its measurement's first
    // frame in a pixel's frame record and its frame count, and C_kj for frame k at
    // coeff[coeff_first + k].
    frame_offset: u32,
    frame_count: u32,
    coeff_first: u32,
}

// High word of the 64-bit product of two u32.
fn mul_hi(a: u32, b: u32) -> u32 {
    let a0 = a & 0xffffu;
    let a1 = a >> 16u;
    let b0 = b & 0xffffu;
    let b1 = b >> 16u;
    let p00 = a0 * b0;
    let p01 = a0 * b1;
    let p10 = a1 * b0;
    let p11 = a1 * b1;
    let mid = (p00 >> 16u) + (p01 & 0xffffu) + (p10 & 0xffffu);
    return p11 + (p01 >> 16u) + (p10 >> 16u) + (mid >> 16u);
}

// n · x mod 2^64 for a 64-bit x = (lo, hi).
fn mul_fixed(n: u32, x: vec2<u32>) -> vec2<u32> {
    let lo = n * x.x;
    let hi = n * x.y + mul_hi(n, x.x);
    return vec2<u32>(lo, hi);
}

fn add_fixed(a: vec2<u32>, b: vec2<u32>) -> vec2<u32> {
    let lo = a.x + b.x;
    let carry = select(0u, 1u, lo < a.x);
    return vec2<u32>(lo, a.y + b.y + carry);
}

// Phase in cycles, [0, 1), of the path origin·q + bin·Δ + residual_m.
fn phase_cycles(line: Line, origin_quanta: u32, bin: u32, residual_m: f32) -> f32 {
    return phase_of_fixed(bin_phase_fixed(line, origin_quanta, bin), line.per_metre, residual_m);
}

// frac(f·(origin·q + bin·Δ)/c) in 64-bit fixed point. Exact, so bin + 1's is this plus
// per_bin (the modulation stage steps through the bins that way).
fn bin_phase_fixed(line: Line, origin_quanta: u32, bin: u32) -> vec2<u32> {
    return add_fixed(mul_fixed(origin_quanta, line.per_quantum), mul_fixed(bin, line.per_bin));
}

// The phase in cycles, [0, 1), of a bin's fixed-point phase plus the sub-bin residual.
fn phase_of_fixed(fixed: vec2<u32>, per_metre: f32, residual_m: f32) -> f32 {
    // The high word alone: an f32 near c then holds c to half an ulp of itself.
    let coarse = f32(fixed.y) * (1.0 / 4294967296.0);
    let c = coarse + per_metre * residual_m;
    return c - floor(c);
}

// (cos, sin) of 2π·c for c in [0, 1), accurate to ~1e-7 on every GPU: Vulkan lets
// built-in sin/cos be off by 2^-11 (lavapipe's error showed as µm rings on a plane).
// Quadrant reduction is exact (Sterbenz), then Taylor polynomials on |x| ≤ π/4.
// CPU twin: beatnote_sensor::phase::cos_sin_cycles.
fn cos_sin_cycles(c: f32) -> vec2<f32> {
    let q = round(4.0 * c);
    let x = 6.28318530717958648 * (c - 0.25 * q);
    let x2 = x * x;
    let s = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362880.0)))));
    let co = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0))));
    let quadrant = u32(q) & 3u;
    if quadrant == 0u {
        return vec2<f32>(co, s);
    } else if quadrant == 1u {
        return vec2<f32>(-s, co);
    } else if quadrant == 2u {
        return vec2<f32>(-co, -s);
    }
    return vec2<f32>(s, -co);
}

// arg(z) in cycles, [0, 1): the built-in atan2 (Vulkan allows 4096 ulp) refined by
// two Newton steps against the accurate cos_sin_cycles.
// CPU twin: beatnote_sensor::phase::arg_cycles.
fn arg_cycles(z: vec2<f32>) -> f32 {
    if z.x == 0.0 && z.y == 0.0 {
        return 0.0;
    }
    var c = atan2(z.y, z.x) * 0.15915494309189535;
    for (var i = 0; i < 2; i++) {
        c = c - floor(c);
        let cs = cos_sin_cycles(c);
        // Residual angle of z rotated by −c, small: atan(t) ≈ t − t³/3.
        let t = (z.y * cs.x - z.x * cs.y) / (z.x * cs.x + z.y * cs.y);
        c += (t - t * t * t / 3.0) * 0.15915494309189535;
    }
    return c - floor(c);
}
