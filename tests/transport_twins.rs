//! The GPU tracer against its CPU twin (beatnote_transport::reference) on scenes that
//! exercise every part of the transport: global illumination with Lambertian, mirror and
//! GGX surfaces, a spot light, an emissive area light (MIS), Russian roulette and a thin
//! lens. Both twins draw the same random numbers and do the same f32 arithmetic, so
//! their paths coincide; where rounding sends a GPU path elsewhere (rare), the pixel
//! differs, so the image totals are compared tightly and pixels loosely.

mod common;
mod transport_common;

use beatnote_gpu::RenderOptions;
use beatnote_scene::Scene;
use beatnote_transport::test_scenes;
use transport_common::*;

fn compare(scene: &Scene, label: &str) {
    let ctx = common::gpu();
    let gpu = gpu_render(&ctx, scene, RenderOptions::default());
    let cpu = cpu_trace(scene);
    let g = gpu.transient.as_ref().unwrap();
    let c = &cpu.transient;
    let (gw, gl, _) = image_moments(g);
    let (cw, cl, _) = image_moments(c);
    eprintln!(
        "{label}: energy GPU {gw:.6e} CPU {cw:.6e}; mean path {:.6} vs {:.6}; rays {} vs {}",
        gl / gw,
        cl / cw,
        gpu.stats.rays,
        cpu.rays
    );
    assert!(gw > 0.0);
    assert!((gw - cw).abs() <= 1e-4 * cw, "{label}: energy {gw} vs {cw}");
    assert!(
        (gl / gw - cl / cw).abs() <= 1e-5 * (cl / cw),
        "{label}: mean path"
    );
    let rays = (gpu.stats.rays as f64 - cpu.rays as f64).abs() / cpu.rays as f64;
    assert!(
        rays < 1e-3,
        "{label}: rays {} vs {}",
        gpu.stats.rays,
        cpu.rays
    );
    let n = g.headers.len();
    let mut differ = 0;
    for i in 0..n {
        let (a, la, _) = moments(g, i);
        let (b, lb, _) = moments(c, i);
        assert_eq!(
            a == 0.0,
            b == 0.0,
            "{label}: pixel {i} lit on one twin only"
        );
        if b > 0.0 && ((a - b).abs() > 1e-4 * b || (la / a - lb / b).abs() > 1e-5 * (lb / b)) {
            differ += 1;
        }
        // The steady accumulators agree as well as the histograms do.
        let (sg, sc) = (gpu.steady.as_ref().unwrap()[i] as f64, cpu.steady[i] as f64);
        assert!((sg - a).abs() <= 1e-5 * a.max(1e-30) && (sc - b).abs() <= 1e-5 * b.max(1e-30));
    }
    assert!(differ * 50 <= n, "{label}: {differ} of {n} pixels differ");
}

#[test]
fn direct_light_cornell_box_matches_the_twin() {
    compare(&test_scenes::cornell_box(16, 16, 8, 1), "direct");
}

#[test]
fn path_traced_cornell_box_matches_the_twin() {
    let mut s = test_scenes::cornell_box(16, 16, 8, 4);
    s.integrator.rr_start_bounce = 2;
    compare(&s, "4 bounces, roulette");
}

#[test]
fn every_material_light_and_lens_matches_the_twin() {
    let s = every_path_box_with_spot(16, 12, 6, 3);
    compare(&s, "ggx + mirror + spot + area light + thin lens");
}

#[test]
fn more_lights_and_materials_than_the_uniform_tables_hold_match_the_twin() {
    use beatnote_gpu::trace::{UNIFORM_LIGHTS, UNIFORM_MATERIALS, tables_in_uniform};
    use beatnote_scene::Material;
    use beatnote_transport::TransportSetup;
    const CPU_ADAPTER: beatnote_gpu::Strategy = beatnote_gpu::Strategy::CpuAdapter;
    // A floor of UNIFORM_MATERIALS + 2 triangles, each its own mesh and albedo, under the
    // box's blocks: the trace stage reads its materials from the storage buffer.
    let mut s = test_scenes::cornell_box(16, 16, 4, 2);
    let floor = test_scenes::grid_plane(-4.4, 1.8, UNIFORM_MATERIALS + 2, 0.0);
    assert!(floor.len() > UNIFORM_MATERIALS);
    for (i, t) in floor.into_iter().enumerate() {
        let albedo = 0.3 + 0.5 * (i % 7) as f32 / 7.0;
        test_scenes::add_mesh(&mut s, vec![t], Material::lambertian(albedo));
    }
    assert!(!tables_in_uniform(&TransportSetup::new(&s), CPU_ADAPTER));
    assert!(tables_in_uniform(
        &TransportSetup::new(&test_scenes::cornell_box(4, 4, 1, 1)),
        CPU_ADAPTER
    ));
    compare(&s, "materials in storage");
    // And more delta lights than the table holds (the materials fit).
    let mut s = test_scenes::cornell_box(8, 8, 2, 1);
    s.lights = (0..=UNIFORM_LIGHTS)
        .map(|k| beatnote_scene::Light::Point {
            position_m: glam::DVec3::new(0.5 * (k as f64 / UNIFORM_LIGHTS as f64 - 0.5), 0.3, -1.0),
            power_w: 0.01,
        })
        .collect();
    assert!(!tables_in_uniform(&TransportSetup::new(&s), CPU_ADAPTER));
    compare(&s, "lights in storage");
}
