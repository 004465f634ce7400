//! The GPU form of the BVH (what shaders/shared/geometry.wgsl reads): 64-byte records,
//! in a 64 KiB uniform buffer when at most 1024 of them, else in an rgba32uint texture
//! ([`RecordLayout`]). Record 0 is a virtual root whose child 0 is the real root; every
//! inner node of the obvhs BVH2 becomes a [`NodeRecord`] holding both children's boxes
//! and references; every triangle a [`TriangleRecord`], a leaf's triangles consecutive
//! with the last one flagged. A traversal step then fetches exactly one record (4
//! texels), whether it visits a node or tests a triangle.
//!
//! Why not a storage buffer: on lavapipe a storage-buffer load runs lane by lane with a
//! bounds check; a texel fetch costs about half of that, a uniform-buffer load less
//! still (measured); elsewhere all three are about as cheap. The CPU twin
//! (`beatnote_bvh::SceneBvh`) uses the same arithmetic and tie rule, so both pick the
//! same triangle.

use beatnote_bvh::SceneBvh;
use bytemuck::{Pod, Zeroable};

use crate::{GpuContext, GpuError};

/// Texels per row. Keep in sync with `GEOMETRY_TEXTURE_WIDTH` in geometry.wgsl.
pub const TEXTURE_WIDTH: u32 = 4096;
/// Texels of the uniform-buffer form (64 KiB, 1024 records). Keep in sync with
/// `GEOMETRY_UNIFORM_TEXELS` in geometry.wgsl.
pub const UNIFORM_TEXELS: u32 = 4096;
/// A child reference with this bit starts a run of triangle records.
pub const REF_TRIANGLES: u32 = 0x8000_0000;
/// No child.
pub const REF_NONE: u32 = 0x7fff_ffff;
/// `TriangleRecord::flags`: the last triangle of its leaf.
pub const TRIANGLE_LAST: u32 = 1;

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
    pub flags: u32,
    /// cross(v1 − v0, v2 − v0) in f32, exactly as the CPU twin computes it.
    pub n: [f32; 3],
    pub _pad: u32,
}

/// The records of `bvh` (empty for an empty scene).
pub fn bvh_records(bvh: &SceneBvh) -> Vec<[u32; 16]> {
    if bvh.nodes.is_empty() {
        return Vec::new();
    }
    // Record index of every inner node, in obvhs order, after the virtual root.
    let mut record = vec![u32::MAX; bvh.nodes.len()];
    let mut inner = 0u32;
    for (i, n) in bvh.nodes.iter().enumerate() {
        if n.prim_count == 0 {
            inner += 1;
            record[i] = inner;
        }
    }
    let first_triangle = 1 + inner;
    let reference = |i: usize| {
        let n = &bvh.nodes[i];
        if n.prim_count == 0 {
            record[i]
        } else {
            REF_TRIANGLES | (first_triangle + n.first_index)
        }
    };
    let mut out: Vec<[u32; 16]> = Vec::with_capacity(1 + inner as usize + bvh.triangles.len());
    let root = &bvh.nodes[0];
    out.push(bytemuck::cast(NodeRecord {
        c0_min: root.min,
        c0_ref: reference(0),
        c0_max: root.max,
        c1_ref: REF_NONE,
        ..Default::default()
    }));
    for n in bvh.nodes.iter().filter(|n| n.prim_count == 0) {
        let (l, r) = (n.first_index as usize, n.first_index as usize + 1);
        let (a, b) = (&bvh.nodes[l], &bvh.nodes[r]);
        out.push(bytemuck::cast(NodeRecord {
            c0_min: a.min,
            c0_ref: reference(l),
            c0_max: a.max,
            c1_ref: reference(r),
            c1_min: b.min,
            _pad0: 0,
            c1_max: b.max,
            _pad1: 0,
        }));
    }
    let mut last = vec![false; bvh.triangles.len()];
    for n in bvh.nodes.iter().filter(|n| n.prim_count > 0) {
        last[(n.first_index + n.prim_count - 1) as usize] = true;
    }
    for (t, &is_last) in bvh.triangles.iter().zip(&last) {
        let [v0, v1, v2] = t.vertices();
        out.push(bytemuck::cast(TriangleRecord {
            v0: t.v0,
            material: t.material,
            v1: t.v1,
            source_index: t.source_index,
            v2: t.v2,
            flags: if is_last { TRIANGLE_LAST } else { 0 },
            n: (v1 - v0).cross(v2 - v0).into(),
            _pad: 0,
        }));
    }
    out
}

/// Where the shader reads the records from (the `BVH_IN_UNIFORM` specialisation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordLayout {
    /// An rgba32uint texture: any size.
    Texture,
    /// A 64 KiB uniform buffer: at most 1024 records, cheaper to read on lavapipe.
    Uniform,
}

impl RecordLayout {
    /// The uniform buffer when the records fit in it, else the texture.
    pub fn for_records(records: usize) -> Self {
        if records * 4 <= UNIFORM_TEXELS as usize {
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
        records: &[[u32; 16]],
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
                        UNIFORM_TEXELS / 4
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
    fn records_reference_every_triangle_once_and_flag_leaf_ends() {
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
        let recs = bvh_records(&bvh);
        let inner = bvh.nodes.iter().filter(|n| n.prim_count == 0).count();
        assert_eq!(recs.len(), 1 + inner + tris.len());
        let node = |r: usize| -> NodeRecord { bytemuck::cast(recs[r]) };
        let tri = |r: usize| -> TriangleRecord { bytemuck::cast(recs[r]) };
        // Walk every reference from the virtual root: each triangle is reached once.
        let mut seen = vec![0; tris.len()];
        let mut todo = vec![node(0).c0_ref];
        while let Some(r) = todo.pop() {
            if r & REF_TRIANGLES != 0 {
                let mut i = (r & !REF_TRIANGLES) as usize;
                loop {
                    seen[tri(i).source_index as usize] += 1;
                    if tri(i).flags & TRIANGLE_LAST != 0 {
                        break;
                    }
                    i += 1;
                }
            } else {
                let n = node(r as usize);
                todo.extend([n.c0_ref, n.c1_ref]);
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
        assert_eq!(node(0).c1_ref, REF_NONE);
        assert!(bvh_records(&SceneBvh::build(&[], &[]).unwrap()).is_empty());
    }
}
