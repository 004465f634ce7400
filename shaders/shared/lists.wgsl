// Camera rays against their packet's candidate list (beatnote_gpu::camera_lists): a
// direct-light render through a pinhole, on lavapipe, where the lists pay. Every packet
// of 8 neighbouring pixels (the 8 lanes of a subgroup) has the list of the triangles its
// camera rays can hit, in ascending tie key, built on the host once per render; its rays
// test those instead of walking the BVH. Same triangle test, and the strict `t < best.t`
// over keys in ascending order is the BVH's tie rule, so the hits are the BVH's bit for
// bit (tests/camera_lists.rs). A candidate is 4 texels: v0, v1, v2 with the normal in
// their w components, then (slot, material, source index, 0); each lane keeps its share
// of the list and broadcasts it (list_share), and the winner's vertices and attributes
// are kept by selects, so a hit needs no gather afterwards.
// Appended to trace.wgsl with shared/lanes.wgsl; replaces shared/lists_none.wgsl.
const CAMERA_LISTS: bool = true;

// Per packet (pixels list_origin + 8k ..): (first candidate texel, candidate count, 0,
// 0); then the candidates, an even number a packet (padded with an all-zero triangle,
// which no ray hits). Host twin: beatnote_gpu::camera_lists::CameraLists.
@group(0) @binding(16) var<storage, read> camera_lists: array<vec4<u32>>;

// Candidates a list may hold: the render's longest list rounded up
// (beatnote_gpu::camera_lists::shader_capacity), written here when the stage is assembled
// (shaders::Build::CameraLists). lavapipe turns the dynamic index into list_share into a
// ladder of selects over every entry, whose compile time grows with the array
// (docs/performance.md, "Measurements behind the code").
const LIST_CAPACITY: u32 = 128u;

// This invocation's packet: (first candidate texel, candidate count).
var<private> packet_list: vec2<u32>;
// This lane's share of the packet's list, loaded once per dispatch: texel 8j + lane of
// the candidates, so pair j is candidate 2j in lanes 0..3 and 2j + 1 in lanes 4..7.
// (Every sample tests the same list; a storage load runs lane by lane on lavapipe.)
var<private> list_share: array<vec4<u32>, LIST_CAPACITY / 2u>;

// Every lane of the subgroup calls it (uniform control flow); lane 0's packet is every
// lane's (the lanes are consecutive pixels from a multiple of 8 past list_origin).
fn load_packet_list(local: u32) {
    let k = lanes_first((params.tile_start - params.list_origin + local) / 8u);
    packet_list = camera_lists[k].xy;
    for (var j = 0u; 2u * j < packet_list.y; j++) {
        loop_iterations += 1u;
        list_share[j] = camera_lists[packet_list.x + 8u * j + (lane_id & 7u)];
    }
}

// One candidate (its four texels) against the closest hit so far.
struct Closest {
    best: Hit,
    v0: vec3<f32>,
    v1: vec3<f32>,
    v2: vec3<f32>,
    n: vec3<f32>,
    attributes: vec2<u32>,
}

fn test_candidate(c: Closest, origin: vec3<f32>, dir: vec3<f32>, shear: RayShear, e: vec4<u32>, f: vec4<u32>,
    g: vec4<u32>, a: vec4<u32>) -> Closest {
    let c0 = bitcast<vec3<f32>>(e.xyz);
    let c1 = bitcast<vec3<f32>>(f.xyz);
    let c2 = bitcast<vec3<f32>>(g.xyz);
    let cn = bitcast<vec3<f32>>(vec3<u32>(e.w, f.w, g.w));
    let h = intersect_triangle(origin, dir, shear, 0.0, c.best.t, c0, c1, c2, cn);
    let better = h.triangle != NO_HIT;
    return Closest(closer(c.best, h, a.x, better), select(c.v0, c0, better), select(c.v1, c1, better),
        select(c.v2, c2, better), select(c.n, cn, better), select(c.attributes, a.yz, better));
}

// The closest hit of a camera ray of this packet, as closest_surface reports it.
fn closest_camera_hit(origin: vec3<f32>, dir: vec3<f32>) -> SurfaceHit {
    var c = Closest(Hit(3.0e38, 0.0, 0.0, NO_HIT), vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0),
        vec3<f32>(0.0, 0.0, 1.0), vec2<u32>(0u));
    let shear = ray_shear(dir);
    for (var j = 0u; 2u * j < packet_list.y; j++) {
        loop_iterations += 1u;
        let texel = list_share[j];
        c = test_candidate(c, origin, dir, shear, subgroupBroadcast(texel, 0u), subgroupBroadcast(texel, 1u),
            subgroupBroadcast(texel, 2u), subgroupBroadcast(texel, 3u));
        c = test_candidate(c, origin, dir, shear, subgroupBroadcast(texel, 4u), subgroupBroadcast(texel, 5u),
            subgroupBroadcast(texel, 6u), subgroupBroadcast(texel, 7u));
    }
    var out: SurfaceHit;
    out.hit = c.best.triangle != NO_HIT;
    out.t_m = c.best.t;
    out.point = (1.0 - c.best.u - c.best.v) * c.v0 + c.best.u * c.v1 + c.best.v * c.v2;
    let unit = normalize(c.n);
    out.normal = select(unit, -unit, dot(unit, dir) > 0.0);
    out.material = c.attributes.x;
    return out;
}
