// No camera-ray candidate lists in this build: trace.wgsl never calls these (CAMERA_LISTS
// is false). Replaced by shared/lists.wgsl where the lists pay
// (beatnote_gpu::camera_lists).
const CAMERA_LISTS: bool = false;

fn load_packet_list(local: u32) {}

fn closest_camera_hit(origin: vec3<f32>, dir: vec3<f32>) -> SurfaceHit {
    var out: SurfaceHit;
    return out;
}
