// Subgroup ("lane") operations for packet traversal, on adapters with subgroups of at
// least 8 lanes. Assembled instead of lanes_single.wgsl when the device has them.
//
// Every caller runs in uniform control flow: all lanes of the subgroup are active (the
// stages keep lanes past the end of a tile running as ghosts), so broadcasting from
// lanes 0..7 is defined.
//
// LANES_EIGHT: the subgroup has exactly 8 lanes (lavapipe). llvmpipe implements
// subgroup reductions as per-lane loops but a broadcast from a constant lane as one
// permute, so there an OR is eight broadcasts; elsewhere subgroupOr is native.
override LANES_EIGHT: bool = false;

// This invocation's lane (set by the entry point below).
var<private> lane_id: u32;

fn lanes_or(x: u32) -> u32 {
    if LANES_EIGHT {
        return subgroupBroadcast(x, 0u) | subgroupBroadcast(x, 1u) | subgroupBroadcast(x, 2u)
            | subgroupBroadcast(x, 3u) | subgroupBroadcast(x, 4u) | subgroupBroadcast(x, 5u)
            | subgroupBroadcast(x, 6u) | subgroupBroadcast(x, 7u);
    }
    return subgroupOr(x);
}

// Lane 0's value, for every lane.
fn lanes_first(x: u32) -> u32 {
    return subgroupBroadcast(x, 0u);
}

// The 16 words of record r, for every lane. Lanes share the load: from the uniform
// buffer lanes 0..7 load two words each, from the texture lanes 0..3 one texel each,
// and broadcast them. On lavapipe every load is a per-lane scalar load, so a traversal
// step costs each lane 2 loads instead of 16.
fn fetch_record_shared(r: u32) -> Record {
    if BVH_IN_UNIFORM {
        let l = lane_id & 7u;
        let w0 = bvh_uniform[4u * r + (l >> 2u)][l & 3u];
        let w1 = bvh_uniform[4u * r + 2u + (l >> 2u)][l & 3u];
        return Record(
            vec4<u32>(subgroupBroadcast(w0, 0u), subgroupBroadcast(w0, 1u), subgroupBroadcast(w0, 2u), subgroupBroadcast(w0, 3u)),
            vec4<u32>(subgroupBroadcast(w0, 4u), subgroupBroadcast(w0, 5u), subgroupBroadcast(w0, 6u), subgroupBroadcast(w0, 7u)),
            vec4<u32>(subgroupBroadcast(w1, 0u), subgroupBroadcast(w1, 1u), subgroupBroadcast(w1, 2u), subgroupBroadcast(w1, 3u)),
            vec4<u32>(subgroupBroadcast(w1, 4u), subgroupBroadcast(w1, 5u), subgroupBroadcast(w1, 6u), subgroupBroadcast(w1, 7u)),
        );
    }
    let texel = geometry_texel(4u * r + (lane_id & 3u));
    return Record(
        subgroupBroadcast(texel, 0u),
        subgroupBroadcast(texel, 1u),
        subgroupBroadcast(texel, 2u),
        subgroupBroadcast(texel, 3u),
    );
}

// The entry point of a stage that uses lanes (64 invocations a workgroup): records the
// lane, then runs the stage's `stage_main`.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(subgroup_invocation_id) lane: u32) {
    lane_id = lane;
    stage_main(gid);
}
