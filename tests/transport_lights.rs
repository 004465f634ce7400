//! A spot light at the camera over the analytic plane (SPEC §10.2 with a cone): every
//! pixel-centre return has radiance ρ/π · I₀ s(cos θ) · cos θ / r², s the smoothstep
//! between the cutoff and the beam width, I₀ = P / (2π[(1 − cos β) + (cos β − cos γ)/2]).

mod common;
mod transport_common;

use beatnote_gpu::RenderOptions;
use beatnote_scene::{Light, PixelSampling};
use glam::DVec3;
use transport_common::*;

#[test]
fn spot_light_radiance_follows_its_cone() {
    let ctx = common::gpu();
    let mut scene = common::plane_scene(2.0, 32, 24, 1, PixelSampling::Center);
    let (cutoff, beam) = (25.0f64, 12.0f64);
    let light = Light::Spot {
        position_m: DVec3::ZERO,
        direction: DVec3::new(0.0, 0.0, -1.0),
        power_w: 3.0,
        cutoff_angle_deg: cutoff,
        beam_width_deg: beam,
    };
    let i0 = light.peak_intensity_w_sr();
    scene.lights = vec![light];
    let out = gpu_render(&ctx, &scene, RenderOptions::default());
    let tr = out.transient.as_ref().unwrap();
    let (setup, _) = prepare(&scene);
    let (cc, cb) = (cutoff.to_radians().cos(), beam.to_radians().cos());
    let (mut dark, mut full, mut ramp) = (0, 0, 0);
    for p in 0..tr.headers.len() {
        let d = setup.camera.ray_dir_f64(p as u32, [0.5, 0.5]);
        let cos = -d.z;
        let r = 2.0 / cos;
        let s = if cos >= cb {
            1.0
        } else if cos <= cc {
            0.0
        } else {
            let t = (cos - cc) / (cb - cc);
            t * t * (3.0 - 2.0 * t)
        };
        let want = 0.5 / std::f64::consts::PI * i0 * s * cos / (r * r);
        let got = moments(tr, p).0;
        match s {
            0.0 => dark += 1,
            1.0 => full += 1,
            _ => ramp += 1,
        }
        // f32 cosines: at the very edge of the cone (s → 0) the error is relative to
        // the peak, not to the tiny value.
        let peak = 0.5 / std::f64::consts::PI * i0 / 4.0;
        // f32 cos θ is good to ~1e-7, the ramp slope is ≤ 1.5/(cos β − cos γ) ≈ 21.
        assert!(
            (got - want).abs() <= 2e-5 * want + 1e-5 * peak,
            "pixel {p}: {got} vs {want} (s = {s})"
        );
    }
    assert!(
        dark > 0 && full > 0 && ramp > 20,
        "{dark} dark, {full} full, {ramp} on the ramp"
    );
}
