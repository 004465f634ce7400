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

// The 28 or 40 words of record r, for every lane. Lanes share the load: from the
// uniform buffer lanes 0..7 load four or five words each, from the texture one or two
// texels each, and broadcast them. On lavapipe every load is a per-lane scalar load, so
// a traversal step costs each lane 4 or 5 loads instead of 28 or 40. (With one triangle
// a record, the eighth texel read is the next record's or the attributes' first: never
// past the end, never used.)
fn fetch_record_shared(r: u32) -> Record {
    let l = lane_id & 7u;
    var x: Record;
    if BVH_IN_UNIFORM {
        // Word j of lane l: texel 2j + l / 4, component l % 4.
        let base = record_texels() * r + (l >> 2u);
        let c = l & 3u;
        let w0 = bvh_uniform[base][c];
        let w1 = bvh_uniform[base + 2u][c];
        let w2 = bvh_uniform[base + 4u][c];
        let w3 = bvh_uniform[base + 6u][c];
        x = Record(
            lanes_0_3(w0), lanes_4_7(w0), lanes_0_3(w1), lanes_4_7(w1),
            lanes_0_3(w2), lanes_4_7(w2), lanes_0_3(w3), vec4<u32>(), vec4<u32>(), vec4<u32>(),
        );
        if RECORD_TRIANGLES == 2u {
            let w4 = bvh_uniform[base + 8u][c];
            x.h = lanes_4_7(w3);
            x.i = lanes_0_3(w4);
            x.j = lanes_4_7(w4);
        }
        return x;
    }
    // Texels 0..7 from lanes 0..7, texels 8 and 9 from lanes 0 and 1 (the others repeat
    // them).
    let texel = geometry_texel(record_texels() * r + l);
    x = Record(
        subgroupBroadcast(texel, 0u), subgroupBroadcast(texel, 1u),
        subgroupBroadcast(texel, 2u), subgroupBroadcast(texel, 3u),
        subgroupBroadcast(texel, 4u), subgroupBroadcast(texel, 5u),
        subgroupBroadcast(texel, 6u), vec4<u32>(), vec4<u32>(), vec4<u32>(),
    );
    if RECORD_TRIANGLES == 2u {
        let tail = geometry_texel(record_texels() * r + 8u + (l & 1u));
        x.h = subgroupBroadcast(texel, 7u);
        x.i = subgroupBroadcast(tail, 0u);
        x.j = subgroupBroadcast(tail, 1u);
    }
    return x;
}

// The texel whose components lanes 0..3 (4..7) hold in `w`.
fn lanes_0_3(w: u32) -> vec4<u32> {
    return vec4<u32>(subgroupBroadcast(w, 0u), subgroupBroadcast(w, 1u), subgroupBroadcast(w, 2u), subgroupBroadcast(w, 3u));
}

fn lanes_4_7(w: u32) -> vec4<u32> {
    return vec4<u32>(subgroupBroadcast(w, 4u), subgroupBroadcast(w, 5u), subgroupBroadcast(w, 6u), subgroupBroadcast(w, 7u));
}

// The entry point of a stage that uses lanes (64 invocations a workgroup): records the
// lane, then runs the stage's `stage_main`.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(subgroup_invocation_id) lane: u32) {
    lane_id = lane;
    stage_main(gid);
}
