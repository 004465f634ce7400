// Counter-based random numbers: a pure function of (seed, pixel, sample, dimension),
// so results do not depend on tiling, batching or scheduling.
// CPU twin: crates/beatnote-transport/src/random.rs.

// PCG4D (Jarzynski & Olano, JCGT 2020).
fn pcg4d(v_in: vec4<u32>) -> vec4<u32> {
    var v = v_in * 1664525u + 1013904223u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    v = v ^ (v >> vec4<u32>(16u));
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    return v;
}

// Uniform f32 in [0, 1) from the top 24 bits.
fn to_unit(x: u32) -> f32 {
    return f32(x >> 8u) * (1.0 / 16777216.0);
}

// Two uniforms for (pixel, sample, dimension pair) under a 64-bit seed.
fn random2(seed: vec2<u32>, pixel: u32, sample: u32, dim: u32) -> vec2<f32> {
    let h = pcg4d(vec4<u32>(pixel, sample, dim ^ seed.y, seed.x));
    return vec2<f32>(to_unit(h.x), to_unit(h.y));
}

// Four uniforms for (pixel, sample, dimension). Twin of `random4` in random.rs.
fn random4(seed: vec2<u32>, pixel: u32, sample: u32, dim: u32) -> vec4<f32> {
    let h = pcg4d(vec4<u32>(pixel, sample, dim ^ seed.y, seed.x));
    return vec4<f32>(h >> vec4<u32>(8u)) * (1.0 / 16777216.0);
}
