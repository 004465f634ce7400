//! What every GPU stage uses to run a compute pass: buffers (storage, scratch, uniform,
//! read back), pipelines (naga-validated, specialised, memoised on the device and kept in
//! the pipeline cache) and dispatches. The stages (`render`, `trace`, `noise`, `timing`,
//! the test kernels) import it; it imports none of them.

use bytemuck::Pod;
use wgpu::util::DeviceExt;

use crate::specialize::specialize;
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
            "{}|{:?}|{}|{:016x}|{build:?}|{}",
            stage.name,
            ctx.lanes,
            ctx.specialize,
            h.finish(),
            constants.join(",")
        )
    };
    if let Some(p) = ctx.built.lock().expect("pipeline memo").get(&key) {
        return Ok(p);
    }
    // naga first: its errors point at the shader source; wgpu's only say "invalid".
    let (module, info) = stage
        .validated_with(ctx.lanes, baked, build)
        .map_err(GpuError::Shader)?;
    // Bound as the whole stage declares them, whatever the constants leave unread.
    let layout = explicit_layout(ctx, stage.name, &module, &info);
    let (module, constants) = if ctx.specialize {
        let module = specialize(
            &module,
            &info,
            &constants,
            &mut shaders::validator_for(ctx.lanes),
        )
        .map_err(|e| GpuError::Shader(format!("{}: {e}", stage.name)))?;
        (module, Vec::new())
    } else {
        (module, constants)
    };
    let module = ctx
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(stage.name),
            source: wgpu::ShaderSource::Naga(std::borrow::Cow::Owned(module)),
        });
    let pipeline = ctx
        .device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(stage.name),
            layout: Some(&layout),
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

/// The bind group layout the unspecialised entry point would get from wgpu: every buffer
/// it uses, whether or not a branch the constants removed was its only reader, so the
/// host binds the same buffers to every variant.
fn explicit_layout(
    ctx: &GpuContext,
    label: &str,
    module: &naga::Module,
    info: &naga::valid::ModuleInfo,
) -> wgpu::PipelineLayout {
    let (index, _) = module
        .entry_points
        .iter()
        .enumerate()
        .find(|(_, e)| e.name == "main")
        .expect("every stage has a compute entry point `main`");
    let uses = info.get_entry_point(index);
    let mut entries: Vec<wgpu::BindGroupLayoutEntry> = module
        .global_variables
        .iter()
        .filter(|(h, _)| !uses[*h].is_empty())
        .filter_map(|(_, g)| {
            let binding = g.binding.as_ref()?;
            assert_eq!(
                binding.group, 0,
                "{label}: beatnote's stages bind group 0 only"
            );
            let buffer = |ty| wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            };
            let ty = match (g.space, &module.types[g.ty].inner) {
                (naga::AddressSpace::Uniform, _) => buffer(wgpu::BufferBindingType::Uniform),
                (naga::AddressSpace::Storage { access }, _) => {
                    buffer(wgpu::BufferBindingType::Storage {
                        read_only: !access.contains(naga::StorageAccess::STORE),
                    })
                }
                (
                    naga::AddressSpace::Handle,
                    &naga::TypeInner::Image {
                        dim: naga::ImageDimension::D2,
                        arrayed: false,
                        class: naga::ImageClass::Sampled { kind, multi: false },
                    },
                ) => wgpu::BindingType::Texture {
                    sample_type: match kind {
                        naga::ScalarKind::Uint => wgpu::TextureSampleType::Uint,
                        naga::ScalarKind::Sint => wgpu::TextureSampleType::Sint,
                        _ => wgpu::TextureSampleType::Float { filterable: false },
                    },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                (space, inner) => panic!(
                    "{label}: binding {} ({space:?}, {inner:?}) has no layout rule here",
                    binding.binding
                ),
            };
            Some(wgpu::BindGroupLayoutEntry {
                binding: binding.binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty,
                count: None,
            })
        })
        .collect();
    entries.sort_by_key(|e| e.binding);
    let group = ctx
        .device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries: &entries,
        });
    ctx.device
        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &[Some(&group)],
            immediate_size: 0,
        })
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

/// Dispatches `pipeline` once over no pixels if it has never run on this device: the
/// driver's compilation at a pipeline's first dispatch (llvmpipe compiles then, not at
/// pipeline creation; a GPU driver does almost nothing) happens here, where the stage
/// table bills it to "compile", instead of inside the stage's first timed pass. `group`
/// must bind the stage's uniform while it still says 0 pixels (every stage's shader
/// returns before reading or writing anything then), so nothing is written: the same
/// bits whether or not this ran. True when it dispatched.
pub(crate) fn compile_on_first_use(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    group: &wgpu::BindGroup,
) -> Result<bool, GpuError> {
    if !ctx.built.lock().expect("pipeline memo").first_run(pipeline) {
        return Ok(false);
    }
    dispatch(ctx, pipeline, group, 1);
    wait(ctx)?;
    Ok(true)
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
