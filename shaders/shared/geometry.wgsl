// BVH2 traversal and watertight ray–triangle intersection.
// CPU twin: crates/beatnote-bvh/src/lib.rs (same visiting order, same arithmetic).

// Keep in sync with beatnote_bvh::BvhNode.
struct BvhNode {
    min: vec3<f32>,
    prim_count: u32,
    max: vec3<f32>,
    first_index: u32,
}

// Keep in sync with beatnote_bvh::GpuTriangle.
struct Triangle {
    v0: vec3<f32>,
    material: u32,
    v1: vec3<f32>,
    source_index: u32,
    v2: vec3<f32>,
    pad: u32,
}

// Keep in sync with beatnote_bvh::GPU_STACK_SIZE.
const BVH_STACK_SIZE: u32 = 64u;

struct Hit {
    t: f32,
    // Barycentric weights of v1 and v2.
    u: f32,
    v: f32,
    triangle: u32,
}

const NO_HIT: u32 = 0xffffffffu;

fn safe_inverse(d: vec3<f32>) -> vec3<f32> {
    let tiny = abs(d) < vec3<f32>(1e-30);
    let inv = 1.0 / select(d, vec3<f32>(1.0), tiny);
    let big = select(vec3<f32>(1e30), vec3<f32>(-1e30), d < vec3<f32>(0.0));
    return select(inv, big, tiny);
}

// Slab test; the far distance is widened by 4 ulp so that rounding never culls a box
// the watertight triangle test would hit.
fn ray_box(origin: vec3<f32>, inv_dir: vec3<f32>, t_min: f32, t_max: f32, bmin: vec3<f32>, bmax: vec3<f32>) -> bool {
    let t0 = (bmin - origin) * inv_dir;
    let t1 = (bmax - origin) * inv_dir;
    let lo = min(t0, t1);
    let hi = max(t0, t1);
    let near = max(max(max(lo.x, lo.y), lo.z), t_min);
    let far = min(min(hi.x, hi.y), hi.z) * (1.0 + 4.0 * 1.1920929e-7);
    return near <= min(far, t_max);
}

// Woop, Benthin, Wald (JCGT 2013): no ray slips between triangles sharing an edge.
fn intersect_triangle(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32, tri: Triangle) -> Hit {
    var miss: Hit;
    miss.triangle = NO_HIT;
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
    let sx = dir[kx] * sz;
    let sy = dir[ky] * sz;
    let a = tri.v0 - origin;
    let b = tri.v1 - origin;
    let c = tri.v2 - origin;
    let ax = a[kx] - sx * a[kz];
    let ay = a[ky] - sy * a[kz];
    let bx = b[kx] - sx * b[kz];
    let by = b[ky] - sy * b[kz];
    let cx = c[kx] - sx * c[kz];
    let cy = c[ky] - sy * c[kz];
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return miss;
    }
    let det = u + v + w;
    // det != det catches NaN; abs(det) > 3.4e38 catches ±inf.
    if det == 0.0 || det != det || abs(det) > 3.4e38 {
        return miss;
    }
    let inv_det = 1.0 / det;
    // The edge tests above decide hit or miss (watertight); the distance comes from
    // the plane equation, whose rounding does not grow with the shear (grazing rays).
    let n = cross(tri.v1 - tri.v0, tri.v2 - tri.v0);
    let t = dot(n, a) / dot(n, dir);
    if !(t > t_min && t < t_max) {
        return miss;
    }
    return Hit(t, v * inv_det, w * inv_det, 0u);
}

// Closest hit in (t_min, t_max); Hit.triangle == NO_HIT when nothing is hit.
// `any_hit` stops at the first hit (shadow rays).
fn trace_ray(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32, any_hit: bool) -> Hit {
    var best: Hit;
    best.triangle = NO_HIT;
    best.t = t_max;
    if scene_node_count() == 0u {
        return best;
    }
    let inv_dir = safe_inverse(dir);
    var stack: array<u32, BVH_STACK_SIZE>;
    stack[0] = 0u;
    var sp = 1u;
    while sp > 0u {
        sp -= 1u;
        let node = bvh_nodes[stack[sp]];
        if !ray_box(origin, inv_dir, t_min, best.t, node.min, node.max) {
            continue;
        }
        if node.prim_count > 0u {
            for (var i = node.first_index; i < node.first_index + node.prim_count; i++) {
                let h = intersect_triangle(origin, dir, t_min, best.t, triangles[i]);
                if h.triangle != NO_HIT {
                    best = Hit(h.t, h.u, h.v, i);
                    if any_hit {
                        return best;
                    }
                }
            }
        } else if sp + 2u <= BVH_STACK_SIZE {
            stack[sp] = node.first_index + 1u;
            stack[sp + 1u] = node.first_index;
            sp += 2u;
        }
    }
    return best;
}
