//! The key in motion (docs/motion.md): the Kinect-like 30 MHz camera and the 3 GHz
//! prototype cascade, both four frames of 25 ms (100 ms a capture), watch the key held
//! still, sliding sideways and receding. Depth and error (Z − Z_truth, the truth at
//! mid-capture) maps, the error statistics and the flying pixels: valid pixels off by
//! more than five times the still key's noise σ.

use anyhow::Result;
use beatnote_gpu::GpuContext;
use beatnote_scene::{Motion, MotionPath, Scene, Trajectory};
use beatnote_sensor::phase::C_M_PER_S;
use glam::DVec3;

use super::measure::{DepthError, depth_error};
use super::plot::{self, ColourBar, ColourMap, Row, Tile};
use super::{FigureOptions, error_values, fmt_len, percentile};
use crate::render::{self, Rendered};

/// (scene file under scenes/, label, modulation frequency).
pub const CAMERAS: [(&str, &str, f64); 2] = [
    ("key/key_30mhz.toml", "30 MHz homodyne", 30e6),
    ("key/key_3ghz_prototype.toml", "3 GHz cascade", 3e9),
];

/// (label, velocity m/s): the key held still, sliding along x, receding along −z.
pub const MOTIONS: [(&str, [f64; 3]); 4] = [
    ("still", [0.0, 0.0, 0.0]),
    ("sideways 2 mm/s", [2e-3, 0.0, 0.0]),
    ("sideways 10 mm/s", [10e-3, 0.0, 0.0]),
    ("receding 5 mm/s", [0.0, 0.0, -5e-3]),
];

/// One camera watching one motion.
pub struct MotionShot {
    pub camera: &'static str,
    pub motion: &'static str,
    pub error: DepthError,
    /// Valid pixels off by more than 5 σ of the still key (same camera).
    pub flying_fraction: f64,
    pub traces: u32,
    pub seconds: f64,
}

/// `scene` with its first mesh moving at `velocity_m_s` (None for zero).
fn moving(mut scene: Scene, velocity_m_s: [f64; 3]) -> Scene {
    let v = DVec3::from_array(velocity_m_s);
    if v == DVec3::ZERO {
        return scene;
    }
    scene.motion = Some(Motion {
        meshes: vec![Some(Trajectory {
            pivot_m: DVec3::ZERO,
            path: MotionPath::Constant {
                velocity_m_s: v,
                angular_velocity_rad_s: DVec3::ZERO,
            },
        })],
        camera: None,
        lights_with_camera: vec![true; scene.lights.len()],
        substeps: None,
    });
    scene
}

fn flying(r: &Rendered, threshold_m: f64) -> f64 {
    let e = error_values(r);
    let valid: Vec<f64> = e.iter().flatten().copied().collect();
    valid.iter().filter(|x| x.abs() > threshold_m).count() as f64 / valid.len().max(1) as f64
}

/// Renders every camera × motion and writes `fig_motion_key.png`.
pub fn motion_figure(
    ctx: &GpuContext,
    opts: &FigureOptions,
) -> Result<(Vec<MotionShot>, std::path::PathBuf)> {
    let mut shots = Vec::new();
    let mut rows = Vec::new();
    for (file, label, hz) in CAMERAS {
        let mut base = render::load(&opts.scenes.join(file))?;
        if opts.quick {
            let (w, h) = (base.camera.width_px, base.camera.height_px);
            render::set_resolution(&mut base, w.div_ceil(2), h.div_ceil(2));
        }
        let (renders, still_sigma) = render_motions(ctx, &base, label, hz, &mut shots)?;
        let mine = &shots[shots.len() - MOTIONS.len()..];
        rows.extend(camera_rows(label, &renders, mine, still_sigma));
    }
    let path = opts.out.join("fig_motion_key.png");
    let receding = |camera: &str| {
        shots
            .iter()
            .find(|s| s.camera == camera && s.motion.starts_with("receding"))
            .map_or(f64::NAN, |s| s.error.median_m)
    };
    plot::composite(
        &path,
        "The key in motion: four frames of 25 ms each (100 ms a capture)",
        &rows,
        &format!(
            "Each frame sees the key over its own exposure (docs/motion.md); the truth is the key at\n\
             mid-capture. Sideways, edges smear into flying pixels over the distance moved (1 mm at\n\
             10 mm/s, 4 px). Receding, the key dims from frame to frame (1/r²) and the cascade's beat\n\
             shifts by ν·2v/c (0.1 Hz at 5 mm/s) against its matched filter: median bias {} at\n\
             30 MHz, {} at 3 GHz.",
            fmt_len(receding(CAMERAS[0].1)),
            fmt_len(receding(CAMERAS[1].1))
        ),
    )?;
    Ok((shots, path))
}

/// Renders `base` (camera `label` at `hz`) under every motion, pushing each one's
/// numbers onto `shots`; returns the renders and the still key's σ.
fn render_motions(
    ctx: &GpuContext,
    base: &Scene,
    label: &'static str,
    hz: f64,
    shots: &mut Vec<MotionShot>,
) -> Result<(Vec<(&'static str, Rendered)>, f64)> {
    let window = 0.5 * C_M_PER_S / hz;
    let mut renders = Vec::new();
    let mut still_sigma = f64::NAN;
    for (motion, v) in MOTIONS {
        let scene = moving(base.clone(), v);
        let r = render::render_channels(ctx, &scene)?;
        let error = depth_error(&r, window);
        if v == [0.0; 3] {
            still_sigma = error.robust_sigma_m;
        }
        shots.push(MotionShot {
            camera: label,
            motion,
            flying_fraction: flying(&r, 5.0 * still_sigma),
            traces: r.traces,
            seconds: r.seconds,
            error,
        });
        renders.push((motion, r));
    }
    Ok((renders, still_sigma))
}

/// One camera's two rows: the depth maps over a depth bar around the key (padded by its
/// noise), and the error maps, titled with `shots`' numbers, over a ±2.5 σ error bar.
fn camera_rows(
    label: &str,
    renders: &[(&str, Rendered)],
    shots: &[MotionShot],
    still_sigma: f64,
) -> [Row; 2] {
    let truth: Vec<f64> = renders[0]
        .1
        .channel("Z_truth")
        .iter()
        .filter(|&&z| z > 0.0)
        .map(|&z| f64::from(z))
        .collect();
    // The key's depth (and where it is at mid-capture) plus the camera's noise.
    let pad = (2.5 * still_sigma).max(2e-4) + 2.5e-4;
    let range = (
        percentile(&truth, 1.0) - pad,
        percentile(&truth, 99.0) + pad,
    );
    let e_range = (5.0 * still_sigma * 1e3).ceil().max(1.0) * 1e-3 * 0.5;
    let k = super::display_scale(renders[0].1.width(), 160);
    let depth = Row {
        tiles: renders
            .iter()
            .map(|(motion, r)| Tile {
                image: super::depth_raster(r, range).scaled(k),
                title: format!("{label}\n{motion}"),
            })
            .collect(),
        bar: Some(ColourBar {
            lo: range.0,
            hi: range.1,
            map: ColourMap::Turbo,
            scale: 1e3,
            decimals: 1,
            label: "decoded planar depth Z (mm)".into(),
        }),
    };
    let error = Row {
        tiles: renders
            .iter()
            .zip(shots)
            .map(|((_, r), s)| Tile {
                image: super::error_raster(r, e_range).scaled(k),
                title: format!(
                    "rms {}, {:.2} % flying",
                    fmt_len(s.error.rms_m),
                    100.0 * s.flying_fraction
                ),
            })
            .collect(),
        bar: Some(ColourBar {
            lo: -e_range,
            hi: e_range,
            map: ColourMap::Diverging,
            scale: 1e3,
            decimals: 2,
            label: "Z − Z_true at mid-capture (mm)".into(),
        }),
    };
    [depth, error]
}
