// Lane operations for adapters without usable subgroups: every invocation is its own
// one-lane packet, so packet traversal is per-ray traversal. Same functions as
// lanes.wgsl.

override LANES_EIGHT: bool = false;

// Always 0.
var<private> lane_id: u32;

fn lanes_or(x: u32) -> u32 {
    return x;
}

fn lanes_first(x: u32) -> u32 {
    return x;
}

fn fetch_record_shared(r: u32) -> Record {
    return fetch_record(r);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    lane_id = 0u;
    stage_main(gid);
}
