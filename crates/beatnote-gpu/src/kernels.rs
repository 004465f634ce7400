//! What every GPU stage uses to run a compute pass: buffers (storage, scratch, uniform,
//! read back), pipelines (naga-validated, specialised, memoised on the device and kept in
//! the pipeline cache) and dispatches. The stages (`render`, `trace`, `noise`, `timing`,
//! the test kernels) import it; it imports none of them.

use bytemuck::Pod;
use wgpu::util::DeviceExt;

use crate::{GpuContext, GpuError, shaders};

/// Invocations per workgroup of the stages dispatched with [`dispatch`] (modulate, noise,
/// decode and the test kernels: `@workgroup_size(64)`).
pub(crate) const WORKGROUP: u32 = 64;

/// Bytes of `buffers`, as allocated.
pub(crate) fn buffer_bytes(buffers: &[&wgpu::Buffer]) -> u64 {
    buffers.iter().map(|b| b.size()).sum()
}

pub(crate) fn storage<T: Pod>(
    ctx: &GpuContext,
    label: &str,
    data: &[T],
    min_items: usize,
) -> wgpu::Buffer {
    // Zero-sized bindings are invalid: pad empty inputs with zeroed items.
    let mut bytes = bytemuck::cast_slice::<T, u8>(data).to_vec();
    let min = min_items.max(1) * std::mem::size_of::<T>();
    if bytes.len() < min {
        bytes.resize(min, 0);
    }
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: &bytes,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
        })
}

pub(crate) fn scratch(ctx: &GpuContext, label: &str, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(16),
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

pub(crate) fn uniform<T: Pod>(ctx: &GpuContext, label: &str, value: &T) -> wgpu::Buffer {
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::bytes_of(value),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        })
}

/// Copies `bytes` of `buffer` (from `offset`) back to the host.
pub(crate) fn read_back<T: Pod>(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    offset: u64,
    bytes: u64,
) -> Result<Vec<T>, GpuError> {
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: bytes.max(4),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(buffer, offset, &staging, 0, bytes);
    ctx.queue.submit([enc.finish()]);
    let slice = staging.slice(..bytes);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    wait(ctx)?;
    rx.recv()
        .map_err(|_| GpuError::Readback("map callback never ran".into()))?
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    let view = slice
        .get_mapped_range()
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    // cast_slice needs alignment the mapping does not promise: copy bytewise.
    let data = bytemuck::pod_collect_to_vec::<u8, T>(&view);
    drop(view);
    staging.unmap();
    Ok(data)
}

pub(crate) fn wait(ctx: &GpuContext) -> Result<(), GpuError> {
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Device(e.to_string()))?;
    Ok(())
}

pub(crate) fn pipeline(
    ctx: &GpuContext,
    stage: &shaders::StageSource,
) -> Result<wgpu::ComputePipeline, GpuError> {
    pipeline_with_constants(ctx, stage, &[])
}

/// A pipeline with its `override` constants set (pipeline specialisation).
pub(crate) fn pipeline_with_constants(
    ctx: &GpuContext,
    stage: &shaders::StageSource,
    constants: &[(&str, f64)],
) -> Result<wgpu::ComputePipeline, GpuError> {
    pipeline_with_baked(ctx, stage, None, shaders::Build::Records, constants)
}

/// The same, with `baked` triangles (the generated `traverse_baked`,
/// [`crate::geometry::baked_traversal_wgsl`]) in a stage that traverses; such a stage's
/// `BAKED` constant says whether they were given. `build`: what else the stage's text
/// carries (the GPU strategy's wide-BVH traversal, camera lists).
pub(crate) fn pipeline_with_baked(
    ctx: &GpuContext,
    stage: &shaders::StageSource,
    baked: Option<&str>,
    build: shaders::Build,
    constants: &[(&str, f64)],
) -> Result<wgpu::ComputePipeline, GpuError> {
    let mut constants = constants.to_vec();
    if stage.traverses {
        constants.push(("BAKED", baked.is_some() as u32 as f64));
    }
    if stage.uses_lanes {
        let eight = ctx.lanes == (shaders::Lanes::Subgroup { eight: true });
        constants.push(("LANES_EIGHT", eight as u32 as f64));
    }
    // Built before on this device (same stage, lanes, baked triangles and constants):
    // the same pipeline. The baked text is hashed whole, the constants printed exactly.
    let key = {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        baked.hash(&mut h);
        let constants: Vec<String> = constants
            .iter()
            .map(|(n, v)| format!("{n}={:016x}", v.to_bits()))
            .collect();
        format!(
            "{}|{:?}|{:016x}|{build:?}|{}",
            stage.name,
            ctx.lanes,
            h.finish(),
            constants.join(",")
        )
    };
    if let Some(p) = ctx.built.lock().expect("pipeline memo").get(&key) {
        return Ok(p);
    }
    // naga first: its errors point at the shader source; wgpu's only say "invalid".
    stage
        .validate_with(ctx.lanes, baked, build)
        .map_err(GpuError::Shader)?;
    let module = ctx
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(stage.name),
            source: wgpu::ShaderSource::Wgsl(stage.source_with(ctx.lanes, baked, build).into()),
        });
    let pipeline = ctx
        .device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(stage.name),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            },
            cache: ctx.pipeline_cache.as_ref().map(|store| {
                store.mark_used();
                &store.cache
            }),
        });
    (ctx.built.lock().expect("pipeline memo")).insert(key, pipeline.clone());
    Ok(pipeline)
}

pub(crate) fn bind(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    })
}

/// Submits one untimed compute pass.
pub(crate) fn dispatch(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    group: &wgpu::BindGroup,
    invocations: u32,
) {
    dispatch_timed(ctx, pipeline, group, invocations, None);
}

/// Submits one compute pass, timed when `timestamp_writes` is given.
pub(crate) fn dispatch_timed(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    group: &wgpu::BindGroup,
    invocations: u32,
    timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
) {
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: None,
            timestamp_writes,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.dispatch_workgroups(invocations.div_ceil(WORKGROUP), 1, 1);
    }
    ctx.queue.submit([enc.finish()]);
}

/// A validation error scope: a wgpu validation error raised while it is pushed (a bug
/// in beatnote) comes back from [`pop`](Self::pop) as [`GpuError::Validation`].
/// Dropped unpopped (an early `?`), it is popped and its error dropped.
pub(crate) struct ValidationScope(wgpu::ErrorScopeGuard);

impl ValidationScope {
    pub(crate) fn push(ctx: &GpuContext) -> Self {
        Self(ctx.device.push_error_scope(wgpu::ErrorFilter::Validation))
    }

    pub(crate) fn pop(self) -> Result<(), GpuError> {
        match pollster::block_on(self.0.pop()) {
            Some(e) => Err(GpuError::Validation(e.to_string())),
            None => Ok(()),
        }
    }
}
