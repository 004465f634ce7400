//! Every struct shared with WGSL, `#[repr(C)]` + `Pod`, and the sizes the host allocates
//! by. Each WGSL struct is defined in one shader file (named on its Rust twin);
//! `tests::layouts_match_naga` checks its size, its member count and every field offset
//! against naga's layout of the shaders, `tests::constants_match_naga` every constant
//! both sides spell, so a changed field fails a test, not a render.

use bytemuck::{Pod, Zeroable};

pub use beatnote_transport::PixelHeader;

/// One histogram bin on the device: (Σw, Σw·(L − L_b)), f32 each (SPEC §3).
pub type HistogramBin = [f32; 2];

/// Bytes of `count` values of `T` on the device: the host types here are laid out as
/// their WGSL twins (checked by the tests below), so sizes come from the type, never
/// from a literal.
pub const fn device_bytes<T>(count: u64) -> u64 {
    count * std::mem::size_of::<T>() as u64
}

/// `TraceParams` in shaders/trace/bindings.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct TraceParams {
    pub cam_pos: [f32; 3],
    pub width: u32,
    pub cam_fwd: [f32; 3],
    pub height: u32,
    pub cam_right: [f32; 3],
    pub spp: u32,
    pub cam_up: [f32; 3],
    pub sampling: u32,
    pub lens_right: [f32; 3],
    pub focus_distance_m: f32,
    pub lens_up: [f32; 3],
    pub emitter_power: f32,
    pub tile_start: u32,
    pub tile_pixels: u32,
    pub bins: u32,
    pub bin_width_m: f32,
    pub origin_mode: u32,
    pub fixed_origin_quanta: u32,
    pub light_count: u32,
    pub node_count: u32,
    pub seed: [u32; 2],
    pub sample_begin: u32,
    pub sample_end: u32,
    pub emitter_count: u32,
    pub rr_start_bounce: u32,
    pub first_dispatch: u32,
    pub iteration_budget: u32,
    /// Always 1.0, a factor the compiler cannot see through: the tracer's Kahan sums
    /// multiply by it so the optimiser keeps their compensation term (bindings.wgsl).
    pub kahan_one: f32,
    /// The render's first pixel: camera list k holds pixels `list_origin + 8k ..`.
    pub list_origin: u32,
    /// Samples `sample_first .. sample_first + spp` are this render's.
    pub sample_first: u32,
    pub _pad: u32,
}

/// `SampleParams` in shaders/sampling_test.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct SampleParams {
    pub wo: [f32; 3],
    pub count: u32,
    pub material: beatnote_transport::SurfaceMaterial,
    pub seed: [u32; 2],
    pub _pad: [u32; 2],
}

/// `Line` in shaders/shared/phase.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuLine {
    /// frac(f·q/c), 64-bit fixed point as (lo, hi).
    pub per_quantum: [u32; 2],
    /// frac(f·Δ/c), 64-bit fixed point as (lo, hi).
    pub per_bin: [u32; 2],
    pub per_metre: f32,
    /// The line's measurement's first frame in a pixel's frame record.
    pub frame_offset: u32,
    /// Frames of the line's measurement.
    pub frame_count: u32,
    /// Index of C_0j in the coefficient buffer (C_kj follows at + k).
    pub coeff_first: u32,
}

impl From<beatnote_sensor::phase::PhaseKey> for GpuLine {
    fn from(k: beatnote_sensor::phase::PhaseKey) -> Self {
        let split = |x: u64| [x as u32, (x >> 32) as u32];
        Self {
            per_quantum: split(k.per_quantum),
            per_bin: split(k.per_bin),
            per_metre: k.per_metre,
            frame_offset: 0,
            frame_count: 0,
            coeff_first: 0,
        }
    }
}

/// `ModulateParams` in shaders/modulate.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ModulateParams {
    pub tile_pixels: u32,
    pub bins: u32,
    /// Lines of every measurement together.
    pub lines: u32,
    pub frames_per_pixel: u32,
}

/// `DecodeParams` in shaders/decode.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct DecodeParams {
    pub cam_fwd: [f32; 3],
    pub width: u32,
    pub cam_right: [f32; 3],
    pub height: u32,
    pub cam_up: [f32; 3],
    pub tile_start: u32,
    pub light_offset: [f32; 3],
    pub tile_pixels: u32,
    pub measurements: u32,
    pub frames_per_pixel: u32,
    pub synthetic: u32,
    pub synthetic_wavelength_m: f32,
    pub synthetic_window_whole: i32,
    pub synthetic_window_frac: f32,
    pub _pad: [u32; 2],
}

/// One measurement as the decode reads it: `Measurement` in
/// shaders/decode.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuMeasurement {
    pub inv_response: [f32; 2],
    pub wavelength_m: f32,
    pub frames: u32,
    /// Where the step's capture's frames start in a pixel's frame record.
    pub frame_offset: u32,
    pub window_whole: i32,
    pub window_frac: f32,
    /// Where the step's decode weights start (beat-comb steps share frames, not weights).
    pub weight_offset: u32,
}

/// `NoiseParams` in shaders/noise.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct NoiseParams {
    pub tile_start: u32,
    pub tile_pixels: u32,
    pub frames: u32,
    pub frame_offset: u32,
    pub frames_per_pixel: u32,
    pub adc_bits: u32,
    pub seed: [u32; 2],
    pub electrons_per_unit: f32,
    pub read_noise_e: f32,
    pub gain_e_per_dn: f32,
    pub full_well_e: f32,
}

/// One decoded pixel: `DecodedPixel` in shaders/decode.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct DecodedPixel {
    /// Planar depth (along the camera axis), metres; 0 where invalid.
    pub depth_m: f32,
    /// Unwrapped optical path length, metres.
    pub path_m: f32,
    /// Target-line phase with the system phase removed, cycles in [0, 1).
    pub phase_cycles: f32,
    /// Whole wavelengths added by unwrapping: path = (wraps + phase_cycles)·λ.
    pub wraps: i32,
    /// Weight of the return (histogram weight units, W·m⁻²·sr⁻¹).
    pub amplitude: f32,
    /// Planar depth of the pixel-centre ray's first hit, metres; −1 on a miss.
    pub truth_depth_m: f32,
    /// Bit 0 ([`FLAG_RETURN`]): a return was decoded. Bit 1 ([`FLAG_UNWRAP_DISAGREE`]):
    /// the measurements disagree by more than a quarter wavelength.
    pub flags: u32,
    pub overflow_samples: u32,
}

pub const FLAG_RETURN: u32 = 1;
pub const FLAG_UNWRAP_DISAGREE: u32 = 2;
/// A frame reached full well or the ADC's top code.
pub const FLAG_SATURATED: u32 = 4;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaders::{self, Build, Lanes};
    use std::mem::{offset_of, size_of};

    fn wgsl_layout(module: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
        for (_, ty) in module.types.iter() {
            if ty.name.as_deref() == Some(name)
                && let naga::TypeInner::Struct { members, span } = &ty.inner
            {
                return (
                    *span,
                    members
                        .iter()
                        .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                        .collect(),
                );
            }
        }
        panic!("struct {name} not found in WGSL");
    }

    /// The WGSL struct's size equals the Rust type's, every listed field sits at the
    /// same offset, and every WGSL member but padding (`_…`, `pad…`) is listed: a field added on
    /// either side fails here.
    macro_rules! check {
        ($module:expr, $wgsl:literal, $ty:ty, [$($field:ident => $wfield:literal),* $(,)?]) => {{
            let (span, members) = wgsl_layout($module, $wgsl);
            assert_eq!(span as usize, size_of::<$ty>(), "size of {}", $wgsl);
            $(
                let off = members.iter().find(|(n, _)| n == $wfield).unwrap_or_else(|| panic!("{}.{}", $wgsl, $wfield)).1;
                assert_eq!(off as usize, offset_of!($ty, $field), "{}.{}", $wgsl, $wfield);
            )*
            let listed = [$($wfield),*];
            for (name, _) in &members {
                assert!(
                    name.starts_with('_') || name.starts_with("pad") || listed.contains(&name.as_str()),
                    "{}.{name} has no Rust twin in this check", $wgsl
                );
            }
        }};
    }

    /// The value of the module-scope constant `name` (naga has folded its expression).
    fn wgsl_constant(module: &naga::Module, name: &str) -> f64 {
        let (_, c) = module
            .constants
            .iter()
            .find(|(_, c)| c.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("const {name} not found in WGSL"));
        match module.global_expressions[c.init] {
            naga::Expression::Literal(naga::Literal::U32(v)) => v as f64,
            naga::Expression::Literal(naga::Literal::I32(v)) => v as f64,
            naga::Expression::Literal(naga::Literal::F32(v)) => v as f64,
            ref e => panic!("const {name} is not a scalar literal: {e:?}"),
        }
    }

    #[test]
    fn constants_match_naga() {
        use beatnote_transport::{random, sampling};
        let trace = shaders::TRACE.validate().unwrap();
        let f = |x: f32| x as f64;
        for (name, host) in [
            (
                "PATH_QUANTA_PER_M",
                f(beatnote_transport::PATH_QUANTA_PER_M),
            ),
            (
                "MAX_ORIGIN_PATH_M",
                f(beatnote_transport::MAX_ORIGIN_PATH_M),
            ),
            ("NO_ORIGIN", beatnote_transport::NO_ORIGIN as f64),
            ("NO_BIN", beatnote_transport::NO_BIN as f64),
            ("DIM_PIXEL_ROTATION", random::DIM_PIXEL_ROTATION as f64),
            ("DIM_LENS", random::DIM_LENS as f64),
            ("KIND_LAMBERTIAN", sampling::KIND_LAMBERTIAN as f64),
            ("KIND_MIRROR", sampling::KIND_MIRROR as f64),
            ("KIND_GGX", sampling::KIND_GGX as f64),
            ("UNIFORM_LIGHTS", crate::trace::UNIFORM_LIGHTS as f64),
            ("UNIFORM_MATERIALS", crate::trace::UNIFORM_MATERIALS as f64),
            ("MAX_PHASOR_LINES", crate::trace::MAX_PHASOR_LINES as f64),
            ("BVH_STACK_SIZE", beatnote_bvh::GPU_STACK_SIZE as f64),
            ("CULL_MARGIN", f(beatnote_bvh::CULL_MARGIN)),
            ("REF_NONE", crate::geometry::REF_NONE as f64),
            (
                "GEOMETRY_TEXTURE_WIDTH",
                crate::geometry::TEXTURE_WIDTH as f64,
            ),
            (
                "GEOMETRY_UNIFORM_TEXELS",
                crate::geometry::UNIFORM_TEXELS as f64,
            ),
            ("SATURATED_FRAME", f(crate::noise::SATURATED_FRAME)),
        ] {
            assert_eq!(wgsl_constant(&trace, name), host, "{name}");
        }
        assert_eq!(
            f(beatnote_transport::PATH_QUANTA_PER_M),
            1.0 / beatnote_sensor::phase::PATH_QUANTUM_M
        );
        let noise = shaders::NOISE.validate().unwrap();
        assert_eq!(
            wgsl_constant(&noise, "NOISE_STREAM"),
            beatnote_sensor::noise::NOISE_STREAM as f64
        );
        let wide = shaders::TRACE
            .validate_with(Lanes::Single, None, Build::Wide)
            .unwrap();
        assert_eq!(
            wgsl_constant(&wide, "WIDE_STACK_SIZE"),
            crate::wide::WIDE_STACK_SIZE as f64
        );
        // The entry point's workgroup, with and without subgroups.
        for lanes in [Lanes::Single, Lanes::Subgroup { eight: true }] {
            let module = shaders::TRACE.validate_for(lanes).unwrap();
            assert_eq!(
                module.entry_points[0].workgroup_size,
                [crate::trace::TRACE_WORKGROUP, 1, 1]
            );
        }
    }

    /// Each WGSL struct is defined in one file of shaders/ and included where it is
    /// needed, so there is one definition to check and to change.
    #[test]
    fn every_wgsl_struct_is_defined_once() {
        fn wgsl_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    wgsl_files(&path, out);
                } else if path.extension().is_some_and(|e| e == "wgsl") {
                    out.push(path);
                }
            }
        }
        let mut files = Vec::new();
        wgsl_files(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders"),
            &mut files,
        );
        files.sort();
        let mut seen = std::collections::HashMap::new();
        for path in &files {
            for line in std::fs::read_to_string(path).unwrap().lines() {
                if let Some(rest) = line.strip_prefix("struct ") {
                    let name = rest.split([' ', '{']).next().unwrap().to_string();
                    let first = seen.entry(name.clone()).or_insert(path.clone());
                    assert_eq!(first, path, "struct {name} is defined twice");
                }
            }
        }
        assert!(files.len() > 10 && seen.contains_key("PixelHeader"));
    }

    #[test]
    fn layouts_match_naga() {
        let trace = shaders::TRACE.validate().unwrap();
        check!(&trace, "TraceParams", TraceParams, [cam_pos => "cam_pos", width => "width", cam_fwd => "cam_fwd",
            height => "height", cam_right => "cam_right", spp => "spp", cam_up => "cam_up", sampling => "sampling",
            lens_right => "lens_right", focus_distance_m => "focus_distance_m", lens_up => "lens_up",
            emitter_power => "emitter_power",
            tile_start => "tile_start", tile_pixels => "tile_pixels", bins => "bins", bin_width_m => "bin_width_m",
            origin_mode => "origin_mode", fixed_origin_quanta => "fixed_origin_quanta", light_count => "light_count",
            node_count => "node_count", seed => "seed", sample_begin => "sample_begin", sample_end => "sample_end",
            emitter_count => "emitter_count", rr_start_bounce => "rr_start_bounce",
            first_dispatch => "first_dispatch", iteration_budget => "iteration_budget", kahan_one => "kahan_one",
            list_origin => "list_origin", sample_first => "sample_first"]);
        use beatnote_transport::{DeltaLight, Emitter, SurfaceMaterial, TraceState};
        check!(&trace, "Light", DeltaLight, [position => "position", intensity_w_sr => "intensity_w_sr",
            direction => "direction", cos_cutoff => "cos_cutoff", cos_beam => "cos_beam"]);
        check!(&trace, "Material", SurfaceMaterial, [kind => "kind", albedo => "albedo", alpha => "alpha",
            emission_w_m2_sr => "emission_w_m2_sr"]);
        // The uniform tables: capacities as trace.rs fills them.
        let (span, members) = wgsl_layout(&trace, "SceneTables");
        let lights_bytes = crate::trace::UNIFORM_LIGHTS * size_of::<DeltaLight>();
        assert_eq!(members[1], ("materials".to_string(), lights_bytes as u32));
        assert_eq!(
            span as usize,
            lights_bytes + crate::trace::UNIFORM_MATERIALS * size_of::<SurfaceMaterial>()
        );
        check!(&trace, "Emitter", Emitter, [v0 => "v0", cdf => "cdf", v1 => "v1", area_m2 => "area_m2",
            v2 => "v2", radiance_w_m2_sr => "radiance_w_m2_sr"]);
        check!(&trace, "TraceState", TraceState, [pending_bin => "pending_bin", pending_w => "pending_w",
            pending_c => "pending_c", pending_m => "pending_m", steady_w => "steady_w", steady_c => "steady_c",
            rays => "rays", next_sample => "next_sample"]);
        let sampling_test = shaders::SAMPLING_TEST.validate().unwrap();
        check!(&sampling_test, "SampleParams", SampleParams, [wo => "wo", count => "count", material => "material",
            seed => "seed"]);
        use beatnote_transport::PixelHeader;
        for stage in [
            &trace,
            &shaders::MODULATE.validate().unwrap(),
            &shaders::DECODE.validate().unwrap(),
        ] {
            check!(stage, "PixelHeader", PixelHeader, [origin_quanta => "origin_quanta",
                truth_depth_m => "truth_depth_m", overflow_samples => "overflow_samples", lit_samples => "lit_samples"]);
        }
        let modulate = shaders::MODULATE.validate().unwrap();
        check!(&modulate, "Line", GpuLine, [per_quantum => "per_quantum", per_bin => "per_bin", per_metre => "per_metre",
            frame_offset => "frame_offset", frame_count => "frame_count", coeff_first => "coeff_first"]);
        check!(&modulate, "ModulateParams", ModulateParams, [tile_pixels => "tile_pixels", bins => "bins",
            lines => "lines", frames_per_pixel => "frames_per_pixel"]);
        let decode = shaders::DECODE.validate().unwrap();
        check!(&decode, "DecodeParams", DecodeParams, [cam_fwd => "cam_fwd", width => "width", cam_right => "cam_right",
            height => "height", cam_up => "cam_up", tile_start => "tile_start", light_offset => "light_offset",
            tile_pixels => "tile_pixels", measurements => "measurements", frames_per_pixel => "frames_per_pixel",
            synthetic => "synthetic", synthetic_wavelength_m => "synthetic_wavelength_m",
            synthetic_window_whole => "synthetic_window_whole", synthetic_window_frac => "synthetic_window_frac"]);
        check!(&decode, "Measurement", GpuMeasurement, [inv_response => "inv_response", wavelength_m => "wavelength_m",
            frames => "frames", frame_offset => "frame_offset", window_whole => "window_whole",
            window_frac => "window_frac", weight_offset => "weight_offset"]);
        let noise = shaders::NOISE.validate().unwrap();
        check!(&noise, "NoiseParams", NoiseParams, [tile_start => "tile_start", tile_pixels => "tile_pixels",
            frames => "frames", frame_offset => "frame_offset", frames_per_pixel => "frames_per_pixel",
            adc_bits => "adc_bits", seed => "seed", electrons_per_unit => "electrons_per_unit",
            read_noise_e => "read_noise_e", gain_e_per_dn => "gain_e_per_dn", full_well_e => "full_well_e"]);
        check!(&decode, "DecodedPixel", DecodedPixel, [depth_m => "depth_m", path_m => "path_m",
            phase_cycles => "phase_cycles", wraps => "wraps", amplitude => "amplitude",
            truth_depth_m => "truth_depth_m", flags => "flags", overflow_samples => "overflow_samples"]);
    }

    #[test]
    fn every_shader_validates() {
        for stage in shaders::ALL {
            if let Err(e) = stage.validate() {
                panic!("{e}");
            }
        }
    }
}
