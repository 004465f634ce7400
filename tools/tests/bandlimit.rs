//! The global frequency bandlimit (paper §III.2) through the real pipeline: the Cornell
//! box's multipath depth bias falls with modulation frequency between 30 MHz and 1 GHz
//! (a small, noise-free, fixed-seed render, its transient modulated and decoded on the
//! GPU at each frequency). GPU tests: they run on lavapipe and fail, never skip.
#![cfg(feature = "figures")]

mod common;

use beatnote_tools::figures::bandlimit::{bias_at, cornell_scene, transient};
use common::gpu;

#[test]
fn the_cornell_box_multipath_bias_falls_with_frequency() {
    let ctx = gpu();
    let (setup, tr) = transient(&ctx, &cornell_scene(16, 64, 4)).unwrap();
    let bias: Vec<f64> = [30e6, 100e6, 300e6, 1e9]
        .iter()
        .map(|&f| bias_at(&ctx, &setup, &tr, f).unwrap().bias_m)
        .collect();
    eprintln!("Cornell box bias at 30 MHz, 100 MHz, 300 MHz, 1 GHz: {bias:?}");
    for w in bias.windows(2) {
        assert!(w[1] < w[0], "the bias must fall with frequency: {bias:?}");
    }
    assert!(bias[0] > 10.0 * bias[3], "{bias:?}");
    // Direct light only: no multipath, no bias (f32 rounding).
    let (setup, tr) = transient(&ctx, &cornell_scene(16, 4, 1)).unwrap();
    let direct = bias_at(&ctx, &setup, &tr, 30e6).unwrap().bias_m;
    assert!(direct < 1e-5, "direct light biased by {direct} m");
}
