// No triangles baked into this stage (BAKED is false, so nothing calls this); replaced
// by the output of beatnote_gpu::geometry::baked_traversal_wgsl when the scene bakes.
fn traverse_baked(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32) -> Hit {
    return Hit(t_max, 0.0, 0.0, NO_HIT);
}

fn occluded_baked(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32) -> bool {
    return false;
}
