//! Depth preview PNGs, decoded back with `image`.

use std::path::Path;

use beatnote_output::{
    OutputError, PreviewOptions, turbo, write_depth_preview_png, write_png_rgb8,
};
use image::RgbImage;

const W: usize = 64;
const H: usize = 48;

fn decode(path: &Path) -> RgbImage {
    image::open(path).unwrap().to_rgb8()
}

fn px(img: &RgbImage, x: u32, y: u32) -> [u8; 3] {
    img.get_pixel(x, y).0
}

/// A 64x48 depth ramp from 1.9 m to 2.1 m (left to right, then down), with
/// one invalid pixel at (3, 2) and one NaN depth flagged valid at (10, 10).
fn scene() -> (Vec<f32>, Vec<f32>) {
    let n = W * H;
    let mut depth: Vec<f32> = (0..n)
        .map(|i| 1.9 + 0.2 * i as f32 / (n - 1) as f32)
        .collect();
    let mut valid = vec![1.0; n];
    valid[2 * W + 3] = 0.0;
    depth[10 * W + 10] = f32::NAN;
    (depth, valid)
}

#[test]
fn small_depth_map_is_enlarged_with_scale_bar_below() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("preview.png");
    let (depth, valid) = scene();
    let opts = PreviewOptions::default();
    write_depth_preview_png(&path, W, H, &depth, &valid, &opts).unwrap();
    let img = decode(&path);

    // 64 px wide -> scale 4 -> 256 px; the strip adds rows below 192.
    let scale = 4;
    assert_eq!(img.width(), 256);
    let image_h = (H * scale) as u32;
    assert!(img.height() > image_h + 15, "height {}", img.height());

    // Nearest-neighbour blocks: the invalid pixel covers a 4x4 grey block.
    for dy in 0..4 {
        for dx in 0..4 {
            assert_eq!(px(&img, 3 * 4 + dx, 2 * 4 + dy), opts.invalid_rgb);
        }
    }
    assert_eq!(
        px(&img, 10 * 4 + 1, 10 * 4 + 2),
        opts.invalid_rgb,
        "NaN depth is invalid"
    );

    // The minimum (first pixel) and maximum (last pixel) depths sit at the
    // two ends of the ramp (percentile range, clamped beyond it).
    assert_eq!(px(&img, 0, 0), turbo(0.0));
    assert_eq!(px(&img, 255, image_h - 1), turbo(1.0));
    let mid = px(&img, 128, image_h / 2);
    assert!(mid != turbo(0.0) && mid != turbo(1.0));

    // The legend: the ramp runs from turbo(0) on the left to turbo(1) on the
    // right, somewhere in the strip's upper part.
    let ramp_row = (image_h..img.height())
        .find(|&y| (0..img.width()).any(|x| px(&img, x, y) == turbo(0.0)))
        .expect("ramp row");
    let row: Vec<[u8; 3]> = (0..img.width()).map(|x| px(&img, x, ramp_row)).collect();
    let first = row.iter().position(|&c| c == turbo(0.0)).unwrap();
    let last = row.iter().rposition(|&c| c == turbo(1.0)).unwrap();
    assert!(first < 16 && last > 240, "ramp spans {first}..{last}");

    // The labels: text-coloured pixels in the bottom third of the strip,
    // spread over the width (several labels), none in the image.
    let strip_h = img.height() - image_h;
    let label_top = img.height() - strip_h / 3;
    let ink: Vec<(u32, u32)> = (label_top..img.height())
        .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| px(&img, x, y) == opts.text_rgb)
        .collect();
    assert!(ink.len() > 100, "only {} label pixels", ink.len());
    let xs = ink.iter().map(|&(x, _)| x);
    let (min_x, max_x) = (xs.clone().min().unwrap(), xs.max().unwrap());
    assert!(min_x < 20 && max_x > 236, "labels span {min_x}..{max_x}");
}

#[test]
fn scale_bar_can_be_turned_off() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.png");
    let (depth, valid) = scene();
    let opts = PreviewOptions {
        scale_bar: false,
        min_width: 100,
        ..PreviewOptions::default()
    };
    write_depth_preview_png(&path, W, H, &depth, &valid, &opts).unwrap();
    let img = decode(&path);
    // ceil(100 / 64) = 2.
    assert_eq!((img.width(), img.height()), (128, 96));
}

#[test]
fn explicit_range_maps_linearly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.png");
    // 5x3: scale ceil(256 / 5) = 52.
    let depth = [
        1.0, 1.5, 2.0, 0.5, 9.0, //
        1.0, 1.0, 1.0, 1.0, 1.0, //
        1.0, 1.0, 1.0, 1.0, 1.0,
    ];
    let valid = [1.0; 15];
    let opts = PreviewOptions {
        range_m: Some((1.0, 2.0)),
        ..PreviewOptions::default()
    };
    write_depth_preview_png(&path, 5, 3, &depth, &valid, &opts).unwrap();
    let img = decode(&path);
    assert_eq!(img.width(), 260);
    let at = |x: u32| px(&img, x * 52 + 26, 26);
    assert_eq!(at(0), turbo(0.0));
    assert_eq!(at(1), turbo(0.5));
    assert_eq!(at(2), turbo(1.0));
    assert_eq!(at(3), turbo(0.0), "below the range clamps");
    assert_eq!(at(4), turbo(1.0), "above the range clamps");
}

#[test]
fn flat_and_empty_depth_maps_still_render() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.png");
    let opts = PreviewOptions::default();

    write_depth_preview_png(&path, 4, 4, &[2.0; 16], &[1.0; 16], &opts).unwrap();
    assert_eq!(
        px(&decode(&path), 0, 0),
        turbo(0.5),
        "flat depth is mid-ramp"
    );

    write_depth_preview_png(&path, 4, 4, &[2.0; 16], &[0.0; 16], &opts).unwrap();
    assert_eq!(px(&decode(&path), 0, 0), opts.invalid_rgb);
}

#[test]
fn mismatched_buffers_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.png");
    let opts = PreviewOptions::default();
    let err = write_depth_preview_png(&path, 4, 4, &[1.0; 16], &[1.0; 15], &opts).unwrap_err();
    assert!(matches!(err, OutputError::InvalidInput { .. }));
    assert!(
        err.to_string()
            .starts_with(&format!("writing {}", path.display()))
    );
    assert!(!path.exists());

    let err = write_png_rgb8(&path, 2, 2, &[0; 11]).unwrap_err();
    assert!(matches!(err, OutputError::InvalidInput { .. }));
    assert!(!path.exists());
}

#[test]
fn rgb8_png_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rgb.png");
    let rgb: Vec<u8> = (0..3 * 2 * 3).map(|i| (i * 13) as u8).collect();
    write_png_rgb8(&path, 3, 2, &rgb).unwrap();
    let img = decode(&path);
    assert_eq!((img.width(), img.height()), (3, 2));
    assert_eq!(img.into_raw(), rgb);
}
