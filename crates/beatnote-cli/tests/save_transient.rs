//! `render --save-transient`: the .npy files hold every pixel's histogram, in the
//! documented axis order, with origins that place its energy at the right path.

use std::path::Path;

use beatnote_cli::pipeline::{RenderRequest, render_scene};
use beatnote_gpu::GpuContext;

fn npy(path: &Path) -> (String, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = String::from_utf8(bytes[10..10 + len].to_vec()).unwrap();
    assert_eq!((10 + len) % 64, 0);
    (header, bytes[10 + len..].to_vec())
}

#[test]
fn transient_npy_holds_every_pixel_histogram() {
    let ctx =
        GpuContext::new(None).unwrap_or_else(|e| panic!("GPU tests need a Vulkan adapter: {e}"));
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane/scene.toml");
    let request = RenderRequest {
        out_dir: Some(dir.path().to_path_buf()),
        save_transient: true,
        // Several tiles: the file is streamed tile by tile.
        tile_pixels: Some(64 * 50),
        ..Default::default()
    };
    let report = render_scene(&ctx, &scene, &request, &mut |_| {}).unwrap();
    let (w, h) = (
        report.scene.camera.width_px as usize,
        report.scene.camera.height_px as usize,
    );
    let bins = report.scene.film.temporal_bins as usize + 1;
    let width = report.scene.film.bin_width_opl_m;
    let (header, data) = npy(&dir.path().join("plane_transient.npy"));
    assert!(
        header.contains(&format!(
            "'descr': '<f4', 'fortran_order': False, 'shape': ({h}, {w}, {bins}, 2)"
        )),
        "{header}"
    );
    assert_eq!(data.len(), h * w * bins * 2 * 4);
    let hist: Vec<f32> = data
        .chunks(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let (oheader, odata) = npy(&dir.path().join("plane_transient_origin.npy"));
    assert!(
        oheader.contains(&format!(
            "'descr': '<f8', 'fortran_order': False, 'shape': ({h}, {w})"
        )),
        "{oheader}"
    );
    let origin: Vec<f64> = odata
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert!(report.result.stats.tiles > 1);
    // The plane at 2 m, light at the camera: every pixel's mean path is 2r.
    let cam =
        beatnote_transport::CameraBasis::new(&report.scene.camera, &report.scene.geometry.frame);
    for y in (0..h).step_by(7) {
        for x in (0..w).step_by(5) {
            let p = y * w + x;
            let px = &hist[p * bins * 2..(p + 1) * bins * 2];
            let (mut sw, mut swl) = (0.0f64, 0.0f64);
            for b in 0..bins {
                let (bw, bm) = (px[2 * b] as f64, px[2 * b + 1] as f64);
                sw += bw;
                swl += bw * (origin[p] + b as f64 * width) + bm;
            }
            let d = cam.ray_dir_f64(p as u32, [0.5, 0.5]);
            let want = 2.0 * 2.0 / -d.z;
            assert!(sw > 0.0, "pixel ({x}, {y}) empty");
            assert!(
                (swl / sw - want).abs() < 2e-6 * want,
                "pixel ({x}, {y}): {} vs {want}",
                swl / sw
            );
        }
    }
}
