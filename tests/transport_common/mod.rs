//! Helpers of the transport tests: run a scene on the GPU and on the CPU twin, and
//! read histograms as energy and path-length moments.
#![allow(dead_code)]

use beatnote_bvh::SceneBvh;
use beatnote_gpu::{GpuContext, RenderOptions, RenderResult, run_stages};
use beatnote_scene::{Lens, Material, MaterialKind, Scene};
use beatnote_transport::TransportSetup;
use beatnote_transport::reference::{Traced, Transient, trace};

pub fn prepare(scene: &Scene) -> (TransportSetup, SceneBvh) {
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
    (TransportSetup::new(scene), bvh)
}

/// GPU render keeping the histograms (default tiling unless given).
pub fn gpu_render(ctx: &GpuContext, scene: &Scene, options: RenderOptions) -> RenderResult {
    let (setup, bvh) = prepare(scene);
    let sensor = scene.sensor.model().unwrap();
    let options = RenderOptions {
        keep_transient: true,
        ..options
    };
    run_stages(ctx, &setup, &bvh, &sensor, &options, &mut |_| {}).unwrap()
}

pub fn cpu_trace(scene: &Scene) -> Traced {
    let (setup, bvh) = prepare(scene);
    let n = setup.camera.width * setup.camera.height;
    trace(&bvh, &setup, 0, n)
}

/// Σw and Σw·L (absolute path, f64) of one pixel's histogram.
pub fn moments(tr: &Transient, local: usize) -> (f64, f64, f64) {
    let h = tr.pixel_bins(local);
    let o = tr.headers[local].origin_quanta as f64 / 1_048_576.0;
    let (mut w, mut wl, mut wl2) = (0.0, 0.0, 0.0);
    for (b, &[bw, bm]) in h.iter().enumerate() {
        if bw == 0.0 {
            continue;
        }
        let l = o + b as f64 * tr.bin_width_m as f64 + bm as f64 / bw as f64;
        w += bw as f64;
        wl += bw as f64 * l;
        wl2 += bw as f64 * l * l;
    }
    (w, wl, wl2)
}

/// Σ over all pixels of (Σw, Σw·L, Σw·L²).
pub fn image_moments(tr: &Transient) -> (f64, f64, f64) {
    let mut acc = (0.0, 0.0, 0.0);
    for i in 0..tr.headers.len() {
        let (w, wl, wl2) = moments(tr, i);
        acc.0 += w;
        acc.1 += wl;
        acc.2 += wl2;
    }
    acc
}

/// The bytes of a render's histograms, pixel headers and decoded pixels (tests compare
/// renders bit for bit).
pub fn bits(out: &RenderResult) -> (Vec<u8>, Vec<u8>, Vec<u8>) {
    let tr = out.transient.as_ref().unwrap();
    (
        bytemuck::cast_slice(&tr.histogram).to_vec(),
        bytemuck::cast_slice(&tr.headers).to_vec(),
        bytemuck::cast_slice(&out.pixels).to_vec(),
    )
}

/// every_path_box with a spot light too, away from the camera.
pub fn every_path_box_with_spot(w: u32, h: u32, spp: u32, bounces: u32) -> Scene {
    let mut s = every_path_box(w, h, spp, bounces);
    s.lights.push(beatnote_scene::Light::Spot {
        position_m: glam::DVec3::new(0.5, 0.5, -2.6),
        direction: glam::DVec3::new(-0.3, -1.0, -0.6).normalize(),
        power_w: 2.0,
        cutoff_angle_deg: 35.0,
        beam_width_deg: 20.0,
    });
    s
}

/// Cornell box (`w`×`h`, `spp`, `bounces`) with a glossy floor, a mirror block, an
/// emissive patch on the ceiling and a thin lens: every code path of the path tracer.
pub fn every_path_box(w: u32, h: u32, spp: u32, bounces: u32) -> Scene {
    let mut s = beatnote_transport::test_scenes::cornell_box(w, h, spp, bounces);
    s.materials[0] = Material {
        kind: MaterialKind::Ggx,
        roughness: 0.5,
        ..Material::lambertian(0.8)
    };
    s.materials[3].kind = MaterialKind::Mirror;
    let v = glam::Vec3::new;
    beatnote_transport::test_scenes::add_mesh(
        &mut s,
        beatnote_transport::test_scenes::quad(
            v(-0.3, 0.99, -3.3),
            v(0.3, 0.99, -3.3),
            v(0.3, 0.99, -3.9),
            v(-0.3, 0.99, -3.9),
        ),
        Material {
            emission_w_m2_sr: 5.0,
            ..Material::lambertian(0.0)
        },
    );
    s.camera.lens = Lens::ThinLens {
        aperture_diameter_m: 0.05,
        focus_distance_m: 3.5,
    };
    s
}

/// Blocks on a plane, a light away from the camera (shadow rays), a spot, and an image
/// whose size is no multiple of 8 (ghost lanes at every tile end).
pub fn shadowed_scene() -> Scene {
    let mut s = beatnote_transport::test_scenes::blocks_plane(37, 23, 9, 2);
    s.lights.push(beatnote_scene::Light::Point {
        position_m: glam::DVec3::new(1.5, 1.0, 0.5),
        power_w: 40.0,
    });
    s.lights.push(beatnote_scene::Light::Spot {
        position_m: glam::DVec3::new(-1.0, -0.5, 0.3),
        direction: glam::DVec3::new(0.3, 0.2, -1.0).normalize(),
        power_w: 30.0,
        cutoff_angle_deg: 30.0,
        beam_width_deg: 20.0,
    });
    s
}
