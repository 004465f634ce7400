//! The GPU form of the BVH (what shaders/shared/geometry.wgsl reads): 128-byte records,
//! in a 64 KiB uniform buffer when at most 512 of them, else in an rgba32uint texture
//! ([`RecordLayout`]). Every record is an inner node *and* a triangle: its
//! [`NodeRecord`] holds both children's boxes and references, its [`TriangleRecord`]
//! one triangle of its subtree, hoisted there from a leaf ([`bvh_records`]). A traversal
//! step fetches one record (8 texels) and runs one triangle test and two box tests, all
//! of them useful: on lavapipe both sides of a branch run, so a step that either visits
//! a node or tests a triangle paid for both and used one. Record 0 is a virtual root
//! whose child 0 is the real root.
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

/// What a subtree hands its parent: its record (REF_NONE for a bare leaf), the bounds
/// of the triangles placed in its records, and the one triangle left over.
struct Subtree {
    reference: u32,
    bounds: Aabb,
    spare: u32,
}

impl Subtree {
    /// The parent's (reference, box min, box max) for this child.
    fn child(&self) -> (u32, [f32; 3], [f32; 3]) {
        if self.reference == REF_NONE {
            (REF_NONE, [0.0; 3], [0.0; 3])
        } else {
            (
                self.reference,
                self.bounds.min.into(),
                self.bounds.max.into(),
            )
        }
    }
}

/// Builds the records of the subtree under obvhs node `n` (preorder, so a record's
/// children follow it closely). A subtree of m triangles has m − 1 inner nodes: each
/// keeps one triangle and passes one up, the larger-boxed of its children's two spares
/// going up, so big triangles rise toward the root and the boxes below stay tight.
fn build(bvh: &SceneBvh, n: usize, out: &mut Vec<Record>) -> Subtree {
    let node = &bvh.nodes[n];
    if node.prim_count > 0 {
        // A leaf of k triangles: a chain of k − 1 records, the last triangle spare.
        let first = node.first_index;
        let last = first + node.prim_count - 1;
        let mut bounds = Aabb::INVALID;
        let reference = if node.prim_count > 1 {
            out.len() as u32
        } else {
            REF_NONE
        };
        for i in first..last {
            let tail = (i + 1..last).fold(Aabb::INVALID, |b, j| b.union(&triangle_box(bvh, j)));
            let child = if i + 1 < last {
                out.len() as u32 + 1
            } else {
                REF_NONE
            };
            out.push(Record {
                node: NodeRecord {
                    c0_min: tail.min.into(),
                    c0_ref: child,
                    c0_max: tail.max.into(),
                    c1_ref: REF_NONE,
                    ..Default::default()
                },
                triangle: triangle_record(bvh, i),
            });
            bounds = bounds.union(&triangle_box(bvh, i));
        }
        return Subtree {
            reference,
            bounds,
            spare: last,
        };
    }
    let me = out.len();
    out.push(Record::default());
    let a = build(bvh, node.first_index as usize, out);
    let b = build(bvh, node.first_index as usize + 1, out);
    let area = |i: u32| triangle_box(bvh, i).half_area();
    let (kept, spare) = if area(a.spare) >= area(b.spare) {
        (b.spare, a.spare)
    } else {
        (a.spare, b.spare)
    };
    let (r0, min0, max0) = a.child();
    let (r1, min1, max1) = b.child();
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
        triangle: triangle_record(bvh, kept),
    };
    Subtree {
        reference: me as u32,
        bounds: a.bounds.union(&b.bounds).union(&triangle_box(bvh, kept)),
        spare,
    }
}

/// The records of `bvh`: one per triangle (empty for an empty scene). Record 0, the
/// virtual root, holds the triangle left over at the top.
pub fn bvh_records(bvh: &SceneBvh) -> Vec<[u32; 32]> {
    if bvh.nodes.is_empty() {
        return Vec::new();
    }
    let mut out = vec![Record::default()];
    let top = build(bvh, 0, &mut out);
    let (r0, min0, max0) = top.child();
    out[0] = Record {
        node: NodeRecord {
            c0_min: min0,
            c0_ref: r0,
            c0_max: max0,
            c1_ref: REF_NONE,
            ..Default::default()
        },
        triangle: triangle_record(bvh, top.spare),
    };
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
        let bvh = SceneBvh::build(&tris, &vec![0; tris.len()]).unwrap();
        let recs: Vec<Record> = bvh_records(&bvh)
            .iter()
            .map(|r| bytemuck::cast(*r))
            .collect();
        assert_eq!(recs.len(), tris.len());
        // Walk from the virtual root, carrying the boxes of the path: each record is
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
        assert_eq!(recs[0].node.c1_ref, REF_NONE);
        assert!(bvh_records(&SceneBvh::build(&[], &[]).unwrap()).is_empty());
    }
}
