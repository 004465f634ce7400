//! Test entry point: the WGSL BVH traversal on arbitrary rays.

use beatnote_bvh::SceneBvh;
use glam::Vec3;

pub use crate::geometry::RecordLayout;
use crate::geometry::{
    Binding, BvhRecords, GeometryRecords, baked_traversal_wgsl, bind_mixed, bvh_records,
    bvh_records_with,
};
use crate::layout::device_bytes;
use crate::passes::{dispatch, pipeline_with_baked, read_back, wait};
use crate::shaders::Lanes;
use crate::wide::{WideGeometry, scene_node_count};
use crate::{GpuContext, GpuError, shaders};
use wgpu::util::DeviceExt;

/// How the test stage traces its rays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tracing {
    /// One ray per invocation (`trace_ray`, as path tracing does).
    PerRay,
    /// Packets of neighbouring rays (`trace_ray_packet`, as direct-light renders do;
    /// one-lane packets where the device has no subgroups).
    Packets,
    /// Every triangle baked into the shader (`traverse_baked`, as path tracing in small
    /// enclosures does), whatever its size.
    Baked,
    /// One ray per invocation through the wide BVH ([`crate::wide`], the GPU
    /// strategy's), built without subgroups. `layout` and `per_record` are ignored.
    Wide,
}

/// Closest hit of each ray: (t, source triangle index), None on a miss; the records in
/// `layout` with `per_record` triangles each, or what the renderer would pick for None.
pub fn closest_hits(
    ctx: &GpuContext,
    bvh: &SceneBvh,
    rays: &[(Vec3, Vec3)],
    layout: Option<RecordLayout>,
    per_record: Option<usize>,
    tracing: Tracing,
) -> Result<Vec<Option<(f32, u32)>>, GpuError> {
    let wide_tracing = tracing == Tracing::Wide;
    let ctx = &ctx.with_lanes(if wide_tracing {
        Lanes::Single
    } else {
        ctx.lanes
    });
    let records = match (wide_tracing, per_record) {
        (true, _) => BvhRecords::placeholder(),
        (false, Some(k)) => bvh_records_with(bvh, k),
        (false, None) => bvh_records(bvh),
    };
    let layout = layout.unwrap_or(RecordLayout::for_records(&records));
    let baked = (tracing == Tracing::Baked).then(|| baked_traversal_wgsl(&records, &[]));
    let geometry = GeometryRecords::with_layout(ctx, records, layout)?;
    let wide = WideGeometry::for_stage(ctx, bvh, wide_tracing)?;
    let [bvh_in_uniform, record_triangles] = geometry.constants();
    let constants = [
        bvh_in_uniform,
        record_triangles,
        ("PACKET_TEST", (tracing == Tracing::Packets) as u32 as f64),
    ];
    let p = pipeline_with_baked(
        ctx,
        &shaders::TRAVERSE_TEST,
        baked.as_deref(),
        if wide_tracing {
            shaders::Build::Wide
        } else {
            shaders::Build::Records
        },
        &constants,
    )?;
    let init = |label, bytes: &[u8], usage| {
        ctx.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage,
            })
    };
    let st = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC;
    let ray_data: Vec<[f32; 8]> = rays
        .iter()
        // t_max as the tracer passes it (finite: WGSL may assume no infinities).
        .map(|(o, d)| [o.x, o.y, o.z, 3.0e38, d.x, d.y, d.z, 0.0])
        .collect();
    let ray_buf = init("rays", bytemuck::cast_slice(&ray_data), st);
    let hits = init(
        "hits",
        &vec![0u8; device_bytes::<[u32; 2]>(rays.len() as u64) as usize],
        st,
    );
    let count = init(
        "node_count",
        bytemuck::cast_slice(&[scene_node_count(&geometry, wide.as_ref()), 0, 0, 0]),
        wgpu::BufferUsages::UNIFORM,
    );
    use Binding::{Buffer, Texture};
    let group = bind_mixed(
        ctx,
        &p,
        &[
            Texture(&geometry.view),
            Buffer(&ray_buf),
            Buffer(&hits),
            Buffer(&count),
            Buffer(&geometry.uniform),
        ]
        .into_iter()
        .chain(
            wide.iter()
                .flat_map(|w| [Buffer(&w.nodes), Buffer(&w.triangles)]),
        )
        .collect::<Vec<_>>(),
    );
    dispatch(ctx, &p, &group, rays.len() as u32);
    wait(ctx)?;
    let out: Vec<[u32; 2]> = read_back(ctx, &hits, 0, device_bytes::<[u32; 2]>(rays.len() as u64))?;
    Ok(out
        .iter()
        .map(|h| (h[1] != u32::MAX).then(|| (f32::from_bits(h[0]), h[1])))
        .collect())
}
