//! The modulation stage reads only the bins the tracer wrote (its per-pixel bin range):
//! the same bits as modulating every bin, on sparse (direct light) and dense (path
//! traced) histograms, with one line and with cascades of many, noise on and off, bins
//! overflowing and a fixed origin far below the returns.

mod common;

use beatnote_gpu::RenderOptions;
use beatnote_scene::{FilmOrigin, PixelSampling, Scene};
use beatnote_sensor::config::NoiseConfig;
use beatnote_sensor::config::SensorConfig;

/// Frames and decoded pixels (as bits) of `scene`, modulating the range or every bin.
fn render_bits(scene: &Scene, every_bin: bool) -> (Vec<u32>, Vec<u32>) {
    let options = RenderOptions {
        keep_frames: true,
        modulate_every_bin: every_bin,
        // Several tiles: the range buffer is cleared and refilled per tile.
        tile_pixels: Some(97),
        ..Default::default()
    };
    let out = common::render_with(scene, &options).unwrap();
    let frames = out.frames.unwrap().iter().map(|f| f.to_bits()).collect();
    let pixels = bytemuck::cast_slice::<_, u32>(&out.pixels).to_vec();
    (frames, pixels)
}

fn same_bits_either_way(name: &str, scene: &Scene) {
    let (range_frames, range_pixels) = render_bits(scene, false);
    let (all_frames, all_pixels) = render_bits(scene, true);
    assert!(
        range_frames.iter().any(|&f| f != 0),
        "{name}: the frames must hold light"
    );
    assert_eq!(range_frames, all_frames, "{name}: frames");
    assert_eq!(range_pixels, all_pixels, "{name}: decoded pixels");
}

/// One Mach–Zehnder pair with harmonics to the third (cyclic error), or three pairs
/// with harmonics to the second (many lines: several passes of the line group).
fn cascade(elements: usize) -> SensorConfig {
    let mut cfg = if elements == 1 {
        let mut cfg = SensorConfig::mz_cascade(&[1e9], &[1.0], 4.0, 4);
        cfg.harmonics = 3;
        cfg
    } else {
        let mut cfg = SensorConfig::mz_cascade(&[1.0e9, 1.5e9, 2.5e9], &[1.0, 2.0, 4.0], 32.0, 32);
        cfg.harmonics = 2;
        cfg
    };
    cfg.range_min_m = 1.9;
    cfg
}

#[test]
fn direct_light_plane_one_line_and_a_cascade() {
    let mut scene = common::plane_scene(2.0, 24, 16, 4, PixelSampling::Jittered);
    scene.film.temporal_bins = 2048;
    same_bits_either_way("plane, 30 MHz", &scene);
    scene.sensor = cascade(1);
    same_bits_either_way("plane, MZ pair with harmonics to 3", &scene);
    scene.sensor = cascade(3);
    let lines = scene.sensor.model().unwrap().lines();
    assert!(lines > 4, "{lines} lines: several passes of the line group");
    same_bits_either_way("plane, three MZ pairs with harmonics to 2", &scene);
}

#[test]
fn path_traced_cornell_box_with_noise() {
    let mut scene = beatnote_transport::test_scenes::cornell_box(16, 12, 8, 4);
    scene.film.temporal_bins = 4096;
    same_bits_either_way("Cornell box", &scene);
    scene.sensor.photon = Some(common::photon(1e4));
    scene.sensor.noise = Some(NoiseConfig {
        shot: true,
        ..Default::default()
    });
    same_bits_either_way("Cornell box, shot noise", &scene);
}

#[test]
fn overflowing_bins_and_a_fixed_origin_far_below() {
    // 8 bins of 1 mm from the first return: indirect light overflows.
    let mut scene = beatnote_transport::test_scenes::cornell_box(12, 12, 4, 3);
    scene.film.temporal_bins = 8;
    same_bits_either_way("overflow", &scene);
    // A fixed origin 3 m below the first returns: every weight sits in high bins.
    scene.film.temporal_bins = 8192;
    scene.film.origin = FilmOrigin::Fixed { start_opl_m: 2.0 };
    same_bits_either_way("fixed origin", &scene);
}
