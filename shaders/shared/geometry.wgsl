// BVH2 traversal and watertight ray–triangle intersection.
// CPU twin: crates/beatnote-bvh/src/lib.rs (same arithmetic; the tie rule below makes
// the answer independent of the visiting order, so packets agree with it too).
// Packets need shared/lanes.wgsl (or lanes_single.wgsl).
// The stage declares `bvh_tex: texture_2d<u32>`, `bvh_uniform: array<vec4<u32>,
// GEOMETRY_UNIFORM_TEXELS>` (uniform), `wide_nodes` and `wide_triangles` (read-only
// storage, array<vec4<u32>>) and `scene_node_count()` (records, or wide nodes with
// WIDE_BVH; 0 for an empty scene).
// Two layouts, one per strategy (beatnote_gpu::Strategy): the BVH2 records below, shaped
// for lavapipe (uniform buffer or texture, packets, baked triangles), and the GPU
// strategy's wide BVH (shared/wide.wgsl, appended to the GPU strategy's build; the
// CPU-adapter build gets shared/wide_none.wgsl, so it compiles none of that code).

// Host twin: beatnote_bvh::GPU_STACK_SIZE.
const BVH_STACK_SIZE: u32 = 64u;

// Loop iterations this invocation has run. lavapipe (llvmpipe) ends every loop of a
// SIMD batch of 8 invocations once the batch has run 65535 loop iterations in one
// dispatch, silently; the tracer counts its own iterations (every loop body adds one)
// and stops starting new samples well before that (see trace.wgsl).
var<private> loop_iterations: u32;

// The GPU form of the BVH: one rgba32uint texture (`bvh_tex`, declared by the stage) of
// records of record_texels() texels each, then one texel of attributes per record, GEOMETRY_TEXTURE_WIDTH texels a row
// (texture fetches cost about half a storage-buffer load on lavapipe, whose buffer
// loads go lane by lane with bounds checks), or the uniform buffer (BVH_IN_UNIFORM).
// Every record is an inner node and RECORD_TRIANGLES triangles: both children's boxes and
// references, and the largest triangles left in its subtree, so a traversal step fetches
// one record and runs its triangle tests and two box tests, all useful (lavapipe runs both
// sides of every branch: a step that either visited a node or tested a triangle paid for
// both). Record 0 is the root.
// Built from the obvhs BVH2 by beatnote_gpu::geometry::bvh_records; the CPU twin
// (beatnote_bvh::SceneBvh::traverse) traverses the obvhs tree with the same arithmetic
// and tie rule.
// Host twin: beatnote_gpu::geometry.
const GEOMETRY_TEXTURE_SHIFT: u32 = 12u;
const GEOMETRY_TEXTURE_WIDTH: u32 = 4096u;
// Triangles a record holds: 1 or 2, chosen per scene (beatnote_gpu::geometry::bvh_records).
override RECORD_TRIANGLES: u32 = 2u;

fn record_texels() -> u32 {
    return 4u + 3u * RECORD_TRIANGLES;
}
// No child.
const REF_NONE: u32 = 0x7fffffffu;

// A triangle as the tracer uses a hit on it (fetch_triangle).
struct TriangleRecord {
    v0: vec3<f32>,
    v1: vec3<f32>,
    v2: vec3<f32>,
    // cross(v1 − v0, v2 − v0), computed once on the CPU (so both twins use the same bits).
    n: vec3<f32>,
    material: u32,
    source_index: u32,
}

// The records live in `bvh_uniform` instead of the texture (the BVH fits in
// GEOMETRY_UNIFORM_TEXELS texels): lavapipe gathers uniform-buffer loads in a few
// instructions per lane, faster than the texture (docs/performance.md, "Measurements behind the code").
// A specialisation, so only one of the two is compiled.
override BVH_IN_UNIFORM: bool = false;
// Host twin: beatnote_gpu::geometry::UNIFORM_TEXELS (64 KiB: wgpu's default limit;
// lavapipe allows 64 KiB; GpuContext refuses an adapter that allows less): 512 records of
// one triangle, 372 of two, with their attributes.
const GEOMETRY_UNIFORM_TEXELS: u32 = 4096u;

fn geometry_texel(i: u32) -> vec4<u32> {
    if BVH_IN_UNIFORM {
        return bvh_uniform[i];
    }
    return textureLoad(bvh_tex, vec2<u32>(i & (GEOMETRY_TEXTURE_WIDTH - 1u), i >> GEOMETRY_TEXTURE_SHIFT), 0);
}

// A record's texels (beatnote_gpu::geometry::Record):
//   a: child 0's box min, child 0    b: child 0's box max, child 1
//   c: child 1's box min, key 0      d: child 1's box max, key 1
//   e, f, g: slot 0's v0, v1, v2, with its n in their w components
//   h, i, j: slot 1's, the same (two triangles a record; with one, the record ends at g)
// (an empty slot is all zeros: degenerate, never hit). Keys are the tie rule's: the
// triangle's index in the CPU twin's order. After the records, one texel a record: its
// slots' (material, source index) pairs, read only for a hit.
struct Record {
    a: vec4<u32>,
    b: vec4<u32>,
    c: vec4<u32>,
    d: vec4<u32>,
    e: vec4<u32>,
    f: vec4<u32>,
    g: vec4<u32>,
    h: vec4<u32>,
    i: vec4<u32>,
    j: vec4<u32>,
}

fn fetch_record(r: u32) -> Record {
    let i = record_texels() * r;
    var x = Record(geometry_texel(i), geometry_texel(i + 1u), geometry_texel(i + 2u), geometry_texel(i + 3u),
        geometry_texel(i + 4u), geometry_texel(i + 5u), geometry_texel(i + 6u), vec4<u32>(), vec4<u32>(),
        vec4<u32>());
    if RECORD_TRIANGLES == 2u {
        x.h = geometry_texel(i + 7u);
        x.i = geometry_texel(i + 8u);
        x.j = geometry_texel(i + 9u);
    }
    return x;
}

// The triangle in `slot` (Hit.triangle: RECORD_TRIANGLES · record + its slot; with
// WIDE_BVH its index in `wide_triangles`).
fn fetch_triangle(slot: u32) -> TriangleRecord {
    if WIDE_BVH {
        return wide_triangle(slot);
    }
    let r = slot / RECORD_TRIANGLES;
    let k = slot % RECORD_TRIANGLES;
    let i = record_texels() * r + 4u + 3u * k;
    let e = geometry_texel(i);
    let f = geometry_texel(i + 1u);
    let g = geometry_texel(i + 2u);
    let attributes = geometry_texel(record_texels() * scene_node_count() + r);
    let pair = select(attributes.xy, attributes.zw, k == 1u);
    return TriangleRecord(
        bitcast<vec3<f32>>(e.xyz), bitcast<vec3<f32>>(f.xyz), bitcast<vec3<f32>>(g.xyz),
        bitcast<vec3<f32>>(vec3<u32>(e.w, f.w, g.w)), pair.x, pair.y,
    );
}

struct Hit {
    t: f32,
    // Barycentric weights of v1 and v2.
    u: f32,
    v: f32,
    // The triangle's slot (fetch_triangle).
    triangle: u32,
}

const NO_HIT: u32 = 0xffffffffu;

fn safe_inverse(d: vec3<f32>) -> vec3<f32> {
    let tiny = abs(d) < vec3<f32>(1e-30);
    let inv = 1.0 / select(d, vec3<f32>(1.0), tiny);
    let big = select(vec3<f32>(1e30), vec3<f32>(-1e30), d < vec3<f32>(0.0));
    return select(inv, big, tiny);
}

// A box the ray misses.
const BOX_MISS: f32 = 3.40282347e38;

// The axes a ray is parallel to: where safe_inverse replaced a tiny component (the CPU
// twin decides from the same inverse).
fn flat_axes(inv_dir: vec3<f32>) -> vec3<bool> {
    return abs(inv_dir) >= vec3<f32>(1e30);
}

// Slab test: the entry distance (≥ t_min) when the ray meets the box within
// (t_min, t_max), else BOX_MISS. The far distance is widened by 4 ulp so that rounding
// never culls a box the watertight triangle test would hit. On an axis the ray is
// parallel to (`flat`: safe_inverse made the component ±1e30) the slab holds the ray
// for every t where the origin lies in it, bounds included ((bmin − o)·(bmax − o) ≤ 0,
// the two slab distances' product): a ray running exactly along a face still meets the
// triangles touching it, where (bmax − o)·1e30 = 0 would have ended the slab at t = 0.
// Outside it the ±1e30 distances miss (or, for 0 < |d| < 1e-30, meet the slab only
// beyond 1e23 m for a box 0.1 µm away). Taking every such slab to hold the ray, as this
// test did before, let a ray straight down a large flat mesh (a pixel-corner probe at
// the image centre) enter every box of it: 10⁵ triangles ran past llvmpipe's loop
// budget. The product costs nothing measurable, where comparing the origin with both
// bounds did (docs/performance.md, "Measurements behind the code").
// min/max without NaN handling (no operand here is NaN): lavapipe's min and max
// spend a compare and a blend on NaN rules.
fn min_plain(a: f32, b: f32) -> f32 {
    return select(b, a, a < b);
}

fn max_plain(a: f32, b: f32) -> f32 {
    return select(b, a, a > b);
}

fn box_entry(origin: vec3<f32>, inv_dir: vec3<f32>, flat: vec3<bool>, t_min: f32, t_max: f32, bmin: vec3<f32>, bmax: vec3<f32>) -> f32 {
    let t0 = (bmin - origin) * inv_dir;
    let t1 = (bmax - origin) * inv_dir;
    let t0_near = t0 < t1;
    let holds = flat & (t0 * t1 <= vec3<f32>(0.0));
    // (Not NaN: t0 and t1 are finite; a product that overflows is +inf, outside.)
    let lo = select(select(t1, t0, t0_near), vec3<f32>(-1e38), holds);
    let hi = select(select(t0, t1, t0_near), vec3<f32>(1e38), holds);
    let near = max_plain(max_plain(max_plain(lo.x, lo.y), lo.z), t_min);
    let far = min_plain(min_plain(hi.x, hi.y), hi.z) * (1.0 + 4.0 * 1.1920929e-7);
    return select(BOX_MISS, near, near <= min(far, t_max));
}

// The watertight test's per-ray constants: the axis permutation and the shear.
struct RayShear {
    kx: u32,
    ky: u32,
    kz: u32,
    sx: f32,
    sy: f32,
}

fn ray_shear(dir: vec3<f32>) -> RayShear {
    let ad = abs(dir);
    var kz = 2u;
    if ad.x > ad.y {
        if ad.x > ad.z { kz = 0u; }
    } else if ad.y > ad.z {
        kz = 1u;
    }
    var kx = (kz + 1u) % 3u;
    var ky = (kx + 1u) % 3u;
    if dir[kz] < 0.0 {
        let tmp = kx;
        kx = ky;
        ky = tmp;
    }
    let sz = 1.0 / dir[kz];
    return RayShear(kx, ky, kz, dir[kx] * sz, dir[ky] * sz);
}

// Woop, Benthin, Wald (JCGT 2013): no ray slips between triangles sharing an edge.
// `n` = cross(v1 − v0, v2 − v0).
fn intersect_triangle(origin: vec3<f32>, dir: vec3<f32>, k: RayShear, t_min: f32, t_max: f32, v0: vec3<f32>, v1: vec3<f32>, v2: vec3<f32>, n: vec3<f32>) -> Hit {
    let a = v0 - origin;
    let b = v1 - origin;
    let c = v2 - origin;
    let ax = a[k.kx] - k.sx * a[k.kz];
    let ay = a[k.ky] - k.sy * a[k.kz];
    let bx = b[k.kx] - k.sx * b[k.kz];
    let by = b[k.ky] - k.sy * b[k.kz];
    let cx = c[k.kx] - k.sx * c[k.kz];
    let cy = c[k.ky] - k.sy * c[k.kz];
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    // Branch-free: lavapipe runs both sides of every branch, and each early return
    // costs a mask and a blend of every result.
    // Signs on the bits, exact wherever a hit can follow (a NaN u, v or w makes det NaN,
    // refused below): x < 0 ⟺ bits(x) − 1 < −1 (−0 is not negative), x > 0 ⟺ bits(x) > 0.
    // Written as float compares, NIR folds the ORs into min/max, which lavapipe pads with
    // a NaN compare and a blend each; integer min/max are one instruction.
    // The −1 in u32, which wraps on every backend (MSL's signed overflow is undefined).
    let uvw = bitcast<vec3<u32>>(vec3<f32>(u, v, w));
    let below = bitcast<vec3<i32>>(uvw - vec3<u32>(1u));
    let bits = bitcast<vec3<i32>>(uvw);
    let straddles = (min(min(below.x, below.y), below.z) < -1) & (max(max(bits.x, bits.y), bits.z) > 0);
    let det = u + v + w;
    // Ordered compares: NaN (and ±inf, 0) fail.
    let degenerate = !((abs(det) > 0.0) & (abs(det) <= 3.4e38));
    let inv_det = 1.0 / det;
    // The edge tests above decide hit or miss (watertight); the distance comes from
    // the plane equation, whose rounding does not grow with the shear (grazing rays).
    let t = dot(n, a) / dot(n, dir);
    let hit = !straddles & !degenerate & (t > t_min) & (t < t_max);
    return Hit(t, v * inv_det, w * inv_det, select(NO_HIT, 0u, hit));
}

// A box or stack entry is skipped only when its entry distance exceeds the closest hit
// by more than rounding (8 ulp): a triangle hit at exactly the closest distance is then
// always tested, whatever the visiting order (see the tie rule in traverse).
const CULL_MARGIN: f32 = 1.0 + 8.0 * 1.1920929e-7;

// The next f32 above t for finite t ≥ 0 (intersect_triangle's test t' < next_above(t)
// then accepts t' = t), else t.
fn next_above(t: f32) -> f32 {
    if t >= 0.0 && t < 3.40282347e38 {
        return bitcast<f32>(bitcast<u32>(t) + 1u);
    }
    return t;
}

// `h` (the triangle in `slot`) when `better`, else `best`.
fn closer(best: Hit, h: Hit, slot: u32, better: bool) -> Hit {
    return Hit(select(best.t, h.t, better), select(best.u, h.u, better), select(best.v, h.v, better),
        select(best.triangle, slot, better));
}

// The traversal stack: a private global, not a local of traverse, because WGSL
// zero-initialises a local array on every call, and lavapipe spends longer clearing 64
// entries per ray than traversing a small BVH (docs/performance.md, "Measurements behind the code").
// Entries: (reference, entry distance bits).
var<private> bvh_stack: array<vec2<u32>, BVH_STACK_SIZE>;

// Closest hit in (t_min, t_max) of one ray per invocation; Hit.triangle == NO_HIT when
// nothing is hit, else the triangle's slot. `any_hit` stops at the first hit (shadow
// rays).
fn trace_ray(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32, any_hit: bool) -> Hit {
    return traverse(origin, dir, t_min, t_max, any_hit, false, true);
}

// The same for a packet: every lane of the subgroup calls it together (uniform control
// flow) with its own ray; `lane_active` false makes a lane follow without testing. The
// packet visits every node some lane's ray enters, fetching each record once for all
// lanes (fetch_record_shared): camera rays of neighbouring pixels share most of their
// nodes. The answer of each lane is the one trace_ray gives for its ray.
fn trace_ray_packet(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32, any_hit: bool, lane_active: bool) -> Hit {
    return traverse(origin, dir, t_min, t_max, any_hit, true, lane_active);
}

// Every triangle compiled into the shader as constants instead of the BVH (small
// enclosures, path tracing: beatnote_gpu::geometry::BvhRecords::bake_pays). The stage
// then calls traverse_baked (generated by beatnote_gpu::geometry::baked_traversal_wgsl,
// or shared/baked_none.wgsl when nothing is baked), which runs baked_test on every
// triangle: no loads, no loop, no lane votes, and the answer traverse gives (same
// arithmetic, same tie rule, same slot numbering); shadow rays call occluded_baked,
// which ORs baked_blocks over every triangle: traverse's any-hit answer.
override BAKED: bool = false;

// One triangle of traverse_baked: the step's triangle test of traverse, on constants.
// traverse_baked tests the triangles in ascending key order, so traverse's tie rule (the
// lower key wins an equal distance) is a strict `t < best.t`: a later triangle at the
// same distance has the higher key. No key to carry and compare, no next_above.
fn baked_test(best: ptr<function, Hit>, origin: vec3<f32>, dir: vec3<f32>, shear: RayShear, t_min: f32,
    v0: vec3<f32>, v1: vec3<f32>, v2: vec3<f32>, n: vec3<f32>, slot: u32) {
    let h = intersect_triangle(origin, dir, shear, t_min, (*best).t, v0, v1, v2, n);
    *best = closer(*best, h, slot, h.triangle != NO_HIT);
}

// One triangle of occluded_baked: does it block (t_min, t_max)? (No closest hit to keep:
// a third less work than baked_test.)
fn baked_blocks(origin: vec3<f32>, dir: vec3<f32>, shear: RayShear, t_min: f32, t_max: f32, v0: vec3<f32>,
    v1: vec3<f32>, v2: vec3<f32>, n: vec3<f32>) -> bool {
    return intersect_triangle(origin, dir, shear, t_min, t_max, v0, v1, v2, n).triangle != NO_HIT;
}

// Ordered traversal: a record's triangles are tested, then its two children together;
// the nearer (child 0 on a tie; for a packet, lane 0's nearer) is visited next and the
// farther pushed with its entry distance; a lone ray drops a popped entry beyond its
// closest hit. The stack never holds more than the tree depth (checked when the BVH is
// built). `packet` is a constant at every call site, so each caller compiles only its
// own variant.
//
// Tie rule: of two hits at the same distance the lower key (the slot's key in the record:
// the triangle's index in the CPU twin's order) wins.
// With the culling margin this makes the answer independent of the visiting order, so a
// packet (which visits in its own order) and a lone ray, and the CPU twin, pick the same
// triangle.
fn traverse(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32, any_hit: bool, packet: bool, lane_active: bool) -> Hit {
    if WIDE_BVH {
        return traverse_wide(origin, dir, t_min, t_max, any_hit, lane_active);
    }
    var best: Hit;
    best.triangle = NO_HIT;
    best.t = t_max;
    // The key of the closest hit so far; 0 before the first, so that a hit at exactly
    // t_max is refused (the interval stays open).
    var best_key = 0u;
    if scene_node_count() == 0u || (!packet && !lane_active) {
        return best;
    }
    let inv_dir = safe_inverse(dir);
    let flat = flat_axes(inv_dir);
    let shear = ray_shear(dir);
    var sp = 0u;
    var r = 0u;
    // Packet: this lane has its answer (or none to find) and follows the others.
    var done = !lane_active;
    loop {
        loop_iterations += 1u;
        var x: Record;
        if packet {
            x = fetch_record_shared(r);
        } else {
            x = fetch_record(r);
        }
        // h.t ≤ best.t here; equal distances go to the lower key. Selects, not a branch
        // (a lane that is done ignores the test).
        // Both tests against the same t_max, so they run side by side (the step is a
        // chain of dependent instructions otherwise); h1 is then taken only when it is
        // still no farther than the closest hit.
        let t_max_step = next_above(best.t);
        let h0 = intersect_triangle(origin, dir, shear, t_min, t_max_step,
            bitcast<vec3<f32>>(x.e.xyz), bitcast<vec3<f32>>(x.f.xyz), bitcast<vec3<f32>>(x.g.xyz),
            bitcast<vec3<f32>>(vec3<u32>(x.e.w, x.f.w, x.g.w)));
        // With one triangle a record, slot 1 is all zeros: degenerate, never hit (and a
        // constant the compiler folds away).
        let h1 = intersect_triangle(origin, dir, shear, t_min, t_max_step,
            bitcast<vec3<f32>>(x.h.xyz), bitcast<vec3<f32>>(x.i.xyz), bitcast<vec3<f32>>(x.j.xyz),
            bitcast<vec3<f32>>(vec3<u32>(x.h.w, x.i.w, x.j.w)));
        let better0 = !done & (h0.triangle != NO_HIT) & ((h0.t < best.t) | (x.c.w < best_key));
        best = closer(best, h0, RECORD_TRIANGLES * r, better0);
        best_key = select(best_key, x.c.w, better0);
        let better1 = RECORD_TRIANGLES == 2u & !done & (h1.triangle != NO_HIT) & (h1.t <= best.t) & ((h1.t < best.t) | (x.d.w < best_key));
        best = closer(best, h1, RECORD_TRIANGLES * r + 1u, better1);
        best_key = select(best_key, x.d.w, better1);
        if any_hit {
            let found = better0 | better1;
            if !packet && found {
                return best;
            }
            done = done | found;
        }
        if packet && any_hit && lanes_or(select(1u, 0u, done)) == 0u {
            break;
        }
        let ref0 = x.a.w;
        let ref1 = x.b.w;
        let cull = best.t * CULL_MARGIN;
        var t0 = box_entry(origin, inv_dir, flat, t_min, cull, bitcast<vec3<f32>>(x.a.xyz), bitcast<vec3<f32>>(x.b.xyz));
        var t1 = box_entry(origin, inv_dir, flat, t_min, cull, bitcast<vec3<f32>>(x.c.xyz), bitcast<vec3<f32>>(x.d.xyz));
        t0 = select(t0, BOX_MISS, (ref0 == REF_NONE) | done);
        t1 = select(t1, BOX_MISS, (ref1 == REF_NONE) | done);
        var hit0 = t0 != BOX_MISS;
        var hit1 = t1 != BOX_MISS;
        var near0 = t0 <= t1;
        if packet {
            let bits = lanes_or(select(0u, 1u, hit0) | select(0u, 2u, hit1));
            hit0 = (bits & 1u) != 0u;
            hit1 = (bits & 2u) != 0u;
            near0 = lanes_first(select(0u, 1u, near0)) != 0u;
        }
        // Branch-free (lavapipe runs both sides of a branch, masked): the farther child is
        // always written above the top of the stack and kept only when both are visited.
        let both = hit0 & hit1;
        bvh_stack[sp] = vec2<u32>(select(ref0, ref1, near0), bitcast<u32>(select(t0, t1, near0)));
        sp = min(sp + select(0u, 1u, both), BVH_STACK_SIZE - 1u);
        var next = select(select(select(REF_NONE, ref1, hit1), ref0, hit0), select(ref1, ref0, near0), both);
        if packet {
            // No culling on pop: the lanes disagree on it, and the children's box tests
            // cull per lane anyway.
            let pop = (next == REF_NONE) & (sp > 0u);
            sp -= select(0u, 1u, pop);
            next = select(next, bvh_stack[sp].x, pop);
            if next == REF_NONE {
                break;
            }
        } else if next == REF_NONE {
            while sp > 0u {
                loop_iterations += 1u;
                sp -= 1u;
                let e = bvh_stack[sp];
                if bitcast<f32>(e.y) <= best.t * CULL_MARGIN {
                    next = e.x;
                    break;
                }
            }
            if next == REF_NONE {
                break;
            }
        }
        r = next;
    }
    return best;
}
