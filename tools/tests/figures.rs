//! The figures (`beatnote-tools figures --quick`) are made, and they show what the paper
//! shows; the measurements they rest on are exact on noise-free renders. GPU tests: they
//! run on lavapipe and fail, never skip, without a Vulkan adapter.
#![cfg(feature = "figures")]

mod common;

use beatnote_tools::chart::ChartSidecar;
use beatnote_tools::figures::measure::{chart_heights, key_profile};
use beatnote_tools::figures::{FIG5, FIG6, FIG7, FigureOptions, KEY_SECTION_X_M, make_figures};
use beatnote_tools::key::KeySidecar;
use beatnote_tools::{default_scenes_dir, ensure, render};
use common::gpu;

fn noise_free(scene: &str) -> beatnote_scene::Scene {
    let dir = default_scenes_dir();
    ensure(&dir).unwrap();
    let mut s = render::load(&dir.join(scene)).unwrap();
    s.sensor.noise = None;
    s.sensor.photon = None;
    s
}

fn json<T: serde::de::DeserializeOwned>(rel: &str) -> T {
    let path = default_scenes_dir().join(rel);
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
fn quick_figures_show_the_papers_trends() {
    let dir = tempfile::tempdir().unwrap();
    let opts = FigureOptions {
        scenes: default_scenes_dir(),
        out: dir.path().join("figures"),
        work: dir.path().join("work"),
        quick: true,
    };
    let mut lines = Vec::new();
    let report = make_figures(&gpu(), &opts, &mut |l| lines.push(l.to_string())).unwrap();
    assert_eq!(report.renders.len(), FIG5.len() + FIG6.len() + FIG7.len());
    for name in [
        "fig5_key_depth.png",
        "fig5_key_cross_section.png",
        "fig6_chart_depth.png",
        "fig6_chart_height_error.png",
        "fig6_chart_heights.csv",
        "fig7_bust_depth.png",
        "measurements.md",
    ] {
        let path = opts.out.join(name);
        assert!(report.files.contains(&path), "{name} not reported");
        let len = std::fs::metadata(&path).unwrap().len();
        assert!(len > 0, "{name} is empty");
        if name.ends_with(".png") {
            let img = image::open(&path).unwrap();
            assert!(img.width() >= 300 && img.height() >= 200, "{name}");
        }
    }
    for cam in FIG5.iter().chain(&FIG6).chain(&FIG7) {
        let stem = cam
            .scene
            .rsplit('/')
            .next()
            .unwrap()
            .trim_end_matches(".toml");
        let exr = beatnote_output::read_exr(opts.work.join(format!("{stem}.exr"))).unwrap();
        assert!(exr.channel("Z").is_some());
    }

    // Fig. 5: at equal light the depth noise falls as the frequency rises.
    let sigma: Vec<f64> = report
        .key
        .iter()
        .map(|(_, k)| k.shot_error.robust_sigma_m)
        .collect();
    assert!(sigma.windows(2).all(|w| w[1] < w[0]), "key σ {sigma:?}");
    assert!(sigma[0] / sigma[3] > 50.0, "key σ {sigma:?}");
    assert!(sigma[3] < 50e-6, "10 GHz key σ {} m", sigma[3]);
    for (_, k) in &report.key {
        assert!(k.profile.rms().1 > 10, "cross-section too short");
    }

    // Fig. 6: large elements are measured better at higher frequencies; elements far
    // below a pixel read as the plate at every frequency.
    let at = |i: usize, size: f64| -> f64 {
        let heights = &report.chart[i].2;
        beatnote_tools::figures::per_size_median(heights)
            .into_iter()
            .find(|&(s, _)| (s - size).abs() < 1e-9)
            .unwrap()
            .1
    };
    assert!(at(2, 0.01) < at(0, 0.01), "10 mm: 10 GHz vs 500 MHz");
    assert!(at(2, 0.01) < 10.0, "10 GHz, 10 mm: {} %", at(2, 0.01));
    for i in 0..3 {
        assert!(at(i, 50e-6) > 50.0, "50 µm element resolved at camera {i}");
    }

    // Fig. 7: only the 1 GHz camera wraps; the noise falls with frequency.
    let bust: Vec<_> = report.bust.iter().map(|(_, e)| *e).collect();
    assert_eq!(bust[0].wrapped_fraction, 0.0);
    assert_eq!(bust[1].wrapped_fraction, 0.0);
    assert!(bust[2].wrapped_fraction > 0.0 && bust[2].wrapped_fraction < 0.03);
    assert!(bust[0].robust_sigma_m > bust[1].robust_sigma_m);
    assert!(bust[1].robust_sigma_m > bust[2].robust_sigma_m);

    let md = std::fs::read_to_string(opts.out.join("measurements.md")).unwrap();
    assert!(
        md.contains("--quick") && md.contains("| 10 GHz cascade |"),
        "{md}"
    );
}

/// Without noise the measurements are exact: every chart element a pixel resolves
/// measures its height, and the key's cross-section decodes its true profile.
#[test]
fn measurements_are_exact_without_noise() {
    let ctx = gpu();
    let chart: ChartSidecar = json("chart/chart.json");
    let scene = noise_free("chart/chart_10ghz.toml");
    let r = render::render_channels(&ctx, &scene).unwrap();
    let heights = chart_heights(&scene, &chart, &r);
    assert_eq!(heights.len(), chart.elements.len());
    for e in &heights {
        if e.size_m >= 1e-3 {
            assert!(e.top_pixels >= 4 && e.ring_pixels >= 20, "{e:?}");
            assert!(
                (e.measured_m - e.height_m).abs() < 1e-6,
                "element {}: {:.3} µm measured, {:.3} µm true",
                e.id,
                e.measured_m * 1e6,
                e.height_m * 1e6
            );
        }
        if e.size_m <= 50e-6 {
            // 50 µm at 0.37 mm per pixel: no pixel centre lands on most of them, and the
            // nearest pixel shows the plate.
            if e.top_pixels == 0 {
                assert!((e.error_percent + 100.0).abs() < 1.0, "{e:?}");
            }
        }
    }

    let key: KeySidecar = json("key/key.json");
    let scene = noise_free("key/key_10ghz.toml");
    let r = render::render_channels(&ctx, &scene).unwrap();
    let p = key_profile(&scene, &key, &r, KEY_SECTION_X_M);
    assert!(
        (p.x_key_m - KEY_SECTION_X_M).abs() < 0.3e-3,
        "{}",
        p.x_key_m
    );
    let (rms, n) = p.rms();
    assert!(n >= 30, "{n} pixels across the blade");
    assert!(rms < 1e-6, "noise-free cross-section rms {rms} m");
    // The deepest groove (0.5 mm) is on the profile.
    let deepest = p
        .truth_m
        .iter()
        .copied()
        .filter(|t| t.is_finite())
        .fold(0.0, f64::min);
    assert!((deepest + 0.5e-3).abs() < 1e-5, "deepest {deepest} m");
}
