//! Test entry point: BSDF direction sampling (shaders/shared/sampling.wgsl) on the
//! device, for χ² tests of the GPU twins of the CPU samplers.

use beatnote_transport::SurfaceMaterial;
use glam::Vec3;

use crate::layout::{SampleParams, device_bytes};
use crate::passes::{ValidationScope, bind, dispatch, pipeline, read_back, scratch, uniform, wait};
use crate::{GpuContext, GpuError, shaders};

/// `count` samples of `material` for local `wo` (z along the normal), invocation i using
/// random4(seed, i, 0, 0): (local wi, weight), None where the sample was rejected.
pub fn sample_directions(
    ctx: &GpuContext,
    material: SurfaceMaterial,
    wo: Vec3,
    seed: [u32; 2],
    count: u32,
) -> Result<Vec<Option<(Vec3, f32)>>, GpuError> {
    let scope = ValidationScope::push(ctx);
    let p = pipeline(ctx, &shaders::SAMPLING_TEST)?;
    let params = SampleParams {
        wo: wo.into(),
        count,
        material,
        seed,
        _pad: [0; 2],
    };
    let u = uniform(ctx, "sample_params", &params);
    let out = scratch(ctx, "samples", device_bytes::<[f32; 4]>(count as u64));
    let group = bind(ctx, &p, &[&u, &out]);
    dispatch(ctx, &p, &group, count);
    wait(ctx)?;
    let raw: Vec<[f32; 4]> = read_back(ctx, &out, 0, device_bytes::<[f32; 4]>(count as u64))?;
    scope.pop()?;
    Ok(raw
        .iter()
        .map(|r| (r[3] >= 0.0).then(|| (Vec3::new(r[0], r[1], r[2]), r[3])))
        .collect())
}
