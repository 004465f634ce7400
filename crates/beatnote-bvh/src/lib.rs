//! Acceleration structure: a BVH2 built on the CPU by obvhs, in the exact layout the
//! WGSL traversal reads (`shaders/shared/geometry.wgsl`), plus the CPU twin of that
//! traversal and of the watertight ray–triangle test (the oracle for GPU tests and
//! the engine of the plain-Rust reference tracer).
//!
//! Why BVH2 and not CWBVH: with obvhs's `small_bvh2_node` feature a node is exactly
//! the 32-byte `{min, prim_count, max, first_index}` the shader reads, so nothing is
//! re-encoded and the traversal is short enough to check line by line against the CPU
//! twin. CWBVH is the known next step for speed once the transport benchmark asks.

use std::time::Duration;

use bytemuck::{Pod, Zeroable};
use glam::{Vec3, Vec3A};
use obvhs::{BvhBuildParams, bvh2::builder::build_bvh2_from_tris, triangle::Triangle};

/// A node of the CPU twin's BVH2. The device reads it re-encoded as records
/// (`beatnote_gpu::geometry::Record`, `Record` in shaders/shared/geometry.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BvhNode {
    pub min: [f32; 3],
    /// 0 for an inner node; otherwise the number of triangles of this leaf.
    pub prim_count: u32,
    pub max: [f32; 3],
    /// Inner node: index of the first of two adjacent children. Leaf: first triangle.
    pub first_index: u32,
}

/// A triangle of the CPU twin: full f32 vertices (never f16-compressed: micrometre path
/// lengths need every bit), `material` in the spare lane of `v0`. The device reads the
/// same f32 bits from its records (`beatnote_gpu::geometry::record_triangle`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTriangle {
    pub v0: [f32; 3],
    pub material: u32,
    pub v1: [f32; 3],
    /// Index of this triangle in the scene's input order (for tests and debugging).
    pub source_index: u32,
    pub v2: [f32; 3],
    pub _pad: u32,
}

impl GpuTriangle {
    pub fn vertices(&self) -> [Vec3; 3] {
        [self.v0.into(), self.v1.into(), self.v2.into()]
    }
}

/// The scene's BVH, triangles reordered so leaves index them directly.
#[derive(Clone, Debug, Default)]
pub struct SceneBvh {
    pub nodes: Vec<BvhNode>,
    pub triangles: Vec<GpuTriangle>,
    /// Depth of the deepest leaf: the traversal stack must hold this many entries.
    pub max_depth: usize,
    /// Exact duplicate triangles dropped before building (reported to the user).
    pub duplicates_removed: usize,
}

/// Deepest tree the GPU traversal stack holds: `BVH_STACK_SIZE` in
/// shaders/shared/geometry.wgsl (checked by beatnote-gpu's `layout` tests).
pub const GPU_STACK_SIZE: usize = 64;

/// Errors from building the BVH.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BvhError {
    /// The tree is deeper than the GPU stack; the scene is pathological (or huge).
    TooDeep { depth: usize, limit: usize },
}

impl std::fmt::Display for BvhError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BvhError::TooDeep { depth, limit } => write!(
                f,
                "BVH depth {depth} exceeds the GPU traversal stack ({limit}); \
                 the geometry has extreme overlap or size disparity"
            ),
        }
    }
}
impl std::error::Error for BvhError {}

impl SceneBvh {
    /// Builds the BVH of `triangles` (world space) with material `material_index[i]`.
    /// An empty scene gives an empty BVH (every ray misses).
    pub fn build(triangles: &[[Vec3; 3]], material_index: &[u32]) -> Result<Self, BvhError> {
        assert_eq!(triangles.len(), material_index.len());
        if triangles.is_empty() {
            return Ok(Self::default());
        }
        // Exact duplicates (the same three vertices in any order, same material) add
        // nothing but make the tree arbitrarily deep: identical boxes cannot be split
        // (200 copies of one triangle gave depth 197). Keep the first of each.
        let mut seen = std::collections::HashSet::with_capacity(triangles.len());
        let kept: Vec<u32> = (0..triangles.len() as u32)
            .filter(|&i| {
                let mut key = triangles[i as usize].map(|v| v.to_array().map(f32::to_bits));
                key.sort_unstable();
                seen.insert((key, material_index[i as usize]))
            })
            .collect();
        let duplicates_removed = triangles.len() - kept.len();
        let tris: Vec<Triangle> = kept
            .iter()
            .map(|&i| {
                let t = &triangles[i as usize];
                Triangle {
                    v0: t[0].into(),
                    v1: t[1].into(),
                    v2: t[2].into(),
                }
            })
            .collect();
        let bvh = {
            let mut build_time = Duration::default();
            // A traversal step costs the GPU about as much as a triangle test (every step
            // fetches one record and runs both tests, see geometry.wgsl): collapse
            // leaves with a node cost of 1 rather than obvhs's CPU-tuned 3.
            let params = BvhBuildParams {
                collapse_traversal_cost: 1.0,
                ..BvhBuildParams::medium_build()
            };
            build_bvh2_from_tris(&tris, params, &mut build_time)
        };
        let nodes: Vec<BvhNode> = bvh
            .nodes
            .iter()
            .map(|n| BvhNode {
                min: n.min.into(),
                prim_count: n.prim_count,
                max: n.max.into(),
                first_index: n.first_index,
            })
            .collect();
        let triangles: Vec<GpuTriangle> = bvh
            .primitive_indices
            .iter()
            .map(|&k| {
                let src = kept[k as usize];
                let t = &triangles[src as usize];
                GpuTriangle {
                    v0: t[0].into(),
                    material: material_index[src as usize],
                    v1: t[1].into(),
                    source_index: src,
                    v2: t[2].into(),
                    _pad: 0,
                }
            })
            .collect();
        let max_depth = tree_depth(&nodes);
        if max_depth > GPU_STACK_SIZE {
            return Err(BvhError::TooDeep {
                depth: max_depth,
                limit: GPU_STACK_SIZE,
            });
        }
        Ok(Self {
            nodes,
            triangles,
            max_depth,
            duplicates_removed,
        })
    }

    /// Closest hit along `origin + t·dir`, t in (t_min, t_max). CPU twin of
    /// `trace_closest` in shaders/shared/geometry.wgsl (same visiting order).
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_far = t_max;
        self.traverse(origin, dir, t_min, &mut t_far, |tri_index, hit| {
            best = Some(Hit {
                triangle: tri_index as u32,
                ..hit
            });
            false
        });
        best
    }

    /// True when something blocks the segment (t_min, t_max). Twin of `occluded` in WGSL.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        let mut blocked = false;
        let mut t_far = t_max;
        self.traverse(origin, dir, t_min, &mut t_far, |_, _| {
            blocked = true;
            true
        });
        blocked
    }

    /// Ordered stack traversal (twin of `traverse` in geometry.wgsl): an inner node
    /// tests both children, descends into the nearer (left on a tie) and pushes the
    /// farther with its entry distance; popped entries beyond the closest hit (by more
    /// than [`CULL_MARGIN`]) are skipped. Of two hits at the same distance the lower
    /// triangle index wins, so the answer does not depend on the visiting order (the GPU
    /// traverses packets of rays in another order). `on_hit` returns true to stop.
    fn traverse(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_far: &mut f32,
        mut on_hit: impl FnMut(usize, Hit) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_dir = safe_inverse(dir);
        let entry = |n: &BvhNode, t_max: f32| {
            box_entry(origin, inv_dir, t_min, t_max, n.min.into(), n.max.into())
        };
        let mut node = &self.nodes[0];
        if entry(node, *t_far * CULL_MARGIN).is_none() {
            return;
        }
        // Index of the closest hit so far (ties go to the lower index).
        let mut best: Option<u32> = None;
        let mut stack = [(0u32, 0.0f32); GPU_STACK_SIZE];
        let mut sp = 0usize;
        loop {
            let mut pop = true;
            if node.prim_count > 0 {
                for i in node.first_index..node.first_index + node.prim_count {
                    if let Some(hit) = intersect_watertight(
                        origin,
                        dir,
                        t_min,
                        next_above(*t_far),
                        &self.triangles[i as usize],
                    ) && (hit.t < *t_far || best.is_some_and(|b| i < b))
                    {
                        *t_far = hit.t;
                        best = Some(i);
                        if on_hit(i as usize, hit) {
                            return;
                        }
                    }
                }
            } else {
                let li = node.first_index;
                let (left, right) = (&self.nodes[li as usize], &self.nodes[li as usize + 1]);
                let cull = *t_far * CULL_MARGIN;
                match (entry(left, cull), entry(right, cull)) {
                    (Some(tl), Some(tr)) => {
                        if tl <= tr {
                            node = left;
                            stack[sp] = (li + 1, tr);
                        } else {
                            node = right;
                            stack[sp] = (li, tl);
                        }
                        sp = (sp + 1).min(GPU_STACK_SIZE - 1);
                        pop = false;
                    }
                    (Some(_), None) => {
                        node = left;
                        pop = false;
                    }
                    (None, Some(_)) => {
                        node = right;
                        pop = false;
                    }
                    (None, None) => {}
                }
            }
            if pop {
                let mut found = false;
                while sp > 0 {
                    sp -= 1;
                    if stack[sp].1 <= *t_far * CULL_MARGIN {
                        node = &self.nodes[stack[sp].0 as usize];
                        found = true;
                        break;
                    }
                }
                if !found {
                    return;
                }
            }
        }
    }
}

/// A box or stack entry is skipped only when it starts beyond the closest hit by more
/// than rounding (8 ulp), so a triangle hit at exactly the closest distance is always
/// tested. `CULL_MARGIN` in shaders/shared/geometry.wgsl is checked against it by
/// beatnote-gpu's `layout` tests.
pub const CULL_MARGIN: f32 = 1.0 + 8.0 * f32::EPSILON;

/// The next f32 above `t` for finite t ≥ 0 (a test `t' < next_above(t)` accepts t' = t),
/// else `t`. Twin of `next_above` in geometry.wgsl.
fn next_above(t: f32) -> f32 {
    if (0.0..f32::MAX).contains(&t) {
        f32::from_bits(t.to_bits() + 1)
    } else {
        t
    }
}

/// A ray–triangle hit: distance and barycentrics of v1 (`u`) and v2 (`v`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
    /// Index into `SceneBvh::triangles` (the reordered list).
    pub triangle: u32,
}

fn tree_depth(nodes: &[BvhNode]) -> usize {
    let mut depth = 0;
    let mut stack = vec![(0u32, 1usize)];
    while let Some((i, d)) = stack.pop() {
        depth = depth.max(d);
        let n = &nodes[i as usize];
        if n.prim_count == 0 {
            stack.push((n.first_index, d + 1));
            stack.push((n.first_index + 1, d + 1));
        }
    }
    depth
}

/// 1/x per component, finite for zero components (so 0·inv is never NaN).
pub fn safe_inverse(d: Vec3) -> Vec3 {
    let f = |x: f32| {
        if x.abs() < 1e-30 {
            1e30f32.copysign(x)
        } else {
            1.0 / x
        }
    };
    Vec3::new(f(d.x), f(d.y), f(d.z))
}

/// The slab test's entry distance (at least `t_min`) when the ray meets the box within
/// (t_min, t_max); the far distance is widened by 4 ulp so that rounding never culls a
/// box the watertight triangle test would hit. On an axis the ray is parallel to (a
/// component [`safe_inverse`] treats as zero) the slab holds the ray for every t where
/// the origin lies in it, bounds included (the two slab distances' product ≤ 0: a ray
/// along a face meets the triangles touching it), and misses it elsewhere. Twin of
/// `box_entry` in geometry.wgsl (see there).
pub fn box_entry(
    origin: Vec3,
    inv_dir: Vec3,
    t_min: f32,
    t_max: f32,
    bmin: Vec3,
    bmax: Vec3,
) -> Option<f32> {
    let t0 = (bmin - origin) * inv_dir;
    let t1 = (bmax - origin) * inv_dir;
    let flat = inv_dir.abs().cmpge(Vec3::splat(1e30));
    let holds = flat & (t0 * t1).cmple(Vec3::ZERO);
    let lo = Vec3::select(holds, Vec3::splat(-1e38), t0.min(t1));
    let hi = Vec3::select(holds, Vec3::splat(1e38), t0.max(t1));
    let near = lo.max_element().max(t_min);
    let far = hi.min_element() * (1.0 + 4.0 * f32::EPSILON);
    (near <= far.min(t_max)).then_some(near)
}

/// Watertight ray–triangle intersection (Woop, Benthin, Wald, JCGT 2013): no ray
/// passes between two triangles that share an edge, whatever the scale. Twin of
/// `intersect_triangle` in shaders/shared/geometry.wgsl.
pub fn intersect_watertight(
    origin: Vec3,
    dir: Vec3,
    t_min: f32,
    t_max: f32,
    tri: &GpuTriangle,
) -> Option<Hit> {
    let abs = dir.abs();
    let kz = if abs.x > abs.y {
        if abs.x > abs.z { 0 } else { 2 }
    } else if abs.y > abs.z {
        1
    } else {
        2
    };
    let mut kx = (kz + 1) % 3;
    let mut ky = (kx + 1) % 3;
    if dir[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    let sz = 1.0 / dir[kz];
    let sx = dir[kx] * sz;
    let sy = dir[ky] * sz;
    let [v0, v1, v2] = tri.vertices();
    let a = v0 - origin;
    let b = v1 - origin;
    let c = v2 - origin;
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
        return None;
    }
    let det = u + v + w;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv_det = 1.0 / det;
    // The edge tests decide hit or miss (watertight); the distance comes from the
    // plane equation, whose rounding does not grow with the shear (grazing rays).
    let n = (v1 - v0).cross(v2 - v0);
    let t = n.dot(a) / n.dot(dir);
    if !(t > t_min && t < t_max) {
        return None;
    }
    // Barycentrics: u weighs v0, v weighs v1, w weighs v2 in this formulation.
    Some(Hit {
        t,
        u: v * inv_det,
        v: w * inv_det,
        triangle: u32::MAX,
    })
}

/// Converts to obvhs's vector type (tests use obvhs as an independent oracle).
pub fn to_vec3a(v: Vec3) -> Vec3A {
    v.into()
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::ray::{Ray, RayHit};

    fn grid(n: usize) -> Vec<[Vec3; 3]> {
        // A bumpy height field of 2·n² triangles.
        let h = |i: usize, j: usize| ((i * 7 + j * 13) % 5) as f32 * 0.05;
        let p = |i: usize, j: usize| Vec3::new(i as f32 / n as f32, h(i, j), j as f32 / n as f32);
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..n {
                tris.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
                tris.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
            }
        }
        tris
    }

    #[test]
    fn node_and_triangle_layout_match_wgsl() {
        assert_eq!(std::mem::size_of::<BvhNode>(), 32);
        assert_eq!(std::mem::offset_of!(BvhNode, prim_count), 12);
        assert_eq!(std::mem::offset_of!(BvhNode, max), 16);
        assert_eq!(std::mem::offset_of!(BvhNode, first_index), 28);
        assert_eq!(std::mem::size_of::<GpuTriangle>(), 48);
        assert_eq!(std::mem::offset_of!(GpuTriangle, material), 12);
        assert_eq!(std::mem::offset_of!(GpuTriangle, v1), 16);
        assert_eq!(std::mem::offset_of!(GpuTriangle, source_index), 28);
        assert_eq!(std::mem::offset_of!(GpuTriangle, v2), 32);
    }

    #[test]
    fn empty_scene_misses() {
        let bvh = SceneBvh::build(&[], &[]).unwrap();
        assert!(
            bvh.closest_hit(Vec3::ZERO, Vec3::Z, 0.0, f32::INFINITY)
                .is_none()
        );
        assert!(!bvh.occluded(Vec3::ZERO, Vec3::Z, 0.0, f32::INFINITY));
    }

    #[test]
    fn cpu_traversal_matches_obvhs() {
        let tris = grid(24);
        let mats = vec![0; tris.len()];
        let bvh = SceneBvh::build(&tris, &mats).unwrap();
        let otris: Vec<Triangle> = tris
            .iter()
            .map(|t| Triangle {
                v0: t[0].into(),
                v1: t[1].into(),
                v2: t[2].into(),
            })
            .collect();
        let obvh = build_bvh2_from_tris(
            &otris,
            BvhBuildParams::fastest_build(),
            &mut Duration::default().clone(),
        );
        let mut state = 0x9e3779b97f4a7c15u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut hits = 0;
        for _ in 0..4000 {
            let o = Vec3::new(rnd() * 1.4 - 0.2, 1.0 + rnd(), rnd() * 1.4 - 0.2);
            let target = Vec3::new(rnd(), rnd() * 0.2, rnd());
            let d = (target - o).normalize();
            let ours = bvh.closest_hit(o, d, 0.0, f32::INFINITY);
            let mut oh = RayHit::none();
            let ray = Ray::new_inf(o.into(), d.into());
            let theirs = obvh
                .ray_traverse(ray, &mut oh, |r, id| {
                    otris[obvh.primitive_indices[id] as usize].intersect(r)
                })
                .then(|| (obvh.primitive_indices[oh.primitive_id as usize], oh.t));
            match (ours, theirs) {
                (Some(h), Some((src, t))) => {
                    hits += 1;
                    assert!((h.t - t).abs() <= 1e-5 * t, "t {} vs {}", h.t, t);
                    let ours_src = bvh.triangles[h.triangle as usize].source_index;
                    // A ray through a shared edge may pick either neighbour, at the same t.
                    if ours_src != src {
                        assert!((h.t - t).abs() <= 1e-6 * t);
                    }
                }
                (None, None) => {}
                (a, b) => panic!("disagree: ours {a:?} obvhs {b:?} for o={o} d={d}"),
            }
        }
        assert!(hits > 1000, "test rays must mostly hit ({hits})");
    }
}
