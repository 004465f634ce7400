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
use obvhs::aabb::Aabb;

mod baked;
mod hoist;
mod upload;

pub use baked::{BAKE_MAX_TRIANGLES, baked_traversal_wgsl};
pub(crate) use upload::{Binding, GeometryRecords, bind_mixed, bind_numbered};
pub use upload::{RecordLayout, record_constants};

/// Texels per row: `GEOMETRY_TEXTURE_WIDTH` in shaders/shared/geometry.wgsl (checked by
/// the `layout` tests).
pub const TEXTURE_WIDTH: u32 = 4096;
/// Texels of the uniform-buffer form (64 KiB: 512 one-triangle or 372 two-triangle
/// records with their attributes): `GEOMETRY_UNIFORM_TEXELS` in
/// shaders/shared/geometry.wgsl (checked by the `layout` tests).
pub const UNIFORM_TEXELS: u32 = 4096;
/// The most triangles a record holds (the shader's `RECORD_TRIANGLES` is 1 or 2, chosen
/// per scene by [`bvh_records`]).
pub const MAX_RECORD_TRIANGLES: usize = 2;
/// Texels of a record of `per_record` triangles: the node (with the triangles' tie keys),
/// then three per triangle: `record_texels()` in shaders/shared/geometry.wgsl.
pub const fn record_texels(per_record: usize) -> usize {
    4 + 3 * per_record
}
/// What a traversal step costs with two triangles a record, relative to one: more
/// instructions per step (885 x86 against 673 in the Cornell box's closest-hit loop), so
/// two pay off only when they save enough steps (docs/performance.md, "Measurements behind the code").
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
/// Its texels are `Record` in shaders/shared/geometry.wgsl.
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

/// The records of `bvh` (none for an empty scene), record 0 the root, with one or two
/// triangles a record, whichever [`BvhRecords::expected_cost`] prefers. Two pay off in
/// small scenes of large triangles (the Cornell box), not in meshes, whose rays need
/// about as many steps either way (docs/performance.md, "Measurements behind the code").
pub fn bvh_records(bvh: &SceneBvh) -> BvhRecords {
    // Side by side: each build is a noticeable part of a large scene's upload.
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
    hoist::Hoister::new(bvh, per_record).build(0, &mut out);
    out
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
