// Test stage: closest hit of a list of rays (checks BVH traversal against obvhs).
// Prepended: shared/geometry.wgsl; appended: the baked triangles (or
// shared/baked_none.wgsl), shared/wide.wgsl or wide_none.wgsl, then shared/lanes.wgsl
// or lanes_single.wgsl.

struct TestRay {
    origin: vec3<f32>,
    t_max: f32,
    dir: vec3<f32>,
    pad: u32,
}

@group(0) @binding(0) var bvh_tex: texture_2d<u32>;
@group(0) @binding(1) var<storage, read> rays: array<TestRay>;
// (t, source triangle index or NO_HIT as f32 bits)
@group(0) @binding(2) var<storage, read_write> hits: array<vec2<u32>>;
@group(0) @binding(3) var<uniform> node_count: vec4<u32>;
@group(0) @binding(4) var<uniform> bvh_uniform: array<vec4<u32>, GEOMETRY_UNIFORM_TEXELS>;
// The wide BVH (shared/wide.wgsl builds only).
@group(0) @binding(5) var<storage, read> wide_nodes: array<vec4<u32>>;
@group(0) @binding(6) var<storage, read> wide_triangles: array<vec4<u32>>;

fn scene_node_count() -> u32 {
    return node_count.x;
}

// Trace the rays as packets of 8 consecutive rays (trace_ray_packet), else one by one.
override PACKET_TEST: bool = false;

// Entry point: `main` in shared/lanes.wgsl / lanes_single.wgsl calls this.
fn stage_main(gid: vec3<u32>) {
    let n = arrayLength(&rays);
    // Packets: lanes past the end trace along (uniform control flow), writing nothing.
    let ghost = gid.x >= n;
    if ghost && !PACKET_TEST {
        return;
    }
    let i = min(gid.x, n - 1u);
    let r = rays[i];
    var h: Hit;
    if BAKED {
        h = traverse_baked(r.origin, r.dir, 0.0, r.t_max);
    } else if PACKET_TEST {
        h = trace_ray_packet(r.origin, r.dir, 0.0, r.t_max, false, !ghost);
    } else {
        h = trace_ray(r.origin, r.dir, 0.0, r.t_max, false);
    }
    var id = NO_HIT;
    if h.triangle != NO_HIT {
        id = fetch_triangle(h.triangle).source_index;
    }
    if !ghost {
        hits[i] = vec2<u32>(bitcast<u32>(h.t), id);
    }
}
