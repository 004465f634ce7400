//! Every compute stage, in every build the renderer makes (one lane or subgroups, with
//! and without baked triangles, and the GPU strategy's wide-BVH build), specialised with each of its override constants at each
//! value a render can ask for, passes naga's SPIR-V (Vulkan), MSL (Metal) and HLSL (DX12)
//! back ends, both as wgpu would hand it on with the constants merely resolved (naga keeps
//! both sides of a branch on a constant, so every statement is translated whatever the
//! constants) and as the renderer hands it on, specialised (beatnote_gpu::specialize: the
//! branches the constants rule out removed). The values vary what the constant
//! expressions fold to (loop bounds, array sizes, selects), one constant at a time from
//! the defaults, and all booleans together on and off.

use beatnote_gpu::geometry::{baked_traversal_wgsl, bvh_records};
use beatnote_gpu::shaders::{self, Build, Lanes, StageSource};
use naga::back::PipelineConstants;
use naga::valid::{Capabilities, ModuleInfo, ValidationFlags, Validator};

/// Values each integer constant takes in some render (the booleans take both).
fn integer_values(name: &str) -> &'static [f64] {
    match name {
        "MAX_BOUNCES" => &[1.0, 2.0, 8.0],
        "LIGHT_COUNT" => &[0.0, 1.0, 3.0],
        "RECORD_TRIANGLES" => &[1.0, 2.0],
        "PHASOR_LINES" => &[0.0, 1.0, 8.0],
        "LINE_GROUP" => &[1.0, 2.0, 3.0, 4.0],
        other => panic!("override {other}: add the values a render gives it"),
    }
}

fn validate(module: &naga::Module) -> ModuleInfo {
    Validator::new(ValidationFlags::all(), Capabilities::all())
        .subgroup_stages(naga::valid::ShaderStages::COMPUTE)
        .subgroup_operations(naga::valid::SubgroupOperationSet::all())
        .validate(module)
        .unwrap_or_else(|e| panic!("validation: {e:?}"))
}

/// The override sets to try: the defaults, each constant at each of its values, and
/// every boolean on, then off, together.
fn constant_sets(module: &naga::Module) -> Vec<PipelineConstants> {
    let mut sets = vec![PipelineConstants::default()];
    let mut all_on = PipelineConstants::default();
    let mut all_off = PipelineConstants::default();
    for (_, o) in module.overrides.iter() {
        let name = o.name.clone().expect("named override");
        let boolean = matches!(
            module.types[o.ty].inner,
            naga::TypeInner::Scalar(naga::Scalar::BOOL)
        );
        let values: &[f64] = if boolean {
            all_on.insert(name.clone(), 1.0);
            all_off.insert(name.clone(), 0.0);
            &[0.0, 1.0]
        } else {
            integer_values(&name)
        };
        for &v in values {
            let mut set = PipelineConstants::default();
            set.insert(name.clone(), v);
            sets.push(set);
        }
    }
    sets.push(all_on);
    sets.push(all_off);
    sets
}

fn translate_everywhere(
    stage: &StageSource,
    lanes: Lanes,
    baked: Option<&str>,
    build: Build,
) -> usize {
    let module = stage
        .validate_with(lanes, baked, build)
        .unwrap_or_else(|e| panic!("{e}"));
    let info = validate(&module);
    let entry = (naga::ShaderStage::Compute, "main".to_string());
    let sets = constant_sets(&module);
    for constants in &sets {
        let what = format!(
            "{} ({lanes:?}, baked: {}, {build:?}) with {constants:?}",
            stage.name,
            baked.is_some()
        );
        let (resolved, resolved_info) = naga::back::pipeline_constants::process_overrides(
            &module,
            &info,
            Some((entry.0, &entry.1)),
            constants,
        )
        .unwrap_or_else(|e| panic!("{what}: overrides: {e}"));
        write_everywhere(&resolved, &resolved_info, lanes != Lanes::Single, &what);
        let pairs: Vec<(&str, f64)> = constants.iter().map(|(n, &v)| (n.as_str(), v)).collect();
        let mut validator = Validator::new(ValidationFlags::all(), Capabilities::all());
        validator
            .subgroup_stages(naga::valid::ShaderStages::COMPUTE)
            .subgroup_operations(naga::valid::SubgroupOperationSet::all());
        let lean = beatnote_gpu::specialize::specialize(&module, &info, &pairs, &mut validator)
            .unwrap_or_else(|e| panic!("{what}: specialised: {e}"));
        let lean_info = validate(&lean);
        // (Specialised without packets, a stage keeps no subgroup operation.)
        write_everywhere(&lean, &lean_info, false, &format!("{what}, specialised"));
    }
    sets.len()
}

/// SPIR-V, MSL and HLSL of `module` (overrides resolved), for `what`; with
/// `subgroups`, its packet operations must reach MSL and HLSL.
fn write_everywhere(module: &naga::Module, info: &ModuleInfo, subgroups: bool, what: &str) {
    let entry = (naga::ShaderStage::Compute, "main".to_string());
    let spv = naga::back::spv::Options {
        lang_version: (1, 3),
        ..Default::default()
    };
    naga::back::spv::write_vec(
        module,
        info,
        &spv,
        Some(&naga::back::spv::PipelineOptions {
            shader_stage: entry.0,
            entry_point: entry.1.clone(),
        }),
    )
    .unwrap_or_else(|e| panic!("{what}: SPIR-V: {e}"));
    let msl = naga::back::msl::Options {
        lang_version: (2, 4),
        ..Default::default()
    };
    let (metal, _) = naga::back::msl::write_string(
        module,
        info,
        &msl,
        &naga::back::msl::PipelineOptions {
            entry_point: Some(entry.clone()),
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{what}: MSL: {e}"));
    assert!(metal.contains("kernel void"), "{what}: MSL has no kernel");
    let hlsl = naga::back::hlsl::Options {
        shader_model: naga::back::hlsl::ShaderModel::V6_0,
        ..Default::default()
    };
    let mut out = String::new();
    naga::back::hlsl::Writer::new(
        &mut out,
        &hlsl,
        &naga::back::hlsl::PipelineOptions {
            entry_point: Some(entry.clone()),
        },
    )
    .write(module, info, None)
    .unwrap_or_else(|e| panic!("{what}: HLSL: {e}"));
    assert!(
        out.contains("[numthreads("),
        "{what}: HLSL has no compute entry"
    );
    // The subgroup builds' packet operations reach both (simd_*, Wave*).
    if subgroups {
        assert!(
            metal.contains("simd_"),
            "{what}: MSL lost the subgroup operations"
        );
        assert!(
            out.contains("Wave"),
            "{what}: HLSL lost the subgroup operations"
        );
    }
}

#[test]
fn every_stage_and_constant_translates_to_spirv_msl_and_hlsl() {
    // Baked triangles of a small enclosure (the Cornell box), as path tracing bakes them.
    let scene = beatnote_transport::test_scenes::cornell_box(4, 4, 1, 4);
    let bvh =
        beatnote_bvh::SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
            .unwrap();
    let baked = baked_traversal_wgsl(&bvh_records(&bvh), &[]);
    let mut translated = 0;
    for stage in [
        &shaders::TRACE,
        &shaders::MODULATE,
        &shaders::DECODE,
        &shaders::NOISE,
        &shaders::TRAVERSE_TEST,
        &shaders::SAMPLING_TEST,
    ] {
        let lane_builds: &[Lanes] = if stage.uses_lanes {
            &[
                Lanes::Single,
                Lanes::Subgroup { eight: true },
                Lanes::Subgroup { eight: false },
            ]
        } else {
            &[Lanes::Single]
        };
        for &lanes in lane_builds {
            translated += translate_everywhere(stage, lanes, None, Build::Records);
            if stage.traverses {
                translated += translate_everywhere(stage, lanes, Some(&baked), Build::Records);
            }
            // Camera lists: packets (subgroups) only.
            if stage.camera_lists && lanes != Lanes::Single {
                let capacity = 8;
                translated +=
                    translate_everywhere(stage, lanes, None, Build::CameraLists { capacity });
            }
        }
        // The GPU strategy's build: one lane, the wide BVH, nothing baked.
        if stage.traverses {
            translated += translate_everywhere(stage, Lanes::Single, None, Build::Wide);
        }
    }
    eprintln!("{translated} specialised modules, each to SPIR-V, MSL and HLSL");
    assert!(translated > 100);
}
