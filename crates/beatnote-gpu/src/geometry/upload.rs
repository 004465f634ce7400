//! The records on the device: the uniform buffer or the texture they are read from, and
//! the bind groups of the stages that read them.

use super::{BvhRecords, TEXTURE_WIDTH, UNIFORM_TEXELS};
use crate::layout::device_bytes;
use crate::{GpuContext, GpuError};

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
        let mut uniform_bytes = vec![0u8; device_bytes::<[u32; 4]>(UNIFORM_TEXELS as u64) as usize];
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
                device_bytes::<[u32; 4]>(texels.len() as u64) >> 20,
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
