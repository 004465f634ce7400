// No wide BVH in this build (the CPU-adapter strategy's): shared/geometry.wgsl's
// traverse and fetch_triangle never call these. Replaced by shared/wide.wgsl in the
// GPU strategy's builds.
const WIDE_BVH: bool = false;

fn traverse_wide(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32, any_hit: bool, lane_active: bool) -> Hit {
    return Hit(t_max, 0.0, 0.0, NO_HIT);
}

fn wide_triangle(slot: u32) -> TriangleRecord {
    return TriangleRecord(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0), 0u, 0u);
}
