//! The GPU form of the BVH (what shaders/shared/geometry.wgsl reads): 128-byte records,
//! in a 64 KiB uniform buffer when at most 512 of them, else in an rgba32uint texture
//! ([`RecordLayout`]). Every record is an inner node *and* a triangle: its
//! [`NodeRecord`] holds both children's boxes and references, its [`TriangleRecord`]
//! one triangle of its subtree, the largest one left there ([`bvh_records`]). A
//! traversal step fetches one record (8 texels) and runs one triangle test and two box
//! tests, all of them useful: on lavapipe both sides of a branch run, so a step that
//! either visits a node or tests a triangle paid for both and used one. Record 0 is the
//! root.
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
/// Texels of the uniform-buffer form (64 KiB, 512 records). Keep in sync with
/// `GEOMETRY_UNIFORM_TEXELS` in geometry.wgsl.
pub const UNIFORM_TEXELS: u32 = 4096;
/// Texels per record. Keep in sync with `RECORD_TEXELS` in geometry.wgsl.
pub const RECORD_TEXELS: u32 = 8;
/// No child.
pub const REF_NONE: u32 = 0x7fff_ffff;

/// Keep in sync with `NodeRecord` in shaders/shared/geometry.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct NodeRecord {
    pub c0_min: [f32; 3],
    pub c0_ref: u32,
    pub c0_max: [f32; 3],
    pub c1_ref: u32,
    pub c1_min: [f32; 3],
    pub _pad0: u32,
    pub c1_max: [f32; 3],
    pub _pad1: u32,
}

/// Keep in sync with `TriangleRecord` in shaders/shared/geometry.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TriangleRecord {
    pub v0: [f32; 3],
    pub material: u32,
    pub v1: [f32; 3],
    pub source_index: u32,
    pub v2: [f32; 3],
    /// Index in `SceneBvh::triangles`: the tie rule's key, the one the CPU twin uses.
    pub order: u32,
    /// cross(v1 − v0, v2 − v0) in f32, exactly as the CPU twin computes it.
    pub n: [f32; 3],
    pub _pad: u32,
}

/// One record: a node and the triangle hoisted into it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Record {
    pub node: NodeRecord,
    pub triangle: TriangleRecord,
}

fn triangle_record(bvh: &SceneBvh, order: u32) -> TriangleRecord {
    let t = &bvh.triangles[order as usize];
    let [v0, v1, v2] = t.vertices();
    TriangleRecord {
        v0: t.v0,
        material: t.material,
        v1: t.v1,
        source_index: t.source_index,
        v2: t.v2,
        order,
        n: (v1 - v0).cross(v2 - v0).into(),
        _pad: 0,
    }
}

fn triangle_box(bvh: &SceneBvh, i: u32) -> Aabb {
    Aabb::from_points(&bvh.triangles[i as usize].vertices().map(Vec3A::from))
}

/// Top-down hoisting over the obvhs tree: every record takes the largest (by area)
/// triangle still left in its obvhs subtree, then its two children are built from what
/// is left. Big triangles (walls, floors) are tested near the root, where every ray
/// passes, and the boxes below stay tight around what remains. (Bottom-up, keeping the
/// smaller of the children's spares and passing the larger up, a Cornell box packet took
/// 14.4 steps per bounce ray and 7.1 per shadow ray; top-down, 12.7 and 6.6.)
struct Hoister<'a> {
    bvh: &'a SceneBvh,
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
    fn new(bvh: &'a SceneBvh) -> Self {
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
    fn build(&mut self, n: u32, out: &mut Vec<Record>) -> Option<(u32, Aabb)> {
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
        let me = out.len();
        out.push(Record::default());
        let t = self.take(n);
        let (c0, c1) = (self.build(a, out), self.build(b, out));
        Some(self.finish(me, t, c0, c1, out))
    }

    /// The records of the triangles `set` left in a leaf: the largest placed first, the
    /// rest halved at the median along the longest axis of their centroids (balanced,
    /// so a leaf adds at most log2 of its size to the traversal stack).
    fn build_set(&mut self, set: &mut [u32], out: &mut Vec<Record>) -> Option<(u32, Aabb)> {
        let first = *set.first()?;
        let top = set.iter().fold(first, |best, &i| self.larger(best, i));
        let k = set.iter().position(|&i| i == top).unwrap();
        set.swap(0, k);
        self.placed[top as usize] = true;
        let me = out.len();
        out.push(Record::default());
        let rest = &mut set[1..];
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
        Some(self.finish(me, top, c0, c1, out))
    }

    /// Writes record `me` (triangle t, children c0 and c1): its reference and bounds.
    fn finish(
        &self,
        me: usize,
        t: u32,
        c0: Option<(u32, Aabb)>,
        c1: Option<(u32, Aabb)>,
        out: &mut [Record],
    ) -> (u32, Aabb) {
        let mut bounds = triangle_box(self.bvh, t);
        let mut child = |c: Option<(u32, Aabb)>| match c {
            Some((r, b)) => {
                bounds = bounds.union(&b);
                (r, b.min.into(), b.max.into())
            }
            None => (REF_NONE, [0.0; 3], [0.0; 3]),
        };
        let (r0, min0, max0) = child(c0);
        let (r1, min1, max1) = child(c1);
        out[me] = Record {
            node: NodeRecord {
                c0_min: min0,
                c0_ref: r0,
                c0_max: max0,
                c1_ref: r1,
                c1_min: min1,
                _pad0: 0,
                c1_max: max1,
                _pad1: 0,
            },
            triangle: triangle_record(self.bvh, t),
        };
        (me as u32, bounds)
    }
}

/// The records of `bvh`: one per triangle (empty for an empty scene), record 0 the root.
pub fn bvh_records(bvh: &SceneBvh) -> Vec<[u32; 32]> {
    if bvh.nodes.is_empty() || bvh.triangles.is_empty() {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(bvh.triangles.len());
    Hoister::new(bvh).build(0, &mut out);
    debug_assert_eq!(out.len(), bvh.triangles.len());
    out.iter().map(|r| bytemuck::cast(*r)).collect()
}

/// Where the shader reads the records from (the `BVH_IN_UNIFORM` specialisation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordLayout {
    /// An rgba32uint texture: any size.
    Texture,
    /// A 64 KiB uniform buffer: at most 512 records, cheaper to read on lavapipe.
    Uniform,
}

impl RecordLayout {
    /// The uniform buffer when the records fit in it, else the texture.
    pub fn for_records(records: usize) -> Self {
        if records * RECORD_TEXELS as usize <= UNIFORM_TEXELS as usize {
            Self::Uniform
        } else {
            Self::Texture
        }
    }

    /// The override constant of the stages that traverse the BVH.
    pub fn constant(self) -> (&'static str, f64) {
        ("BVH_IN_UNIFORM", (self == Self::Uniform) as u32 as f64)
    }
}

/// The BVH records on the device: the texture and the uniform buffer are both bound
/// (the shader declares both); the one the layout does not use is a placeholder.
pub(crate) struct GeometryRecords {
    pub view: wgpu::TextureView,
    pub uniform: wgpu::Buffer,
    pub layout: RecordLayout,
    /// Records (the shader's `scene_node_count()`; 0 for an empty scene).
    pub records: u32,
    pub bytes: u64,
}

impl GeometryRecords {
    /// The records in the layout that suits their count.
    pub fn new(ctx: &GpuContext, bvh: &SceneBvh) -> Result<Self, GpuError> {
        let records = bvh_records(bvh);
        Self::with_layout(ctx, &records, RecordLayout::for_records(records.len()))
    }

    /// The records in `layout` (tests run both layouts on the same scene).
    pub fn with_layout(
        ctx: &GpuContext,
        records: &[[u32; 32]],
        layout: RecordLayout,
    ) -> Result<Self, GpuError> {
        let mut uniform_bytes = vec![0u8; UNIFORM_TEXELS as usize * 16];
        let texture_records = match layout {
            RecordLayout::Uniform => {
                let bytes: &[u8] = bytemuck::cast_slice(records);
                if bytes.len() > uniform_bytes.len() {
                    return Err(GpuError::TooLarge(format!(
                        "{} BVH records do not fit the {}-record uniform buffer",
                        records.len(),
                        UNIFORM_TEXELS / RECORD_TEXELS
                    )));
                }
                uniform_bytes[..bytes.len()].copy_from_slice(bytes);
                &[][..]
            }
            RecordLayout::Texture => records,
        };
        let uniform = wgpu::util::DeviceExt::create_buffer_init(
            &ctx.device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("bvh_records_uniform"),
                contents: &uniform_bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            },
        );
        let bytes: &[u8] = bytemuck::cast_slice(texture_records);
        let row = TEXTURE_WIDTH as usize * 16;
        let rows = bytes.len().div_ceil(row).max(1);
        if rows as u32 > ctx.limits.max_texture_dimension_2d {
            return Err(GpuError::TooLarge(format!(
                "the BVH ({} MiB) needs {rows} texture rows; the device allows {}",
                bytes.len() >> 20,
                ctx.limits.max_texture_dimension_2d
            )));
        }
        let mut data = bytes.to_vec();
        data.resize(rows * row, 0);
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
            &data,
        );
        Ok(Self {
            view: tex.create_view(&Default::default()),
            bytes: data.len() as u64 + uniform.size(),
            uniform,
            layout,
            records: records.len() as u32,
        })
    }
}

/// A bind group entry: a whole buffer or a texture view.
pub(crate) enum Binding<'a> {
    Buffer(&'a wgpu::Buffer),
    Texture(&'a wgpu::TextureView),
}

pub(crate) fn bind_mixed(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    bindings: &[Binding],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = bindings
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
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

    fn records_of(tris: &[[Vec3; 3]]) -> (SceneBvh, Vec<Record>) {
        let bvh = SceneBvh::build(tris, &vec![0; tris.len()]).unwrap();
        let recs = bvh_records(&bvh)
            .iter()
            .map(|r| bytemuck::cast(*r))
            .collect();
        (bvh, recs)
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
        let (bvh, recs) = records_of(&tris);
        assert_eq!(recs.len(), tris.len());
        // Walk from the root, carrying the boxes of the path: each record is
        // reached once, its triangle lies in every box above it, and the tie key is
        // the triangle's place in the CPU twin's order.
        let mut seen = vec![0; tris.len()];
        let mut todo = vec![(0u32, Vec::<([f32; 3], [f32; 3])>::new())];
        while let Some((r, boxes)) = todo.pop() {
            let rec = recs[r as usize];
            let t = rec.triangle;
            seen[t.source_index as usize] += 1;
            assert_eq!(bvh.triangles[t.order as usize].source_index, t.source_index);
            for v in [t.v0, t.v1, t.v2] {
                for (lo, hi) in &boxes {
                    assert!((0..3).all(|k| lo[k] <= v[k] && v[k] <= hi[k]), "record {r}");
                }
            }
            let n = rec.node;
            for (child, lo, hi) in [
                (n.c0_ref, n.c0_min, n.c0_max),
                (n.c1_ref, n.c1_min, n.c1_max),
            ] {
                if child != REF_NONE {
                    let mut b = boxes.clone();
                    b.push((lo, hi));
                    todo.push((child, b));
                }
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
        assert!(bvh_records(&SceneBvh::build(&[], &[]).unwrap()).is_empty());
    }

    #[test]
    fn every_record_holds_the_largest_triangle_left_below_it() {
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
        let (_, recs) = records_of(&tris);
        let area = |t: &TriangleRecord| {
            let (a, b, c) = (Vec3::from(t.v0), Vec3::from(t.v1), Vec3::from(t.v2));
            (b - a).cross(c - a).length()
        };
        // The largest area below each record, children after their parent (preorder).
        fn below(recs: &[Record], r: u32, area: &dyn Fn(&TriangleRecord) -> f32) -> f32 {
            let rec = &recs[r as usize];
            let mut m = area(&rec.triangle);
            for c in [rec.node.c0_ref, rec.node.c1_ref] {
                if c != REF_NONE {
                    assert!(c > r, "record {r}: child {c} before its parent");
                    let child_max = below(recs, c, area);
                    assert!(
                        area(&rec.triangle) >= child_max,
                        "record {r}: a larger triangle sits below it"
                    );
                    m = m.max(child_max);
                }
            }
            m
        }
        let top = below(&recs, 0, &area);
        assert_eq!(
            top,
            recs.iter().map(|r| area(&r.triangle)).fold(0.0, f32::max)
        );
    }
}
