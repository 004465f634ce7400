// The GPU strategy's traversal, appended after shared/geometry.wgsl (whose
// traverse and fetch_triangle hand over to it when WIDE_BVH) in the GPU strategy's
// builds only; the CPU-adapter builds get shared/wide_none.wgsl instead, so that they
// pay nothing for it at pipeline creation (compiled in as dead code, it went through
// naga and lavapipe's front end whole at every start: docs/performance.md, "Measurements behind the code").
// The stage declares `wide_nodes` and `wide_triangles` (read-only storage,
// array<vec4<u32>>).
// ---- The GPU strategy: per-ray traversal of a compressed wide BVH (CWBVH: Ylitie,
// Karras & Laine, HPG 2017) in storage buffers, built by obvhs
// (beatnote_gpu::wide). No subgroup operations, no packets, no baked triangles: the
// established shape for GPUs with 32 or 64 lanes and caches in front of storage (not
// measured on one here; on lavapipe it is the slower shape: docs/speed-notes.md).
const WIDE_BVH: bool = true;
// Host twin: beatnote_gpu::wide::WIDE_STACK_SIZE.
const WIDE_STACK_SIZE: u32 = 32u;
// Node groups still to visit: (first child node, hit bits 24..31 | inner-child mask).
var<private> wide_stack: array<vec2<u32>, WIDE_STACK_SIZE>;

// Triangle `slot` of `wide_triangles` (beatnote_gpu::wide: the records' triangle in
// three texels, then (tie key, material, source index, 0)).
fn wide_triangle(slot: u32) -> TriangleRecord {
    let e = wide_triangles[4u * slot];
    let f = wide_triangles[4u * slot + 1u];
    let g = wide_triangles[4u * slot + 2u];
    let keys = wide_triangles[4u * slot + 3u];
    return TriangleRecord(
        bitcast<vec3<f32>>(e.xyz), bitcast<vec3<f32>>(f.xyz), bitcast<vec3<f32>>(g.xyz),
        bitcast<vec3<f32>>(vec3<u32>(e.w, f.w, g.w)), keys.y, keys.z,
    );
}

// Byte i (0..7) of the eight held in two words.
fn wide_byte(words: vec2<u32>, i: u32) -> u32 {
    return (select(words.x, words.y, i >= 4u) >> ((i & 3u) * 8u)) & 0xffu;
}

// The closest hit in (t_min, t_max), or with `any_hit` the first: the answer traverse
// gives (the same triangle test, tie rule and culling margin; the order of visits differs
// and cannot matter). A node (obvhs's CwBvhNode, five texels of wide_nodes):
//   a: p (the node box's min), bytes (e.x, e.y, e.z, inner-child mask)
//   b: first child node, first triangle, child meta bytes 0..3, 4..7
//   c: child min x bytes 0..3, 4..7, child max x 0..3, 4..7;  d: y;  e: z
// A child's box is p + q · 2^(e − 127) per axis. Child meta: 0 for an empty slot; an
// inner child 24 + its slot; a leaf its first triangle's offset (low 5 bits) and its
// triangle count in unary (high 3 bits). Traversal visits children in the order of the
// ray's octant (the bits of `oct` flip the slot order).
fn traverse_wide(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32, any_hit: bool, lane_active: bool) -> Hit {
    var best: Hit;
    best.triangle = NO_HIT;
    best.t = t_max;
    // As in traverse: 0 before the first hit, so a hit at exactly t_max is refused.
    var best_key = 0u;
    if scene_node_count() == 0u || !lane_active {
        return best;
    }
    let inv_dir = safe_inverse(dir);
    let flat = flat_axes(inv_dir);
    let shear = ray_shear(dir);
    let oct = select(4u, 0u, dir.x < 0.0) | select(2u, 0u, dir.y < 0.0) | select(1u, 0u, dir.z < 0.0);
    var sp = 0u;
    // The root, as a group of one inner child.
    var nodes = vec2<u32>(0u, 0x80000000u);
    // Triangles still to test: (first triangle, hit bits 0..23).
    var tris = vec2<u32>(0u, 0u);
    loop {
        loop_iterations += 1u;
        if (nodes.y & 0xff000000u) != 0u {
            let hits = nodes.y;
            let bit = firstLeadingBit(hits);
            nodes.y &= ~(1u << bit);
            if (nodes.y & 0xff000000u) != 0u {
                wide_stack[sp] = nodes;
                sp = min(sp + 1u, WIDE_STACK_SIZE - 1u);
            }
            let slot = (bit - 24u) ^ oct;
            // Inner children are stored in slot order: count those before this one.
            let index = nodes.x + countOneBits(hits & ~(0xffffffffu << slot));
            let a = wide_nodes[5u * index];
            let b = wide_nodes[5u * index + 1u];
            let c = wide_nodes[5u * index + 2u];
            let d = wide_nodes[5u * index + 3u];
            let e = wide_nodes[5u * index + 4u];
            let p = bitcast<vec3<f32>>(a.xyz);
            let scale = vec3<f32>(bitcast<f32>((a.w & 0xffu) << 23u), bitcast<f32>(((a.w >> 8u) & 0xffu) << 23u),
                bitcast<f32>(((a.w >> 16u) & 0xffu) << 23u));
            // Quantising rounded (box − p) / 2^e outwards in f32 and decoding rounds
            // p + q · 2^e: a few ulp of the coordinates, or 1/256 of a step, whichever is
            // more, keeps every decoded box around its exact one.
            let slack = max(scale * (1.0 / 256.0), (abs(p) + 256.0 * scale) * 4.8e-7);
            let cull = best.t * CULL_MARGIN;
            var hitmask = 0u;
            for (var i = 0u; i < 8u; i++) {
                loop_iterations += 1u;
                let child = wide_byte(b.zw, i);
                if child == 0u {
                    continue;
                }
                let lo = p + vec3<f32>(f32(wide_byte(c.xy, i)), f32(wide_byte(d.xy, i)), f32(wide_byte(e.xy, i))) * scale - slack;
                let hi = p + vec3<f32>(f32(wide_byte(c.zw, i)), f32(wide_byte(d.zw, i)), f32(wide_byte(e.zw, i))) * scale + slack;
                if box_entry(origin, inv_dir, flat, t_min, cull, lo, hi) != BOX_MISS {
                    // Inner: 24..31 (bits 3 and 4 set), one bit at 24 + (slot ^ oct);
                    // leaf: its count's bits at its first triangle's offset.
                    let inner = (child & (child << 1u) & 0x10u) != 0u;
                    let at = select(child & 0x1fu, (child ^ oct) & 0x1fu, inner);
                    hitmask |= ((child >> 5u) & 7u) << at;
                }
            }
            nodes = vec2<u32>(b.x, (hitmask & 0xff000000u) | (a.w >> 24u));
            tris = vec2<u32>(b.y, hitmask & 0x00ffffffu);
        } else {
            nodes = vec2<u32>(0u);
        }
        while tris.y != 0u {
            loop_iterations += 1u;
            let k = firstLeadingBit(tris.y);
            tris.y &= ~(1u << k);
            let slot = tris.x + k;
            let tri = wide_triangle(slot);
            let key = wide_triangles[4u * slot + 3u].x;
            let h = intersect_triangle(origin, dir, shear, t_min, next_above(best.t), tri.v0, tri.v1, tri.v2, tri.n);
            let better = (h.triangle != NO_HIT) & ((h.t < best.t) | (key < best_key));
            best = closer(best, h, slot, better);
            best_key = select(best_key, key, better);
            if any_hit && better {
                return best;
            }
        }
        if (nodes.y & 0xff000000u) == 0u {
            if sp == 0u {
                break;
            }
            sp -= 1u;
            nodes = wide_stack[sp];
        }
    }
    return best;
}
