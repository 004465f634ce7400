//! The GPU form of the BVH (what shaders/shared/geometry.wgsl reads): records of one or
//! two triangles (112 or 160 bytes, [`bvh_records`] picks per scene) and a 16-byte
//! attribute texel per record, in a 64 KiB uniform buffer when they fit, else in an
//! rgba32uint texture ([`RecordLayout`]). Every record ([`Record`]) is an inner node *and*
//! its triangles: both children's boxes and references, and the largest triangles left
//! in its subtree. A traversal step fetches one record and runs its triangle tests and
//! two box tests, all of them useful: on lavapipe both sides of a branch run, so a step
//! that either visits a node or tests a triangle paid for both and used one. Record 0 is
//! the root. Path tracing in a small enclosure skips the BVH: [`baked_traversal_wgsl`]
//! compiles every triangle into the trace shader ([`BvhRecords::bake_pays`] decides).
//!
//! Why not a storage buffer: on lavapipe a storage-buffer load runs lane by lane with a
//! bounds check; a texel fetch costs about half of that, a uniform-buffer load less
//! still (measured); elsewhere all three are about as cheap. The CPU twin
//! (`beatnote_bvh::SceneBvh`) traverses the obvhs tree itself with the same arithmetic
//! and tie rule (keyed by the same triangle order), so both pick the same triangle.

use beatnote_bvh::SceneBvh;
use bytemuck::{Pod, Zeroable};
use glam::Vec3A;
use obvhs::aabb::Aabb;

use crate::{GpuContext, GpuError};

/// Texels per row. Keep in sync with `GEOMETRY_TEXTURE_WIDTH` in geometry.wgsl.
pub const TEXTURE_WIDTH: u32 = 4096;
/// Texels of the uniform-buffer form (64 KiB: 512 one-triangle or 372 two-triangle
/// records with their attributes). Keep in sync with
/// `GEOMETRY_UNIFORM_TEXELS` in geometry.wgsl.
pub const UNIFORM_TEXELS: u32 = 4096;
/// The most triangles a record holds (the shader's `RECORD_TRIANGLES` is 1 or 2, chosen
/// per scene by [`bvh_records`]).
pub const MAX_RECORD_TRIANGLES: usize = 2;
/// Texels of a record of `per_record` triangles: the node (with the triangles' tie keys),
/// then three per triangle. Keep in sync with `record_texels` in geometry.wgsl.
pub const fn record_texels(per_record: usize) -> usize {
    4 + 3 * per_record
}
/// What a traversal step costs with two triangles a record, relative to one: 885 x86
/// instructions instead of 673 in the Cornell box's closest-hit loop, and more in time
/// (measured: the steps two triangles a record save pay off only when they are at least
/// 30 % fewer).
const STEP_COST_TWO: f64 = 1.45;
/// No child.
pub const REF_NONE: u32 = 0x7fff_ffff;

/// A triangle as a traversal step reads it: vertices and cross(v1 − v0, v2 − v0) (in f32,
/// exactly as the CPU twin computes it), the normal's components in the spare lanes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct RecordTriangle {
    pub v0: [f32; 3],
    pub n_x: f32,
    pub v1: [f32; 3],
    pub n_y: f32,
    pub v2: [f32; 3],
    pub n_z: f32,
}

/// One record: an inner node and the triangles placed in it, the larger first; a slot
/// with no triangle is all zeros (degenerate: no ray hits it). Only what a traversal step
/// tests is here (28 or 40 words on the device); the triangles' material and source index
/// are in [`BvhRecords::attributes`], read once per hit.
/// Keep in sync with the texel layout in geometry.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Record {
    pub c0_min: [f32; 3],
    pub c0_ref: u32,
    pub c0_max: [f32; 3],
    pub c1_ref: u32,
    pub c1_min: [f32; 3],
    /// Slot 0's index in `SceneBvh::triangles`: the tie rule's key, the one the CPU twin
    /// uses.
    pub order0: u32,
    pub c1_max: [f32; 3],
    /// Slot 1's key.
    pub order1: u32,
    pub triangles: [RecordTriangle; MAX_RECORD_TRIANGLES],
}

/// The records and, one texel per record, its slots' (material, source index) pairs;
/// on the device the attributes follow the records.
#[derive(Clone, Debug, Default)]
pub struct BvhRecords {
    /// Triangles a record holds (1 or 2): the shader's `RECORD_TRIANGLES`.
    pub per_record: usize,
    pub records: Vec<Record>,
    pub attributes: Vec<[u32; 4]>,
}

impl BvhRecords {
    /// No records: what the stages bind when they traverse the wide BVH instead.
    pub fn placeholder() -> Self {
        Self {
            per_record: 1,
            ..Default::default()
        }
    }

    /// Records (each [`record_texels`] long), then attributes: what the texture or
    /// uniform buffer holds.
    pub fn texels(&self) -> Vec<[u32; 4]> {
        let len = record_texels(self.per_record);
        // Room for the texture's padding to whole rows (GeometryRecords pads in place).
        let mut out =
            Vec::with_capacity(self.texel_count().next_multiple_of(TEXTURE_WIDTH as usize));
        for r in &self.records {
            let texels: &[[u32; 4]] = bytemuck::cast_slice(std::slice::from_ref(r));
            out.extend_from_slice(&texels[..len]);
        }
        out.extend_from_slice(&self.attributes);
        out
    }

    /// The length of [`Self::texels`].
    pub fn texel_count(&self) -> usize {
        self.records.len() * (record_texels(self.per_record) + 1)
    }

    /// The most entries the traversal stack holds: the records with two children on the
    /// deepest path (the farther child is pushed only there).
    pub fn stack_depth(&self) -> usize {
        let mut deepest = 0;
        let mut todo = vec![(0u32, 0usize)];
        while let Some((r, depth)) = todo.pop() {
            let Some(rec) = self.records.get(r as usize) else {
                break;
            };
            let both = (rec.c0_ref != REF_NONE && rec.c1_ref != REF_NONE) as usize;
            deepest = deepest.max(depth + both);
            for c in [rec.c0_ref, rec.c1_ref] {
                if c != REF_NONE {
                    todo.push((c, depth + both));
                }
            }
        }
        deepest
    }

    /// The traversal's expected cost for rays spread evenly over the scene (the surface
    /// area heuristic): the steps, Σ over records of the area of the box its parent
    /// tests over the root's, weighed by what a step costs.
    pub fn expected_cost(&self) -> f64 {
        let bounds = |lo: [f32; 3], hi: [f32; 3]| Aabb::new(lo.into(), hi.into());
        let Some(root) = self.records.first() else {
            return 0.0;
        };
        let root_area = (bounds(root.c0_min, root.c0_max)
            .union(&bounds(root.c1_min, root.c1_max))
            .half_area() as f64)
            .max(f64::MIN_POSITIVE);
        let mut steps = 1.0;
        for r in &self.records {
            for (child, lo, hi) in [
                (r.c0_ref, r.c0_min, r.c0_max),
                (r.c1_ref, r.c1_min, r.c1_max),
            ] {
                if child != REF_NONE {
                    steps += (bounds(lo, hi).half_area() as f64 / root_area).min(1.0);
                }
            }
        }
        steps
            * if self.per_record == 2 {
                STEP_COST_TWO
            } else {
                1.0
            }
    }
}

/// What testing one triangle costs a baked traversal, in the units of
/// [`BvhRecords::expected_cost`]. Calibrated on lavapipe with path-traced scenes (4
/// bounces, `Traversal::Baked` against `Bvh`, 4 interleaved pairs each): the Cornell box
/// (34 triangles, SAH cost 4.9) traces in 0.73× the time baked, the furnace icosphere (80,
/// 12.8) in 0.41×, the blocks plane (98, 2.9) in 2.15× (commit f4bec09; at a17c383, with
/// both triangle tests faster, the first two 0.66× and 0.36×). 0.1 bakes the first two
/// (3.4 < 4.9, 8 < 12.8) and not the third (9.8 > 2.9); no scene between the break-even
/// points was measured, so the value leans toward the BVH.
const BAKED_COST_PER_TRIANGLE: f64 = 0.1;
/// The most triangles a baked traversal holds: its code grows with them (every triangle is
/// some 70 x86 instructions in a closest-hit test, 47 in a shadow test), and lavapipe
/// compiles it for every render (measured at f4bec09, end to end minus trace: about +0.5 s
/// at 34 triangles, +1.2 s at 80, +1.7 s at 98).
pub const BAKE_MAX_TRIANGLES: usize = 96;

impl BvhRecords {
    /// Triangles in the records (empty slots not counted).
    pub fn triangle_count(&self) -> usize {
        self.records
            .iter()
            .map(|r| {
                r.triangles[..self.per_record]
                    .iter()
                    .filter(|t| **t != RecordTriangle::default())
                    .count()
            })
            .sum()
    }

    /// Testing every triangle, compiled into the shader, is expected to beat the BVH:
    /// in small enclosures, where incoherent rays visit most records anyway (see
    /// [`baked_traversal_wgsl`]).
    pub fn bake_pays(&self) -> bool {
        let n = self.triangle_count();
        n > 0
            && n <= BAKE_MAX_TRIANGLES
            && n as f64 * BAKED_COST_PER_TRIANGLE < self.expected_cost()
    }
}

/// The WGSL of `traverse_baked` (shared/geometry.wgsl) for these records: every triangle
/// as constants, tested one after the other in ascending tie-key order with the BVH
/// traversal's arithmetic (`baked_test`: the tie rule is then a strict comparison), so it
/// returns the hit the BVH would, in the same slot numbering
/// (fetch_triangle reads the hit's attributes from the records as usual). On lavapipe a
/// BVH step is a chain of lane-by-lane loads, broadcasts and votes (about 880 x86
/// instructions for two triangles); a baked triangle is its test alone, on constants
/// (some 70), so where rays visit most records anyway, testing all of them is cheaper.
/// Also `occluded_baked`, for shadow rays: any triangle in (t_min, t_max), traverse's
/// any-hit answer. Replaces shared/baked_none.wgsl in the assembled stage.
pub fn baked_traversal_wgsl(records: &BvhRecords) -> String {
    use std::fmt::Write;
    let vec = |v: [f32; 3]| {
        format!(
            "bitcast<vec3<f32>>(vec3<u32>({:#x}u, {:#x}u, {:#x}u))",
            v[0].to_bits(),
            v[1].to_bits(),
            v[2].to_bits()
        )
    };
    // (slot, key, "v0, v1, v2, n") of every triangle, in record order.
    let mut triangles = Vec::new();
    for (r, rec) in records.records.iter().enumerate() {
        for (k, t) in rec.triangles[..records.per_record].iter().enumerate() {
            if *t != RecordTriangle::default() {
                let constants = [t.v0, t.v1, t.v2, [t.n_x, t.n_y, t.n_z]]
                    .map(vec)
                    .join(", ");
                let key = [rec.order0, rec.order1][k];
                triangles.push((records.per_record * r + k, key, constants));
            }
        }
    }
    let mut s = format!(
        "// Generated by beatnote_gpu::geometry::baked_traversal_wgsl: {} triangles.\n\
         fn traverse_baked(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32) -> Hit {{\n\
         \x20   var best = Hit(t_max, 0.0, 0.0, NO_HIT);\n\
         \x20   let shear = ray_shear(dir);\n",
        triangles.len()
    );
    // Ascending key: the tie rule becomes first-tested-wins (baked_test).
    triangles.sort_by_key(|&(_, key, _)| key);
    for (slot, _, constants) in &triangles {
        writeln!(
            s,
            "    baked_test(&best, origin, dir, shear, t_min, {constants}, {slot}u);"
        )
        .expect("writing to a String");
    }
    s.push_str(
        "    return best;\n}\n\n\
         fn occluded_baked(origin: vec3<f32>, dir: vec3<f32>, t_min: f32, t_max: f32) -> bool {\n\
         \x20   let shear = ray_shear(dir);\n\
         \x20   var blocked = false;\n",
    );
    for (_, _, constants) in &triangles {
        writeln!(
            s,
            "    blocked = blocked | baked_blocks(origin, dir, shear, t_min, t_max, {constants});"
        )
        .expect("writing to a String");
    }
    s.push_str("    return blocked;\n}\n");
    s
}

/// Triangle `order` of the CPU twin as a traversal step tests it (also the wide BVH's,
/// [`crate::wide`]): the twin's vertices and cross(v1 − v0, v2 − v0) in f32.
pub(crate) fn record_triangle(bvh: &SceneBvh, order: u32) -> RecordTriangle {
    let t = &bvh.triangles[order as usize];
    let [v0, v1, v2] = t.vertices();
    let n = (v1 - v0).cross(v2 - v0);
    RecordTriangle {
        v0: t.v0,
        n_x: n.x,
        v1: t.v1,
        n_y: n.y,
        v2: t.v2,
        n_z: n.z,
    }
}

fn triangle_box(bvh: &SceneBvh, i: u32) -> Aabb {
    Aabb::from_points(&bvh.triangles[i as usize].vertices().map(Vec3A::from))
}

/// Top-down hoisting over the obvhs tree: every record takes the largest (by area)
/// triangles still left in its obvhs subtree, then its two children are built from what
/// is left. Big triangles (walls, floors) are tested near the root, where every ray
/// passes, and the boxes below stay tight around what remains. (Bottom-up, keeping the
/// smaller of the children's spares and passing the larger up, a Cornell box packet took
/// 14.4 steps per bounce ray and 7.1 per shadow ray; top-down, 12.7 and 6.6.)
struct Hoister<'a> {
    bvh: &'a SceneBvh,
    /// Triangles a record takes.
    per_record: usize,
    /// obvhs node → its parent (`NONE` for the root).
    parent: Vec<u32>,
    /// obvhs node → the largest triangle not yet placed in its subtree (`NONE`: empty).
    largest: Vec<u32>,
    /// Triangle → the obvhs leaf holding it.
    leaf_of: Vec<u32>,
    placed: Vec<bool>,
    area: Vec<f32>,
}

const NONE: u32 = u32::MAX;

impl<'a> Hoister<'a> {
    fn new(bvh: &'a SceneBvh, per_record: usize) -> Self {
        let area = bvh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.vertices();
                (b - a).cross(c - a).length()
            })
            .collect();
        let mut h = Self {
            bvh,
            per_record,
            parent: vec![NONE; bvh.nodes.len()],
            largest: vec![NONE; bvh.nodes.len()],
            leaf_of: vec![NONE; bvh.triangles.len()],
            placed: vec![false; bvh.triangles.len()],
            area,
        };
        // Children before parents: reverse preorder.
        let mut order = Vec::with_capacity(bvh.nodes.len());
        let mut todo = vec![0u32];
        while let Some(n) = todo.pop() {
            order.push(n);
            let node = &bvh.nodes[n as usize];
            if node.prim_count == 0 {
                for c in [node.first_index, node.first_index + 1] {
                    h.parent[c as usize] = n;
                    todo.push(c);
                }
            } else {
                for i in node.first_index..node.first_index + node.prim_count {
                    h.leaf_of[i as usize] = n;
                }
            }
        }
        for &n in order.iter().rev() {
            h.largest[n as usize] = h.recount(n);
        }
        h
    }

    /// The larger of two triangles (`NONE` loses); equal areas go to the lower index, so
    /// the records do not depend on anything but the tree.
    fn larger(&self, a: u32, b: u32) -> u32 {
        match (a, b) {
            (NONE, _) => b,
            (_, NONE) => a,
            _ if self.area[b as usize] > self.area[a as usize]
                || (self.area[b as usize] == self.area[a as usize] && b < a) =>
            {
                b
            }
            _ => a,
        }
    }

    /// `largest` of node n from its children (inner) or its triangles (leaf).
    fn recount(&self, n: u32) -> u32 {
        let node = &self.bvh.nodes[n as usize];
        if node.prim_count == 0 {
            self.larger(
                self.largest[node.first_index as usize],
                self.largest[node.first_index as usize + 1],
            )
        } else {
            (node.first_index..node.first_index + node.prim_count)
                .filter(|&i| !self.placed[i as usize])
                .fold(NONE, |best, i| self.larger(best, i))
        }
    }

    /// Places the largest triangle left under node n and updates the nodes above it.
    fn take(&mut self, n: u32) -> u32 {
        let t = self.largest[n as usize];
        self.placed[t as usize] = true;
        let mut m = self.leaf_of[t as usize];
        while m != NONE {
            let now = self.recount(m);
            if now == self.largest[m as usize] {
                break;
            }
            self.largest[m as usize] = now;
            m = self.parent[m as usize];
        }
        t
    }

    /// The records of what is left under obvhs node n (preorder, so a record's first
    /// child follows it): its reference and the bounds of its triangles, or None.
    fn build(&mut self, n: u32, out: &mut BvhRecords) -> Option<(u32, Aabb)> {
        if self.largest[n as usize] == NONE {
            return None;
        }
        let node = self.bvh.nodes[n as usize];
        let inner = node.prim_count == 0;
        let (a, b) = (node.first_index, node.first_index + 1);
        if inner && self.largest[a as usize] == NONE {
            return self.build(b, out);
        }
        if inner && self.largest[b as usize] == NONE {
            return self.build(a, out);
        }
        if !inner {
            let mut left: Vec<u32> = (node.first_index..node.first_index + node.prim_count)
                .filter(|&i| !self.placed[i as usize])
                .collect();
            return self.build_set(&mut left, out);
        }
        let me = out.records.len();
        out.records.push(Record::default());
        out.attributes.push([0; 4]);
        let mut placed = Vec::with_capacity(self.per_record);
        while placed.len() < self.per_record && self.largest[n as usize] != NONE {
            placed.push(self.take(n));
        }
        let (c0, c1) = (self.build(a, out), self.build(b, out));
        Some(self.finish(me, &placed, c0, c1, out))
    }

    /// The records of the triangles `set` left in a leaf: the largest placed first, the
    /// rest halved at the median along the longest axis of their centroids (balanced,
    /// so a leaf adds at most log2 of its size to the traversal stack).
    fn build_set(&mut self, set: &mut [u32], out: &mut BvhRecords) -> Option<(u32, Aabb)> {
        if set.is_empty() {
            return None;
        }
        let take = self.per_record.min(set.len());
        for k in 0..take {
            let top = set[k..]
                .iter()
                .fold(set[k], |best, &i| self.larger(best, i));
            let at = k + set[k..].iter().position(|&i| i == top).unwrap();
            set.swap(k, at);
            self.placed[top as usize] = true;
        }
        let me = out.records.len();
        out.records.push(Record::default());
        out.attributes.push([0; 4]);
        let (placed, rest) = set.split_at_mut(take);
        let placed = placed.to_vec();
        let centroid = |i: u32| triangle_box(self.bvh, i).center();
        let bounds = rest
            .iter()
            .fold(Aabb::INVALID, |mut b, &i| *b.extend(centroid(i)));
        let axis = bounds.diagonal().max_position();
        rest.sort_by(|&i, &j| {
            centroid(i)[axis]
                .total_cmp(&centroid(j)[axis])
                .then(i.cmp(&j))
        });
        let (l, r) = rest.split_at_mut(rest.len().div_ceil(2));
        let c0 = self.build_set(l, out);
        let c1 = self.build_set(r, out);
        Some(self.finish(me, &placed, c0, c1, out))
    }

    /// Writes record `me` (triangles `placed`, children c0 and c1): its reference and
    /// bounds.
    fn finish(
        &self,
        me: usize,
        placed: &[u32],
        c0: Option<(u32, Aabb)>,
        c1: Option<(u32, Aabb)>,
        out: &mut BvhRecords,
    ) -> (u32, Aabb) {
        let mut bounds = placed
            .iter()
            .fold(Aabb::INVALID, |b, &t| b.union(&triangle_box(self.bvh, t)));
        let mut triangles = [RecordTriangle::default(); MAX_RECORD_TRIANGLES];
        let mut order = [0u32; MAX_RECORD_TRIANGLES];
        for (k, &t) in placed.iter().enumerate() {
            triangles[k] = record_triangle(self.bvh, t);
            order[k] = t;
            let tri = &self.bvh.triangles[t as usize];
            out.attributes[me][2 * k..2 * k + 2].copy_from_slice(&[tri.material, tri.source_index]);
        }
        let mut child = |c: Option<(u32, Aabb)>| match c {
            Some((r, b)) => {
                bounds = bounds.union(&b);
                (r, b.min.into(), b.max.into())
            }
            None => (REF_NONE, [0.0; 3], [0.0; 3]),
        };
        let (r0, min0, max0) = child(c0);
        let (r1, min1, max1) = child(c1);
        out.records[me] = Record {
            c0_min: min0,
            c0_ref: r0,
            c0_max: max0,
            c1_ref: r1,
            c1_min: min1,
            order0: order[0],
            c1_max: max1,
            order1: order[1],
            triangles,
        };
        (me as u32, bounds)
    }
}

/// The records of `bvh` (none for an empty scene), record 0 the root, with one or two
/// triangles a record, whichever [`BvhRecords::expected_cost`] prefers. Two pay off in
/// small scenes of large triangles (the Cornell box: bounce packets take 8.0 steps
/// instead of 12.7, −10 % trace time), not in meshes, whose rays need about as many steps
/// either way (the blocks plane: +4 %; 100k triangles: +15 %).
pub fn bvh_records(bvh: &SceneBvh) -> BvhRecords {
    // Side by side: each is 0.3-0.45 s at 1M triangles, on this path before every render.
    let (one, two) = std::thread::scope(|s| {
        let two = s.spawn(|| bvh_records_with(bvh, 2));
        let one = bvh_records_with(bvh, 1);
        (
            one,
            two.join()
                .expect("building the two-triangle records panicked"),
        )
    });
    if two.expected_cost() < one.expected_cost() {
        two
    } else {
        one
    }
}

/// The records of `bvh` with `per_record` (1 or 2) triangles a record.
pub fn bvh_records_with(bvh: &SceneBvh, per_record: usize) -> BvhRecords {
    assert!((1..=MAX_RECORD_TRIANGLES).contains(&per_record));
    let mut out = BvhRecords {
        per_record,
        ..Default::default()
    };
    if bvh.nodes.is_empty() || bvh.triangles.is_empty() {
        return out;
    }
    Hoister::new(bvh, per_record).build(0, &mut out);
    out
}

/// Where the shader reads the records from (the `BVH_IN_UNIFORM` specialisation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordLayout {
    /// An rgba32uint texture: any size.
    Texture,
    /// A 64 KiB uniform buffer: at most 512 one-triangle or 372 two-triangle records,
    /// cheaper to read on lavapipe.
    Uniform,
}

impl RecordLayout {
    /// The uniform buffer when the records fit in it, else the texture.
    pub fn for_records(records: &BvhRecords) -> Self {
        if records.texel_count() <= UNIFORM_TEXELS as usize {
            Self::Uniform
        } else {
            Self::Texture
        }
    }
}

/// The override constants of a stage that traverses records in `layout` of `per_record`
/// triangles each (geometry.wgsl's `BVH_IN_UNIFORM` and `RECORD_TRIANGLES`).
pub fn record_constants(layout: RecordLayout, per_record: usize) -> [(&'static str, f64); 2] {
    [
        (
            "BVH_IN_UNIFORM",
            (layout == RecordLayout::Uniform) as u32 as f64,
        ),
        ("RECORD_TRIANGLES", per_record as f64),
    ]
}

/// The BVH records on the device: the texture and the uniform buffer are both bound
/// (the shader declares both); the one the layout does not use is a placeholder.
pub(crate) struct GeometryRecords {
    pub view: wgpu::TextureView,
    pub uniform: wgpu::Buffer,
    pub layout: RecordLayout,
    /// Records (the shader's `scene_node_count()`; 0 for an empty scene).
    pub records: u32,
    /// Triangles a record holds (the shader's `RECORD_TRIANGLES`).
    pub per_record: usize,
    pub bytes: u64,
}

impl GeometryRecords {
    /// The override constants of the stages that traverse these records.
    pub fn constants(&self) -> [(&'static str, f64); 2] {
        record_constants(self.layout, self.per_record)
    }

    /// The records in `layout` (tests run both layouts on the same scene). Takes them so
    /// that they are freed as soon as their texels exist: at 1M triangles each copy of the
    /// geometry is about 120 MiB, and the upload holds two more (staging, texture).
    pub fn with_layout(
        ctx: &GpuContext,
        records: BvhRecords,
        layout: RecordLayout,
    ) -> Result<Self, GpuError> {
        // The shader's stack clamps at its top entry: a deeper tree would lose nodes.
        let depth = records.stack_depth();
        if depth > beatnote_bvh::GPU_STACK_SIZE {
            return Err(GpuError::TooLarge(format!(
                "the scene's BVH needs a traversal stack of {depth} entries and the shader has {}: \
                 simplify or split its densest mesh",
                beatnote_bvh::GPU_STACK_SIZE
            )));
        }
        let mut texels = records.texels();
        let (record_count, per_record) = (records.records.len() as u32, records.per_record);
        drop(records);
        let mut uniform_bytes = vec![0u8; UNIFORM_TEXELS as usize * 16];
        // In the uniform layout the texture is one row of zeros (a binding must exist).
        if layout == RecordLayout::Uniform {
            let bytes: &[u8] = bytemuck::cast_slice(&texels);
            if bytes.len() > uniform_bytes.len() {
                return Err(GpuError::TooLarge(format!(
                    "{record_count} BVH records ({} texels) do not fit the {UNIFORM_TEXELS}-texel uniform buffer",
                    texels.len()
                )));
            }
            uniform_bytes[..bytes.len()].copy_from_slice(bytes);
            texels.clear();
        }
        let uniform = wgpu::util::DeviceExt::create_buffer_init(
            &ctx.device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("bvh_records_uniform"),
                contents: &uniform_bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            },
        );
        // The texture's texels, padded in place to whole rows.
        let rows = texels.len().div_ceil(TEXTURE_WIDTH as usize).max(1);
        if rows as u32 > ctx.limits.max_texture_dimension_2d {
            return Err(GpuError::TooLarge(format!(
                "the BVH ({} MiB) needs {rows} texture rows; the device allows {}",
                (texels.len() * 16) >> 20,
                ctx.limits.max_texture_dimension_2d
            )));
        }
        texels.resize(rows * TEXTURE_WIDTH as usize, [0; 4]);
        let data: &[u8] = bytemuck::cast_slice(&texels);
        let tex = wgpu::util::DeviceExt::create_texture_with_data(
            &ctx.device,
            &ctx.queue,
            &wgpu::TextureDescriptor {
                label: Some("bvh_records"),
                size: wgpu::Extent3d {
                    width: TEXTURE_WIDTH,
                    height: rows as u32,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba32Uint,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            data,
        );
        Ok(Self {
            view: tex.create_view(&Default::default()),
            bytes: data.len() as u64 + uniform.size(),
            uniform,
            layout,
            records: record_count,
            per_record,
        })
    }
}

/// A bind group entry: a whole buffer or a texture view.
pub(crate) enum Binding<'a> {
    Buffer(&'a wgpu::Buffer),
    Texture(&'a wgpu::TextureView),
}

/// Bindings 0, 1, … in order.
pub(crate) fn bind_mixed(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    bindings: &[Binding],
) -> wgpu::BindGroup {
    let numbered: Vec<(u32, &Binding)> = (0..).zip(bindings).collect();
    bind_entries(ctx, pipeline, &numbered)
}

/// Each binding at its number (a layout may skip numbers).
pub(crate) fn bind_numbered(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    bindings: &[(u32, Binding)],
) -> wgpu::BindGroup {
    let numbered: Vec<(u32, &Binding)> = bindings.iter().map(|(i, b)| (*i, b)).collect();
    bind_entries(ctx, pipeline, &numbered)
}

fn bind_entries(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    bindings: &[(u32, &Binding)],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = bindings
        .iter()
        .map(|&(i, b)| wgpu::BindGroupEntry {
            binding: i,
            resource: match b {
                Binding::Buffer(buf) => buf.as_entire_binding(),
                Binding::Texture(view) => wgpu::BindingResource::TextureView(view),
            },
        })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn records_of(tris: &[[Vec3; 3]], per_record: usize) -> (SceneBvh, BvhRecords) {
        let bvh = SceneBvh::build(tris, &vec![0; tris.len()]).unwrap();
        let recs = bvh_records_with(&bvh, per_record);
        (bvh, recs)
    }

    /// The triangle in slot k of record r: (order key, source index), None when empty.
    fn slot(recs: &BvhRecords, r: usize, k: usize) -> Option<(u32, u32)> {
        let rec = &recs.records[r];
        if rec.triangles[k] == RecordTriangle::default() {
            return None;
        }
        let order = [rec.order0, rec.order1][k];
        Some((order, recs.attributes[r][2 * k + 1]))
    }

    /// The filled slots of record r: (slot, triangle index in the CPU twin's order).
    fn slots(recs: &BvhRecords, r: usize) -> Vec<(usize, u32)> {
        (0..recs.per_record)
            .filter_map(|k| slot(recs, r, k).map(|(order, _)| (k, order)))
            .collect()
    }

    #[test]
    fn every_triangle_sits_in_one_record_inside_every_box_above_it() {
        let tris: Vec<[Vec3; 3]> = (0..37)
            .map(|i| {
                let x = i as f32;
                [
                    Vec3::new(x, 0.0, 0.0),
                    Vec3::new(x + 1.0, 0.0, 0.0),
                    Vec3::new(x, 1.0, (i % 3) as f32),
                ]
            })
            .collect();
        for per_record in [1, 2] {
            one_record_per_triangle_slot(&tris, per_record);
        }
        assert!(
            bvh_records(&SceneBvh::build(&[], &[]).unwrap())
                .records
                .is_empty()
        );
    }

    fn one_record_per_triangle_slot(tris: &[[Vec3; 3]], per_record: usize) {
        let (bvh, recs) = records_of(tris, per_record);
        // A record is full unless its subtree ran out (a leaf's last, or a node whose
        // subtree held a single triangle).
        let records = recs.records.len();
        assert!(records >= tris.len().div_ceil(per_record) && records <= tris.len());
        assert_eq!(recs.attributes.len(), recs.records.len());
        // Walk from the root, carrying the boxes of the path: each record is reached
        // once, its triangles fill its slots from the first, each lies in every box above
        // it with the normal the CPU twin computes, and its attributes are its own.
        let mut seen = vec![0; tris.len()];
        let mut todo = vec![(0u32, Vec::<([f32; 3], [f32; 3])>::new())];
        while let Some((r, boxes)) = todo.pop() {
            let rec = recs.records[r as usize];
            let filled = slots(&recs, r as usize);
            assert!(!filled.is_empty(), "record {r} is empty");
            assert!(
                filled.iter().enumerate().all(|(i, &(k, _))| i == k),
                "record {r}"
            );
            for &(k, order) in &filled {
                let src = &bvh.triangles[order as usize];
                let (_, source) = slot(&recs, r as usize, k).unwrap();
                assert_eq!(source, src.source_index);
                assert_eq!(recs.attributes[r as usize][2 * k], src.material);
                seen[source as usize] += 1;
                let t = rec.triangles[k];
                assert_eq!([t.v0, t.v1, t.v2], [src.v0, src.v1, src.v2]);
                let [v0, v1, v2] = src.vertices();
                assert_eq!([t.n_x, t.n_y, t.n_z], (v1 - v0).cross(v2 - v0).to_array());
                for v in [t.v0, t.v1, t.v2] {
                    for (lo, hi) in &boxes {
                        assert!((0..3).all(|k| lo[k] <= v[k] && v[k] <= hi[k]), "record {r}");
                    }
                }
            }
            for (child, lo, hi) in [
                (rec.c0_ref, rec.c0_min, rec.c0_max),
                (rec.c1_ref, rec.c1_min, rec.c1_max),
            ] {
                if child != REF_NONE {
                    let mut b = boxes.clone();
                    b.push((lo, hi));
                    todo.push((child, b));
                }
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
        // Records of record_texels(per_record) texels, then one attribute texel each.
        let texels = recs.texels();
        assert_eq!(texels.len(), recs.texel_count());
        let attributes_at = recs.records.len() * record_texels(per_record);
        assert_eq!(texels[attributes_at..], recs.attributes[..]);
        // Pushes happen at records with two children; a leaf's median split adds at most
        // log2 of its size to the obvhs tree's depth.
        let depth = recs.stack_depth();
        assert!(
            depth >= 1 && depth <= bvh.max_depth + 3,
            "{depth} vs {}",
            bvh.max_depth
        );
    }

    #[test]
    fn every_record_holds_the_largest_triangles_left_below_it() {
        // Sizes that differ (a scrambled order of scales), scattered along a line.
        let tris: Vec<[Vec3; 3]> = (0..61)
            .map(|i| {
                let x = ((i * 37) % 61) as f32;
                let size = 0.1 + ((i * 17) % 23) as f32 * 0.05;
                [
                    Vec3::new(x, 0.0, 0.0),
                    Vec3::new(x + size, 0.0, 0.0),
                    Vec3::new(x, size, 0.2 * (i % 5) as f32),
                ]
            })
            .collect();
        let (bvh, recs) = records_of(&tris, 2);
        let area = |order: u32| {
            let [a, b, c] = bvh.triangles[order as usize].vertices();
            (b - a).cross(c - a).length()
        };
        // The largest area at and below each record, children after their parent
        // (preorder); a record's slots hold the larger first.
        fn below(recs: &BvhRecords, r: u32, area: &dyn Fn(u32) -> f32) -> f32 {
            let areas: Vec<f32> = slots(recs, r as usize)
                .iter()
                .map(|&(_, o)| area(o))
                .collect();
            assert!(
                areas.windows(2).all(|w| w[0] >= w[1]),
                "record {r}: {areas:?}"
            );
            let smallest = areas.iter().copied().fold(f32::MAX, f32::min);
            let mut m = areas[0];
            let rec = &recs.records[r as usize];
            for c in [rec.c0_ref, rec.c1_ref] {
                if c != REF_NONE {
                    assert!(c > r, "record {r}: child {c} before its parent");
                    let child_max = below(recs, c, area);
                    assert!(
                        smallest >= child_max,
                        "record {r}: a larger triangle sits below it"
                    );
                    m = m.max(child_max);
                }
            }
            m
        }
        let top = below(&recs, 0, &area);
        let all = (0..tris.len() as u32).map(area);
        assert_eq!(top, all.fold(0.0, f32::max));
    }

    #[test]
    fn two_triangles_a_record_only_where_the_estimate_says_they_save_time() {
        use beatnote_transport::test_scenes;
        let per_record = |scene: beatnote_scene::Scene| {
            let g = &scene.geometry;
            bvh_records(&SceneBvh::build(&g.triangles, &g.material_index).unwrap()).per_record
        };
        // Walls: few, large triangles that every ray meets near the root.
        assert_eq!(per_record(test_scenes::cornell_box(8, 8, 1, 4)), 2);
        // Meshes: as many steps either way, each dearer with two.
        assert_eq!(per_record(test_scenes::blocks_plane(8, 8, 1, 2)), 1);
        assert_eq!(per_record(test_scenes::blocks_plane(8, 8, 1, 10_000)), 1);
    }
}
