//! A two-path mirror scene with closed-form path lengths, on the GPU. Camera and light at
//! the origin looking down −z; a Lambertian wall (albedo 0.5) at z = −2 and a mirror
//! (reflectance 0.9) in the plane x = 0.5 for z ∈ [−1.5, −0.3]. A camera ray either hits
//! the wall at P (path 2|P|) or the mirror at M and, reflected (x flips), the wall at P′:
//! path |M| + |P′ − M| + |P′|, weight 0.9·ρ/π·I·cos/|P′|² with cos = 2/|P′| (the light
//! at the origin sees P′ directly: P′ lies at x < 0.5). Pixels on the mirror's edge hold
//! both returns, centimetres apart. The expected histogram of every pixel is built in
//! f64 from the very sub-pixel positions the renderer drew.

mod common;
mod transport_common;

use beatnote_gpu::RenderOptions;
use beatnote_scene::{FilmOrigin, Integrator, Material, MaterialKind};
use beatnote_transport::random::jittered_offset;
use beatnote_transport::test_scenes::{add_mesh, base_scene, quad};
use glam::{DVec3, Vec3};
use transport_common::*;

const WALL_Z: f64 = -2.0;
const MIRROR_X: f64 = 0.5;
const MIRROR_Z: (f64, f64) = (-1.5, -0.3);
const RHO: f64 = 0.5;
const MIRROR: f64 = 0.9;

/// (path length, weight) of the sample along `d`, f64.
fn closed_form(d: DVec3) -> (f64, f64, bool) {
    let intensity = 1.0 / (4.0 * std::f64::consts::PI);
    let radiance = |p: DVec3| {
        RHO / std::f64::consts::PI * intensity * (-WALL_Z / p.length()) / p.length_squared()
    };
    if d.x > 0.0 {
        let t = MIRROR_X / d.x;
        let m = d * t;
        if m.z >= MIRROR_Z.0 && m.z <= MIRROR_Z.1 {
            let r = DVec3::new(-d.x, d.y, d.z);
            let s = (WALL_Z - m.z) / r.z;
            let p = m + r * s;
            return (t + s + p.length(), MIRROR * radiance(p), true);
        }
    }
    let p = d * (WALL_Z / d.z);
    (2.0 * p.length(), radiance(p), false)
}

#[test]
fn mirror_paths_match_their_closed_forms() {
    let ctx = common::gpu();
    let (w, h, spp) = (24u32, 8u32, 16u32);
    let mut scene = base_scene(w, h, spp);
    scene.integrator = Integrator {
        max_bounces: 2,
        rr_start_bounce: 64,
    };
    // A fixed origin below every path: with "first_hit" a return shorter than the
    // centre ray's would share bin 0 (energy and mean kept, but not resolved).
    scene.film.bin_width_opl_m = 1e-3;
    scene.film.temporal_bins = 1100;
    scene.film.origin = FilmOrigin::Fixed { start_opl_m: 3.9 };
    let v = |x: f64, y: f64, z: f64| Vec3::new(x as f32, y as f32, z as f32);
    add_mesh(
        &mut scene,
        quad(
            v(-8., -8., WALL_Z),
            v(8., -8., WALL_Z),
            v(8., 8., WALL_Z),
            v(-8., 8., WALL_Z),
        ),
        Material::lambertian(RHO as f32),
    );
    add_mesh(
        &mut scene,
        quad(
            v(MIRROR_X, -3., MIRROR_Z.0),
            v(MIRROR_X, 3., MIRROR_Z.0),
            v(MIRROR_X, 3., MIRROR_Z.1),
            v(MIRROR_X, -3., MIRROR_Z.1),
        ),
        Material {
            kind: MaterialKind::Mirror,
            ..Material::lambertian(MIRROR as f32)
        },
    );
    let out = gpu_render(&ctx, &scene, RenderOptions::default());
    let tr = out.transient.as_ref().unwrap();
    let (setup, _) = prepare(&scene);
    let mut mixed = 0;
    let mut mirrored = 0;
    for pixel in 0..w * h {
        let (mut ew, mut ewl, mut n_mirror) = (0.0, 0.0, 0);
        let mut groups = [(0.0f64, 0.0f64); 2];
        let mut samples = Vec::new();
        for s in 0..spp {
            let o = jittered_offset(setup.seed, pixel, s);
            let d = setup.camera.ray_dir_f64(pixel, [o[0] as f64, o[1] as f64]);
            let (l, wt, via_mirror) = closed_form(d);
            let wt = wt / spp as f64;
            ew += wt;
            ewl += wt * l;
            n_mirror += via_mirror as u32;
            groups[via_mirror as usize].0 += wt;
            groups[via_mirror as usize].1 += wt * l;
            samples.push((l, wt));
        }
        let (gw, gwl, _) = moments(tr, pixel as usize);
        assert_eq!(
            tr.headers[pixel as usize].overflow_samples, 0,
            "pixel {pixel} overflows"
        );
        assert!(
            (gw - ew).abs() <= 2e-5 * ew,
            "pixel {pixel}: energy {gw} vs {ew}"
        );
        assert!(
            (gwl / gw - ewl / ew).abs() <= 2e-6 * (ewl / ew),
            "pixel {pixel}: mean path {} vs {}",
            gwl / gw,
            ewl / ew
        );
        // Bin by bin: the histogram's cumulative energy at every bin edge equals the
        // closed form's, up to samples within rounding (2 µm) of that edge.
        let o = tr.headers[pixel as usize].origin_quanta as f64 / 1_048_576.0;
        let width = tr.bin_width_m as f64;
        let mut cum = 0.0;
        for (b, &[bw, _]) in tr.pixel_bins(pixel as usize).iter().enumerate() {
            cum += bw as f64;
            let edge = o + (b + 1) as f64 * width;
            let want: f64 = samples
                .iter()
                .filter(|(l, _)| *l < edge)
                .map(|(_, w)| w)
                .sum();
            let slack: f64 = samples
                .iter()
                .filter(|(l, _)| (l - edge).abs() < 2e-6)
                .map(|(_, w)| w)
                .sum();
            assert!(
                (cum - want).abs() <= slack + 2e-5 * ew,
                "pixel {pixel}, bin {b}: cumulative {cum} vs {want}"
            );
        }
        mirrored += (n_mirror == spp) as u32;
        if n_mirror > 0 && n_mirror < spp {
            mixed += 1;
            let (ld, lm) = (groups[0].1 / groups[0].0, groups[1].1 / groups[1].0);
            assert!(
                (lm - ld).abs() > 0.01,
                "pixel {pixel}: returns {ld} and {lm} too close"
            );
        }
    }
    assert!(mixed >= 4, "the scene must have two-path pixels ({mixed})");
    assert!(
        mirrored >= 20,
        "and pixels seen only in the mirror ({mirrored})"
    );
}
