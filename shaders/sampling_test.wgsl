// Test-only stage: BSDF direction sampling (shared/sampling.wgsl) for the GPU χ² tests.
// Invocation i draws random4(seed, i, 0, 0) and samples the material for `wo`; the output
// is (wi, weight), weight < 0 when the sample was rejected (left below the surface).

// Host twin: beatnote_gpu::layout::SampleParams.
struct SampleParams {
    wo: vec3<f32>,
    count: u32,
    material: Material,
    seed: vec2<u32>,
    pad0: u32,
    pad1: u32,
}

@group(0) @binding(0) var<uniform> params: SampleParams;
@group(0) @binding(1) var<storage, read_write> out: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= params.count {
        return;
    }
    let u = random4(params.seed, i, 0u, 0u);
    let s = bsdf_sample(params.material, params.wo, u.xy);
    out[i] = vec4<f32>(s.wi, select(-1.0, s.weight, s.ok));
}
